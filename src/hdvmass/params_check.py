"""Every stage's settings checked at once, before ``params.yaml`` is written.

Each stage checks its own section before it reads or writes data; this runs
all of those checks on a composed configuration, so that a bad value is
refused by ``hdvmass compose-params`` instead of by the fifth stage ten
minutes into ``dvc repro``. The stages do not import this module: each one
depends only on the code it runs (``dvc.yaml``).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from hdvmass.errors import ConfigError

__all__ = ["check_params"]


def check_params(params: dict[str, Any]) -> None:
    """Raise the first stage's ConfigError for a bad value in ``params``; names the key."""
    from hdvmass.estimation.labelling import excitation_features
    from hdvmass.io.preprocess import preprocess_settings
    from hdvmass.io.rls_label import LABELS, SUPERVISOR_INPUTS, rls_settings
    from hdvmass.io.train_estimator import calibration_jobs
    from hdvmass.io.supervisor_params import supervisor_settings
    from hdvmass.learning.estimator_config import estimator_specs

    cfg, _, _ = preprocess_settings(params)   # generate's settings included
    rp = rls_settings(params.get("rls"))
    outputs = {name for name, _ in cfg.outputs()}
    labelled = list(rp.get("label_datasets", ["supervisor"]))
    stray = [n for n in labelled if n not in outputs]
    if stray:
        raise ConfigError(f"rls.label_datasets: {stray} are not datasets that generate writes; expected some "
                          f"of {sorted(outputs)}")
    sp = supervisor_settings(params.get("supervisor"))
    # the columns rls_label writes that a supervisor may read (the stage checks the file itself too)
    excitation = excitation_features(np.zeros((1, 8)), np.full((1, 8), 1e4), 1.0, 2.0)
    offered = [*SUPERVISOR_INPUTS, "mass_hat_kg", *excitation]
    for variant, vcfg in sp["variants"].items():
        bad = [c for c in vcfg["inputs"] if c not in offered]
        if bad:
            raise ConfigError(f"supervisor.variants.{variant}.inputs: {bad} are not labelled columns; expected "
                              f"some of {offered}")
        label = vcfg.get("label", "label")
        if label not in LABELS:
            raise ConfigError(f"supervisor.variants.{variant}.label = {label!r}: expected one of {list(LABELS)}")
        if vcfg["train_dataset"] not in labelled:
            raise ConfigError(f"supervisor.variants.{variant}.train_dataset = {vcfg['train_dataset']!r}: not "
                              f"labelled; expected one of rls.label_datasets {labelled}")
    if sp["unseen_dataset"] not in labelled:
        raise ConfigError(f"supervisor.unseen_dataset = {sp['unseen_dataset']!r}: not labelled; expected one of "
                          f"rls.label_datasets {labelled}")
    if sp["wltc_dataset"] not in outputs:
        raise ConfigError(f"supervisor.wltc_dataset = {sp['wltc_dataset']!r}: expected one of {sorted(outputs)}")
    calibration_jobs(params, estimator_specs(params))
