"""Where the RLS's systematic mass error comes from, and what the regressor settings take out.

On the press-and-release driving of the supervisor data (thesis 4.3, top
gear, 62-92 km/h, masses drawn off every training grid) the sliding-window
RLS runs on each log under two selections: the sensor's (``rls``: thesis
criteria plus 2 kN drive force) and the supervisor's (``thesis``: thesis
criteria plus the accelerator pressed, :data:`hdvmass.sensor.batch.THESIS_RLS`).

* rows: the simulator as configured (``realistic``), and with one effect
  switched off at a time: the ECU torque exact (no gain, offset, noise,
  delay or quantisation), no torque delay, one rolling coefficient, no tyre
  slip; the same seeds and masses in every row;
* columns: the regressor settings ``as_logged`` (the torque paired with the
  acceleration of its own time stamp, one rolling coefficient: eq. 4.1 as the
  thesis writes it), ``latency`` (the torque reported 50 ms later,
  :attr:`RegressorConfig.torque_latency_s`), ``rolling`` (mu(v),
  :attr:`RegressorConfig.speed_dependent_rolling`) and ``both`` (the default).

Each cell: mean and standard deviation over the runs of the final error with
the run's torque gain error removed, 100 (m_hat / (m (1 + g)) - 1), i.e. the
error of the estimator itself; and the share of runs within 3 % of the true
mass before that correction (``realistic`` row only matters there).

    python benchmarks/rls_bias_sources.py [--n-runs 20] [--json reports/rls_bias_sources.json]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import yaml
from tqdm.auto import tqdm

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from hdvmass.physics.effects import Effects  # noqa: E402
from hdvmass.physics.vehicle import VehicleParams  # noqa: E402
from hdvmass.sensor import batch  # noqa: E402
from hdvmass.sensor.config import RlsSensorConfig  # noqa: E402
from hdvmass.sensor.log_check import check_log  # noqa: E402
from hdvmass.sensor.simlogs import random_pedal_logs  # noqa: E402

EFFECT_ROWS = {
    "realistic": {},
    "exact_ecu_torque": {"ecu_torque_error": False},
    "no_torque_delay": {"sensor_delay": False},
    "one_rolling_coef": {"speed_dependent_rolling": False},
    "no_tyre_slip": {"tyre_slip": False},
}
REGRESSOR_COLUMNS = {
    "as_logged": {"torque_latency_s": 0.0, "speed_dependent_rolling": False},
    "latency": {"speed_dependent_rolling": False},
    "rolling": {"torque_latency_s": 0.0},
    "both": {},
}
SELECTIONS = {"rls": RlsSensorConfig(), "thesis": batch.THESIS_RLS}


def sensor_config(selection: str, regressors: dict) -> RlsSensorConfig:
    base = SELECTIONS[selection]
    return replace(base, regressors=replace(base.regressors, **regressors))


def press_release_runs(vehicle: VehicleParams, masses_kg: np.ndarray, duration_s: float, seed: int,
                       effects: Effects = Effects()) -> list:
    """One top-gear press-and-release log per mass (the supervisor's driving), seed + 10 i for the i-th."""
    logs = []
    for i, m in enumerate(masses_kg):
        logs += random_pedal_logs(vehicle, [float(m)], duration_s, seed=seed + 10 * i,
                                  speed_band_kph=(62.0, 92.0), hold_s=(1.5, 11.0), effects=effects)
    return logs


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n-runs", type=int, default=20)
    ap.add_argument("--duration-s", type=float, default=900.0)
    ap.add_argument("--seed", type=int, default=20261216)
    ap.add_argument("--json", type=Path, default=ROOT / "reports" / "rls_bias_sources.json")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    veh = VehicleParams.from_dict(yaml.safe_load((ROOT / "conf" / "vehicle" / "truck.yaml").read_text()))
    masses = np.round(np.random.default_rng(args.seed).uniform(7050.0, 12450.0, args.n_runs), 0)
    table: dict = {}
    for row, extra in tqdm(EFFECT_ROWS.items(), desc="simulator rows"):
        effects = Effects(**extra)
        logs = press_release_runs(veh, masses, args.duration_s, args.seed, effects)
        cells: dict = {}
        for sel in SELECTIONS:
            for col, reg in REGRESSOR_COLUMNS.items():
                cfg = sensor_config(sel, reg)
                err_floor, err = [], []
                for df, sc in logs:
                    m, g = float(sc["mass_kg"]), float(sc["torque_gain_error"])
                    log = check_log(df.drop(columns=[c for c in df.columns if c.startswith("true_")]), veh,
                                    batch.rls_required(cfg), "log")
                    m_hat = float(batch.rls_trace(log, veh, cfg).mass_kg[-1])
                    err_floor.append(100.0 * (m_hat / (m * (1.0 + g)) - 1.0))
                    err.append(100.0 * (m_hat / m - 1.0))
                e, f = np.asarray(err), np.asarray(err_floor)
                cells[f"{sel}/{col}"] = {"mean_pct": float(f.mean()), "std_pct": float(f.std(ddof=1)),
                                         "share_within_3_pct": float((np.abs(e) <= 3.0).mean()),
                                         "mean_abs_pct": float(np.abs(e).mean())}
        table[row] = cells
    result = {"vehicle": veh.name, "n_runs": args.n_runs, "duration_s": args.duration_s, "seed": args.seed,
              "masses_kg": masses.tolist(), "error": "final error with the run's torque gain removed, %",
              "table": table, "wall_s": time.perf_counter() - t0}
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(result, indent=1))
    for sel in SELECTIONS:
        print(f"\n{sel}: mean / std of the gain-removed final error % (share within 3 % of the true mass)")
        print(f"{'simulator':<18}" + "".join(f"{c:>24}" for c in REGRESSOR_COLUMNS))
        for row, cells in table.items():
            print(f"{row:<18}" + "".join(
                f"{cells[f'{sel}/{c}']['mean_pct']:>+9.2f} / {cells[f'{sel}/{c}']['std_pct']:.2f} "
                f"({cells[f'{sel}/{c}']['share_within_3_pct']:.2f})" for c in REGRESSOR_COLUMNS))
    print(f"\n{result['wall_s']:.0f} s -> {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
