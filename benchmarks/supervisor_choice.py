"""Which supervisor the supervised RLS should run with, on logs no supervisor and no sensor setting was chosen on.

The virtual-sensor benchmark (``bench_estimate_accuracy.py``) runs the
supervised RLS with the ``multi_mass`` supervisor (trained across 7-13 t with
the thesis's inputs, the RLS mass among them). Its final estimates scatter
more than the RLS's own (0.9-1.1 % std with each run's torque gain removed,
against 0.2-0.3 % for a fit over every selected sample). This script says
where that scatter comes from and what the other supervisor variants of
``conf/supervisor`` give instead, on ``offset_prior.py``'s log sets (40
press-and-release runs of 900 s, 10 of them with an exact ECU torque, 10
WLTC loads per seed), with the sensor as shipped and with
``--slip-correction``:

* per cell, ``offset_prior.cell``'s figures (share within 3 %, the torque-gain
  floor, the error with the run's gain removed, +-2 std coverage) and the
  mean share of the log the supervisor flags;
* for the press-and-release set, the runs the supervisor flags for less
  than ``--rare-flag-share`` of the log: how many, their masses, and the
  error with the gain removed on those runs and on the rest.

    python benchmarks/supervisor_choice.py [--seeds 777 20251215 11 12 13] \
        [--supervisors multi_mass gain_free mass_free] [--json benchmarks/results/supervisor_choice.json]

About 12 minutes on one core for the defaults (``dvc repro``'s supervisors in
``models/supervisor/``).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import torch
from tqdm.auto import tqdm

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))
sys.path.insert(0, str(ROOT / "benchmarks"))

from hdvmass.io.estimate import load_vehicle  # noqa: E402
from hdvmass.learning.checkpoint import load_checkpoint  # noqa: E402
from hdvmass.sensor.batch import SUPERVISED_RLS, SupervisorSettings  # noqa: E402
from machine import cpu_model  # noqa: E402  (benchmarks/machine.py)
from offset_prior import cell, exact_torque_vehicle, log_sets, set_rows  # noqa: E402

SENSORS = {"default": SUPERVISED_RLS, "slip_correction": replace(SUPERVISED_RLS, slip_correction=True)}


def summarise(rows: list[dict], rare: float | None = None) -> dict:
    out = cell(rows)
    flag = np.array([r["flag_share"] for r in rows])
    out["mean_flag_share"] = float(flag.mean())
    if rare is not None:
        m = np.array([r["mass_kg"] for r in rows])
        err_g = 100 * (np.array([r["estimate_kg"] for r in rows]) / (m * (1 + np.array([r["gain"] for r in rows])))
                       - 1)
        few = flag < rare
        out["rarely_flagged"] = {
            "flag_share_below": rare, "n_runs": int(few.sum()), "masses_kg": sorted(m[few].tolist()),
            "gain_removed_mean_abs_pct": float(np.abs(err_g[few]).mean()) if few.any() else None,
            "gain_removed_max_abs_pct": float(np.abs(err_g[few]).max()) if few.any() else None,
            "others_gain_removed_mean_abs_pct": float(np.abs(err_g[~few]).mean()) if (~few).any() else None,
            "others_gain_removed_std_pct": float(err_g[~few].std()) if (~few).any() else None}
    return out


def pooled(per_seed: dict, supervisor: str, sensor: str, set_name: str) -> dict:
    """Counts over every seed: runs within 3 %, the floor, runs inside +-2 std."""
    cells = [per_seed[s][supervisor][sensor][set_name] for s in per_seed]
    n = sum(c["n_runs"] for c in cells)
    return {"n_runs": n,
            "within_3_pct": int(round(sum(c["share_within_3_pct"] * c["n_runs"] for c in cells))),
            "gain_floor": int(round(sum(c["gain_floor_share"] * c["n_runs"] for c in cells))),
            "inside_2std": int(round(sum(c["coverage_2std"] * c["n_runs"] for c in cells)))}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[777, 20251215, 11, 12, 13])
    ap.add_argument("--supervisors", nargs="+", default=["multi_mass", "gain_free", "mass_free"],
                    help="variants: models/supervisor/supervisor_<name>.pt")
    ap.add_argument("--models", type=Path, default=ROOT / "models" / "supervisor")
    ap.add_argument("--rare-flag-share", type=float, default=0.05)
    ap.add_argument("--json", type=Path, default=ROOT / "benchmarks" / "results" / "supervisor_choice.json")
    args = ap.parse_args(argv)
    torch.set_num_threads(1)
    t0 = time.perf_counter()
    veh, exact_veh = load_vehicle("truck"), exact_torque_vehicle()
    sups, md5 = {}, {}
    for name in args.supervisors:
        path = args.models / f"supervisor_{name}.pt"
        if not path.is_file():
            ap.error(f"--supervisors {name}: {path} does not exist (expected dvc repro's models/supervisor/)")
        sups[name] = load_checkpoint(path, expected_kind="supervisor", expected_vehicle=veh.name)
        md5[name] = hashlib.md5(path.read_bytes()).hexdigest()
    per_seed: dict = {}
    for seed in tqdm(args.seeds, desc="seeds"):
        sets = log_sets(veh, seed)
        per_seed[f"seed {seed}"] = res = {}
        for name, sup in sups.items():
            settings = SupervisorSettings.from_checkpoint(sup)
            res[name] = {}
            for label, config in SENSORS.items():
                res[name][label] = {
                    set_name: summarise(set_rows(logs, exact_veh if set_name == "random_pedal_exact_torque" else veh,
                                                 sup, settings, config),
                                        args.rare_flag_share if set_name == "random_pedal" else None)
                    for set_name, logs in sets.items()}
    set_names = ("random_pedal", "random_pedal_exact_torque", "wltc")
    totals = {name: {label: {s: pooled(per_seed, name, label, s) for s in set_names} for label in SENSORS}
              for name in sups}
    result = {"cpu": cpu_model(), "seeds": args.seeds, "supervisor_md5": md5, "totals": totals,
              "runs": per_seed, "wall_s": round(time.perf_counter() - t0, 1)}
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(result, indent=1) + "\n")
    for name in sups:
        for label in SENSORS:
            t = totals[name][label]
            print(f"{name:11s} {label:16s} " + "  ".join(
                f"{s}: {t[s]['within_3_pct']}/{t[s]['n_runs']} (floor {t[s]['gain_floor']})" for s in set_names))
    print(f"wrote {args.json} ({result['wall_s']} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
