"""Would the supervised RLS gain from a steady-state tyre-slip term? A what-if, not a sensor option.

The speed signal reads the driven wheels, v_w = v (1 + s), with the slip
s = F_x / (C_x share m g) of the simulator's quasi-static tyre
(:mod:`hdvmass.physics.simulate`; C_x the tyres' slip stiffness, share the
driven axle's load share). Its derivative adds a s + v ds/dt to the
acceleration in eq. 4.1's y, so the RLS reads the mass low (about -1 % on
press-and-release driving, -2 % on the WLTC; README "Virtual load sensor").
``benchmarks/pooled_bias_sources.py`` corrects both terms and finds the
v ds/dt part an errors-in-variables regressor (+13 % where there is no slip).
This script keeps the steady part only, which is linear in 1/m and bounded
by s itself:

    y_w = (phi + a F_traction / (C_x share g)) / m,

added to phi of the sensor's supervised RLS (offset correction on, the CLI
default) while the supervisor keeps reading the uncorrected RLS it was
trained on. It runs ``offset_prior.py``'s log sets (40 press-and-release
runs, 10 with an exact torque, 10 WLTC loads) for several seeds with and
without the term, and for two seeds on logs simulated without tyre slip,
where the term has nothing to correct. Each cell: the share of final
estimates within 3 %, the torque-gain floor, and the signed mean / std of
the error with the run's gain removed.

    python benchmarks/slip_steady_term.py [--json benchmarks/results/slip_steady_term.json]

About 3 minutes on one core. The supervisor is ``models/``'s, so run it
after ``dvc repro``.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
import time
from dataclasses import replace
from pathlib import Path
from contextlib import nullcontext
from unittest import mock

import numpy as np
import torch
from tqdm.auto import tqdm

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import offset_prior  # noqa: E402  (benchmarks/, beside this script: its log sets and cells)
from machine import cpu_model  # noqa: E402

from hdvmass.io.estimate import load_vehicle  # noqa: E402
from hdvmass.learning.checkpoint import load_checkpoint  # noqa: E402
from hdvmass.physics.effects import Effects  # noqa: E402
from hdvmass.physics.vehicle import G_MPS2, VehicleParams  # noqa: E402
from hdvmass.sensor import batch  # noqa: E402
from hdvmass.sensor.batch import SUPERVISED_RLS, THESIS_RLS, SupervisorSettings, rls_required  # noqa: E402
from hdvmass.sensor.log_check import check_log  # noqa: E402

SEEDS = (777, 20251215, 11, 12, 13)
NO_SLIP_SEEDS = (777, 11)


def steady_slip_phi(reg, vehicle: VehicleParams) -> np.ndarray:
    """phi + a F_traction / (C_x share g): eq. 4.1's regressor with the steady part of the wheels' slip."""
    ty = vehicle.tyres
    term = reg.accel_mps2 * reg.f_traction_n / (ty.slip_stiffness * ty.driven_axle_load_share * G_MPS2)
    return np.where(reg.valid, reg.phi_n + term, 0.0)


def with_steady_slip(original):
    """``rls_core`` that adds the term for the offset-corrected RLS only (the estimate), not for the
    uncorrected one the supervisor reads."""

    def core(log, vehicle, config=batch.RlsSensorConfig(), selection=None):
        if config.offset == "none":
            return original(log, vehicle, config, selection)
        sel = batch.rls_selection(log, vehicle, config) if selection is None else selection
        reg = replace(sel.reg, phi_n=steady_slip_phi(sel.reg, vehicle))
        return original(log, vehicle, config, replace(sel, reg=reg))

    return core


def logs_without_slip(veh: VehicleParams, seed: int) -> dict[str, list]:
    """offset_prior's log sets with the tyre slip switched off in the simulator."""
    def off(effects: Effects | None) -> Effects:
        return (effects or Effects()).model_copy(update={"tyre_slip": False})

    rp, wl = offset_prior.random_pedal_logs, offset_prior.wltc_logs
    def rp_off(*a, effects=None, **k):
        return rp(*a, effects=off(effects), **k)

    def wl_off(*a, effects=None, **k):
        return wl(*a, effects=off(effects), **k)

    with mock.patch.object(offset_prior, "random_pedal_logs", rp_off), \
            mock.patch.object(offset_prior, "wltc_logs", wl_off):
        return offset_prior.log_sets(veh, seed)


def run_sets(sets: dict[str, list], veh: VehicleParams, exact_veh: VehicleParams, sup, settings) -> dict:
    needed = list(dict.fromkeys(rls_required(THESIS_RLS) + [f for f in sup.feature_names if f != "mass_hat_kg"]))
    out: dict = {}
    for term in (False, True):
        ctx = mock.patch.object(batch, "rls_core", with_steady_slip(batch.rls_core)) if term else nullcontext()
        cells = {}
        with ctx:
            for name, logs in sets.items():
                v = exact_veh if name == "random_pedal_exact_torque" else veh
                rows = []
                for df, sc in logs:
                    log = check_log(df.drop(columns=[c for c in df.columns if c.startswith("true_")]), v, needed)
                    tr = batch.supervised_trace(log, v, sup, settings, SUPERVISED_RLS)
                    rows.append((float(sc["mass_kg"]), float(sc["torque_gain_error"]), float(tr.mass_kg[-1]),
                                 float(tr.mass_std_kg[-1]), bool(tr.reliable[-1])))
                cells[name] = offset_prior.cell(rows)
        out["steady_slip_term" if term else "sensor_default"] = cells
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--supervisor", type=Path, default=ROOT / "models" / "supervisor" / "supervisor_multi_mass.pt")
    ap.add_argument("--json", type=Path, default=ROOT / "benchmarks" / "results" / "slip_steady_term.json")
    args = ap.parse_args(argv)
    torch.set_num_threads(1)
    t0 = time.perf_counter()
    veh = load_vehicle("truck")
    exact_veh = offset_prior.exact_torque_vehicle()
    sup = load_checkpoint(args.supervisor, expected_kind="supervisor", expected_vehicle=veh.name)
    settings = SupervisorSettings.from_checkpoint(sup)
    name = str(args.supervisor.relative_to(ROOT)) if args.supervisor.is_relative_to(ROOT) else str(args.supervisor)
    # the supervisor's weights differ between CPUs (README "Reproducibility"): say which ones ran
    result: dict = {"supervisor": name, "supervisor_md5": hashlib.md5(args.supervisor.read_bytes()).hexdigest(),
                    "cpu": cpu_model(), "runs": {}}
    jobs = [(s, True) for s in SEEDS] + [(s, False) for s in NO_SLIP_SEEDS]
    for seed, slip in tqdm(jobs, desc="log sets"):
        sets = offset_prior.log_sets(veh, seed) if slip else logs_without_slip(veh, seed)
        result["runs"][f"seed {seed}, tyre slip {'on' if slip else 'off'}"] = run_sets(sets, veh, exact_veh, sup,
                                                                                       settings)
    result["wall_s"] = round(time.perf_counter() - t0, 1)
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(result, indent=1) + "\n")
    for label, r in result["runs"].items():
        print(label)
        for name in ("random_pedal", "wltc", "random_pedal_exact_torque"):
            a, b = r["sensor_default"][name], r["steady_slip_term"][name]
            print(f"  {name:26s} within 3 %: {a['share_within_3_pct']:.3f} -> {b['share_within_3_pct']:.3f} "
                  f"(floor {a['gain_floor_share']:.3f}); gain removed {a['gain_removed_mean_signed_pct']:+.2f} "
                  f"+- {a['gain_removed_std_pct']:.2f} -> {b['gain_removed_mean_signed_pct']:+.2f} "
                  f"+- {b['gain_removed_std_pct']:.2f} %")
    print(f"wrote {args.json} in {result['wall_s']} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
