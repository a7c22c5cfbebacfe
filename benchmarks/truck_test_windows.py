"""What the truck test windows T1-T6 hold, run by run: the figures README "Recipes against the seeds" quotes.

Per segment over the test runs in a mass range: the sensitivity k of the
least-squares mass to a torque gain error (``hdvmass.io.evaluate``, from the
simulator's true traction force and acceleration) and the exact
torque-trusting estimator's error 100 g k; the runs whose ECU torque gain
error g exceeds ``--gain-pct``; and, for one segment (T4 by default), the
pedal's maximum, its minimum after that maximum (the release), the mean
true acceleration, the top speed and the engine torque at the pedal's
maximum and the largest torque before it.

    python benchmarks/truck_test_windows.py [--segment 4] [--mass-range-kg 6800 10800]
        [--json benchmarks/results/truck_test_windows.json]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import pandas as pd

from hdvmass.evaluation.torque_floor import run_gains
from hdvmass.io.evaluate import window_sensitivity
from hdvmass.io.parquet import read_metadata, scenario_table

ROOT = Path(__file__).resolve().parents[1]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--prepared", type=Path, default=ROOT / "data" / "prepared" / "truck_test.parquet")
    ap.add_argument("--raw", type=Path, default=ROOT / "data" / "raw" / "truck_test.parquet")
    ap.add_argument("--mass-range-kg", type=float, nargs=2, default=(6800.0, 10800.0))
    ap.add_argument("--segment", type=int, default=4)
    ap.add_argument("--gain-pct", type=float, default=4.0)
    ap.add_argument("--json", type=Path, default=ROOT / "benchmarks" / "results" / "truck_test_windows.json")
    args = ap.parse_args(argv)
    lo, hi = args.mass_range_kg

    win = pd.read_parquet(args.prepared, columns=["window_id", "step", "scenario_id", "segment", "t_s", "mass_kg"])
    win = win[win["step"] == 0]
    win = win[(win["mass_kg"] >= lo) & (win["mass_kg"] <= hi)]
    meta = read_metadata(args.prepared)
    length_s = float(meta["sequence_s"])
    sid = win["scenario_id"].to_numpy()
    k = window_sensitivity(args.raw, sid, win["t_s"].to_numpy(), length_s, win["mass_kg"].to_numpy())
    g = run_gains(sid, meta["scenarios"], str(args.prepared))
    seg = win["segment"].to_numpy().astype(int)
    segments = {}
    for s in sorted(set(seg)):
        m = seg == s
        segments[f"T{s}"] = {"k_min": float(k[m].min()), "k_max": float(k[m].max()),
                             "exact_estimator_abs_err_max_pct": float(np.abs(g[m] * k[m]).max() * 100.0),
                             "exact_estimator_abs_err_mean_pct": float(np.abs(g[m] * k[m]).mean() * 100.0)}
    runs = scenario_table(read_metadata(args.raw))
    runs = runs[(runs["mass_kg"] >= lo) & (runs["mass_kg"] <= hi)]
    large = runs[np.abs(runs["torque_gain_error"]) * 100.0 > args.gain_pct]

    t0 = float(win.loc[win["segment"] == args.segment, "t_s"].iloc[0])
    cols = ["scenario_id", "t_s", "speed_mps", "pedal_pct", "engine_torque_nm", "true_accel_mps2"]
    raw = pd.read_parquet(args.raw, columns=cols)
    raw = raw[(raw["t_s"] >= t0) & (raw["t_s"] < t0 + length_s) & raw["scenario_id"].isin(runs["scenario_id"])]
    per_run = []
    for sc, r in raw.groupby("scenario_id"):
        r = r.sort_values("t_s")
        i_max = int(np.argmax(r["pedal_pct"].to_numpy()))
        after = r.iloc[i_max:]
        per_run.append({
            "mass_kg": float(runs.loc[runs["scenario_id"] == sc, "mass_kg"].iloc[0]),
            "pedal_max_pct": float(r["pedal_pct"].iloc[i_max]), "pedal_max_t_s": float(r["t_s"].iloc[i_max]),
            "pedal_min_after_max_pct": float(after["pedal_pct"].min()),
            "torque_max_before_pedal_max_nm": float(r["engine_torque_nm"].iloc[: i_max + 1].max()),
            "torque_at_pedal_max_nm": float(r["engine_torque_nm"].iloc[i_max]),
            "speed_max_kph": float(r["speed_mps"].max() * 3.6),
            "mean_true_accel_mps2": float(r["true_accel_mps2"].mean()),
        })
    per_run.sort(key=lambda d: d["mass_kg"])
    out = {"mass_range_kg": [lo, hi], "window_s": length_s, "segments": segments,
           "large_gain_runs": [{"mass_kg": float(a), "torque_gain_error_pct": float(b * 100.0)}
                               for a, b in zip(large["mass_kg"], large["torque_gain_error"])],
           f"T{args.segment}": {"start_s": t0, "runs": per_run}}
    print(json.dumps({k_: v for k_, v in out.items() if k_ != f"T{args.segment}"}, indent=1))
    for d in per_run:
        print(" ".join(f"{k_} {v:.2f}" for k_, v in d.items()))
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(out, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
