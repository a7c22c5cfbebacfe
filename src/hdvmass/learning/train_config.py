"""The hyper-parameters of one training (:class:`TrainConfig`) and the learning-rate schedule.

Torch-free, so that the settings checks (``hdvmass compose-params``) validate
a schedule without loading PyTorch; the training loop is
:mod:`hdvmass.learning.train`.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields
from typing import Any

from hdvmass.errors import ConfigError, reject_unknown_keys

__all__ = ["GRAD_CLIP_MODES", "OPTIMISERS", "TrainConfig", "lr_at_epoch"]

OPTIMISERS: tuple[str, ...] = ("adam", "rmsprop", "sgd")
GRAD_CLIP_MODES: tuple[str, ...] = ("per_parameter", "global")


def _bad(name: str, value: Any, allowed: str) -> ConfigError:
    return ConfigError(f"TrainConfig.{name} = {value!r} is invalid: must be {allowed}")


def _is_real(v: Any) -> bool:
    return not isinstance(v, bool) and isinstance(v, (int, float)) and math.isfinite(float(v))


def _is_int(v: Any) -> bool:
    return not isinstance(v, bool) and isinstance(v, int)


@dataclass(frozen=True)
class TrainConfig:
    """Hyper-parameters of one training; validated on construction.

    ``optimiser``: "adam", "rmsprop" or "sgd" (with ``momentum``);
    ``lr_initial``: initial learning rate; ``lr_drop_factor`` in (0, 1] and
    ``lr_drop_period_epochs``: the rate is multiplied by the factor every
    period (1.0 = constant rate); ``grad_clip_norm``: L2-norm threshold of the
    gradient (None = no clipping) applied per parameter tensor or globally
    (``grad_clip_mode``); ``l2_regularisation``: L2 penalty on the weight
    matrices (not biases or layer-norm parameters; MATLAB's default is 1e-4);
    ``batch_size``: sequences per mini-batch; ``max_epochs``;
    ``patience_epochs``: stop after this many epochs without a better
    validation loss (None = run all epochs); ``ema_decay``: per-step decay of
    the weights' moving average that is validated and kept (None = the raw
    weights, as the thesis); ``seed``; ``n_threads``: torch intra-op threads
    (None = leave as is); ``progress``: show a progress bar.
    """

    optimiser: str = "adam"
    lr_initial: float = 1e-3
    lr_drop_factor: float = 1.0
    lr_drop_period_epochs: int = 100
    momentum: float = 0.9
    grad_clip_norm: float | None = 1.0
    grad_clip_mode: str = "per_parameter"
    l2_regularisation: float = 0.0
    batch_size: int = 256
    max_epochs: int = 100
    patience_epochs: int | None = None
    ema_decay: float | None = None
    seed: int = 0
    n_threads: int | None = None
    progress: bool = True

    def __post_init__(self) -> None:
        if self.optimiser not in OPTIMISERS:
            raise _bad("optimiser", self.optimiser, f"one of {', '.join(map(repr, OPTIMISERS))}")
        if not _is_real(self.lr_initial) or self.lr_initial <= 0:
            raise _bad("lr_initial", self.lr_initial, "a finite number > 0")
        if not _is_real(self.lr_drop_factor) or not 0 < self.lr_drop_factor <= 1:
            raise _bad("lr_drop_factor", self.lr_drop_factor, "in (0, 1]")
        if not _is_int(self.lr_drop_period_epochs) or self.lr_drop_period_epochs < 1:
            raise _bad("lr_drop_period_epochs", self.lr_drop_period_epochs, "an integer >= 1")
        if not _is_real(self.momentum) or not 0 <= self.momentum < 1:
            raise _bad("momentum", self.momentum, "in [0, 1)")
        if self.grad_clip_norm is not None and (not _is_real(self.grad_clip_norm) or self.grad_clip_norm <= 0):
            raise _bad("grad_clip_norm", self.grad_clip_norm, "a finite number > 0, or null for no clipping")
        if self.grad_clip_mode not in GRAD_CLIP_MODES:
            raise _bad("grad_clip_mode", self.grad_clip_mode, f"one of {', '.join(map(repr, GRAD_CLIP_MODES))}")
        if not _is_real(self.l2_regularisation) or self.l2_regularisation < 0:
            raise _bad("l2_regularisation", self.l2_regularisation, "a finite number >= 0")
        if not _is_int(self.batch_size) or self.batch_size < 1:
            raise _bad("batch_size", self.batch_size, "an integer >= 1")
        if not _is_int(self.max_epochs) or self.max_epochs < 1:
            raise _bad("max_epochs", self.max_epochs, "an integer >= 1")
        if self.patience_epochs is not None and (not _is_int(self.patience_epochs) or self.patience_epochs < 1):
            raise _bad("patience_epochs", self.patience_epochs, "an integer >= 1, or null for no early stopping")
        if self.ema_decay is not None and (not _is_real(self.ema_decay) or not 0 < self.ema_decay < 1):
            raise _bad("ema_decay", self.ema_decay, "in (0, 1), or null for the raw weights")
        if not _is_int(self.seed) or self.seed < 0:
            raise _bad("seed", self.seed, "a non-negative integer")
        if self.n_threads is not None and (not _is_int(self.n_threads) or self.n_threads < 1):
            raise _bad("n_threads", self.n_threads, "an integer >= 1, or null to keep torch's default")
        if not isinstance(self.progress, bool):
            raise _bad("progress", self.progress, "true or false")
        for name in ("lr_initial", "lr_drop_factor", "momentum", "l2_regularisation"):
            object.__setattr__(self, name, float(getattr(self, name)))
        for name in ("grad_clip_norm", "ema_decay"):
            if getattr(self, name) is not None:
                object.__setattr__(self, name, float(getattr(self, name)))

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> TrainConfig:
        if not isinstance(data, dict):
            raise ConfigError(f"TrainConfig: expected a mapping, got {type(data).__name__}")
        reject_unknown_keys("TrainConfig", data, (f.name for f in fields(cls)))
        return cls(**data)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def lr_at_epoch(config: TrainConfig, epoch: int) -> float:
    """Learning rate of epoch ``epoch`` (1-based), piecewise constant.

    MATLAB's piecewise schedule, used by the thesis: the rate is multiplied
    by the drop factor every time ``lr_drop_period_epochs`` epochs have
    passed, i.e. lr(e) = lr_0 * factor ** floor((e - 1) / period). With
    period 100 and factor 0.99 (thesis 4.2) epochs 1-100 use lr_0 and
    epochs 101-200 use 0.99 lr_0.
    """
    if epoch < 1:
        raise ValueError(f"epoch = {epoch}: epochs are numbered from 1")
    return config.lr_initial * config.lr_drop_factor ** ((epoch - 1) // config.lr_drop_period_epochs)
