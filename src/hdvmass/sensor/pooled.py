"""The RLS sensor's pooled update (``--method rls --update pooled``): one least-squares fit with a constant
term over every selected sample since the vehicle last stood long enough to be loaded.

Why. The sliding-window RLS (eq. 4.1) sees two minutes of driving at a time,
and a constant error in the force balance - the ECU torque's offset
(``sensors.engine_torque_nm.bias_std``), a rolling-resistance coefficient that
is not the modelled one - enters the one-parameter fit y = phi / m as a mass
error that no averaging of its estimates removes: on simulated
press-and-release logs the one-parameter fit over a whole log still spread by
1.07 % once the torque gain was taken out, against 0.25 % with the constant
term (benchmarks/pooled_bias_sources.py). A second, constant parameter takes
it up (the same idea as the grade parameter of Vahidi et al. 2005, with the
grade here known from the map):

    y_j = theta_1 phi_j + theta_2,    theta_1 = 1 / m,

with phi and y of eq. 4.1, theta_2 [m/s^2] the constant force error per unit
mass. The mass of a truck changes only while it stands (loading), so the fit
pools every selected sample of a drive; a standstill of at least
``standstill_s`` starts a new fit. Pooling needs the spread of phi that
identifies the constant term: the sensor runs it on the thesis selection with
the accelerator pressed and without the drive-force selection
(``RlsSensorConfig.min_net_force_n``).

    S = sum over the pooled samples of [1, phi, phi^2, y, phi y, y^2]
    D = S_1 S_pp - S_p^2
    theta_1 = (S_1 S_py - S_p S_y) / D,   theta_2 = (S_pp S_y - S_p S_py) / D
    RSS = S_yy - theta_1 S_py - theta_2 S_y,   sigma^2 = RSS / (n - 2)
    Var(theta_1) = sigma^2 S_1 / D * c     (c: samples per independent residual)

:func:`pooled_fit` is the batch form over a whole log; the streaming RLS
(``hdvmass.sensor.streaming.RlsStream``) adds the same sums one sample at a
time in its compiled kernel (``hdvmass.sensor.rls_kernel._pooled_step``).

The same sums give the supervised RLS its offset correction
(``RlsSensorConfig.offset = "pooled"``, :func:`offset_from_sums`): theta_2,
shrunk towards 0 by a prior while the spread of phi cannot yet tell it from
the slope, is taken off y before each sample enters the one-parameter RLS,
which then tracks the mass with eq. 4.1's constant force error removed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

# below this speed the vehicle stands (m/s); a standstill of standstill_s may have changed the load
STANDSTILL_MPS = 0.5
# phi enters the sums in units of PHI_SCALE_N (about 1 at truck forces), which keeps S_1 S_pp - S_p^2 well
# away from the cancellation of adding 1e9 N^2 terms
PHI_SCALE_N = 1.0e4
N_SUMS = 6  # 1, phi, phi^2, y, phi y, y^2 (the kernel's S_PS1 .. S_PSYY, in this order)


@dataclass(frozen=True)
class PooledFitResult:
    """At every regressor sample j, shaped (T,): the fit over the pooled samples up to j."""

    mass_kg: np.ndarray       # 1 / theta_1 where ``valid``, NaN elsewhere
    std_stat_kg: np.ndarray   # m^2 sqrt(Var(theta_1)) where ``valid``, NaN elsewhere
    valid: np.ndarray         # enough pooled samples in the current fit, a positive theta_1
    restart: np.ndarray       # a standstill of standstill_s completes here: the fit starts again


def _solve(s: np.ndarray, min_samples: int, corr_samples: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(mass_kg, std_stat_kg, valid) from sums ``s`` (..., 6) of the scaled samples."""
    s1, sp, spp, sy, spy, syy = (s[..., i] for i in range(N_SUMS))
    d = s1 * spp - sp * sp
    with np.errstate(invalid="ignore", divide="ignore"):
        th1 = (s1 * spy - sp * sy) / d
        th2 = (spp * sy - sp * spy) / d
        rss = np.maximum(syy - th1 * spy - th2 * sy, 0.0)
        var1 = rss / (s1 - 2.0) * s1 / d * corr_samples
        valid = (s1 >= max(min_samples, 3)) & (d > 0.0) & (th1 > 0.0) & np.isfinite(var1)
        # theta_1 is per PHI_SCALE_N: m = PHI_SCALE_N / theta_1, dm/dtheta_1 = -m^2 / PHI_SCALE_N
        mass = np.where(valid, PHI_SCALE_N / th1, np.nan)
        std = np.where(valid, mass * mass / PHI_SCALE_N * np.sqrt(var1), np.nan)
    return mass, std, valid


def standstill_samples(standstill_s: float, rate_hz: float) -> int:
    if not (isinstance(standstill_s, (int, float)) and math.isfinite(standstill_s) and standstill_s > 0):
        raise ValueError(f"standstill_s = {standstill_s!r}: expected a number of seconds > 0")
    return max(1, int(round(standstill_s * rate_hz)))


def pooled_sums(phi_n: np.ndarray, y_mps2: np.ndarray, pooled: np.ndarray, speed_mps: np.ndarray, rate_hz: float,
                standstill_s: float) -> tuple[np.ndarray, np.ndarray]:
    """(S, restart): the sums S (T, 6) of the current fit after each regressor sample j, and where a
    standstill of ``standstill_s`` completes (the sums start again from zero there)."""
    phi = np.asarray(phi_n, dtype=float)
    y = np.asarray(y_mps2, dtype=float)
    sel = np.asarray(pooled, dtype=bool)
    n_still = standstill_samples(standstill_s, rate_hz)
    # a long standstill completes at the n_still-th stopped sample in a row
    stopped = np.asarray(speed_mps, dtype=float) < STANDSTILL_MPS
    t = np.arange(stopped.size)
    run_start = np.maximum.accumulate(np.where(~stopped, t + 1, 0))  # first sample of the current stop run
    long_end = stopped & (t - run_start + 1 == n_still)
    segment = np.cumsum(long_end)
    p = np.where(sel, phi / PHI_SCALE_N, 0.0)
    yy = np.where(sel, y, 0.0)
    terms = np.stack([sel.astype(float), p, p * p, yy, p * yy, yy * yy], axis=-1)
    cum = np.cumsum(terms, axis=0)
    # each fit starts from the sums at the completion of its standstill (no sample is pooled while stopped)
    ends = np.flatnonzero(long_end)
    base = np.zeros((segment.max() + 1, N_SUMS))
    base[1:] = cum[ends]
    return cum - base[segment], long_end


def pooled_fit(phi_n: np.ndarray, y_mps2: np.ndarray, pooled: np.ndarray, speed_mps: np.ndarray, rate_hz: float,
               standstill_s: float, min_samples: int, corr_samples: float) -> PooledFitResult:
    """The pooled fit at every sample of one log; arrays (T,) at the regressor samples.

    ``pooled``: the samples that enter the fit (the RLS's selection).
    """
    sums, restart = pooled_sums(phi_n, y_mps2, pooled, speed_mps, rate_hz, standstill_s)
    mass, std, valid = _solve(sums, min_samples, corr_samples)
    return PooledFitResult(mass, std, valid, restart)


def offset_from_sums(s: np.ndarray, min_samples: int, corr_samples: float,
                     prior_std_mps2: float) -> np.ndarray:
    """theta_2 [m/s^2] of the pooled fit with a zero-mean prior of std ``prior_std_mps2`` on it, from sums
    ``s`` (..., 6); 0 where the fit holds fewer than ``min_samples`` samples (the RLS then runs uncorrected).

    The prior keeps theta_2 near 0 until the spread of phi identifies it: with few samples, or phi
    nearly constant, the free intercept trades against the slope and can take any value (on the WLTC,
    -0.25 to -0.75 m/s^2 after its first 5 s of selected samples, against -0.02 at the end).
    Minimising sum (y - theta_1 phi - theta_2)^2 / (c sigma^2) + theta_2^2 / sigma_2^2 adds
    lambda = c sigma^2 / sigma_2^2 samples to the intercept's diagonal of the normal equations:

        theta_2 = (S_pp S_y - S_p S_py) / (S_pp (S_1 + lambda) - S_p^2)

    with sigma^2 = (S_yy - S_py^2 / S_pp) / (n - 1), the residual variance about the fit through the origin
    (defined from the first sample on; it holds the offset too, which makes lambda, if anything, larger).
    """
    s1, sp, spp, sy, spy, syy = (s[..., i] for i in range(N_SUMS))
    with np.errstate(invalid="ignore", divide="ignore"):
        var0 = np.maximum(syy - spy * spy / spp, 0.0) / np.maximum(s1 - 1.0, 1.0)
        lam = corr_samples * var0 / (prior_std_mps2 * prior_std_mps2)
        d = spp * (s1 + lam) - sp * sp
        th2 = (spp * sy - sp * spy) / d
    ok = (s1 >= max(min_samples, 3)) & (spp > 0.0) & (d > 0.0) & np.isfinite(th2)
    return np.where(ok, th2, 0.0)
