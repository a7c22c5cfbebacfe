"""``check_log`` over every run that ``generate`` wrote: the simulator's own logs must all pass.

The virtual sensor's log checks (``hdvmass.sensor.log_check``) refuse a log
whose channels contradict each other. Their bands are only safe if no
honest log falls outside them, so this script runs ``check_log`` on every
run of the raw datasets (true_* columns dropped, as a user's log has none)
and reports, per dataset, the runs refused (with the first messages) and the
cross-check ratios that the bands judge:

* the accelerometer against the slope of the speed, less gravity
  (``log_check.accel_gain``; band 0.5..2 with the grade logged);
* the elevation's change against the climb that the grade gives over the
  distance driven (``log_check.elevation_gain``; band 0.5..2, judged where
  the grade gives 10 m of climb or more);
* the steepest 200 m of road the elevation gives, grade logged or not
  (``log_check.steepest_climb``; refused above 25 %).

    python benchmarks/log_check_datasets.py [--data data/raw] [--json benchmarks/results/log_check_datasets.json]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from tqdm import tqdm

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from hdvmass.errors import DataError  # noqa: E402
from hdvmass.io.parquet import read_dataset  # noqa: E402
from hdvmass.physics.vehicle import VehicleParams  # noqa: E402
from hdvmass.sensor.log_check import accel_gain, check_log, elevation_gain, steepest_climb  # noqa: E402

REQUIRED = ["speed_mps", "engine_torque_nm", "engine_speed_rpm", "gear"]


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, default=ROOT / "data" / "raw")
    ap.add_argument("--json", type=Path, default=ROOT / "benchmarks" / "results" / "log_check_datasets.json")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    data = args.data.resolve()
    report: dict = {"data": str(data.relative_to(ROOT)) if data.is_relative_to(ROOT) else str(data), "datasets": {}}
    for path in sorted(args.data.glob("*.parquet")):
        df, meta = read_dataset(path)
        vehicle = VehicleParams.model_validate(meta["vehicle"])  # the vehicle the dataset was simulated with
        refused, accel, elev, steep = [], [], [], []
        runs = df.groupby("scenario_id", sort=True)
        for sid, g in tqdm(runs, desc=path.stem, unit="run", leave=False):
            g = g.drop(columns=[c for c in g.columns if c.startswith("true_")]).reset_index(drop=True)
            try:
                log = check_log(g, vehicle, REQUIRED, f"{path.stem}/{sid}")
            except DataError as exc:
                refused.append(str(exc))
                continue
            for out, found in ((accel, accel_gain(log.signals, log.t_s)), (elev, elevation_gain(log.signals, log.t_s)),
                               (steep, steepest_climb(log.signals, log.t_s))):
                if found is not None:
                    out.append(abs(found[0]) if out is steep else found[0])

        def span(x: list[float]) -> list[float] | None:
            return [round(min(x), 4), round(max(x), 4)] if x else None

        report["datasets"][path.stem] = {
            "vehicle": vehicle.name, "runs": runs.ngroups, "refused": len(refused), "first_refusals": refused[:3],
            "accel_gain_judged_runs": len(accel), "accel_gain_range": span(accel),
            "elevation_gain_judged_runs": len(elev), "elevation_gain_range": span(elev),
            # the steepest 200 m of road the elevation gives in each run (refused above 25 %)
            "steepest_climb_judged_runs": len(steep), "steepest_climb_range": span(steep)}
        d = report["datasets"][path.stem]
        print(f"{path.stem}: {d['runs']} runs, {d['refused']} refused; accelerometer / speed slope "
              f"{d['accel_gain_range']} over {len(accel)} runs; elevation / grade climb {d['elevation_gain_range']} "
              f"over {len(elev)} runs; steepest 200 m of road {d['steepest_climb_range']} over {len(steep)} runs",
              flush=True)
    report["wall_s"] = round(time.perf_counter() - t0, 1)
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(report, indent=1) + "\n")
    return report


if __name__ == "__main__":
    main()
