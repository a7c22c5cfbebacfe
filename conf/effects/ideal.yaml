# Every simulator effect off: the simulator equals the RLS model of thesis
# eq. 4.1 exactly (rigid lossless driveline, exact torque, perfect sensors).
engine_maps: false
torque_lag: false
ecu_torque_error: false
engine_torque_spread: false
driveline_losses: false
driveline_compliance: false
clutch_shifts: false
tyre_slip: false
speed_dependent_rolling: false
wind: false
grade: false
sensor_noise: false
sensor_bias: false
sensor_quantisation: false
sensor_delay: false
accel_gravity_coupling: false
