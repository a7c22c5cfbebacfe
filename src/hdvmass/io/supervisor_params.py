"""The ``supervisor`` section of ``params.yaml``, checked (the ``train_supervisor`` stage's settings).

Torch-free, so that ``hdvmass compose-params`` checks it without loading
PyTorch; the stage itself is :mod:`hdvmass.io.train_supervisor`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from hdvmass.errors import ConfigError, require_number
from hdvmass.learning.net_config import NetConfig
from hdvmass.learning.train_config import TrainConfig

__all__ = ["average_reliable_s", "supervisor_settings"]


def supervisor_settings(sp: Any) -> dict[str, Any]:
    """``params['supervisor']``, every value checked before any data is read or any variant trains."""
    if not isinstance(sp, dict):
        raise ConfigError("params: required key 'supervisor' is missing")
    missing = [k for k in ("rate_hz", "net", "train", "target_precision", "start_mass_kg", "unseen_dataset",
                           "wltc_dataset", "variants") if k not in sp]
    if missing:
        raise ConfigError(f"supervisor: required key(s) {missing} missing")
    n_jobs = sp.get("n_jobs", 1)
    if isinstance(n_jobs, bool) or not isinstance(n_jobs, int) or n_jobs < 1:
        raise ConfigError(f"supervisor.n_jobs = {n_jobs!r} is invalid: must be an integer >= 1")
    for key, lo, hi, expected in (("rate_hz", 0.0, 1000.0, "a rate 0 < Hz <= 1000"),
                                  ("target_precision", 0.0, 1.0, "a precision 0 < p <= 1"),
                                  ("start_mass_kg", 0.0, 1e6, "a mass in kg > 0")):
        require_number(sp[key], f"supervisor.{key}", lo, hi, expected)
    for key in ("net", "train"):
        if not isinstance(sp[key], dict):
            raise ConfigError(f"supervisor.{key} = {sp[key]!r}: expected a mapping")
    NetConfig.from_dict(dict(sp["net"]))
    TrainConfig.from_dict(dict(sp["train"]))
    average_reliable_s(sp)
    variants = sp["variants"]
    if not isinstance(variants, dict) or not variants:
        raise ConfigError(f"supervisor.variants = {variants!r}: expected a mapping of variant names to settings")
    for variant, vcfg in variants.items():
        where = f"supervisor.variants.{variant}"
        if not isinstance(vcfg, dict) or "train_dataset" not in vcfg or "inputs" not in vcfg:
            raise ConfigError(f"{where} = {vcfg!r}: expected a mapping with train_dataset and inputs")
        inputs = vcfg["inputs"]
        if not isinstance(inputs, list) or not inputs or not all(isinstance(c, str) for c in inputs):
            raise ConfigError(f"{where}.inputs = {inputs!r}: expected a non-empty list of column names")
    return sp


def average_reliable_s(sp: dict[str, Any]) -> float:
    """``supervisor.average_reliable_s``, checked: seconds of reliable time the supervised estimate averages."""
    value = sp.get("average_reliable_s")
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value) or value < 0:
        raise ConfigError(f"supervisor.average_reliable_s = {value!r} is invalid: expected seconds >= 0 "
                          "(0: the latest reliable RLS estimate, thesis figure 4.1)")
    return float(value)
