"""Typed configuration of the mass-estimator trainings (thesis 5.1, 5.5, tables 5.1, 5.3, 5.4).

``params['train_estimator']`` (composed from ``conf/``) holds the settings
shared by every network and one flat block per vehicle::

    train_estimator:
      seed, n_threads, n_jobs, networks, experiment, progress
      truck: {cell, hidden_units, n_layers, dropout, layer_norm,      # NetConfig
              sequence_s, rate_hz,                                   # data
              optimiser, lr_initial, lr_drop_factor, ...}            # TrainConfig
      bus:   {... the same keys ...}

A block is flat on purpose: one override names one key
(``train_estimator.bus.cell=gru``), whether it changes the network, the
data or the optimiser. :func:`estimator_specs` turns the blocks into one
:class:`EstimatorSpec` per network: N<i> for every truck mass range
R_i = [6.8, 6.8 + i] t of the data (thesis 5.3) and ``bus`` (thesis 5.5).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields
from typing import Any

from hdvmass.errors import ConfigError, reject_unknown_keys
from hdvmass.learning.estimator_data import INPUT_SCALINGS, steps_per_window
from hdvmass.learning.net_config import NetConfig
from hdvmass.learning.train_config import TrainConfig

__all__ = [
    "BUS_NETWORK",
    "DATA_KEYS",
    "EstimatorSpec",
    "GLOBAL_KEYS",
    "estimator_specs",
    "network_names",
    "spec_from_block",
    "truck_network_name",
]

BUS_NETWORK = "bus"
# Keys of a vehicle block that are neither NetConfig nor TrainConfig fields.
DATA_KEYS: tuple[str, ...] = ("sequence_s", "rate_hz", "input_scaling")
# Shared keys: TrainConfig fields set once for all networks, and the stage's own.
_SHARED_TRAIN_KEYS = ("seed", "n_threads", "progress")
GLOBAL_KEYS: tuple[str, ...] = (*_SHARED_TRAIN_KEYS, "n_jobs", "networks", "experiment", "truck", "bus",
                                "calibration")

_NET_KEYS = tuple(f.name for f in fields(NetConfig) if f.name != "n_inputs")
_TRAIN_KEYS = tuple(f.name for f in fields(TrainConfig) if f.name not in _SHARED_TRAIN_KEYS)


def truck_network_name(range_t: int) -> str:
    """N<i> for the mass range R_i = [6.8, 6.8 + i] t (thesis 5.3)."""
    return f"N{int(range_t)}"


@dataclass(frozen=True)
class EstimatorSpec:
    """Everything one training needs: which data, which network, which schedule."""

    name: str                      # "N1".."N4" or "bus"
    vehicle: str                   # vehicle key of conf/vehicle: "truck" or "city_bus"
    dataset: str                   # prepared dataset: "estimator_R<i>" or "bus_train"
    features: tuple[str, ...]      # network inputs, in order
    net: NetConfig
    train: TrainConfig
    sequence_s: float              # window length the network sees
    rate_hz: float                 # sampling rate of the windows
    input_scaling: str = "standard"  # standard | minmax_symmetric | minmax (estimator_data.input_scaler)

    @property
    def block(self) -> str:
        """The configuration block the spec came from: train_estimator.truck or .bus."""
        return "bus" if self.name == BUS_NETWORK else "truck"

    def __post_init__(self) -> None:
        where = f"train_estimator.{self.block}"
        for key in ("sequence_s", "rate_hz"):
            v = getattr(self, key)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not v > 0:
                raise ConfigError(f"{where}.{key} = {v!r} is invalid: must be a number > 0")
            object.__setattr__(self, key, float(v))
        if self.input_scaling not in INPUT_SCALINGS:
            raise ConfigError(f"{where}.input_scaling = {self.input_scaling!r} is invalid:"
                              f" must be one of {', '.join(INPUT_SCALINGS)}")
        if self.net.n_inputs != len(self.features):
            raise ConfigError(f"{self.name}: {len(self.features)} features for a network with {self.net.n_inputs} inputs")

    @property
    def n_steps(self) -> int:
        """Samples per window: sequence length x rate (e.g. 10 s x 10 Hz = 100)."""
        try:
            return steps_per_window(self.sequence_s, self.rate_hz)
        except ConfigError as exc:
            raise ConfigError(f"train_estimator.{self.block}: {exc}") from None

    def to_params(self) -> dict[str, Any]:
        """Plain nested dict for MLflow parameters and checkpoint metadata."""
        return {
            "name": self.name,
            "vehicle": self.vehicle,
            "dataset": self.dataset,
            "features": list(self.features),
            "sequence_s": self.sequence_s,
            "rate_hz": self.rate_hz,
            "input_scaling": self.input_scaling,
            "net": self.net.to_dict(),
            "train": self.train.to_dict(),
        }


def _mapping(value: Any, where: str) -> Mapping[str, Any]:
    if not isinstance(value, Mapping):
        raise ConfigError(f"{where}: expected a mapping, got {type(value).__name__}")
    return value


def _named(exc: ConfigError, where: str) -> ConfigError:
    """The dataclass's error ("TrainConfig.n_threads = 0 is invalid ...") under the key the user writes:
    ``where.key`` for a block's key, the stage's ``train_estimator.key`` for a shared one."""
    msg = str(exc)
    for cls in ("NetConfig.", "TrainConfig."):
        if msg.startswith(cls):
            rest = msg[len(cls):]
            key = rest.split(" ", 1)[0]
            owner = where.rsplit(".", 1)[0] if key in _SHARED_TRAIN_KEYS else where
            return ConfigError(f"{owner}.{rest}")
    return ConfigError(f"{where}: {msg}")


def spec_from_block(
    name: str,
    vehicle: str,
    dataset: str,
    features: Sequence[str],
    block: Mapping[str, Any],
    shared: Mapping[str, Any],
    where: str,
) -> EstimatorSpec:
    """One spec from a flat vehicle block (``where`` names it in errors, e.g. ``train_estimator.bus``)."""
    block = _mapping(block, where)
    reject_unknown_keys(where, block, set(_NET_KEYS) | set(_TRAIN_KEYS) | set(DATA_KEYS))
    missing = [k for k in ("sequence_s", "rate_hz") if k not in block]
    if missing:
        raise ConfigError(f"{where}: required key(s) {missing} missing")
    net_kw = {k: block[k] for k in _NET_KEYS if k in block}
    train_kw = {k: block[k] for k in _TRAIN_KEYS if k in block}
    train_kw.update({k: shared[k] for k in _SHARED_TRAIN_KEYS if k in shared})
    try:
        net = NetConfig(**net_kw, n_inputs=len(features))
        train = TrainConfig(**train_kw)
    except ConfigError as exc:
        raise _named(exc, where) from None
    return EstimatorSpec(
        name=name,
        vehicle=vehicle,
        dataset=dataset,
        features=tuple(str(f) for f in features),
        net=net,
        train=train,
        sequence_s=block["sequence_s"],
        rate_hz=block["rate_hz"],
        input_scaling=str(block.get("input_scaling", "standard")),
    )


def network_names(params: Mapping[str, Any]) -> list[str]:
    """Networks of the composed configuration, in training order (N<i> ascending, then bus)."""
    te = _mapping(params.get("train_estimator"), "params.train_estimator")
    try:
        ranges = params["datasets"]["estimator"]["ranges_t"]
    except (KeyError, TypeError):
        raise ConfigError("params: datasets.estimator.ranges_t is missing (which truck networks to train)") from None
    available = [truck_network_name(r) for r in sorted(int(r) for r in ranges)] + [BUS_NETWORK]
    chosen = te.get("networks")
    if chosen is None:
        return available
    if isinstance(chosen, str) or not isinstance(chosen, Sequence) or not chosen:
        raise ConfigError(f"train_estimator.networks = {chosen!r}: expected null (all) or a non-empty list")
    bad = [str(c) for c in chosen if str(c) not in available]
    if bad:
        raise ConfigError(f"train_estimator.networks: {bad} not in this profile's networks {available}")
    return [n for n in available if n in {str(c) for c in chosen}]


def estimator_specs(params: Mapping[str, Any]) -> list[EstimatorSpec]:
    """One spec per network to train, validated before any data is read."""
    te = _mapping(params.get("train_estimator"), "params.train_estimator")
    reject_unknown_keys("train_estimator", te, GLOBAL_KEYS)
    pp = _mapping(params.get("preprocess"), "params.preprocess")
    specs = []
    for name in network_names(params):
        if name == BUS_NETWORK:
            # Thesis 5.5: torque, engine speed, acceleration, speed, brake, elevation, wind
            specs.append(spec_from_block(name, "city_bus", "bus_train", pp["bus"]["features"], te.get("bus"), te,
                                         "train_estimator.bus"))
        else:
            # Thesis 5.1: speed, acceleration, torque, engine speed, pedal; one network per R_i
            specs.append(spec_from_block(name, "truck", f"estimator_R{name[1:]}", pp["truck"]["features"],
                                         te.get("truck"), te, "train_estimator.truck"))
    return specs
