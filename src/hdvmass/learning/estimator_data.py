"""Arrays of the mass estimators: re-windowing, normalisation, label scaling, inference in kg.

The prepared tables hold windows of one length (truck 10 s, bus 20 s at the
rate of ``preprocess``). A network trained on shorter sequences (table 5.3:
5, 10 and 20 s) sees each prepared window cut into consecutive shorter
windows (thesis 5.5: "splitting data into equal smaller sequence lengths"),
each with its parent's mass and split, so a run never straddles train and
validation.

Inputs are scaled per feature on the training windows only (thesis 2.2.8;
z-score by default, min-max to [0, 1] or [-1, 1] on request, see
:func:`input_scaler`); the label, the mass, is min-max scaled with its
training range, so the network regresses a number in [0, 1] on the
training masses. Both scalers travel in the checkpoint:
:func:`predict_mass_kg` takes physical inputs and returns kilograms.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from hdvmass.errors import ConfigError, DataError
from hdvmass.learning.normalise import MinMaxNormaliser

if TYPE_CHECKING:  # torch only where a network runs
    from hdvmass.learning.checkpoint import Checkpoint

__all__ = [
    "INPUT_SCALINGS",
    "LABEL",
    "EstimatorArrays",
    "affine_scaler",
    "estimator_arrays",
    "input_scaler",
    "normalisers_from_stats",
    "predict_mass_kg",
    "rewindow",
    "steps_per_window",
]

LABEL = "mass_kg"


def steps_per_window(sequence_s: float, rate_hz: float) -> int:
    """Samples of one window, sequence_s x rate_hz, refused when not a whole number."""
    n = float(sequence_s) * float(rate_hz)
    if n < 1 or abs(n - round(n)) > 1e-6:
        raise ConfigError(f"sequence_s x rate_hz = {sequence_s} x {rate_hz}: not a whole number of samples >= 1")
    return int(round(n))


def rewindow(x: np.ndarray, n_steps: int) -> tuple[np.ndarray, np.ndarray]:
    """Cut windows (n, T, f) into consecutive windows of ``n_steps``: (n k, n_steps, f), k = T / n_steps.

    Returns the new windows and, per new window, the index of the window it
    came from (to carry labels and splits along). ``n_steps`` must divide T:
    a remainder would be a window of another length, or data silently dropped.
    """
    a = np.asarray(x)
    if a.ndim != 3:
        raise DataError(f"rewindow: expected windows shaped (n_windows, n_steps, n_features), got {a.shape}")
    n, t, f = a.shape
    if isinstance(n_steps, bool) or not isinstance(n_steps, (int, np.integer)) or n_steps < 1:
        raise ConfigError(f"rewindow: n_steps = {n_steps!r}: expected an integer >= 1")
    if t % n_steps:
        raise ConfigError(
            f"sequence of {n_steps} samples does not divide the prepared windows of {t} samples:"
            " choose a sequence length that divides the prepared one"
        )
    k = t // n_steps
    # consecutive, non-overlapping: window j of parent i is samples [j n_steps, (j+1) n_steps)
    return a.reshape(n * k, n_steps, f), np.repeat(np.arange(n), k)


INPUT_SCALINGS: tuple[str, ...] = ("standard", "minmax_symmetric", "minmax")


def affine_scaler(offset: np.ndarray, unit: np.ndarray, feature_names: Sequence[str]) -> MinMaxNormaliser:
    """z = (x - offset) / unit as a :class:`MinMaxNormaliser` (x_min = offset, x_max = offset + unit).

    Every input scaling below is such an affine map, so the checkpoint
    stores it in the one normaliser format and any reader applies it as is.
    """
    offset = np.asarray(offset, dtype=np.float64)
    unit = np.asarray(unit, dtype=np.float64)
    unit = np.where(unit > 0.0, unit, 1.0)  # a constant feature maps to 0
    return MinMaxNormaliser(offset, offset + unit, tuple(feature_names))


def input_scaler(
    scaling: str,
    stats: Mapping[str, Sequence[float]],
    features: Sequence[str],
    x_train: np.ndarray | None = None,
) -> MinMaxNormaliser:
    """The input scaler of ``scaling``, fitted on the training data only (thesis 2.2.8).

    * ``minmax``: [x_min, x_max] -> [0, 1] (the supervisor's, thesis 4.2);
    * ``minmax_symmetric``: [x_min, x_max] -> [-1, 1] (MATLAB's "rescale-symmetric");
    * ``standard``: (x - mean) / std over every training sample (MATLAB's "zscore").

    The thesis names no scaling for the estimators. Centred inputs matter
    here: with ``minmax`` the 2 x 16 LSTM of N1 sat at the mean mass for
    more than 60 epochs, ``minmax_symmetric`` left that plateau after ~50
    and ``standard`` after ~10 (README, learned estimators).
    """
    if scaling not in INPUT_SCALINGS:
        raise ConfigError(f"input_scaling = {scaling!r} is invalid: must be one of {', '.join(INPUT_SCALINGS)}")
    if scaling == "standard":
        if x_train is None:
            raise ConfigError("input_scaling = 'standard' needs the training windows")
        flat = np.asarray(x_train, dtype=np.float64).reshape(-1, len(features))
        return affine_scaler(flat.mean(axis=0), flat.std(axis=0), features)
    missing = [c for c in features if c not in stats]
    if missing:
        raise DataError(f"normalisation statistics: column(s) {missing} missing (have {sorted(stats)})")
    lo = np.array([float(stats[c][0]) for c in features])
    hi = np.array([float(stats[c][1]) for c in features])
    span = hi - lo
    if scaling == "minmax":
        return affine_scaler(lo, span, features)
    # z = 2 (x - lo) / span - 1 = (x - (lo + span / 2)) / (span / 2)
    return affine_scaler(lo + span / 2.0, span / 2.0, features)


def normalisers_from_stats(
    stats: Mapping[str, Sequence[float]],
    features: Sequence[str],
    label: str = LABEL,
    scaling: str = "minmax",
    x_train: np.ndarray | None = None,
) -> tuple[MinMaxNormaliser, MinMaxNormaliser]:
    """Input and label scalers; ``stats`` is ``{column: [min, max]}`` (the ``.norm.json`` of ``preprocess``).

    Inputs by ``scaling`` (:func:`input_scaler`); the label, the mass, onto
    [0, 1] over its training range.
    """
    if label not in stats:
        raise DataError(f"normalisation statistics: column {label!r} missing (have {sorted(stats)})")
    x_norm = input_scaler(scaling, stats, features, x_train)
    y_norm = MinMaxNormaliser(np.array([float(stats[label][0])]), np.array([float(stats[label][1])]), (label,))
    if not y_norm.x_max[0] > y_norm.x_min[0]:
        raise DataError(f"normalisation statistics: {label} is constant on the training windows; nothing to learn")
    return x_norm, y_norm


@dataclass(frozen=True)
class EstimatorArrays:
    """Normalised training/validation arrays and the masses in kg they came from."""

    x_train: np.ndarray     # (n_train, n_steps, n_features), scaled to [0, 1] on training data
    y_train: np.ndarray     # (n_train,), scaled mass
    x_val: np.ndarray
    y_val: np.ndarray
    mass_train_kg: np.ndarray
    mass_val_kg: np.ndarray


def estimator_arrays(
    x_physical: np.ndarray,
    mass_kg: np.ndarray,
    split: np.ndarray,
    n_steps: int,
    x_norm: MinMaxNormaliser,
    y_norm: MinMaxNormaliser,
) -> EstimatorArrays:
    """Re-window to ``n_steps``, split into train/val by the parent window's split, scale."""
    x_physical = np.asarray(x_physical)
    mass_kg = np.asarray(mass_kg, dtype=np.float64)
    split = np.asarray(split).astype(str)
    n = x_physical.shape[0] if x_physical.ndim == 3 else -1
    if mass_kg.shape != (n,) or split.shape != (n,):
        raise DataError(
            f"estimator data: {x_physical.shape} windows, {mass_kg.shape} masses and {split.shape} splits do not match"
        )
    x, parent = rewindow(x_physical, n_steps)
    m, s = mass_kg[parent], split[parent]
    train, val = s == "train", s == "val"
    if not train.any() or not val.any():
        raise DataError(f"estimator data: {int(train.sum())} training and {int(val.sum())} validation windows;"
                        " both must be non-empty")
    xs = x_norm.transform(x.astype(np.float32))
    ys = y_norm.transform(m).astype(np.float32)
    return EstimatorArrays(xs[train], ys[train], xs[val], ys[val], m[train], m[val])


def predict_mass_kg(checkpoint: Checkpoint, x_physical: np.ndarray, batch_size: int = 256) -> np.ndarray:
    """Mass in kg per window from inputs in physical units, (n_windows, n_steps, n_features) -> (n_windows,).

    The inputs are scaled with the checkpoint's input normaliser, in the
    order of ``checkpoint.feature_names``; the network's output is mapped
    back to kg with its label normaliser. Refused for a checkpoint that
    lacks either (it could only return a number in [0, 1]).
    """
    if checkpoint.kind != "estimator":
        raise ConfigError(f"predict_mass_kg: a {checkpoint.kind!r} checkpoint, expected an estimator")
    if checkpoint.input_normaliser is None or checkpoint.label_normaliser is None:
        raise DataError("predict_mass_kg: the checkpoint carries no input/label normalisation")
    x = np.asarray(x_physical)
    if x.ndim == 2:  # one window
        x = x[None]
    n_features = len(checkpoint.feature_names)
    if x.ndim != 3 or x.shape[-1] != n_features:
        raise DataError(
            f"predict_mass_kg: expected windows shaped (n_windows, n_steps, {n_features})"
            f" with features {list(checkpoint.feature_names)}, got {np.asarray(x_physical).shape}"
        )
    from hdvmass.learning.train import predict  # torch: imported where a network runs

    z = checkpoint.input_normaliser.transform(x.astype(np.float32))
    y = predict(checkpoint.model, z, batch_size=batch_size)
    return checkpoint.label_normaliser.inverse(y.astype(np.float64))
