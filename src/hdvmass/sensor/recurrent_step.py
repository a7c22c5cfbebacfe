"""One time step of the thesis's recurrent networks, outside PyTorch.

Stepping ``nn.LSTM`` one sample at a time costs ~130 us of framework overhead
per call on this CPU (DESIGN section 8); the arithmetic of a 2 x 16 LSTM is
a few thousand multiply-adds. :class:`RecurrentStep` copies the weights of a
:class:`~hdvmass.learning.models.SupervisorNet` or
:class:`~hdvmass.learning.models.EstimatorNet` (in evaluation mode: dropout
is the identity) and runs one step in a compiled kernel, in float64:

    LSTM (PyTorch gate order i, f, g, o; thesis 2.1.3.2):
        [i f g o] = W_ih x + b_ih + W_hh h + b_hh
        c' = sigma(f) c + sigma(i) tanh(g),   h' = sigma(o) tanh(c')
    GRU (PyTorch's, reset applied after the recurrent product):
        r = sigma(W_ir x + b_ir + W_hr h + b_hr),  z = sigma(W_iz x + b_iz + W_hz h + b_hz)
        n = tanh(W_in x + b_in + r (W_hn h + b_hn)),  h' = (1 - z) n + z h
    layer norm after layer 1 (mean and biased variance over the n units, eps from the module),
    dense head on the top layer's h'.

State: ``(h, c)`` of shape (n_layers, batch, n) each (``c`` unused by a GRU),
updated in place. The batch axis runs several independent states at once
(the staggered windows of :class:`hdvmass.sensor.streaming.LearnedStream`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit
from torch import nn

__all__ = ["RecurrentStep"]


@njit(cache=True)
def _sig(x: float) -> float:
    return 1.0 / (1.0 + math.exp(-x))


@njit(cache=True)
def _step(x, h, c, w_ih, w_hh, b_ih, b_hh, ln_w, ln_b, ln_eps, head_w, head_b, is_lstm, rows, out):
    """x (B or 1, n_in); h, c (L, B, n); w_ih[l] (G n, n_in_max); w_hh (L, G n, n); b_* (L, G n); out (B,).

    Steps the state rows ``rows`` only (the others are left as they are); one input row is shared by all.
    """
    n_layers, batch, n = h.shape
    n_in0 = x.shape[1]
    inp = np.empty(max(n_in0, n))
    gates = np.empty(w_hh.shape[1])
    hh = np.empty(w_hh.shape[1])
    for b in rows:
        xb = 0 if x.shape[0] == 1 else b
        for i in range(n_in0):
            inp[i] = x[xb, i]
        n_in = n_in0
        for layer in range(n_layers):
            for g in range(gates.size):
                acc = b_ih[layer, g]
                for i in range(n_in):
                    acc += w_ih[layer, g, i] * inp[i]
                gates[g] = acc
                acc = b_hh[layer, g]
                for i in range(n):
                    acc += w_hh[layer, g, i] * h[layer, b, i]
                hh[g] = acc
            if is_lstm:
                for u in range(n):
                    ig = _sig(gates[u] + hh[u])
                    fg = _sig(gates[n + u] + hh[n + u])
                    gg = math.tanh(gates[2 * n + u] + hh[2 * n + u])
                    og = _sig(gates[3 * n + u] + hh[3 * n + u])
                    cc = fg * c[layer, b, u] + ig * gg
                    c[layer, b, u] = cc
                    h[layer, b, u] = og * math.tanh(cc)
            else:
                for u in range(n):
                    r = _sig(gates[u] + hh[u])
                    z = _sig(gates[n + u] + hh[n + u])
                    nn_ = math.tanh(gates[2 * n + u] + r * hh[2 * n + u])
                    h[layer, b, u] = (1.0 - z) * nn_ + z * h[layer, b, u]
            for u in range(n):
                inp[u] = h[layer, b, u]
            n_in = n
            if layer == 0 and ln_w.size > 0:
                mean = 0.0
                for u in range(n):
                    mean += inp[u]
                mean /= n
                var = 0.0
                for u in range(n):
                    var += (inp[u] - mean) ** 2
                var /= n
                inv = 1.0 / math.sqrt(var + ln_eps)
                for u in range(n):
                    inp[u] = (inp[u] - mean) * inv * ln_w[u] + ln_b[u]
        acc = head_b
        for u in range(n):
            acc += head_w[u] * inp[u]
        out[b] = acc


@dataclass
class RecurrentStep:
    """Weights of a thesis network as float64 arrays, stepped by a compiled kernel."""

    cell: str
    n_layers: int
    n_hidden: int
    n_inputs: int
    w_ih: np.ndarray  # (L, G n, max(n_in, n)), zero-padded
    w_hh: np.ndarray  # (L, G n, n)
    b_ih: np.ndarray  # (L, G n)
    b_hh: np.ndarray
    ln_w: np.ndarray  # (n,) or (0,) without layer norm
    ln_b: np.ndarray
    ln_eps: float
    head_w: np.ndarray  # (n,)
    head_b: float

    @classmethod
    def from_module(cls, model: nn.Module) -> RecurrentStep:
        body, head = model.body, model.head  # type: ignore[attr-defined]
        cfg = body.config
        n, n_in = cfg.hidden_units, cfg.n_inputs
        gates = 4 if cfg.cell == "lstm" else 3
        width = max(n_in, n)
        layers = [(body.layer1, 0)] + ([(body.upper, k) for k in range(cfg.n_layers - 1)] if body.upper is not None
                                       else [])
        w_ih = np.zeros((cfg.n_layers, gates * n, width))
        w_hh = np.zeros((cfg.n_layers, gates * n, n))
        b_ih = np.zeros((cfg.n_layers, gates * n))
        b_hh = np.zeros((cfg.n_layers, gates * n))
        for li, (mod, k) in enumerate(layers):
            wi = getattr(mod, f"weight_ih_l{k}").detach().double().numpy()
            w_ih[li, :, : wi.shape[1]] = wi
            w_hh[li] = getattr(mod, f"weight_hh_l{k}").detach().double().numpy()
            b_ih[li] = getattr(mod, f"bias_ih_l{k}").detach().double().numpy()
            b_hh[li] = getattr(mod, f"bias_hh_l{k}").detach().double().numpy()
        if isinstance(body.norm1, nn.LayerNorm):
            ln_w = body.norm1.weight.detach().double().numpy().copy()
            ln_b = body.norm1.bias.detach().double().numpy().copy()
            eps = float(body.norm1.eps)
        else:
            ln_w = ln_b = np.zeros(0)
            eps = 0.0
        return cls(cfg.cell, cfg.n_layers, n, n_in, w_ih, w_hh, b_ih, b_hh, ln_w, ln_b, eps,
                   head.weight.detach().double().numpy()[0].copy(), float(head.bias.detach().double()[0]))

    def zero_state(self, batch: int) -> tuple[np.ndarray, np.ndarray]:
        shape = (self.n_layers, batch, self.n_hidden)
        return np.zeros(shape), np.zeros(shape)

    @staticmethod
    def reset_rows(state: tuple[np.ndarray, np.ndarray], rows: np.ndarray) -> None:
        state[0][:, rows] = 0.0
        state[1][:, rows] = 0.0

    def step(self, x: np.ndarray, state: tuple[np.ndarray, np.ndarray],
             rows: np.ndarray | None = None) -> tuple[np.ndarray, tuple[np.ndarray, np.ndarray]]:
        """x (B, n_inputs) or (1, n_inputs) shared, already normalised -> (head output (B,), state).

        The state is updated in place; with ``rows`` only those rows step (their outputs are
        valid, the others' are undefined).
        """
        xb = np.ascontiguousarray(x, dtype=np.float64)
        batch = state[0].shape[1]
        if xb.shape[0] not in (1, batch):
            raise ValueError(f"x has {xb.shape[0]} rows for a state of {batch}")
        out = np.empty(batch)
        if rows is None:
            rows = np.arange(batch)
        _step(xb, state[0], state[1], self.w_ih, self.w_hh, self.b_ih, self.b_hh, self.ln_w, self.ln_b, self.ln_eps,
              self.head_w, self.head_b, self.cell == "lstm", np.asarray(rows, dtype=np.int64), out)
        return out, state

    def run(self, x: np.ndarray) -> np.ndarray:
        """Whole sequences (B, T, n_inputs) from a zero state -> head output at every step (B, T)."""
        state = self.zero_state(x.shape[0])
        return np.stack([self.step(x[:, t], state)[0] for t in range(x.shape[1])], axis=1)
