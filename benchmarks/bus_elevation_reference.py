"""The bus network's elevation input on logs at another height: the figures docs/virtual_load_sensor.md quotes.

Each ``bus_test`` run of ``dvc repro`` (masses, winds and grades the bus
network never saw) is estimated as ``hdvmass estimate --method lstm`` does
it, with its elevation as simulated (each cycle starts at 0 m) and lifted
by ``--lift-m`` (a town above the sea), once with the elevation measured
from the last standstill (``LearnedSettings.elevation_reference =
"standstill"``, the sensor's default) and once as the log has it
(``"none"``). Per case: the final estimate's error, whether it is reliable,
its std, and whether the true mass lies within +- 2 std.

    python benchmarks/bus_elevation_reference.py [--lift-m 300]
        [--json benchmarks/results/bus_elevation_reference.json]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import pandas as pd

from hdvmass.dataprep.derived import source_columns
from hdvmass.io.estimate import load_vehicle
from hdvmass.learning.checkpoint import load_checkpoint
from hdvmass.sensor.batch import ELEVATION_REFERENCES, LearnedSettings, learned_trace
from hdvmass.sensor.log_check import check_log

ROOT = Path(__file__).resolve().parents[1]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--raw", type=Path, default=ROOT / "data" / "raw" / "bus_test.parquet")
    ap.add_argument("--model", type=Path, default=ROOT / "models" / "estimators" / "estimator_bus.pt")
    ap.add_argument("--lift-m", type=float, default=300.0)
    ap.add_argument("--json", type=Path, default=ROOT / "benchmarks" / "results" / "bus_elevation_reference.json")
    args = ap.parse_args(argv)

    vehicle = load_vehicle("city_bus")
    ckpt = load_checkpoint(args.model, expected_kind="estimator", expected_vehicle=vehicle.name)
    needed = list(dict.fromkeys([*source_columns(ckpt.feature_names), "speed_mps", "gear"]))
    raw = pd.read_parquet(args.raw)
    logged = raw.drop(columns=[c for c in raw.columns if c.startswith("true_")])
    cases: dict[str, list[dict]] = {}
    for reference in ELEVATION_REFERENCES:
        settings = LearnedSettings.from_checkpoint(ckpt, elevation_reference=reference)
        for lift in (0.0, args.lift_m):
            rows = []
            for sid, run in logged.groupby("scenario_id", sort=True):
                mass = float(run["mass_kg"].iloc[0])
                df = run.drop(columns=["scenario_id", "mass_kg"]).assign(elevation_m=run["elevation_m"] + lift)
                trace = learned_trace(check_log(df.reset_index(drop=True), vehicle, needed, f"run {sid}"),
                                      vehicle, ckpt, settings)
                m, s = float(trace.mass_kg[-1]), float(trace.mass_std_kg[-1])
                rows.append({"scenario_id": int(sid), "mass_kg": mass, "final_mass_kg": round(m, 1),
                             "final_std_kg": round(s, 1), "reliable": bool(trace.reliable[-1]),
                             "err_pct": round(100.0 * (m / mass - 1.0), 3),
                             "covered_2std": bool(abs(m - mass) <= 2.0 * s)})
            cases[f"{reference}_lift_{lift:g}m"] = rows
    summary = {}
    for key, rows in cases.items():
        err = np.array([r["err_pct"] for r in rows])
        summary[key] = {"runs": len(rows), "err_pct_min": float(err.min()), "err_pct_max": float(err.max()),
                        "mean_abs_err_pct": round(float(np.abs(err).mean()), 3),
                        "reliable": int(sum(r["reliable"] for r in rows)),
                        "covered_2std": int(sum(r["covered_2std"] for r in rows))}
    def shown(path: Path) -> str:   # relative to the repository where it lies there
        path = path.resolve()
        return str(path.relative_to(ROOT)) if path.is_relative_to(ROOT) else str(path)

    out = {"model": shown(args.model), "raw": shown(args.raw), "lift_m": args.lift_m, "summary": summary,
           "runs": cases}
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(out, indent=1) + "\n")
    for key, s in summary.items():
        print(f"{key}: {s}")
    print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
