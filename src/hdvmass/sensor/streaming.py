"""Streaming virtual load sensor: ``update(sample) -> Estimate(mass_kg, mass_std_kg, reliable)``.

One interface (:class:`StreamingEstimator`) for

* :class:`RlsStream`: any RLS variant of :mod:`hdvmass.estimation.rls` with
  the regressors of eq. 4.1 and the thesis 4.3 selection, one sample at a
  time in a compiled kernel (:mod:`hdvmass.sensor.rls_kernel`); it
  reproduces :func:`hdvmass.sensor.batch.rls_trace` sample by sample;
* :class:`SupervisedRlsStream`: the RLS, updated only while the LSTM
  supervisor says reliable and held otherwise (thesis figure 4.1);
* :class:`LearnedStream`: a seq-to-one LSTM/GRU estimator.

A sample is a mapping from DESIGN section 4 names to numbers (a dict, a
pandas row). Missing required keys are refused; a NaN in a used channel
marks the sample (and every derivative window around it) as not usable, the
previous value standing in for it.

Delay: after sample k the RLS has used the data up to k - h, h being half
the derivative window (0.25 s at 100 Hz); see :mod:`hdvmass.sensor.batch`.

Seq-to-one networks and state. An estimator network was trained on windows
of n_steps samples, each from a zero state, and outputs the mass at a
window's last step. Carrying its recurrent state from sample to sample for
ever would feed it sequences far longer than any it saw, where its state is
out of distribution. :class:`LearnedStream` therefore keeps ``n_phases``
staggered copies of the state; copy p is reset to zero every n_steps
samples at offset p n_steps / n_phases, so every n_steps / n_phases samples
one copy has just seen exactly the last n_steps samples from a zero state -
the training condition - and its output is a valid estimate. Cost: one
batched step of n_phases states per sample instead of n_steps steps per
output for a recomputed rolling window. The batch call's windows
(``hop_s``) are the same windows when hop = n_steps / n_phases.

Streaming is causal. The batch path resamples to a network's rate with the
zero-phase anti-alias filter of :mod:`hdvmass.dataprep.resample`, which
needs samples from the future; the streaming networks take samples at the
network's own rate (:class:`LearnedStream`) or average blocks of samples
down to it (:class:`SupervisedRlsStream`'s supervisor), so their outputs
follow the batch path closely but not to the last digit.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import NamedTuple, Protocol, runtime_checkable

import numpy as np

from hdvmass.errors import ConfigError, DataError
from hdvmass.learning.checkpoint import Checkpoint
from hdvmass.physics.vehicle import VehicleParams
from hdvmass.sensor import rls_kernel as K
from hdvmass.sensor.batch import LearnedSettings, SupervisorSettings, rls_required
from hdvmass.sensor.config import OMEGA_PER_RPM, RlsSensorConfig
from hdvmass.sensor.recurrent_step import RecurrentStep

__all__ = ["Estimate", "LearnedStream", "RlsStream", "StreamingEstimator", "SupervisedRlsStream", "run_stream"]


class Estimate(NamedTuple):
    mass_kg: float
    mass_std_kg: float
    reliable: bool


@runtime_checkable
class StreamingEstimator(Protocol):
    def update(self, sample: Mapping[str, float]) -> Estimate: ...

    def reset(self) -> None: ...


def _value(sample: Mapping[str, float], key: str) -> float:
    try:
        return float(sample[key])
    except KeyError:
        raise DataError(f"sample lacks '{key}'") from None
    except (TypeError, ValueError):
        raise DataError(f"sample '{key}' = {sample[key]!r}: expected a number") from None


class RlsStream:
    """The RLS virtual sensor, one sample at a time.

    ``channels``: the optional columns the samples carry (clutch_engaged,
    brake_pct, grade_rad, wind_mps; accel_mps2 for the accelerometer
    source); they decide, as a log's columns do in the batch path, whether
    the clutch and brake criteria apply.
    """

    _OPTIONAL = ("clutch_engaged", "brake_pct", "grade_rad", "accel_mps2", "wind_mps")

    def __init__(self, vehicle: VehicleParams, rate_hz: float, config: RlsSensorConfig = RlsSensorConfig(),
                 channels: Sequence[str] = ("clutch_engaged", "brake_pct", "grade_rad")) -> None:
        if not (isinstance(rate_hz, (int, float)) and 1.0 <= rate_hz <= 1000.0):
            raise ConfigError(f"rate_hz = {rate_hz!r}: expected 1..1000 Hz")
        unknown = [c for c in channels if c not in self._OPTIONAL]
        if unknown:
            raise ConfigError(f"channels {unknown}: expected some of {list(self._OPTIONAL)}")
        self.vehicle, self.rate_hz, self.config = vehicle, float(rate_hz), config
        self.required = rls_required(config)
        self.channels = tuple(c for c in channels if c not in self.required)
        self._has = {c: c in self.channels or c in self.required for c in self._OPTIONAL}
        self._cfg, self._tab, self._coef = config.kernel_arrays(vehicle, self.rate_hz, self._has["clutch_engaged"],
                                                                self._has["brake_pct"])
        self.half_window = int(self._cfg[K.C_H])
        n_w = max(1, int(self._cfg[K.C_NW]))
        self._raw = np.zeros((2 * self.half_window + 1, K.N_RAW))
        self._ring = np.zeros((n_w, 2))
        self._st = np.zeros(K.N_ST)
        self._sample = np.zeros(K.N_RAW)
        self._last = np.zeros(K.N_RAW)
        self.reset()

    def reset(self) -> None:
        self._raw[:] = 0.0
        self._ring[:] = 0.0
        K.init_state(self._st, self._cfg)
        self._last[:] = 0.0
        self._last[K.R_CLUTCH] = 1.0
        self._started = False

    # the channels of the raw sample vector, in kernel order
    def _fill(self, sample: Mapping[str, float]) -> None:
        s = self._sample
        get = sample.get if hasattr(sample, "get") else None
        try:
            s[K.R_SPEED] = sample["speed_mps"]
            s[K.R_TORQUE] = sample["engine_torque_nm"]
            s[K.R_OMEGA] = sample["engine_speed_rpm"] * OMEGA_PER_RPM
            s[K.R_GEAR] = sample["gear"]
            s[K.R_CLUTCH] = sample["clutch_engaged"] if self._has["clutch_engaged"] else 1.0
            s[K.R_BRAKE] = sample["brake_pct"] if self._has["brake_pct"] else 0.0
            s[K.R_GRADE] = sample["grade_rad"] if self._has["grade_rad"] else 0.0
            s[K.R_ACCEL] = sample["accel_mps2"] if self._has["accel_mps2"] else 0.0
            s[K.R_WIND] = sample["wind_mps"] if self._has["wind_mps"] else 0.0
        except KeyError as exc:
            raise DataError(f"sample lacks '{exc.args[0]}': the RLS stream needs {self.required} "
                            f"and was set up with channels {list(self.channels)}") from None
        except (TypeError, ValueError):
            for key in ("speed_mps", "engine_torque_nm", "engine_speed_rpm", "gear", *self.channels):
                _value(sample, key)
            raise
        del get
        s[K.R_BAD] = 0.0
        if not math.isfinite(s[0] + s[1] + s[2] + s[3] + s[4] + s[5] + s[6] + s[7] + s[8]):
            # a gap: the last good value stands in, and the sample is flagged unusable
            bad = ~np.isfinite(s[: K.R_BAD])
            s[: K.R_BAD][bad] = self._last[: K.R_BAD][bad]
            s[K.R_BAD] = 1.0
        self._last[:] = s

    def update(self, sample: Mapping[str, float]) -> Estimate:
        self._fill(sample)
        m, std, _, rel = K.step(self._st, self._raw, self._ring, self._cfg, self._tab, self._coef, self._sample)
        return Estimate(m, std, rel)

    def update_detail(self, sample: Mapping[str, float]) -> tuple[Estimate, float, bool]:
        """As :meth:`update`, plus (mass of the last regressor sample, whether that sample was used)."""
        est = self.update(sample)
        return est, est.mass_kg, bool(self._st[K.S_LAST_USABLE])


class SupervisedRlsStream:
    """Supervised RLS (thesis figure 4.1), one sample at a time.

    The supervisor network steps once per block of rate_hz / supervisor rate
    samples (an integer) on the block's mean inputs, its state reset at the
    start of each sequence of the trained length, as the batch path runs it.
    The estimate follows the RLS while the supervisor's latest flag is up and
    the sample is used by the RLS, and holds otherwise.
    """

    def __init__(self, vehicle: VehicleParams, rate_hz: float, supervisor: Checkpoint, settings: SupervisorSettings,
                 config: RlsSensorConfig = RlsSensorConfig(),
                 channels: Sequence[str] = ("clutch_engaged", "brake_pct", "grade_rad")) -> None:
        if supervisor.input_normaliser is None:
            raise ConfigError("supervised-rls: the supervisor checkpoint carries no input normalisation")
        bad = [f for f in supervisor.feature_names
               if f not in ("speed_mps", "engine_speed_rpm", "engine_torque_nm", "accel_mps2", "mass_hat_kg")]
        if bad:
            raise ConfigError(f"supervised-rls stream: supervisor inputs {bad} are not supported when streaming "
                              "(use the batch call)")
        ratio = rate_hz / settings.rate_hz
        if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
            raise ConfigError(f"rate_hz = {rate_hz:g}: must be a whole multiple of the supervisor's "
                              f"{settings.rate_hz:g} Hz when streaming")
        self.rls = RlsStream(vehicle, rate_hz, config, channels)
        self.block = int(round(ratio))
        self.features = supervisor.feature_names
        self.net = RecurrentStep.from_module(supervisor.model)
        self.norm = supervisor.input_normaliser
        self.settings = settings
        self.seq_len = max(1, int(round(settings.sequence_s * settings.rate_hz)))
        self.start_mass_kg = (settings.start_mass_kg if settings.start_mass_kg is not None
                              else 0.5 * (vehicle.body.mass_unladen_kg + vehicle.body.mass_max_kg))
        self.prior_std_kg = config.prior_std(vehicle)
        if "accel_mps2" in self.features and "accel_mps2" not in self.rls.channels and \
                "accel_mps2" not in self.rls.required:
            self.rls = RlsStream(vehicle, rate_hz, config, (*channels, "accel_mps2"))
        self.reset()

    def reset(self) -> None:
        self.rls.reset()
        self._acc = np.zeros(len(self.features))
        self._n_acc = 0
        self._state = self.net.zero_state(1)
        self._n_steps = 0
        self._flag = False
        self._mass = self.start_mass_kg
        self._std = self.prior_std_kg
        self._seen = False
        self._delayed: list[np.ndarray] = []

    def update(self, sample: Mapping[str, float]) -> Estimate:
        est, m_j, used = self.rls.update_detail(sample)
        h = self.rls.half_window
        raw = self.rls._raw
        k = int(self.rls._st[K.S_K]) - 1
        if k >= h:
            j_slot = (k - h) % raw.shape[0]
            vals = {"speed_mps": raw[j_slot, K.R_SPEED], "engine_speed_rpm": raw[j_slot, K.R_OMEGA] / OMEGA_PER_RPM,
                    "engine_torque_nm": raw[j_slot, K.R_TORQUE], "accel_mps2": raw[j_slot, K.R_ACCEL],
                    "mass_hat_kg": m_j}
            self._acc += np.array([vals[f] for f in self.features])
            self._n_acc += 1
            if self._n_acc == self.block:
                if self._n_steps % self.seq_len == 0:
                    self._state = self.net.zero_state(1)
                z = self.norm.transform((self._acc / self.block)[None].astype(np.float32))
                out, self._state = self.net.step(z, self._state)
                self._flag = bool(1.0 / (1.0 + math.exp(-float(out[0]))) >= self.settings.threshold)
                self._n_steps += 1
                self._acc[:] = 0.0
                self._n_acc = 0
            if self._flag and used:
                self._mass, self._std, self._seen = est.mass_kg, est.mass_std_kg, True
        return Estimate(self._mass, self._std, self._seen)


class LearnedStream:
    """A seq-to-one estimator network on samples at its own rate, with staggered zero-state windows.

    ``n_phases`` (default: one window ending every second) copies of the
    recurrent state run side by side; see the module notes. The estimate is
    the mean of the reliable windows' outputs so far, as in the batch path.
    """

    def __init__(self, vehicle: VehicleParams, estimator: Checkpoint, settings: LearnedSettings,
                 config: RlsSensorConfig = RlsSensorConfig(), n_phases: int | None = None) -> None:
        if estimator.input_normaliser is None or estimator.label_normaliser is None:
            raise ConfigError("lstm: the estimator checkpoint carries no input/label normalisation")
        self.settings = settings
        n = settings.n_steps
        if n_phases is None:
            n_phases = max(1, int(round(n / max(1.0, settings.hop_s * settings.rate_hz))))
        if n % n_phases:
            raise ConfigError(f"n_phases = {n_phases}: must divide the network's window of {n} steps")
        self.n_phases, self.hop = n_phases, n // n_phases
        self.features = estimator.feature_names
        self.net = RecurrentStep.from_module(estimator.model)
        self.norm = estimator.input_normaliser
        self.label = estimator.label_normaliser
        crit = config.criteria_for(vehicle)
        self._gear = crit.gear
        self._band = crit.speed_band_kph
        self.start_mass_kg = float(0.5 * (self.label.x_min[0] + self.label.x_max[0]))
        self.reset()

    def reset(self) -> None:
        self._state = self.net.zero_state(self.n_phases)
        self._k = 0
        # per phase: samples since its reset, whether all were inside the criteria, its first speed
        self._inside = np.ones(self.n_phases, dtype=bool)
        self._v0 = np.zeros(self.n_phases)
        self._sum = 0.0
        self._count = 0
        self._mass = self.start_mass_kg
        self.last_window_kg = float("nan")

    def _ok(self, sample: Mapping[str, float]) -> bool:
        v_kph = float(sample["speed_mps"]) * 3.6
        ok = self._band[0] <= v_kph <= self._band[1]
        if self._gear is not None:
            ok = ok and int(sample.get("gear", -1)) == self._gear
        if "clutch_engaged" in sample:
            ok = ok and bool(sample["clutch_engaged"])
        if "brake_pct" in sample:
            ok = ok and float(sample["brake_pct"]) <= 0.0
        return ok

    def update(self, sample: Mapping[str, float]) -> Estimate:
        x = np.array([_value(sample, f) for f in self.features], dtype=np.float32)
        ok = bool(np.all(np.isfinite(x))) and self._ok(sample)
        if not np.all(np.isfinite(x)):
            x = np.nan_to_num(x)
        n = self.settings.n_steps
        # phase p restarts at samples k = p hop (mod n)
        starting = np.flatnonzero(((self._k - np.arange(self.n_phases) * self.hop) % n) == 0)
        if starting.size:
            self.net.reset_rows(self._state, starting)
            self._inside[starting] = True
            self._v0[starting] = float(sample["speed_mps"])
        self._inside &= ok
        z = np.broadcast_to(self.norm.transform(x[None]), (self.n_phases, x.size))
        out, self._state = self.net.step(z, self._state)
        finishing = ((self._k - np.arange(self.n_phases) * self.hop) % n) == n - 1
        finishing &= self._k >= n - 1
        reliable = self._count > 0
        if finishing.any():
            p = int(np.flatnonzero(finishing)[0])
            m = float(self.label.inverse(np.array([out[p]], dtype=np.float64))[0])
            self.last_window_kg = m
            accel = (float(sample["speed_mps"]) - self._v0[p]) / ((n - 1) / self.settings.rate_hz)
            if self._inside[p] and accel >= self.settings.accel_min_mps2:
                self._sum += m
                self._count += 1
            self._mass = self._sum / self._count if self._count else m
            reliable = self._count > 0
        self._k += 1
        return Estimate(self._mass, self._mass * self.settings.rel_std, reliable)


def run_stream(estimator: StreamingEstimator, rows: Sequence[Mapping[str, float]]) -> np.ndarray:
    """Feed ``rows`` one by one; returns (T, 3): mass_kg, mass_std_kg, reliable."""
    out = np.empty((len(rows), 3))
    for i, r in enumerate(rows):
        out[i] = estimator.update(r)
    return out
