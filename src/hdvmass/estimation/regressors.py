"""Regressors of the RLS mass model, thesis eq. 4.1, from CAN signals.

    phi = F_traction - F_aero                      [N]
    y   = a + mu g cos(gamma) + g sin(gamma)       [m/s^2]
    theta = 1 / m

F_traction follows eq. 3.41 with the engaged gear's ratio, the final drive,
the wheel radius and the J_eq dw/dt term of eq. 3.42; dw/dt is a
Savitzky-Golay derivative of the measured engine speed (a smoothing
differentiator: a plain difference of a 0.125 rpm-quantised signal at
100 Hz is mostly noise). The vehicle's nominal gear and final-drive
efficiency are applied by default (``driveline_efficiency``): they are known
from the vehicle's design, like J_eq, and leaving them out biases the mass
by their ~5 %.

Which acceleration (``accel_source``):

* ``"speed"`` (default): a = d(speed)/dt (Savitzky-Golay) and the grade
  term comes from the ``grade_rad`` signal (0 when absent),
  y = a + mu g cos(gamma) + g sin(gamma). Measured on the thesis-profile
  supervisor data (Savitzky-Golay order 2): 75 % of the time within 3 %, against 53 % with the
  accelerometer, whose run-to-run bias (0.02 m/s2) is a quarter of the
  mu g ~ 0.07 m/s2 in y;
* ``"accelerometer"``: an accelerometer already reads a + g sin(gamma) on a
  slope, so y = a_meas + mu g cos(gamma), with no grade signal needed.

Auxiliary brakes (``exclude_pedal_released``): a retarder or exhaust brake
decelerates the truck without touching the service-brake signal, so the
"no braking" criterion (brake_pct = 0) lets it through, and eq. 4.1 has no
term for it: its force F_ret enters y as -F_ret / m while phi holds only
the engine's drag, and the mass comes out low. Auxiliary brakes are applied
with the accelerator fully released (retarder stalk or the brake pedal's
first stage; the simulator's speed-tracking driver does the same), so
dropping the samples with pedal_pct = 0 removes them. Measured on the
WLTC class 2 run at 12 t (docs/wltc_rls_diagnosis.md): the retarder acts in
18 % of the samples inside the criteria and moves the final estimate by
-11.4 %; with the gate the final error goes from -8.7 % to +1.8 %, while the
press-and-release supervisor runs (pedal released to 0-10 %, rarely to 0)
lose 0.7 points of their within-3 % share. Off by default: it needs the
pedal signal, which not every log carries; a logged retarder torque
(SAE J1939-71 ERC1, SPN 520) in the criteria would be the direct fix.

Torque latency (``torque_latency_s``): the ECU's torque arrives later than
the speed it moved (SAE J1939-71 EEC1 is broadcast every 10 ms and the
reported torque is a model of the fuelling, so 50 ms in all, the vehicle
file's ``sensors.engine_torque_nm.delay_s``). Paired with the acceleration
of the same time stamp, a rising torque reads low and a falling one high,
and on the press-and-release cycle the 50 ms moved the supervisor's RLS by
+2.4 points (mean final error +0.52 % against -1.91 % with the delay off in
the simulator; 20 runs of 900 s, benchmarks/rls_bias_sources.py). The
regressors therefore pair each sample with the torque reported
latency x rate samples later, which gives the no-delay result exactly; a
fraction of a sample (50 ms at 10 Hz) is interpolated linearly between the
two neighbours. This looks ahead, which the virtual sensor's causal delay of
half a derivative window already covers, so the shift (rounded up to whole
samples) may not exceed that half window. None takes the vehicle file's
latency; 0 pairs the samples as logged.

Rolling resistance (``speed_dependent_rolling``): eq. 4.1 has one rolling
coefficient. Radial truck tyres roll harder with speed (the vehicle's
``tyres.rolling_coef_slope_per_mps``, Wong 2008 sec. 1.2), which moves
mu g by 0.014 m/s2 across 60-95 km/h, a fifth of mu g itself; with an
exact ECU torque the one coefficient gave -1.15 % and mu(v) -0.04 % (the
same runs). The coefficient is evaluated at the measured speed.

Arrays are shaped (n_scenarios, n_steps); every signal of one call shares
one sample rate.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from scipy.signal import savgol_filter

from hdvmass.errors import ConfigError, DataError
from hdvmass.physics.road_load import rolling_coef
from hdvmass.physics.vehicle import G_MPS2, VehicleParams

RADPS_PER_RPM = 2.0 * np.pi / 60.0
REQUIRED = ("speed_mps", "engine_torque_nm", "engine_speed_rpm", "gear")


@dataclass(frozen=True)
class RegressorConfig:
    accel_source: Literal["accelerometer", "speed"] = "speed"
    derivative_window_s: float = 0.51
    derivative_polyorder: int = 3
    driveline_efficiency: bool = True
    use_wind: bool = False  # wind is rarely known at road level (thesis 4.1): off by default
    # drop samples with the accelerator fully released, where an auxiliary brake may act (module docstring)
    exclude_pedal_released: bool = False
    # pair the torque reported this much later with each sample (module docstring); None: the vehicle's
    torque_latency_s: float | None = None
    speed_dependent_rolling: bool = True

    def __post_init__(self) -> None:
        if self.accel_source not in ("accelerometer", "speed"):
            raise ConfigError(f"rls.regressors.accel_source = {self.accel_source!r}: "
                              "expected 'accelerometer' or 'speed'")
        if not 0 < self.derivative_window_s <= 5:
            raise ConfigError(f"rls.regressors.derivative_window_s = {self.derivative_window_s}: "
                              "expected 0 < window <= 5 s")
        if self.derivative_polyorder not in (1, 2, 3):
            raise ConfigError(f"rls.regressors.derivative_polyorder = {self.derivative_polyorder}: "
                              "expected 1, 2 or 3")
        lat = self.torque_latency_s
        if lat is not None and (isinstance(lat, bool) or not isinstance(lat, (int, float))
                                or not np.isfinite(lat) or not 0 <= lat <= 1):
            raise ConfigError(f"rls.regressors.torque_latency_s = {lat!r}: expected null (the vehicle's) "
                              "or seconds in [0, 1]")
        if not isinstance(self.speed_dependent_rolling, bool):
            raise ConfigError(f"rls.regressors.speed_dependent_rolling = {self.speed_dependent_rolling!r}: "
                              "expected true or false")


@dataclass(frozen=True)
class Regressors:
    phi_n: np.ndarray          # (n, T)
    y_mps2: np.ndarray         # (n, T)
    valid: np.ndarray          # (n, T) bool: a gear engaged and every input finite
    f_traction_n: np.ndarray   # (n, T), eq. 3.41
    accel_mps2: np.ndarray     # (n, T): the acceleration in y (kinematic, or as the accelerometer reads it)
    engaged: np.ndarray        # (n, T) bool: a gear in and the clutch closed (where the log says)


def derivative_window_samples(config: RegressorConfig, rate_hz: float) -> int:
    """The Savitzky-Golay window of :func:`smooth_derivative` for ``config``, in samples."""
    # odd, longer than the order
    return max(config.derivative_polyorder + 2, int(round(config.derivative_window_s * rate_hz)) | 1)


def torque_shift_samples(config: RegressorConfig, vehicle: VehicleParams, rate_hz: float) -> tuple[int, float]:
    """(d, f): sample j is paired with (1 - f) T[j + d] + f T[j + d + 1], the torque latency x rate later."""
    from_vehicle = config.torque_latency_s is None
    lat = float(vehicle.sensors.engine_torque_nm.delay_s if from_vehicle else config.torque_latency_s)
    x = lat * rate_hz
    if abs(x - round(x)) < 1e-9:
        x = float(round(x))  # 0.05 s x 100 Hz is 5.000000000000001 in floating point: a whole 5 samples
    d = int(np.floor(x))
    f = x - d
    half = derivative_window_samples(config, rate_hz) // 2
    if d + (f > 0.0) > half:
        name = (f"vehicle {vehicle.name!r} sensors.engine_torque_nm.delay_s" if from_vehicle
                else "rls.regressors.torque_latency_s")
        raise ConfigError(f"{name}: a torque latency of {lat} s is {x:g} samples at {rate_hz:g} Hz, more than the "
                          f"{half} samples of half the derivative window ({config.derivative_window_s} s); "
                          "widen rls.regressors.derivative_window_s or lower the latency")
    return d, f


def aligned_torque(torque_nm: np.ndarray, d: int, f: float) -> np.ndarray:
    """(1 - f) T[j + d] + f T[j + d + 1] along time: the torque that belongs to sample j (module docstring).

    NaN where it has not arrived yet (the last d, or d + 1, samples).
    """
    n_late = d + (f > 0.0)
    if n_late == 0:
        return torque_nm
    t = torque_nm.shape[-1]
    out = np.full(torque_nm.shape, np.nan)
    if t > n_late:
        early = torque_nm[..., d: t - n_late + d]
        out[..., : t - n_late] = early if f == 0.0 else (1.0 - f) * early + f * torque_nm[..., d + 1: t - n_late + d + 1]
    return out


def smooth_derivative(x: np.ndarray, rate_hz: float, window_s: float, polyorder: int) -> np.ndarray:
    """d/dt along time by a Savitzky-Golay filter (least-squares polynomial over a sliding window)."""
    window = max(polyorder + 2, int(round(window_s * rate_hz)) | 1)  # as derivative_window_samples
    if x.shape[-1] < window:
        raise DataError(f"record of {x.shape[-1]} samples is shorter than the {window}-sample derivative window")
    return savgol_filter(x, window, polyorder, deriv=1, delta=1.0 / rate_hz, axis=-1, mode="interp")


def compute_regressors(signals: dict[str, np.ndarray], vehicle: VehicleParams, rate_hz: float,
                       config: RegressorConfig = RegressorConfig()) -> Regressors:
    """phi and y of eq. 4.1 for every sample; ``signals`` maps DESIGN §4 names to (n, T) arrays."""
    needed = (list(REQUIRED) + (["accel_mps2"] if config.accel_source == "accelerometer" else [])
              + (["pedal_pct"] if config.exclude_pedal_released else []))
    missing = [c for c in needed if c not in signals]
    if missing:
        raise DataError(f"missing signal(s) {missing}: the RLS regressors need {needed}")
    speed = np.asarray(signals["speed_mps"], dtype=float)
    torque = np.asarray(signals["engine_torque_nm"], dtype=float)
    torque = aligned_torque(torque, *torque_shift_samples(config, vehicle, rate_hz))
    omega_e = np.asarray(signals["engine_speed_rpm"], dtype=float) * RADPS_PER_RPM
    gear = np.asarray(signals["gear"]).astype(int)
    n_gears = vehicle.driveline.n_gears
    engaged = (gear >= 1) & (gear <= n_gears)
    if "clutch_engaged" in signals:
        engaged &= np.asarray(signals["clutch_engaged"], dtype=bool)
    g_idx = np.clip(gear, 1, n_gears)
    n_tot = vehicle.total_ratio(g_idx)
    j_eq = vehicle.equivalent_inertia_kgm2(g_idx)
    r = vehicle.tyres.wheel_radius_m
    domega = smooth_derivative(omega_e, rate_hz, config.derivative_window_s, config.derivative_polyorder)
    # eq. 3.41: F_traction = N_g N_fd (T_eng - J_eq dw_eng/dt) / r_wheel
    t_net = torque - j_eq * domega
    if config.driveline_efficiency:
        eta = (np.asarray(vehicle.driveline.gear_efficiencies)[g_idx - 1]
               * vehicle.driveline.final_drive_efficiency)
        # power flows the other way when the engine brakes
        t_net = t_net * np.where(t_net >= 0.0, eta, 1.0 / eta)
    f_traction = np.where(engaged, n_tot * t_net / r, 0.0)
    # eq. 3.35
    b = vehicle.body
    wind = np.asarray(signals.get("wind_mps", 0.0), dtype=float) if config.use_wind else 0.0
    v_air = speed + wind
    f_aero = 0.5 * b.air_density_kgpm3 * b.drag_coef * b.frontal_area_m2 * v_air * np.abs(v_air)
    phi = np.where(engaged, f_traction - f_aero, 0.0)
    grade = np.asarray(signals.get("grade_rad", np.zeros_like(speed)), dtype=float)
    mu = rolling_coef(vehicle, speed, config.speed_dependent_rolling)
    if config.accel_source == "accelerometer":
        # the accelerometer already reads a + g sin(gamma)
        a = np.asarray(signals["accel_mps2"], dtype=float)
        y = a + mu * G_MPS2 * np.cos(grade)
    else:
        a = smooth_derivative(speed, rate_hz, config.derivative_window_s, config.derivative_polyorder)
        y = a + mu * G_MPS2 * np.cos(grade) + G_MPS2 * np.sin(grade)
    valid = engaged & np.isfinite(phi) & np.isfinite(y)
    if config.exclude_pedal_released:
        # a retarder's force is in y but not in phi; it can only act with the pedal at 0 (module docstring)
        valid &= np.asarray(signals["pedal_pct"], dtype=float) > 0.0
    phi = np.where(valid, phi, 0.0)
    y = np.where(valid, y, 0.0)
    return Regressors(phi, y, valid, f_traction, a, engaged)
