"""Learned supervisor and mass estimator (thesis chapters 4.2 and 5): the pure core.

Arrays and typed configs in, networks and histories out; files and MLflow
stay at the edges (:mod:`hdvmass.io.tracking`, the stages). Modules:

* :mod:`~hdvmass.learning.models`     SupervisorNet, EstimatorNet, NetConfig, parameter counts
* :mod:`~hdvmass.learning.normalise`  MinMaxNormaliser
* :mod:`~hdvmass.learning.train`      TrainConfig, fit, train_supervisor, train_estimator
* :mod:`~hdvmass.learning.metrics`    accuracy/precision/recall, mass percentage errors
* :mod:`~hdvmass.learning.checkpoint` save/load with weights-only loading and refusals
"""

from __future__ import annotations

import importlib
from typing import Any

# name -> submodule. Resolved on first use (PEP 562), so that importing a torch-free submodule such as
# ``hdvmass.learning.metrics`` does not import torch with the package: the RLS sensor, the CLI's RLS path
# and the settings checks never load it.
_SOURCES = {
    "Checkpoint": "checkpoint", "load_checkpoint": "checkpoint", "save_checkpoint": "checkpoint",
    "ESTIMATOR_NET": "net_config", "SUPERVISOR_NET": "net_config", "EstimatorNet": "models", "NetConfig": "net_config",
    "SupervisorNet": "models", "build_net": "models", "parameter_count_thesis": "models",
    "parameter_count_torch": "models", "torch_extra_bias_count": "models",
    "MinMaxNormaliser": "normalise",
    "History": "train", "TrainConfig": "train_config", "TrainResult": "train", "evaluate": "train", "fit": "train",
    "lr_at_epoch": "train_config", "predict": "train", "train_estimator": "train", "train_supervisor": "train",
}


def __getattr__(name: str) -> Any:
    if name not in _SOURCES:
        raise AttributeError(f"module 'hdvmass.learning' has no attribute {name!r}")
    value = getattr(importlib.import_module(f"hdvmass.learning.{_SOURCES[name]}"), name)
    globals()[name] = value
    return value


__all__ = sorted(_SOURCES)
