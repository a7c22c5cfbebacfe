"""What one training step of the recurrent networks costs on this CPU, piece by piece.

Three measurements behind choices in :mod:`hdvmass.learning.models` and
:mod:`hdvmass.learning.train`, all on one torch thread:

* ``widths``: forward + backward of one recurrent layer (``nn.LSTM`` and
  ``nn.GRU``, 16 inputs, batch 64 x 200 steps) per hidden width. PyTorch runs
  the LSTM through oneDNN, whose speed is not monotonic in the width; this is
  what :func:`hdvmass.learning.models.kernel_width` is based on.
* ``nets``: one training step (forward, backward, Adam) of the thesis's bus
  network (2 x 15 LSTM, 7 inputs, 200 steps) and truck network (2 x 16 LSTM,
  5 inputs, 100 steps), batch 64, as the project builds them (kernel width
  of :func:`~hdvmass.learning.models.kernel_width`) and with the
  configured-width modules called directly.
* ``pieces``: what other parts of a step would gain from another
  implementation, each of which would change the trained weights: the
  dropout mask (``nn.Dropout``'s Bernoulli draw against ``torch.rand``) and
  one Adam step (per-tensor loop, which the project uses, foreach, fused).

Each figure is the best of ``--repeats`` rounds (other processes on a shared
machine only ever add time), in milliseconds.

    python benchmarks/bench_lstm_width.py [--repeats 6] [--json benchmarks/results/lstm_width.json]
"""

from __future__ import annotations

import argparse
import json
import os
import time
from collections.abc import Callable
from pathlib import Path

import torch
from torch import nn

from hdvmass.learning.models import EstimatorNet, NetConfig, kernel_width
from machine import cpu_model  # benchmarks/machine.py, beside this script

WIDTHS = (6, 8, 10, 12, 14, 15, 16, 18, 20, 24, 32)


def best_ms(step: Callable[[], object], repeats: int, inner: int) -> float:
    step()  # warm-up: oneDNN builds its primitive on the first call
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(inner):
            step()
        best = min(best, (time.perf_counter() - t0) / inner)
    return best * 1e3


def layer_step(cls: type[nn.Module], width: int) -> Callable[[], None]:
    layer = cls(16, width, batch_first=True)
    x = torch.randn(64, 200, 16)

    def step() -> None:
        y, _ = layer(x)
        y.sum().backward()

    return step


def plain_forward(net: EstimatorNet, x: torch.Tensor) -> torch.Tensor:
    # The configured-width modules called directly, as before kernel padding.
    body = net.body
    h, _ = body.layer1(x)
    h = body.dropout1(body.norm1(h))
    if body.upper is not None:
        h, _ = body.upper(h)
    return net.head(h[:, -1, :]).squeeze(-1)


def net_step(config: NetConfig, n_steps: int, plain: bool) -> Callable[[], None]:
    torch.manual_seed(0)
    net = EstimatorNet(config).train()
    forward = (lambda v: plain_forward(net, v)) if plain else net
    opt = torch.optim.Adam(net.parameters(), lr=1e-3)
    x, y = torch.randn(64, n_steps, config.n_inputs), torch.randn(64)

    def step() -> None:
        opt.zero_grad(set_to_none=True)
        ((forward(x) - y) ** 2).mean().backward()
        opt.step()

    return step


def adam_step(kind: str) -> Callable[[], None]:
    net = EstimatorNet(NetConfig(hidden_units=16, n_inputs=5))
    for p in net.parameters():
        p.grad = torch.randn_like(p)
    opt = torch.optim.Adam(net.parameters(), lr=1e-3, **({} if kind == "loop" else {kind: True}))
    return opt.step


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=6)
    ap.add_argument("--json", type=Path, default=Path("benchmarks/results/lstm_width.json"))
    args = ap.parse_args(argv)
    torch.set_num_threads(1)
    torch.set_flush_denormal(True)
    r = args.repeats

    widths = {}
    for cls in (nn.LSTM, nn.GRU):
        row = {w: round(best_ms(layer_step(cls, w), r, 3), 2) for w in WIDTHS}
        widths[cls.__name__] = row
        print(f"{cls.__name__:4s} fwd+bwd ms per width: " + "  ".join(f"{w}:{v:.1f}" for w, v in row.items()))

    nets = {}
    for name, config, n_steps in (
        ("bus 2x15 LSTM, 200 steps", NetConfig(hidden_units=15, n_inputs=7), 200),
        ("truck 2x16 LSTM, 100 steps", NetConfig(hidden_units=16, n_inputs=5), 100),
    ):
        plain = best_ms(net_step(config, n_steps, plain=True), r, 4)
        built = best_ms(net_step(config, n_steps, plain=False), r, 4)
        nets[name] = {"kernel_width": kernel_width("lstm", config.hidden_units), "plain_ms": round(plain, 2),
                      "project_ms": round(built, 2)}
        print(f"{name}: training step {plain:.1f} ms at the configured width -> {built:.1f} ms as built")

    x = torch.randn(64, 100, 16)
    pieces = {
        "dropout_bernoulli_ms": best_ms(lambda: torch.empty_like(x).bernoulli_(0.5), r, 50),
        "dropout_rand_ms": best_ms(lambda: torch.rand(x.shape) >= 0.5, r, 50),
        **{f"adam_{k}_ms": best_ms(adam_step(k), r, 100) for k in ("loop", "foreach", "fused")},
    }
    pieces = {k: round(v, 3) for k, v in pieces.items()}
    print("pieces (ms): " + "  ".join(f"{k}={v}" for k, v in pieces.items()))

    report = {
        "cpu": cpu_model(),
        "torch": torch.__version__,
        "threads": 1,
        "load_average": os.getloadavg(),
        "repeats": r,
        "widths_fwd_bwd_ms": widths,
        "nets_training_step_ms": nets,
        "pieces_ms": pieces,
    }
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(report, indent=1) + "\n")
    return report


if __name__ == "__main__":
    main()
