"""The virtual load sensor over a whole log at once (vectorised): RLS, supervised RLS, learned.

Every function takes a checked log (:func:`hdvmass.sensor.log_check.check_log`)
and returns an :class:`EstimateTrace`, one value per log sample:
``mass_kg``, ``mass_std_kg`` and ``reliable``.

Time convention, shared with the streaming estimators: the value at sample k
uses the data up to sample k - h, h being half the derivative window of the
regressors (0.25 s at 100 Hz), because the derivative at a sample needs h
samples after it. The first and last h samples of a log therefore never
enter the RLS. With that convention :class:`hdvmass.sensor.streaming.RlsStream`
reproduces :func:`rls_trace` sample by sample (a test holds them to 1e-9).

The library does the work: :func:`hdvmass.estimation.regressors.compute_regressors`
(eq. 4.1), :class:`hdvmass.dataprep.prepare.Criteria` (thesis 4.3),
:func:`hdvmass.estimation.rls.run` (every variant),
:func:`hdvmass.estimation.supervised.supervised_estimate` (figure 4.1),
:func:`hdvmass.learning.train.predict` and
:func:`hdvmass.learning.estimator_data.predict_mass_kg`; the resampling to a
network's rate is :mod:`hdvmass.dataprep.resample` (anti-aliased, zero phase).
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd
from scipy.signal import lfilter

from hdvmass.dataprep.derived import add_derived, derived_window_s, source_columns
from hdvmass.dataprep.resample import resample_continuous, resample_discrete
from hdvmass.errors import ConfigError, DataError
from hdvmass.estimation import rls
from hdvmass.estimation.labelling import excitation_features
from hdvmass.estimation.regressors import REQUIRED as RLS_REQUIRED
from hdvmass.estimation.regressors import (
    RegressorConfig,
    Regressors,
    compute_regressors,
)
from hdvmass.estimation.supervised import average_samples, supervised_estimate
from hdvmass.physics.vehicle import VehicleParams
from hdvmass.sensor.calibration import RelStdModel
from hdvmass.sensor.config import RlsSensorConfig, derivative_window_samples
from hdvmass.sensor.log_check import CheckedLog
from hdvmass.sensor.plausibility import (
    SUPERVISED_MAX_REL_STD,
    implausible_mass_note,
    inside_network_range,
    vehicle_mass_plausible,
)
from hdvmass.sensor.pooled import (
    STANDSTILL_MPS,
    offset_from_sums,
    pooled_fit,
    pooled_sums,
)
from hdvmass.sensor.slip import slip_acceleration_mps2

if TYPE_CHECKING:  # torch only where a network runs
    from hdvmass.learning.checkpoint import Checkpoint

__all__ = ["THESIS_RLS", "SUPERVISED_RLS", "EstimateTrace", "LearnedSettings", "RlsCore", "SupervisorSettings",
           "LearnedWindows",
           "learned_prior_std_kg", "learned_range_kg", "learned_trace", "learned_windows",
           "RLS_DERIVED_INPUTS", "RlsSelection", "rls_core", "rls_required", "rls_selection", "rls_trace",
           "slip_corrected", "supervised_trace", "supervisor_log_columns"]


@dataclass(frozen=True)
class EstimateTrace:
    """Per-sample output of the virtual sensor, shaped (T,)."""

    method: str
    t_s: np.ndarray
    mass_kg: np.ndarray
    mass_std_kg: np.ndarray
    reliable: np.ndarray
    info: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        for name in ("mass_kg", "mass_std_kg"):
            v = getattr(self, name)
            if not np.all(np.isfinite(v)):
                # a NaN reaching here is a bug, never an answer
                raise DataError(f"{self.method}: {name} is not finite at sample {int(np.argmax(~np.isfinite(v)))}")

    def summary(self) -> dict[str, Any]:
        return {
            "method": self.method,
            "n_samples": int(self.t_s.size),
            "duration_s": float(self.t_s[-1] - self.t_s[0]) if self.t_s.size else 0.0,
            "final_mass_kg": float(self.mass_kg[-1]),
            "final_mass_std_kg": float(self.mass_std_kg[-1]),
            "final_reliable": bool(self.reliable[-1]),
            "reliable_share": float(np.mean(self.reliable)),
            **{k: v for k, v in self.info.items() if isinstance(v, (int, float, str, bool))},
        }

    def table(self) -> pd.DataFrame:
        return pd.DataFrame({"t_s": self.t_s, "mass_kg": self.mass_kg, "mass_std_kg": self.mass_std_kg,
                             "reliable": self.reliable})


def _delay(x: np.ndarray, h: int, first: Any) -> np.ndarray:
    """x shifted h samples later, ``first`` before: the causal view of a centred-window quantity."""
    if h == 0:
        return x.copy()
    out = np.empty_like(x)
    out[:h] = first
    out[h:] = x[: x.size - h]
    return out


def rls_required(config: RlsSensorConfig) -> list[str]:
    """Columns the RLS needs (the regressors' and the thesis selection's)."""
    cols = list(RLS_REQUIRED)
    if config.regressors.accel_source == "accelerometer":
        cols.append("accel_mps2")
    if getattr(config.regressors, "exclude_pedal_released", False):
        cols.append("pedal_pct")
    return cols


@dataclass(frozen=True)
class RlsCore:
    """RLS quantities at each regressor sample j (not yet delayed), shaped (T,)."""

    mass_kg: np.ndarray
    std_kg: np.ndarray
    std_stat_kg: np.ndarray
    reliable: np.ndarray
    used: np.ndarray        # the sample entered the RLS (selection criteria, valid, interior, not masked)
    phi_n: np.ndarray       # phi of the used samples, 0 elsewhere
    y_mps2: np.ndarray      # y of eq. 4.1 at the used samples, 0 elsewhere
    half_window: int
    prior_mass_kg: float
    prior_std_kg: float
    offset_mps2: np.ndarray | None = None  # theta_2 taken off y (RlsSensorConfig.offset "pooled"), else None


@dataclass(frozen=True)
class RlsSelection:
    """Eq. 4.1's regressors of one log and the samples the RLS takes: what configs that differ only in
    how they fit (``offset``, ``update``, the variant's forgetting) share."""

    reg: Regressors
    use: np.ndarray     # (T,) bool
    half_window: int


def _near(mask: np.ndarray, half: int) -> np.ndarray:
    """True within ``half`` samples of a True of ``mask`` (T,), also where ``half`` exceeds the log."""
    c = np.r_[0, np.cumsum(mask, dtype=np.int64)]
    i = np.arange(mask.size)
    return c[np.minimum(i + half + 1, mask.size)] - c[np.maximum(i - half, 0)] > 0


def _interior_unfilled(log: CheckedLog, half: int) -> np.ndarray:
    """Samples with ``half`` samples of the log either side, none of them filled (masked): a filled sample
    spoils every window it lies in."""
    n = log.n_samples
    interior = np.zeros(n, dtype=bool)
    interior[half: n - half] = True
    return interior & ~_near(log.masked, half)


def rls_selection(log: CheckedLog, vehicle: VehicleParams, config: RlsSensorConfig) -> RlsSelection:
    rate = log.rate_hz
    window = derivative_window_samples(config.regressors, rate)
    if log.n_samples < window:
        raise DataError(f"{log.name}: {log.n_samples} samples ({log.n_samples / rate:.2f} s at {rate:g} Hz) are "
                        f"fewer than the {window}-sample ({window / rate:.2f} s) window that differentiates the "
                        "speed (eq. 4.1): expected a longer log")
    reg = compute_regressors(log.wide(), vehicle, rate, config.regressors)
    h = config.half_window(rate)
    crit_cols = {c: log.signals[c] for c in ("speed_mps", "gear", "clutch_engaged", "brake_pct") if c in log.signals}
    crit = config.criteria_for(vehicle).mask(pd.DataFrame(crit_cols))
    use = crit & reg.valid[0] & _interior_unfilled(log, h)
    if config.min_net_force_n is not None:
        use &= reg.phi_n[0] >= config.min_net_force_n
    return RlsSelection(reg, use, h)


def slip_corrected(log: CheckedLog, vehicle: VehicleParams, config: RlsSensorConfig, selection: RlsSelection,
                   mass_kg: np.ndarray) -> RlsSelection:
    """``selection`` with the driven wheels' slip, modelled at ``mass_kg`` (T,), taken out of the speed-derived
    acceleration in y (:mod:`hdvmass.sensor.slip`; ``RlsSensorConfig.slip_correction``).

    The corrected y of sample j differentiates the slip over j +- h, and the slip of each of those samples
    uses the traction force and the RLS mass, which need the data up to h samples after it: y_j needs the
    log up to j + 2h. The selection therefore takes 2h as its half window (the traces report each value 2h
    samples late, and a filled sample spoils 2h either side), and drops samples whose slip window holds a
    sample without a gear engaged, where the modelled force, and with it the slip, jumps."""
    reg, h = selection.reg, selection.half_window
    grade = log.signals["grade_rad"] if "grade_rad" in log.signals else 0.0
    force = reg.f_traction_n[0]
    extra = slip_acceleration_mps2(log.signals["speed_mps"], force, mass_kg, grade, vehicle.tyres, log.rate_hz,
                                   config.regressors)
    broken = _near(~reg.engaged[0] | ~np.isfinite(force), h)
    ok = reg.valid[0] & np.isfinite(extra) & ~broken
    y = np.where(ok[None], reg.y_mps2 - extra[None], 0.0)
    accel = np.where(ok[None], reg.accel_mps2 - extra[None], reg.accel_mps2)
    new_reg = replace(reg, y_mps2=y, accel_mps2=accel, valid=ok[None])
    return RlsSelection(new_reg, selection.use & ok & _interior_unfilled(log, 2 * h), 2 * h)


def rls_core(log: CheckedLog, vehicle: VehicleParams, config: RlsSensorConfig = RlsSensorConfig(),
             selection: RlsSelection | None = None, slip_mass_kg: np.ndarray | None = None) -> RlsCore:
    """The RLS over ``log``; ``selection``: :func:`rls_selection` of ``log`` for ``config`` (computed if None).

    With ``config.slip_correction`` the slip is modelled at ``slip_mass_kg`` (T,), by default the running
    mass of the same RLS without the correction."""
    rate = log.rate_hz
    n = log.n_samples
    sel = rls_selection(log, vehicle, config) if selection is None else selection
    if config.slip_correction:
        if slip_mass_kg is None:
            slip_mass_kg = rls_core(log, vehicle, replace(config, slip_correction=False), sel).mass_kg
        sel = slip_corrected(log, vehicle, config, sel, slip_mass_kg)
    reg, use, h = sel.reg, sel.use, sel.half_window
    r_cfg = config.rls(rate)
    offset = None
    if isinstance(r_cfg, rls.VahidiConfig):
        # y is the kinematic acceleration; rolling resistance and grade are the second parameter
        phi, y = rls.vahidi_regressor(reg.phi_n, reg.accel_mps2)
        phi = np.where(use[None, :, None], phi, 0.0)
        y = np.where(use[None], y, 0.0)
        res = rls.run(r_cfg, phi, y)
        theta = res.theta_hat[0]                       # (T, 2)
        p1 = res.p_cov[0, :, 0, 0]
        th_prev = np.vstack([np.asarray(r_cfg.theta0)[None], theta[:-1]])
        e = y[0] - phi[0, :, 0] * th_prev[:, 0] - phi[0, :, 1] * th_prev[:, 1]
    else:
        phi = np.where(use[None], reg.phi_n, 0.0)
        y = np.where(use[None], reg.y_mps2, 0.0)
        if config.offset == "pooled":
            # y_j - theta_2 of the pooled fit over the selected samples up to j (RlsSensorConfig.offset)
            sums, _ = pooled_sums(reg.phi_n[0], reg.y_mps2[0], use, standstill_speed_mps(log), rate,
                                  config.standstill_s)
            offset = offset_from_sums(sums, average_samples(config.pooled_min_s, rate),
                                      config.correlation_samples(rate), config.offset_prior(vehicle))
            y = np.where(use[None], y - offset[None], 0.0)
        res = rls.run(r_cfg, phi, y)
        theta = res.theta_hat[0]
        p1 = res.p_cov[0]
        th_prev = np.r_[r_cfg.theta0[0], theta[:-1]]
        e = y[0] - phi[0] * th_prev
    e = np.where(use, e, 0.0)
    lam = config.residual_forgetting(rate)
    # exponentially weighted residual variance of the used samples: s_k = lam s_{k-1} + e_k^2
    s_res = lfilter([1.0], [1.0, -lam], e * e)
    n_res = lfilter([1.0], [1.0, -lam], use.astype(float))
    held = np.zeros(n, dtype=bool)
    if isinstance(r_cfg, rls.SlidingWindowConfig):
        r = r_cfg.regularisation[0][0]
        held = ~(1.0 - r * p1 >= r_cfg.min_data_weight)
    upd = use & ~held
    mass = np.asarray(res.mass_kg[0], dtype=float)
    with np.errstate(invalid="ignore", divide="ignore"):
        var_th = np.where(upd, s_res / np.where(n_res > 0, n_res, 1.0) * p1 * config.correlation_samples(rate), 0.0)
    stat_now = mass * mass * np.sqrt(var_th)
    # the uncertainty follows the estimate: held with it where the estimate holds
    stat = supervised_estimate(stat_now[None], upd[None], -1.0)[0]
    seen = np.maximum.accumulate(upd)
    prior_std = config.prior_std(vehicle)
    gain = config.gain_std(vehicle)
    std = np.where(seen, np.sqrt(stat * stat + (mass * gain) ** 2), prior_std)
    stat = np.where(seen, stat, prior_std)
    reliable = seen & (stat <= config.reliable_pct / 100.0 * mass)
    prior_mass = float(1.0 / np.clip(r_cfg.theta0[0], r_cfg.mass_range.theta_min_per_kg,
                                     r_cfg.mass_range.theta_max_per_kg))
    return RlsCore(mass, std, stat, reliable, use, np.where(use, reg.phi_n[0], 0.0), np.where(use, reg.y_mps2[0], 0.0),
                   h, prior_mass, prior_std, offset)


def standstill_speed_mps(log: CheckedLog) -> np.ndarray:
    """The speed the pooled sums judge standstills by: 0 at a masked sample. A gap counts as stopped, since
    a run of them as long as ``RlsSensorConfig.standstill_s`` may hide a standstill, and with it a load
    change (the streams count their gap samples alike)."""
    return np.where(log.masked, 0.0, log.signals["speed_mps"])


def last_used_offset(core: RlsCore) -> float:
    """theta_2 [m/s^2] taken off the last sample that entered the RLS (0 before the first): the log's last
    sample may lie past a long standstill, where the sums start again."""
    used = np.flatnonzero(core.used)
    return float(core.offset_mps2[used[-1]]) if used.size and core.offset_mps2 is not None else 0.0


def rls_trace(log: CheckedLog, vehicle: VehicleParams, config: RlsSensorConfig = RlsSensorConfig()) -> EstimateTrace:
    """The RLS virtual sensor over ``log`` (method ``rls``; ``config.update`` "pooled": the pooled fit)."""
    c = rls_core(log, vehicle, config)
    h = c.half_window
    info = {"variant": config.variant, "update": config.update, "offset": config.offset,
            "slip_correction": config.slip_correction,
            "used_share": float(c.used.mean()), "masked_samples": int(log.masked.sum()),
            "pause_samples": log.pause_samples, "rate_hz": log.rate_hz, "delay_s": h / log.rate_hz}
    if c.offset_mps2 is not None:
        info["final_offset_mps2"] = last_used_offset(c)
    if config.update == "pooled":
        mass_j, std_j, stat_j, own_j = pooled_core(log, vehicle, c, config)
        info.update(standstill_s=config.standstill_s, pooled_min_s=config.pooled_min_s)
    else:
        mass_j, std_j, stat_j, own_j = c.mass_kg, c.std_kg, c.std_stat_kg, c.reliable
    mass = _delay(mass_j, h, c.prior_mass_kg)
    own = _delay(own_j, h, False)
    reliable = own & vehicle_mass_plausible(mass, vehicle)
    info["final_mass_std_stat_kg"] = float(_delay(stat_j, h, c.prior_std_kg)[-1])
    if own[-1] and not reliable[-1]:
        info["note"] = implausible_mass_note(float(mass[-1]), vehicle)
    return EstimateTrace("rls", log.t_s, mass, _delay(std_j, h, c.prior_std_kg), reliable, info=info)


def pooled_std_kg(mass_kg: np.ndarray | float, std_stat_kg: np.ndarray | float, gain_rel_std: float,
                  model_rel_std: float) -> np.ndarray:
    """The pooled estimate's std: its own, the torque gain's and the unmodelled part's, in quadrature."""
    m = np.asarray(mass_kg, dtype=float)
    return np.sqrt(np.asarray(std_stat_kg, dtype=float) ** 2 + (m * gain_rel_std) ** 2 + (m * model_rel_std) ** 2)


def pooled_core(log: CheckedLog, vehicle: VehicleParams, core: RlsCore,
                config: RlsSensorConfig) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(mass, std, statistical std, reliable) at the regressor samples from the pooled fit over the RLS's
    selected samples (:mod:`hdvmass.sensor.pooled`): held between valid fits, the prior before the first.
    ``reliable``: the current fit is valid and its own std within ``config.reliable_pct`` of the mass."""
    rate = log.rate_hz
    fit = pooled_fit(core.phi_n, core.y_mps2, core.used, standstill_speed_mps(log), rate, config.standstill_s,
                     average_samples(config.pooled_min_s, rate), config.correlation_samples(rate))
    std = pooled_std_kg(fit.mass_kg, fit.std_stat_kg, config.gain_std(vehicle), config.model_rel_std)
    t = np.arange(fit.valid.size)
    last = np.maximum.accumulate(np.where(fit.valid, t, -1))
    at = np.maximum(last, 0)
    held = last >= 0
    mass = np.where(held, fit.mass_kg[at], core.prior_mass_kg)
    stat = np.where(held, fit.std_stat_kg[at], core.prior_std_kg)
    std = np.where(held, std[at], core.prior_std_kg)
    # after a long standstill the held mass may be another load's: reliable again once the new fit is valid
    current = held & (np.cumsum(fit.restart)[at] == np.cumsum(fit.restart))
    return mass, std, stat, current & (stat <= config.reliable_pct / 100.0 * mass)


# The RLS a supervisor was trained on: the rls_label stage's, i.e. the thesis criteria plus the
# accelerator pressed (preprocess.criteria.pedal_applied), without the sensor's drive-force selection.
# The supervisor reads the RLS mass as an input, so it must see the RLS it learnt from; with the
# drive-force selection added, a development supervisor let unconverged estimates through (max error 26 %).
THESIS_RLS = RlsSensorConfig(min_net_force_n=None, regressors=RegressorConfig(exclude_pedal_released=True))
# The supervised RLS of the sensor: that RLS with the ECU torque's offset taken off y by the pooled fit's
# constant term (RlsSensorConfig.offset). Its supervisor still reads THESIS_RLS's mass, the input it learnt
# from: fed the corrected mass instead, the multi_mass supervisor never flagged 2 of the benchmark's 40
# press-and-release runs, which then kept the start value.
SUPERVISED_RLS = replace(THESIS_RLS, offset="pooled")


@dataclass(frozen=True)
class SupervisorSettings:
    """How a supervisor checkpoint is run: its rate, decision threshold and sequence length (thesis 4.2)."""

    rate_hz: float
    threshold: float
    sequence_s: float = 120.0
    start_mass_kg: float | None = None  # None: mid-way between the vehicle's unladen and maximum mass
    # the estimate is the mean RLS mass over the last average_s seconds of reliable samples
    # (hdvmass.estimation.supervised; 0: the latest reliable sample, thesis figure 4.1)
    average_s: float = 0.0

    def __post_init__(self) -> None:
        a = self.average_s
        if isinstance(a, bool) or not isinstance(a, (int, float)) or not math.isfinite(a) or a < 0:
            raise ConfigError(f"supervised RLS average_s = {a!r}: expected a number of seconds >= 0")
        r = self.rate_hz
        if isinstance(r, bool) or not isinstance(r, numbers.Real) or not math.isfinite(r) or r <= 0:
            raise ConfigError(f"supervisor rate_hz = {r!r}: expected a sample rate > 0 Hz")
        th = self.threshold
        if isinstance(th, bool) or not isinstance(th, numbers.Real) or not math.isfinite(th):
            raise ConfigError(f"supervisor threshold = {th!r}: expected a finite number (a probability)")
        q = self.sequence_s
        if isinstance(q, bool) or not isinstance(q, numbers.Real) or not math.isfinite(q) or q <= 0:
            raise ConfigError(f"supervisor sequence_s = {q!r}: expected a sequence length in seconds > 0")
        m = self.start_mass_kg
        if m is not None and (isinstance(m, bool) or not isinstance(m, numbers.Real) or not math.isfinite(m)
                              or m <= 0):
            raise ConfigError(f"supervised RLS start_mass_kg = {m!r}: expected a mass in kg > 0, or None "
                              "(mid-way between the vehicle's unladen and maximum mass)")

    @classmethod
    def from_checkpoint(cls, ckpt: Checkpoint, sequence_s: float = 120.0,
                        average_s: float | None = None) -> SupervisorSettings:
        """Rate and threshold from the checkpoint; ``average_s`` None: the one stored with it by the stage
        (``extra.average_reliable_s``; 0 for a checkpoint without it)."""
        if "rate_hz" not in ckpt.extra or "threshold" not in ckpt.extra:
            raise DataError("supervisor checkpoint: extra.rate_hz and extra.threshold are required (written by "
                            f"the train_supervisor stage); it has {sorted(ckpt.extra)}")
        rate_hz, threshold = ckpt.extra["rate_hz"], ckpt.extra["threshold"]
        try:
            # numbers as the stage writes them: a string or NaN here is a damaged file
            settings = cls(rate_hz, threshold, sequence_s)
        except ConfigError as exc:
            raise DataError(f"supervisor checkpoint: {exc} (its extra.rate_hz / extra.threshold)") from None
        rate_hz, threshold = float(settings.rate_hz), float(settings.threshold)
        if average_s is None:
            stored = ckpt.extra.get("average_reliable_s", 0.0)
            if isinstance(stored, bool) or not isinstance(stored, (int, float)) or not math.isfinite(stored) \
                    or stored < 0:
                raise DataError(f"supervisor checkpoint: extra.average_reliable_s = {stored!r}: expected seconds >= 0")
            average_s = float(stored)
        return cls(rate_hz, threshold, sequence_s, average_s=average_s)


def _check_rate(log: CheckedLog, rate_hz: float, what: str) -> None:
    if log.rate_hz < rate_hz - 1e-9:
        raise DataError(f"{log.name}: sampled at {log.rate_hz:g} Hz, below the {what}'s {rate_hz:g} Hz: "
                        f"expected a log at >= {rate_hz:g} Hz (it is resampled down, never up)")


def _to_rate(idx_rate_hz: float, n: int, rate_hz: float, n_out: int) -> np.ndarray:
    """For each of n samples at rate_hz, the index of the sample at idx_rate_hz in force."""
    return np.minimum((np.arange(n) * idx_rate_hz / rate_hz + 1e-9).astype(np.int64), n_out - 1)


# supervisor inputs the sensor computes from its own RLS, not columns of the log
RLS_DERIVED_INPUTS = ("mass_hat_kg", "excitation_db", "mass_hat_rate_pct_per_s")


def supervisor_log_columns(supervisor: Checkpoint) -> list[str]:
    """The supervisor's inputs that a log must carry (all but :data:`RLS_DERIVED_INPUTS`)."""
    return [f for f in supervisor.feature_names if f not in RLS_DERIVED_INPUTS]


def supervisor_inputs(log: CheckedLog, core: RlsCore, features: tuple[str, ...], window_s: float) -> np.ndarray:
    """(T, F) supervisor inputs at the log rate: signals, the RLS mass, excitation features."""
    cols = {}
    extra = None
    for f in features:
        if f == "mass_hat_kg":
            cols[f] = core.mass_kg
        elif f in RLS_DERIVED_INPUTS:
            if extra is None:
                extra = excitation_features(core.phi_n[None], core.mass_kg[None], log.rate_hz, window_s)
            cols[f] = extra[f][0]
        elif f in log.signals:
            cols[f] = log.signals[f].astype(float)
        else:
            raise DataError(f"{log.name}: the supervisor needs column '{f}', which the log lacks "
                            f"(its inputs are {list(features)})")
    return np.stack([cols[f] for f in features], axis=-1)


def supervised_trace(log: CheckedLog, vehicle: VehicleParams, supervisor: Checkpoint,
                     settings: SupervisorSettings, config: RlsSensorConfig = SUPERVISED_RLS) -> EstimateTrace:
    """Supervised RLS (thesis figure 4.1): updated from the RLS while the supervisor says reliable (the
    latest estimate, or their mean over ``settings.average_s`` of reliable time), held otherwise."""
    from hdvmass.learning.train import predict

    if supervisor.kind != "supervisor" or supervisor.input_normaliser is None:
        raise ConfigError("supervised-rls: expected a supervisor checkpoint with its input normalisation")
    if supervisor.vehicle != vehicle.name:
        raise ConfigError(f"supervised-rls: the supervisor was trained for vehicle {supervisor.vehicle!r}, "
                          f"not {vehicle.name!r}")
    _check_rate(log, settings.rate_hz, "supervisor")
    selection = rls_selection(log, vehicle, config)
    # the supervisor reads the mass of the RLS it was trained on: with the offset or slip correction on, the
    # uncorrected one (the same selection and window, so the same excitation to judge); the estimate is the
    # corrected RLS's
    plain = config.offset == "none" and not config.slip_correction
    seen_by_supervisor = None if plain else rls_core(log, vehicle, replace(config, offset="none",
                                                                          slip_correction=False), selection)
    # the slip correction models the slip at the mass of the RLS without it, which with no offset
    # correction is the one the supervisor reads: computed once
    slip_mass_kg = (seen_by_supervisor.mass_kg if config.slip_correction and config.offset == "none" else None)
    core = rls_core(log, vehicle, config, selection, slip_mass_kg)
    if seen_by_supervisor is None:
        seen_by_supervisor = core
    x = supervisor_inputs(log, seen_by_supervisor, supervisor.feature_names, config.window_s)
    xr = resample_continuous(x.T, log.rate_hz, settings.rate_hz).T.astype(np.float32)
    # the network runs on sequences of the length it was trained on, one after the other from a zero state
    length = max(1, int(round(settings.sequence_s * settings.rate_hz)))
    n_seq = int(math.ceil(xr.shape[0] / length))
    padded = np.pad(xr, ((0, n_seq * length - xr.shape[0]), (0, 0)), mode="edge")
    proba = predict(supervisor.model, supervisor.input_normaliser.transform(padded.reshape(n_seq, length, -1)))
    proba = proba.reshape(-1)[: xr.shape[0]]
    flag = (proba >= settings.threshold)[_to_rate(settings.rate_hz, log.n_samples, log.rate_hz, xr.shape[0])]
    reliable = flag & core.used
    start = settings.start_mass_kg
    if start is None:
        start = 0.5 * (vehicle.body.mass_unladen_kg + vehicle.body.mass_max_kg)
    # the std of a mean of RLS estimates that share most of their window is not their std over sqrt(n):
    # it is bounded by the mean of their stds (fully correlated), which is what is reported
    n_avg = average_samples(settings.average_s, log.rate_hz)
    m = supervised_estimate(core.mass_kg[None], reliable[None], start, n_avg)[0]
    s = supervised_estimate(core.std_kg[None], reliable[None], core.prior_std_kg, n_avg)[0]
    h = core.half_window
    seen = _delay(np.maximum.accumulate(reliable), h, False)
    m, s = _delay(m, h, start), _delay(s, h, core.prior_std_kg)
    # the supervisor judges the excitation, not the RLS's own spread nor whether the mass can be right
    tight = s <= SUPERVISED_MAX_REL_STD * m
    plausible = vehicle_mass_plausible(m, vehicle)
    info = {"variant": config.variant, "offset": config.offset, "slip_correction": config.slip_correction,
            "updating_share": float(_delay(reliable, h, False).mean()),
            "flag_share": float(flag.mean()), "used_share": float(core.used.mean()),
            "masked_samples": int(log.masked.sum()), "pause_samples": log.pause_samples, "rate_hz": log.rate_hz,
            "supervisor_rate_hz": settings.rate_hz, "threshold": settings.threshold,
            "average_s": settings.average_s}
    if core.offset_mps2 is not None:
        info["final_offset_mps2"] = last_used_offset(core)
    if seen[-1] and not plausible[-1]:
        info["note"] = implausible_mass_note(float(m[-1]), vehicle)
    elif seen[-1] and not tight[-1]:
        info["note"] = (f"std {s[-1]:.0f} kg is {100 * s[-1] / m[-1]:.0f} % of the estimate, above "
                        f"{100 * SUPERVISED_MAX_REL_STD:.0f} %: not reliable whatever the supervisor says")
    return EstimateTrace("supervised-rls", log.t_s, m, s, seen & tight & plausible, info=info)


WINDOW_STARTS = ("onset", "rolling")
ELEVATION_REFERENCES = ("standstill", "none")


@dataclass(frozen=True)
class LearnedSettings:
    """How a seq-to-one estimator runs on a log.

    n_steps, rate_hz: the training window (from the checkpoint).
    window_start: where windows begin.

    * ``"onset"`` (default): at the onset of a pedal manoeuvre - the pedal
      steady (changes below ``onset_step_pct`` per network sample) for
      ``onset_quiet_s``, then a change of at least ``onset_step_pct`` - the
      window starting at the last steady sample. That is how every training
      window begins (thesis 5.2: steady speed and pedal, then a pedal step or
      ramp at t = 0); a window cut at an arbitrary time is outside the
      training distribution, and a network trained on aligned windows can be
      several times less accurate there. At most ``max_windows`` windows run
      at once (later onsets wait for a free one).
    * ``"rolling"``: a window ends every ``hop_s``, wherever the manoeuvre is.

    accel_min_mps2: a window counts as excited ("reliable") when it lies
        inside the selection criteria and the speed rises by at least this
        much per second over it: the thesis finds the truck networks accurate
        only under acceleration (T1-T4) and not at constant speed or coasting
        (T5-T6). ``require_criteria`` False and ``accel_min_mps2`` None make
        every window reliable: the bus network was trained and tested
        (table 5.2) on whole start-cruise-stop cycles, in every gear.

    :meth:`from_checkpoint` picks the policy that matches the network's
    training windows: networks with a pedal input (the truck's N1-N4,
    windows opening at a pedal manoeuvre) get ``onset`` with the criteria;
    the others (the bus: consecutive windows cut from whole cycles) get
    ``rolling`` with hop = one window, every window reliable.
    rel_std: std / mass of one window's estimate when the checkpoint has no
        calibrated std model (from the validation MAPE: for Gaussian errors,
        std = sqrt(pi / 2) x mean |error|).
    std_model: the window std as a function of its acceleration, calibrated
        on logs the network never saw (:mod:`hdvmass.sensor.calibration`,
        written by ``train_estimator`` for the truck networks); None: rel_std.
    elevation_reference: what a network's elevation input is measured from:
        ``"standstill"`` (default), the elevation at the last standstill, as
        the training runs start at rest at 0 m
        (:func:`elevation_since_standstill`); ``"none"``: the log's elevation
        as it is (a network trained on absolute heights).
    """

    n_steps: int
    rate_hz: float
    rel_std: float
    window_start: str = "onset"
    hop_s: float = 1.0
    onset_step_pct: float = 1.0
    onset_quiet_s: float = 1.0
    max_windows: int = 10
    accel_min_mps2: float | None = 0.05
    require_criteria: bool = True
    std_model: RelStdModel | None = None
    elevation_reference: str = "standstill"

    def __post_init__(self) -> None:
        if self.window_start not in WINDOW_STARTS:
            raise ConfigError(f"window_start = {self.window_start!r}: expected one of {list(WINDOW_STARTS)}")
        if self.elevation_reference not in ELEVATION_REFERENCES:
            raise ConfigError(f"elevation_reference = {self.elevation_reference!r}: expected one of "
                              f"{list(ELEVATION_REFERENCES)}")
        bad = {k: v for k, v in (("n_steps", self.n_steps), ("max_windows", self.max_windows))
               if isinstance(v, bool) or not isinstance(v, numbers.Integral) or v < (2 if k == "n_steps" else 1)}
        bad.update({k: v for k, v in (("rate_hz", self.rate_hz), ("rel_std", self.rel_std),
                                      ("hop_s", self.hop_s), ("onset_step_pct", self.onset_step_pct),
                                      ("onset_quiet_s", self.onset_quiet_s))
                    if isinstance(v, bool) or not isinstance(v, numbers.Real) or not math.isfinite(v)
                    or v < 0 or (k in ("rate_hz", "hop_s", "onset_step_pct") and v == 0)})
        a = self.accel_min_mps2
        if a is not None and (isinstance(a, bool) or not isinstance(a, numbers.Real) or not math.isfinite(a)):
            bad["accel_min_mps2"] = a
        if bad:
            raise ConfigError(f"learned estimator settings {bad}: expected n_steps >= 2 and max_windows >= 1 "
                              "(whole numbers), rate_hz, hop_s and onset_step_pct > 0, rel_std and onset_quiet_s "
                              ">= 0, accel_min_mps2 a number or None (all finite)")

    @property
    def quiet_samples(self) -> int:
        return max(1, int(round(self.onset_quiet_s * self.rate_hz)))

    @classmethod
    def from_checkpoint(cls, ckpt: Checkpoint, **overrides: Any) -> LearnedSettings:
        metrics = ckpt.extra.get("metrics", {}) if isinstance(ckpt.extra, dict) else {}
        spec = ckpt.extra.get("spec", {}) if isinstance(ckpt.extra, dict) else {}
        n_steps, rate = metrics.get("n_steps"), metrics.get("rate_hz", spec.get("rate_hz"))
        if n_steps is None or rate is None:
            raise DataError("estimator checkpoint: extra.metrics.n_steps and rate_hz are required (written by "
                            "the train_estimator stage)")
        if isinstance(n_steps, float) and n_steps.is_integer():
            n_steps = int(n_steps)
        if isinstance(n_steps, bool) or not isinstance(n_steps, int) or n_steps < 2 \
                or isinstance(rate, bool) or not isinstance(rate, (int, float)) or not math.isfinite(rate) or rate <= 0:
            raise DataError(f"estimator checkpoint: extra.metrics.n_steps = {n_steps!r}, rate_hz = {rate!r}: "
                            "expected a whole number of steps >= 2 and a sample rate > 0 Hz")
        mape = metrics.get("val_mape_pct")
        rel = math.sqrt(math.pi / 2.0) * float(mape) / 100.0 if mape is not None else 0.05
        if "pedal_pct" not in ckpt.feature_names:
            defaults: dict[str, Any] = {"window_start": "rolling", "hop_s": n_steps / rate, "accel_min_mps2": None,
                                        "require_criteria": False}
            overrides = {**defaults, **overrides}
        if isinstance(metrics.get("std_model"), dict) and "std_model" not in overrides:
            overrides = {**overrides, "std_model": RelStdModel.from_dict(metrics["std_model"])}
        settings = cls(n_steps, rate, rel, **overrides)
        sm = settings.std_model
        if sm is not None and (settings.accel_min_mps2 is None or settings.accel_min_mps2 < sm.accel_min_mps2):
            # weaker windows than the calibration saw would get the std of the weakest it saw: too small
            raise ConfigError(f"accel_min_mps2 = {settings.accel_min_mps2}: the checkpoint's std model was "
                              f"calibrated on windows with a >= {sm.accel_min_mps2:g} m/s^2; expected at least "
                              "that (or std_model=None)")
        return settings

    def window_rel_std(self, accel_mps2: np.ndarray | float) -> np.ndarray:
        """std / mass of windows with these mean accelerations."""
        if self.std_model is None:
            return np.full(np.shape(accel_mps2), self.rel_std)
        return self.std_model.rel_std(accel_mps2)

    def window_reliable(self, inside: np.ndarray, accel_mps2: np.ndarray) -> np.ndarray:
        """inside: no masked sample (and, when required, inside the criteria) throughout the window."""
        ok = inside
        if self.accel_min_mps2 is not None:
            ok = ok & (accel_mps2 >= self.accel_min_mps2)
        return ok


def onset(pedal_pct: np.ndarray, k: int, settings: LearnedSettings) -> bool:
    """Whether a pedal manoeuvre starts between network samples k - 1 and k (see LearnedSettings)."""
    if k < 1 or abs(pedal_pct[k] - pedal_pct[k - 1]) < settings.onset_step_pct:
        return False
    before = pedal_pct[max(0, k - 1 - settings.quiet_samples): k]
    return bool(np.all(np.abs(np.diff(before)) < settings.onset_step_pct))


def window_starts(pedal_pct: np.ndarray | None, n_samples: int, settings: LearnedSettings) -> np.ndarray:
    """First network sample of every window (the last one must fit in the log)."""
    n = settings.n_steps
    if settings.window_start == "rolling" or pedal_pct is None:
        hop = max(1, int(round(settings.hop_s * settings.rate_hz)))
        return np.arange(n - 1, n_samples, hop) - (n - 1)
    d = np.abs(np.diff(pedal_pct))
    big = np.r_[False, d >= settings.onset_step_pct]
    starts: list[int] = []
    for k in np.flatnonzero(big):
        if not onset(pedal_pct, int(k), settings):
            continue
        s = int(k) - 1
        # a window started at s' is still running at sample k when s' + n - 1 >= k
        if sum(1 for s2 in starts[-settings.max_windows:] if s2 >= s - n + 2) < settings.max_windows:
            starts.append(s)
    out = np.array(starts, dtype=np.int64)
    return out[out + n <= n_samples]


@dataclass(frozen=True)
class LearnedWindows:
    """The network's windows over one log, in the order the stream completes them."""

    t_end_s: np.ndarray       # (n_windows,) time of each window's last network sample
    mass_kg: np.ndarray       # (n_windows,) the network's output
    reliable: np.ndarray      # (n_windows,) bool, see LearnedSettings.window_reliable
    accel_mps2: np.ndarray    # (n_windows,) speed rise over the window / its length
    info: dict[str, Any]


# A network input that the sensor takes relative to a reference, as the network saw it in training
ELEVATION_INPUT = "elevation_m"


def elevation_since_standstill(elevation_m: np.ndarray, speed_mps: np.ndarray, usable: np.ndarray) -> np.ndarray:
    """The elevation above the last standstill (speed <= STANDSTILL_MPS at a usable sample) at or before each
    sample; above the first sample before any. The bus network's training runs each start at rest at
    elevation 0 (the simulator's datum), so it learnt a climb from a stop, not a height above the sea
    (training runs on through the stops between a run's three cycles: docs/virtual_load_sensor.md):
    fed as the log has it, the 24 bus_test runs lifted by 300 m read 10.5 % off on average, up to 23 %, all
    reliable (benchmarks/bus_elevation_reference.py). Causal: the streams do the same sample by sample.
    float32 in and out, as the network's inputs."""
    n = elevation_m.shape[0]
    standing = usable & (speed_mps <= STANDSTILL_MPS)
    standing[0] = True   # the reference before any standstill: the first sample
    ref = np.maximum.accumulate(np.where(standing, np.arange(n), 0))
    return elevation_m - elevation_m[ref]


def learned_windows(log: CheckedLog, vehicle: VehicleParams, estimator: Checkpoint, settings: LearnedSettings,
                    config: RlsSensorConfig = RlsSensorConfig()) -> LearnedWindows:
    """Every window the seq-to-one network runs on over ``log`` (see :func:`learned_trace`)."""
    from hdvmass.learning.estimator_data import predict_mass_kg

    if estimator.kind != "estimator" or estimator.label_normaliser is None:
        raise ConfigError("lstm: expected an estimator checkpoint with its label normalisation")
    if estimator.vehicle != vehicle.name:
        raise ConfigError(f"lstm: the estimator was trained for vehicle {estimator.vehicle!r}, not {vehicle.name!r}")
    features = list(estimator.feature_names)
    logged = source_columns(features)
    missing = [f for f in logged if f not in log.signals]
    if missing:
        raise DataError(f"{log.name}: missing column(s) {missing}; the network's inputs are "
                        f"{features} (derived ones from {logged})")
    if settings.require_criteria and "gear" not in log.signals:
        raise DataError(f"{log.name}: missing column 'gear': the network's windows are selected by the gear "
                        "(LearnedSettings.require_criteria)")
    rate_m = settings.rate_hz
    _check_rate(log, rate_m, "network")
    x = np.stack([log.signals[f].astype(float) for f in logged], axis=0)
    xl = resample_continuous(x, log.rate_hz, rate_m)   # (F_logged, N)
    # derived inputs at the network's rate over the whole log, as preprocess does over a whole run
    cols = add_derived({f: xl[i][None] for i, f in enumerate(logged)}, features, rate_m,
                       derived_window_s(estimator))
    xr = np.stack([cols[f][0] for f in features], axis=-1).astype(np.float32)   # (N, F)
    n_m = xr.shape[0]
    n_steps = settings.n_steps
    if n_m < n_steps:
        raise DataError(f"{log.name}: {log.t_s[-1] - log.t_s[0]:.1f} s is shorter than the network's "
                        f"{n_steps / rate_m:g} s window")
    masked = resample_discrete(log.masked, log.rate_hz, rate_m)[:n_m]
    if settings.elevation_reference == "standstill" and ELEVATION_INPUT in features and "speed_mps" in features:
        i_e, i_v = features.index(ELEVATION_INPUT), features.index("speed_mps")
        xr[:, i_e] = elevation_since_standstill(xr[:, i_e], xr[:, i_v], ~masked)
    crit_cols = {c: resample_discrete(log.signals[c], log.rate_hz, rate_m)[:n_m] for c in
                 ("gear", "clutch_engaged", "brake_pct") if c in log.signals}
    speed = xr[:, features.index("speed_mps")].astype(float) if "speed_mps" in \
        features else resample_continuous(log.signals["speed_mps"], log.rate_hz, rate_m)[:n_m]
    crit_cols["speed_mps"] = speed
    ok = ~masked
    if settings.require_criteria:
        ok &= config.criteria_for(vehicle).mask(pd.DataFrame(crit_cols))
    pedal = None
    if "pedal_pct" in features:
        pedal = xr[:, features.index("pedal_pct")].astype(float)
    elif "pedal_pct" in log.signals:
        pedal = resample_continuous(log.signals["pedal_pct"], log.rate_hz, rate_m)[:n_m]
    t_m = log.t_s[0] + np.arange(n_m) / rate_m
    starts = window_starts(pedal, n_m, settings)
    ends = starts + n_steps - 1
    if starts.size:
        windows = np.lib.stride_tricks.sliding_window_view(xr, (n_steps, xr.shape[1]))[:, 0][starts]
        m_win = predict_mass_kg(estimator, windows)
    else:
        m_win = np.zeros(0)
    # window reliability: inside the criteria throughout, and accelerating
    ok_c = np.r_[0, np.cumsum(~ok)]
    inside = (ok_c[ends + 1] - ok_c[starts]) == 0
    accel = (speed[ends] - speed[starts]) / ((n_steps - 1) / rate_m)
    rel_win = settings.window_reliable(inside, accel)
    # windows that end on the same sample are taken in start order, as the stream takes them
    order = np.lexsort((starts, ends))
    info = {"network_rate_hz": rate_m, "window_s": n_steps / rate_m, "window_start": settings.window_start,
            "n_windows": int(ends.size), "reliable_windows": int(rel_win.sum()), "rel_std": settings.rel_std,
            "std_model": settings.std_model is not None, "rate_hz": log.rate_hz,
            "masked_samples": int(log.masked.sum()), "pause_samples": log.pause_samples}
    return LearnedWindows(t_m[ends[order]], m_win[order], rel_win[order], accel[order], info)


def learned_trace(log: CheckedLog, vehicle: VehicleParams, estimator: Checkpoint, settings: LearnedSettings,
                  config: RlsSensorConfig = RlsSensorConfig()) -> EstimateTrace:
    """A seq-to-one LSTM/GRU estimator on windows of its training length (method ``lstm``).

    The network was trained on windows of n_steps from a zero state, so it is
    run exactly so: each window from a zero state (carrying the state across
    windows would feed it sequences longer than any it saw), starting where
    training windows start (see :class:`LearnedSettings`). The estimate is the
    mean of the reliable windows' outputs so far (the latest window's before
    the first); its std the mean of their stds (LearnedSettings.window_rel_std;
    their errors share the run's sensor draws, so they do not average out); a
    sample shows the windows that ended at or before it.
    """
    w = learned_windows(log, vehicle, estimator, settings, config)
    m_win, rel_win = w.mass_kg, w.reliable
    rs_win = settings.window_rel_std(w.accel_mps2)
    csum = np.cumsum(np.where(rel_win, m_win, 0.0))
    rsum = np.cumsum(np.where(rel_win, rs_win, 0.0))
    ccount = np.cumsum(rel_win)
    est_win = np.where(ccount > 0, csum / np.maximum(ccount, 1), m_win)
    rs_est = np.where(ccount > 0, rsum / np.maximum(ccount, 1), rs_win)
    seen_win = ccount > 0
    # each log sample shows the latest window that had ended by then
    n_win = w.t_end_s.size
    k = np.searchsorted(w.t_end_s, log.t_s + 1e-9, side="right") - 1 if n_win else np.full(log.n_samples, -1)
    before = k < 0
    kk = np.maximum(k, 0)
    lo, hi = learned_range_kg(estimator)
    start_mass = 0.5 * (lo + hi)
    prior_std = learned_prior_std_kg(estimator)
    if n_win:
        mass = np.where(before, start_mass, est_win[kk])
        own = ~before & seen_win[kk]
        std = np.where(before, prior_std, mass * rs_est[kk])
    else:
        mass = np.full(log.n_samples, start_mass)
        own = np.zeros(log.n_samples, dtype=bool)
        std = np.full(log.n_samples, prior_std)
    inside = inside_network_range(mass, lo, hi)
    plausible = vehicle_mass_plausible(mass, vehicle)
    info = dict(w.info)
    if own[-1] and not inside[-1]:
        info["note"] = (f"{mass[-1]:.0f} kg is at the edge of the network's training range ({lo:.0f}..{hi:.0f} kg): "
                        "the mass may lie beyond it; not reliable (use the network of the next range, or the RLS)")
    elif own[-1] and not plausible[-1]:
        info["note"] = implausible_mass_note(float(mass[-1]), vehicle)
    elif not n_win or before[-1]:
        info["note"] = "no window of the network ran on this log: the estimate is the middle of its range"
    return EstimateTrace("lstm", log.t_s, mass, std, own & inside & plausible, info=info)


def learned_range_kg(estimator: Checkpoint) -> tuple[float, float]:
    """The masses a seq-to-one network was trained on, (lo, hi) in kg (its label normalisation)."""
    assert estimator.label_normaliser is not None
    return float(estimator.label_normaliser.x_min[0]), float(estimator.label_normaliser.x_max[0])


def learned_prior_std_kg(estimator: Checkpoint) -> float:
    """std before any window: a mass uniform over the network's range, span / sqrt(12)."""
    lo, hi = learned_range_kg(estimator)
    return (hi - lo) / math.sqrt(12.0)
