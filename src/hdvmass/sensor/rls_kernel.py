"""Compiled one-sample step of the RLS virtual sensor: regressors, selection, RLS, uncertainty.

A Python-level step of :mod:`hdvmass.estimation.rls` costs tens of
microseconds per sample in NumPy call overhead, which is what a time loop over
one vehicle pays; this numba kernel does the same arithmetic, in the same
order, for one vehicle and one sample in a few hundred nanoseconds. It is the
scalar, single-scenario twin of

* :func:`hdvmass.estimation.regressors.compute_regressors` (eq. 3.41, 3.35,
  4.1) in the interior of a record, where the Savitzky-Golay derivative is a
  plain dot product with the filter's coefficients;
* :class:`hdvmass.dataprep.prepare.Criteria` (thesis 4.3 selection);
* the four variants of :mod:`hdvmass.estimation.rls` (sliding window with
  Neumaier-compensated running sums, constant forgetting, exponential
  resetting, Vahidi's two factors);

and tests hold it to the batch path (:mod:`hdvmass.sensor.batch`), which
calls those library functions on the whole log, to 1e-9 relative.

Delay: the derivative at sample j needs samples up to j + h (h = half the
derivative window), so after sample k the kernel has processed the
regressor of sample j = k - h. Samples j < h (no full window behind them)
enter the RLS as phi = y = 0, like every sample outside the selection.

Layout (all float64, owned by :class:`hdvmass.sensor.streaming.RlsStream`):

* ``raw``  (L, N_RAW): ring of the last L = 2h + 1 raw samples;
* ``ring`` (N_w, 2): the sliding window's products phi^2, phi y;
* ``st``   (N_ST,): scalars below (S_*);
* ``cfg``  (N_CFG,): constants below (C_*); ``tab`` (n_gears, 3): per gear
  N_g N_fd, J_eq, eta;
* with the slip correction, a second ``raw, ring, st`` for the uncorrected
  RLS and the rings of :func:`slip_step`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

# raw sample channels
R_SPEED, R_TORQUE, R_OMEGA, R_GEAR, R_CLUTCH, R_BRAKE, R_GRADE, R_ACCEL, R_WIND, R_PEDAL, R_BAD = range(11)
N_RAW = 11

# state slots
(S_K, S_FED, S_TH, S_P, S_SUM0, S_SUM1, S_CMP0, S_CMP1, S_TH2, S_P2, S_RES, S_NRES,
 S_STD_STAT, S_SEEN, S_LAST_USABLE,
 # the pooled fit (hdvmass.sensor.pooled): its sums, the stopped samples in a row, the held estimate
 S_PS1, S_PSP, S_PSPP, S_PSY, S_PSPY, S_PSYY, S_STOPPED, S_PMASS, S_PSTAT, S_PSEEN, S_PCURRENT,
 # eq. 3.41's traction force of the last regressor sample (NaN where no gear is engaged or it was not computed),
 # and the phi it entered the RLS with (0 where it was not used)
 S_FTR, S_PHI) = range(28)
N_ST = 28

# config slots
(C_VARIANT, C_H, C_NW, C_R, C_TH0, C_W, C_LAM, C_PMAX, C_RESET, C_LAM2, C_R2, C_TH20, C_PMAX2,
 C_THMIN, C_THMAX, C_LAMRES, C_CORR, C_GAIN, C_PRIOR_STD, C_REL, C_KAERO, C_MU, C_R_WHEEL,
 C_EFF, C_ACC_SRC, C_USE_WIND, C_HAS_CLUTCH, C_HAS_BRAKE, C_CRIT_GEAR, C_V_LO, C_V_HI,
 C_CRIT_CLUTCH, C_CRIT_BRAKE, C_N_GEARS, C_MIN_PHI, C_EXCL_PEDAL, C_MU_SLOPE, C_V_REF, C_TQ_SHIFT,
 C_TQ_FRAC,
 # the pooled fit: on (1) or off (0), standstill samples, minimum samples, unmodelled relative std,
 # standstill speed, phi's scale; the offset correction of the one-parameter RLS: on (1) or off (0), its prior std
 C_POOLED, C_NSTILL, C_PMIN, C_MODEL, C_STILL_V, C_PHI_SCALE, C_OFFSET, C_OFFSET_PRIOR,
 # the slip correction (hdvmass.sensor.slip): slip stiffness C_x times the driven axle's load share, s's bound
 C_SLIP_K, C_SLIP_MAX) = range(50)
N_CFG = 50

SLIDING_WINDOW, CONSTANT_FORGETTING, EXPONENTIAL_RESETTING, VAHIDI = 0, 1, 2, 3
from hdvmass.physics.vehicle import G_MPS2  # noqa: E402  (the regressors' gravity)


@njit(cache=True)
def guard_sample(sample: np.ndarray, last: np.ndarray, lo: np.ndarray, hi: np.ndarray, drop: np.ndarray) -> None:
    """Flags ``sample`` (N_RAW,) unusable (``sample[R_BAD]`` = 1) where a channel is NaN/inf, outside
    [lo, hi] (the vehicle's physical bounds, :func:`hdvmass.sensor.log_check.sample_bounds`), a gear or
    clutch flag that is not whole, or a speed / engine speed at exactly 0 that fell there by more than
    ``drop`` (speed, omega) from the last good value (a dropout, which lasts while the value stays 0):
    the last good value stands in for each bad channel. ``last`` becomes the sample as used."""
    bad = False
    for i in range(R_BAD):
        x = sample[i]
        ok = lo[i] <= x <= hi[i]   # False for NaN
        if ok and (i == R_GEAR or i == R_CLUTCH) and x != math.floor(x):
            ok = False
        if ok and x == 0.0 and (i == R_SPEED or i == R_OMEGA):
            ok = abs(last[i]) <= (drop[0] if i == R_SPEED else drop[1])
        if not ok:
            sample[i] = last[i]
            bad = True
    sample[R_BAD] = 1.0 if bad else 0.0
    last[:] = sample


@njit(cache=True)
def _neumaier(s: float, c: float, x: float) -> tuple[float, float]:
    # the same compensated sum as rls._neumaier_add, one channel
    t = s + x
    if abs(s) >= abs(x):
        err = (s - t) + x
    else:
        err = (x - t) + s
    return t, c + err


@njit(cache=True)
def init_state(st: np.ndarray, cfg: np.ndarray) -> None:
    st[:] = 0.0
    st[S_TH] = cfg[C_TH0]
    v = int(cfg[C_VARIANT])
    if v == EXPONENTIAL_RESETTING:
        st[S_P] = cfg[C_R]  # information h = R
    else:
        st[S_P] = 1.0 / cfg[C_R]
    st[S_TH2] = cfg[C_TH20]
    st[S_P2] = 1.0 / cfg[C_R2]
    st[S_STD_STAT] = -1.0  # no usable sample yet


@njit(cache=True)
def _rls_step(st: np.ndarray, ring: np.ndarray, cfg: np.ndarray, phi: float, y: float,
              used: bool) -> tuple[float, bool]:
    """One RLS update with (phi, y); returns (P of theta_1, estimate held)."""
    v = int(cfg[C_VARIANT])
    th = st[S_TH]
    if v == SLIDING_WINDOW:
        n_w = int(cfg[C_NW])
        n_seen = int(st[S_FED])
        new0 = phi * phi
        new1 = phi * y
        slot = n_seen % n_w
        s0, c0 = _neumaier(st[S_SUM0], st[S_CMP0], new0)
        s1, c1 = _neumaier(st[S_SUM1], st[S_CMP1], new1)
        if n_seen >= n_w:
            # eq. 3.25: the sample k - N leaves the window
            s0, c0 = _neumaier(s0, c0, -ring[slot, 0])
            s1, c1 = _neumaier(s1, c1, -ring[slot, 1])
        ring[slot, 0] = new0
        ring[slot, 1] = new1
        st[S_SUM0], st[S_SUM1], st[S_CMP0], st[S_CMP1] = s0, s1, c0, c1
        t0 = s0 + c0
        t1 = s1 + c1
        r = cfg[C_R]
        # scalar eq. 3.25 as 3.9: theta = (sum phi y + R theta0) / (sum phi^2 + R)
        p_s = 1.0 / (max(t0, 0.0) + r)
        theta = (t1 + r * cfg[C_TH0]) * p_s
        weight = 1.0 - r * p_s
        held = not (weight >= cfg[C_W])
        if not held:
            st[S_TH] = theta
        st[S_P] = p_s
        return p_s, held
    if v == CONSTANT_FORGETTING:
        p = st[S_P]
        p_phi = p * phi
        den = phi * p_phi + cfg[C_LAM]  # lambda + phi P phi
        gain = p_phi / den  # eq. 3.23
        e = y - phi * th
        st[S_TH] = th + gain * e  # eq. 3.12
        p = min(p / den, cfg[C_PMAX])  # eq. 3.22, covariance bound
        st[S_P] = p
        return p, False
    if v == EXPONENTIAL_RESETTING:
        h = st[S_P] * cfg[C_LAM]
        h = h + cfg[C_RESET]
        h = h + phi * phi  # eq. 3.27
        p = 1.0 / h
        e = y - phi * th
        st[S_TH] = th + (p * phi) * e  # eq. 3.12 with K = P_k phi_k
        st[S_P] = h
        return p, False
    # Vahidi two-factor: phi = (phi, -g) when used, (0, 0) otherwise; y kinematic
    phi2 = -G_MPS2 if used else 0.0
    pl1 = st[S_P] * (1.0 / cfg[C_LAM])
    pl2 = st[S_P2] * (1.0 / cfg[C_LAM2])
    a1 = phi * phi * pl1
    a2 = phi2 * phi2 * pl2
    den = 1.0 + a1 + a2
    e = y - phi * th - phi2 * st[S_TH2]
    st[S_TH] = th + (pl1 * phi / den) * e
    st[S_TH2] = st[S_TH2] + (pl2 * phi2 / den) * e
    st[S_P] = min(pl1 * (den - a1) / den, cfg[C_PMAX])
    st[S_P2] = min(pl2 * (den - a2) / den, cfg[C_PMAX2])
    return st[S_P], False


@njit(cache=True)
def _pooled_sums(st: np.ndarray, cfg: np.ndarray, phi: float, y: float, usable: bool, speed: float) -> None:
    """Sample j into the pooled sums, as hdvmass.sensor.pooled.pooled_sums: they restart when a standstill
    reaches C_NSTILL samples ("current" falls there and rises with the next valid fit)."""
    if speed < cfg[C_STILL_V]:
        st[S_STOPPED] += 1.0
        if st[S_STOPPED] == cfg[C_NSTILL]:
            for i in range(S_PS1, S_PSYY + 1):
                st[i] = 0.0
            st[S_PCURRENT] = 0.0
    else:
        st[S_STOPPED] = 0.0
    if usable:
        p = phi / cfg[C_PHI_SCALE]
        st[S_PS1] += 1.0
        st[S_PSP] += p
        st[S_PSPP] += p * p
        st[S_PSY] += y
        st[S_PSPY] += p * y
        st[S_PSYY] += y * y


@njit(cache=True)
def _offset(st: np.ndarray, cfg: np.ndarray) -> float:
    """theta_2 with its prior from the pooled sums, the expressions of hdvmass.sensor.pooled.offset_from_sums."""
    s1, sp, spp, sy, spy, syy = st[S_PS1], st[S_PSP], st[S_PSPP], st[S_PSY], st[S_PSPY], st[S_PSYY]
    if s1 < cfg[C_PMIN] or not spp > 0.0:
        return 0.0
    var0 = max(syy - spy * spy / spp, 0.0) / max(s1 - 1.0, 1.0)
    lam = cfg[C_CORR] * var0 / (cfg[C_OFFSET_PRIOR] * cfg[C_OFFSET_PRIOR])
    d = spp * (s1 + lam) - sp * sp
    if not d > 0.0:
        return 0.0
    th2 = (spp * sy - sp * spy) / d
    return th2 if math.isfinite(th2) else 0.0


@njit(cache=True)
def _pooled_step(st: np.ndarray, cfg: np.ndarray) -> None:
    """The pooled fit after regressor sample j (its sums already hold j), as
    hdvmass.sensor.pooled.pooled_fit and hdvmass.sensor.batch.pooled_core: the estimate holds the last valid
    fit."""
    s1, sp, spp, sy, spy = st[S_PS1], st[S_PSP], st[S_PSPP], st[S_PSY], st[S_PSPY]
    d = s1 * spp - sp * sp
    if s1 < cfg[C_PMIN] or not d > 0.0:
        return
    # the expressions of hdvmass.sensor.pooled._solve
    th1 = (s1 * spy - sp * sy) / d
    th2 = (spp * sy - sp * spy) / d
    rss = max(st[S_PSYY] - th1 * spy - th2 * sy, 0.0)
    var1 = rss / (s1 - 2.0) * s1 / d * cfg[C_CORR]
    if not th1 > 0.0 or not math.isfinite(var1):
        return
    m = cfg[C_PHI_SCALE] / th1
    st[S_PMASS] = m
    st[S_PSTAT] = m * m / cfg[C_PHI_SCALE] * math.sqrt(var1)
    st[S_PSEEN] = 1.0
    st[S_PCURRENT] = 1.0


@njit(cache=True)
def step(st: np.ndarray, raw: np.ndarray, ring: np.ndarray, cfg: np.ndarray, tab: np.ndarray,
         coef: np.ndarray, sample: np.ndarray, y_corr: float, corr_ok: bool) -> tuple[float, float, float, bool]:
    """Push one raw sample; returns (mass_kg, mass_std_kg, statistical std_kg, reliable) after it.

    ``y_corr`` [m/s^2] is taken off the acceleration (and so y) of the regressor sample this step processes,
    which enters the RLS only if ``corr_ok`` (the slip correction, :func:`slip_step`; 0.0 and True
    otherwise)."""
    h = int(cfg[C_H])
    n_l = 2 * h + 1
    k = int(st[S_K])
    slot = k % n_l
    for c in range(N_RAW):
        raw[slot, c] = sample[c]
    st[S_K] = k + 1
    if k >= h:
        j_slot = (k - h) % n_l
        usable = False
        phi = 0.0
        y = 0.0
        vahidi_y = 0.0
        st[S_FTR] = math.nan
        if k >= 2 * h:
            # the derivative window of sample j = k - h is complete and inside the record
            bad = False
            for i in range(n_l):
                if raw[i, R_BAD] != 0.0:
                    bad = True
            if not bad:
                d_omega = 0.0
                d_speed = 0.0
                for i in range(n_l):
                    s_i = (k - 2 * h + i) % n_l
                    d_omega += coef[i] * raw[s_i, R_OMEGA]
                    d_speed += coef[i] * raw[s_i, R_SPEED]
                speed = raw[j_slot, R_SPEED]
                gear = int(raw[j_slot, R_GEAR])
                n_gears = int(cfg[C_N_GEARS])
                engaged = gear >= 1 and gear <= n_gears
                if cfg[C_HAS_CLUTCH] != 0.0:
                    engaged = engaged and raw[j_slot, R_CLUTCH] != 0.0
                g_idx = min(max(gear, 1), n_gears) - 1
                # eq. 3.41: F_traction = N_g N_fd (T_eng - J_eq dw_eng/dt) / r_wheel
                # the torque of sample j is reported d + f samples later (RegressorConfig.torque_latency_s),
                # as aligned_torque interpolates it
                d_tq = int(cfg[C_TQ_SHIFT])
                f_tq = cfg[C_TQ_FRAC]
                torque = raw[(k - h + d_tq) % n_l, R_TORQUE]
                if f_tq != 0.0:
                    torque = (1.0 - f_tq) * torque + f_tq * raw[(k - h + d_tq + 1) % n_l, R_TORQUE]
                t_net = torque - tab[g_idx, 1] * d_omega
                if cfg[C_EFF] != 0.0:
                    eta = tab[g_idx, 2]
                    t_net = t_net * (eta if t_net >= 0.0 else 1.0 / eta)
                f_tr = tab[g_idx, 0] * t_net / cfg[C_R_WHEEL]
                if engaged:
                    st[S_FTR] = f_tr
                v_air = speed + raw[j_slot, R_WIND] if cfg[C_USE_WIND] != 0.0 else speed
                f_aero = cfg[C_KAERO] * v_air * abs(v_air)  # eq. 3.35
                grade = raw[j_slot, R_GRADE]
                # mu(v) g, as rolling_coef(vehicle, v) * G_MPS2
                mu_g = (cfg[C_MU] + cfg[C_MU_SLOPE] * (speed - cfg[C_V_REF])) * G_MPS2
                if cfg[C_ACC_SRC] != 0.0:
                    a = raw[j_slot, R_ACCEL]
                    yy = a + mu_g * math.cos(grade)
                else:
                    a = d_speed
                    yy = a + mu_g * math.cos(grade) + G_MPS2 * math.sin(grade)
                    if y_corr != 0.0:
                        # the same order of operations as hdvmass.sensor.batch.slip_corrected
                        yy = yy - y_corr
                        a = a - y_corr
                ph = f_tr - f_aero
                valid = engaged and corr_ok and math.isfinite(ph) and math.isfinite(yy)
                if cfg[C_EXCL_PEDAL] != 0.0:
                    # RegressorConfig.exclude_pedal_released: an auxiliary brake may act unseen
                    valid = valid and raw[j_slot, R_PEDAL] > 0.0
                # thesis 4.3 selection criteria
                ok = valid
                if cfg[C_CRIT_CLUTCH] != 0.0 and cfg[C_HAS_CLUTCH] != 0.0:
                    ok = ok and raw[j_slot, R_CLUTCH] != 0.0
                if cfg[C_CRIT_GEAR] > 0.0:
                    ok = ok and gear == int(cfg[C_CRIT_GEAR])
                v_kph = speed * 3.6
                ok = ok and v_kph >= cfg[C_V_LO] and v_kph <= cfg[C_V_HI]
                if cfg[C_CRIT_BRAKE] != 0.0 and cfg[C_HAS_BRAKE] != 0.0:
                    ok = ok and raw[j_slot, R_BRAKE] <= 0.0
                # driving, not coasting or engine braking (RlsSensorConfig.min_net_force_n)
                ok = ok and ph >= cfg[C_MIN_PHI]
                if ok:
                    usable = True
                    phi = ph
                    y = yy
                    vahidi_y = a
        pooling = cfg[C_POOLED] != 0.0 or cfg[C_OFFSET] != 0.0
        if pooling:
            # a gap counts as stopped: a run of them as long as the standstill may hide one (a load change)
            still_v = 0.0 if raw[j_slot, R_BAD] != 0.0 else raw[j_slot, R_SPEED]
            _pooled_sums(st, cfg, phi, y, usable, still_v)
        if usable:
            v = int(cfg[C_VARIANT])
            if v == VAHIDI:
                y_used = vahidi_y
                e = y_used - phi * st[S_TH] - (-G_MPS2) * st[S_TH2]
            else:
                # RlsSensorConfig.offset "pooled": y - theta_2 of the pooled fit up to this sample
                y_used = y - _offset(st, cfg) if cfg[C_OFFSET] != 0.0 else y
                e = y_used - phi * st[S_TH]
            # residual variance: exponentially weighted mean of the a-priori errors of used samples
            st[S_RES] = st[S_RES] * cfg[C_LAMRES] + e * e
            st[S_NRES] = st[S_NRES] * cfg[C_LAMRES] + 1.0
            p1, held = _rls_step(st, ring, cfg, phi, y_used, True)
        else:
            st[S_RES] = st[S_RES] * cfg[C_LAMRES]
            st[S_NRES] = st[S_NRES] * cfg[C_LAMRES]
            p1, held = _rls_step(st, ring, cfg, 0.0, 0.0, False)
        st[S_FED] += 1.0
        theta = min(max(st[S_TH], cfg[C_THMIN]), cfg[C_THMAX])
        m = 1.0 / theta
        if usable and not held:
            # Var(theta) = sigma^2 P c (c: samples per independent residual); dm/dtheta = -m^2
            var_th = st[S_RES] / st[S_NRES] * p1 * cfg[C_CORR]
            st[S_STD_STAT] = m * m * math.sqrt(var_th)
            st[S_SEEN] = 1.0
        st[S_LAST_USABLE] = 1.0 if usable else 0.0
        st[S_PHI] = phi
        if cfg[C_POOLED] != 0.0:
            _pooled_step(st, cfg)
    return output(st, cfg)


@njit(cache=True)
def output(st: np.ndarray, cfg: np.ndarray) -> tuple[float, float, float, bool]:
    """(mass_kg, mass_std_kg, statistical std_kg, reliable) of the state ``st``."""
    if cfg[C_POOLED] != 0.0:
        if st[S_PSEEN] == 0.0:
            theta0 = min(max(cfg[C_TH0], cfg[C_THMIN]), cfg[C_THMAX])
            return 1.0 / theta0, cfg[C_PRIOR_STD], cfg[C_PRIOR_STD], False
        m = st[S_PMASS]
        s_stat = st[S_PSTAT]
        std = math.sqrt(s_stat * s_stat + (m * cfg[C_GAIN]) ** 2 + (m * cfg[C_MODEL]) ** 2)
        return m, std, s_stat, st[S_PCURRENT] != 0.0 and s_stat <= cfg[C_REL] * m
    theta = min(max(st[S_TH], cfg[C_THMIN]), cfg[C_THMAX])
    m = 1.0 / theta
    if st[S_SEEN] == 0.0:
        return m, cfg[C_PRIOR_STD], cfg[C_PRIOR_STD], False
    s_stat = st[S_STD_STAT]
    s_gain = m * cfg[C_GAIN]
    std = math.sqrt(s_stat * s_stat + s_gain * s_gain)
    reliable = s_stat <= cfg[C_REL] * m
    return m, std, s_stat, reliable


@njit(cache=True)
def slip_step(st: np.ndarray, raw: np.ndarray, ring: np.ndarray, st_c: np.ndarray, raw_c: np.ndarray,
              ring_c: np.ndarray, x_ring: np.ndarray, bad_ring: np.ndarray, delay: np.ndarray, cfg: np.ndarray,
              tab: np.ndarray, coef: np.ndarray, sample: np.ndarray) -> tuple[float, float, float, bool]:
    """Push one raw sample through the RLS with the wheels' slip taken off its acceleration
    (RlsSensorConfig.slip_correction), as hdvmass.sensor.batch.slip_corrected does over a log.

    ``st, raw, ring``: the uncorrected RLS, whose mass models the slip; ``st_c, raw_c, ring_c``: the corrected
    one, fed each raw sample h steps late, so that after sample k it processes the regressor sample
    j = k - 2h, whose correction differentiates x = v_w s / (1 + s) over j +- h, each x needing the force
    and the uncorrected mass of its own sample (known h samples after it). ``x_ring`` (2h + 1,): x of the
    samples k - 3h .. k - h; ``bad_ring`` (4h + 1,): the masked flags of the raw samples k - 4h .. k, none of
    which may be set for j to enter; ``delay`` (h + 1, N_RAW): the raw samples k - h .. k. Returns the
    corrected RLS's output."""
    h = int(cfg[C_H])
    n_l = 2 * h + 1
    n_bad = 4 * h + 1
    k = int(st[S_K])
    step(st, raw, ring, cfg, tab, coef, sample, 0.0, True)
    bad_ring[k % n_bad] = sample[R_BAD]
    for c in range(N_RAW):
        delay[k % (h + 1), c] = sample[c]
    if k < h:
        return output(st_c, cfg)
    # x of the regressor sample i = k - h that the uncorrected RLS just processed (NaN without a force)
    i_slot = (k - h) % n_l
    f = st[S_FTR]
    x = math.nan
    if math.isfinite(f):
        m = 1.0 / min(max(st[S_TH], cfg[C_THMIN]), cfg[C_THMAX])
        # s = F_x / (C_x share m g cos(gamma)), hdvmass.sensor.slip.modelled_slip
        f_z = cfg[C_SLIP_K] * m * G_MPS2 * math.cos(raw[i_slot, R_GRADE])
        s = min(max(f / f_z, -cfg[C_SLIP_MAX]), cfg[C_SLIP_MAX])
        x = raw[i_slot, R_SPEED] * s / (1.0 + s)
    x_ring[(k - h) % n_l] = x
    j = k - 2 * h
    d = 0.0
    ok = False
    if j >= 2 * h:
        # d(v_w s / (1 + s))/dt at j: the Savitzky-Golay derivative over j - h .. j + h
        for c in range(n_l):
            d += coef[c] * x_ring[(j - h + c) % n_l]
        ok = math.isfinite(d)
        for c in range(n_bad):
            if bad_ring[c] != 0.0:
                ok = False
    return step(st_c, raw_c, ring_c, cfg, tab, coef, delay[(k - h) % (h + 1)], d if ok else 0.0, ok)
