"""What is left in the pooled RLS fit, and why the sensor does not correct the tyre slip.

For simulated logs (the virtual-sensor benchmark's press-and-release driving
and WLTC class 2, other seeds), fits over the whole log the samples the
pooled sensor selects (``--method rls --update pooled``: thesis selection,
accelerator pressed) three ways, and reports each run's error against the
torque-implied mass m (1 + g), g the run's torque gain error:

* ``one_parameter``: y = phi / m (eq. 4.1 through the origin);
* ``pooled``: y = phi / m + theta_2 (the sensor's pooled fit);
* ``pooled_slip_corrected``: the same with phi + d(v F_traction)/dt / (C_x s g)
  for the driven wheels' slip s = F / (C_x F_z,driven) that the wheel-speed
  signal carries (C_x the tyres' slip stiffness, s the driven axle's load
  share), so that y's kinematic acceleration is the vehicle's, not the
  wheels';
* ``pooled_speed_corrected``: the same slip taken off the speed before it is
  differentiated instead (y less the slip's share of the acceleration,
  :func:`hdvmass.sensor.batch.slip_corrected`, modelled at the running RLS
  mass; the sensor's ``--slip-correction``, which also drops the samples
  whose slip window holds a gear change): a correction of y, not of the
  regressor.

Effect sets: every simulator effect on, and the same with the tyre slip off
(where the slip term has nothing to correct).

    python benchmarks/pooled_bias_sources.py     # about 2 min

writes ``benchmarks/results/pooled_bias_sources.json``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from hdvmass.estimation.regressors import RegressorConfig, compute_regressors, smooth_derivative  # noqa: E402
from hdvmass.physics.effects import Effects  # noqa: E402
from hdvmass.physics.vehicle import G_MPS2, VehicleParams  # noqa: E402
from hdvmass.sensor.batch import rls_core, rls_required, rls_selection, slip_corrected  # noqa: E402
from hdvmass.sensor.config import RlsSensorConfig  # noqa: E402
from hdvmass.sensor.log_check import check_log  # noqa: E402
from hdvmass.sensor.simlogs import random_pedal_logs, wltc_logs  # noqa: E402

FITS = ("one_parameter", "pooled", "pooled_slip_corrected", "pooled_speed_corrected")
POOLED = RlsSensorConfig(update="pooled", regressors=RegressorConfig(exclude_pedal_released=True))


def _fits(df, vehicle: VehicleParams) -> dict[str, float]:
    log = check_log(df, vehicle, rls_required(POOLED))
    core = rls_core(log, vehicle, POOLED)
    reg = compute_regressors(log.wide(), vehicle, log.rate_hz, POOLED.regressors)
    ty = vehicle.tyres
    cfg = POOLED.regressors
    # v s = v F / (C_x share m g): its derivative is in the wheel-speed acceleration, (1 / m) d(v F)/dt / (C_x share g)
    vf = np.nan_to_num(log.signals["speed_mps"][None] * reg.f_traction_n)
    psi = smooth_derivative(vf, log.rate_hz, cfg.derivative_window_s, cfg.derivative_polyorder)[0]
    psi = psi / (ty.slip_stiffness * ty.driven_axle_load_share * G_MPS2)
    use = core.used & np.isfinite(psi)
    phi, y = core.phi_n[use], core.y_mps2[use]
    # the sensor's --slip-correction, modelled at the running RLS mass; it also drops the samples whose
    # slip window holds a gear change
    corr = slip_corrected(log, vehicle, POOLED, rls_selection(log, vehicle, POOLED), core.mass_kg)
    use_c = core.used & corr.use

    def two(p: np.ndarray, y: np.ndarray = y) -> float:
        th, *_ = np.linalg.lstsq(np.c_[p, np.ones_like(p)], y, rcond=None)
        return 1.0 / th[0]

    return {"one_parameter": float((phi @ phi) / (phi @ y)), "pooled": two(phi),
            "pooled_slip_corrected": two(phi + psi[use]),
            "pooled_speed_corrected": two(core.phi_n[use_c], corr.reg.y_mps2[0][use_c]),
            "used_share": float(use.mean())}


def _run_set(logs, vehicle: VehicleParams) -> dict:
    rows = []
    for df, sc in logs:
        f = _fits(df, vehicle)
        ref = sc["mass_kg"] * (1.0 + sc["torque_gain_error"])
        rows.append({"mass_kg": sc["mass_kg"], "gain_error": sc["torque_gain_error"],
                     "torque_offset_nm": sc["torque_offset_nm"], "used_share": f["used_share"],
                     **{k: 100.0 * (f[k] / ref - 1.0) for k in FITS}})
    out: dict = {"n_runs": len(rows)}
    for k in FITS:
        e = np.array([r[k] for r in rows])
        out[k] = {"mean_pct": float(e.mean()), "std_pct": float(e.std()), "max_abs_pct": float(np.abs(e).max())}
    out["runs"] = [{k: round(float(v), 4) for k, v in r.items()} for r in rows]
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n-pedal", type=int, default=8)
    ap.add_argument("--duration-s", type=float, default=900.0)
    ap.add_argument("--seed", type=int, default=20261217)
    ap.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results" / "pooled_bias_sources.json")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    veh = VehicleParams.from_dict(yaml.safe_load((ROOT / "conf" / "vehicle" / "truck.yaml").read_text()))
    rng = np.random.default_rng(args.seed)
    masses = np.round(rng.uniform(7050.0, 12450.0, args.n_pedal), 0)
    result: dict = {"seed": args.seed, "vehicle": veh.name, "reference": "m (1 + g), g the run's torque gain error",
                    "sets": {}}
    for name, effects in (("random_pedal", Effects()), ("random_pedal_no_tyre_slip", Effects(tyre_slip=False))):
        logs = []
        for i, m in enumerate(masses):
            logs += random_pedal_logs(veh, [float(m)], args.duration_s, seed=args.seed + 10 * i,
                                      speed_band_kph=(62.0, 92.0), hold_s=(1.5, 11.0), effects=effects)
        result["sets"][name] = _run_set(logs, veh)
    result["sets"]["wltc"] = _run_set(wltc_logs(veh, 7130.0, 530.0, 10, seed=args.seed + 7, cycle_start_s=0.0), veh)
    result["wall_s"] = round(time.perf_counter() - t0, 1)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=1) + "\n")
    for name, r in result["sets"].items():
        print(name, {k: {kk: round(vv, 2) for kk, vv in r[k].items()}
                     for k in FITS})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
