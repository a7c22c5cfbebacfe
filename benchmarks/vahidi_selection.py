"""Why the RLS sensor refuses Vahidi's mass + grade model with the drive-force selection.

The sensor's one-parameter RLS keeps only samples with phi = F_traction -
F_aero >= 2 kN (``RlsSensorConfig.min_net_force_n``). Vahidi's second
parameter is an intercept (rolling + grade), identified by the spread of
phi; this benchmark runs the sensor's Vahidi RLS (``batch.rls_trace``) on
the press-and-release runs of ``benchmarks/rls_bias_sources.py`` (same
seed, masses and driving) and on WLTC class 2 runs, with the selection, without it
and with the pedal gate instead, and reports the final error with each
run's torque gain removed, 100 (m_hat / (m (1 + g)) - 1), and the share of
runs within 3 % of the true mass.

The 2 kN row is the combination the sensor now refuses: the config is
built past that check (``object.__setattr__`` on the frozen dataclass) to
measure what the refusal prevents.

    python benchmarks/vahidi_selection.py [--n-runs 20] [--json reports/vahidi_selection.json]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
import yaml
from tqdm.auto import tqdm

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from hdvmass.estimation.regressors import RegressorConfig  # noqa: E402
from hdvmass.physics.vehicle import VehicleParams  # noqa: E402
from hdvmass.sensor import batch  # noqa: E402
from hdvmass.sensor.config import DRIVE_FORCE_N, RlsSensorConfig  # noqa: E402
from hdvmass.sensor.log_check import check_log  # noqa: E402
from hdvmass.sensor.simlogs import wltc_logs  # noqa: E402
from rls_bias_sources import press_release_runs  # noqa: E402  (the same runs as that benchmark)


def selections() -> dict[str, RlsSensorConfig]:
    with_force = RlsSensorConfig(variant="vahidi")
    object.__setattr__(with_force, "min_net_force_n", DRIVE_FORCE_N)  # refused by the constructor, on purpose
    return {"drive_force_2kN": with_force,
            "none": RlsSensorConfig(variant="vahidi"),
            "pedal_gate": RlsSensorConfig(variant="vahidi", regressors=RegressorConfig(exclude_pedal_released=True))}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n-runs", type=int, default=20)
    ap.add_argument("--n-wltc", type=int, default=10)
    ap.add_argument("--duration-s", type=float, default=900.0)
    ap.add_argument("--seed", type=int, default=20261216)
    ap.add_argument("--json", type=Path, default=ROOT / "reports" / "vahidi_selection.json")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    veh = VehicleParams.from_dict(yaml.safe_load((ROOT / "conf" / "vehicle" / "truck.yaml").read_text()))
    masses = np.round(np.random.default_rng(args.seed).uniform(7050.0, 12450.0, args.n_runs), 0)
    log_sets = {"random_pedal": press_release_runs(veh, masses, args.duration_s, args.seed),
                "wltc": wltc_logs(veh, 7130.0, 500.0, args.n_wltc, seed=args.seed + 7, cycle_start_s=0.0)}
    table: dict = {}
    for sel, cfg in tqdm(selections().items(), desc="selections"):
        for name, logs in log_sets.items():
            err, err_floor = [], []
            for df, sc in logs:
                m, g = float(sc["mass_kg"]), float(sc["torque_gain_error"])
                log = check_log(df.drop(columns=[c for c in df.columns if c.startswith("true_")]), veh,
                                batch.rls_required(cfg), "log")
                m_hat = float(batch.rls_trace(log, veh, cfg).mass_kg[-1])
                err.append(100.0 * (m_hat / m - 1.0))
                err_floor.append(100.0 * (m_hat / (m * (1.0 + g)) - 1.0))
            e, f = np.asarray(err), np.asarray(err_floor)
            table[f"{sel}/{name}"] = {"n_runs": len(e), "mean_pct": float(f.mean()), "std_pct": float(f.std(ddof=1)),
                                      "max_abs_pct": float(np.abs(f).max()),
                                      "share_within_3_pct": float((np.abs(e) <= 3.0).mean())}
    result = {"vehicle": veh.name, "seed": args.seed, "duration_s": args.duration_s, "masses_kg": masses.tolist(),
              "error": "final error with the run's torque gain removed, %", "table": table,
              "wall_s": time.perf_counter() - t0}
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(result, indent=1) + "\n")
    for key, c in table.items():
        print(f"{key:28s} runs {c['n_runs']:3d}  gain removed {c['mean_pct']:+7.2f} / {c['std_pct']:.2f} %"
              f" (max |.| {c['max_abs_pct']:.1f} %)  within 3 %: {c['share_within_3_pct']:.2f}")
    print(f"{result['wall_s']:.0f} s -> {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
