"""N4 when the torque gain error is the engine's, not the ECU report's (``Effects.engine_torque_spread``).

The pipeline's datasets put each run's gain error g on the reported torque
only: the engine delivers its nominal maps, so pedal and engine speed give
the delivered torque exactly and a network with the pedal among its inputs
can read the force past the torque signal's error. With
``engine_torque_spread`` the engine delivers 1 / (1 + g) of its maps and the
ECU reports the nominal-map torque, so no input carries g.

This script

1. composes ``params.yaml`` with ``effects.engine_torque_spread=true`` and
   only the datasets N4 needs (``estimator``, ``truck_test``) into
   ``WORK/params.yaml``; each dataset's seed follows from its name, so the
   runs, their masses and their gain draws are those of ``dvc repro``'s data;
2. generates them into ``WORK/data/raw`` and preprocesses them into
   ``WORK/data/prepared`` (about 2 min);
3. runs ``benchmarks/truck_rate_seeds.py`` on that data for each recipe
   (``default``: table 5.1; ``no_pedal``: the pedal left out of the inputs)
   and seed, with the same override, so the std calibration and the grid
   logs simulate the same engine (about 6 min per recipe and four seeds);
   ``baseline`` trains table 5.1 on ``dvc repro``'s own ``data/`` (the gain
   error on the report only) on the same seeds, for a comparison within one CPU;
4. runs the supervisor's RLS (``rls`` in ``params.yaml``) over the whole WLTC
   run at 12 t of both ``truck_test`` sets, which says whether the RLS, which
   reads only the reported torque, sees the two models alike
   (``OUT/rls_wltc.json``; needs ``dvc repro``'s ``data/raw``).

    python benchmarks/engine_torque_spread.py [--seeds 20240614 1 2 3] [--recipes default no_pedal baseline]
        [--work build/engine_torque_spread] [--out benchmarks/results/engine_torque_spread]

writes ``OUT/<recipe>.json`` (rows as ``truck_rate_seeds.py`` writes them).
Finished steps are not rerun; delete the work folder to redo them.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))
sys.path.insert(0, str(ROOT / "src"))

from regenerate import SEEDS, prepare_data, train_n4_seeds  # noqa: E402

SPREAD = "effects.engine_torque_spread=true"
NO_PEDAL = ["preprocess.truck.features=[speed_mps,accel_from_speed_mps2,engine_torque_nm,engine_speed_rpm]"]
# recipe -> (engine_torque_spread, overrides); "baseline" is table 5.1 on dvc repro's own data/, trained here,
# so that the comparison is between runs of one CPU (weights differ from CPU to CPU, see the README)
RECIPES = {
    "default": (True, []),
    "no_pedal": (True, NO_PEDAL),
    "baseline": (False, []),
}


def rls_wltc(raw_dirs: dict[str, Path]) -> dict:
    """The sliding-window RLS over the whole WLTC run at 12 t of each ``truck_test``: final and mean error."""
    from hdvmass.config import load_params
    from hdvmass.io.train_supervisor import wltc_rls_errors, wltc_run

    params = load_params(ROOT / "params.yaml")
    out = {}
    for name, raw in raw_dirs.items():
        e = wltc_rls_errors(wltc_run(params, raw), float(params["rls"]["window_s"]))
        out[name] = {"final_abs_pct_err": e["rls_final_abs_pct_err"],
                     "mean_abs_pct_err_after_window": e["rls_mean_abs_pct_err"]}
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=list(SEEDS))
    ap.add_argument("--recipes", nargs="+", default=list(RECIPES), choices=sorted(RECIPES))
    ap.add_argument("--work", type=Path, default=ROOT / "build" / "engine_torque_spread")
    ap.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results" / "engine_torque_spread")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    work = args.work.resolve()
    data = prepare_data(work, [SPREAD])
    print(f"data ready in {time.perf_counter() - t0:.0f} s", file=sys.stderr, flush=True)
    for recipe in args.recipes:
        spread, overrides = RECIPES[recipe]
        if not spread and not (ROOT / "data" / "prepared" / "truck_test.parquet").exists():
            raise SystemExit(f"recipe {recipe!r} trains on dvc repro's data/prepared, which is missing: run dvc repro")
        sets = [SPREAD, *overrides] if spread else overrides
        train_n4_seeds(args.seeds, work / recipe, data if spread else ROOT / "data", args.out / f"{recipe}.json", sets)
    if (ROOT / "data" / "raw" / "truck_test.parquet").exists():
        result = rls_wltc({"report_only": ROOT / "data" / "raw", "engine_torque_spread": data / "raw"})
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "rls_wltc.json").write_text(json.dumps(result, indent=1) + "\n")
        print(f"RLS on the WLTC at 12 t: {result}", file=sys.stderr)
    print(f"done in {time.perf_counter() - t0:.0f} s", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
