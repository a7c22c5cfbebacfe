"""The learned estimators' uncertainty: a window's std as a function of its excitation, calibrated.

Why the excitation. The networks learn the force balance F = m a (thesis
eq. 3.1 without the resistances); a force error dF that does not grow with
the mass (what the network cannot tell apart: driveline losses, rolling
resistance, the torque's offset) gives a relative mass error dF / (m a). A
window's relative error std is therefore modelled as

    sigma_rel(a) = c sqrt(s0^2 + (kappa / a)^2)

with ``a`` the window's mean acceleration [m/s^2] (its speed rise over its
length, the number the sensor already computes to call a window reliable),
``s0`` the part that does not shrink with excitation and ``kappa`` [m/s^2]
the part that does. The validation windows cannot set these numbers: they
lie on the training grid (masses, speeds, pedals, ramp times), where the
error is smallest. They are set on logs the network never saw - manoeuvres
drawn continuously over the training catalogue's ranges, masses drawn over
the network's range (:func:`hdvmass.sensor.simlogs.random_ramp_logs`) -
in two halves (alternate windows: even ones fit, odd ones calibrate):

1. ``s0``, ``kappa``: Gaussian maximum likelihood on the even windows;
2. ``c``: split conformal prediction on the odd windows with the
   normalised residual |e| / (k sigma_rel) (locally weighted split
   conformal: Lei et al. 2018, "Distribution-free predictive inference for
   regression", JASA 113(523)):
   the ceil((n + 1) coverage)-th smallest of the n values. For windows
   exchangeable with the calibration windows, |e| <= k sigma_rel then holds
   with probability >= coverage.

The sensor's estimate averages the reliable windows; their errors share the
run's sensor draws, so the std of the average is taken as the average std
(fully correlated errors) - not divided by sqrt(n).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from scipy.optimize import minimize

from hdvmass.errors import ConfigError, DataError

__all__ = ["RelStdModel", "conformal_quantile", "fit_rel_std_model"]

# fewer windows than this per half cannot place a 95 % quantile
MIN_WINDOWS_PER_HALF = 20


@dataclass(frozen=True)
class RelStdModel:
    """sigma_rel(a) = scale sqrt(s0^2 + (kappa_mps2 / a)^2); see the module docstring."""

    s0: float
    kappa_mps2: float
    scale: float
    coverage: float
    k_std: float
    n_fit: int
    n_conformal: int
    accel_min_mps2: float

    def __post_init__(self) -> None:
        bad = {k: v for k, v in (("s0", self.s0), ("kappa_mps2", self.kappa_mps2), ("scale", self.scale),
                                 ("accel_min_mps2", self.accel_min_mps2))
               if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0)}
        if bad or not 0 < self.coverage < 1 or not self.k_std > 0 or self.accel_min_mps2 <= 0:
            raise ConfigError(f"RelStdModel {asdict(self)}: expected finite s0, kappa_mps2, scale >= 0, "
                              "0 < coverage < 1, k_std > 0, accel_min_mps2 > 0")

    def rel_std(self, accel_mps2: np.ndarray | float) -> np.ndarray:
        """std / mass of one window with mean acceleration ``accel_mps2`` (clipped at accel_min_mps2)."""
        a = np.maximum(np.asarray(accel_mps2, dtype=float), self.accel_min_mps2)
        return self.scale * np.sqrt(self.s0**2 + (self.kappa_mps2 / a) ** 2)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> RelStdModel:
        try:
            return cls(**{k: (int(d[k]) if k.startswith("n_") else float(d[k])) for k in cls.__dataclass_fields__})
        except (KeyError, TypeError, ValueError) as exc:
            raise DataError(f"std model {d!r}: expected the fields {list(cls.__dataclass_fields__)} ({exc})") from None


def conformal_quantile(scores: np.ndarray, coverage: float) -> float:
    """The ceil((n + 1) coverage)-th smallest score (split conformal); inf when n is too small for it."""
    s = np.sort(np.asarray(scores, dtype=float))
    k = math.ceil((s.size + 1) * coverage)
    return float(s[k - 1]) if k <= s.size else math.inf


def _fit_gaussian(e: np.ndarray, a: np.ndarray) -> tuple[float, float]:
    # maximum likelihood of e ~ N(0, s0^2 + (kappa / a)^2), in log parameters (both stay > 0)
    def nll(p: np.ndarray) -> float:
        var = math.exp(2 * p[0]) + (math.exp(p[1]) / a) ** 2
        return float(np.sum(0.5 * np.log(var) + e**2 / (2 * var)))

    rms = float(np.sqrt(np.mean(e**2))) or 1e-6
    start = np.log([rms / math.sqrt(2), rms * float(np.median(a)) / math.sqrt(2)])
    res = minimize(nll, start, method="Nelder-Mead", options={"xatol": 1e-6, "fatol": 1e-9, "maxiter": 2000})
    return math.exp(res.x[0]), math.exp(res.x[1])


def fit_rel_std_model(rel_error: np.ndarray, accel_mps2: np.ndarray, *, coverage: float = 0.95,
                      k_std: float = 2.0, accel_min_mps2: float = 0.05) -> RelStdModel:
    """Fit on one half of the windows, conformalise on the other (module docstring).

    rel_error: (n_windows,) estimate / true mass - 1 of reliable windows;
    accel_mps2: (n_windows,) their mean accelerations. Windows alternate
    between the halves in the given order (pass them in a random order).
    """
    e = np.asarray(rel_error, dtype=float).ravel()
    a = np.asarray(accel_mps2, dtype=float).ravel()
    if e.shape != a.shape:
        raise DataError(f"fit_rel_std_model: {e.size} errors but {a.size} accelerations")
    if not (np.all(np.isfinite(e)) and np.all(np.isfinite(a))):
        raise DataError("fit_rel_std_model: non-finite errors or accelerations")
    if not 0 < coverage < 1 or not k_std > 0:
        raise ConfigError(f"coverage = {coverage}, k_std = {k_std}: expected 0 < coverage < 1 and k_std > 0")
    a = np.maximum(a, accel_min_mps2)
    fit, conf = slice(0, None, 2), slice(1, None, 2)
    n_fit, n_conf = e[fit].size, e[conf].size
    if min(n_fit, n_conf) < MIN_WINDOWS_PER_HALF or math.ceil((n_conf + 1) * coverage) > n_conf:
        raise DataError(f"fit_rel_std_model: {e.size} reliable windows; expected at least "
                        f"{2 * max(MIN_WINDOWS_PER_HALF, math.ceil(coverage / (1 - coverage)))} for coverage "
                        f"{coverage:g} (more calibration logs)")
    s0, kappa = _fit_gaussian(e[fit], a[fit])
    unit = RelStdModel(s0, kappa, 1.0, coverage, k_std, n_fit, n_conf, accel_min_mps2)
    scale = conformal_quantile(np.abs(e[conf]) / (k_std * unit.rel_std(a[conf])), coverage)
    # one step up: k (scale u) must not round below the |e| whose score set the scale
    scale = float(np.nextafter(scale, np.inf))
    return RelStdModel(s0, kappa, scale, coverage, k_std, n_fit, n_conf, accel_min_mps2)
