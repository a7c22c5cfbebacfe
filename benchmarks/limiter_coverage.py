"""How often the truck networks' training runs reach the road-speed limiter, and with a pedal release.

The limiter fades the torque over the last 2 km/h below the vehicle's top
speed (``physics/simulate.py``). This counts the runs of a truck training
catalogue (``data/raw/estimator_R<i>.parquet``) whose speed enters that band,
the releases (final pedal below the initial one) among them, and the large
releases (from >= 60 % to <= 20 %), as in the T4 test window.

    python benchmarks/limiter_coverage.py [--raw data/raw/estimator_R4.parquet] [--vehicle truck]
        [--json benchmarks/results/limiter_coverage.json]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import pandas as pd

from hdvmass.io.estimate import load_vehicle
from hdvmass.io.parquet import read_metadata, scenario_table

ROOT = Path(__file__).resolve().parents[1]
FADE_KPH = 2.0  # the limiter's fade band below the top speed (1 / 1.8 m/s)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--raw", type=Path, default=ROOT / "data" / "raw" / "estimator_R4.parquet")
    ap.add_argument("--vehicle", default="truck", help="name in conf/vehicle or a YAML path: its limiter's top speed")
    ap.add_argument("--json", type=Path, default=ROOT / "benchmarks" / "results" / "limiter_coverage.json")
    args = ap.parse_args(argv)
    top_speed_kph = float(load_vehicle(args.vehicle).body.top_speed_kph)
    runs = scenario_table(read_metadata(args.raw)).set_index("scenario_id")
    speed = pd.read_parquet(args.raw, columns=["scenario_id", "speed_mps"])
    runs["max_speed_kph"] = speed.groupby("scenario_id")["speed_mps"].max() * 3.6
    limiter = runs["max_speed_kph"] > top_speed_kph - FADE_KPH
    release = runs["pedal_end_pct"] < runs["pedal_start_pct"]
    large = (runs["pedal_start_pct"] >= 60.0) & (runs["pedal_end_pct"] <= 20.0)
    out = {"raw": str(args.raw), "top_speed_kph": top_speed_kph, "fade_kph": FADE_KPH,
           "runs": int(len(runs)), "runs_on_limiter": int(limiter.sum()),
           "releases": int(release.sum()), "releases_on_limiter": int((release & limiter).sum()),
           "large_releases": int(large.sum()), "large_releases_on_limiter": int((large & limiter).sum())}
    print(json.dumps(out, indent=1))
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(out, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
