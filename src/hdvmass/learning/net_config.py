"""The architecture of a recurrent network (:class:`NetConfig`) and the thesis's defaults.

Torch-free, so that the settings checks (``hdvmass compose-params``) and the
stage options validate a network without loading PyTorch; the networks
themselves are built from it in :mod:`hdvmass.learning.models`.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields
from typing import Any

from hdvmass.errors import ConfigError, reject_unknown_keys

__all__ = ["CELLS", "ESTIMATOR_NET", "GATES_PER_CELL", "N_OUTPUTS", "NetConfig", "SUPERVISOR_NET"]

# Number of gate blocks of each cell (thesis 2.1.3.2 and 2.2.9): an LSTM has
# input, forget, cell candidate and output; a GRU has reset, update and candidate.
GATES_PER_CELL: dict[str, int] = {"lstm": 4, "gru": 3}
CELLS: tuple[str, ...] = tuple(GATES_PER_CELL)

# Both networks have one output: the reliability logit per step, or the mass.
N_OUTPUTS = 1


def _bad(name: str, value: Any, allowed: str) -> ConfigError:
    return ConfigError(f"NetConfig.{name} = {value!r} is invalid: must be {allowed}")


def _check_int(name: str, value: Any, minimum: int) -> int:
    # bool is an int subclass; `layers: true` in YAML is a typo, not 1
    if isinstance(value, bool) or not isinstance(value, int):
        raise _bad(name, value, f"an integer >= {minimum}")
    if value < minimum:
        raise _bad(name, value, f"an integer >= {minimum}")
    return value


@dataclass(frozen=True)
class NetConfig:
    """Architecture of one recurrent network; validated on construction.

    ``cell``: "lstm" or "gru"; ``hidden_units``: cells per layer (the thesis's
    n); ``n_layers``: stacked recurrent layers; ``dropout``: probability in
    [0, 1) after the first layer (and between further layers when
    ``n_layers > 2``); ``layer_norm``: layer normalisation after layer 1;
    ``n_inputs``: features per step.
    """

    cell: str = "lstm"
    hidden_units: int = 16
    n_layers: int = 2
    dropout: float = 0.5
    layer_norm: bool = True
    n_inputs: int = 5

    def __post_init__(self) -> None:
        if self.cell not in GATES_PER_CELL:
            raise _bad("cell", self.cell, f"one of {', '.join(repr(c) for c in CELLS)}")
        _check_int("hidden_units", self.hidden_units, 1)
        _check_int("n_layers", self.n_layers, 1)
        _check_int("n_inputs", self.n_inputs, 1)
        if not isinstance(self.layer_norm, bool):
            raise _bad("layer_norm", self.layer_norm, "true or false")
        d = self.dropout
        if isinstance(d, bool) or not isinstance(d, (int, float)) or not (0.0 <= float(d) < 1.0):
            raise _bad("dropout", d, "a probability in [0, 1)")
        object.__setattr__(self, "dropout", float(d))

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> NetConfig:
        """Build from a plain mapping (Hydra/params.yaml, checkpoint metadata)."""
        if not isinstance(data, dict):
            raise ConfigError(f"NetConfig: expected a mapping, got {type(data).__name__}")
        reject_unknown_keys("NetConfig", data, (f.name for f in fields(cls)))
        return cls(**data)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


# Thesis defaults. Supervisor, thesis 4.2: 2 x 8 LSTM, layer norm after
# layer 1, dropout 0.2, inputs speed, engine speed, engine torque,
# acceleration, RLS mass. Estimator, thesis 5.1 / table 5.1: 2 x 16 LSTM,
# dropout 50 %, inputs speed, acceleration, engine torque, engine speed, pedal.
SUPERVISOR_NET = NetConfig(cell="lstm", hidden_units=8, n_layers=2, dropout=0.2, layer_norm=True, n_inputs=5)
ESTIMATOR_NET = NetConfig(cell="lstm", hidden_units=16, n_layers=2, dropout=0.5, layer_norm=True, n_inputs=5)
