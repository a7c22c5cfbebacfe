"""The virtual sensor on the same drives logged at 100, 50, 25 and 10 Hz: which methods a slow log still serves.

Fleet loggers often record the vehicle speed at 10 Hz (a J1939 CCVS message
every 100 ms) and the engine at 20-100 Hz. This script simulates top-gear
press-and-release drives (the thesis 4.3 cycle, 600 s, masses 7.1-10.6 t,
N4's range with its edge guard kept clear, another seed than the accuracy
benchmark's), keeps every k-th sample as a logger at 100 / k Hz would, and
runs ``hdvmass estimate`` on each log (the CLI's own function, as a user
calls it) with

* ``rls`` (sliding window) and ``rls --update pooled``,
* ``supervised-rls`` with the ``gain_free`` supervisor (at least 10 Hz: its
  network reads 10 Hz),
* ``lstm`` with N4 (at least its 5 Hz),

and reports per method and rate: the final error with the run's torque
gain error removed (mean and std; the gain passes one to one into every
torque-based estimate), the share of runs within 3 %, the mean final
statistical and total std, the share of runs inside +-2 std, and the share
of the log that is reliable.

    python benchmarks/sensor_sample_rate.py [--models models] [--n 20] [--seed 4242]
        [--json benchmarks/results/sensor_sample_rate.json]

About 30 s on one core with ``dvc repro``'s models.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd
import yaml
from tqdm.auto import tqdm

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from hdvmass.io.estimate import estimate_file  # noqa: E402
from hdvmass.physics.vehicle import VehicleParams  # noqa: E402
from hdvmass.sensor.simlogs import random_pedal_logs  # noqa: E402

RATES_HZ = (100, 50, 25, 10)
# method -> (CLI method, extra keyword arguments of estimate_file, model file under --models, lowest rate)
METHODS = {
    "rls": ("rls", {}, None, 0.0),
    "rls --update pooled": ("rls", {"update": "pooled"}, None, 0.0),
    "supervised-rls (gain_free)": ("supervised-rls", {}, "supervisor/supervisor_gain_free.pt", 10.0),
    "lstm (N4)": ("lstm", {}, "estimators/estimator_N4.pt", 5.0),
}


def _summary(rows: list[dict]) -> dict:
    t = pd.DataFrame(rows)
    err = 100.0 * (t["final_mass_kg"] / (t["mass_kg"] * (1.0 + t["gain_error"])) - 1.0)
    err_raw = 100.0 * (t["final_mass_kg"] / t["mass_kg"] - 1.0)
    return {
        "n_runs": len(t),
        "gain_removed_mean_pct": float(err.mean()), "gain_removed_std_pct": float(err.std(ddof=0)),
        "share_within_3_pct": float(np.mean(np.abs(err_raw) <= 3.0)),
        "gain_removed_share_within_3_pct": float(np.mean(np.abs(err) <= 3.0)),
        "mean_final_std_stat_pct": (float((100.0 * t["final_std_stat_kg"] / t["final_mass_kg"]).mean())
                                    if t["final_std_stat_kg"].notna().all() else None),
        "mean_final_std_pct": float((100.0 * t["final_std_kg"] / t["final_mass_kg"]).mean()),
        "coverage_2std": float(np.mean(np.abs(t["final_mass_kg"] - t["mass_kg"]) <= 2.0 * t["final_std_kg"])),
        "share_final_reliable": float(t["final_reliable"].mean()),
        "mean_reliable_share": float(t["reliable_share"].mean()),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--models", type=Path, default=ROOT / "models", help="dvc repro's models/")
    ap.add_argument("--n", type=int, default=20, help="drives")
    ap.add_argument("--seed", type=int, default=4242)
    ap.add_argument("--json", type=Path, default=ROOT / "benchmarks" / "results" / "sensor_sample_rate.json")
    args = ap.parse_args(argv)
    for _, _, model, _ in METHODS.values():
        if model is not None and not (args.models / model).is_file():
            raise SystemExit(f"{args.models / model}: not found; run `dvc repro` first (or give --models)")
    t0 = time.perf_counter()
    veh = VehicleParams.from_dict(yaml.safe_load((ROOT / "conf" / "vehicle" / "truck.yaml").read_text()))
    rng = np.random.default_rng(args.seed)
    masses = np.round(rng.uniform(7100.0, 10600.0, args.n), 0)
    rows: dict[str, dict[int, list[dict]]] = {m: {r: [] for r in RATES_HZ} for m in METHODS}
    with tempfile.TemporaryDirectory(prefix="hdvmass-rate-") as tmp:
        for i, m in enumerate(tqdm(masses, desc="drives")):
            df, sc = random_pedal_logs(veh, [float(m)], 600.0, seed=args.seed + 10 * i, speed_band_kph=(62.0, 92.0),
                                       hold_s=(1.5, 11.0))[0]
            df = df.drop(columns=[c for c in df.columns if c.startswith("true_")])
            for rate in RATES_HZ:
                log = Path(tmp) / f"log_{i}_{rate}.parquet"
                df.iloc[:: 100 // rate].reset_index(drop=True).to_parquet(log, index=False)
                for name, (method, extra, model, lowest) in METHODS.items():
                    if rate < lowest:
                        continue
                    with contextlib.redirect_stdout(io.StringIO()):
                        trace = estimate_file(log, "truck", method,
                                              None if model is None else str(args.models / model), **extra)
                    s = trace.summary()
                    rows[name][rate].append({
                        "mass_kg": float(m), "gain_error": float(sc["torque_gain_error"]),
                        "final_mass_kg": s["final_mass_kg"], "final_std_kg": s["final_mass_std_kg"],
                        "final_std_stat_kg": s.get("final_mass_std_stat_kg"),
                        "final_reliable": s["final_reliable"], "reliable_share": s["reliable_share"]})
    result = {"seed": args.seed, "n_drives": args.n, "duration_s": 600.0, "masses_kg": masses.tolist(),
              "models": {k: v[2] for k, v in METHODS.items()}, "rates_hz": list(RATES_HZ),
              "methods": {name: {str(rate): _summary(r) for rate, r in by_rate.items() if r}
                          for name, by_rate in rows.items()},
              "wall_s": round(time.perf_counter() - t0, 1)}
    for name, by_rate in result["methods"].items():
        for rate, s in by_rate.items():
            stat = s["mean_final_std_stat_pct"]
            print(f"{name:28s} {rate:>4} Hz: error (g removed) {s['gain_removed_mean_pct']:+.2f} ± "
                  f"{s['gain_removed_std_pct']:.2f} %, within 3 % {s['share_within_3_pct']:.2f}, std_stat "
                  f"{'-' if stat is None else f'{stat:.2f} %'}, std {s['mean_final_std_pct']:.2f} %, inside ±2 std "
                  f"{s['coverage_2std']:.2f}, final reliable {s['share_final_reliable']:.2f}, reliable "
                  f"{s['mean_reliable_share']:.2f} of the log")
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(result, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
