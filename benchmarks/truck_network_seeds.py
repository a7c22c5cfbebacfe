"""N1-N4 on other training seeds: does the T1-T4 bound hold for every truck network, or only the configured seed?

For each seed this composes ``params.yaml`` with ``train_estimator.seed=S``, trains the truck networks it
is given (N1-N3 by default; N4 over seeds is ``truck_rate_seeds.py``'s, with its virtual-sensor grid) with
``stages/train_estimator.py`` (two at a time, one torch thread each, the std calibration included, as in
the stage) and tests them with ``hdvmass estimator-test`` (WLTC class 2 windows T1-T6, the loads in each
network's range). It reports, per network and seed, the validation error, the T1-T4 mean and max, the T5
and T6 means, the worst T1-T4 window and the run's torque gain error there.

    python benchmarks/truck_network_seeds.py [--seeds 1 2 3] [--networks N1 N2 N3]
        [--work build/truck_network_seeds] [--json benchmarks/results/truck_network_seeds.json]
        [--set KEY=VALUE ...]

``--set`` adds Hydra overrides to every job (a recipe to compare over seeds, say
``train_estimator.truck.hidden_units=24``); give each its own ``--work`` folder. With ``--set`` the
configured seed is a seed like any other: list it in ``--seeds`` to train it.

About 5 minutes a seed for N1-N3 on 2 cores. A seed whose outputs are already in the work folder is not
trained again (delete its folder to redo it). The configured seed's networks are ``dvc repro``'s
(``reports/train_estimator.json``, ``reports/metrics.json``) and are not retrained here.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))
sys.path.insert(0, str(ROOT / "benchmarks"))

from truck_rate_seeds import t1_t4_windows, train_job  # noqa: E402

from hdvmass.config import load_params  # noqa: E402

NETWORKS = ("N1", "N2", "N3", "N4")


def worst_window(model: Path, prepared: Path) -> dict:
    """The network's worst T1-T4 window over the loads in its range: segment, mass, error, the run's gain error."""
    import numpy as np

    from hdvmass.io.train_estimator import _load_estimator

    w = t1_t4_windows(_load_estimator(model), prepared)
    sel = w["sel"]
    m, err = w["m"][sel], (w["m_hat"][sel] / w["m"][sel] - 1.0) * 100.0
    i = int(np.argmax(np.abs(err)))
    return {"segment": f"T{w['segment'][sel][i]}", "mass_kg": float(m[i]), "error_pct": float(err[i]),
            "torque_gain_error_pct": float(w["gain"][sel][i] * 100.0)}


def train_and_test(seed: int, networks: list[str], prepared: Path, work: Path,
                   extra: list[str] = ()) -> list[dict]:
    job = work / f"seed{seed}"
    overrides = [f"train_estimator.seed={seed}", f"train_estimator.networks=[{','.join(networks)}]", *extra]
    train_job(job, overrides, prepared, f"{', '.join(networks)} on seed {seed}")
    trained = json.loads((job / "train_estimator.json").read_text())["networks"]
    test = json.loads((job / "test.json").read_text())
    rows = []
    for net in networks:
        t, seg = test[net], test[net]["segments"]
        rows.append({
            "network": net, "seed": seed,
            "val_mape_pct": trained[net]["val_mape_pct"], "best_epoch": trained[net]["best_epoch"],
            "train_s": trained[net]["train_s"],
            "t1_t4_mean_abs_pct_err": t["T1_T4_mean_ape_pct"], "t1_t4_max_abs_pct_err": t["T1_T4_max_ape_pct"],
            "segment_mean_abs_pct_err": {k: v["mean_ape_pct"] for k, v in seg.items()},
            "segment_max_abs_pct_err": {k: v["max_ape_pct"] for k, v in seg.items()},
            "worst_window": worst_window(job / "models" / f"estimator_{net}.pt", prepared),
        })
    return rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    ap.add_argument("--networks", nargs="+", default=["N1", "N2", "N3"], choices=NETWORKS)
    ap.add_argument("--work", type=Path, default=ROOT / "build" / "truck_network_seeds")
    ap.add_argument("--json", type=Path, default=ROOT / "benchmarks" / "results" / "truck_network_seeds.json")
    ap.add_argument("--data", type=Path, default=ROOT / "data", help="folder with dvc repro's prepared/")
    ap.add_argument("--set", dest="extra", nargs="+", default=[], metavar="KEY=VALUE",
                    help="Hydra overrides for every job")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    configured = load_params(ROOT / "params.yaml")
    prepared = (args.data / "prepared").resolve()
    if not (prepared / "truck_test.parquet").is_file():
        raise SystemExit(f"{prepared}: no truck_test.parquet; run `dvc repro preprocess` first")
    args.work.mkdir(parents=True, exist_ok=True)
    rows = [r for s in args.seeds for r in train_and_test(s, list(args.networks), prepared, args.work, args.extra)]
    for r in rows:
        w, seg = r["worst_window"], r["segment_mean_abs_pct_err"]
        print(f"{r['network']} seed {r['seed']}: val {r['val_mape_pct']:.2f} %, T1-T4 mean "
              f"{r['t1_t4_mean_abs_pct_err']:.2f} max {r['t1_t4_max_abs_pct_err']:.2f} %, T5 / T6 mean "
              f"{seg.get('T5', float('nan')):.2f} / {seg.get('T6', float('nan')):.2f} %, {r['train_s']:.0f} s; "
              f"worst {w['segment']} at {w['mass_kg']:.0f} kg {w['error_pct']:+.2f} % "
              f"(gain error {w['torque_gain_error_pct']:+.2f} %)")
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps({"configured_seed": configured["train_estimator"]["seed"],
                                     "networks": list(args.networks), "extra_overrides": args.extra,
                                     "rows": rows,
                                     "wall_s_this_call": round(time.perf_counter() - t0, 1)}, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
