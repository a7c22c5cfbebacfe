"""Checkpoints of trained networks: tensors plus plain metadata, loaded without running code.

A checkpoint is one dict, written with ``torch.save``::

    format, format_version      "hdvmass.checkpoint", 1
    kind                        "supervisor" or "estimator"
    vehicle                     vehicle name the network was trained for
    feature_names               input columns, in network order
    net_config                  NetConfig.to_dict()
    input_normaliser            MinMaxNormaliser.to_dict() or None
    label_normaliser            MinMaxNormaliser.to_dict() or None (estimator)
    torch_version               str(torch.__version__) of the writer
    extra                       plain metadata (train config, metrics, ...)
    state_dict                  parameter name -> tensor

Everything but the tensors is str/int/float/bool/None/list/dict, so
:func:`load_checkpoint` can use ``torch.load(weights_only=True)``: a file
that smuggles in any other object is refused before any of it runs.

Loading checks, and refuses with a message naming the mismatch:

* the file's structure (keys, format, types) and its internal consistency
  (feature names vs. ``n_inputs``, state-dict names and shapes vs. the net
  the config describes): :class:`~hdvmass.errors.DataError`;
* what the caller expects (kind, vehicle, input feature names):
  :class:`~hdvmass.errors.ConfigError`, since the configuration points at
  the wrong model.

``save_checkpoint``/``load_checkpoint`` take a path or a binary file object;
the pure halves are :func:`checkpoint_to_dict` and :func:`checkpoint_from_dict`.
"""

from __future__ import annotations

import os
import pickle
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import IO, Any

import numpy as np
import torch
from torch import nn

from hdvmass.errors import ConfigError, DataError, HdvmassError
from hdvmass.learning.models import NET_CLASSES, NetConfig
from hdvmass.learning.normalise import MinMaxNormaliser

__all__ = [
    "FORMAT",
    "FORMAT_VERSION",
    "Checkpoint",
    "checkpoint_from_dict",
    "checkpoint_to_dict",
    "load_checkpoint",
    "read_checkpoint_dict",
    "save_checkpoint",
]

FORMAT = "hdvmass.checkpoint"
FORMAT_VERSION = 1
_REQUIRED = (
    "format",
    "format_version",
    "kind",
    "vehicle",
    "feature_names",
    "net_config",
    "input_normaliser",
    "label_normaliser",
    "torch_version",
    "extra",
    "state_dict",
)


@dataclass
class Checkpoint:
    """A loaded (or about to be saved) network with everything needed to use it."""

    model: nn.Module
    kind: str
    vehicle: str
    feature_names: tuple[str, ...]
    input_normaliser: MinMaxNormaliser | None = None
    label_normaliser: MinMaxNormaliser | None = None
    extra: dict[str, Any] = field(default_factory=dict)
    torch_version: str = ""

    @property
    def net_config(self) -> NetConfig:
        return self.model.config  # type: ignore[return-value]


def _plain(value: Any, where: str) -> Any:
    """A copy of ``value`` made of what the weights-only unpickler rebuilds.

    NumPy scalars (a metric computed with NumPy is one) become Python
    numbers: pickled as NumPy objects they would make the file unloadable
    with ``weights_only=True``. Anything else non-plain is refused.
    """
    if isinstance(value, np.generic):
        value = value.item()
    if value is None or type(value) in (bool, int, float, str):
        return value
    if isinstance(value, (list, tuple)):
        return [_plain(v, f"{where}[{i}]") for i, v in enumerate(value)]
    if isinstance(value, dict):
        out = {}
        for k, v in value.items():
            if not isinstance(k, str):
                raise ConfigError(f"checkpoint metadata {where}: keys must be strings, got {k!r}")
            out[str(k)] = _plain(v, f"{where}.{k}")
        return out
    raise ConfigError(
        f"checkpoint metadata {where} = {value!r:.80}: only str, int, float, bool, None, list and dict are allowed"
    )


def _kind_of(model: nn.Module) -> str:
    for kind, cls in NET_CLASSES.items():
        if type(model) is cls:
            return kind
    raise ConfigError(f"checkpoint: expected a SupervisorNet or EstimatorNet, got {type(model).__name__}")


def checkpoint_to_dict(
    model: nn.Module,
    *,
    vehicle: str,
    feature_names: Sequence[str],
    input_normaliser: MinMaxNormaliser | None = None,
    label_normaliser: MinMaxNormaliser | None = None,
    extra: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """The dict :func:`save_checkpoint` writes; ``kind`` and net config come from ``model``."""
    kind = _kind_of(model)
    config: NetConfig = model.config  # type: ignore[assignment]
    names = [str(n) for n in feature_names]
    if len(names) != config.n_inputs:
        raise ConfigError(f"checkpoint: {len(names)} feature names {names} for a network with {config.n_inputs} inputs")
    if len(set(names)) != len(names):
        raise ConfigError(f"checkpoint: feature names {names} contain duplicates")
    if not isinstance(vehicle, str) or not vehicle:
        raise ConfigError(f"checkpoint: vehicle = {vehicle!r}: expected a non-empty name")
    if input_normaliser is not None and input_normaliser.n_features != config.n_inputs:
        raise ConfigError(
            f"checkpoint: input normaliser has {input_normaliser.n_features} features, the network {config.n_inputs}"
        )
    extra = _plain(dict(extra or {}), "extra")
    return {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "kind": kind,
        "vehicle": str(vehicle),
        "feature_names": names,
        "net_config": config.to_dict(),
        "input_normaliser": None if input_normaliser is None else input_normaliser.to_dict(),
        "label_normaliser": None if label_normaliser is None else label_normaliser.to_dict(),
        "torch_version": str(torch.__version__),
        "extra": extra,
        # detached CPU copies: the checkpoint must not alias the live model
        "state_dict": {k: v.detach().cpu().clone() for k, v in model.state_dict().items()},
    }


def _shape_mismatches(model: nn.Module, state: dict[str, Any]) -> list[str]:
    expected = {k: tuple(v.shape) for k, v in model.state_dict().items()}
    problems = []
    for k in sorted(set(expected) - set(state)):
        problems.append(f"missing {k} {expected[k]}")
    for k in sorted(set(state) - set(expected)):
        problems.append(f"unexpected {k}")
    for k in sorted(set(expected) & set(state)):
        v = state[k]
        if not isinstance(v, torch.Tensor):
            problems.append(f"{k} is a {type(v).__name__}, not a tensor")
        elif tuple(v.shape) != expected[k]:
            problems.append(f"{k} has shape {tuple(v.shape)}, the config needs {expected[k]}")
    return problems


def checkpoint_from_dict(
    data: Any,
    *,
    expected_kind: str,
    expected_vehicle: str,
    expected_feature_names: Sequence[str] | None = None,
    source: str = "checkpoint",
) -> Checkpoint:
    """Validate a loaded dict and rebuild the network from its config."""
    if expected_kind not in NET_CLASSES:
        allowed = ", ".join(map(repr, NET_CLASSES))
        raise ConfigError(f"expected_kind = {expected_kind!r} is invalid: must be one of {allowed}")
    if not isinstance(data, dict):
        raise DataError(f"{source}: expected a checkpoint dict, got {type(data).__name__}")
    if data.get("format") != FORMAT:
        raise DataError(f"{source}: not an hdvmass checkpoint (format = {data.get('format')!r}, expected {FORMAT!r})")
    if data.get("format_version") != FORMAT_VERSION:
        raise DataError(
            f"{source}: format_version = {data.get('format_version')!r}, this version reads {FORMAT_VERSION}"
        )
    missing = [k for k in _REQUIRED if k not in data]
    if missing:
        raise DataError(f"{source}: required key(s) {missing} missing")

    # What the caller expects: the configuration must point at the right model.
    kind = data["kind"]
    if kind != expected_kind:
        raise ConfigError(f"{source}: holds a network of kind {kind!r}, expected kind {expected_kind!r}")
    vehicle = data["vehicle"]
    if vehicle != expected_vehicle:
        raise ConfigError(f"{source}: trained for vehicle {vehicle!r}, expected {expected_vehicle!r}")
    names = data["feature_names"]
    if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
        raise DataError(f"{source}: feature_names must be a list of strings, got {names!r:.120}")
    if expected_feature_names is not None and list(expected_feature_names) != names:
        raise ConfigError(
            f"{source}: network inputs are {names}, expected {list(expected_feature_names)}"
            " (names and order must match)"
        )

    # Internal consistency of the file.
    try:
        config = NetConfig.from_dict(data["net_config"])
    except (ConfigError, TypeError) as exc:
        raise DataError(f"{source}: invalid net_config: {exc}") from None
    if len(names) != config.n_inputs:
        raise DataError(f"{source}: {len(names)} feature names for a network with n_inputs = {config.n_inputs}")
    try:
        in_norm = None if data["input_normaliser"] is None else MinMaxNormaliser.from_dict(data["input_normaliser"])
        label_norm = None if data["label_normaliser"] is None else MinMaxNormaliser.from_dict(data["label_normaliser"])
    except HdvmassError as exc:
        raise DataError(f"{source}: invalid normaliser: {exc}") from None
    if in_norm is not None and in_norm.n_features != config.n_inputs:
        raise DataError(f"{source}: input normaliser has {in_norm.n_features} features, n_inputs = {config.n_inputs}")

    state = data["state_dict"]
    if not isinstance(state, dict):
        raise DataError(f"{source}: state_dict must be a dict of tensors, got {type(state).__name__}")
    model = NET_CLASSES[kind](config)
    problems = _shape_mismatches(model, state)
    if problems:
        raise DataError(f"{source}: state_dict does not match net_config {config}: " + "; ".join(problems))
    bad = [k for k, v in state.items() if v.is_floating_point() and not bool(torch.isfinite(v).all())]
    if bad:
        raise DataError(f"{source}: non-finite weights in {bad}")
    model.load_state_dict(state, strict=True)
    model.eval()
    extra = data["extra"] if isinstance(data["extra"], dict) else {}
    return Checkpoint(
        model=model,
        kind=kind,
        vehicle=vehicle,
        feature_names=tuple(names),
        input_normaliser=in_norm,
        label_normaliser=label_norm,
        extra=extra,
        torch_version=str(data["torch_version"]),
    )


def save_checkpoint(
    target: str | os.PathLike[str] | IO[bytes],
    model: nn.Module,
    *,
    vehicle: str,
    feature_names: Sequence[str],
    input_normaliser: MinMaxNormaliser | None = None,
    label_normaliser: MinMaxNormaliser | None = None,
    extra: dict[str, Any] | None = None,
) -> None:
    """Write ``model`` and its metadata with ``torch.save`` to a path or binary file object."""
    data = checkpoint_to_dict(
        model,
        vehicle=vehicle,
        feature_names=feature_names,
        input_normaliser=input_normaliser,
        label_normaliser=label_normaliser,
        extra=extra,
    )
    torch.save(data, target)


# how a file torch.save wrote begins: a zip archive (the default since torch 1.6) or a bare pickle
_TORCH_MAGIC = (b"PK\x03\x04", b"\x80")
_STAGES = "expected a .pt file written by the train_supervisor or train_estimator stage"


def _unreadable(source: str | os.PathLike[str] | IO[bytes], exc: Exception) -> str:
    """Why torch.load failed, in the user's terms (torch's own advice, to load with weights_only=False,
    is the one thing a checkpoint of unknown origin must not get)."""
    head = b""
    if isinstance(source, (str, os.PathLike)):
        try:
            with open(source, "rb") as f:
                head = f.read(8)
        except OSError as os_exc:
            return f"could not read the checkpoint ({os_exc.strerror or type(os_exc).__name__})"
        if not head.startswith(_TORCH_MAGIC):
            return f"not a PyTorch checkpoint (the file begins {head!r}); {_STAGES}"
    if isinstance(exc, pickle.UnpicklingError) and "weights only" in str(exc).lower():
        # weights_only refuses any global it does not know: the file holds objects other than tensors and
        # plain data, and hdvmass never runs code from a checkpoint
        return "refused, the file holds more than tensors and plain data (loaded weights-only)"
    return f"a damaged or truncated checkpoint ({type(exc).__name__}); {_STAGES}"


def read_checkpoint_dict(source: str | os.PathLike[str] | IO[bytes]) -> Any:
    """What the file holds, read weights-only; unchecked (:func:`checkpoint_from_dict` checks it)."""
    label = os.fspath(source) if isinstance(source, (str, os.PathLike)) else "checkpoint"
    if isinstance(source, (str, os.PathLike)) and os.path.isdir(source):
        raise DataError(f"{label}: is a directory; expected a checkpoint file (.pt)")
    try:
        return torch.load(source, map_location="cpu", weights_only=True)
    except FileNotFoundError:
        raise DataError(f"{label}: checkpoint file not found") from None
    except Exception as exc:  # noqa: BLE001 - torch raises many kinds on a truncated or foreign file
        raise DataError(f"{label}: {_unreadable(source, exc)}") from None


def load_checkpoint(
    source: str | os.PathLike[str] | IO[bytes],
    *,
    expected_kind: str,
    expected_vehicle: str,
    expected_feature_names: Sequence[str] | None = None,
) -> Checkpoint:
    """Read a checkpoint with ``torch.load(weights_only=True)`` and rebuild the network.

    Raises DataError for a malformed or inconsistent file, ConfigError when
    kind, vehicle or input names differ from the expected ones.
    """
    label = os.fspath(source) if isinstance(source, (str, os.PathLike)) else "checkpoint"
    data = read_checkpoint_dict(source)
    return checkpoint_from_dict(
        data,
        expected_kind=expected_kind,
        expected_vehicle=expected_vehicle,
        expected_feature_names=expected_feature_names,
        source=label,
    )

