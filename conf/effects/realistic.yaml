# Every simulator effect on (DESIGN §5). `effects=ideal` switches all off:
# the simulator then equals the RLS model of thesis eq. 4.1.
engine_maps: true
torque_lag: true
ecu_torque_error: true
# the torque gain error is the ECU report's (false) or the engine's, which then delivers
# 1 / (1 + g) of its nominal maps while the ECU reports them (true): physics/effects.py
engine_torque_spread: false
driveline_losses: true
driveline_compliance: true
clutch_shifts: true
tyre_slip: true
speed_dependent_rolling: true
wind: true
grade: true
sensor_noise: true
sensor_bias: true
sensor_quantisation: true
sensor_delay: true
accel_gravity_coupling: true
