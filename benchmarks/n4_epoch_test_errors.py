"""N4's T1-T4 test errors at every epoch of its training: is a seed's miss the kept epoch, or the whole run?

The stage keeps the epoch of lowest validation loss (table 5.1). If some other epoch of the same training
held T1-T4 below 5 %, a selection set nearer the test's driving than the validation ramps could pick it;
if none does, the miss belongs to where that seed's training went, and only another seed (or a mean of
several) helps. For each seed this trains N4 with the stage's specification (``params.yaml`` with
``train_estimator.seed=S``: the same data, normalisation, network, schedule and random streams, so the
kept weights equal the stage's) and, after every epoch, predicts the prepared ``truck_test`` windows of
N4's loads with the weights of that epoch. Diagnostic only: nothing here selects on the test set.

    python benchmarks/n4_epoch_test_errors.py [--seeds 20240614 1 2 3] [--from-epoch 30]
        [--json benchmarks/results/n4_epoch_test_errors.json]

About 4 minutes for four seeds on 2 cores (two trainings side by side, one torch thread each).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from hdvmass.config import load_params  # noqa: E402

FIVE_PCT = 5.0  # the thesis's T1-T4 bound


def epoch_errors(seed: int, prepared: Path) -> dict:
    """Train N4 on ``seed`` and return, per epoch, its validation error and T1-T4 / T4 test errors."""
    from hdvmass.io.train_estimator import load_estimator_data
    from hdvmass.learning.estimator_config import estimator_specs
    from hdvmass.learning.estimator_data import estimator_arrays, normalisers_from_stats, rewindow
    from hdvmass.learning.models import EstimatorNet
    from hdvmass.learning.train import _build, fit, predict

    params = load_params(ROOT / "params.yaml")
    params["train_estimator"]["seed"] = seed
    params["train_estimator"]["networks"] = ["N4"]
    (spec,) = estimator_specs(params)
    data = load_estimator_data(prepared / f"{spec.dataset}.parquet", spec.features)
    x_norm, y_norm = normalisers_from_stats(data.stats, spec.features, scaling=spec.input_scaling,
                                            x_train=data.x[data.split == "train"])
    arrays = estimator_arrays(data.x, data.mass_kg, data.split, spec.n_steps, x_norm, y_norm)

    test = load_estimator_data(prepared / "truck_test.parquet", spec.features, extra_columns=("segment",))
    x_test, parent = rewindow(test.x, spec.n_steps)
    mass_kg, segment = test.mass_kg[parent], test.extra["segment"][parent].astype(int)
    lo_kg, hi_kg = float(y_norm.x_min[0]), float(y_norm.x_max[0])
    in_range = (mass_kg >= lo_kg - 1e-6) & (mass_kg <= hi_kg + 1e-6)
    t1_t4, t4 = in_range & (segment <= 4), in_range & (segment == 4)
    z_test = x_norm.transform(x_test.astype(np.float32))

    model = _build(EstimatorNet, spec.net, spec.train)
    rows: list[dict] = []

    def on_epoch(epoch: int, record: dict[str, float]) -> None:
        # eval mode draws no dropout masks, so the training's random streams stay the stage's
        err_pct = (y_norm.inverse(predict(model, z_test).astype(np.float64)) / mass_kg - 1.0) * 100.0
        rows.append({"epoch": epoch, "val_mape_pct": record["val_mape_pct"],
                     "t1_t4_max_abs_pct": float(np.abs(err_pct[t1_t4]).max()),
                     "t1_t4_mean_abs_pct": float(np.abs(err_pct[t1_t4]).mean()),
                     "t4_max_abs_pct": float(np.abs(err_pct[t4]).max()),
                     "t4_mean_signed_pct": float(err_pct[t4].mean())})

    t0 = time.perf_counter()
    result = fit(model, arrays.x_train, arrays.y_train, arrays.x_val, arrays.y_val, spec.train,
                 label_scaler=y_norm, on_epoch=on_epoch)
    return {"seed": seed, "best_epoch": int(result.best_epoch), "train_s": round(time.perf_counter() - t0, 1),
            "n_t1_t4_windows": int(t1_t4.sum()), "epochs": rows}


def summarise(run: dict, from_epoch: int) -> dict:
    """The kept epoch's figures beside those of every epoch from ``from_epoch`` on."""
    rows = [r for r in run["epochs"] if r["epoch"] >= from_epoch]
    kept = next(r for r in run["epochs"] if r["epoch"] == run["best_epoch"])
    t14 = np.array([r["t1_t4_max_abs_pct"] for r in rows])
    val = np.array([r["val_mape_pct"] for r in rows])
    signed = np.array([r["t4_mean_signed_pct"] for r in rows])
    return {"seed": run["seed"], "best_epoch": run["best_epoch"], "kept_val_mape_pct": kept["val_mape_pct"],
            "kept_t1_t4_max_abs_pct": kept["t1_t4_max_abs_pct"], "n_epochs_considered": len(rows),
            "share_of_epochs_t1_t4_max_below_5_pct": float(np.mean(t14 < FIVE_PCT)),
            "t1_t4_max_abs_pct_range": [float(t14.min()), float(t14.max())],
            "t4_mean_signed_pct_range": [float(signed.min()), float(signed.max())],
            "corr_val_with_t1_t4_max": float(np.corrcoef(val, t14)[0, 1])}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[20240614, 1, 2, 3])
    ap.add_argument("--from-epoch", type=int, default=30, help="first epoch counted (the early ones are untrained)")
    ap.add_argument("--data", type=Path, default=ROOT / "data", help="folder with dvc repro's prepared/")
    ap.add_argument("--json", type=Path, default=ROOT / "benchmarks" / "results" / "n4_epoch_test_errors.json")
    args = ap.parse_args(argv)
    prepared = (args.data / "prepared").resolve()
    if not (prepared / "truck_test.parquet").is_file():
        raise SystemExit(f"{prepared}: no truck_test.parquet; run `dvc repro preprocess` first")
    t0 = time.perf_counter()
    with ProcessPoolExecutor(max_workers=2) as pool:
        runs = list(pool.map(epoch_errors, args.seeds, [prepared] * len(args.seeds)))
    summary = [summarise(r, args.from_epoch) for r in runs]
    for s in summary:
        lo, hi = s["t1_t4_max_abs_pct_range"]
        slo, shi = s["t4_mean_signed_pct_range"]
        print(f"seed {s['seed']}: kept epoch {s['best_epoch']} (val {s['kept_val_mape_pct']:.2f} %, T1-T4 max "
              f"{s['kept_t1_t4_max_abs_pct']:.2f} %); epochs {args.from_epoch}+: T1-T4 max below 5 % on "
              f"{s['share_of_epochs_t1_t4_max_below_5_pct']:.0%} of {s['n_epochs_considered']}, range "
              f"{lo:.2f}-{hi:.2f} %, T4 signed mean {slo:+.2f} to {shi:+.2f} %, corr(val, T1-T4 max) "
              f"{s['corr_val_with_t1_t4_max']:.2f}")
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps({"from_epoch": args.from_epoch, "summary": summary, "runs": runs,
                                     "wall_s": round(time.perf_counter() - t0, 1)}, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
