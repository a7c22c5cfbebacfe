"""The LSTM-supervised RLS estimate (thesis figure 4.1).

The mass estimate is updated from the RLS while the supervisor says
"reliable" and holds its last value otherwise; before the first reliable
sample it is the configured start value.

The update either takes the latest reliable RLS estimate (the thesis's
figure 4.1, ``average_samples=1``) or the mean of the RLS estimates over the
last ``average_samples`` reliable samples. The mean exists because a
reliable stretch often opens while the sliding-window RLS is still moving
(its window still holds the weakly excited samples from before the flag
went up), and a flag that flickers up for a second or two then passes that
transient straight into the estimate (README, "Supervisor and supervised
RLS", for what it did on the WLTC run at 12 t). The mass of a laden truck
does not change while it drives, so averaging over reliable time loses
nothing there; it only delays the adoption of a new mass by that much
reliable driving.
"""

from __future__ import annotations

import numpy as np


def supervised_estimate(mass_hat_kg: np.ndarray, reliable: np.ndarray, start_mass_kg: float,
                        average_samples: int = 1) -> np.ndarray:
    """(n, T) supervised mass: where reliable, the mean m_hat of the last ``average_samples`` reliable
    samples (1: that sample's m_hat); held in between, the start value before the first reliable sample."""
    m = np.asarray(mass_hat_kg, dtype=float)
    ok = np.asarray(reliable, dtype=bool)
    if m.shape != ok.shape:
        raise ValueError(f"mass_hat_kg {m.shape} and reliable {ok.shape} must have the same shape")
    if isinstance(average_samples, bool) or not isinstance(average_samples, (int, np.integer)) \
            or average_samples < 1:
        raise ValueError(f"average_samples = {average_samples!r}: expected an integer >= 1")
    if average_samples == 1:
        t = np.arange(m.shape[-1])
        # index of the latest reliable sample at or before each step (-1: none yet)
        last = np.maximum.accumulate(np.where(ok, t, -1), axis=-1)
        held = np.take_along_axis(m, np.maximum(last, 0), axis=-1)
        return np.where(last >= 0, held, float(start_mass_kg))
    flat_m = m.reshape(-1, m.shape[-1])
    flat_ok = ok.reshape(-1, ok.shape[-1])
    out = np.empty_like(flat_m)
    for row, (m_row, ok_row) in enumerate(zip(flat_m, flat_ok)):
        values = m_row[ok_row]
        # mean over the reliable samples of rank (r - W, r], r = 1..n, from a cumulative sum
        cum = np.concatenate([[0.0], np.cumsum(values)])
        rank = np.arange(1, values.size + 1)
        low = np.maximum(rank - average_samples, 0)
        means = (cum[rank] - cum[low]) / (rank - low)
        count = np.cumsum(ok_row)  # reliable samples at or before each step
        out[row] = np.where(count > 0, means[np.maximum(count, 1) - 1] if values.size else 0.0,
                            float(start_mass_kg))
    return out.reshape(m.shape)


def rls_started(mass_hat_kg: np.ndarray) -> np.ndarray:
    """(n, T) True from the first sample whose RLS estimate differs from the run's first one.

    The sliding-window RLS holds its prior theta_0 until the window's data
    carry the estimate (``SlidingWindowConfig.min_data_weight``), so its
    first value is the prior and it stays there, exactly, until the RLS has
    an estimate of its own. A supervisor trained on runs whose mass happens to
    be the prior's can flag that stretch; the estimate then adopts the prior
    as if it had been measured. Before this mask turns True there is nothing
    to supervise."""
    m = np.asarray(mass_hat_kg, dtype=float)
    if m.ndim < 1 or m.shape[-1] == 0:
        raise ValueError(f"mass_hat_kg has shape {m.shape}: expected (..., n_steps) with n_steps >= 1")
    return np.maximum.accumulate(m != m[..., :1], axis=-1)


def average_samples(average_s: float, rate_hz: float) -> int:
    """Reliable samples in ``average_s`` seconds at ``rate_hz`` (at least 1: 0 s is the thesis's update)."""
    if not np.isfinite(average_s) or average_s < 0:
        raise ValueError(f"average_s = {average_s!r}: expected a number of seconds >= 0")
    return max(1, int(round(float(average_s) * float(rate_hz))))
