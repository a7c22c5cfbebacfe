"""Seconds per training epoch of the networks on random data of the stage's shapes.

* truck estimator (thesis 5.1, table 5.1): 5670 training and 810 validation
  windows of 10 s x 5 features, 2 x 16 LSTM, sequence-to-one, batch 64, at
  the configured 5 Hz (50 steps) and at the earlier 10 Hz (100 steps), the
  measurement behind ``preprocess.truck.rate_hz`` (conf/config.yaml);
* supervisor (thesis 4.2): 160 sequences x 120 s = 1200 steps x 5 features,
  2 x 8 LSTM, sequence-to-sequence, batch 32; validation 20 sequences.

Each case runs the real training loop (:func:`hdvmass.learning.train.fit`,
flush-to-zero on) for ``--epochs`` epochs; the first is a warm-up and is
not counted. An epoch's time includes its validation pass. ``--jobs 2``
runs the cases two at a time in separate processes, as ``train_estimator``
runs its networks, so that both rates of a pair see the same machine load
(its speed varies about 2x from hour to hour).

    python benchmarks/bench_train.py [--epochs 11] [--threads 1] [--jobs 2] [--only estimator] [--json PATH]

For the allocator setting of DESIGN section 8, start Python with
``GLIBC_TUNABLES=glibc.malloc.mmap_threshold=4294967296:glibc.malloc.trim_threshold=17179869184``.
Other processes on the machine distort the 2-thread numbers most (the
load average is printed and stored).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass

import numpy as np
import torch

from hdvmass.learning.models import EstimatorNet, NetConfig, SupervisorNet, parameter_count_torch
from hdvmass.learning.train import TrainConfig, fit
from machine import cpu_model  # benchmarks/machine.py, beside this script


@dataclass(frozen=True)
class Case:
    name: str
    kind: str
    n_train: int
    n_val: int
    n_steps: int
    n_features: int
    net: NetConfig
    batch_size: int


TRUCK_NET = NetConfig(cell="lstm", hidden_units=16, n_layers=2, dropout=0.5, n_inputs=5)
CASES = (
    Case("truck 2x16 LSTM, 5 Hz", "estimator", 5670, 810, 50, 5, TRUCK_NET, 64),
    Case("truck 2x16 LSTM, 10 Hz", "estimator", 5670, 810, 100, 5, TRUCK_NET, 64),
    Case("supervisor 2x8 LSTM seq-to-seq", "supervisor", 160, 20, 1200, 5,
         NetConfig(cell="lstm", hidden_units=8, n_layers=2, dropout=0.2, n_inputs=5), 32),
)


def random_data(case: Case, seed: int) -> tuple[np.ndarray, ...]:
    rng = np.random.default_rng(seed)
    # inputs already min-max normalised: uniform in [0, 1]
    x_tr = rng.uniform(0.0, 1.0, (case.n_train, case.n_steps, case.n_features)).astype(np.float32)
    x_va = rng.uniform(0.0, 1.0, (case.n_val, case.n_steps, case.n_features)).astype(np.float32)
    if case.kind == "supervisor":
        y_tr = (rng.uniform(size=(case.n_train, case.n_steps)) < 0.5).astype(np.float32)
        y_va = (rng.uniform(size=(case.n_val, case.n_steps)) < 0.5).astype(np.float32)
    else:
        y_tr = rng.uniform(0.0, 1.0, case.n_train).astype(np.float32)
        y_va = rng.uniform(0.0, 1.0, case.n_val).astype(np.float32)
    return x_tr, y_tr, x_va, y_va


def run_case(case: Case, n_threads: int, n_epochs: int, seed: int) -> dict[str, object]:
    x_tr, y_tr, x_va, y_va = random_data(case, seed)
    torch.manual_seed(seed)
    model = (SupervisorNet if case.kind == "supervisor" else EstimatorNet)(case.net)
    cfg = TrainConfig(
        optimiser="adam",
        lr_initial=1e-3,
        grad_clip_norm=1.0,
        batch_size=case.batch_size,
        max_epochs=n_epochs,
        seed=seed,
        n_threads=n_threads,
        progress=False,
    )
    res = fit(model, x_tr, y_tr, x_va, y_va, cfg)
    epoch_s = res.history.column("epoch_s")
    timed = epoch_s[1:] if len(epoch_s) > 1 else epoch_s
    return {
        "case": case.name,
        "kind": case.kind,
        "threads": n_threads,
        "shape_train": [case.n_train, case.n_steps, case.n_features],
        "n_val": case.n_val,
        "batch_size": case.batch_size,
        "parameters_torch": parameter_count_torch(model),
        "epochs_timed": len(timed),
        "epoch_s_median": statistics.median(timed),
        "epoch_s_min": min(timed),
        "epoch_s_all": epoch_s,
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--epochs", type=int, default=11, help="epochs per case; the first is a warm-up")
    ap.add_argument("--threads", type=int, nargs="+", default=[1])
    ap.add_argument("--jobs", type=int, default=2, help="cases run side by side (processes)")
    ap.add_argument("--only", choices=["estimator", "supervisor"], default=None)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", dest="json_path", default=None, help="also write the results to this JSON file")
    args = ap.parse_args(argv)

    jobs = [(case, n_threads, args.epochs, args.seed) for case in CASES if not args.only or case.kind == args.only
            for n_threads in args.threads]
    if args.jobs > 1:
        with ProcessPoolExecutor(args.jobs) as pool:
            rows = list(pool.map(run_case, *zip(*jobs)))
    else:
        rows = [run_case(*job) for job in jobs]
    for r in rows:
        print(f"  {r['case']:<34} threads={r['threads']}: {r['epoch_s_median']:.3f} s/epoch", file=sys.stderr)

    load = os.getloadavg() if hasattr(os, "getloadavg") else (float("nan"),) * 3
    print(f"\ntorch {torch.__version__}, {platform.processor() or platform.machine()}, "
          f"{os.cpu_count()} CPUs, load average {load[0]:.2f}, "
          f"GLIBC_TUNABLES {'set' if os.environ.get('GLIBC_TUNABLES') else 'unset'}")
    print(f"{'network':<34} {'data (N x T x F)':<18} {'batch':>5} {'threads':>7} {'s/epoch':>8} {'min':>7}")
    for r in rows:
        shape = " x ".join(str(v) for v in r["shape_train"])
        print(f"{r['case']:<34} {shape:<18} {r['batch_size']:>5} {r['threads']:>7} "
              f"{r['epoch_s_median']:>8.3f} {r['epoch_s_min']:>7.3f}")

    if args.json_path:
        meta = {
            "torch": str(torch.__version__),
            "python": platform.python_version(),
            "machine": platform.machine(),
            "cpu": cpu_model(),
            "cpu_count": os.cpu_count(),
            "load_average": list(load),
            "glibc_tunables": os.environ.get("GLIBC_TUNABLES", ""),
            "epochs": args.epochs,
            "jobs": args.jobs,
        }
        with open(args.json_path, "w") as f:
            json.dump({"meta": meta, "results": rows}, f, indent=2)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
