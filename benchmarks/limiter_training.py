"""Does N4's T4 miss come from how rarely its training runs meet the speed limiter?

``benchmarks/limiter_coverage.py`` counts the ``estimator_R4`` runs that reach
the limiter's band: 858 of 6480, and 31 of the 1080 large releases (60 % or
more to 20 % or less), the manoeuvre of T4 where most seeds' worst window
lies. This script adds one initial speed to the catalogue's four (60, 70,
80, 90 km/h) and trains table 5.1's N4 on the result, on the seeds of the
seed study:

* ``limiter``: 95 km/h, the truck's top speed, so that every one of the 1620
  added runs starts on the limiter (its press, hold and release included);
* ``control``: 65 km/h, as many added runs, none near the limiter, so that
  what more data alone does is measured beside it.

Both regenerate N4's two datasets into ``WORK/<recipe>/data``
(``regenerate.py``: the test set is ``dvc repro``'s, the training runs
interleave the added speed with the others, so their gain draws and the
validation split are drawn anew) and run ``truck_rate_seeds.py`` at 5 Hz
with the override. ``engine_torque_spread.py``'s ``baseline.json`` is the same
training on ``dvc repro``'s own catalogue on the same seeds, to compare on
one CPU.

    python benchmarks/limiter_training.py [--seeds 20240614 1 2 3] [--recipes limiter control]
        [--work build/limiter_training] [--out benchmarks/results/limiter_training]

writes ``OUT/<recipe>.json`` (rows as ``truck_rate_seeds.py`` writes them).
About 10 min per recipe on 2 cores. Finished steps are not rerun; delete the
work folder to redo them.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))

from regenerate import SEEDS, prepare_data, train_n4_seeds  # noqa: E402

# the thesis profile's initial speeds (conf/profile/thesis.yaml) with one added
RECIPES = {
    "limiter": "datasets.estimator.initial_speeds_kph=[60,70,80,90,95]",
    "control": "datasets.estimator.initial_speeds_kph=[60,65,70,80,90]",
}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=list(SEEDS))
    ap.add_argument("--recipes", nargs="+", default=list(RECIPES), choices=sorted(RECIPES))
    ap.add_argument("--work", type=Path, default=ROOT / "build" / "limiter_training")
    ap.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results" / "limiter_training")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    for recipe in args.recipes:
        override = RECIPES[recipe]
        work = (args.work / recipe).resolve()
        data = prepare_data(work, [override])
        print(f"{recipe}: data ready after {time.perf_counter() - t0:.0f} s", file=sys.stderr, flush=True)
        train_n4_seeds(args.seeds, work / "n4", data, args.out / f"{recipe}.json", [override])
    print(f"done in {time.perf_counter() - t0:.0f} s", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
