"""Edge of the `rls_label` stage: RLS over the prepared supervisor data, labels, windows, reports."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from tqdm import tqdm

from hdvmass.config import dataset_seed
from hdvmass.dataprep.prepare import minmax_stats
from hdvmass.dataprep.tables import to_wide
from hdvmass.errors import ConfigError, require_number
from hdvmass.estimation.labelling import (VARIANTS, balanced_window_split, estimate_mass,
                                         estimate_mass_and_regressors, excitation_features, regressor_config,
                                         reliability_labels, rls_config)
from hdvmass.estimation.regressors import REQUIRED
from hdvmass.io.atomic import StagedOutputs
from hdvmass.io.parquet import read_dataset, scenario_table, write_dataset
from hdvmass.physics.vehicle import VehicleParams

SUPERVISOR_INPUTS = ["speed_mps", "engine_speed_rpm", "engine_torque_nm", "accel_mps2"]  # thesis 4.2, + m_hat
LABELS = ("label", "label_gain_free")  # the thesis's label, and the one without the run's torque error


def _number(rp: dict[str, Any], key: str, default: float, lo: float, hi: float, expected: str) -> float:
    return require_number(rp.get(key, default), f"rls.{key}", lo, hi, expected)


def _names(rp: dict[str, Any], key: str, default: list[str]) -> list[str]:
    v = rp.get(key, default)
    if not isinstance(v, list) or not all(isinstance(x, str) for x in v):
        raise ConfigError(f"rls.{key} = {v!r}: expected a list of dataset names")
    return v


def rls_settings(rp: Any, rate_hz: float = 100.0) -> dict[str, Any]:
    """``params['rls']``, every value checked before any data is read (``rate_hz``: a rate to build the RLS
    configs at; the data's own rate sets the window's samples)."""
    if not isinstance(rp, dict):
        raise ConfigError("params: required key 'rls' is missing")
    missing = [k for k in ("window_s", "reliable_threshold_pct", "supervisor_sequence_s", "split",
                           "report_times_s") if k not in rp]
    if missing:
        raise ConfigError(f"rls: required key(s) {missing} missing")
    _number(rp, "window_s", 120, 0.0, 1e6, "seconds > 0")
    _number(rp, "regularisation", 1e6, 0.0, float("inf"), "a number > 0")
    _number(rp, "theta0_per_kg", 1e-4, 0.0, 1.0, "1 / (a start mass in kg), > 0")
    for key in ("forgetting", "forgetting_grade"):
        _number(rp, key, 0.999, 0.0, 1.0, "a forgetting factor 0 < lambda <= 1")
    _number(rp, "reliable_threshold_pct", 3.0, 0.0, 99.999, "a threshold 0 < % < 100")
    _number(rp, "supervisor_sequence_s", 120, 0.0, 1e6, "seconds > 0")
    times = rp.get("report_times_s", [30])
    if (not isinstance(times, list) or not times
            or not all(isinstance(t, (int, float)) and not isinstance(t, bool) and t > 0 for t in times)):
        raise ConfigError(f"rls.report_times_s = {times!r}: expected a non-empty list of seconds > 0")
    names = _names(rp, "label_datasets", ["supervisor"])
    if not names:
        raise ConfigError("rls.label_datasets = []: expected the supervisor datasets to label")
    stray = sorted(set(_names(rp, "test_only_datasets", [])) - set(names))
    if stray:
        raise ConfigError(f"rls.test_only_datasets: {stray} are not in rls.label_datasets {names}")
    split = rp.get("split", [0.8, 0.1, 0.1])
    if (not isinstance(split, list) or len(split) != 3
            or not all(isinstance(f, (int, float)) and not isinstance(f, bool) for f in split)):
        raise ConfigError(f"rls.split = {split!r}: expected three fractions summing to 1")
    regressor_config(rp)
    # the configured variant and every variant of the comparison table, as the stage builds them
    for variant in dict.fromkeys([rp.get("variant", "sliding_window"), *VARIANTS]):
        try:
            rls_config(rp, rate_hz, variant)
        except (TypeError, ValueError) as exc:
            if isinstance(exc, ConfigError):
                raise
            raise ConfigError(f"rls ({variant}): {exc}") from None
    return rp


def label_all(params: dict[str, Any], prepared_dir: Path, out_dir: Path, metrics_path: Path,
              variants_path: Path) -> dict[str, Any]:
    """Label every dataset of ``rls.label_datasets``; the variant table is written for the first."""
    rp = rls_settings(params.get("rls"))
    names = list(rp.get("label_datasets", ["supervisor"]))
    test_only = set(rp.get("test_only_datasets", []))
    missing = [n for n in names if not (prepared_dir / f"{n}.parquet").exists()]
    if missing:
        raise ConfigError(f"rls.label_datasets: {missing} not found in {prepared_dir} (run preprocess first)")
    metrics: dict[str, Any] = {}
    # every labelled dataset and report in place together: one refused on the way leaves all as they were
    with StagedOutputs() as staged:
        for i, name in enumerate(tqdm(names, desc="rls_label", unit="dataset")):
            metrics[name] = label_dataset(params, rp, prepared_dir / f"{name}.parquet", out_dir / f"{name}.parquet",
                                          name, staged, test_only=name in test_only,
                                          variants_path=variants_path if i == 0 else None)
        staged.path(metrics_path).write_text(json.dumps(metrics, indent=2) + "\n")
    return metrics


def label_dataset(params: dict[str, Any], rp: dict[str, Any], prepared: Path, out: Path, name: str,
                  staged: StagedOutputs, test_only: bool = False,
                  variants_path: Path | None = None) -> dict[str, Any]:
    """Label one prepared dataset into ``out`` (and its ``.norm.json``), the files staged in ``staged``
    and put in place when the caller's block ends."""
    df, meta = read_dataset(prepared)
    vehicle = VehicleParams.model_validate(meta["vehicle"])
    rate = float(meta["sample_rate_hz"])
    cols = list(dict.fromkeys(list(REQUIRED) + SUPERVISOR_INPUTS + ["clutch_engaged", "grade_rad", "brake_pct",
                                                                      "mass_kg", "usable", "t_s"]))
    ids, w = to_wide(df, cols)
    usable = w["usable"].astype(bool)
    mass = w["mass_kg"].astype(float)
    m_hat, phi = estimate_mass_and_regressors(w, usable, vehicle, rate, rp)
    label = reliability_labels(m_hat, mass, float(rp["reliable_threshold_pct"]))
    # Beyond the thesis: the same RLS on the torque with the run's ECU gain error and offset taken out
    # (the simulator stores both). Its label says whether the excitation sufficed, whatever the sensor's
    # error, which no input reveals and which sets most of the thesis label (README, "Supervisor").
    sc = scenario_table(meta).set_index("scenario_id").loc[ids]
    run_gain = sc["torque_gain_error"].to_numpy(dtype=np.float64)[:, None]
    run_offset_nm = sc["torque_offset_nm"].to_numpy(dtype=np.float64)[:, None]
    exact = {**w, "engine_torque_nm": (w["engine_torque_nm"] - run_offset_nm) / (1.0 + run_gain)}
    m_hat_exact, _ = estimate_mass_and_regressors(exact, usable, vehicle, rate, rp)
    label_gain_free = reliability_labels(m_hat_exact, mass, float(rp["reliable_threshold_pct"]))
    extra = excitation_features(phi, m_hat, rate, float(rp["window_s"]))
    # thesis 4.2: 2 min sequences; 8 x 3000 s -> 200 windows, split 80/10/10 with balanced labels
    length = int(round(float(rp["supervisor_sequence_s"]) * rate))
    n, t = m_hat.shape
    n_win = t // length
    if n_win < 1:
        raise ConfigError(f"rls.supervisor_sequence_s = {rp['supervisor_sequence_s']}: longer than the runs")
    t_used = n_win * length
    win = np.arange(n)[:, None] * n_win + np.arange(t_used)[None, :] // length
    share = label[:, :t_used].reshape(n * n_win, length).mean(axis=1)
    if test_only:
        split_of_window = np.full(n * n_win, "test", dtype=object)
    else:
        rng = np.random.default_rng(dataset_seed(int(params["seed"]), f"rls_label_split/{name}"))
        split_of_window = balanced_window_split(share, tuple(rp["split"]), rng)
    table = pd.DataFrame({
        "scenario_id": np.repeat(ids, t_used).astype(np.int32),
        "t_s": w["t_s"][:, :t_used].ravel(),
        "window_id": win.ravel().astype(np.int32),
        "step": np.tile(np.arange(t_used) % length, n).astype(np.int32),
        "split": split_of_window[win.ravel()],
        **{c: w[c][:, :t_used].ravel().astype(np.float32) for c in SUPERVISOR_INPUTS},
        "mass_hat_kg": m_hat[:, :t_used].ravel().astype(np.float32),
        **{c: v[:, :t_used].ravel().astype(np.float32) for c, v in extra.items()},
        "mass_kg": mass[:, :t_used].ravel().astype(np.float32),
        "usable": usable[:, :t_used].ravel(),
        **dict(zip(LABELS, (label[:, :t_used].ravel(), label_gain_free[:, :t_used].ravel()))),
    })
    prov = {"source": str(prepared), "vehicle": meta["vehicle"], "sample_rate_hz": rate, "rls": rp,
            "scenarios": meta["scenarios"]}
    if not test_only:
        # the supervisor's inputs (thesis 4.2) are min-max normalised with statistics of the training windows
        stats = minmax_stats(table, SUPERVISOR_INPUTS + ["mass_hat_kg"] + list(extra))
        staged.path(out.with_suffix(".norm.json")).write_text(json.dumps(stats, indent=1) + "\n")
        prov["normalisation"] = stats
    write_dataset(staged.path(out), [table], prov, shown_as=out)
    by_split = {s: float(table.loc[table["split"] == s, "label"].mean()) for s in ("train", "val", "test")
                if (table["split"] == s).any()}
    gain = [s.get("torque_gain_error", 0.0) for s in meta["scenarios"]]
    metrics = {
        "reliable_share": float(label.mean()),
        "reliable_share_usable": float(label[usable].mean()) if usable.any() else 0.0,
        "reliable_share_gain_free": float(label_gain_free.mean()),
        "reliable_share_by_split": by_split,
        "windows": {s: int((split_of_window == s).sum()) for s in ("train", "val", "test")},
        "torque_gain_error_abs_mean_pct": float(np.mean(np.abs(gain)) * 100),
    }
    if variants_path is not None:
        staged.path(variants_path).write_text(variant_error_table(w, usable, mass, vehicle, rate, rp))
    return metrics


def variant_error_table(w, usable, mass, vehicle, rate, rp) -> str:
    """Median and 90th-percentile |error| of each RLS variant against time in the run."""
    times = [t for t in rp["report_times_s"] if t * rate < mass.shape[1]]
    rows = []
    for variant in tqdm(VARIANTS, desc="rls variants", unit="variant"):
        m_hat = estimate_mass(w, usable, vehicle, rate, rp, variant)
        err = np.abs(m_hat - mass) / mass * 100
        cells = [f"{np.median(err[:, int(t * rate) - 1]):.2f} / {np.percentile(err[:, int(t * rate) - 1], 90):.2f}"
                 for t in times]
        share = float((err[:, int(times[0] * rate):] <= float(rp["reliable_threshold_pct"])).mean())
        rows.append(f"| {variant} | " + " | ".join(cells) + f" | {share:.3f} |")
    head = "| variant | " + " | ".join(f"t = {t:g} s" for t in times) + " | share within threshold |"
    sep = "|---" * (len(times) + 2) + "|"
    return "\n".join([
        "# RLS variants on the supervisor data",
        "",
        f"|m_hat - m| / m in %, median / 90th percentile over the {mass.shape[0]} runs, at time t of each run;",
        f"last column: share of samples after t = {times[0]:g} s within {rp['reliable_threshold_pct']} %.",
        "Written by the `rls_label` stage (`dvc repro rls_label`).",
        "",
        head, sep, *rows, ""])
