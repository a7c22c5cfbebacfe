"""How the supervised RLS's offset correction depends on the prior std of its constant term.

The supervised RLS takes theta_2, the pooled fit's constant term, off eq.
4.1's y before its sliding window (``RlsSensorConfig.offset = "pooled"``),
with a zero-mean prior of std ``offset_prior_mps2`` on theta_2. The default,
0.0092 m/s^2 for the truck, comes from the vehicle file (the ECU torque's
10 N m offset spread through the top gear at the unladen mass, and the
rolling coefficient 5 % off; ``RlsSensorConfig.offset_prior``). This script
checks that choice on logs of its own, drawn with another seed than
``bench_estimate_accuracy.py``'s, so that the accuracy benchmark does not
choose its own setting:

* rows: no correction (eq. 4.1 as the thesis fits it), the prior std at
  half, one and two times the default, and no prior (the free intercept);
* log sets: top-gear press-and-release driving (40 runs of 900 s), the same
  with an exact ECU torque (10 runs, estimated with a torque latency of 0 s
  as the vehicle file of such logs says), the WLTC class 2 cycle (10 loads);
* each cell: the share of final estimates within 3 %, the torque-gain floor
  (the share of runs whose drawn |g| is within 3 %), the share and the
  signed mean / std of the error with the run's gain removed, and the
  share of runs inside +-2 std, and the share that ends reliable (a run
  the supervisor never flags keeps the start value).

    python benchmarks/offset_prior.py [--seed 777] [--json benchmarks/results/offset_prior.json]

About 3 minutes on one core.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import torch
import yaml
from tqdm.auto import tqdm

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from hdvmass.io.estimate import load_vehicle  # noqa: E402
from hdvmass.learning.checkpoint import load_checkpoint  # noqa: E402
from hdvmass.physics.effects import Effects  # noqa: E402
from hdvmass.physics.vehicle import VehicleParams  # noqa: E402
from hdvmass.sensor.batch import (THESIS_RLS, SupervisorSettings, rls_required, supervised_trace,  # noqa: E402
                                  supervisor_log_columns)
from hdvmass.sensor.config import RlsSensorConfig  # noqa: E402
from hdvmass.sensor.log_check import check_log  # noqa: E402
from hdvmass.sensor.simlogs import random_pedal_logs, wltc_logs  # noqa: E402

# the prior std as a multiple of the vehicle's default (None: no correction; 1e5 x: in effect no prior)
ROWS = {"none (thesis eq. 4.1)": None, "0.5 x default": 0.5, "default": 1.0, "2 x default": 2.0,
        "no prior (free intercept)": 1.0e5}


def exact_torque_vehicle() -> VehicleParams:
    """The truck's file as a user describes a log with an exact ECU torque: no torque latency."""
    raw = yaml.safe_load((ROOT / "conf" / "vehicle" / "truck.yaml").read_text())
    raw["sensors"]["engine_torque_nm"]["delay_s"] = 0.0
    return VehicleParams.from_dict(raw)


def log_sets(veh: VehicleParams, seed: int, effects_update: dict | None = None) -> dict[str, list]:
    """The three log sets, simulated for ``veh``; ``effects_update``: simulator effects changed in every run
    (e.g. ``{"tyre_slip": False}``)."""
    update = effects_update or {}
    effects, exact_effects = Effects(**update), Effects(**{**update, "ecu_torque_error": False})
    rng = np.random.default_rng(seed)
    pedal, exact = [], []
    for i, m in enumerate(np.round(rng.uniform(7050.0, 12450.0, 40), 0)):
        pedal += random_pedal_logs(veh, [float(m)], 900.0, seed=seed + 10 * i, speed_band_kph=(62.0, 92.0),
                                   hold_s=(1.5, 11.0), effects=effects)
    for i, m in enumerate(np.round(rng.uniform(7050.0, 12450.0, 10), 0)):
        exact += random_pedal_logs(veh, [float(m)], 900.0, seed=seed + 10 * i + 5, speed_band_kph=(62.0, 92.0),
                                   hold_s=(1.5, 11.0), effects=exact_effects)
    return {"random_pedal": pedal, "random_pedal_exact_torque": exact,
            "wltc": wltc_logs(veh, 7400.0, 500.0, 10, seed=seed + 7, cycle_start_s=0.0, effects=effects)}


def set_rows(logs: list, veh: VehicleParams, sup, settings, config: RlsSensorConfig) -> list[dict]:
    """One row per run of ``logs``, the supervised RLS run with ``config``: true mass, gain error, final
    estimate and std, reliable at the end, and the share of the log the supervisor flags."""
    needed = list(dict.fromkeys(rls_required(THESIS_RLS) + supervisor_log_columns(sup)))
    rows = []
    for df, sc in logs:
        log = check_log(df.drop(columns=[c for c in df.columns if c.startswith("true_")]), veh, needed)
        tr = supervised_trace(log, veh, sup, settings, config)
        rows.append({"mass_kg": float(sc["mass_kg"]), "gain": float(sc["torque_gain_error"]),
                     "estimate_kg": float(tr.mass_kg[-1]), "std_kg": float(tr.mass_std_kg[-1]),
                     "reliable": bool(tr.reliable[-1]), "flag_share": float(tr.info["flag_share"])})
    return rows


def set_cells(sets: dict[str, list], veh: VehicleParams, exact_veh: VehicleParams, sup, settings,
              config: RlsSensorConfig) -> dict[str, dict]:
    """:func:`cell` of each log set, the supervised RLS run with ``config`` (the exact-torque set with
    ``exact_veh``, whose file says so)."""
    return {name: cell(set_rows(logs, exact_veh if name == "random_pedal_exact_torque" else veh, sup, settings,
                                config))
            for name, logs in sets.items()}


def cell(rows: list[dict]) -> dict:
    """The figures of one log set from :func:`set_rows`'s rows."""
    m, g, est, std, ok = (np.array([r[k] for r in rows]) for k in ("mass_kg", "gain", "estimate_kg", "std_kg",
                                                                   "reliable"))
    err = 100 * (est / m - 1)
    err_g = 100 * (est / (m * (1 + g)) - 1)
    return {"n_runs": int(m.size), "share_within_3_pct": float(np.mean(np.abs(err) <= 3)),
            "gain_floor_share": float(np.mean(np.abs(g) <= 0.03)),
            "gain_removed_share_within_3_pct": float(np.mean(np.abs(err_g) <= 3)),
            "gain_removed_mean_signed_pct": float(err_g.mean()), "gain_removed_std_pct": float(err_g.std()),
            "max_abs_pct": float(np.abs(err).max()), "coverage_2std": float(np.mean(np.abs(est - m) <= 2 * std)),
            # a run the supervisor never flags keeps the start value, within 3 % only by chance
            "share_final_reliable": float(ok.mean()),
            "share_within_3_pct_and_reliable": float(np.mean((np.abs(err) <= 3) & ok))}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=777)
    ap.add_argument("--supervisor", type=Path, default=ROOT / "models" / "supervisor" / "supervisor_multi_mass.pt")
    ap.add_argument("--json", type=Path, default=ROOT / "benchmarks" / "results" / "offset_prior.json")
    args = ap.parse_args(argv)
    torch.set_num_threads(1)
    t0 = time.perf_counter()
    veh = load_vehicle("truck")
    default_prior = RlsSensorConfig(offset="pooled").offset_prior(veh)
    exact_veh = exact_torque_vehicle()
    sup = load_checkpoint(args.supervisor, expected_kind="supervisor", expected_vehicle=veh.name)
    settings = SupervisorSettings.from_checkpoint(sup)
    sets = log_sets(veh, args.seed)
    result: dict = {"seed": args.seed, "supervisor": str(args.supervisor.relative_to(ROOT))
                    if args.supervisor.is_relative_to(ROOT) else str(args.supervisor),
                    "default_prior_mps2": default_prior, "average_s": settings.average_s, "rows": {}}
    for label, factor in tqdm(ROWS.items(), desc="prior"):
        prior = None if factor is None else factor * default_prior
        cfg = THESIS_RLS if prior is None else replace(THESIS_RLS, offset="pooled", offset_prior_mps2=prior)
        result["rows"][label] = {"offset_prior_mps2": prior,
                                 "sets": set_cells(sets, veh, exact_veh, sup, settings, cfg)}
    result["wall_s"] = round(time.perf_counter() - t0, 1)
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(result, indent=1) + "\n")
    for label, r in result["rows"].items():
        print(label)
        for name, c in r["sets"].items():
            print(f"  {name:26s} within 3 %: {c['share_within_3_pct']:.3f} (floor {c['gain_floor_share']:.3f}); "
                  f"gain removed {c['gain_removed_share_within_3_pct']:.3f}, {c['gain_removed_mean_signed_pct']:+.2f}"
                  f" +- {c['gain_removed_std_pct']:.2f} %; max {c['max_abs_pct']:.1f} %; "
                  f"+-2 std {c['coverage_2std']:.2f}; reliable at the end {c['share_final_reliable']:.3f}, "
                  f"within 3 % and reliable {c['share_within_3_pct_and_reliable']:.3f}")
    print(f"wrote {args.json} in {result['wall_s']} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
