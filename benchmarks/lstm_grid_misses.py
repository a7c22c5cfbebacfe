"""Where the truck network's ±2 std misses: window by window on the accuracy benchmark's ramps.

``bench_estimate_accuracy.py`` finds the LSTM's mass ± 2 std covering 97 %
of its drawn ramps (the distribution the std is calibrated on) but far
fewer of its grid ramps. This script runs the same network on the same two
log sets (same seeds) through the sensor's window function
(:func:`hdvmass.sensor.batch.learned_windows`, as ``hdvmass estimate``
and the calibration run it) and groups the reliable windows by

* manoeuvre: ``press`` (end pedal above the start pedal) or ``release``;
* excitation: the window's mean acceleration, in the bins of ``ACCEL_BINS``;
* ``limiter``: whether the log reaches the vehicle's top speed less 1 km/h
  (the speed limiter cuts the torque inside the window);

and reports per group the windows, the mean and spread of the error, the
mean calibrated std and the share inside ± 2 std, and every miss.

    python benchmarks/lstm_grid_misses.py [--estimator models/estimators/estimator_N4.pt] \
        [--json benchmarks/results/lstm_grid_misses.json]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import torch
import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_estimate_accuracy import drawn_ramp_logs, grid_ramp_logs, repo_relative  # noqa: E402

from hdvmass.dataprep.derived import source_columns  # noqa: E402
from hdvmass.learning.checkpoint import load_checkpoint  # noqa: E402
from hdvmass.physics.effects import Effects  # noqa: E402
from hdvmass.physics.vehicle import VehicleParams  # noqa: E402
from hdvmass.sensor import batch  # noqa: E402
from hdvmass.sensor.log_check import check_log  # noqa: E402

ACCEL_BINS = (0.0, 0.1, 0.2, 0.3, np.inf)
KPH = 1 / 3.6


def window_table(logs: list, veh: VehicleParams, ckpt, settings: batch.LearnedSettings) -> pd.DataFrame:
    """One row per reliable window: the run's manoeuvre, the window's error [%], acceleration and std [%]."""
    needed = list(dict.fromkeys([*source_columns(ckpt.feature_names), "speed_mps", "gear"]))
    top_mps = veh.body.top_speed_kph * KPH
    rows = []
    for i, (df, sc) in enumerate(logs):
        log = check_log(df.drop(columns=[c for c in df.columns if c.startswith("true_")]), veh, needed, f"log {i}")
        w = batch.learned_windows(log, veh, ckpt, settings)
        m_kg = float(sc["mass_kg"])
        for j in np.flatnonzero(w.reliable):
            rows.append({"run": i, "mass_kg": m_kg, "pedal_start_pct": float(sc["pedal_start_pct"]),
                         "pedal_end_pct": float(sc["pedal_end_pct"]),
                         "initial_speed_kph": float(sc["initial_speed_mps"]) / KPH,
                         "ramp_time_s": float(sc["ramp_time_s"]), "torque_gain_error": float(sc["torque_gain_error"]),
                         "accel_mps2": float(w.accel_mps2[j]), "error_pct": 100 * (float(w.mass_kg[j]) / m_kg - 1),
                         "std_pct": 100 * float(settings.window_rel_std(w.accel_mps2[j])),
                         "limiter": bool(df["speed_mps"].max() >= top_mps - KPH)})
    t = pd.DataFrame(rows)
    t["manoeuvre"] = np.where(t["pedal_end_pct"] > t["pedal_start_pct"], "press", "release")
    t["inside_2std"] = np.abs(t["error_pct"]) <= 2 * t["std_pct"]
    return t


def grouped(t: pd.DataFrame) -> list[dict]:
    t = t.assign(accel_bin=pd.cut(t["accel_mps2"], ACCEL_BINS).astype(str))
    out = []
    for (man, lim, abin), g in t.groupby(["manoeuvre", "limiter", "accel_bin"], sort=True):
        out.append({"manoeuvre": man, "limiter": bool(lim), "accel_mps2": abin, "n_windows": int(len(g)),
                    "error_mean_pct": float(g["error_pct"].mean()),
                    "error_sd_pct": float(g["error_pct"].std(ddof=0)), "std_mean_pct": float(g["std_pct"].mean()),
                    "inside_2std": float(g["inside_2std"].mean())})
    return out


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--estimator", type=Path, default=ROOT / "models" / "estimators" / "estimator_N4.pt")
    ap.add_argument("--n-random-ramps", type=int, default=400)
    ap.add_argument("--seed", type=int, default=20251215, help="bench_estimate_accuracy.py's seed")
    ap.add_argument("--json", type=Path, default=ROOT / "benchmarks" / "results" / "lstm_grid_misses.json")
    ap.add_argument("--engine-torque-spread", action="store_true",
                    help="simulate the logs with the gain error in the engine (Effects.engine_torque_spread)")
    args = ap.parse_args(argv)
    effects = Effects(engine_torque_spread=args.engine_torque_spread)
    torch.set_num_threads(1)
    t0 = time.perf_counter()
    veh = VehicleParams.from_dict(yaml.safe_load((ROOT / "conf" / "vehicle" / "truck.yaml").read_text()))
    ckpt = load_checkpoint(args.estimator, expected_kind="estimator", expected_vehicle=veh.name)
    settings = batch.LearnedSettings.from_checkpoint(ckpt)
    lo, hi = float(ckpt.label_normaliser.x_min[0]), float(ckpt.label_normaliser.x_max[0])  # its training range
    report: dict = {"estimator": repo_relative(args.estimator), "seed": args.seed,
                    "top_speed_kph": veh.body.top_speed_kph, "engine_torque_spread": args.engine_torque_spread,
                    "sets": {}}
    sets = {"ramps": grid_ramp_logs(veh, lo, hi, args.seed, effects)[0],
            "random_ramps": drawn_ramp_logs(veh, lo, hi, args.n_random_ramps, args.seed, effects)[0]}
    for name, logs in sets.items():
        t = window_table(logs, veh, ckpt, settings)
        misses = t[~t["inside_2std"]]
        report["sets"][name] = {
            "n_logs": len(logs), "n_reliable_windows": int(len(t)), "inside_2std": float(t["inside_2std"].mean()),
            "groups": grouped(t),
            "misses": misses.drop(columns=["inside_2std"]).round(4).to_dict(orient="records")}
        print(f"{name}: {len(t)} reliable windows, {t['inside_2std'].mean():.3f} inside ±2 std, "
              f"{len(misses)} misses")
        for g in report["sets"][name]["groups"]:
            print(f"  {g['manoeuvre']:7s} limiter {g['limiter']!s:5s} a {g['accel_mps2']:11s} "
                  f"n {g['n_windows']:3d}  error {g['error_mean_pct']:+5.2f} ± {g['error_sd_pct']:4.2f} %  "
                  f"std {g['std_mean_pct']:4.2f} %  inside {g['inside_2std']:.2f}")
    report["wall_s"] = round(time.perf_counter() - t0, 1)
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(report, indent=1) + "\n")
    return report


if __name__ == "__main__":
    main()
