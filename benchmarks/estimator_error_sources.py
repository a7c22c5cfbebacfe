"""Where the truck networks' test errors come from: the per-run sensor draws of the WLTC test runs.

For each checkpoint (and, given several, their mean, and the worst T1-T4 max
over the means of every smaller subset of two or more), the T1-T6 errors on the
prepared ``truck_test`` windows inside the network's range and the
correlation of the T1-T4 signed errors with each run's accelerometer bias
and ECU torque gain error (both drawn per run by the simulator and kept in
the scenario table). A network whose errors follow a draw it cannot see is
limited by that sensor, not by its training.

    python benchmarks/estimator_error_sources.py models/estimators/estimator_N4.pt
    python benchmarks/estimator_error_sources.py multirun/n4_seeds/*/estimator_N4.pt --prepared data/prepared
        [--json OUT.json]
"""

from __future__ import annotations

import argparse
import itertools
import json
from pathlib import Path

import numpy as np
import pandas as pd

from hdvmass.io.parquet import read_dataset, read_metadata, scenario_table
from hdvmass.io.train_estimator import _load_estimator, load_estimator_data
from hdvmass.learning.estimator_data import predict_mass_kg

DRAWS = ("accel_bias_mps2", "torque_gain_error")


def window_errors(prepared: Path, checkpoint: Path) -> tuple[pd.DataFrame, tuple[float, float]]:
    """Signed % error per truck-test window, with its segment, mass and the run's draws."""
    path = prepared / "truck_test.parquet"
    ckpt = _load_estimator(checkpoint)
    data = load_estimator_data(path, ckpt.feature_names, extra_columns=("segment", "scenario_id"))
    table = pd.DataFrame({"scenario_id": data.extra["scenario_id"].astype(int),
                          "segment": data.extra["segment"].astype(int), "mass_kg": data.mass_kg,
                          "mass_hat_kg": predict_mass_kg(ckpt, data.x)})
    draws = scenario_table(read_metadata(path))[["scenario_id", *DRAWS]]
    lo, hi = float(ckpt.label_normaliser.x_min[0]), float(ckpt.label_normaliser.x_max[0])
    return table.merge(draws, on="scenario_id"), (lo, hi)


def summary(table: pd.DataFrame, mass_range_kg: tuple[float, float]) -> dict[str, object]:
    t = table[(table["mass_kg"] >= mass_range_kg[0] - 1) & (table["mass_kg"] <= mass_range_kg[1] + 1)].copy()
    t["err_pct"] = (t["mass_hat_kg"] - t["mass_kg"]) / t["mass_kg"] * 100
    early = t[t["segment"] <= 4]
    out: dict[str, object] = {
        "t1_t4_max_abs_pct": float(early["err_pct"].abs().max()),
        "t1_t4_mean_abs_pct": float(early["err_pct"].abs().mean()),
        "t5_t6_mean_abs_pct": float(t[t["segment"] >= 5]["err_pct"].abs().mean()),
        "segments_mean_max_abs_pct": {f"T{s}": [float(g["err_pct"].abs().mean()), float(g["err_pct"].abs().max())]
                                      for s, g in t.groupby("segment")},
    }
    for d in DRAWS:
        out[f"t1_t4_corr_with_{d}"] = float(np.corrcoef(early["err_pct"], early[d])[0, 1])
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("checkpoints", nargs="+", type=Path)
    ap.add_argument("--prepared", type=Path, default=Path("data/prepared"))
    ap.add_argument("--json", type=Path, default=None, help="also write the results here")
    args = ap.parse_args()
    results, tables, ranges = {}, [], set()
    for path in args.checkpoints:
        table, rng = window_errors(args.prepared, path)
        tables.append(table)
        ranges.add(rng)
        results[str(path)] = summary(table, rng)
    if len(tables) > 1 and len(ranges) == 1:
        mean = tables[0].copy()
        mean["mass_hat_kg"] = np.mean([t["mass_hat_kg"].to_numpy() for t in tables], axis=0)
        rng = ranges.pop()
        results["mean of the checkpoints"] = summary(mean, rng)
        # every smaller mean too (each subset of two or more), so that one lucky set of members does not make it
        worst = {}
        for size in range(2, len(tables)):
            for idx in itertools.combinations(range(len(tables)), size):
                mean["mass_hat_kg"] = np.mean([tables[i]["mass_hat_kg"].to_numpy() for i in idx], axis=0)
                worst[size] = max(worst.get(size, 0.0), summary(mean, rng)["t1_t4_max_abs_pct"])
        results["worst t1_t4_max_abs_pct over the means of n checkpoints"] = {str(k): v for k, v in worst.items()}
    print(json.dumps(results, indent=1))
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(results, indent=1) + "\n")
    _, meta = read_dataset(args.prepared / "truck_test.parquet", columns=["step"])
    print(f"inputs of the prepared windows: {meta.get('features')}")


if __name__ == "__main__":
    main()
