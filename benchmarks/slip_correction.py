"""What the driven wheels' slip costs the supervised RLS, and what taking it off the speed gains.

The speed signal reads the driven wheels, v_w = v (1 + s), with the slip
s = F_x / (C_x share m g) of the simulator's quasi-static tyre (C_x the
tyres' slip stiffness, share the driven axle's load share). Its derivative
adds a s + v ds/dt to the acceleration in eq. 4.1's y, and the RLS reads the
mass low. Three ways to fit, on ``offset_prior.py``'s log sets (40
press-and-release runs, 10 with an exact torque, 10 WLTC loads):

* ``sensor_default``: the supervised RLS as ``hdvmass estimate`` runs it
  (offset correction on);
* ``steady_slip_term``: a what-if, not a sensor option: only the a s part,
  which is linear in 1/m, added to phi: y_w = (phi + a F_traction /
  (C_x share g)) / m;
* ``slip_correction``: ``RlsSensorConfig.slip_correction``
  (``--slip-correction``): s modelled from the traction force and the
  uncorrected RLS's running mass, taken off the speed before it is
  differentiated (:mod:`hdvmass.sensor.slip`), both terms.

The supervisor keeps reading the uncorrected RLS it was trained on in all
three. Log sets: five seeds as simulated; two seeds with the tyre slip off
in the simulator (the correction then has nothing to correct); one seed
simulated with the slip stiffness at 0.7 and 1.5 times the vehicle file's,
which the sensor keeps using. Each cell: the share of final estimates
within 3 %, the torque-gain floor, and the signed mean / std of the error
with the run's gain removed.

    python benchmarks/slip_correction.py [--json benchmarks/results/slip_correction.json]

About 5 minutes on one core. The supervisor is ``models/``'s, so run it
after ``dvc repro``.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
import time
from contextlib import nullcontext
from dataclasses import replace
from pathlib import Path
from unittest import mock

import numpy as np
import torch
import yaml
from tqdm.auto import tqdm

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import offset_prior  # noqa: E402  (benchmarks/, beside this script: its log sets and cells)
from machine import cpu_model  # noqa: E402

from hdvmass.io.estimate import load_vehicle  # noqa: E402
from hdvmass.learning.checkpoint import load_checkpoint  # noqa: E402
from hdvmass.physics.vehicle import G_MPS2, VehicleParams  # noqa: E402
from hdvmass.sensor import batch  # noqa: E402
from hdvmass.sensor.batch import SUPERVISED_RLS, SupervisorSettings  # noqa: E402

SEEDS = (777, 20251215, 11, 12, 13)
NO_SLIP_SEEDS = (777, 11)
STIFFNESS_FACTORS = (0.7, 1.5)  # the simulated tyres' slip stiffness over the vehicle file's, on seed 777
FITS = ("sensor_default", "steady_slip_term", "slip_correction")


def steady_slip_phi(reg, vehicle: VehicleParams) -> np.ndarray:
    """phi + a F_traction / (C_x share g): eq. 4.1's regressor with the steady part of the wheels' slip."""
    ty = vehicle.tyres
    term = reg.accel_mps2 * reg.f_traction_n / (ty.slip_stiffness * ty.driven_axle_load_share * G_MPS2)
    return np.where(reg.valid, reg.phi_n + term, 0.0)


def with_steady_slip(original):
    """``rls_core`` that adds the term for the offset-corrected RLS only (the estimate), not for the
    uncorrected one the supervisor reads."""

    def core(log, vehicle, config=batch.RlsSensorConfig(), selection=None, slip_mass_kg=None):
        if config.offset == "none":
            return original(log, vehicle, config, selection, slip_mass_kg)
        sel = batch.rls_selection(log, vehicle, config) if selection is None else selection
        reg = replace(sel.reg, phi_n=steady_slip_phi(sel.reg, vehicle))
        return original(log, vehicle, config, replace(sel, reg=reg), slip_mass_kg)

    return core


def with_stiffness(factor: float) -> VehicleParams:
    """The truck with its tyres' slip stiffness scaled by ``factor`` (the simulated truck, not the sensor's)."""
    raw = yaml.safe_load((ROOT / "conf" / "vehicle" / "truck.yaml").read_text())
    raw["tyres"]["slip_stiffness"] *= factor
    return VehicleParams.from_dict(raw)


def run_sets(sets: dict[str, list], veh: VehicleParams, exact_veh: VehicleParams, sup, settings) -> dict:
    out: dict = {}
    for fit in FITS:
        steady = fit == "steady_slip_term"
        ctx = mock.patch.object(batch, "rls_core", with_steady_slip(batch.rls_core)) if steady else nullcontext()
        with ctx:
            out[fit] = offset_prior.set_cells(sets, veh, exact_veh, sup, settings,
                                              replace(SUPERVISED_RLS, slip_correction=fit == "slip_correction"))
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--supervisor", type=Path, default=ROOT / "models" / "supervisor" / "supervisor_multi_mass.pt")
    ap.add_argument("--json", type=Path, default=ROOT / "benchmarks" / "results" / "slip_correction.json")
    args = ap.parse_args(argv)
    torch.set_num_threads(1)
    t0 = time.perf_counter()
    veh = load_vehicle("truck")
    exact_veh = offset_prior.exact_torque_vehicle()
    sup = load_checkpoint(args.supervisor, expected_kind="supervisor", expected_vehicle=veh.name)
    settings = SupervisorSettings.from_checkpoint(sup)
    name = str(args.supervisor.relative_to(ROOT)) if args.supervisor.is_relative_to(ROOT) else str(args.supervisor)
    # the supervisor's weights differ between CPUs (README "Same seed, same weights"): say which ones ran
    result: dict = {"supervisor": name, "supervisor_md5": hashlib.md5(args.supervisor.read_bytes()).hexdigest(),
                    "cpu": cpu_model(), "runs": {}}
    jobs = ([(f"seed {s}", veh, s, None) for s in SEEDS]
            + [(f"seed {s}, tyre slip off", veh, s, {"tyre_slip": False}) for s in NO_SLIP_SEEDS]
            + [(f"seed {SEEDS[0]}, slip stiffness x {k:g}", with_stiffness(k), SEEDS[0], None)
               for k in STIFFNESS_FACTORS])
    for label, sim_veh, seed, update in tqdm(jobs, desc="log sets"):
        sets = offset_prior.log_sets(sim_veh, seed, update)
        result["runs"][label] = run_sets(sets, veh, exact_veh, sup, settings)
    result["wall_s"] = round(time.perf_counter() - t0, 1)
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(result, indent=1) + "\n")
    for label, r in result["runs"].items():
        print(label)
        for set_name in ("random_pedal", "wltc", "random_pedal_exact_torque"):
            cells = [r[f][set_name] for f in FITS]
            shares = " / ".join(f"{c['share_within_3_pct']:.3f}" for c in cells)
            bias = " / ".join(f"{c['gain_removed_mean_signed_pct']:+.2f}" for c in cells)
            print(f"  {set_name:26s} within 3 % {shares} (floor {cells[0]['gain_floor_share']:.3f}); "
                  f"gain removed {bias} %")
    print(f"({' / '.join(FITS)}); wrote {args.json} in {result['wall_s']} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
