"""Streaming virtual load sensor: ``update(sample) -> Estimate(mass_kg, mass_std_kg, reliable)``.

One interface (:class:`StreamingEstimator`) for

* :class:`RlsStream`: any RLS variant of :mod:`hdvmass.estimation.rls` with
  the regressors of eq. 4.1 and the thesis 4.3 selection, one sample at a
  time in a compiled kernel (:mod:`hdvmass.sensor.rls_kernel`), with the
  offset and slip corrections of :class:`hdvmass.sensor.config.RlsSensorConfig`;
  it reproduces :func:`hdvmass.sensor.batch.rls_trace` sample by sample;
* :class:`SupervisedRlsStream`: the RLS, updated only while the LSTM
  supervisor says reliable and held otherwise (thesis figure 4.1);
* :class:`LearnedStream`: a seq-to-one LSTM/GRU estimator.

A sample is a mapping from DESIGN section 4 names to numbers (a dict, a
pandas row). Missing required keys and values that are not numbers are
refused. A gap in a used channel marks the sample (and every derivative
window around it) as not usable, the previous good value standing in for
it: a NaN or inf, a value outside the vehicle's physical range
(:func:`hdvmass.sensor.log_check.sample_bounds`, the ranges the batch
call's log check refuses a whole log for; a single sample cannot tell a
wrong unit from a wrong value), a gear or clutch flag that is not whole,
and a dropout of the speed or engine speed to exactly 0
(:func:`hdvmass.sensor.log_check.dropout_jump`; the batch call masks the
same samples). The samples come at the rate the stream was built for. Samples
may carry ``t_s``; then each must, and each step is checked
(:class:`hdvmass.sensor.sample_clock.SampleClock`): a time stamp that goes
back, repeats or comes faster than the rate is refused, leaving the stream as
it was, and a pause in the logging (a step of two periods or more) is taken as
the gap samples it skipped, as a run of NaN samples is. Without ``t_s`` a
pause is a run of NaN samples, or a :meth:`reset`.

Delay: after sample k the RLS has used the data up to k - h, h being half
the derivative window (0.25 s at 100 Hz); see :mod:`hdvmass.sensor.batch`.
With ``RlsSensorConfig.slip_correction`` it is 2h: the slip of each sample
needs the uncorrected RLS's mass there, and its derivative h samples more
(:func:`hdvmass.sensor.rls_kernel.slip_step`, which runs both RLS).

Seq-to-one networks and state. An estimator network was trained on windows
of n_steps samples, each from a zero state, each starting at the onset of a
pedal manoeuvre, and outputs the mass at a window's last step. Carrying its
recurrent state from sample to sample for ever would feed it sequences far
longer than any it saw, where its state is out of distribution; a window cut
at an arbitrary time is out of distribution too (measured: a network with
2 % error on aligned windows had 16 % on the window 10 s later). So
:class:`LearnedStream` runs each window exactly as trained - a fresh zero
state, n_steps samples, the output at the last one - started at pedal
onsets (default) or staggered every hop; the running windows step together
as one batch, one step per sample for all of them.

Streaming is causal. The batch path resamples to a network's rate with the
zero-phase anti-alias filter of :mod:`hdvmass.dataprep.resample`, which
needs samples from the future; the streaming networks average blocks of
samples down to it instead (:class:`LearnedStream` at any whole multiple of
its network's rate, :class:`SupervisedRlsStream`'s supervisor), so their
outputs follow the batch path closely but not to the last digit. At the
network's own rate, :class:`LearnedStream` reproduces the batch path's
windows exactly.
"""

from __future__ import annotations

import math
import numbers
from collections import deque
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import replace
from typing import NamedTuple, Protocol, runtime_checkable

import numpy as np
import pandas as pd

from hdvmass.dataprep.derived import DERIVED, CausalSlope, derived_window_s
from hdvmass.errors import ConfigError, DataError
from hdvmass.estimation.supervised import average_samples
from hdvmass.learning.checkpoint import Checkpoint
from hdvmass.physics.vehicle import VehicleParams
from hdvmass.sensor import rls_kernel as K
from hdvmass.sensor.batch import (ELEVATION_INPUT, RLS_DERIVED_INPUTS, SUPERVISED_RLS, LearnedSettings, SupervisorSettings,
                                  learned_prior_std_kg, learned_range_kg, rls_required)
from hdvmass.sensor.config import OMEGA_PER_RPM, RlsSensorConfig
from hdvmass.sensor.log_check import dropout_jump, sample_bounds
from hdvmass.sensor.plausibility import SUPERVISED_MAX_REL_STD, inside_network_range, vehicle_mass_plausible
from hdvmass.sensor.pooled import STANDSTILL_MPS
from hdvmass.sensor.recurrent_step import RecurrentStep
from hdvmass.sensor.sample_clock import SampleClock

__all__ = ["Estimate", "LearnedStream", "RlsStream", "StreamingEstimator", "SupervisedRlsStream", "run_stream"]


class _GapSample(Mapping[str, float]):
    """A sample whose every channel is a gap (NaN): what a pause in the logging skipped."""

    def __getitem__(self, key: str) -> float:
        return math.nan

    def __contains__(self, key: object) -> bool:
        return True

    def __iter__(self):
        return iter(())

    def __len__(self) -> int:
        return 0


_GAP = _GapSample()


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
        x = sample[key]
        if isinstance(x, str) and key == "clutch_engaged" and x.strip().lower() in ("true", "false"):
            return 1.0 if x.strip().lower() == "true" else 0.0   # as check_log reads a CSV's clutch column
        return math.nan if x is None else float(x)   # None: a missing value, a gap like NaN
    except KeyError:
        raise DataError(f"sample lacks '{key}'") from None
    except (TypeError, ValueError):
        raise DataError(f"sample '{key}' = {sample[key]!r}: expected a number") from None


def _check_rate(rate_hz: object) -> float:
    if isinstance(rate_hz, bool) or not isinstance(rate_hz, numbers.Real) or not 1.0 <= float(rate_hz) <= 1000.0:
        raise ConfigError(f"rate_hz = {rate_hz!r}: expected a sample rate of 1..1000 Hz")
    return float(rate_hz)


def _check_model(ckpt: Checkpoint, kind: str, vehicle: VehicleParams, what: str) -> None:
    if not isinstance(ckpt, Checkpoint) or ckpt.kind != kind:
        got = ckpt.kind if isinstance(ckpt, Checkpoint) else type(ckpt).__name__
        raise ConfigError(f"{what}: expected {'an' if kind[0] in 'aeiou' else 'a'} {kind} checkpoint, got {got!r}")
    if ckpt.vehicle != vehicle.name:
        raise ConfigError(f"{what}: the {kind} was trained for vehicle {ckpt.vehicle!r}, not {vehicle.name!r}")


class _ClockedStream:
    """``update`` for a stream with a :class:`SampleClock`: the samples a pause skipped are fed as gap
    samples before the sample; ``_refuse(sample)`` raises for a value that is not a number before they are,
    and ``_one(sample)`` takes one sample."""

    clock: SampleClock

    def _refuse(self, sample: Mapping[str, float]) -> None: ...

    def _one(self, sample: Mapping[str, float]) -> Estimate: ...

    def update(self, sample: Mapping[str, float]) -> Estimate:
        skipped = self.clock.skipped(sample)
        if skipped:
            self._refuse(sample)   # before the gap samples move the state
            for _ in range(skipped):
                self._one(_GAP)
        est = self._one(sample)
        self.clock.commit()
        return est


class RlsStream(_ClockedStream):
    """The RLS virtual sensor, one sample at a time.

    ``channels``: the optional columns the samples carry (clutch_engaged,
    brake_pct, grade_rad, wind_mps; accel_mps2 for the accelerometer
    source); they decide, as a log's columns do in the batch path, whether
    the clutch and brake criteria apply.
    """

    _OPTIONAL = ("clutch_engaged", "brake_pct", "grade_rad", "accel_mps2", "wind_mps", "pedal_pct")
    # (key, kernel slot, value when the samples do not carry it), as _fill reads them
    _SLOTS = (("speed_mps", K.R_SPEED, 0.0), ("engine_torque_nm", K.R_TORQUE, 0.0),
              ("engine_speed_rpm", K.R_OMEGA, 0.0), ("gear", K.R_GEAR, 0.0), ("clutch_engaged", K.R_CLUTCH, 1.0),
              ("brake_pct", K.R_BRAKE, 0.0), ("grade_rad", K.R_GRADE, 0.0), ("accel_mps2", K.R_ACCEL, 0.0),
              ("wind_mps", K.R_WIND, 0.0), ("pedal_pct", K.R_PEDAL, 0.0))

    def __init__(self, vehicle: VehicleParams, rate_hz: float, config: RlsSensorConfig = RlsSensorConfig(),
                 channels: Sequence[str] = ("clutch_engaged", "brake_pct", "grade_rad")) -> None:
        rate_hz = _check_rate(rate_hz)
        unknown = [c for c in channels if c not in self._OPTIONAL]
        if unknown:
            raise ConfigError(f"channels {unknown}: expected some of {list(self._OPTIONAL)}")
        self.vehicle, self.rate_hz, self.config = vehicle, float(rate_hz), config
        self.required = rls_required(config)
        self.channels = tuple(c for c in channels if c not in self.required)
        self._has = {c: c in self.channels or c in self.required for c in self._OPTIONAL}
        self._cfg, self._tab, self._coef = config.kernel_arrays(vehicle, self.rate_hz, self._has["clutch_engaged"],
                                                                self._has["brake_pct"])
        h = int(self._cfg[K.C_H])
        self.slip_correction = config.slip_correction
        # the reported value's delay in samples: the slip correction needs h more (hdvmass.sensor.batch)
        self.half_window = 2 * h if self.slip_correction else h
        n_w = max(1, int(self._cfg[K.C_NW]))
        # the RLS whose output is reported, and with the slip correction the uncorrected one beside it that
        # models the slip (rls_kernel.slip_step)
        self._raw, self._ring, self._st = np.zeros((2 * h + 1, K.N_RAW)), np.zeros((n_w, 2)), np.zeros(K.N_ST)
        if self.slip_correction:
            self._plain = (np.zeros(K.N_ST), np.zeros((2 * h + 1, K.N_RAW)), np.zeros((n_w, 2)))
            self._slip = (np.zeros(2 * h + 1), np.zeros(4 * h + 1), np.zeros((h + 1, K.N_RAW)))
        self._sample = np.zeros(K.N_RAW)
        self._last = np.zeros(K.N_RAW)
        # each channel's physical range in the kernel's units, and the falls to 0 that are dropouts
        bounds = sample_bounds(vehicle)
        self._lo, self._hi = np.zeros(K.R_BAD), np.zeros(K.R_BAD)
        for col, slot, _ in self._SLOTS:
            scale = OMEGA_PER_RPM if slot == K.R_OMEGA else 1.0
            self._lo[slot], self._hi[slot] = bounds[col][0] * scale, bounds[col][1] * scale
        self._drop = np.array([dropout_jump("speed_mps", rate_hz),
                               dropout_jump("engine_speed_rpm", rate_hz) * OMEGA_PER_RPM])
        self.clock = SampleClock(self.rate_hz, "rls stream")
        self.reset()

    def reset(self) -> None:
        self.clock.reset()
        self._raw[:] = 0.0
        self._ring[:] = 0.0
        K.init_state(self._st, self._cfg)
        if self.slip_correction:
            st, raw, ring = self._plain
            raw[:] = 0.0
            ring[:] = 0.0
            K.init_state(st, self._cfg)
            for a in self._slip:
                a[:] = 0.0
        self._last[:] = 0.0
        self._last[K.R_CLUTCH] = 1.0
        self._started = False

    # the channels of the raw sample vector, in kernel order; refuses a value that is not a number before
    # anything but this scratch vector has changed
    def _read(self, sample: Mapping[str, float]) -> None:
        s = self._sample
        try:
            s[K.R_SPEED] = sample["speed_mps"]
            s[K.R_TORQUE] = sample["engine_torque_nm"]
            # in the float64 vector: a float32 value (a row of a float32 Parquet file) times a float stays float32
            s[K.R_OMEGA] = sample["engine_speed_rpm"]
            s[K.R_OMEGA] *= OMEGA_PER_RPM
            s[K.R_GEAR] = sample["gear"]
            s[K.R_CLUTCH] = sample["clutch_engaged"] if self._has["clutch_engaged"] else 1.0
            s[K.R_BRAKE] = sample["brake_pct"] if self._has["brake_pct"] else 0.0
            s[K.R_GRADE] = sample["grade_rad"] if self._has["grade_rad"] else 0.0
            s[K.R_ACCEL] = sample["accel_mps2"] if self._has["accel_mps2"] else 0.0
            s[K.R_WIND] = sample["wind_mps"] if self._has["wind_mps"] else 0.0
            s[K.R_PEDAL] = sample["pedal_pct"] if self._has["pedal_pct"] else 0.0
        except KeyError as exc:
            raise DataError(f"sample lacks '{exc.args[0]}': the RLS stream needs {self.required} "
                            f"and was set up with channels {list(self.channels)} (pass channels=() for samples "
                            "of the required signals only)") from None
        except (TypeError, ValueError):
            # None is a gap; anything else that is not a number is refused, naming the key
            for key, slot, default in self._SLOTS:
                s[slot] = _value(sample, key) if key in self.required or self._has.get(key, False) else default
            s[K.R_OMEGA] *= OMEGA_PER_RPM

    def _refuse(self, sample: Mapping[str, float]) -> None:
        self._read(sample)

    def _one(self, sample: Mapping[str, float]) -> Estimate:
        self._read(sample)
        # a gap (NaN, outside the physical range, a dropout to 0): the last good value stands in, and the
        # sample is flagged unusable
        K.guard_sample(self._sample, self._last, self._lo, self._hi, self._drop)
        if self.slip_correction:
            m, std, _, rel = K.slip_step(*self._plain, self._st, self._raw, self._ring, *self._slip, self._cfg,
                                         self._tab, self._coef, self._sample)
        else:
            m, std, _, rel = K.step(self._st, self._raw, self._ring, self._cfg, self._tab, self._coef, self._sample,
                                    0.0, True)
        return Estimate(m, std, bool(rel and vehicle_mass_plausible(m, self.vehicle)))

    def update_detail(self, sample: Mapping[str, float]) -> tuple[Estimate, float, bool]:
        """As :meth:`update` without the time stamps' check (the caller keeps the time), plus (mass of the
        last regressor sample, whether that sample was used)."""
        est = self._one(sample)
        return est, est.mass_kg, bool(self._st[K.S_LAST_USABLE])


class SupervisedRlsStream(_ClockedStream):
    """Supervised RLS (thesis figure 4.1), one sample at a time.

    The supervisor network steps once per block of rate_hz / supervisor rate
    samples (an integer) on the block's mean inputs, its state reset at the
    start of each sequence of the trained length, as the batch path runs it.
    The estimate is updated from the RLS while the supervisor's latest flag is
    up and the sample is used by the RLS, and holds otherwise; the update is
    the latest RLS estimate, or the mean of the last ``settings.average_s``
    seconds of them (:func:`hdvmass.estimation.supervised.supervised_estimate`,
    as the batch path). The supervisor may read any variant's inputs: the
    signals, the RLS mass, or the window's excitation and the RLS mass's rate
    of change (:func:`hdvmass.estimation.labelling.excitation_features`, the
    ``gain_free`` and ``mass_free`` variants), computed sample by sample.
    """

    _INPUTS = ("speed_mps", "engine_speed_rpm", "engine_torque_nm", "accel_mps2", *RLS_DERIVED_INPUTS)

    def __init__(self, vehicle: VehicleParams, rate_hz: float, supervisor: Checkpoint, settings: SupervisorSettings,
                 config: RlsSensorConfig = SUPERVISED_RLS,
                 channels: Sequence[str] = ("clutch_engaged", "brake_pct", "grade_rad")) -> None:
        rate_hz = _check_rate(rate_hz)
        _check_model(supervisor, "supervisor", vehicle, "supervised-rls stream")
        if supervisor.input_normaliser is None:
            raise ConfigError("supervised-rls: the supervisor checkpoint carries no input normalisation")
        bad = [f for f in supervisor.feature_names if f not in self._INPUTS]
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
        self.n_average = average_samples(settings.average_s, rate_hz)
        if "accel_mps2" in self.features and "accel_mps2" not in self.rls.channels and \
                "accel_mps2" not in self.rls.required:
            self.rls = RlsStream(vehicle, rate_hz, config, (*channels, "accel_mps2"))
        # the supervisor reads the mass of the RLS it was trained on, uncorrected (as supervised_trace)
        self.rls_seen = (None if config.offset == "none" and not config.slip_correction else
                         RlsStream(vehicle, rate_hz, replace(config, offset="none", slip_correction=False),
                                   self.rls.channels))
        # the slip-corrected RLS reports sample k - 2h where the supervisor has judged k - h: its flags wait
        self.flag_delay = self.rls.half_window - (self.rls_seen or self.rls).half_window
        # the mass-free inputs (hdvmass.estimation.labelling.excitation_features) over the RLS's window and 1 s
        self._excitation = any(f in RLS_DERIVED_INPUTS and f != "mass_hat_kg" for f in self.features)
        self._n_info = int(round(config.window_s * rate_hz))
        self._lag = max(1, int(round(rate_hz)))
        self.clock = SampleClock(rate_hz, "supervised-rls stream")
        self.reset()

    def reset(self) -> None:
        self.clock.reset()
        self.rls.reset()
        if self.rls_seen is not None:
            self.rls_seen.reset()
        self._acc = np.zeros(len(self.features))
        self._n_acc = 0
        self._state = self.net.zero_state(1)
        self._n_steps = 0
        self._flag = False
        self._flags: deque[bool] = deque(maxlen=self.flag_delay + 1)
        self._phi2: deque[float] = deque()  # phi^2 of the last n_info regressor samples, and their sum
        self._info = 0.0
        self._m_hist: deque[float] = deque(maxlen=self._lag + 1)  # the RLS mass of the last lag + 1 samples
        self._mass = self.start_mass_kg
        self._std = self.prior_std_kg
        self._seen = False
        self._delayed: list[np.ndarray] = []
        self._reliable: deque[tuple[float, float]] = deque()  # the last n_average reliable (mass, std)
        self._sum_mass = 0.0
        self._sum_std = 0.0

    def _excitation_inputs(self, phi_n: float, mass_kg: float) -> dict[str, float]:
        """excitation_db and mass_hat_rate_pct_per_s of the newest regressor sample, as
        :func:`hdvmass.estimation.labelling.excitation_features` computes them over a whole log: the
        information sum(phi^2) over the RLS window in dB re 1 N^2, |d m_hat/dt| / m_hat over 1 s in %/s
        (against the first sample's mass until 1 s has passed)."""
        p2 = phi_n * phi_n
        self._phi2.append(p2)
        self._info += p2
        if len(self._phi2) > self._n_info:
            self._info -= self._phi2.popleft()
        self._m_hist.append(mass_kg)
        rate = abs(mass_kg - self._m_hist[0]) / mass_kg * 100.0 * self.rls.rate_hz / self._lag
        return {"excitation_db": 10.0 * math.log10(max(self._info, 1.0)), "mass_hat_rate_pct_per_s": rate}

    def _refuse(self, sample: Mapping[str, float]) -> None:
        for rls in (self.rls, self.rls_seen):
            if rls is not None:
                rls._read(sample)

    def _one(self, sample: Mapping[str, float]) -> Estimate:
        est, m_j, used = self.rls.update_detail(sample)
        seen = self.rls
        if self.rls_seen is not None:
            seen = self.rls_seen
            m_j = seen.update_detail(sample)[1]
        h = seen.half_window
        raw = seen._raw
        k = int(seen._st[K.S_K]) - 1
        if k >= h:
            j_slot = (k - h) % raw.shape[0]
            vals = {"speed_mps": raw[j_slot, K.R_SPEED], "engine_speed_rpm": raw[j_slot, K.R_OMEGA] / OMEGA_PER_RPM,
                    "engine_torque_nm": raw[j_slot, K.R_TORQUE], "accel_mps2": raw[j_slot, K.R_ACCEL],
                    "mass_hat_kg": m_j}
            if self._excitation:
                vals.update(self._excitation_inputs(float(seen._st[K.S_PHI]), m_j))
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
            self._flags.append(self._flag)
            # the flag of the regressor sample the reported RLS has just processed
            flag = len(self._flags) > self.flag_delay and self._flags[0]
            if flag and used:
                self._seen = True
                if self.n_average == 1:
                    self._mass, self._std = est.mass_kg, est.mass_std_kg
                else:
                    self._reliable.append((est.mass_kg, est.mass_std_kg))
                    self._sum_mass += est.mass_kg
                    self._sum_std += est.mass_std_kg
                    if len(self._reliable) > self.n_average:
                        old_mass, old_std = self._reliable.popleft()
                        self._sum_mass -= old_mass
                        self._sum_std -= old_std
                    n = len(self._reliable)
                    self._mass, self._std = self._sum_mass / n, self._sum_std / n
        # hdvmass.sensor.plausibility, as supervised_trace applies it
        ok = (self._seen and self._std <= SUPERVISED_MAX_REL_STD * self._mass
              and bool(vehicle_mass_plausible(self._mass, self.rls.vehicle)))
        return Estimate(self._mass, self._std, ok)


class LearnedStream(_ClockedStream):
    """A seq-to-one estimator network, each window from a zero state, on samples at its rate or a whole
    multiple of it.

    Windows start as in the batch path (:class:`hdvmass.sensor.batch.LearnedSettings`):
    at pedal-manoeuvre onsets (one spare state, started one sample earlier,
    becomes the new window when an onset is seen, so the window begins at
    the last steady sample as training windows do) or staggered every hop
    (``rolling``, see the module notes). All running windows step together
    as one batch. The estimate is the mean of the reliable windows' outputs
    so far, as in the batch path.

    ``rate_hz``: the rate of the samples (None: the network's). At ``block`` =
    rate_hz / network rate > 1 each block of ``block`` samples is averaged to
    one network sample, causally (the block ends at its last sample), and the
    estimate holds between blocks. A channel with a gap in any sample of a
    block is a gap in that block, and the gear, clutch and brake criteria hold
    for a block only if they hold for each of its samples: a 100 Hz stream is
    then the 10 Hz stream fed the blocks' means. The block mean is a box
    filter: it lets more through that aliases than the batch path's filter
    does (at the network's Nyquist frequency it attenuates by only
    20 log10(block sin(pi / (2 block))) = 3.9 dB for a block of 10).
    """

    def __init__(self, vehicle: VehicleParams, estimator: Checkpoint, settings: LearnedSettings,
                 config: RlsSensorConfig = RlsSensorConfig(), rate_hz: float | None = None) -> None:
        _check_model(estimator, "estimator", vehicle, "lstm stream")
        # the samples come at the network's rate or a whole multiple of it, averaged in blocks down to it: a
        # stream cannot filter with the batch call's zero-phase filter (see the module notes)
        rate_hz = settings.rate_hz if rate_hz is None else _check_rate(rate_hz)
        ratio = rate_hz / settings.rate_hz
        if abs(ratio - round(ratio)) > 1e-9 * ratio or round(ratio) < 1:
            raise ConfigError(f"lstm stream: rate_hz = {rate_hz:g}: expected the network's {settings.rate_hz:g} Hz "
                              "or a whole multiple of it (or use the batch call, which resamples to it)")
        self.rate_hz, self.block = rate_hz, int(round(ratio))
        if estimator.input_normaliser is None or estimator.label_normaliser is None:
            raise ConfigError("lstm: the estimator checkpoint carries no input/label normalisation")
        self.settings = settings
        self.features = estimator.feature_names
        # derived inputs (the slope of the speed), computed from their source sample by sample, as the batch path
        self._sources = [DERIVED.get(f, f) for f in self.features]
        window_s = derived_window_s(estimator)
        self._slopes = {i: CausalSlope(settings.rate_hz, window_s) for i, f in enumerate(self.features)
                        if f in DERIVED}
        if "speed_mps" not in self.features:
            raise ConfigError(f"lstm stream: the network's inputs {list(self.features)} lack speed_mps")
        self.rolling = settings.window_start == "rolling" or "pedal_pct" not in self.features
        n = settings.n_steps
        if self.rolling:
            self.hop = max(1, int(round(settings.hop_s * settings.rate_hz)))
            self.n_rows = -(-n // self.hop)
        else:
            self.n_rows = settings.max_windows + 1  # row 0: the spare window started one sample ago
        self.net = RecurrentStep.from_module(estimator.model)
        self.norm = estimator.input_normaliser
        self.label = estimator.label_normaliser
        crit = config.criteria_for(vehicle)
        self._gear, self._band = crit.gear, crit.speed_band_kph
        self._crit_clutch, self._crit_brake = crit.clutch_engaged, crit.no_braking
        self._i_speed = self.features.index("speed_mps")
        # the elevation above the last standstill, as the batch call (batch.elevation_since_standstill)
        self._i_elev = (self.features.index(ELEVATION_INPUT) if ELEVATION_INPUT in self.features
                        and settings.elevation_reference == "standstill" else -1)
        self._i_pedal = self.features.index("pedal_pct") if "pedal_pct" in self.features else -1
        self._range = learned_range_kg(estimator)
        self.start_mass_kg = 0.5 * (self._range[0] + self._range[1])
        self._prior_std = learned_prior_std_kg(estimator)
        self._lo, self._span = self.norm.x_min, self.norm.span
        self._y_min, self._y_span = float(self.label.x_min[0]), float(self.label.span[0])
        self._all_rows = np.arange(self.n_rows)
        self.vehicle = vehicle
        # each logged source's physical range, and the falls to 0 that are dropouts (as RlsStream)
        bounds = sample_bounds(vehicle)
        self._bounds = [bounds.get(src, (-math.inf, math.inf)) for src in self._sources]
        self._drop = [dropout_jump(src, settings.rate_hz) for src in self._sources]
        # at the input rate, where a dropout is a smaller fall in one sample
        self._drop_in = [dropout_jump(src, rate_hz) for src in self._sources]
        self.clock = SampleClock(rate_hz, "lstm stream")
        self.reset()

    def reset(self) -> None:
        self.clock.reset()
        for slope in self._slopes.values():
            slope.reset()
        self._state = self.net.zero_state(self.n_rows)
        self._k = 0
        self._start = np.full(self.n_rows, -1, dtype=np.int64)  # -1: free
        self._inside = np.ones(self.n_rows, dtype=bool)
        self._v0 = np.zeros(self.n_rows)
        self._pedal: list[float] = []
        self._sum = 0.0
        self._count = 0
        self._mass = self.start_mass_kg
        # std / mass: the mean over the reliable windows, as the batch call (LearnedSettings.window_rel_std)
        self._rel_sum = 0.0
        self._rel_std = float(self.settings.window_rel_std(0.0))
        self._any = False
        self._done_any = False
        self.last_window_kg = float("nan")
        self._last_raw = [0.0] * len(self._sources)   # the last good value of each source, to stand in for a gap
        self._elev_ref = np.float32(0.0)
        self._last_in = [0.0] * len(self._sources)    # as _last_raw, at the input rate
        self._clear_block()
        self._held = Estimate(self.start_mass_kg, self._prior_std, False)

    def _clear_block(self) -> None:
        # the block being averaged: each source's sum, whether it had a gap, whether the criteria's signals held
        self._block_sum = [0.0] * len(self._sources)
        self._block_gap = [False] * len(self._sources)
        self._block_ok, self._n_block = True, 0

    def _is_gap(self, i: int, value: float, last: float, drop: float) -> bool:
        # a gap in source i: NaN, outside the physical range, or a dropout to 0 from ``last`` by more than
        # ``drop`` (RlsStream's guard_sample)
        lo, hi = self._bounds[i]
        return not lo <= value <= hi or (value == 0.0 and abs(last) > drop)

    _Criteria = tuple[float | None, float | None, float | None]

    def _read(self, sample: Mapping[str, float]) -> tuple[list[float], _Criteria]:
        # the sources and the criteria's signals (gear, clutch, brake; None where not logged or not a
        # criterion), read before anything changes, so that a value that is not a number is refused cleanly
        raw = [_value(sample, f) for f in self._sources]
        if not self.settings.require_criteria:   # the bus network's windows: no gear needed, as in the batch call
            return raw, (None, None, None)
        gear = _value(sample, "gear") if self._gear is not None else None
        clutch = _value(sample, "clutch_engaged") if self._crit_clutch and "clutch_engaged" in sample else None
        brake = _value(sample, "brake_pct") if self._crit_brake and "brake_pct" in sample else None
        return raw, (gear, clutch, brake)

    def _signals_ok(self, criteria: _Criteria) -> bool:
        # the selection criteria but the speed band; a gap (NaN) in any of their signals fails them
        gear, clutch, brake = criteria
        return ((gear is None or gear == self._gear) and (clutch is None or clutch == 1.0)
                and (brake is None or brake <= 0.0))

    def _ok(self, signals_ok: bool, speed: float) -> bool:
        v_kph = speed * 3.6
        return signals_ok and self._band[0] <= v_kph <= self._band[1]

    def _onset(self) -> bool:
        # hdvmass.sensor.batch.onset on the pedal history, in plain floats (this runs every sample)
        p, step = self._pedal, self.settings.onset_step_pct
        if abs(p[-1] - p[-2]) < step:
            return False
        return all(abs(p[i + 1] - p[i]) < step for i in range(len(p) - 2))

    def _refuse(self, sample: Mapping[str, float]) -> None:
        self._read(sample)

    def _one(self, sample: Mapping[str, float]) -> Estimate:
        raw, criteria = self._read(sample)
        if self.block == 1:
            return self._step(raw, self._signals_ok(criteria))
        # a gap at the input rate, as _step guards at the network's
        for i, value in enumerate(raw):
            if self._is_gap(i, value, self._last_in[i], self._drop_in[i]):
                self._block_gap[i] = True
            else:
                self._last_in[i] = value
                self._block_sum[i] += value
        self._block_ok = self._block_ok and self._signals_ok(criteria)
        self._n_block += 1
        if self._n_block < self.block:
            return self._held
        mean = [math.nan if gap else total / self.block for total, gap in zip(self._block_sum, self._block_gap)]
        self._held = self._step(mean, self._block_ok)
        self._clear_block()
        return self._held

    def _step(self, raw: list[float], signals_ok: bool) -> Estimate:
        # one sample at the network's rate
        finite = True
        for i, value in enumerate(raw):
            if self._is_gap(i, value, self._last_raw[i], self._drop[i]):
                raw[i] = self._last_raw[i]
                finite = False
            self._last_raw[i] = raw[i]
        for i, slope in self._slopes.items():
            raw[i] = slope.update(raw[i])
        x = np.array(raw, dtype=np.float32)
        if not np.isfinite(x).all():
            finite = False
            x = np.nan_to_num(x)
        speed = float(x[self._i_speed])
        if self._i_elev >= 0:
            if self._k == 0 or (finite and x[self._i_speed] <= STANDSTILL_MPS):
                self._elev_ref = x[self._i_elev]
            x[self._i_elev] -= self._elev_ref
        ok = finite and (not self.settings.require_criteria or self._ok(signals_ok, speed))
        n, k = self.settings.n_steps, self._k
        if self.rolling:
            # row p restarts at samples k = p hop (mod n_rows hop)
            period = self.n_rows * self.hop
            if k % self.hop == 0:
                row = (k % period) // self.hop
                self.net.reset_rows(self._state, np.array([row]))
                self._start[row], self._inside[row], self._v0[row] = k, True, speed
            rows = self._all_rows
        else:
            q = self.settings.quiet_samples
            self._pedal.append(float(x[self._i_pedal]))
            if len(self._pedal) > q + 2:
                del self._pedal[0]
            if k >= 1 and self._onset():
                free = np.flatnonzero(self._start[1:] < 0)
                if free.size:
                    slot = int(free[0]) + 1
                    self._state[0][:, slot] = self._state[0][:, 0]
                    self._state[1][:, slot] = self._state[1][:, 0]
                    self._start[slot], self._inside[slot], self._v0[slot] = k - 1, self._inside[0], self._v0[0]
            # the spare window starts afresh at this sample
            self._state[0][:, 0] = 0.0
            self._state[1][:, 0] = 0.0
            self._start[0], self._inside[0], self._v0[0] = k, True, speed
            rows = np.flatnonzero(self._start >= 0)
        if not ok:
            self._inside[:] = False
        # the checkpoint's input scaling, as MinMaxNormaliser.transform does it on float32 inputs
        z = ((x - self._lo) / self._span).astype(np.float32)[None]
        out, self._state = self.net.step(z, self._state, rows)
        done = rows[(k - self._start[rows]) == n - 1]
        if not self.rolling:
            done = done[done > 0]
        if done.size:
            self._done_any = True
            for row in done[np.argsort(self._start[done])]:
                m = float(out[row]) * self._y_span + self._y_min
                self.last_window_kg = m
                accel = (speed - self._v0[row]) / ((n - 1) / self.settings.rate_hz)
                rs = float(self.settings.window_rel_std(accel))
                if self.settings.window_reliable(np.array(self._inside[row]), np.array(accel)):
                    self._sum += m
                    self._rel_sum += rs
                    self._count += 1
                self._mass = self._sum / self._count if self._count else m
                self._rel_std = self._rel_sum / self._count if self._count else rs
                if not self.rolling:
                    self._start[row] = -1
        self._k += 1
        if not self._done_any:
            return Estimate(self._mass, self._prior_std, False)
        ok = (self._count > 0 and bool(inside_network_range(self._mass, *self._range))
              and bool(vehicle_mass_plausible(self._mass, self.vehicle)))
        return Estimate(self._mass, self._mass * self._rel_std, ok)


def run_stream(estimator: StreamingEstimator, rows: Iterable[Mapping[str, float]] | pd.DataFrame) -> np.ndarray:
    """Feed ``rows`` (mappings, or a DataFrame's rows) one by one; returns (T, 3): mass_kg, mass_std_kg,
    reliable."""
    if isinstance(rows, pd.DataFrame):
        rows = rows.to_dict(orient="records")
    elif not isinstance(rows, Sequence):
        rows = list(rows)
    out = np.empty((len(rows), 3))
    for i, r in enumerate(rows):
        if not isinstance(r, Mapping):
            raise DataError(f"sample {i} is a {type(r).__name__}: expected a mapping of signal names to numbers "
                            "(a dict, or a DataFrame's rows)")
        out[i] = estimator.update(r)
    return out
