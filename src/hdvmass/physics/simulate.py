"""Longitudinal truck/bus simulator over a batch of scenarios.

Per step and scenario:

1. the driver sets pedal, brake and retarder from what it observes;
2. the engine turns pedal into a torque demand through its full-load and
   drag maps (with a road-speed limiter); the actual torque follows with a
   first-order lag;
3. the clutch is closed, slipping (launch) or open (shift);
4. the driveline carries the torque through gearbox and final drive with
   losses into a torsionally compliant shaft between the engine side J_1
   and the wheel side J_2 = J_w + m r^2, integrated implicitly so the stiff
   top-gear shaft stays stable at the 100 Hz step;
5. road loads (aero with wind, speed-dependent rolling, grade, brakes)
   close the equation of motion, thesis eq. 3.34.

With every effect off (``Effects.all_off()``) the rigid update is
    (m + J_eq N^2 / r^2) a = N T_eng / r - F_aero - F_roll - F_grade,
exactly the RLS model of thesis eq. 4.1 with F_traction of eq. 3.41.

The time recursion is inherently sequential; it runs in a numba-compiled
kernel because a NumPy step over a handful of long scenarios (8 x 3000 s)
is bound by per-call overhead (~3000 steps/s here, measured) rather than
arithmetic. Inputs and outputs stay arrays shaped (n_scenarios, n_steps).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
from numba import njit

from hdvmass.physics.drivers import Driver, DriverArrays
from hdvmass.physics.effects import Effects
from hdvmass.physics.vehicle import G_MPS2, VehicleParams

RPM_PER_RADPS = 60.0 / (2.0 * np.pi)


@dataclass(frozen=True)
class Road:
    """Piecewise-constant grade over distance: segment ``j`` ends at ``end_m[:, j]``.

    The last segment extends to infinity. Arrays shaped (n_scenarios, n_segments).
    """

    end_m: np.ndarray
    grade_rad: np.ndarray

    @classmethod
    def flat(cls, n: int) -> "Road":
        return cls(np.full((n, 1), np.inf), np.zeros((n, 1)))

    @classmethod
    def constant(cls, grade_rad: np.ndarray) -> "Road":
        g = np.asarray(grade_rad, dtype=float).reshape(-1, 1)
        return cls(np.full_like(g, np.inf), g)


@dataclass(frozen=True)
class ScenarioBatch:
    """Everything that differs between the scenarios of one simulation call."""

    mass_kg: np.ndarray          # (n,)
    initial_speed_mps: np.ndarray
    initial_gear: np.ndarray     # (n,) int, 1-based
    hold_gear: np.ndarray        # (n,) bool: driver holds the gear (no shift logic)
    wind_mps: np.ndarray         # (n,) head wind positive
    road: Road
    n_steps: int

    @property
    def n(self) -> int:
        return int(self.mass_kg.shape[0])


TRUTH_CHANNELS = (
    "true_speed_mps", "true_accel_mps2", "true_wheel_speed_radps", "true_engine_speed_radps",
    "true_engine_accel_radps2", "true_engine_torque_nm", "true_driveline_torque_nm", "true_shaft_torque_nm",
    "true_traction_force_n", "true_aero_force_n", "true_rolling_force_n", "true_grade_force_n",
    "true_brake_force_n", "true_slip", "true_twist_rad", "true_grade_rad", "true_elevation_m",
    "true_position_m", "true_rolling_coef", "true_wind_mps",
    "pedal_pct", "brake_pct", "retarder_level", "gear", "clutch_engaged",
)
_CH = {name: i for i, name in enumerate(TRUTH_CHANNELS)}

# indices into the packed scalar parameter vector handed to the kernel
_P_NAMES = ("dt", "r", "alpha_lag", "k_shaft", "c_shaft", "spin0", "spin1", "mu0", "mu_slope", "mu_vref",
            "half_rho_cda", "slip_stiff", "axle_share", "brake_max_n", "ret_max_n", "ret_full_mps", "v_top_mps",
            "launch_radps", "idle_radps", "shift_time", "j_w", "peak_nm", "up0", "up_span", "down0", "down_span",
            "reversal_dwell")
# numba folds module-level integers into the compiled kernel as constants
P_DT = 0
P_R = 1
P_ALPHA_LAG = 2
P_K_SHAFT = 3
P_C_SHAFT = 4
P_SPIN0 = 5
P_SPIN1 = 6
P_MU0 = 7
P_MU_SLOPE = 8
P_MU_VREF = 9
P_HALF_RHO_CDA = 10
P_SLIP_STIFF = 11
P_AXLE_SHARE = 12
P_BRAKE_MAX_N = 13
P_RET_MAX_N = 14
P_RET_FULL_MPS = 15
P_V_TOP_MPS = 16
P_LAUNCH_RADPS = 17
P_IDLE_RADPS = 18
P_SHIFT_TIME = 19
P_J_W = 20
P_PEAK_NM = 21
P_UP0 = 22
P_UP_SPAN = 23
P_DOWN0 = 24
P_DOWN_SPAN = 25
P_REVERSAL_DWELL = 26
# effect switches, packed as a boolean vector in this order
_E_NAMES = ("engine_maps", "torque_lag", "driveline_losses", "driveline_compliance", "clutch_shifts", "tyre_slip",
            "speed_dependent_rolling", "wind", "grade")

BLOCK_STEPS = 5000  # the kernel returns to Python this often, to report progress


def simulate(vehicle: VehicleParams, effects: Effects, batch: ScenarioBatch, driver: Driver,
             dt_s: float = 0.01, progress: Callable[[int], None] | None = None,
             engine_torque_scale: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """Run ``batch`` for ``batch.n_steps`` steps of ``dt_s``; returns (n, n_steps) truth arrays.

    ``engine_torque_scale`` (n,): the torque each engine delivers relative to its nominal full-load
    and drag maps (None: 1, every engine on its maps); the driver's feed-forward keeps the nominal maps.
    """
    n, n_steps = batch.n, batch.n_steps
    if engine_torque_scale is None:
        t_scale = np.ones(n)
    else:
        t_scale = np.asarray(engine_torque_scale, dtype=float)
        if t_scale.shape != (n,) or not np.all(np.isfinite(t_scale) & (t_scale > 0)):
            raise ValueError(f"engine_torque_scale: expected {n} finite positive factors, got shape "
                             f"{t_scale.shape} with min {np.min(t_scale) if t_scale.size else 'none'}")
    veh, eng, dl, ty, br = vehicle, vehicle.engine, vehicle.driveline, vehicle.tyres, vehicle.brakes
    ratios = np.asarray(dl.gear_ratios, dtype=float)
    n_fd = dl.final_drive_ratio
    p = np.zeros(len(_P_NAMES))
    p[P_DT] = dt_s
    p[P_R] = ty.wheel_radius_m
    p[P_ALPHA_LAG] = 1.0 - np.exp(-dt_s / eng.torque_lag_s) if effects.torque_lag else 1.0
    p[P_K_SHAFT] = dl.torsional_stiffness_nm_per_rad
    p[P_C_SHAFT] = dl.torsional_damping_nms_per_rad
    p[P_SPIN0] = dl.spin_loss_torque_nm
    p[P_SPIN1] = dl.spin_loss_torque_per_radps
    p[P_MU0] = ty.rolling_coef
    p[P_MU_SLOPE] = ty.rolling_coef_slope_per_mps
    p[P_MU_VREF] = ty.rolling_ref_speed_mps
    p[P_HALF_RHO_CDA] = 0.5 * veh.body.air_density_kgpm3 * veh.body.drag_coef * veh.body.frontal_area_m2
    p[P_SLIP_STIFF] = ty.slip_stiffness
    p[P_AXLE_SHARE] = ty.driven_axle_load_share
    p[P_BRAKE_MAX_N] = br.max_decel_mps2 * veh.body.mass_max_kg
    p[P_RET_MAX_N] = br.retarder_max_force_n
    p[P_RET_FULL_MPS] = br.retarder_full_speed_mps
    p[P_V_TOP_MPS] = veh.body.top_speed_kph / 3.6
    p[P_LAUNCH_RADPS] = dl.launch_speed_rpm / RPM_PER_RADPS
    p[P_IDLE_RADPS] = eng.idle_speed_rpm / RPM_PER_RADPS
    p[P_SHIFT_TIME] = dl.shift_time_s
    p[P_J_W] = dl.inertia_wheels_kgm2
    p[P_PEAK_NM] = eng.peak_torque_nm
    p[P_UP0], p[P_UP_SPAN] = dl.upshift_speed_rpm[0], dl.upshift_speed_rpm[1] - dl.upshift_speed_rpm[0]
    p[P_DOWN0], p[P_DOWN_SPAN] = (dl.downshift_speed_rpm[0],
                                          dl.downshift_speed_rpm[1] - dl.downshift_speed_rpm[0])
    p[P_REVERSAL_DWELL] = dl.shift_reversal_dwell_s
    fx = np.array([getattr(effects, name) for name in _E_NAMES], dtype=np.bool_)
    # per-gear tables: J_1 = (J_t N_g^2 + J_d) N_fd^2 at the wheels; with the clutch open the
    # engine is not part of it
    j1_closed = (dl.inertia_transmission_kgm2 * ratios**2 + dl.inertia_driveshaft_kgm2) * n_fd**2
    j1_open = ((dl.inertia_transmission_kgm2 - eng.inertia_kgm2) * ratios**2 + dl.inertia_driveshaft_kgm2) * n_fd**2
    gear_eff = np.asarray(dl.gear_efficiencies) * dl.final_drive_efficiency
    if not effects.driveline_losses:
        gear_eff = np.ones_like(gear_eff)
    maps = (np.asarray(eng.full_load_speed_rpm, float), np.asarray(eng.full_load_torque_nm, float),
            np.asarray(eng.drag_speed_rpm, float), np.asarray(eng.drag_torque_nm, float))
    mass = np.asarray(batch.mass_kg, dtype=float)
    wind = np.asarray(batch.wind_mps, dtype=float) if effects.wind else np.zeros(n)
    road_end = np.ascontiguousarray(batch.road.end_m, dtype=float)
    road_grade = np.ascontiguousarray(batch.road.grade_rad, dtype=float)
    if not effects.grade:
        road_grade = np.zeros_like(road_grade)
    hold = np.asarray(batch.hold_gear, dtype=np.bool_)
    d: DriverArrays = driver.arrays()

    # state, one entry per scenario
    state_f = np.zeros((_NSF, n))
    state_i = np.zeros((_NSI, n), dtype=np.int64)
    v0 = np.asarray(batch.initial_speed_mps, dtype=float)
    gear0 = np.asarray(batch.initial_gear, dtype=np.int64)
    state_f[_SV] = v0
    state_f[_SOMEGA1] = v0 / ty.wheel_radius_m
    state_i[_SGEAR] = gear0
    state_i[_STARGET] = gear0
    # start in steady driving: torque at the driver's initial pedal, shaft pre-twisted
    rpm0 = np.maximum(v0 / ty.wheel_radius_m * ratios[gear0 - 1] * n_fd * RPM_PER_RADPS, eng.idle_speed_rpm)
    pedal0 = d.initial_pedal_pct
    if effects.engine_maps:
        t0 = pedal0 / 100 * np.interp(rpm0, maps[0], maps[1]) - (1 - pedal0 / 100) * np.interp(rpm0, maps[2], maps[3])
    else:
        t0 = pedal0 / 100 * eng.peak_torque_nm
    t0 = t0 * t_scale
    state_f[_STACT] = t0
    if effects.driveline_compliance:
        state_f[_STWIST] = t0 * ratios[gear0 - 1] * n_fd / dl.torsional_stiffness_nm_per_rad
    state_f[_SPEDAL] = pedal0
    state_f[_STARGETPEDAL] = pedal0
    state_f[_STIMER] = d.first_hold_s
    state_f[_SRATE] = d.first_rate
    state_i[_SPRESSING] = 1

    out = np.empty((len(TRUTH_CHANNELS), n, n_steps))
    for k0 in range(0, n_steps, BLOCK_STEPS):
        k1 = min(k0 + BLOCK_STEPS, n_steps)
        _kernel(k0, k1, p, fx, ratios * n_fd, j1_closed, j1_open, gear_eff, maps[0], maps[1], maps[2], maps[3],
                mass, t_scale, wind, road_end, road_grade, hold, d.kind, d.ramp, d.events, d.target_mps, d.band_mps,
                d.tracking, state_f, state_i, out)
        if progress is not None:
            progress(k1)
    return {name: out[i] for i, name in enumerate(TRUTH_CHANNELS)}


# float state rows
(_SV, _SOMEGA1, _STWIST, _SSLIP, _STACT, _SSHIFTLEFT, _SSHIFTFROM, _SX, _SZ,
 _SPEDAL, _STARGETPEDAL, _STIMER, _SRATE, _SINTEGRAL, _SDWELL) = range(15)
_NSF = 15
# integer state rows (_SLASTSHIFT: +1 after an upshift, -1 after a downshift, 0 before the first)
_SGEAR, _STARGET, _SSEG, _SPRESSING, _SEVENT, _SLASTSHIFT = range(6)
_NSI = 6


@njit(cache=True)
def _clip(x, lo, hi):
    return min(max(x, lo), hi)


@njit(cache=True)
def _interp(x, xp, fp):
    """Linear interpolation in a short increasing table, clamped at the ends (as np.interp)."""
    if x <= xp[0]:
        return fp[0]
    n = xp.shape[0]
    for j in range(1, n):
        if x <= xp[j]:
            w = (x - xp[j - 1]) / (xp[j] - xp[j - 1])
            return fp[j - 1] + w * (fp[j] - fp[j - 1])
    return fp[n - 1]


@njit(cache=True)
def _driver(kind, i, k, t, v, rpm, gear, grade, dt, ramp, events, target_mps, band_mps, trk, mass, tr,
            full_rpm, full_nm, drag_rpm, drag_nm, p, state_f, state_i):
    """One driver step for scenario i: returns (pedal %, brake %, retarder level)."""
    if kind == 0:
        # pedal ramp (thesis 5.2): p0 + (p1 - p0) min(t / T_ramp, 1)
        frac = min(t / ramp[i, 2], 1.0)
        return ramp[i, 0] + (ramp[i, 1] - ramp[i, 0]) * frac, 0.0, 0.0
    if kind == 1:
        # press-and-release held in a speed band (thesis 4.3)
        state_f[_STIMER, i] -= dt
        if state_f[_STIMER, i] <= 0.0:
            state_i[_SPRESSING, i] = 1 - state_i[_SPRESSING, i]
            e = min(state_i[_SEVENT, i], events.shape[1] - 1)
            state_i[_SEVENT, i] = e + 1
            state_f[_STARGETPEDAL, i] = events[i, e, 0] if state_i[_SPRESSING, i] == 1 else events[i, e, 1]
            state_f[_STIMER, i] = events[i, e, 2]
            state_f[_SRATE, i] = events[i, e, 3]
        target = state_f[_STARGETPEDAL, i]
        if v > band_mps[1]:
            target = 0.0
        elif v < band_mps[0]:
            target = max(target, 70.0)
        step = state_f[_SRATE, i] * dt
        state_f[_SPEDAL, i] += _clip(target - state_f[_SPEDAL, i], -step, step)
        return state_f[_SPEDAL, i], 0.0, 0.0
    # speed tracking: look-ahead feed-forward + integral, pedal through the engine map,
    # retarder first and service brake for the rest
    lookahead_steps, ki, lookahead_s = int(trk[0]), trk[1], trk[2]
    n_t = target_mps.shape[1]
    v_now = target_mps[i, min(k, n_t - 1)]
    v_ahead = target_mps[i, min(k + lookahead_steps, n_t - 1)]
    state_f[_SINTEGRAL, i] = _clip(state_f[_SINTEGRAL, i] + (v_now - v) * dt, -5.0, 5.0)
    a_des = (v_ahead - v) / lookahead_s + ki * state_f[_SINTEGRAL, i]
    m = mass[i]
    mu = p[P_MU0] + p[P_MU_SLOPE] * (v - p[P_MU_VREF])
    f_res = p[P_HALF_RHO_CDA] * v * v + m * G_MPS2 * np.sin(grade)
    if v > 0.05:
        f_res += mu * m * G_MPS2 * np.cos(grade)
    f_want = m * a_des * 1.03 + f_res
    ratio = tr[gear - 1]
    r = p[P_R]
    rpm_c = max(rpm, p[P_IDLE_RADPS] * 60.0 / (2.0 * np.pi))
    t_full = _interp(rpm_c, full_rpm, full_nm)
    t_drag = _interp(rpm_c, drag_rpm, drag_nm)
    t_want = f_want * r / ratio / 0.92
    pedal = _clip((t_want + t_drag) / (t_full + t_drag) * 100.0, 0.0, 100.0)
    f_engine_brake = -t_drag * ratio / r
    f_brake_want = max(f_engine_brake - f_want, 0.0)
    stopped = v_now < 0.05 and v < 0.5
    if stopped or f_brake_want > 0.0:
        pedal = 0.0
    ret_avail = p[P_RET_MAX_N] * min(v / p[P_RET_FULL_MPS], 1.0)
    retarder = min(f_brake_want / ret_avail, 1.0) if ret_avail > 1.0 else 0.0
    f_service = max(f_brake_want - retarder * ret_avail, 0.0)
    brake = min(f_service * 100.0 / p[P_BRAKE_MAX_N], 100.0)
    if stopped:
        brake = max(brake, 20.0)
    return pedal, brake, retarder


@njit(cache=True)
def _kernel(k0, k1, p, fx, tr, j1_closed, j1_open, gear_eff, full_rpm, full_nm, drag_rpm, drag_nm,
            mass, t_scale, wind, road_end, road_grade, hold, kind, ramp, events, target_mps, band_mps, trk,
            state_f, state_i, out):
    dt, r = p[P_DT], p[P_R]
    maps_on, lag_on, losses_on, compliance_on, clutch_on, slip_on, sdr_on = fx[0], fx[1], fx[2], fx[3], fx[4], fx[5], fx[6]
    k_sh, c_sh = p[P_K_SHAFT], p[P_C_SHAFT]
    n_gears = tr.shape[0]
    n_seg = road_end.shape[1]
    rpm_per = 60.0 / (2.0 * np.pi)
    for i in range(mass.shape[0]):
        m = mass[i]
        j2 = p[P_J_W] + m * r * r  # J_2: wheels and vehicle at the wheel
        v, omega_1, twist, slip, t_act = (state_f[_SV, i], state_f[_SOMEGA1, i], state_f[_STWIST, i],
                                          state_f[_SSLIP, i], state_f[_STACT, i])
        shift_left, shift_from, x, z = (state_f[_SSHIFTLEFT, i], state_f[_SSHIFTFROM, i], state_f[_SX, i],
                                        state_f[_SZ, i])
        gear, target_gear, seg = state_i[_SGEAR, i], state_i[_STARGET, i], state_i[_SSEG, i]
        dwell_left, last_shift = state_f[_SDWELL, i], state_i[_SLASTSHIFT, i]
        for k in range(k0, k1):
            grade = road_grade[i, seg]
            omega_w = v * (1.0 + slip) / r
            moving = v > 0.05
            # --- clutch and engine speed ---------------------------------------
            n_tot = tr[gear - 1]
            sync = omega_1 * n_tot
            shifting = shift_left > 0.0
            launching = (not shifting) and gear == 1 and sync < p[P_LAUNCH_RADPS]
            closed = not (shifting or launching)
            if closed:
                omega_e = sync
            elif launching:
                omega_e = max(p[P_LAUNCH_RADPS], p[P_IDLE_RADPS])
            else:
                # engine speed ramps from the old to the new gear's synchronous speed
                frac = _clip(1.0 - shift_left / p[P_SHIFT_TIME], 0.0, 1.0)
                omega_e = max((1.0 - frac) * shift_from + frac * omega_1 * tr[target_gear - 1], p[P_IDLE_RADPS])
            rpm = omega_e * rpm_per
            pedal, brake, retarder = _driver(kind, i, k, k * dt, v, rpm, gear, grade, dt, ramp, events, target_mps,
                                             band_mps, trk, mass, tr, full_rpm, full_nm, drag_rpm, drag_nm, p,
                                             state_f, state_i)
            pedal = _clip(pedal, 0.0, 100.0)
            brake = _clip(brake, 0.0, 100.0)
            retarder = _clip(retarder, 0.0, 1.0)
            # --- engine torque: T = p T_full(w) - (1 - p) T_drag(w), road-speed limiter ------
            limiter = _clip((p[P_V_TOP_MPS] - v) * 1.8, 0.0, 1.0)  # fades over the last 2 km/h
            pe = pedal * limiter / 100.0
            if maps_on:
                t_dem = pe * _interp(rpm, full_rpm, full_nm) - (1.0 - pe) * _interp(rpm, drag_rpm, drag_nm)
            else:
                t_dem = pe * p[P_PEAK_NM]
            t_dem *= t_scale[i]  # an engine off its nominal maps (Effects.engine_torque_spread)
            t_act = t_act + (p[P_ALPHA_LAG] if lag_on else 1.0) * (t_dem - t_act)
            # --- torque into the driveline, at the wheels ------------------------------
            if losses_on:
                t_gb = t_act - (p[P_SPIN0] + p[P_SPIN1] * omega_e)
                eta = gear_eff[gear - 1]
                t_in = n_tot * t_gb * (eta if t_gb >= 0.0 else 1.0 / eta)
            else:
                t_in = n_tot * t_act
            if not closed:
                # a slipping launch clutch passes the engine's positive torque; a shift passes nothing
                t_in = max(t_in, 0.0) if (launching and pedal > 0.0) else 0.0
            # --- road loads, thesis eqs. 3.35-3.37 --------------------------------------
            mu = p[P_MU0] + (p[P_MU_SLOPE] * (v - p[P_MU_VREF]) if sdr_on else 0.0)
            v_air = v + wind[i]
            f_aero = p[P_HALF_RHO_CDA] * v_air * abs(v_air)
            f_roll = mu * m * G_MPS2 * np.cos(grade)
            f_grade = m * G_MPS2 * np.sin(grade)
            ret_avail = p[P_RET_MAX_N] * min(v / p[P_RET_FULL_MPS], 1.0)
            f_brake = brake * p[P_BRAKE_MAX_N] / 100.0 + retarder * ret_avail
            f_res = f_aero + f_grade
            if moving:  # rolling resistance and brakes act on a moving vehicle only
                f_res += f_roll + f_brake
            # --- driveline and vehicle dynamics ------------------------------------------
            j1 = j1_closed[gear - 1] if closed else j1_open[gear - 1]
            if compliance_on:
                # backward Euler on the spring-damper between J_1 and J_2:
                # u' = u + dt (T_in/J_1 + r F/J_2 - (k phi' + c u')/J*),  phi' = phi + dt u'
                j_star = 1.0 / (1.0 / j1 + 1.0 / j2)
                u = omega_1 - omega_w
                b = t_in / j1 + r * f_res / j2
                u_new = (u + dt * b - dt * k_sh * twist / j_star) / (1.0 + dt * c_sh / j_star + dt * dt * k_sh / j_star)
                twist_new = twist + dt * u_new
                t_shaft = k_sh * twist_new + c_sh * u_new
                omega_1_new = omega_1 + dt * (t_in - t_shaft) / j1
                accel = r * (t_shaft - r * f_res) / j2
            else:
                # rigid: (J_1 + J_2) a / r = T_in - r F_res
                accel = r * (t_in - r * f_res) / (j1 + j2)
                t_shaft = j2 * accel / r + r * f_res
                twist_new = twist
                omega_1_new = 0.0
            v_new = v + dt * accel
            stopped = v_new < 0.0
            if stopped:
                # brakes and rolling resistance hold the vehicle, they do not reverse it
                v_new = 0.0
                accel = -v / dt
            # tyre slip, quasi-static: s = F_x / (C_x F_z,driven)
            if slip_on:
                f_z = p[P_AXLE_SHARE] * m * G_MPS2 * np.cos(grade)
                slip_new = _clip(t_shaft / r / (p[P_SLIP_STIFF] * f_z), -0.2, 0.2)
            else:
                slip_new = slip
            if not compliance_on:
                omega_1_new = v_new * (1.0 + slip_new) / r
            elif stopped:
                omega_1_new = max(omega_1_new, 0.0)
            # --- log step k ----------------------------------------------------------------
            out[0, i, k] = v
            out[1, i, k] = accel
            out[2, i, k] = omega_w
            out[3, i, k] = omega_e
            out[4, i, k] = n_tot * (omega_1_new - omega_1) / dt if closed else 0.0
            out[5, i, k] = t_act
            out[6, i, k] = t_in
            out[7, i, k] = t_shaft
            # thesis eq. 3.39: J_w dw/dt = T_wheel - F_traction r
            out[8, i, k] = t_shaft / r - p[P_J_W] * accel / (r * r)
            out[9, i, k] = f_aero
            out[10, i, k] = f_roll if moving else 0.0
            out[11, i, k] = f_grade
            out[12, i, k] = f_brake if moving else 0.0
            out[13, i, k] = slip
            out[14, i, k] = twist
            out[15, i, k] = grade
            out[16, i, k] = z
            out[17, i, k] = x
            out[18, i, k] = mu
            out[19, i, k] = wind[i]
            out[20, i, k] = pedal
            out[21, i, k] = brake
            out[22, i, k] = retarder
            out[23, i, k] = gear
            out[24, i, k] = 1.0 if closed else 0.0
            # --- advance ----------------------------------------------------------------------
            dx = 0.5 * (v + v_new) * dt
            x += dx
            z += dx * np.sin(grade)
            while seg < n_seg - 1 and x > road_end[i, seg]:
                seg += 1
            v, omega_1, twist, slip = v_new, omega_1_new, twist_new, slip_new
            dwell_left = max(dwell_left - dt, 0.0)
            if shifting:
                shift_left = max(shift_left - dt, 0.0)
                if shift_left <= 0.0:
                    gear = target_gear
                    dwell_left = p[P_REVERSAL_DWELL]
            elif closed and not hold[i]:
                # pedal-dependent shift points, one gear at a time
                pf = pedal / 100.0
                up = p[P_UP0] + p[P_UP_SPAN] * pf
                down = p[P_DOWN0] + p[P_DOWN_SPAN] * pf
                # Anti-hunting: no shift back against the last one for shift_reversal_dwell_s after it
                # (a driver who floors the pedal during an upshift's torque gap raises the downshift
                # point above the new gear's engine speed), unless the engine is below idle.
                up_ok = last_shift >= 0 or dwell_left <= 0.0
                down_ok = last_shift <= 0 or dwell_left <= 0.0 or rpm < p[P_IDLE_RADPS] * rpm_per
                new_gear = gear
                if gear < n_gears and up_ok and rpm > up and rpm * tr[gear] / tr[gear - 1] > down + 100.0:
                    new_gear = gear + 1
                elif gear > 1 and down_ok and rpm < down:
                    new_gear = gear - 1
                if new_gear != gear:
                    last_shift = 1 if new_gear > gear else -1
                    if clutch_on:
                        target_gear = new_gear
                        shift_from = omega_e
                        shift_left = p[P_SHIFT_TIME]
                    else:
                        gear = new_gear
                        target_gear = new_gear
                        dwell_left = p[P_REVERSAL_DWELL]
        state_f[_SV, i], state_f[_SOMEGA1, i], state_f[_STWIST, i] = v, omega_1, twist
        state_f[_SSLIP, i], state_f[_STACT, i] = slip, t_act
        state_f[_SSHIFTLEFT, i], state_f[_SSHIFTFROM, i], state_f[_SX, i], state_f[_SZ, i] = shift_left, shift_from, x, z
        state_i[_SGEAR, i], state_i[_STARGET, i], state_i[_SSEG, i] = gear, target_gear, seg
        state_f[_SDWELL, i], state_i[_SLASTSHIFT, i] = dwell_left, last_shift
