"""Signals derived from the logged ones, computed the same way offline and in a streaming sensor.

``accel_from_speed_mps2``: the longitudinal acceleration as the slope of the
wheel-based speed. The accelerometer (``accel_mps2``) carries a bias that is
fixed within a run (0.02 m/s^2 std here, ``conf/vehicle/truck.yaml``) and
reads g sin(grade) on a slope; at the 0.2 m/s^2 of a gentle acceleration a
0.02 m/s^2 bias is a 10 % error in the force balance m = F / a (thesis
eq. 4.1), and no other input reveals it. Wheel speed has no such bias, so
its slope is the acceleration the RLS regressors use too
(``rls.regressors.accel_source: speed``).

The slope is causal - the least-squares line through the last ``window``
samples, fewer at the start of a log - so a streaming sensor computes
exactly what the networks were trained on, one sample at a time
(:class:`CausalSlope`). It is taken at the network's rate, after the
anti-alias resampling, where the resampling filter has already removed the
noise a derivative would amplify.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Mapping
from typing import Any

import numpy as np

from hdvmass.errors import ConfigError

__all__ = ["DERIVED", "DEFAULT_WINDOW_S", "CausalSlope", "add_derived", "causal_slope", "derived_window_s",
           "slope_samples", "source_columns"]

# derived column -> the logged column it is the slope of
DERIVED: dict[str, str] = {"accel_from_speed_mps2": "speed_mps"}
DEFAULT_WINDOW_S = 0.4  # 0.2 s of lag: 3 samples at the truck networks' 5 Hz, 5 at the bus's 10 Hz


def derived_window_s(checkpoint: Any) -> float:
    """The slope window a model was trained with (``extra.derived_window_s``, written by train_estimator)."""
    extra = getattr(checkpoint, "extra", None)
    value = extra.get("derived_window_s", DEFAULT_WINDOW_S) if isinstance(extra, Mapping) else DEFAULT_WINDOW_S
    return float(value)


def slope_samples(window_s: float, rate_hz: float) -> int:
    """Samples of the slope window: window_s x rate_hz + 1 (the span covers window_s), at least 2."""
    if not (window_s > 0 and rate_hz > 0):
        raise ConfigError(f"derived slope: window_s = {window_s}, rate_hz = {rate_hz}: expected both > 0")
    return max(2, int(round(window_s * rate_hz)) + 1)


def causal_slope(x: np.ndarray, rate_hz: float, window: int) -> np.ndarray:
    """Least-squares slope per unit time over the last ``window`` samples along the last axis.

    Sample j uses samples max(0, j - window + 1) .. j; the first sample has
    no history and gets slope 0.
    """
    a = np.asarray(x, dtype=np.float64)
    if window < 2:
        raise ConfigError(f"derived slope: window = {window} samples: expected >= 2")
    out = np.zeros_like(a)
    n = a.shape[-1]
    dt = 1.0 / float(rate_hz)
    # the start: shorter windows, one per sample (window - 2 of them at most)
    for j in range(1, min(window - 1, n)):
        out[..., j] = _slope(a[..., : j + 1], dt)
    if n >= window:
        # full windows: a fixed kernel, (i - centre) / sum((i - centre)^2) / dt, newest sample last
        i = np.arange(window, dtype=np.float64) - 0.5 * (window - 1)
        kernel = i / np.sum(i * i) / dt
        view = np.lib.stride_tricks.sliding_window_view(a, window, axis=-1)
        out[..., window - 1:] = view @ kernel
    return out


def _slope(block: np.ndarray, dt: float) -> np.ndarray:
    k = block.shape[-1]
    i = np.arange(k, dtype=np.float64) - 0.5 * (k - 1)
    return block @ (i / np.sum(i * i) / dt)


def source_columns(features: list[str] | tuple[str, ...]) -> list[str]:
    """The logged columns ``features`` need: derived ones replaced by their source."""
    return list(dict.fromkeys(DERIVED.get(f, f) for f in features))


def add_derived(block: Mapping[str, np.ndarray], features: list[str] | tuple[str, ...], rate_hz: float,
                window_s: float = DEFAULT_WINDOW_S) -> dict[str, np.ndarray]:
    """``block`` (column -> (n_runs, n_steps) at ``rate_hz``) plus the derived ``features`` it lacks."""
    out = dict(block)
    for f in features:
        if f in DERIVED and f not in out:
            src = DERIVED[f]
            if src not in out:
                raise ConfigError(f"derived feature {f!r} needs the column {src!r}; have {sorted(out)}")
            out[f] = causal_slope(out[src], rate_hz, slope_samples(window_s, rate_hz)).astype(np.float32)
    return out


class CausalSlope:
    """:func:`causal_slope` one sample at a time (a streaming sensor's derived input).

    The per-length kernels are precomputed and applied in plain floats: this
    runs once per sample beside a network step of a few microseconds.
    """

    def __init__(self, rate_hz: float, window_s: float = DEFAULT_WINDOW_S) -> None:
        self.rate_hz = float(rate_hz)
        self.window = slope_samples(window_s, rate_hz)
        dt = 1.0 / self.rate_hz
        self._kernels: dict[int, tuple[float, ...]] = {}
        for k in range(2, self.window + 1):
            i = np.arange(k, dtype=np.float64) - 0.5 * (k - 1)
            self._kernels[k] = tuple(float(c) for c in i / np.sum(i * i) / dt)
        self._buf: deque[float] = deque(maxlen=self.window)

    def reset(self) -> None:
        self._buf.clear()

    def update(self, value: float) -> float:
        buf = self._buf
        buf.append(float(value))
        n = len(buf)
        if n < 2:
            return 0.0
        return sum(c * v for c, v in zip(self._kernels[n], buf))
