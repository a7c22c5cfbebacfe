"""Labelled supervisor tables -> network arrays (thesis 4.2), resampled to the network's rate."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

from hdvmass.dataprep.resample import resample_continuous, resample_discrete
from hdvmass.dataprep.tables import windows_to_array
from hdvmass.errors import DataError
from hdvmass.learning.normalise import MinMaxNormaliser


@dataclass(frozen=True)
class SupervisorArrays:
    x: np.ndarray        # (n_windows, n_steps, n_inputs), physical units
    y: np.ndarray        # (n_windows, n_steps) 0/1
    usable: np.ndarray   # (n_windows, n_steps) bool: thesis selection criteria
    windows: pd.DataFrame  # one row per window: window_id, scenario_id, split, mass_kg, ...


def supervisor_arrays(table: pd.DataFrame, inputs: Sequence[str], rate_in_hz: float,
                      rate_out_hz: float, label: str = "label") -> SupervisorArrays:
    """Windows of the labelled table with inputs anti-alias resampled and labels (column ``label``) held."""
    x, first = windows_to_array(table, list(inputs))
    u, _ = windows_to_array(table.assign(usable=table["usable"].astype(np.float32)), ["usable"])
    # resample along time (axis 1): the helpers work on the last axis
    xr = resample_continuous(np.moveaxis(x, 1, -1), rate_in_hz, rate_out_hz)
    yr = label_windows(table, rate_in_hz, rate_out_hz, label)
    ur = resample_discrete(u[..., 0], rate_in_hz, rate_out_hz)
    n = min(xr.shape[-1], yr.shape[-1])
    return SupervisorArrays(np.moveaxis(xr, -1, 1)[:, :n].astype(np.float32), yr[:, :n].astype(np.float32),
                            ur[:, :n] > 0.5, first)


def label_windows(table: pd.DataFrame, rate_in_hz: float, rate_out_hz: float, label: str = "label",
                  n_steps: int | None = None) -> np.ndarray:
    """The label column ``label`` per window, held at ``rate_out_hz``: (n_windows, n_steps)."""
    if label not in table.columns:
        raise DataError(f"labelled table: no label column {label!r}; it has {sorted(table.columns)}")
    y, _ = windows_to_array(table, [label])
    return resample_discrete(y[..., 0], rate_in_hz, rate_out_hz)[:, :n_steps]


def normaliser_from_stats(stats: dict[str, list[float]], inputs: Sequence[str]) -> MinMaxNormaliser:
    """The min-max statistics saved beside the data, as a normaliser over ``inputs``."""
    missing = [c for c in inputs if c not in stats]
    if missing:
        from hdvmass.errors import DataError

        raise DataError(f"normalisation statistics lack {missing}; they have {sorted(stats)}")
    return MinMaxNormaliser(np.array([stats[c][0] for c in inputs]), np.array([stats[c][1] for c in inputs]),
                            tuple(inputs))
