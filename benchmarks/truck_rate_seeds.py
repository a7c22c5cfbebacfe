"""N4 at two input rates over extra seeds: how much of a rate's effect is the seed's.

For each rate and seed this composes ``params.yaml`` with
``train_estimator.seed=S``, trains N4 alone with ``stages/train_estimator.py``
(the std calibration included), tests it with ``hdvmass estimator-test``
(WLTC windows T1-T6) and runs ``benchmarks/lstm_grid_misses.py`` on it
(window-level ±2 std coverage on the virtual-sensor benchmark's grid and
drawn ramps). Each rate runs with the schedule it was the default with: 5 Hz
at most 130 epochs (the default), 10 Hz at most 150. A rate other than the
configured one is preprocessed into the work folder first. Two trainings run
side by side, one torch thread each, as in the stage.

    python benchmarks/truck_rate_seeds.py [--rates 5 10] [--seeds 1 2] [--work build/truck_rate_seeds]
        [--json benchmarks/results/truck_rate_seeds.json] [--set KEY=VALUE ...] [--data data]

``--set`` adds Hydra overrides to every job (a schedule to compare over
seeds, say ``train_estimator.truck.lr_drop_factor=0.5``); give each set of
overrides its own ``--work`` folder, since finished jobs are not rerun.
``--data`` takes the datasets from another folder holding ``raw/`` and
``prepared/`` (``benchmarks/engine_torque_spread.py`` makes one); the
``--set`` overrides should then be the ones that folder was generated with,
so that the std calibration and the grid logs simulate the same effects.

About 10 minutes for the defaults on 2 cores. A job whose outputs are
already in the work folder is not run again (delete the folder to redo it), so
``wall_s_this_call`` covers only what this call ran.
The models of ``dvc repro`` are the configured seed (``seed`` in params.yaml)
and are not retrained here.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from hdvmass.config import compose_params, load_params  # noqa: E402
from hdvmass.io.params_file import write_params  # noqa: E402

MAX_EPOCHS = {5: 130, 10: 150}  # each rate's schedule as it was the default
ALLOCATOR = "glibc.malloc.mmap_threshold=4294967296:glibc.malloc.trim_threshold=17179869184"


def _run(cmd: list[str], log: Path, cwd: Path = ROOT) -> None:
    env = {**os.environ, "GLIBC_TUNABLES": ALLOCATOR}
    with log.open("w") as f:
        proc = subprocess.run(cmd, cwd=cwd, stdout=f, stderr=subprocess.STDOUT, env=env)
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed (rc {proc.returncode}); see {log}")


_HYDRA = threading.Lock()  # Hydra's compose API holds global state: one composition at a time


def _compose(overrides: list[str]) -> dict:
    with _HYDRA:
        return compose_params(overrides)


def _without_nulls(d):
    """A key set to null reads as the key left out (the configs' defaults): compare compositions that way."""
    if isinstance(d, dict):
        return {k: _without_nulls(v) for k, v in d.items() if v is not None}
    return d


def prepared_dir(rate: int, configured_rate: float, work: Path, data: Path) -> Path:
    """data/prepared for the configured rate, else a preprocessed copy in the work folder."""
    if float(rate) == float(configured_rate):
        return data / "prepared"
    out = work / f"prepared_{rate}hz"
    if not (out / "truck_test.parquet").exists():
        params = work / f"preprocess_{rate}hz.yaml"
        work.mkdir(parents=True, exist_ok=True)
        write_params(params, _compose([f"preprocess.truck.rate_hz={rate}"]))
        print(f"preprocess at {rate} Hz -> {out}", file=sys.stderr, flush=True)
        _run([sys.executable, "stages/preprocess.py", "--params", str(params), "--raw", str(data / "raw"),
              "--out", str(out)], work / f"preprocess_{rate}hz.out")
    return out


def t1_t4_windows(ckpt, prepared: Path) -> dict:
    """A truck network's test windows (``prepared/truck_test.parquet``, as ``evaluate`` reads them): true and
    estimated mass, the run's torque gain error, the segment, the windows' ``extra`` columns, and ``sel``:
    the T1-T4 windows over the loads in the network's range."""
    from hdvmass.evaluation.torque_floor import run_gains
    from hdvmass.io.evaluate import predict_windows
    from hdvmass.io.parquet import read_metadata
    from hdvmass.learning.estimator_eval import in_range

    test = prepared / "truck_test.parquet"
    m, m_hat, _, extra = predict_windows(ckpt, test, ("segment", "scenario_id", "t_s"))
    meta = read_metadata(test)
    seg = extra["segment"].astype(int)
    lo, hi = float(ckpt.label_normaliser.x_min[0]), float(ckpt.label_normaliser.x_max[0])
    return {"m": m, "m_hat": m_hat, "gain": run_gains(extra["scenario_id"], meta["scenarios"], str(test)),
            "segment": seg, "extra": extra, "sequence_s": float(meta["sequence_s"]),
            "sel": in_range(m, lo, hi) & (seg <= 4)}


def torque_floor_t1_t4(model: Path, prepared: Path, raw: Path) -> dict:
    """N4's T1-T4 windows against the torque-implied mass m (1 + g k) (as ``evaluate`` reports them), and the
    worst window: which one, its error, the run's torque gain error g and the window's sensitivity k."""
    import numpy as np

    from hdvmass.evaluation.torque_floor import floor_summary
    from hdvmass.io.evaluate import predict_windows, window_sensitivity
    from hdvmass.io.train_estimator import _load_estimator

    ckpt = _load_estimator(model)
    w = t1_t4_windows(ckpt, prepared)
    k = window_sensitivity(raw / "truck_test.parquet", w["extra"]["scenario_id"], w["extra"]["t_s"],
                           w["sequence_s"], w["m"])
    sel = w["sel"]
    m, m_hat, gain, k, seg = w["m"][sel], w["m_hat"][sel], w["gain"][sel], k[sel], w["segment"][sel]
    err = (m_hat / m - 1.0) * 100.0
    i = int(np.argmax(np.abs(err)))
    # eval-mode error on N4's own training windows, against its validation error: over-fitting or not
    mt, mt_hat, split, _ = predict_windows(ckpt, prepared / "estimator_R4.parquet")
    train = split == "train"
    history = ckpt.extra["history"]["val_mape_pct"]
    return {**floor_summary(m, m_hat, gain, "t1_t4", k),
            "train_mape_eval_mode_pct": float(np.mean(np.abs(mt_hat[train] / mt[train] - 1.0)) * 100.0),
            "val_mape_pct_every_10_epochs": [round(float(v), 3) for v in history[9::10]],
            "worst_window": {"segment": f"T{seg[i]}", "mass_kg": float(m[i]), "error_pct": float(err[i]),
                             "torque_gain_error_pct": float(gain[i] * 100.0), "sensitivity_k": float(k[i]),
                             "torque_implied_error_pct": float(gain[i] * k[i] * 100.0)}}


def train_job(job: Path, overrides: list[str], prepared: Path, what: str) -> dict:
    """Train the networks ``overrides`` compose to in ``job`` with the stage, test them with ``hdvmass
    estimator-test`` (``job/test.json``); returns the composition. A finished job is reused only for the same
    composition (overrides, conf/ and the configured seed)."""
    params = job / "params.yaml"
    composed = _compose(overrides)
    if (job / "train_estimator.json").exists():
        if _without_nulls(load_params(params)) != _without_nulls(composed):
            raise SystemExit(f"{job}: finished with other parameters than {overrides} compose to now; delete the "
                             "folder to retrain it, or give these overrides their own --work folder")
    else:
        job.mkdir(parents=True, exist_ok=True)
        write_params(params, composed)
        print(f"train {what}", file=sys.stderr, flush=True)
        _run([sys.executable, str(ROOT / "stages" / "train_estimator.py"), "--params", "params.yaml",
              "--prepared", str(prepared), "--models", "models", "--metrics", "train_estimator.json"],
             job / "train.log", cwd=job)
    if not (job / "test.json").exists():
        _run([sys.executable, "-m", "hdvmass.cli", "estimator-test", "--models", str(job / "models"),
              "--prepared", str(prepared), "--json", str(job / "test.json")], job / "test.log")
    return composed


def train_and_test(rate: int, seed: int, prepared: Path, work: Path, extra: list[str], raw: Path) -> dict:
    job = work / f"n4_{rate}hz_seed{seed}"
    overrides = [f"preprocess.truck.rate_hz={rate}", f"train_estimator.truck.max_epochs={MAX_EPOCHS[rate]}",
                 f"train_estimator.seed={seed}", "train_estimator.networks=[N4]", *extra]
    model = job / "models" / "estimator_N4.pt"
    composed = train_job(job, overrides, prepared, f"N4 at {rate} Hz, seed {seed}")
    if not (job / "grid.json").exists():
        # the grid's logs simulate the effects the training data had
        spread = ["--engine-torque-spread"] if composed["effects"].get("engine_torque_spread") else []
        _run([sys.executable, str(ROOT / "benchmarks" / "lstm_grid_misses.py"), "--estimator", str(model),
              "--json", str(job / "grid.json"), *spread], job / "grid.log")
    trained = json.loads((job / "train_estimator.json").read_text())["networks"]["N4"]
    test = json.loads((job / "test.json").read_text())["N4"]
    grid = json.loads((job / "grid.json").read_text())["sets"]
    return {
        "rate_hz": rate, "seed": seed, "max_epochs": composed["train_estimator"]["truck"]["max_epochs"],
        "overrides": overrides,
        "val_mape_pct": trained["val_mape_pct"], "best_epoch": trained["best_epoch"],
        "epochs_run": trained["epochs_run"], "train_s": trained["train_s"],
        # T1-T4 over the loads in N4's range, as estimator-test reports them
        "t1_t4_mean_abs_pct_err": test["T1_T4_mean_ape_pct"],
        "t1_t4_max_abs_pct_err": test["T1_T4_max_ape_pct"],
        "segment_mean_abs_pct_err": {k: v["mean_ape_pct"] for k, v in test["segments"].items()},
        "segment_max_abs_pct_err": {k: v["max_ape_pct"] for k, v in test["segments"].items()},
        "grid_windows_inside_2std": grid["ramps"]["inside_2std"],
        "grid_reliable_windows": grid["ramps"]["n_reliable_windows"],
        "drawn_windows_inside_2std": grid["random_ramps"]["inside_2std"],
        "drawn_reliable_windows": grid["random_ramps"]["n_reliable_windows"],
        **torque_floor_t1_t4(model, prepared, raw),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--rates", type=int, nargs="+", default=[5, 10], choices=sorted(MAX_EPOCHS))
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--work", type=Path, default=ROOT / "build" / "truck_rate_seeds")
    ap.add_argument("--json", type=Path, default=ROOT / "benchmarks" / "results" / "truck_rate_seeds.json")
    ap.add_argument("--set", dest="extra", nargs="+", default=[], metavar="KEY=VALUE",
                    help="Hydra overrides added to every job (after the rate, epochs and seed)")
    ap.add_argument("--data", type=Path, default=ROOT / "data",
                    help="folder with the raw/ and prepared/ datasets (dvc repro's data/ by default)")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    configured = load_params(ROOT / "params.yaml")
    configured_rate = configured["preprocess"]["truck"]["rate_hz"]
    args.work.mkdir(parents=True, exist_ok=True)
    data = args.data.resolve()
    prepared = {r: prepared_dir(r, configured_rate, args.work, data) for r in args.rates}
    jobs = [(r, s) for r in args.rates for s in args.seeds]
    with ThreadPoolExecutor(2) as pool:  # each job is its own process; two side by side
        rows = list(pool.map(lambda rs: train_and_test(rs[0], rs[1], prepared[rs[0]], args.work, args.extra,
                                                       data / "raw"), jobs))
    for r in rows:
        w = r["worst_window"]
        print(f"{r['rate_hz']:>3} Hz seed {r['seed']}: val {r['val_mape_pct']:.2f} %, T1-T4 mean "
              f"{r['t1_t4_mean_abs_pct_err']:.2f} max {r['t1_t4_max_abs_pct_err']:.2f} %, grid inside ±2 std "
              f"{r['grid_windows_inside_2std']:.3f} ({r['grid_reliable_windows']}), drawn "
              f"{r['drawn_windows_inside_2std']:.3f} ({r['drawn_reliable_windows']}), {r['train_s']:.0f} s; worst "
              f"{w['segment']} at {w['mass_kg']:.0f} kg {w['error_pct']:+.2f} % (torque-implied {w['torque_implied_error_pct']:+.2f} "
              f"%), T1-T4 max against the torque-implied mass {r['t1_t4_max_abs_pct_err_vs_torque_implied']:.2f} %")
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps({"configured_seed": configured["train_estimator"]["seed"],
                                     "configured_rate_hz": configured_rate, "extra_overrides": args.extra,
                                     "data": str(data.relative_to(ROOT)) if data.is_relative_to(ROOT) else str(data),
                                     "rows": rows,
                                     "wall_s_this_call": round(time.perf_counter() - t0, 1)}, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
