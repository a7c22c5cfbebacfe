"""Calibrate a truck network's window std on simulated logs it never saw (:mod:`hdvmass.sensor.calibration`).

Pure apart from the simulator run: the logs are made in memory
(:func:`hdvmass.sensor.simlogs.random_ramp_logs`) from the training
catalogue's ranges, the network runs on them exactly as the sensor runs it
(:func:`hdvmass.sensor.batch.learned_windows`), and the reliable windows'
errors against the true mass set the std model.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from hdvmass.errors import ConfigError, DataError, reject_unknown_keys, require_number
from hdvmass.physics.effects import Effects
from hdvmass.physics.vehicle import VehicleParams
from hdvmass.scenarios.catalogues import EstimatorSpec as CatalogueSpec
from hdvmass.sensor.calibration import RelStdModel, fit_rel_std_model

if TYPE_CHECKING:  # torch only where a network runs
    from hdvmass.learning.checkpoint import Checkpoint

__all__ = ["CalibrationDesign", "calibrate_estimator"]


@dataclass(frozen=True)
class CalibrationDesign:
    """``train_estimator.calibration``: how many logs, how long, which coverage of mass +- k_std std."""

    n_logs: int = 1200
    duration_s: float = 20.0
    coverage: float = 0.95
    k_std: float = 2.0

    def __post_init__(self) -> None:
        where = "train_estimator.calibration"
        if isinstance(self.n_logs, bool) or not isinstance(self.n_logs, int) or self.n_logs < 1:
            raise ConfigError(f"{where}.n_logs = {self.n_logs!r}: expected an integer >= 1")
        # each value named by its own key, a number in its range (a float, whatever YAML read it as)
        object.__setattr__(self, "duration_s", require_number(self.duration_s, f"{where}.duration_s", 0.0,
                                                              math.inf, "a number of seconds > 0"))
        coverage = require_number(self.coverage, f"{where}.coverage", 0.0, 1.0, "a probability in (0, 1)")
        if coverage == 1.0:
            raise ConfigError(f"{where}.coverage = {self.coverage!r}: expected a probability in (0, 1)")
        object.__setattr__(self, "coverage", coverage)
        object.__setattr__(self, "k_std", require_number(self.k_std, f"{where}.k_std", 0.0, math.inf,
                                                         "a number of standard deviations > 0"))

    @classmethod
    def from_params(cls, raw: Mapping[str, Any]) -> CalibrationDesign:
        reject_unknown_keys("train_estimator.calibration", raw, cls.__dataclass_fields__)
        return cls(**raw)


def calibrate_estimator(ckpt: Checkpoint, vehicle: VehicleParams, effects: Effects, catalogue: CatalogueSpec,
                        design: CalibrationDesign, seed: int, dt_s: float = 0.01) -> tuple[RelStdModel, dict]:
    """Std model of one onset-windowed (truck) network and what it was fitted on.

    Manoeuvres: the ranges of ``catalogue`` (the training catalogue: initial
    speeds, pedals, ramp times), drawn continuously; masses over the
    network's training range. Returns the model and a summary for the metrics.
    """
    from hdvmass.dataprep.derived import source_columns
    from hdvmass.sensor import batch
    from hdvmass.sensor.config import RlsSensorConfig
    from hdvmass.sensor.log_check import check_log
    from hdvmass.sensor.simlogs import random_ramp_logs

    settings = batch.LearnedSettings.from_checkpoint(ckpt)
    if settings.window_start != "onset" or settings.accel_min_mps2 is None:
        raise ConfigError(f"calibrate_estimator: a network with onset windows and an acceleration threshold "
                          f"(a pedal input) was expected, got window_start = {settings.window_start!r}")
    lo, hi = float(ckpt.label_normaliser.x_min[0]), float(ckpt.label_normaliser.x_max[0])
    pedals = (*catalogue.initial_pedals_pct, *catalogue.final_pedals_pct)
    logs = random_ramp_logs(
        vehicle, (lo, hi), design.n_logs, seed,
        initial_speed_kph=(min(catalogue.initial_speeds_kph), max(catalogue.initial_speeds_kph)),
        pedal_pct=(min(pedals), max(pedals)),
        ramp_time_s=(min(catalogue.ramp_times_s), max(catalogue.ramp_times_s)),
        duration_s=design.duration_s, sample_rate_hz=catalogue.sample_rate_hz, effects=effects, dt_s=dt_s)
    needed = list(dict.fromkeys([*source_columns(ckpt.feature_names), "speed_mps", "gear"]))
    config = RlsSensorConfig()  # what `hdvmass estimate --method lstm` runs with
    errors, accels = [], []
    for i, (df, scenario) in enumerate(logs):
        log = check_log(df.drop(columns=[c for c in df.columns if c.startswith("true_")]), vehicle, needed,
                        f"calibration log {i}")
        w = batch.learned_windows(log, vehicle, ckpt, settings, config)
        m_true = float(scenario["mass_kg"])
        errors.append(w.mass_kg[w.reliable] / m_true - 1.0)
        accels.append(w.accel_mps2[w.reliable])
    e, a = np.concatenate(errors), np.concatenate(accels)
    if e.size == 0:
        raise DataError(f"calibrate_estimator: none of {design.n_logs} calibration logs has a reliable window")
    model = fit_rel_std_model(e, a, coverage=design.coverage, k_std=design.k_std,
                              accel_min_mps2=float(settings.accel_min_mps2))
    inside = np.abs(e) <= design.k_std * model.rel_std(a)
    summary = {
        "n_logs": design.n_logs, "duration_s": design.duration_s, "n_reliable_windows": int(e.size),
        "mass_range_kg": [lo, hi], "coverage_target": design.coverage, "k_std": design.k_std,
        "coverage_all_windows": float(inside.mean()),
        "coverage_conformal_half": float(inside[1::2].mean()),
        "abs_pct_error_mean": float(100 * np.abs(e).mean()),
        "rel_std_pct_median": float(100 * np.median(model.rel_std(a))),
    }
    return model, summary
