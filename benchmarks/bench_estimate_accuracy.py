"""Accuracy and calibration of the virtual load sensor on simulated logs it never saw.

Generates new logs with the project's simulator (masses off every training
grid, cycles the networks were not trained on), runs the CLI
(``hdvmass estimate``, in process) on each, and reports per method:

* the final estimate's error |m_hat - m| / m: how many runs, share within
  the target (3 % supervised RLS and RLS, 5 % LSTM), mean / median / p90 / max;
* the same after removing the run's torque gain error g (m_hat ~ m (1 + g),
  the floor no torque-based estimator can beat; DESIGN section 5);
* coverage: share of runs whose true mass lies in final estimate +- 2 std,
  and share of reliable samples (second half of each log) inside +- 2 std.

Log sets:
* ``random_pedal``: top-gear press-and-release driving (thesis 4.3 cycle),
  60-90 km/h, other hold times than in training, 900 s, new masses;
* ``random_pedal_exact_torque``: the same with an exact ECU torque (no gain
  error, offset or delay): the estimator's own accuracy, without the floor;
  estimated with the truck's file saying so (torque latency 0 s), as a user
  describes the signals of their own vehicle;
* ``wltc``: WLTC class 2 cut at the top speed (thesis 5.2), whole cycle, new masses;
* ``ramps``: top-gear pedal steps and ramps, 20 s (the thesis 5.2 manoeuvre)
  with initial speeds, pedals, ramp times and masses off the training grid,
  inside the estimator's training mass range (a grid: 3 speeds x pedal
  steps from 0 and from 100 % x 3 end pedals x 2 ramp times x 4 masses);
* ``random_ramps``: the same manoeuvre with every value drawn over the
  training catalogue's ranges (``params.yaml`` ``datasets.estimator``) and
  the mass over the network's range - the distribution the window std is
  calibrated on (``train_estimator.calibration``), with other seeds.

RLS methods run on random_pedal and wltc (``rls-vahidi``: the RLS with
``--rls-variant vahidi``; ``rls-pooled``: ``--update pooled``, one fit with a
constant term over every selected sample of the log; ``supervised-rls`` with the average over reliable
time its checkpoint carries, ``supervised-rls-latest`` with ``--average-s 0``,
the latest reliable RLS estimate of thesis figure 4.1, both with the CLI's
default offset correction; ``supervised-rls-thesis`` and
``supervised-rls-thesis-latest`` the same with ``--offset none``, eq. 4.1 as
the thesis fits it; ``rls-pooled-slip`` and ``supervised-rls-slip`` with
``--slip-correction``), the LSTM on ramps,
random_ramps and wltc.

    python benchmarks/bench_estimate_accuracy.py --models models
    python benchmarks/bench_estimate_accuracy.py --supervisor models/supervisor/supervisor.pt \
        --estimator models/estimators/estimator_N4.pt

writes ``reports/virtual_sensor.json``.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd
import torch
import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from hdvmass.cli import main as cli_main  # noqa: E402
from hdvmass.physics.effects import Effects  # noqa: E402
from hdvmass.physics.vehicle import VehicleParams  # noqa: E402
from hdvmass.sensor.simlogs import ramp_logs, random_pedal_logs, random_ramp_logs, wltc_logs  # noqa: E402

TARGET_PCT = {"rls": 3.0, "rls-vahidi": 3.0, "rls-pooled": 3.0, "rls-pooled-slip": 3.0, "supervised-rls": 3.0,
              "supervised-rls-latest": 3.0, "supervised-rls-thesis": 3.0, "supervised-rls-thesis-latest": 3.0,
              "supervised-rls-slip": 3.0, "lstm": 5.0}
# a report key: the CLI's --method, and --rls-variant / --update / --average-s where they are not the default
# (supervised-rls: the average over reliable time the supervisor checkpoint carries; -latest: figure 4.1's
# update, the latest reliable RLS estimate; -thesis: eq. 4.1 without the offset correction, as the thesis fits it;
# -slip: with the driven wheels' modelled slip taken off the speed, --slip-correction)
CLI_METHOD = {"rls-vahidi": ["--method", "rls", "--rls-variant", "vahidi"],
              "rls-pooled": ["--method", "rls", "--update", "pooled"],
              "rls-pooled-slip": ["--method", "rls", "--update", "pooled", "--slip-correction"],
              "supervised-rls-slip": ["--method", "supervised-rls", "--slip-correction"],
              "supervised-rls-latest": ["--method", "supervised-rls", "--average-s", "0"],
              "supervised-rls-thesis": ["--method", "supervised-rls", "--offset", "none"],
              "supervised-rls-thesis-latest": ["--method", "supervised-rls", "--offset", "none", "--average-s", "0"]}


def repo_relative(path: Path | None) -> str | None:
    """The model's path as the report stores it: relative to the repository when inside it."""
    if path is None:
        return None
    try:
        return str(path.resolve().relative_to(ROOT))
    except ValueError:
        return str(path)


def _find(models: Path | None, explicit: Path | None, pattern: str) -> Path | None:
    if explicit is not None:
        return explicit
    if models is None:
        return None
    found = sorted(models.rglob(pattern))
    return found[0] if found else None


def _stats(err_pct: np.ndarray, target: float) -> dict:
    a = np.abs(err_pct)
    return {"n_runs": int(a.size), f"share_within_{target:g}_pct": float(np.mean(a <= target)),
            "mean_abs_pct": float(a.mean()), "median_abs_pct": float(np.median(a)),
            "p90_abs_pct": float(np.percentile(a, 90)), "max_abs_pct": float(a.max()),
            "mean_signed_pct": float(np.mean(err_pct)), "std_signed_pct": float(np.std(err_pct))}


def run_method(method: str, logs: list[tuple[pd.DataFrame, dict]], tmp: Path, model: Path | None,
               only_reliable: bool = False, vehicle: str = "truck") -> dict:
    rows = []
    per_sample_in, per_sample_n = 0, 0
    for i, (df, sc) in enumerate(logs):
        log = tmp / f"log_{i}.parquet"
        df.drop(columns=[c for c in df.columns if c.startswith("true_")]).to_parquet(log, index=False)
        out = tmp / f"est_{method}_{i}.parquet"
        argv = ["estimate", str(log), "--vehicle", vehicle, *CLI_METHOD.get(method, ["--method", method]),
                "--out", str(out)]
        if model is not None:
            argv += ["--model", str(model)]
        with contextlib.redirect_stdout(io.StringIO()):
            code = cli_main(argv)
        if code != 0:
            raise RuntimeError(f"{method} on log {i}: exit {code}")
        est = pd.read_parquet(out)
        m = float(sc["mass_kg"])
        last = est.iloc[-1]
        g = float(sc["torque_gain_error"])
        rows.append({"mass_kg": m, "final_mass_kg": float(last["mass_kg"]), "final_std_kg": float(last["mass_std_kg"]),
                     "final_reliable": bool(last["reliable"]), "gain_error": g,
                     "reliable_share": float(est["reliable"].mean())})
        half = est.iloc[len(est) // 2:]
        rel = half[half["reliable"]]
        per_sample_in += int((np.abs(rel["mass_kg"] - m) <= 2 * rel["mass_std_kg"]).sum())
        per_sample_n += len(rel)
    t = pd.DataFrame(rows)
    if only_reliable:
        t = t[t["final_reliable"]]
    if t.empty:
        return {"n_runs": 0, "note": "no run ended with a reliable estimate"}
    err = 100 * (t["final_mass_kg"] - t["mass_kg"]) / t["mass_kg"]
    # m_hat ~ m (1 + g): what is left after the torque gain error every torque-based estimator inherits
    err_floor = 100 * (t["final_mass_kg"] / (t["mass_kg"] * (1 + t["gain_error"])) - 1)
    inside = np.abs(t["final_mass_kg"] - t["mass_kg"]) <= 2 * t["final_std_kg"]
    target = TARGET_PCT[method]
    return {
        "final_error": _stats(err.to_numpy(), target),
        "final_error_gain_removed": _stats(err_floor.to_numpy(), target),
        "gain_error_abs_mean_pct": float(100 * t["gain_error"].abs().mean()),
        "coverage_2std_final": float(inside.mean()),
        "coverage_2std_reliable_samples_second_half": (per_sample_in / per_sample_n) if per_sample_n else None,
        "mean_final_rel_std_pct": float(100 * (t["final_std_kg"] / t["final_mass_kg"]).mean()),
        "share_runs_final_reliable": float(t["final_reliable"].mean()),
        "mean_reliable_share": float(t["reliable_share"].mean()),
        "runs_excluded_not_reliable": int(len(rows) - len(t)),
        "runs": t.round(4).to_dict(orient="records"),
    }


def estimator_mass_range_kg(estimator: Path) -> tuple[float, float]:
    """The mass range [kg] an estimator checkpoint was trained on (its label normalisation)."""
    ck = torch.load(estimator, map_location="cpu", weights_only=True)
    return float(ck["label_normaliser"]["x_min"][0]), float(ck["label_normaliser"]["x_max"][0])


def grid_ramp_logs(veh: VehicleParams, lo_kg: float, hi_kg: float, seed: int,
                   effects: Effects | None = None) -> tuple[list, dict]:
    """The ``ramps`` log set (module docstring) for a network trained on [lo_kg, hi_kg], and its description."""
    masses = [lo_kg + (hi_kg - lo_kg) * f for f in (0.07, 0.31, 0.55, 0.79)]
    logs = ramp_logs(veh, masses, (65.0, 75.0, 85.0), (0.0, 100.0), (35.0, 65.0, 85.0), (1.5, 3.0), 20.0,
                     seed=seed + 3, effects=effects)
    return logs, {"n": len(logs), "duration_s": 20.0, "masses_kg": masses}


def drawn_ramp_logs(veh: VehicleParams, lo_kg: float, hi_kg: float, n: int, seed: int,
                    effects: Effects | None = None) -> tuple[list, dict]:
    """The ``random_ramps`` log set: every value drawn over the training catalogue's ranges (``params.yaml``)."""
    cat = yaml.safe_load((ROOT / "params.yaml").read_text())["datasets"]["estimator"]
    pedals = [*cat["initial_pedals_pct"], *cat["final_pedals_pct"]]
    ranges = {"initial_speed_kph": (min(cat["initial_speeds_kph"]), max(cat["initial_speeds_kph"])),
              "pedal_pct": (min(pedals), max(pedals)),
              "ramp_time_s": (min(cat["ramp_times_s"]), max(cat["ramp_times_s"]))}
    logs = random_ramp_logs(veh, (lo_kg, hi_kg), n, seed + 11, duration_s=20.0, effects=effects,
                            **{k: tuple(map(float, v)) for k, v in ranges.items()})
    return logs, {"n": len(logs), "duration_s": 20.0, "mass_range_kg": [lo_kg, hi_kg],
                  **{k: list(v) for k, v in ranges.items()}}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--models", type=Path, default=ROOT / "models",
                    help="folder searched for supervisor*.pt and estimator_N4.pt (dvc repro's models/)")
    ap.add_argument("--supervisor", type=Path, default=None)
    ap.add_argument("--estimator", type=Path, default=None)
    ap.add_argument("--no-estimator", action="store_true", help="leave out the LSTM rows (the RLS methods only)")
    ap.add_argument("--out", type=Path, default=ROOT / "reports" / "virtual_sensor.json")
    ap.add_argument("--n-pedal", type=int, default=40, help="random-pedal runs")
    ap.add_argument("--n-wltc", type=int, default=10, help="WLTC runs")
    ap.add_argument("--n-exact", type=int, default=20, help="random-pedal runs with an exact ECU torque")
    ap.add_argument("--n-random-ramps", type=int, default=400, help="20 s ramps with drawn values (LSTM)")
    ap.add_argument("--note", default="", help="where the models came from (stored in the report)")
    ap.add_argument("--duration-s", type=float, default=900.0)
    ap.add_argument("--seed", type=int, default=20251215)
    ap.add_argument("--engine-torque-spread", action="store_true",
                    help="simulate the logs with the gain error in the engine, not the ECU's report "
                         "(Effects.engine_torque_spread); the exact-torque logs have none either way")
    args = ap.parse_args(argv)
    effects = Effects(engine_torque_spread=args.engine_torque_spread)
    torch.set_num_threads(1)
    t0 = time.perf_counter()
    veh = VehicleParams.from_dict(yaml.safe_load((ROOT / "conf" / "vehicle" / "truck.yaml").read_text()))
    # the multi_mass variant first: the thesis's supervisor (supervisor.pt, 12 t only) never flags most
    # of the unseen masses, and its name sorts first
    supervisor = (_find(args.models, args.supervisor, "supervisor_multi_mass.pt")
                  or _find(args.models, None, "supervisor*.pt"))
    estimator = None if args.no_estimator else _find(args.models, args.estimator, "estimator_N4.pt")
    rng = np.random.default_rng(args.seed)
    # masses off every training grid (supervisor 12 t or 7-13 t in 500 kg steps, estimator 6.8 + k 0.5 t)
    m_pedal = np.round(rng.uniform(7050.0, 12450.0, args.n_pedal), 0)
    pedal_logs = []
    for i, m in enumerate(m_pedal):
        pedal_logs += random_pedal_logs(veh, [float(m)], args.duration_s, seed=args.seed + 10 * i,
                                        speed_band_kph=(62.0, 92.0), hold_s=(1.5, 11.0), effects=effects)
    # the same driving with an exact ECU torque (no gain error, offset or delay): the estimator's own accuracy
    exact = Effects(ecu_torque_error=False)
    m_exact = np.round(rng.uniform(7050.0, 12450.0, args.n_exact), 0)
    exact_logs = []
    for i, m in enumerate(m_exact):
        exact_logs += random_pedal_logs(veh, [float(m)], args.duration_s, seed=args.seed + 10 * i + 5,
                                        speed_band_kph=(62.0, 92.0), hold_s=(1.5, 11.0), effects=exact)
    w_step = 530.0
    wltc = wltc_logs(veh, 7130.0, w_step, args.n_wltc, seed=args.seed + 7, cycle_start_s=0.0, effects=effects)
    result: dict = {"vehicle": veh.name, "seed": args.seed, "torque_gain_error_std": veh.sensors.torque_gain_error_std,
                    "engine_torque_spread": args.engine_torque_spread,
                    "models": {"supervisor": repo_relative(supervisor), "estimator": repo_relative(estimator),
                               "note": args.note},
                    "log_sets": {"random_pedal": {"n": len(pedal_logs), "duration_s": args.duration_s,
                                                  "masses_kg": m_pedal.tolist()},
                                 "random_pedal_exact_torque": {"n": len(exact_logs), "duration_s": args.duration_s,
                                                               "vehicle_torque_latency_s": 0.0,
                                                               "masses_kg": m_exact.tolist(),
                                                               "effects": "ecu_torque_error off"},
                                 "wltc": {"n": len(wltc), "masses_kg": [7130.0 + w_step * i for i in range(len(wltc))]}},
                    "methods": {}}
    with tempfile.TemporaryDirectory(prefix="hdvmass-vls-") as tmp:
        tmp_path = Path(tmp)
        # the exact-torque logs' torque has no latency: their vehicle file says so
        raw = yaml.safe_load((ROOT / "conf" / "vehicle" / "truck.yaml").read_text())
        raw["sensors"]["engine_torque_nm"]["delay_s"] = 0.0
        raw["sources"]["sensors"]["engine_torque_nm"] += "; latency 0 s: the exact-torque benchmark logs"
        exact_vehicle = tmp_path / "truck_exact_torque.yaml"
        exact_vehicle.write_text(yaml.safe_dump(raw, sort_keys=False))
        res = result["methods"]
        res["rls"] = {"random_pedal": run_method("rls", pedal_logs, tmp_path, None),
                      "random_pedal_exact_torque": run_method("rls", exact_logs, tmp_path, None,
                                                              vehicle=str(exact_vehicle)),
                      "wltc": run_method("rls", wltc, tmp_path, None)}
        res["rls-vahidi"] = {"random_pedal": run_method("rls-vahidi", pedal_logs, tmp_path, None),
                             "wltc": run_method("rls-vahidi", wltc, tmp_path, None)}
        for name in ("rls-pooled", "rls-pooled-slip"):
            res[name] = {"random_pedal": run_method(name, pedal_logs, tmp_path, None),
                         "random_pedal_exact_torque": run_method(name, exact_logs, tmp_path, None,
                                                                 vehicle=str(exact_vehicle)),
                         "wltc": run_method(name, wltc, tmp_path, None)}
        if supervisor is not None:
            res["supervised-rls"] = {
                "random_pedal": run_method("supervised-rls", pedal_logs, tmp_path, supervisor),
                "random_pedal_exact_torque": run_method("supervised-rls", exact_logs, tmp_path, supervisor,
                                                        vehicle=str(exact_vehicle)),
                "wltc": run_method("supervised-rls", wltc, tmp_path, supervisor)}
            for name in ("supervised-rls-latest", "supervised-rls-thesis", "supervised-rls-thesis-latest",
                         "supervised-rls-slip"):
                res[name] = {
                    "random_pedal": run_method(name, pedal_logs, tmp_path, supervisor),
                    "random_pedal_exact_torque": run_method(name, exact_logs, tmp_path, supervisor,
                                                            vehicle=str(exact_vehicle)),
                    "wltc": run_method(name, wltc, tmp_path, supervisor)}
        if estimator is not None:
            lo, hi = estimator_mass_range_kg(estimator)
            ramps, result["log_sets"]["ramps"] = grid_ramp_logs(veh, lo, hi, args.seed, effects)
            drawn, result["log_sets"]["random_ramps"] = drawn_ramp_logs(veh, lo, hi, args.n_random_ramps, args.seed,
                                                                        effects)
            wltc_in = [lw for lw in wltc if lo <= lw[1]["mass_kg"] <= hi]
            res["lstm"] = {"ramps_reliable": run_method("lstm", ramps, tmp_path, estimator, only_reliable=True),
                           "random_ramps_reliable": run_method("lstm", drawn, tmp_path, estimator,
                                                               only_reliable=True),
                           "wltc_in_range": run_method("lstm", wltc_in, tmp_path, estimator)}
    result["wall_s"] = round(time.perf_counter() - t0, 1)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=1) + "\n")
    for method, sets in result["methods"].items():
        for name, r in sets.items():
            if "final_error" not in r:
                print(f"{method:28s} {name:15s} {r.get('note')}")
                continue
            fe, fg = r["final_error"], r["final_error_gain_removed"]
            tgt = TARGET_PCT[method]
            print(f"{method:28s} {name:15s} runs {fe['n_runs']:3d}  within {tgt:g} %: {fe[f'share_within_{tgt:g}_pct']:.2f}"
                  f"  |err| mean {fe['mean_abs_pct']:.2f} median {fe['median_abs_pct']:.2f} p90 {fe['p90_abs_pct']:.2f}"
                  f" max {fe['max_abs_pct']:.2f} %  (gain removed: within {fg[f'share_within_{tgt:g}_pct']:.2f},"
                  f" mean {fg['mean_abs_pct']:.2f} max"
                  f" {fg['max_abs_pct']:.2f} %)  coverage +-2 std: final {r['coverage_2std_final']:.2f}"
                  f", samples {r['coverage_2std_reliable_samples_second_half'] or float('nan'):.2f}")
    print(f"wrote {args.out} in {result['wall_s']} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
