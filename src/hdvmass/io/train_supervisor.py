"""Edge of the `train_supervisor` stage (thesis 4.2-4.4).

For every configured variant: train the seq-to-seq LSTM on its labelled
dataset (MLflow run with per-epoch curves), pick the decision threshold on
the validation windows, measure accuracy/precision/recall on the test
windows and on masses the network never saw, run the supervised RLS over
the whole WLTC class 2 cycle at 12 t, save the checkpoint and the figures.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow.parquet as pq
import torch

from hdvmass.dataprep.tables import to_wide
from hdvmass.errors import ConfigError
from hdvmass.estimation.labelling import estimate_mass_and_regressors, excitation_features
from hdvmass.estimation.regressors import REQUIRED
from hdvmass.estimation.supervised import average_samples, rls_started, supervised_estimate
from hdvmass.io import tracking
from hdvmass.io.json_safe import finite_or_none
from hdvmass.io.parquet import read_dataset, scenario_table
from hdvmass.io.preprocess import criteria_from_params
from hdvmass.io.supervisor_params import average_reliable_s, supervisor_settings
from hdvmass.learning.checkpoint import load_checkpoint, save_checkpoint
from hdvmass.learning.metrics import binary_metrics
from hdvmass.learning.models import NetConfig, parameter_count_thesis, parameter_count_torch
from hdvmass.learning.supervisor_data import normaliser_from_stats, supervisor_arrays
from hdvmass.learning.train import TrainConfig, predict, train_supervisor
from hdvmass.physics.vehicle import VehicleParams

EXPERIMENT = "supervisor"


def choose_threshold(proba: np.ndarray, y: np.ndarray, target_precision: float) -> float:
    """Lowest threshold whose validation precision reaches the target (0.5 if none does).

    A false positive updates the mass with a bad estimate while a false
    negative only holds the last one (thesis 4.4), so precision comes first.
    """
    p, t = proba.ravel(), y.ravel() > 0.5
    for thr in np.arange(0.5, 0.991, 0.01):
        pred = p >= thr
        if pred.sum() >= 0.05 * p.size and (t[pred].mean() if pred.any() else 0.0) >= target_precision:
            return float(round(thr, 2))
    return 0.5


def train_all(params: dict[str, Any], labelled_dir: Path, raw_dir: Path, models_dir: Path, metrics_path: Path,
              figures_dir: Path | None = None) -> dict[str, Any]:
    """Train every variant (``supervisor.n_jobs`` side by side); write checkpoints and the metrics.

    Figures go to ``figures_dir`` when given; in the pipeline the `evaluate`
    stage draws them from the checkpoints (one stage owns reports/figures).
    """
    sp = supervisor_settings(params.get("supervisor"))  # configuration errors before any work
    n_jobs = sp.get("n_jobs", 1)
    for variant, vcfg in sp["variants"].items():
        path = labelled_dir / f"{vcfg['train_dataset']}.parquet"
        if not path.exists():
            raise ConfigError(f"supervisor.variants.{variant}.train_dataset: {path} does not exist")
        columns = pq.read_schema(path).names
        for key, names in (("inputs", list(vcfg["inputs"])), ("label", [str(vcfg.get("label", "label"))])):
            bad = [c for c in names if c not in columns]
            if bad:
                offered = [c for c in columns if c not in ("scenario_id", "t_s", "window_id", "step", "split",
                                                           "mass_kg", "usable")]
                raise ConfigError(f"supervisor.variants.{variant}.{key}: {bad} not in the labelled dataset "
                                  f"{path.name}; expected some of {offered}")
    tracking.ensure_database()  # before parallel jobs: SQLite schema migrations race
    wltc = wltc_run(params, raw_dir)
    models_dir.mkdir(parents=True, exist_ok=True)
    if figures_dir is not None:
        figures_dir.mkdir(parents=True, exist_ok=True)
    jobs = [(params, variant, labelled_dir, models_dir, figures_dir, wltc) for variant in sp["variants"]]
    n_jobs = min(n_jobs, len(jobs))
    if n_jobs == 1:
        done = [_train_variant(j) for j in jobs]
    else:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        # spawn: a fresh interpreter per worker, no forked torch/MLflow state
        with ProcessPoolExecutor(max_workers=n_jobs, mp_context=multiprocessing.get_context("spawn")) as pool:
            done = list(pool.map(_train_variant, jobs))
    results = dict(done)
    metrics_path.parent.mkdir(parents=True, exist_ok=True)
    # precision is NaN where nothing was flagged: null in the JSON (as evaluate_details.json)
    metrics_path.write_text(json.dumps(finite_or_none(results), indent=2, default=float) + "\n")
    return results


def variant_data(sp: dict[str, Any], variant: str, labelled_dir: Path) -> tuple:
    """A variant's training data: (inputs, label, meta, norm, arr, xs, ys).

    ``sp``: the ``supervisor`` block; ``meta``: the labelled dataset's
    metadata; ``norm``: its min-max normaliser of ``inputs``; ``arr``: the
    windows at ``sp["rate_hz"]``; ``xs`` / ``ys``: normalised inputs and
    labels per split ("train", "val", "test").
    """
    vcfg = sp["variants"][variant]
    inputs = list(vcfg["inputs"])
    label = str(vcfg.get("label", "label"))  # label_gain_free: excitation, without the torque's gain error
    table, meta = read_dataset(labelled_dir / f"{vcfg['train_dataset']}.parquet")
    norm = normaliser_from_stats(meta["normalisation"], inputs)
    arr = supervisor_arrays(table, inputs, float(meta["sample_rate_hz"]), float(sp["rate_hz"]), label)
    split = arr.windows["split"].to_numpy()
    empty = [s for s in ("train", "val", "test") if not (split == s).any()]
    if empty:
        raise ConfigError(f"{vcfg['train_dataset']}: no {empty} windows; lengthen the runs or change rls.split")
    xs = {s: norm.transform(arr.x[split == s]) for s in ("train", "val", "test")}
    ys = {s: arr.y[split == s] for s in ("train", "val", "test")}
    return inputs, label, meta, norm, arr, xs, ys


def _train_variant(job: tuple) -> tuple[str, dict[str, Any]]:
    """One supervisor variant: train, threshold, test, unseen masses, WLTC, checkpoint, figures."""
    params, variant, labelled_dir, models_dir, figures_dir, wltc = job
    sp = params["supervisor"]
    vcfg = sp["variants"][variant]
    torch.set_flush_denormal(True)
    net_cfg = NetConfig.from_dict(dict(sp["net"]))
    rate = float(sp["rate_hz"])
    unseen_table, unseen_meta = read_dataset(labelled_dir / f"{sp['unseen_dataset']}.parquet")
    inputs, label, meta, norm, arr, xs, ys = variant_data(sp, variant, labelled_dir)
    split = arr.windows["split"].to_numpy()
    net = NetConfig.from_dict({**net_cfg.to_dict(), "n_inputs": len(inputs)})
    train_cfg = TrainConfig.from_dict(dict(sp["train"]))
    run_params = {"variant": variant, "inputs": inputs, "train_dataset": vcfg["train_dataset"], "label": label,
                  "rate_hz": rate,
                  "net": net.to_dict(), "train": train_cfg.to_dict(), "profile": params.get("profile")}
    t0 = time.perf_counter()
    with tracking.training_run(EXPERIMENT, f"supervisor_{variant}", run_params) as run:
        def on_epoch(epoch: int, record: dict[str, float]) -> None:
            run.log_epoch(epoch, record)
            # one line every 10 epochs: readable when variants train side by side (bars would interleave)
            if not train_cfg.progress and (epoch % 10 == 0 or epoch == 1):
                print(f"supervisor {variant}: epoch {epoch}/{train_cfg.max_epochs} train accuracy "
                      f"{record['train_accuracy']:.3f} val accuracy {record['val_accuracy']:.3f} "
                      f"best epoch {int(record['best_epoch'])}", flush=True)

        res = train_supervisor(xs["train"], ys["train"], xs["val"], ys["val"], net=net, config=train_cfg,
                               on_epoch=on_epoch)
        train_s = time.perf_counter() - t0
        thr = choose_threshold(predict(res.model, xs["val"]), ys["val"], float(sp["target_precision"]))
        test = scores(predict(res.model, xs["test"]), ys["test"], thr)
        ux = supervisor_arrays(unseen_table, inputs, float(unseen_meta["sample_rate_hz"]), rate, label)
        unseen_p = predict(res.model, norm.transform(ux.x))
        unseen = scores(unseen_p, ux.y, thr)
        per_mass = {f"{m:.0f}": scores(unseen_p[ux.windows["mass_kg"].to_numpy() == m],
                                        ux.y[ux.windows["mass_kg"].to_numpy() == m], thr)
                    for m in np.unique(ux.windows["mass_kg"].to_numpy())}
        wltc_metrics, wltc_trace = supervised_wltc(res.model, norm, inputs, wltc, rate, thr, sp, params)
        ckpt = models_dir / ("supervisor.pt" if variant == "thesis" else f"supervisor_{variant}.pt")
        save_checkpoint(ckpt, res.model, vehicle=meta["vehicle"]["name"], feature_names=inputs,
                        input_normaliser=norm,
                        extra={"kind_detail": f"supervisor/{variant}", "variant": variant, "rate_hz": rate,
                               "threshold": thr, "train_dataset": vcfg["train_dataset"], "label": label,
                               "average_reliable_s": average_reliable_s(sp),
                               "history": res.history.to_dict(), "best_epoch": int(res.best_epoch)})
        # a stored checkpoint must load without running code from the file
        load_checkpoint(ckpt, expected_kind="supervisor", expected_vehicle=meta["vehicle"]["name"],
                        expected_feature_names=inputs)
        final = {"test_accuracy": test["accuracy"], "test_precision": test["precision"],
                 "test_recall": test["recall"], "unseen_mass_precision": unseen["precision"],
                 "unseen_mass_accuracy": unseen["accuracy"], "threshold": thr, "train_s": train_s,
                 **{f"wltc_{k}": v for k, v in wltc_metrics.items()}}
        run.log_final(final)
        run.log_model_file(ckpt)
    result = {
        "train_dataset": vcfg["train_dataset"], "inputs": inputs, "label": label, "threshold": thr,
        "test": test, "unseen_masses": unseen, "unseen_by_mass": per_mass, "wltc_12t": wltc_metrics,
        "epochs": len(res.history), "best_epoch": res.best_epoch, "train_s": round(train_s, 1),
        "params_thesis": parameter_count_thesis(net), "params_torch": parameter_count_torch(res.model),
        "windows": {s: int((split == s).sum()) for s in ("train", "val", "test")},
    }
    if figures_dir is None:
        return variant, result
    from hdvmass.evaluation.figures import supervisor_figures

    supervisor_figures(figures_dir, variant, res.history, xs["test"], ys["test"], predict(res.model, xs["test"]),
                       arr, norm, inputs, thr, wltc_trace)
    return variant, result


def scores(proba: np.ndarray, y: np.ndarray, thr: float) -> dict[str, float]:
    m = binary_metrics(y.ravel() > 0.5, proba.ravel() >= thr)
    return {k: float(m[k]) for k in ("accuracy", "precision", "recall")} | {"share_label_1": float(y.mean())}


def wltc_run(params: dict[str, Any], raw_dir: Path) -> dict[str, Any]:
    """The whole WLTC class 2 run at 12 t (thesis figure 4.6) with its RLS estimate and features."""
    sp = params["supervisor"]
    df, meta = read_dataset(raw_dir / f"{sp['wltc_dataset']}.parquet")
    sc = scenario_table(meta)
    sid = int(sc.loc[sc["split"] == "whole_cycle", "scenario_id"].iloc[0])
    run = df[df["scenario_id"] == sid]
    vehicle = VehicleParams.model_validate(meta["vehicle"])
    rate = float(meta["sample_rate_hz"])
    usable = criteria_from_params(params["preprocess"]["criteria"]).mask(run)
    cols = list(dict.fromkeys(list(REQUIRED) + ["accel_mps2", "clutch_engaged", "grade_rad", "brake_pct", "mass_kg",
                                                "t_s", "gear"]))
    _, w = to_wide(run.assign(usable=usable), cols + ["usable"])
    m_hat, phi = estimate_mass_and_regressors(w, w["usable"].astype(bool), vehicle, rate, params["rls"])
    w.update(excitation_features(phi, m_hat, rate, float(params["rls"]["window_s"])))
    w["mass_hat_kg"] = m_hat
    return {"signals": w, "rate_hz": rate, "mass_kg": float(run["mass_kg"].iloc[0])}


def wltc_rls_errors(wltc: dict[str, Any], window_s: float) -> dict[str, float]:
    """The RLS alone over the WLTC run of :func:`wltc_run`: its final abs % error, and its mean once the
    first window (``window_s``) has filled."""
    m_rls, m_true = wltc["signals"]["mass_hat_kg"][0], wltc["mass_kg"]
    err = np.abs(m_rls - m_true) / m_true * 100
    after = np.arange(err.size) >= int(float(window_s) * wltc["rate_hz"])
    return {"rls_final_abs_pct_err": float(err[-1]), "rls_mean_abs_pct_err": float(err[after].mean())}


def supervised_wltc(model, norm, inputs, wltc, rate_out, thr, sp, params) -> tuple[dict[str, float], dict]:
    from hdvmass.dataprep.resample import resample_continuous

    w, rate_in, m_true = wltc["signals"], wltc["rate_hz"], wltc["mass_kg"]
    x = np.stack([w[c][0] for c in inputs], axis=-1)
    xr = resample_continuous(x.T, rate_in, rate_out).T.astype(np.float32)
    # the network runs on sequences of the length it was trained on (thesis 4.2: 2 min), one after the other
    length = int(round(float(params["rls"]["supervisor_sequence_s"]) * rate_out))
    n_seq = int(np.ceil(xr.shape[0] / length))
    padded = np.pad(xr, ((0, n_seq * length - xr.shape[0]), (0, 0)), mode="edge")
    proba = predict(model, norm.transform(padded.reshape(n_seq, length, -1))).reshape(-1)[: xr.shape[0]]
    # back to the RLS rate: each network step stands for the samples until the next one
    k = int(round(rate_in / rate_out))
    flag = np.repeat(proba >= thr, k)[: x.shape[0]]
    flag = np.pad(flag, (0, x.shape[0] - flag.size), mode="edge")
    usable = w["usable"][0].astype(bool)
    m_rls = w["mass_hat_kg"][0]
    # in normal use the supervisor only runs inside the selection criteria, and only once the RLS has left
    # its prior (``hdvmass estimate`` asks the same through the RLS's std)
    reliable = flag & usable & rls_started(m_rls)
    n_avg = average_samples(average_reliable_s(sp), rate_in)
    m_sup = supervised_estimate(m_rls[None], reliable[None], float(sp["start_mass_kg"]), n_avg)[0]
    err_rls = np.abs(m_rls - m_true) / m_true * 100
    err_sup = np.abs(m_sup - m_true) / m_true * 100
    metrics = {
        **wltc_rls_errors(wltc, float(params["rls"]["window_s"])),
        "supervised_final_abs_pct_err": float(err_sup[-1]),
        # the supervised estimate wherever it is flagged reliable; the RLS itself there is what figure 4.1's
        # update (average_reliable_s = 0) would give
        "supervised_max_abs_pct_err_reliable": float(err_sup[reliable].max()) if reliable.any() else float("nan"),
        "rls_max_abs_pct_err_reliable": float(err_rls[reliable].max()) if reliable.any() else float("nan"),
        "supervised_mean_abs_pct_err_after_first_update": float(err_sup[np.maximum.accumulate(reliable)].mean())
        if reliable.any() else float("nan"),
        "reliable_share": float(reliable.mean()),
        "average_reliable_s": average_reliable_s(sp),
        "flag_share_without_criteria": float(flag.mean()),
    }
    trace = {"t_s": w["t_s"][0], "speed_mps": w["speed_mps"][0], "gear": w["gear"][0], "m_rls": m_rls,
             "m_sup": m_sup, "reliable": reliable, "mass_kg": m_true}
    return metrics, trace
