"""Sensor models: truth channels in, CAN-like signals out.

Per channel (``SensorChannel``): a bias drawn once per run, white noise,
a transport delay and quantisation to the signal's CAN resolution. The
engine torque is the ECU's estimate, not the truth: its gain error is drawn
per run (``torque_gain_error_std``) and returned so it can be stored with the
data, because it sets an accuracy floor for every estimator that trusts it
(m ~ F / a: a gain error g biases the mass by about g). With
``Effects.engine_torque_spread`` the same g is the engine's departure from its
nominal maps (``scenarios.generate.engine_torque_scale``) and the report below
is the nominal-map torque.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hdvmass.physics.effects import Effects
from hdvmass.physics.simulate import RPM_PER_RADPS
from hdvmass.physics.vehicle import G_MPS2, SensorChannel, VehicleParams


@dataclass(frozen=True)
class SensorDraws:
    """Per-run random draws of the sensor models, kept in the dataset metadata."""

    torque_gain_error: np.ndarray  # (n,) relative
    torque_offset_nm: np.ndarray
    accel_bias_mps2: np.ndarray


def draw_sensor_errors(vehicle: VehicleParams, effects: Effects, n: int, rng: np.random.Generator) -> SensorDraws:
    s = vehicle.sensors
    gain = rng.normal(0.0, s.torque_gain_error_std, n) if effects.ecu_torque_error else np.zeros(n)
    offset = rng.normal(0.0, s.engine_torque_nm.bias_std, n) if effects.ecu_torque_error else np.zeros(n)
    accel_bias = rng.normal(0.0, s.accel_mps2.bias_std, n) if effects.sensor_bias else np.zeros(n)
    return SensorDraws(gain, offset, accel_bias)


def measure(vehicle: VehicleParams, effects: Effects, truth: dict[str, np.ndarray], draws: SensorDraws,
            rng: np.random.Generator, dt_s: float) -> dict[str, np.ndarray]:
    """Signals of DESIGN §4 from the simulator's truth, shaped (n_scenarios, n_steps)."""
    s = vehicle.sensors
    r = vehicle.tyres.wheel_radius_m

    def channel(x: np.ndarray, ch: SensorChannel, bias: np.ndarray | None = None,
                delay_s: float | None = None) -> np.ndarray:
        y = x.copy()
        if bias is not None:
            y += bias[:, None]
        if effects.sensor_noise and ch.noise_std > 0:
            y += rng.normal(0.0, ch.noise_std, y.shape)
        delay = ch.delay_s if delay_s is None else delay_s
        if effects.sensor_delay and delay > 0:
            y = _delay(y, int(round(delay / dt_s)))
        if effects.sensor_quantisation and ch.quantum > 0:
            y = np.round(y / ch.quantum) * ch.quantum
        return y

    # wheel-speed based vehicle speed: reads the driven wheels, slip included
    speed = channel(truth["true_wheel_speed_radps"] * r, s.speed_mps)

    # accelerometer: a + g sin(grade + pitch), the body pitching with acceleration
    a = truth["true_accel_mps2"]
    if effects.accel_gravity_coupling:
        pitch = vehicle.body.pitch_rad_per_mps2 * a
        a_meas = a * np.cos(pitch) + G_MPS2 * np.sin(truth["true_grade_rad"] + pitch)
    else:
        a_meas = a
    accel = channel(a_meas, s.accel_mps2, draws.accel_bias_mps2)

    # ECU torque estimate: (1 + g) T + offset, delayed and quantised (J1939 1 % steps)
    t_true = truth["true_engine_torque_nm"]
    if effects.ecu_torque_error:
        t_est = (1.0 + draws.torque_gain_error[:, None]) * t_true + draws.torque_offset_nm[:, None]
        torque = channel(t_est, s.engine_torque_nm)
    else:
        torque = t_true.copy()

    rpm = channel(truth["true_engine_speed_radps"] * RPM_PER_RADPS, s.engine_speed_rpm)
    pedal = channel(truth["pedal_pct"], s.pedal_pct)
    grade = channel(truth["true_grade_rad"], s.grade_rad)
    elevation = channel(truth["true_elevation_m"], s.elevation_m)
    return {
        "speed_mps": speed,
        "accel_mps2": accel,
        "engine_torque_nm": torque,
        "engine_speed_rpm": rpm,
        "pedal_pct": np.clip(pedal, 0.0, 100.0),
        "brake_pct": truth["brake_pct"].copy(),
        "gear": truth["gear"].copy(),
        "clutch_engaged": truth["clutch_engaged"].copy(),
        "grade_rad": grade,
        "elevation_m": elevation,
        "wind_mps": truth["true_wind_mps"].copy(),
    }


def _delay(x: np.ndarray, n_samples: int) -> np.ndarray:
    """Transport delay along time; the first value is held before the signal arrives."""
    if n_samples <= 0:
        return x
    out = np.empty_like(x)
    out[:, n_samples:] = x[:, :-n_samples]
    out[:, :n_samples] = x[:, :1]
    return out
