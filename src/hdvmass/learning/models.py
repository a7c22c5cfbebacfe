"""Recurrent networks of the thesis: the RLS supervisor (4.2) and the mass estimator (5.1).

Both share one body, built from a :class:`NetConfig`::

    x (batch, n_steps, n_inputs)
      -> recurrent layer 1 (LSTM or GRU, n cells, sequence output)
      -> layer normalisation over the n hidden states of each step (optional)
      -> dropout
      -> recurrent layers 2..L (sequence output)
      -> dense n -> 1

:class:`SupervisorNet` applies the dense layer at every step (sequence-to-
sequence binary classifier, sigmoid output); :class:`EstimatorNet` applies it
to the last step only (sequence-to-one regressor of the normalised mass).

Parameter counts (thesis 2.2.9) are in :func:`parameter_count_thesis`; the
count PyTorch actually stores is :func:`parameter_count_torch`. They differ by
one bias vector per gate per recurrent layer, see :func:`torch_extra_bias_count`.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn
from torch.func import functional_call

from hdvmass.errors import ConfigError, DataError
from hdvmass.learning.net_config import (
    CELLS,
    ESTIMATOR_NET,
    GATES_PER_CELL,
    N_OUTPUTS,
    SUPERVISOR_NET,
    NetConfig,
)

__all__ = [
    "CELLS",
    "ESTIMATOR_NET",
    "EstimatorNet",
    "GATES_PER_CELL",
    "NetConfig",
    "SUPERVISOR_NET",
    "SupervisorNet",
    "build_net",
    "kernel_width",
    "parameter_count_thesis",
    "parameter_count_torch",
    "torch_extra_bias_count",
]

def _recurrent(cell: str, n_in: int, n_hidden: int, n_layers: int, dropout: float) -> nn.Module:
    cls = nn.LSTM if cell == "lstm" else nn.GRU
    # nn.LSTM's own dropout acts between its stacked layers only; a single
    # layer must not get it (PyTorch warns and ignores it).
    return cls(n_in, n_hidden, num_layers=n_layers, batch_first=True, dropout=dropout if n_layers > 1 else 0.0)


def _init_recurrent(module: nn.Module, cell: str, n_hidden: int) -> None:
    # Thesis 2.2.7 (and the MATLAB defaults it used): Glorot-uniform input
    # weights, orthogonal recurrent weights, zero biases except the LSTM
    # forget gate, initialised to one. PyTorch keeps two bias vectors
    # (b_ih, b_hh) that are summed, so the forget gate's one goes on b_ih only.
    n_gates = GATES_PER_CELL[cell]
    for name, p in module.named_parameters():
        if name.startswith("weight_ih"):
            nn.init.xavier_uniform_(p)
        elif name.startswith("weight_hh"):
            # one orthogonal n x n block per gate, as MATLAB initialises them
            for g in range(n_gates):
                nn.init.orthogonal_(p.data[g * n_hidden : (g + 1) * n_hidden])
        elif name.startswith("bias"):
            nn.init.zeros_(p)
            if cell == "lstm" and name.startswith("bias_ih"):
                # PyTorch gate order: input, forget, cell, output
                p.data[n_hidden : 2 * n_hidden] = 1.0


def kernel_width(cell: str, n_hidden: int) -> int:
    """Hidden width the recurrent kernel runs at for ``n_hidden`` cells.

    PyTorch runs ``nn.LSTM`` on the CPU through oneDNN, whose kernel is
    fastest at 8 and 16 cells (benchmarks/bench_lstm_width.py: forward +
    backward of a 64 x 200-step batch, one thread, AMD EPYC: 18.2 ms at 15
    cells, 12.8 at 12, 9.0 at 16, 4.9 at 8). An LSTM below 16 cells therefore
    runs at the next of 8 or 16 cells with the extra cells held at exactly
    zero (see :func:`_padded_parameters`), which changes no output. Above 16
    no width was consistently faster than its neighbours (12.7 ms at 18, 12.1
    at 24), and the GRU (32-42 ms at every width) has no such path: both run
    as configured.
    """
    if cell != "lstm" or n_hidden >= 16:
        return n_hidden
    return 8 if n_hidden <= 8 else 16


def _padded_parameters(module: nn.Module, n_gates: int, width: int) -> dict[str, torch.Tensor]:
    """``module``'s weights embedded in a recurrent layer of ``width`` cells.

    Each gate block gets ``width - n`` extra rows of zeros (and W_hh, and the
    input weights of stacked layers above the first, extra zero columns). An
    extra LSTM cell then has gates i = f = o = sigmoid(0) and candidate
    g = tanh(0) = 0, so from c_0 = 0 its state stays c = f c + i g = 0 and its
    output h = o tanh(c) = 0 exactly (thesis eq. 2.12-2.16): the real cells
    see the same sums as without it, and the gradients of the extra entries
    are exactly zero. The padding is differentiable, so the gradients land on
    ``module``'s own parameters and the checkpoint keeps the configured shape.
    """
    n = module.hidden_size
    extra = width - n
    out: dict[str, torch.Tensor] = {}
    for name, p in module.named_parameters():
        layer = int(name.rsplit("_l", 1)[1])
        if name.startswith("weight_hh"):
            q = F.pad(p.reshape(n_gates, n, n), (0, extra, 0, extra))
        elif name.startswith("weight_ih"):
            q = F.pad(p.reshape(n_gates, n, p.shape[1]), (0, extra if layer > 0 else 0, 0, extra))
        else:
            q = F.pad(p.reshape(n_gates, n), (0, extra))
        out[name] = q.reshape(n_gates * width, *q.shape[2:])
    return out


class _RecurrentBody(nn.Module):
    """Layer 1 -> [layer norm] -> dropout -> layers 2..L, sequence output."""

    def __init__(self, config: NetConfig) -> None:
        super().__init__()
        if not isinstance(config, NetConfig):
            raise ConfigError(f"expected a NetConfig, got {type(config).__name__}")
        self.config = config
        n = config.hidden_units
        self.layer1 = _recurrent(config.cell, config.n_inputs, n, 1, 0.0)
        # Thesis 4.2: "Outputs of the first layer are normalized by layer
        # normalization": mean/std over the n hidden states of each step,
        # one scale and one offset per unit (2n parameters, thesis 2.2.9).
        self.norm1 = nn.LayerNorm(n) if config.layer_norm else nn.Identity()
        self.dropout1 = nn.Dropout(config.dropout)
        self.upper = (
            _recurrent(config.cell, n, n, config.n_layers - 1, config.dropout) if config.n_layers > 1 else None
        )
        _init_recurrent(self.layer1, config.cell, n)
        if self.upper is not None:
            _init_recurrent(self.upper, config.cell, n)
        # Wider kernels for speed (kernel_width); a tuple so that they are not
        # registered as submodules: their own parameters are never used, the
        # padded ones replace them in every call, and the state dict keeps
        # the configured shapes.
        width = kernel_width(config.cell, n)
        self._kernels: tuple[nn.Module, ...] = ()
        if width != n:
            kernels = [_recurrent(config.cell, config.n_inputs, width, 1, 0.0)]
            if self.upper is not None:
                kernels.append(_recurrent(config.cell, n, width, config.n_layers - 1, config.dropout))
            self._kernels = tuple(kernels)
            for k in self._kernels:
                k.requires_grad_(False)

    def _run(self, index: int, module: nn.Module, x: torch.Tensor) -> torch.Tensor:
        if not self._kernels:
            return module(x)[0]
        kernel = self._kernels[index]
        kernel.train(self.training)
        params = _padded_parameters(module, GATES_PER_CELL[self.config.cell], kernel.hidden_size)
        return functional_call(kernel, params, (x,))[0][..., : self.config.hidden_units]

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if x.dim() != 3 or x.shape[-1] != self.config.n_inputs:
            raise DataError(
                f"network input: expected of shape (batch, n_steps, {self.config.n_inputs}), got {tuple(x.shape)}"
            )
        h = self._run(0, self.layer1, x)
        h = self.dropout1(self.norm1(h))
        if self.upper is not None:
            h = self._run(1, self.upper, h)
        return h  # (batch, n_steps, n)


class _RecurrentNet(nn.Module):
    """The recurrent body and the dense head that both networks share: a linear layer from the last
    layer's cells to one output (Xavier-uniform weights, zero bias); the subclass says which steps
    the head reads."""

    kind: str

    def __init__(self, config: NetConfig) -> None:
        super().__init__()
        self.body = _RecurrentBody(config)
        self.head = nn.Linear(config.hidden_units, N_OUTPUTS)
        nn.init.xavier_uniform_(self.head.weight)
        nn.init.zeros_(self.head.bias)

    @property
    def config(self) -> NetConfig:
        return self.body.config


class SupervisorNet(_RecurrentNet):
    """Sequence-to-sequence reliability classifier of the RLS estimate (thesis 4.2).

    The head connects all cells of the last layer with the output at each
    time step (thesis 4.2). ``forward`` returns logits of shape
    (batch, n_steps), to be trained with ``BCEWithLogitsLoss`` (thesis
    eq. 2.25 with the sigmoid folded in, which is numerically safer);
    :meth:`predict_proba` applies the sigmoid.
    """

    kind = "supervisor"

    def __init__(self, config: NetConfig = SUPERVISOR_NET) -> None:
        super().__init__(config)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.head(self.body(x)).squeeze(-1)

    def predict_proba(self, x: torch.Tensor) -> torch.Tensor:
        """P(RLS estimate within tolerance) per step, shape (batch, n_steps)."""
        return torch.sigmoid(self.forward(x))


class EstimatorNet(_RecurrentNet):
    """Sequence-to-one mass regressor (thesis 5.1); outputs the normalised mass, shape (batch,).

    The head is the fully connected layer between the output mass and the
    hidden states of the last layer at the final time step (thesis 5.1).
    """

    kind = "estimator"

    def __init__(self, config: NetConfig = ESTIMATOR_NET) -> None:
        super().__init__(config)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.head(self.body(x)[:, -1, :]).squeeze(-1)


NET_CLASSES: dict[str, type[nn.Module]] = {"supervisor": SupervisorNet, "estimator": EstimatorNet}


def build_net(kind: str, config: NetConfig) -> SupervisorNet | EstimatorNet:
    """The network of ``kind`` ("supervisor" or "estimator") for ``config``."""
    if kind not in NET_CLASSES:
        raise ConfigError(f"kind = {kind!r} is invalid: must be one of {', '.join(map(repr, NET_CLASSES))}")
    return NET_CLASSES[kind](config)  # type: ignore[return-value]


def parameter_count_thesis(config: NetConfig) -> int:
    """Weights and biases as the thesis counts them (section 2.2.9).

    LSTM layer: 4 n (n_in + n + 1); GRU layer: 3 n (n_in + n + 1), where
    n_in is the layer's input width (n_inputs for layer 1, n above it);
    layer normalisation: 2 n; dense: n_out (n + 1). The thesis's bus network
    (2 x 15 LSTM, 7 inputs, section 5.6) gives 1380 + 1860 + 30 + 16 = 3286.
    """
    n = config.hidden_units
    gates = GATES_PER_CELL[config.cell]
    total = 0
    for layer in range(config.n_layers):
        n_in = config.n_inputs if layer == 0 else n
        total += gates * n * (n_in + n + 1)
    if config.layer_norm:
        total += 2 * n
    total += N_OUTPUTS * (n + 1)
    return total


def torch_extra_bias_count(config: NetConfig) -> int:
    """How many more parameters PyTorch stores than the thesis counts.

    ``nn.LSTM``/``nn.GRU`` keep two bias vectors per gate, b_ih and b_hh,
    where the thesis (and MATLAB's LSTM) has one: n extra per gate per layer,
    i.e. 4 n per LSTM layer and 3 n per GRU layer. For the LSTM the two are
    simply summed, so the function is the same; for the GRU, b_hn sits
    inside the reset product r * (W_hn h + b_hn) and is a real extra degree
    of freedom (MATLAB's "after-multiplication" GRU has it too).
    """
    return config.n_layers * GATES_PER_CELL[config.cell] * config.hidden_units


def parameter_count_torch(model: nn.Module) -> int:
    """Parameters the PyTorch module actually holds (trainable or not)."""
    return sum(p.numel() for p in model.parameters())

