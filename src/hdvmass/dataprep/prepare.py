"""The `preprocess` stage's core: select, resample, window, split, normalise.

Selection criteria (thesis 4.3 and 5.2): clutch engaged, one fixed gear,
speed inside a band, no braking; optionally the accelerator pressed, which
also keeps out the auxiliary brakes (retarder, exhaust brake) that a
driver applies with the pedal released and that ``brake_pct`` (the service
brake) does not show (docs/wltc_rls_diagnosis.md). Resampling uses an anti-alias FIR
(``hdvmass.dataprep.resample``). Windows are non-overlapping sequences of
the configured length inside one run. Splits follow the thesis: the
catalogue's own train/validation split where it has one (3465/495 for the
truck estimator data, one ninth for the bus). Min-max statistics are fitted
on the training windows only.

Prepared tables are long (one row per sample) with columns
``window_id, step, scenario_id, t_s, split, <features>, mass_kg`` plus the
dataset-specific ones documented at each function.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

from hdvmass.dataprep.derived import DEFAULT_WINDOW_S, add_derived, source_columns
from hdvmass.dataprep.resample import resample_continuous, resample_discrete
from hdvmass.dataprep.validate import validate_log
from hdvmass.errors import ConfigError

DISCRETE = {"gear", "clutch_engaged", "scenario_id"}


@dataclass(frozen=True)
class Criteria:
    """Thesis 4.3 / 5.2 selection: which samples the model-based estimator may use."""

    gear: int | None = 8
    speed_band_kph: tuple[float, float] = (60.0, 95.0)
    clutch_engaged: bool = True
    no_braking: bool = True
    pedal_applied: bool = False  # accelerator pressed (pedal_pct > 0)

    def __post_init__(self) -> None:
        lo, hi = self.speed_band_kph
        if not 0 <= lo < hi:
            raise ConfigError(f"preprocess.criteria.speed_band_kph = {list(self.speed_band_kph)}: "
                              "expected 0 <= low < high")

    def mask(self, df: pd.DataFrame) -> np.ndarray:
        ok = np.ones(len(df), dtype=bool)
        if self.clutch_engaged and "clutch_engaged" in df:
            ok &= df["clutch_engaged"].to_numpy(bool)
        if self.gear is not None:
            ok &= df["gear"].to_numpy() == self.gear
        v_kph = df["speed_mps"].to_numpy() * 3.6
        ok &= (v_kph >= self.speed_band_kph[0]) & (v_kph <= self.speed_band_kph[1])
        if self.no_braking and "brake_pct" in df:
            ok &= df["brake_pct"].to_numpy() <= 0.0
        if self.pedal_applied:
            if "pedal_pct" not in df:
                raise ConfigError("preprocess.criteria.pedal_applied = true needs a pedal_pct column; the data has "
                                  f"{sorted(df.columns)}")
            ok &= df["pedal_pct"].to_numpy() > 0.0
        return ok


def prepare_supervisor(df: pd.DataFrame, rate_hz: float, criteria: Criteria, name: str) -> pd.DataFrame:
    """Validated supervisor data at its own rate (the RLS runs at 100 Hz) with a ``usable`` mask."""
    validate_log(df, ["speed_mps", "accel_mps2", "engine_torque_nm", "engine_speed_rpm", "gear", "mass_kg"],
                 rate_hz, name)
    out = df.copy()
    out["usable"] = criteria.mask(df)
    return out


def _resample_block(block: dict[str, np.ndarray], rate_in_hz: float, rate_out_hz: float) -> dict[str, np.ndarray]:
    """Runs of equal length, (n, T) per column, resampled together along time."""
    out = {}
    for c, x in block.items():
        if c in DISCRETE or x.dtype.kind in "biu":
            out[c] = resample_discrete(x, rate_in_hz, rate_out_hz)
        else:
            out[c] = resample_continuous(x, rate_in_hz, rate_out_hz).astype(np.float32)
    n = min(v.shape[-1] for v in out.values())
    return {c: v[:, :n] for c, v in out.items()}


def prepare_sequences(df: pd.DataFrame, scenarios: pd.DataFrame, features: Sequence[str], rate_in_hz: float,
                      rate_out_hz: float, sequence_s: float, name: str,
                      segments_s: Sequence[tuple[float, float]] | None = None,
                      derived_window_s: float = DEFAULT_WINDOW_S) -> pd.DataFrame:
    """Windows of ``sequence_s`` for the learned estimators.

    Each run is resampled, then cut into non-overlapping windows from its
    start (the last partial window is dropped) or, with ``segments_s``, into
    the given (start, end) time segments (the T1-T6 of the truck test; a
    ``segment`` column numbers them from 1). ``split`` comes from the
    catalogue's scenario table. Runs of equal length are resampled together.
    Derived features (``hdvmass.dataprep.derived``, e.g. the slope of the
    speed) are computed on each whole resampled run, before it is cut.
    """
    logged = source_columns(features)
    validate_log(df, logged + ["mass_kg"], rate_in_hz, name)
    length = int(round(sequence_s * rate_out_hz))
    if length < 2:
        raise ConfigError(f"sequence_s = {sequence_s} at {rate_out_hz} Hz gives {length} samples: expected >= 2")
    split_of = scenarios.set_index("scenario_id")["split"]
    keep = list(dict.fromkeys(logged + ["mass_kg", "t_s"]))
    sizes = df.groupby("scenario_id", sort=True).size()
    order = np.argsort(df["scenario_id"].to_numpy(), kind="stable")
    sorted_df = df.iloc[order]
    offsets = np.concatenate([[0], np.cumsum(sizes.to_numpy())])
    pieces = []
    for n_samples in np.unique(sizes.to_numpy()):
        idx = np.nonzero(sizes.to_numpy() == n_samples)[0]
        rows = (offsets[idx][:, None] + np.arange(n_samples)[None, :]).ravel()
        block = {c: sorted_df[c].to_numpy()[rows].reshape(idx.size, n_samples) for c in keep if c != "t_s"}
        t_start = sorted_df["t_s"].to_numpy()[offsets[idx]]
        r = add_derived(_resample_block(block, rate_in_hz, rate_out_hz), features, rate_out_hz, derived_window_s)
        r = {c: r[c] for c in dict.fromkeys([*features, "mass_kg"])}  # a derived feature's source only if a feature
        n_out = next(iter(r.values())).shape[1]
        if segments_s is None:
            spans = [(a, a + length, 0) for a in range(0, n_out - length + 1, length)]
        else:
            # segment times are in the run's own clock, the same for every run of the dataset
            spans = [(int(round((a - t_start[0]) * rate_out_hz)), int(round((b - t_start[0]) * rate_out_hz)), j + 1)
                     for j, (a, b) in enumerate(segments_s)]
        for a, b, _ in spans:
            if b > n_out or b - a != length:
                raise ConfigError(f"{name}: window {a}..{b} does not fit runs of {n_out} samples "
                                  f"with sequence_s = {sequence_s}")
        if not spans:
            continue
        starts = np.array([a for a, _, _ in spans])
        # (runs, windows, steps) -> rows, run-major
        take = starts[None, :, None] + np.arange(length)[None, None, :]
        n_runs, n_win = idx.size, starts.size
        cols = {c: np.take(v, take[0], axis=1).reshape(n_runs * n_win * length) for c, v in r.items()}
        sid = np.repeat(sizes.index.to_numpy()[idx], n_win * length)
        piece = {
            "scenario_id": sid.astype(np.int32),
            "step": np.tile(np.arange(length, dtype=np.int32), n_runs * n_win),
            **cols,
            "t_s": (np.repeat(t_start, n_win * length)
                    + np.tile(take[0].ravel(), n_runs) / rate_out_hz),
            "split": split_of.loc[sid].to_numpy(),
        }
        if segments_s is not None:
            piece["segment"] = np.tile(np.repeat([seg for _, _, seg in spans], length), n_runs).astype(np.int8)
        piece["_order"] = np.repeat(np.arange(n_runs * n_win), length) + 0  # window order inside the block
        pieces.append(pd.DataFrame(piece))
    if not pieces:
        raise ConfigError(f"{name}: no run is as long as sequence_s = {sequence_s} s")
    out = pd.concat(pieces, ignore_index=True)
    # windows numbered by scenario, then by time
    key = out["scenario_id"].to_numpy().astype(np.int64) * 1_000_000 + out["_order"].to_numpy()
    out = out.iloc[np.argsort(key, kind="stable")].reset_index(drop=True)
    first = np.r_[True, (out["scenario_id"].to_numpy()[1:] != out["scenario_id"].to_numpy()[:-1])
                  | (out["step"].to_numpy()[1:] == 0)]
    out.insert(0, "window_id", (np.cumsum(first) - 1).astype(np.int32))
    return out.drop(columns="_order")[["window_id", "step", "scenario_id"] +
                                       [c for c in out.columns if c not in ("window_id", "step", "scenario_id",
                                                                            "_order")]]


def minmax_stats(windows: pd.DataFrame, features: Sequence[str], split: str = "train") -> dict[str, list[float]]:
    """Per-feature [min, max] over the training split only (thesis 4.2, 5.1)."""
    train = windows[windows["split"] == split]
    if train.empty:
        raise ConfigError(f"no '{split}' windows to fit the normalisation on")
    cols = list(features) + ["mass_kg"]
    return {c: [float(train[c].min()), float(train[c].max())] for c in cols}
