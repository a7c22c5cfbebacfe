"""Edge of the `evaluate` stage: every trained model on its test set (thesis chapters 4-5).

Reads the checkpoints of `train_supervisor` and `train_estimator` and the
test data, and writes

* ``metrics.json`` (nested; ``dvc metrics show`` flattens it to dotted keys
  such as ``estimator.N1.t1_t4_max_abs_pct_err``). Percent errors are in
  percent, accuracy / precision / recall and shares are fractions 0-1;
* ``plots/``: CSV data of the ``plots`` section of ``dvc.yaml``;
* ``figures/``: PNGs in the spirit of thesis figures 4.4-4.6, 5.4-5.7 and
  5.10-5.13;
* ``thesis_comparison.md``: the thesis's numbers beside ours.

Nothing is trained here: the numbers come from the saved weights, so the
stage reruns only when a model or a test set changes.
"""

from __future__ import annotations

import json
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from tqdm import tqdm

from hdvmass.errors import DataError
from hdvmass.io.atomic import atomic_save
from hdvmass.io.json_safe import finite_or_none
from hdvmass.io.parquet import read_dataset, read_metadata

__all__ = ["evaluate_all", "predict_windows", "supervisor_checkpoint_path", "whole_cycle_gain", "window_sensitivity",
           "wltc_gain_metrics"]


def _say(msg: str) -> None:
    tqdm.write(f"[evaluate] {msg}")


def _write_csv(path: Path, table: pd.DataFrame) -> None:
    atomic_save(path, lambda tmp: table.to_csv(tmp, index=False, float_format="%.6g"))


def _history_table(history: Mapping[str, list[float]] | None, source: Path) -> pd.DataFrame:
    if not history:
        raise DataError(f"{source}: the checkpoint carries no training history (retrain with this version)")
    t = pd.DataFrame({k: v for k, v in history.items()})
    t["epoch"] = t["epoch"].astype(int)
    return t


# ---------------------------------------------------------------------------
# supervisor and supervised RLS (thesis 4.4)
# ---------------------------------------------------------------------------


def supervisor_checkpoint_path(models_dir: Path, variant: str) -> Path:
    return models_dir / ("supervisor.pt" if variant == "thesis" else f"supervisor_{variant}.pt")


def whole_cycle_gain(path: Path) -> float:
    """The ECU torque gain error drawn for the whole-cycle WLTC run (the floor of its figures)."""
    from hdvmass.evaluation.torque_floor import run_gains

    scenarios = read_metadata(path)["scenarios"]
    whole = [s for s in scenarios if s.get("split") == "whole_cycle"]
    if len(whole) != 1:
        raise DataError(f"{path}: expected one scenario with split 'whole_cycle', found {len(whole)}")
    return float(run_gains(np.array([whole[0]["scenario_id"]]), scenarios, str(path))[0])


def wltc_gain_metrics(trace: Mapping[str, Any], gain: float) -> dict[str, float]:
    """The WLTC run's torque gain error, the error against the torque-implied mass where flagged reliable,
    and the spread of the error over the reliable samples."""
    from hdvmass.evaluation.torque_floor import torque_implied_abs_pct_error
    from hdvmass.learning.metrics import abs_pct_error

    reliable = np.asarray(trace["reliable"], dtype=bool)
    m_sup = np.asarray(trace["m_sup"], dtype=np.float64)  # the supervised estimate (what a user reads)
    m_true = np.full(m_sup.shape, float(trace["mass_kg"]))
    e = torque_implied_abs_pct_error(m_true, m_sup, np.full(m_sup.shape, gain))
    # the max over the reliable samples is one sample; the spread over them says how typical it is
    err = abs_pct_error(m_true, m_sup)
    some = bool(reliable.any())
    return {
        "torque_gain_error_pct": gain * 100.0,
        "supervised_max_abs_pct_err_reliable_vs_torque_implied": float(e[reliable].max()) if some else float("nan"),
        "supervised_p95_abs_pct_err_reliable": float(np.percentile(err[reliable], 95)) if some else float("nan"),
        "supervised_share_within_3pct_reliable": float((err[reliable] <= 3.0).mean()) if some else float("nan"),
    }


def evaluate_supervisors(params: Mapping[str, Any], labelled_dir: Path, raw_dir: Path, models_dir: Path,
                         figures_dir: Path, plots_dir: Path) -> dict[str, Any]:
    from hdvmass.evaluation.figures import supervisor_figures
    from hdvmass.io.train_supervisor import scores, supervised_wltc, wltc_run
    from hdvmass.learning.checkpoint import load_checkpoint
    from hdvmass.learning.supervisor_data import label_windows, supervisor_arrays
    from hdvmass.learning.train import predict

    sp = params["supervisor"]
    _say("supervisor: RLS over the whole WLTC class 2 run at 12 t")
    wltc = wltc_run(params, raw_dir)
    wltc_gain = whole_cycle_gain(raw_dir / f"{sp['wltc_dataset']}.parquet")
    unseen_table, unseen_meta = read_dataset(labelled_dir / f"{sp['unseen_dataset']}.parquet")
    out: dict[str, Any] = {}
    for variant, vcfg in sp["variants"].items():
        _say(f"supervisor {variant}: test windows, unseen masses, WLTC")
        inputs = list(vcfg["inputs"])
        label = str(vcfg.get("label", "label"))
        table, meta = read_dataset(labelled_dir / f"{vcfg['train_dataset']}.parquet")
        path = supervisor_checkpoint_path(models_dir, variant)
        ckpt = load_checkpoint(path, expected_kind="supervisor", expected_vehicle=meta["vehicle"]["name"],
                               expected_feature_names=inputs)
        thr, rate = float(ckpt.extra["threshold"]), float(ckpt.extra["rate_hz"])
        norm = ckpt.input_normaliser
        arr = supervisor_arrays(table, inputs, float(meta["sample_rate_hz"]), rate, label)
        test = arr.windows["split"].to_numpy() == "test"
        if not test.any():
            raise DataError(f"{labelled_dir / vcfg['train_dataset']}.parquet: no test windows")
        x_test, y_test = norm.transform(arr.x[test]), arr.y[test]
        p_test = predict(ckpt.model, x_test)
        ux = supervisor_arrays(unseen_table, inputs, float(unseen_meta["sample_rate_hz"]), rate, label)
        p_unseen = predict(ckpt.model, norm.transform(ux.x))
        unseen_mass = ux.windows["mass_kg"].to_numpy()
        wltc_metrics, trace = supervised_wltc(ckpt.model, norm, inputs, wltc, rate, thr, sp, params)
        wltc_metrics.update(wltc_gain_metrics(trace, wltc_gain))
        history = ckpt.extra.get("history")
        supervisor_figures(figures_dir, variant, history, x_test, y_test, p_test, arr, norm, inputs, thr, trace)
        _write_csv(plots_dir / "training" / f"supervisor_{variant}.csv", _history_table(history, path))
        if variant == "thesis":
            # the WLTC trace at 1 Hz: enough for the plot, small enough to commit
            step = max(int(round(wltc["rate_hz"])), 1)
            m = trace["mass_kg"]
            _write_csv(plots_dir / "wltc_12t.csv", pd.DataFrame({
                "t_s": trace["t_s"][::step],
                "rls_err_pct": (trace["m_rls"][::step] - m) / m * 100,
                "supervised_err_pct": (trace["m_sup"][::step] - m) / m * 100,
                "reliable": trace["reliable"][::step].astype(int),
            }))
        against_thesis_label = {}
        if label != "label":
            # the same flags judged by the thesis's label (RLS within 3 % of the truth, gain error and all)
            y_thesis = label_windows(table, float(meta["sample_rate_hz"]), rate, "label", arr.y.shape[1])[test]
            u_thesis = label_windows(unseen_table, float(unseen_meta["sample_rate_hz"]), rate, "label", ux.y.shape[1])
            against_thesis_label = {"test_thesis_label": scores(p_test, y_thesis, thr),
                                    "unseen_masses_thesis_label": scores(p_unseen, u_thesis, thr)}
        out[variant] = {
            "label": label,
            **against_thesis_label,
            "threshold": thr,
            "test": scores(p_test, y_test, thr),
            "unseen_masses": scores(p_unseen, ux.y, thr),
            "unseen_by_mass": {f"{mk:.0f}": scores(p_unseen[unseen_mass == mk], ux.y[unseen_mass == mk], thr)
                               for mk in np.unique(unseen_mass)},
            "wltc_12t": wltc_metrics,
        }
    return out


# ---------------------------------------------------------------------------
# learned estimators (thesis 5.3, 5.5)
# ---------------------------------------------------------------------------


def predict_windows(ckpt, path: Path, extra_columns: tuple[str, ...] = ()):
    """Per window of ``path`` (re-windowed to the network's length): true mass, estimate, split, extras."""
    from hdvmass.io.train_estimator import load_estimator_data
    from hdvmass.learning.estimator_data import predict_mass_kg, rewindow

    data = load_estimator_data(path, ckpt.feature_names, extra_columns=extra_columns)
    n_steps = int(ckpt.extra.get("metrics", {}).get("n_steps", 0)) or data.x.shape[1]
    x, parent = rewindow(data.x, n_steps)
    return (data.mass_kg[parent], predict_mass_kg(ckpt, x), data.split[parent],
            {c: data.extra[c][parent] for c in extra_columns})


def window_sensitivity(raw_path: Path, scenario_id: np.ndarray, t_start_s: np.ndarray, length_s: float,
                        mass_kg: np.ndarray) -> np.ndarray:
    """Per window: how strongly a torque gain error moves its least-squares mass (``gain_sensitivity``),
    from the simulator's true traction force and acceleration over the window's time span."""
    from hdvmass.evaluation.torque_floor import gain_sensitivity

    cols = ["scenario_id", "t_s", "true_traction_force_n", "true_accel_mps2"]
    try:
        raw, meta = read_dataset(raw_path, columns=cols)
    except (KeyError, ValueError) as exc:
        raise DataError(f"{raw_path}: cannot read the truth columns {cols}: {exc}") from None
    rate = float(meta["sample_rate_hz"])
    n_steps = int(round(length_s * rate))
    raw = raw[(raw["t_s"] >= t_start_s.min() - 0.5 / rate) & (raw["t_s"] < t_start_s.max() + length_s)]
    runs = {int(k): g.sort_values("t_s") for k, g in raw.groupby("scenario_id")}
    force = np.empty((t_start_s.size, n_steps))
    accel = np.empty_like(force)
    for i, (sid, t0) in enumerate(zip(scenario_id.astype(int), t_start_s)):
        run = runs.get(int(sid))
        first = -1 if run is None else int(np.searchsorted(run["t_s"].to_numpy(), t0 - 0.5 / rate))
        if run is None or first + n_steps > len(run):
            raise DataError(f"{raw_path}: run {sid} does not cover the window {t0:g} s + {length_s:g} s")
        force[i] = run["true_traction_force_n"].to_numpy()[first:first + n_steps]
        accel[i] = run["true_accel_mps2"].to_numpy()[first:first + n_steps]
    return gain_sensitivity(force, accel, mass_kg)


def evaluate_estimators(models_dir: Path, prepared_dir: Path, figures_dir: Path, plots_dir: Path,
                        raw_dir: Path) -> dict[str, Any]:
    from hdvmass.evaluation import estimator_figures as ef
    from hdvmass.evaluation.torque_floor import floor_summary, run_gains
    from hdvmass.io.train_estimator import _load_estimator
    from hdvmass.learning.estimator_eval import in_range, truck_test_errors
    from hdvmass.learning.metrics import abs_pct_error
    from hdvmass.learning.models import parameter_count_thesis

    paths = sorted(models_dir.glob("estimator_*.pt"))
    if not paths:
        raise DataError(f"{models_dir}: no estimator_<name>.pt checkpoints (run the train_estimator stage)")
    out: dict[str, Any] = {}
    error_vs_load: dict[str, pd.DataFrame] = {}
    sensitivity: dict[tuple[bytes, bytes], np.ndarray] = {}  # the truck networks share their test windows
    for path in paths:
        ckpt = _load_estimator(path)
        name = path.stem[len("estimator_"):]
        _say(f"estimator {name}: test set")
        history = ckpt.extra.get("history")
        _write_csv(plots_dir / "training" / f"{name}.csv", _history_table(history, path))
        ef.training_curves_figure(figures_dir, name, history)
        res: dict[str, Any] = {"parameter_count_thesis": parameter_count_thesis(ckpt.net_config)}
        if ckpt.vehicle == "truck":
            test_path = prepared_dir / "truck_test.parquet"
            m, m_hat, _, extra = predict_windows(ckpt, test_path, ("segment", "scenario_id", "t_s"))
            seg = extra["segment"].astype(int)
            test_meta = read_metadata(test_path)
            gain = run_gains(extra["scenario_id"], test_meta["scenarios"], str(test_path))
            # t_s is the start of each prepared window (thesis 5.2: 10 s, what the truck networks read); a
            # network on shorter sequences gets the sensitivity of the window its pieces came from
            key = (extra["scenario_id"].tobytes(), extra["t_s"].tobytes())
            if key not in sensitivity:
                sensitivity[key] = window_sensitivity(raw_dir / "truck_test.parquet", extra["scenario_id"],
                                                       extra["t_s"], float(test_meta["sequence_s"]), m)
            k = sensitivity[key]
            lo, hi = float(ckpt.label_normaliser.x_min[0]), float(ckpt.label_normaliser.x_max[0])
            errs = truck_test_errors(m, m_hat, seg, (lo, hi))
            sel = in_range(m, lo, hi)
            m, m_hat, seg, gain, k = m[sel], m_hat[sel], seg[sel], gain[sel], k[sel]
            e = abs_pct_error(m, m_hat)
            late = np.isin(seg, (5, 6))
            early = ~late
            res.update({
                "t1_t4_max_abs_pct_err": errs["T1_T4_max_ape_pct"],
                "t1_t4_mean_abs_pct_err": errs["T1_T4_mean_ape_pct"],
                "t5_t6_mean_abs_pct_err": float(e[late].mean()) if late.any() else float("nan"),
                "t5_t6_max_abs_pct_err": float(e[late].max()) if late.any() else float("nan"),
                **floor_summary(m[early], m_hat[early], gain[early], "t1_t4", k[early]),
                "segments": errs["segments"],
                "n_loads": len(errs["masses_kg"]),
            })
            ef.truck_test_figure(figures_dir, name, m, m_hat, seg)
            long = pd.DataFrame({"true_mass_t": m / 1000, "seg": seg, "est_t": m_hat / 1000, "err": e})
            wide = long.pivot_table(index="true_mass_t", columns="seg", values="est_t", aggfunc="mean")
            wide.columns = [f"T{c}_t" for c in wide.columns]
            wide = wide.reset_index()
            wide.insert(1, "truth_t", wide["true_mass_t"])
            _write_csv(plots_dir / "truck_test" / f"{name}.csv", wide)
            acc = long[long["seg"] <= 4].groupby("true_mass_t")["err"]
            load = pd.DataFrame({"t1_t4_mean_pct": acc.mean(), "t1_t4_max_pct": acc.max()}).reset_index()
            _write_csv(plots_dir / "error_vs_load" / f"{name}.csv", load)
            error_vs_load[name] = load
        else:
            dataset = str(ckpt.extra.get("dataset", "bus_train"))
            m, m_hat, split, _ = predict_windows(ckpt, prepared_dir / f"{dataset}.parquet")
            for which, figure in (("train", ""), ("val", "5.11")):
                sel = split == which
                if not sel.any():
                    raise DataError(f"{prepared_dir / dataset}.parquet: no {which!r} windows")
                e = abs_pct_error(m[sel], m_hat[sel])
                res[f"{which}_pct_err"] = float(e.mean())
                res[f"{which}_max_abs_pct_err"] = float(e.max())
                if figure:
                    ef.bus_windows_figure(figures_dir, "validation", m[sel], m_hat[sel], figure)
            test_path = prepared_dir / "bus_test.parquet"
            m, m_hat, _, extra = predict_windows(ckpt, test_path, ("scenario_id",))
            gain = run_gains(extra["scenario_id"], read_metadata(test_path)["scenarios"], str(test_path))
            e = abs_pct_error(m, m_hat)
            res.update({
                "test_mean_abs_pct_err": float(e.mean()),
                "test_max_abs_pct_err": float(e.max()),
                **floor_summary(m, m_hat, gain, "test"),
                "test_by_mass_mean_abs_pct_err": {f"{mk:.0f}": float(e[m == mk].mean()) for mk in np.unique(m)},
            })
            ef.bus_windows_figure(figures_dir, "test", m, m_hat, "5.13")
            _write_csv(plots_dir / "bus_test.csv", pd.DataFrame(
                {"window": np.arange(m.size), "true_mass_t": m / 1000, "estimate_t": m_hat / 1000}))
        out[name] = res
    if error_vs_load:
        ef.error_vs_load_figure(figures_dir, error_vs_load)
        test_path = prepared_dir / "truck_test.parquet"
        features = read_metadata(test_path).get("features", [])
        accel = next((c for c in ("accel_mps2", "accel_from_speed_mps2") if c in features), None)
        if accel is None or not {"speed_mps", "pedal_pct"} <= set(features):
            raise DataError(f"{test_path}: the window figure needs speed_mps, pedal_pct and an acceleration among "
                            f"the features, found {features}")
        window, _ = read_dataset(test_path, columns=["t_s", "segment", "mass_kg", "speed_mps", "pedal_pct", accel])
        ef.test_window_figure(figures_dir, window, accel)
    return out


# ---------------------------------------------------------------------------
# the stage
# ---------------------------------------------------------------------------


def headline_metrics(supervisors: Mapping[str, Any], estimators: Mapping[str, Any]) -> dict[str, Any]:
    """The nested ``metrics.json``: the thesis variant under ``supervisor``, the others beside it."""
    thesis = supervisors["thesis"]
    w = thesis["wltc_12t"]
    return {
        "supervisor": {
            "test_accuracy": thesis["test"]["accuracy"],
            "test_precision": thesis["test"]["precision"],
            "test_recall": thesis["test"]["recall"],
            "unseen_mass_precision": thesis["unseen_masses"]["precision"],
            "unseen_mass_recall": thesis["unseen_masses"]["recall"],
            "unseen_mass_accuracy": thesis["unseen_masses"]["accuracy"],
            "threshold": thesis["threshold"],
        },
        "supervisor_variants": {
            v: {"test_accuracy": r["test"]["accuracy"], "test_precision": r["test"]["precision"],
                "test_recall": r["test"]["recall"], "unseen_mass_precision": r["unseen_masses"]["precision"],
                "unseen_mass_recall": r["unseen_masses"]["recall"],
                **({"unseen_mass_precision_thesis_label": r["unseen_masses_thesis_label"]["precision"],
                    "unseen_mass_recall_thesis_label": r["unseen_masses_thesis_label"]["recall"]}
                   if "unseen_masses_thesis_label" in r else {}),
                "wltc_12t_reliable_share": r["wltc_12t"]["reliable_share"],
                "wltc_12t_max_abs_pct_err_reliable": r["wltc_12t"]["supervised_max_abs_pct_err_reliable"]}
            for v, r in supervisors.items() if v != "thesis"
        },
        "supervised_rls": {
            "wltc_12t_max_abs_pct_err_reliable": w["supervised_max_abs_pct_err_reliable"],
            "wltc_12t_reliable_share": w["reliable_share"],
            "wltc_12t_final_abs_pct_err": w["supervised_final_abs_pct_err"],
            "wltc_12t_torque_gain_floor_pct": abs(w["torque_gain_error_pct"]),
            "wltc_12t_p95_abs_pct_err_reliable": w["supervised_p95_abs_pct_err_reliable"],
            "wltc_12t_share_within_3pct_reliable": w["supervised_share_within_3pct_reliable"],
            "wltc_12t_max_abs_pct_err_reliable_vs_torque_implied": w["supervised_max_abs_pct_err_reliable_vs_torque_implied"],
            # figure 4.1's update, the latest RLS estimate (supervisor.average_reliable_s = 0), on the same flags
            "wltc_12t_rls_max_abs_pct_err_reliable": w["rls_max_abs_pct_err_reliable"],
            "average_reliable_s": w["average_reliable_s"],
        },
        "rls": {
            "wltc_12t_final_abs_pct_err": w["rls_final_abs_pct_err"],
            "wltc_12t_mean_abs_pct_err": w["rls_mean_abs_pct_err"],
        },
        "estimator": {name: {k: v for k, v in r.items() if not isinstance(v, dict)} for name, r in estimators.items()},
    }


def evaluate_all(params: Mapping[str, Any], labelled_dir: Path, raw_dir: Path, prepared_dir: Path,
                 supervisor_dir: Path, estimator_dir: Path, reports_dir: Path) -> dict[str, Any]:
    """Run every evaluation; write metrics.json, plots/, figures/, thesis_comparison.md under ``reports_dir``."""
    from hdvmass.evaluation.comparison import comparison_markdown

    t0 = time.perf_counter()
    for p in (labelled_dir, raw_dir, prepared_dir, supervisor_dir, estimator_dir):
        if not Path(p).is_dir():
            raise DataError(f"{p}: input folder does not exist (run the stages before evaluate)")
    figures_dir, plots_dir = reports_dir / "figures", reports_dir / "plots"
    figures_dir.mkdir(parents=True, exist_ok=True)
    supervisors = evaluate_supervisors(params, labelled_dir, raw_dir, supervisor_dir, figures_dir, plots_dir)
    estimators = evaluate_estimators(estimator_dir, prepared_dir, figures_dir, plots_dir, raw_dir)
    metrics = finite_or_none(headline_metrics(supervisors, estimators))
    details = finite_or_none({"supervisors": supervisors, "estimators": estimators,
                              "profile": params.get("profile"), "wall_s": time.perf_counter() - t0})
    for name, content in (("metrics.json", json.dumps(metrics, indent=1) + "\n"),
                          ("evaluate_details.json", json.dumps(details, indent=1) + "\n"),
                          ("thesis_comparison.md", comparison_markdown(metrics, str(params.get("profile"))))):
        atomic_save(reports_dir / name, lambda tmp, text=content: Path(tmp).write_text(text))
    _say(f"done in {time.perf_counter() - t0:.0f} s")
    return metrics
