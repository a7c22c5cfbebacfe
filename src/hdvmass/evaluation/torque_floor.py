"""The accuracy floor that the ECU torque's gain error sets (DESIGN section 5).

Every estimator here trusts the engine torque the ECU reports. The simulator
draws a gain error g per run (``torque_gain_error`` in the scenario table),
so the reported torque is (1 + g) times the true one (plus an offset). The
longitudinal model gives m = F / a (thesis eq. 4.1 with theta = 1/m): where
traction dominates the force balance, as under acceleration, a gain g moves
any torque-based estimate to about (1 + g) m. No input reveals g, so a gain error
is a floor under every accuracy figure of a run.

How much of g reaches the mass depends on the window. The least-squares
mass of a window from y = F_traction - F_resistance = m a (eq. 4.1) is
m_hat = sum(y a) / sum(a^2); a reported traction (1 + g) F_t adds
g sum(F_t a) / sum(a^2), i.e. a relative error g k with the sensitivity

    k = sum(F_t a) / (m sum(a^2))

k is about 1 under hard acceleration, where traction is mostly spent on
accelerating the mass, and grows where the resistances take most of it
(k ~ 2 at 0.2 m/s^2 and 75 km/h for the truck; unbounded at constant speed,
where the mass is unobservable). The floor of a window is |g| k, and
m (1 + g k) is what an exact estimator trusting the reported torque would
return: the error against it is what is left for the estimator itself (an
analysis aid; a real truck's g is unknown). Where the truth channels are not
at hand, k = 1 is the hard-acceleration limit and the floor |g| a lower bound.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from hdvmass.errors import DataError

__all__ = ["torque_implied_abs_pct_error", "gain_sensitivity", "run_gains", "floor_summary"]


def run_gains(scenario_id: np.ndarray, scenarios: Sequence[Mapping[str, Any]], source: str) -> np.ndarray:
    """The torque gain error g of each row's run, from a dataset's scenario table (metadata)."""
    table = {int(s["scenario_id"]): s.get("torque_gain_error") for s in scenarios}
    ids = np.asarray(scenario_id).astype(np.int64)
    missing = sorted({int(i) for i in np.unique(ids) if i not in table or table[int(i)] is None})
    if missing:
        raise DataError(f"{source}: no torque_gain_error in the scenario table for scenario_id {missing[:5]}")
    return np.array([float(table[int(i)]) for i in ids], dtype=np.float64)


def gain_sensitivity(traction_n: np.ndarray, accel_mps2: np.ndarray, mass_kg: np.ndarray) -> np.ndarray:
    """k = sum(F_t a) / (m sum(a^2)) per window; arrays (n_windows, n_steps), mass (n_windows,)."""
    f = np.asarray(traction_n, dtype=np.float64)
    a = np.asarray(accel_mps2, dtype=np.float64)
    m = np.asarray(mass_kg, dtype=np.float64)
    if f.shape != a.shape or f.ndim != 2 or m.shape != f.shape[:1]:
        raise DataError(f"gain sensitivity: shapes {f.shape}, {a.shape}, {m.shape}; expected (n, t), (n, t), (n,)")
    a2 = (a * a).sum(axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        # no acceleration at all: the mass is unobservable and any gain error unbounded
        return np.where(a2 > 0.0, (f * a).sum(axis=1) / (m * a2), np.inf)


def torque_implied_abs_pct_error(mass_true_kg: np.ndarray, mass_pred_kg: np.ndarray, gain: np.ndarray,
                               sensitivity: np.ndarray | float = 1.0) -> np.ndarray:
    """100 |m_hat - m (1 + g k)| / m: the error against what the reported torque implies."""
    m = np.asarray(mass_true_kg, dtype=np.float64)
    gk = np.asarray(gain, dtype=np.float64) * np.asarray(sensitivity, dtype=np.float64)
    if np.any(gk <= -1.0):
        raise DataError(f"torque gain error x sensitivity must exceed -1 (got min {gk.min()})")
    return np.abs(np.asarray(mass_pred_kg, dtype=np.float64) - m * (1.0 + gk)) / m * 100.0


def floor_summary(mass_true_kg: np.ndarray, mass_pred_kg: np.ndarray, gain: np.ndarray, prefix: str,
                  sensitivity: np.ndarray | float = 1.0) -> dict[str, float]:
    """``<prefix>_torque_gain_floor_{max,mean}_pct`` (100 |g| k) and the errors against m (1 + g k)."""
    g = np.asarray(gain, dtype=np.float64)
    if g.size == 0:
        raise DataError(f"{prefix}: no windows to summarise")
    floor = np.abs(g) * np.broadcast_to(np.asarray(sensitivity, dtype=np.float64), g.shape) * 100.0
    e = torque_implied_abs_pct_error(mass_true_kg, mass_pred_kg, g, sensitivity)
    return {
        f"{prefix}_torque_gain_floor_max_pct": float(floor.max()),
        f"{prefix}_torque_gain_floor_mean_pct": float(floor.mean()),
        f"{prefix}_max_abs_pct_err_vs_torque_implied": float(e.max()),
        f"{prefix}_mean_abs_pct_err_vs_torque_implied": float(e.mean()),
    }
