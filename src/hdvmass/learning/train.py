"""Training loop of the supervisor (thesis 4.2) and the mass estimator (thesis 5.1, 5.5).

Arrays in, trained network and history out; no files, no MLflow. The caller
normalises the data (:mod:`hdvmass.learning.normalise`) and can log each
epoch through the ``on_epoch(epoch, metrics)`` hook.

What the loop does, following the thesis's MATLAB training options:

* optimiser Adam, RMSprop or SGD with momentum (thesis 2.2.5, 5.6);
* piecewise learning-rate drop: the rate is multiplied by the drop factor
  each time the drop period has passed (thesis 4.2 "decays 1 % every 100
  epochs", tables 5.3/5.4 "drop factor / drop period"), see :func:`lr_at_epoch`;
* gradient clipping at a norm threshold (table 5.1 "gradient threshold 1"),
  per parameter tensor as MATLAB's default ``l2norm`` method, or global;
* mini-batches reshuffled every epoch, early stopping after a patience of
  epochs without a better validation loss (optional: thesis 5.1 used none),
  and the weights of the best validation loss restored at the end
  (table 5.1 "output network: best-validation-loss");
* optionally (``ema_decay``, not in the thesis) an exponential moving average
  of the weights over the optimiser steps (Polyak averaging; PyTorch's
  ``swa_utils.AveragedModel``): validation, early stopping and the kept
  weights are then the average's. MATLAB's full-batch steps move the weights
  smoothly; 64-sequence mini-batches at a constant rate make them jitter from
  epoch to epoch, and the best-validation epoch then picks a lucky draw of
  that jitter. The average smooths the validation curve, at the price of a
  lag of about 1 / (1 - decay) steps: it starts at the first step's weights
  with no warm-up, so with 0.998 the first ten or so epochs validate worse
  than the raw weights. On N4 it did not narrow the spread between seeds
  (README "Seeds").

Epochs are numbered from 1. Training metrics are averages over the epoch's
mini-batches in training mode (dropout active), as MATLAB and Keras report
them; validation metrics come from one pass in evaluation mode.

Determinism: the seed fixes the initial weights, the dropout masks and the
shuffling (a dedicated ``torch.Generator``), so the same seed and thread
count on the same machine give bit-identical weights.

Process-wide side effects of :func:`fit`: ``torch.set_flush_denormal(True)``
(gradients decaying through hundreds of steps become denormal floats, which
made this CPU 2-5x slower, DESIGN section 8) and ``torch.set_num_threads``
when ``TrainConfig.n_threads`` is set.
"""

from __future__ import annotations

import copy
import math
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field

import numpy as np
import torch
from torch import nn
from torch.optim import swa_utils
from tqdm.auto import tqdm

from hdvmass.errors import ConfigError, DataError
from hdvmass.learning import metrics as M
from hdvmass.learning.models import (
    ESTIMATOR_NET,
    SUPERVISOR_NET,
    EstimatorNet,
    NetConfig,
    SupervisorNet,
)
from hdvmass.learning.normalise import MinMaxNormaliser
from hdvmass.learning.train_config import (
    GRAD_CLIP_MODES,
    OPTIMISERS,
    TrainConfig,
    lr_at_epoch,
)

__all__ = [
    "GRAD_CLIP_MODES",
    "History",
    "OPTIMISERS",
    "TrainConfig",
    "TrainResult",
    "evaluate",
    "fit",
    "lr_at_epoch",
    "predict",
    "train_estimator",
    "train_supervisor",
]

EpochCallback = Callable[[int, dict[str, float]], None]


# ---------------------------------------------------------------------------
# Results
# ---------------------------------------------------------------------------


@dataclass
class History:
    """One dict of metrics per epoch, in order; ``records[i]["epoch"] == i + 1``."""

    records: list[dict[str, float]] = field(default_factory=list)

    def column(self, name: str) -> list[float]:
        return [r[name] for r in self.records]

    def __len__(self) -> int:
        return len(self.records)

    def to_dict(self) -> dict[str, list[float]]:
        """Column-wise, plain lists (for JSON or a checkpoint's metadata)."""
        names = list(self.records[0]) if self.records else []
        return {n: [float(r[n]) for r in self.records] for n in names}


@dataclass
class TrainResult:
    """The trained network (best-validation weights, eval mode) and how it got there."""

    model: nn.Module
    history: History
    best_epoch: int
    best_val_loss: float
    stop_reason: str  # "max_epochs", "early_stopping" or "non_finite_loss"

    @property
    def stopped_early(self) -> bool:
        return self.stop_reason != "max_epochs"


# ---------------------------------------------------------------------------
# Data checks
# ---------------------------------------------------------------------------


def _as_inputs(name: str, x: np.ndarray, n_inputs: int) -> torch.Tensor:
    a = np.asarray(x)
    if a.ndim != 3 or a.shape[-1] != n_inputs or a.shape[0] == 0 or a.shape[1] == 0:
        raise DataError(f"{name}: expected shape (n_sequences, n_steps, {n_inputs}), got {a.shape}")
    a = np.ascontiguousarray(a, dtype=np.float32)
    if not np.all(np.isfinite(a)):
        seq, step, feat = (int(v[0]) for v in np.nonzero(~np.isfinite(a)))
        raise DataError(f"{name}: non-finite value at sequence {seq}, step {step}, feature {feat}")
    return torch.from_numpy(a)


def _as_labels(kind: str, name: str, y: np.ndarray, x: torch.Tensor) -> torch.Tensor:
    a = np.asarray(y)
    n, t = x.shape[0], x.shape[1]
    if kind == "supervisor":
        if a.ndim == 3 and a.shape[-1] == 1:
            a = a[..., 0]
        if a.shape != (n, t):
            raise DataError(f"{name}: expected per-step labels of shape ({n}, {t}), got {a.shape}")
        if not np.all((a == 0) | (a == 1)):
            raise DataError(f"{name}: supervisor labels must be 0 or 1")
    else:
        if a.ndim == 2 and a.shape[-1] == 1:
            a = a[:, 0]
        if a.shape != (n,):
            raise DataError(f"{name}: expected one (normalised) mass per sequence, shape ({n},), got {a.shape}")
        if not np.all(np.isfinite(a)):
            raise DataError(f"{name}: non-finite mass label at sequence {int(np.argmax(~np.isfinite(a)))}")
    return torch.from_numpy(np.ascontiguousarray(a, dtype=np.float32))


# ---------------------------------------------------------------------------
# Building blocks
# ---------------------------------------------------------------------------


def _derived_seeds(seed: int) -> tuple[int, int, int]:
    # Independent streams for the initial weights, dropout and shuffling,
    # all fixed by the one seed the config carries.
    states = [s.generate_state(1, np.uint64)[0] for s in np.random.SeedSequence(seed).spawn(3)]
    return tuple(int(v >> np.uint64(1)) for v in states)  # type: ignore[return-value]


def _make_optimiser(model: nn.Module, config: TrainConfig) -> torch.optim.Optimizer:
    # L2 on the weight matrices only (input, recurrent, dense); biases and
    # layer-norm scale/offset are 1-D and left free.
    decay = [p for p in model.parameters() if p.dim() >= 2]
    free = [p for p in model.parameters() if p.dim() < 2]
    groups = [
        {"params": decay, "weight_decay": config.l2_regularisation},
        {"params": free, "weight_decay": 0.0},
    ]
    lr = config.lr_initial
    if config.optimiser == "adam":
        # Thesis eq. 2.40 with MATLAB's defaults, which are also PyTorch's
        return torch.optim.Adam(groups, lr=lr, betas=(0.9, 0.999), eps=1e-8)
    if config.optimiser == "rmsprop":
        # MATLAB's squared-gradient decay factor is 0.9 (PyTorch's default alpha is 0.99)
        return torch.optim.RMSprop(groups, lr=lr, alpha=0.9, eps=1e-8)
    return torch.optim.SGD(groups, lr=lr, momentum=config.momentum)


def _clip_gradients(params: list[nn.Parameter], config: TrainConfig) -> None:
    if config.grad_clip_norm is None:
        return
    if config.grad_clip_mode == "global":
        torch.nn.utils.clip_grad_norm_(params, config.grad_clip_norm)
        return
    # MATLAB "l2norm": each learnable tensor whose gradient norm exceeds the
    # threshold is rescaled to the threshold on its own. One fused call over
    # all tensors instead of clip_grad_norm_ per tensor (its Python overhead
    # was 5-9 % of an epoch); the arithmetic is clip_grad_norm_'s on a single
    # tensor: the norm of one norm, coefficient max / (norm + 1e-6) capped at 1.
    grads = [p.grad for p in params if p.grad is not None]
    if not grads:
        return
    norms = torch.stack(torch._foreach_norm(grads, 2.0))
    norms = torch.linalg.vector_norm(norms[:, None], 2.0, dim=1)
    coefs = torch.clamp(config.grad_clip_norm / (norms + 1e-6), max=1.0)
    torch._foreach_mul_(grads, list(coefs.unbind()))


def _loss_fn(kind: str) -> nn.Module:
    # Supervisor: binary cross-entropy, thesis eq. 2.25 (sigmoid inside, for
    # numerical safety). Estimator: mean squared error, thesis eq. 2.23.
    return nn.BCEWithLogitsLoss() if kind == "supervisor" else nn.MSELoss()


def _kind_of(model: nn.Module) -> str:
    if isinstance(model, SupervisorNet):
        return "supervisor"
    if isinstance(model, EstimatorNet):
        return "estimator"
    raise ConfigError(f"fit: expected a SupervisorNet or EstimatorNet, got {type(model).__name__}")


def _batches(n: int, batch_size: int, order: torch.Tensor | None = None) -> Iterable[torch.Tensor | slice]:
    for start in range(0, n, batch_size):
        yield slice(start, start + batch_size) if order is None else order[start : start + batch_size]


@torch.no_grad()
def _forward_all(model: nn.Module, x: torch.Tensor, batch_size: int) -> torch.Tensor:
    was_training = model.training
    model.eval()
    try:
        return torch.cat([model(x[b]) for b in _batches(x.shape[0], batch_size)])
    finally:
        model.train(was_training)


def predict(model: nn.Module, x: np.ndarray, batch_size: int = 256) -> np.ndarray:
    """Network output in evaluation mode.

    Supervisor: P(reliable) per step, (n_sequences, n_steps). Estimator: the
    normalised mass, (n_sequences,); apply the label normaliser's
    ``inverse`` for kilograms.
    """
    kind = _kind_of(model)
    xt = _as_inputs("x", x, model.config.n_inputs)
    out = _forward_all(model, xt, batch_size)
    if kind == "supervisor":
        out = torch.sigmoid(out)
    return out.numpy().astype(np.float64)


def _metrics_from_outputs(
    kind: str, out: torch.Tensor, y: torch.Tensor, label_scaler: MinMaxNormaliser | None
) -> dict[str, float]:
    loss = float(_loss_fn(kind)(out, y))
    if kind == "supervisor":
        bm = M.binary_metrics(y.numpy(), torch.sigmoid(out).numpy())
        return {"loss": loss, "accuracy": bm["accuracy"], "precision": bm["precision"], "recall": bm["recall"]}
    res = {"loss": loss}
    if label_scaler is not None:
        m_true_kg = label_scaler.inverse(y.numpy().astype(np.float64))
        m_pred_kg = label_scaler.inverse(out.numpy().astype(np.float64))
        res["mape_pct"] = M.mean_abs_pct_error(m_true_kg, m_pred_kg)
        res["max_ape_pct"] = M.max_abs_pct_error(m_true_kg, m_pred_kg)
    return res


def evaluate(
    model: nn.Module,
    x: np.ndarray,
    y: np.ndarray,
    *,
    label_scaler: MinMaxNormaliser | None = None,
    batch_size: int = 256,
) -> dict[str, float]:
    """Loss and metrics on one data set in evaluation mode.

    Supervisor: loss (BCE), accuracy, precision, recall (thesis 2.29-2.30).
    Estimator: loss (MSE on the normalised mass) and, given the label
    normaliser, mape_pct and max_ape_pct on the mass in kg.
    """
    kind = _kind_of(model)
    xt = _as_inputs("x", x, model.config.n_inputs)
    yt = _as_labels(kind, "y", y, xt)
    return _metrics_from_outputs(kind, _forward_all(model, xt, batch_size), yt, label_scaler)


# ---------------------------------------------------------------------------
# The loop
# ---------------------------------------------------------------------------


def fit(
    model: nn.Module,
    x_train: np.ndarray,
    y_train: np.ndarray,
    x_val: np.ndarray,
    y_val: np.ndarray,
    config: TrainConfig,
    *,
    label_scaler: MinMaxNormaliser | None = None,
    on_epoch: EpochCallback | None = None,
) -> TrainResult:
    """Train ``model`` (a SupervisorNet or EstimatorNet) in place.

    ``x_*``: normalised inputs (n_sequences, n_steps, n_inputs). ``y_*``:
    supervisor 0/1 labels (n_sequences, n_steps); estimator normalised mass
    (n_sequences,). ``label_scaler``: the estimator's label normaliser, for
    the percentage errors in kg. ``on_epoch(epoch, metrics)`` is called after
    every epoch with the record also stored in the history.

    Returns the model with the best-validation-loss weights restored (of the
    moving average when ``config.ema_decay`` is set), in evaluation mode.
    """
    kind = _kind_of(model)
    if not isinstance(config, TrainConfig):
        raise ConfigError(f"fit: expected a TrainConfig, got {type(config).__name__}")
    if kind == "supervisor" and label_scaler is not None:
        raise ConfigError("fit: label_scaler applies to the estimator only")

    # Denormals first (DESIGN section 8); returns False where unsupported.
    torch.set_flush_denormal(True)
    if config.n_threads is not None:
        torch.set_num_threads(config.n_threads)

    n_inputs = model.config.n_inputs
    xt = _as_inputs("x_train", x_train, n_inputs)
    yt = _as_labels(kind, "y_train", y_train, xt)
    xv = _as_inputs("x_val", x_val, n_inputs)
    yv = _as_labels(kind, "y_val", y_val, xv)

    _, dropout_seed, shuffle_seed = _derived_seeds(config.seed)
    torch.manual_seed(dropout_seed)
    shuffle_gen = torch.Generator().manual_seed(shuffle_seed)

    optimiser = _make_optimiser(model, config)
    loss_fn = _loss_fn(kind)
    params = [p for p in model.parameters() if p.requires_grad]
    n_train = xt.shape[0]
    # the network that is validated and kept: the trained one, or the moving average of its weights
    # (W_ema <- decay W_ema + (1 - decay) W after every step, W_ema = W at the first)
    averaged = None
    if config.ema_decay is not None:
        averaged = swa_utils.AveragedModel(model, multi_avg_fn=swa_utils.get_ema_multi_avg_fn(config.ema_decay))
    kept = model if averaged is None else averaged.module

    history = History()
    best_state = copy.deepcopy(model.state_dict())
    best_val_loss = math.inf
    best_epoch = 0
    stop_reason = "max_epochs"

    bar = tqdm(
        range(1, config.max_epochs + 1), desc=f"train {kind}", unit="epoch", disable=not config.progress, leave=False
    )
    for epoch in bar:
        t0 = time.perf_counter()
        lr = lr_at_epoch(config, epoch)
        for group in optimiser.param_groups:
            group["lr"] = lr

        model.train()
        loss_sum = 0.0
        hit_sum = 0.0  # supervisor: correct steps; estimator: sum of abs % errors
        order = torch.randperm(n_train, generator=shuffle_gen)
        for idx in _batches(n_train, config.batch_size, order):
            xb, yb = xt[idx], yt[idx]
            optimiser.zero_grad(set_to_none=True)
            out = model(xb)
            loss = loss_fn(out, yb)
            loss.backward()
            _clip_gradients(params, config)
            optimiser.step()
            if averaged is not None:
                averaged.update_parameters(model)
            loss_sum += float(loss.detach()) * xb.shape[0]
            with torch.no_grad():
                if kind == "supervisor":
                    # logit >= 0  <=>  sigmoid >= 0.5 (thesis 2.2.2)
                    hit_sum += float(((out >= 0.0) == (yb >= 0.5)).float().mean()) * xb.shape[0]
                elif label_scaler is not None:
                    m_true_kg = label_scaler.inverse(yb.numpy().astype(np.float64))
                    m_pred_kg = label_scaler.inverse(out.detach().numpy().astype(np.float64))
                    hit_sum += float(M.abs_pct_error(m_true_kg, m_pred_kg).sum())

        train_loss = loss_sum / n_train
        val = _metrics_from_outputs(kind, _forward_all(kept, xv, config.batch_size), yv, label_scaler)
        record: dict[str, float] = {"epoch": float(epoch), "lr": lr, "train_loss": train_loss, "val_loss": val["loss"]}
        if kind == "supervisor":
            record["train_accuracy"] = hit_sum / n_train
            record["val_accuracy"] = val["accuracy"]
            record["val_precision"] = val["precision"]
            record["val_recall"] = val["recall"]
        elif label_scaler is not None:
            record["train_mape_pct"] = hit_sum / n_train
            record["val_mape_pct"] = val["mape_pct"]
            record["val_max_ape_pct"] = val["max_ape_pct"]

        if not (math.isfinite(train_loss) and math.isfinite(val["loss"])):
            stop_reason = "non_finite_loss"
        elif val["loss"] < best_val_loss:
            best_val_loss = val["loss"]
            best_epoch = epoch
            best_state = copy.deepcopy(kept.state_dict())
        record["best_epoch"] = float(best_epoch)
        record["epoch_s"] = time.perf_counter() - t0
        history.records.append(record)
        if on_epoch is not None:
            on_epoch(epoch, dict(record))
        bar.set_postfix(train_loss=f"{train_loss:.4g}", val_loss=f"{val['loss']:.4g}", best=best_epoch)

        if stop_reason == "non_finite_loss":
            break
        if config.patience_epochs is not None and epoch - best_epoch >= config.patience_epochs:
            stop_reason = "early_stopping"
            break
    bar.close()

    # Table 5.1 "output network: best-validation-loss": keep the weights of
    # the epoch with the lowest validation loss, drop the rest.
    model.load_state_dict(best_state)
    model.eval()
    return TrainResult(model, history, best_epoch, best_val_loss, stop_reason)


def _build(cls: type[nn.Module], net: NetConfig, config: TrainConfig) -> nn.Module:
    init_seed, _, _ = _derived_seeds(config.seed)
    torch.manual_seed(init_seed)
    return cls(net)


def train_supervisor(
    x_train: np.ndarray,
    y_train: np.ndarray,
    x_val: np.ndarray,
    y_val: np.ndarray,
    *,
    net: NetConfig = SUPERVISOR_NET,
    config: TrainConfig = TrainConfig(),
    on_epoch: EpochCallback | None = None,
) -> TrainResult:
    """Build a :class:`SupervisorNet` from ``net`` with the config's seed and :func:`fit` it."""
    if not isinstance(config, TrainConfig):
        raise ConfigError(f"train_supervisor: expected a TrainConfig, got {type(config).__name__}")
    model = _build(SupervisorNet, net, config)
    return fit(model, x_train, y_train, x_val, y_val, config, on_epoch=on_epoch)


def train_estimator(
    x_train: np.ndarray,
    y_train: np.ndarray,
    x_val: np.ndarray,
    y_val: np.ndarray,
    *,
    net: NetConfig = ESTIMATOR_NET,
    config: TrainConfig = TrainConfig(),
    label_scaler: MinMaxNormaliser | None = None,
    on_epoch: EpochCallback | None = None,
) -> TrainResult:
    """Build an :class:`EstimatorNet` from ``net`` with the config's seed and :func:`fit` it."""
    if not isinstance(config, TrainConfig):
        raise ConfigError(f"train_estimator: expected a TrainConfig, got {type(config).__name__}")
    model = _build(EstimatorNet, net, config)
    return fit(model, x_train, y_train, x_val, y_val, config, label_scaler=label_scaler, on_epoch=on_epoch)
