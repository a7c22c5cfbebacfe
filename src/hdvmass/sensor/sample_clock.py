"""The time stamps of a stream's samples: a clock that checks them and counts the samples a pause skipped.

A streaming estimator runs at one sample rate. Samples may carry ``t_s``
(seconds, any origin, a float epoch clock too); then every sample must, and
each step between two of them is judged in sample periods, with the batch
call's tolerance (:func:`hdvmass.sensor.log_check.check_log`: a step of
0.5..1.5 periods is one sample):

* under 0.5 periods - the time stamp goes back, repeats, or comes faster
  than the stream's rate - the sample is refused (``DataError``), and the
  stream is left as it was before it;
* n periods (n >= 2, rounded) is a pause in the logging: the stream takes the
  n - 1 samples it skipped as gap samples (NaN in every channel) before this
  one, as it takes a run of NaN samples, so a pause is masked as a gap and
  not closed up, which would join the samples on either side of it into
  a wrong derivative and a wrong time base for the windows.

The batch call (:func:`hdvmass.sensor.log_check.check_log`) puts the same
rows back for a pause up to ``max_gap_s`` and refuses a longer one (a file
can be mended); a stream cannot refuse the past, so it takes any pause as
its gap samples, the samples it would have been fed had the logger written
NaN rows.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping

from hdvmass.errors import DataError
from hdvmass.sensor.log_check import MAX_STEP_PERIODS, MIN_STEP_PERIODS

__all__ = ["SampleClock"]


class SampleClock:
    """Checks ``sample['t_s']`` against the previous sample's; :meth:`skipped` then :meth:`commit`.

    :meth:`skipped` changes nothing, so a stream that also checks the
    sample's values can refuse it before it moves anything; :meth:`commit`
    takes the checked time stamp as the latest."""

    def __init__(self, rate_hz: float, what: str) -> None:
        self.rate_hz = float(rate_hz)
        self.what = what
        self.reset()

    def reset(self) -> None:
        self._timed: bool | None = None   # None until the first sample says whether samples carry t_s
        self._t_s = math.nan
        self._new: float | None = None    # the time stamp skipped() checked last (None: the sample had none)

    def skipped(self, sample: Mapping[str, object]) -> int:
        """The number of samples the logging skipped before ``sample`` (0 for the next one in time, and for
        samples without ``t_s``); ``DataError`` for a time stamp that goes back, repeats, comes faster than
        the rate or is not a number."""
        # this runs every sample: the common case (a float, the next period) in few operations
        x = sample.get("t_s")
        if x is None:
            if "t_s" in sample:
                raise DataError(f"{self.what}: sample 't_s' = None: expected a finite time stamp in seconds")
            if self._timed:
                raise DataError(f"{self.what}: sample lacks 't_s', which the earlier samples carried "
                                f"(t = {self._t_s:.6g} s): time stamps on every sample or on none")
            self._new = None
            return 0
        if self._timed is False:
            raise DataError(f"{self.what}: sample carries 't_s' = {x!r}, which the earlier samples did not: "
                            "time stamps on every sample or on none (reset() starts afresh)")
        if not isinstance(x, float):
            if isinstance(x, bool) or not isinstance(x, numbers.Real):
                raise DataError(f"{self.what}: sample 't_s' = {x!r}: expected a finite time stamp in seconds")
            x = float(x)
        if not math.isfinite(x):
            raise DataError(f"{self.what}: sample 't_s' = {x!r}: expected a finite time stamp in seconds")
        self._new = x
        if self._timed is None:
            return 0
        periods = (x - self._t_s) * self.rate_hz
        if periods <= MAX_STEP_PERIODS:
            if periods >= MIN_STEP_PERIODS:
                return 0
            how = ("goes back" if periods < 0 else "repeats" if periods == 0 else
                   f"steps {x - self._t_s:.4g} s, faster than the stream's {1.0 / self.rate_hz:g} s")
            raise DataError(f"{self.what}: sample 't_s' = {x:.6g} s {how} after t = {self._t_s:.6g} s: expected "
                            f"samples at {self.rate_hz:g} Hz in time order (build the stream for the log's rate)")
        return int(round(periods)) - 1

    def commit(self) -> None:
        """Takes the time stamp that :meth:`skipped` last checked as the latest."""
        if self._new is None:
            if self._timed is None:
                self._timed = False
        else:
            self._timed, self._t_s = True, self._new
