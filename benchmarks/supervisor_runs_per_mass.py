"""The multi-mass supervisors trained on several runs per mass: is the mass shortcut the catalogue's?

``supervisor_multi`` (the training set of the ``multi_mass`` and
``gain_free`` supervisors) holds one 3000 s run per training mass, so the
thesis label's share at a mass is that one run's torque gain draw, and
``multi_mass`` learns which RLS masses to distrust
(``benchmarks/supervisor_choice.py``). This script regenerates
``supervisor_multi`` with ``--runs-per-mass`` runs of 3000 / n s per mass (the
same amount of data), labels it, trains those two variants on it with the
pipeline's own code and settings, and runs ``supervisor_choice.py`` on them.
It reports the label share per training mass and the supervised RLS's final
estimates over ``supervisor_choice.py``'s five seeds of log sets.

The other inputs of the supervisor stage (the unseen-mass set, the WLTC run)
are taken from ``--data``, a ``dvc repro``'s ``data/``. Models, data and the
figures' JSON go to ``--work``; the trainings are tracked in MLflow like the
stage's.

    python benchmarks/supervisor_runs_per_mass.py [--runs-per-mass 4] [--work build/supervisor_runs_per_mass] \
        [--json benchmarks/results/supervisor_runs_per_mass.json]

About 7 minutes on 2 cores.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import time
from pathlib import Path

import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))
sys.path.insert(0, str(ROOT / "benchmarks"))

from hdvmass.config import compose_params, generate_config  # noqa: E402
from hdvmass.io.generate import generate_all  # noqa: E402
from hdvmass.io.preprocess import preprocess_all  # noqa: E402
from hdvmass.io.rls_label import label_all  # noqa: E402
from hdvmass.io.train_supervisor import train_all  # noqa: E402

import supervisor_choice  # noqa: E402  (benchmarks/supervisor_choice.py)

DATASET = "supervisor_multi"
VARIANTS = ("multi_mass", "gain_free")


def label_share_by_mass(labelled: Path) -> dict[str, dict]:
    """Per training mass of the train split: the thesis label's share, the gain-free label's, the runs."""
    d = pd.read_parquet(labelled, columns=["scenario_id", "split", "mass_kg", "label", "label_gain_free"])
    g = d[d["split"] == "train"].groupby("mass_kg").agg(label=("label", "mean"),
                                                       label_gain_free=("label_gain_free", "mean"),
                                                       runs=("scenario_id", "nunique"))
    return {f"{m:.0f}": {"label_share": float(r.label), "label_gain_free_share": float(r.label_gain_free),
                         "runs": int(r.runs)} for m, r in g.iterrows()}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs-per-mass", type=int, default=4)
    ap.add_argument("--data", type=Path, default=ROOT / "data", help="a dvc repro's data/ (raw/, labelled/)")
    ap.add_argument("--work", type=Path, default=ROOT / "build" / "supervisor_runs_per_mass")
    ap.add_argument("--seeds", type=int, nargs="+", default=[777, 20251215, 11, 12, 13])
    ap.add_argument("--json", type=Path, default=ROOT / "benchmarks" / "results" / "supervisor_runs_per_mass.json")
    args = ap.parse_args(argv)
    if args.runs_per_mass < 1:
        ap.error(f"--runs-per-mass {args.runs_per_mass}: expected an integer >= 1")
    needed = [args.data / "labelled" / "supervisor_unseen.parquet", args.data / "labelled" / f"{DATASET}.parquet"]
    t0 = time.perf_counter()
    base = compose_params()
    spec = base["datasets"][DATASET]
    duration_s = float(spec["duration_s"]) * int(spec["n_runs"]) / args.runs_per_mass
    params = compose_params([f"datasets.{DATASET}.n_runs={args.runs_per_mass}",
                             f"datasets.{DATASET}.duration_s={duration_s:g}"])
    wltc_raw = args.data / "raw" / f"{params['supervisor']['wltc_dataset']}.parquet"
    missing = [str(p) for p in (*needed, wltc_raw) if not p.is_file()]
    if missing:
        ap.error(f"--data {args.data}: missing {missing} (expected the data/ of a dvc repro)")
    # only this dataset is made again; the stage's other inputs are the repro's
    params["datasets"] = {DATASET: params["datasets"][DATASET]}
    params["rls"]["label_datasets"] = [DATASET]
    params["rls"]["test_only_datasets"] = []
    params["supervisor"]["variants"] = {v: params["supervisor"]["variants"][v] for v in VARIANTS}
    work = args.work
    for sub in ("raw", "prepared", "labelled", "models"):
        (work / sub).mkdir(parents=True, exist_ok=True)
    generate_all(generate_config(params), work / "raw")
    preprocess_all(params, work / "raw", work / "prepared")
    label_all(params, work / "prepared", work / "labelled", work / "rls_label.json", work / "rls_variants.md")
    shutil.copy2(needed[0], work / "labelled" / needed[0].name)
    shutil.copy2(wltc_raw, work / "raw" / wltc_raw.name)
    trained = train_all(params, work / "labelled", work / "raw", work / "models", work / "train_supervisor.json")
    choice_json = work / "supervisor_choice.json"
    supervisor_choice.main(["--models", str(work / "models"), "--supervisors", *VARIANTS,
                            "--seeds", *map(str, args.seeds), "--json", str(choice_json)])
    choice = json.loads(choice_json.read_text())
    result = {"runs_per_mass": args.runs_per_mass, "duration_s": duration_s,
              "label_share_by_mass": {"one_run_per_mass (--data)": label_share_by_mass(needed[1]),
                                      f"{args.runs_per_mass}_runs_per_mass": label_share_by_mass(
                                          work / "labelled" / f"{DATASET}.parquet")},
              "supervisors": {v: {k: trained[v][k] for k in ("threshold", "best_epoch", "train_s") if k in trained[v]}
                              for v in VARIANTS},
              "totals": choice["totals"], "seeds": args.seeds, "cpu": choice["cpu"],
              "mean_flag_share": {v: {s: {k: c["mean_flag_share"] for k, c in r[v]["default"].items()}
                                      for s, r in choice["runs"].items()} for v in VARIANTS},
              "wall_s": round(time.perf_counter() - t0, 1)}
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(result, indent=1) + "\n")
    print(f"wrote {args.json} ({result['wall_s']} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
