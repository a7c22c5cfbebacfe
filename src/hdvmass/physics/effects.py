"""Switches for every effect the simulator adds on top of the RLS model.

With every switch off the simulator is exactly the model of thesis eq. 4.1:
rigid lossless driveline, instantaneous exact torque, constant rolling
coefficient, flat road, still air, perfect sensors.
"""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, model_validator


class Effects(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")

    engine_maps: bool = True            # full-load and drag curves (off: constant peak torque, no drag)
    torque_lag: bool = True             # turbo torque build-up
    ecu_torque_error: bool = True       # reported torque: gain error, offset, delay
    # Where the run's torque gain error g lives. Off (the datasets so far): the engine delivers its
    # nominal maps and only the ECU's report is off by (1 + g), so pedal and engine speed give the
    # delivered torque exactly. On: the engine is the one off its maps (it delivers 1 / (1 + g) of
    # them) and the ECU reports the nominal-map torque, as an ECU that computes its torque signal
    # from the fuelling does; no signal then carries g. Needs ecu_torque_error (which draws g).
    engine_torque_spread: bool = False
    driveline_losses: bool = True       # gear/final-drive efficiency and spin losses
    driveline_compliance: bool = True   # torsional shaft stiffness and damping (shuffle)
    clutch_shifts: bool = True          # clutch open during shifts (off: instantaneous shifts)
    tyre_slip: bool = True              # longitudinal slip between wheel and road speed
    speed_dependent_rolling: bool = True
    wind: bool = True
    grade: bool = True
    sensor_noise: bool = True
    sensor_bias: bool = True
    sensor_quantisation: bool = True
    sensor_delay: bool = True
    accel_gravity_coupling: bool = True  # accelerometer reads g sin(grade + pitch)

    @model_validator(mode="after")
    def _spread_needs_a_gain(self) -> "Effects":
        if self.engine_torque_spread and not self.ecu_torque_error:
            raise ValueError("engine_torque_spread = true needs ecu_torque_error = true, which draws the gain "
                             "error g that the engine then carries; got ecu_torque_error = false")
        return self

    @classmethod
    def all_off(cls) -> "Effects":
        return cls(**{name: False for name in cls.model_fields})
