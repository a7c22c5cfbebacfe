"""Edge of the `preprocess` stage: raw Parquet in, prepared Parquet + normalisation JSON out."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from tqdm import tqdm

from hdvmass.config import GenerateConfig, generate_config
from hdvmass.dataprep.derived import DEFAULT_WINDOW_S, DERIVED
from hdvmass.dataprep.prepare import Criteria, minmax_stats, prepare_sequences, prepare_supervisor
from hdvmass.errors import ConfigError, reject_unknown_keys, require_number
from hdvmass.io.atomic import StagedOutputs
from hdvmass.io.parquet import read_dataset, scenario_table, write_dataset
from hdvmass.scenarios.catalogues import BusSpec, CycleTestSpec, EstimatorSpec, SupervisorSpec
from hdvmass.scenarios.generate import SIGNAL_COLUMNS


def criteria_from_params(raw: dict[str, Any], cfg: GenerateConfig | None = None) -> Criteria:
    """The selection criteria of ``params['preprocess']['criteria']``; with ``cfg``, the gear is checked
    against the vehicles of the supervisor datasets it selects from."""
    if not isinstance(raw, dict):
        raise ConfigError(f"preprocess.criteria = {raw!r}: expected a mapping")
    reject_unknown_keys("preprocess.criteria", raw, Criteria.__dataclass_fields__)
    for key in ("clutch_engaged", "no_braking", "pedal_applied"):
        if key in raw and not isinstance(raw[key], bool):
            raise ConfigError(f"preprocess.criteria.{key} = {raw[key]!r}: expected true or false")
    gear = raw.get("gear")
    if gear is not None and (isinstance(gear, bool) or not isinstance(gear, int) or gear < 1):
        raise ConfigError(f"preprocess.criteria.gear = {gear!r}: expected a gear number >= 1, or null for any gear")
    band = raw.get("speed_band_kph", (60, 95))
    if (not isinstance(band, (list, tuple)) or len(band) != 2
            or not all(isinstance(b, (int, float)) and not isinstance(b, bool) for b in band)):
        raise ConfigError(f"preprocess.criteria.speed_band_kph = {band!r}: expected [low, high] in km/h")
    if cfg is not None and gear is not None:
        for name, spec in cfg.datasets.items():
            n = cfg.vehicles[spec.vehicle].driveline.n_gears
            if isinstance(spec, SupervisorSpec) and gear > n:
                raise ConfigError(f"preprocess.criteria.gear = {gear}: vehicle '{spec.vehicle}' of dataset "
                                  f"'{name}' has gears 1..{n}")
    return Criteria(gear=gear, speed_band_kph=tuple(float(b) for b in band),
                    clutch_engaged=raw.get("clutch_engaged", True), no_braking=raw.get("no_braking", True),
                    pedal_applied=raw.get("pedal_applied", False))


def _group_settings(pp: dict[str, Any], block: str) -> dict[str, Any]:
    """``preprocess.truck`` or ``preprocess.bus``, checked: features, rate, sequence length, slope window."""
    group = pp.get(block)
    where = f"preprocess.{block}"
    if not isinstance(group, dict):
        raise ConfigError(f"{where} = {group!r}: expected a mapping with rate_hz, sequence_s and features")
    missing = [k for k in ("rate_hz", "sequence_s", "features") if k not in group]
    if missing:
        raise ConfigError(f"{where}: required key(s) {missing} missing")
    features = group["features"]
    if not isinstance(features, list) or not features:
        raise ConfigError(f"{where}.features = {features!r}: expected a non-empty list of columns")
    known = [*SIGNAL_COLUMNS, *DERIVED]
    bad = [f for f in features if f not in known]
    if bad:
        raise ConfigError(f"{where}.features: unknown {bad}; expected some of {known}")
    for key in ("rate_hz", "sequence_s", "derived_window_s"):
        require_number(group.get(key, DEFAULT_WINDOW_S), f"{where}.{key}", 0.0, math.inf, "a number > 0")
    n = float(group["sequence_s"]) * float(group["rate_hz"])
    if abs(n - round(n)) > 1e-9 or round(n) < 2:
        raise ConfigError(f"{where}.sequence_s = {group['sequence_s']:g} at rate_hz = {group['rate_hz']:g}: gives "
                          f"{n:g} samples; expected a whole number of samples, at least 2")
    return group


def preprocess_settings(params: dict[str, Any]) -> tuple[GenerateConfig, dict[str, Any], Criteria]:
    """Every setting ``preprocess`` reads, checked before any file is read or written."""
    cfg = generate_config(params)
    pp = params.get("preprocess")
    if not isinstance(pp, dict):
        raise ConfigError("params: required key 'preprocess' is missing")
    criteria = criteria_from_params(pp.get("criteria", {}), cfg)
    for key, spec in cfg.datasets.items():
        if not isinstance(spec, SupervisorSpec):
            block = "bus" if isinstance(spec, BusSpec) else "truck"
            group = _group_settings(pp, block)
            if float(group["rate_hz"]) > spec.sample_rate_hz:
                raise ConfigError(f"preprocess.{block}.rate_hz = {group['rate_hz']:g}: above dataset '{key}''s "
                                  f"{spec.sample_rate_hz:g} Hz; expected 0 < rate <= the data's rate")
    return cfg, pp, criteria


def preprocess_all(params: dict[str, Any], raw_dir: Path, out_dir: Path) -> dict[str, int]:
    cfg, pp, criteria = preprocess_settings(params)
    # every dataset in place together: one refused on the way leaves all of them as they were
    with StagedOutputs() as staged:
        return _preprocess_each(cfg, pp, criteria, raw_dir, out_dir, staged)


def _preprocess_each(cfg: GenerateConfig, pp: dict[str, Any], criteria: Criteria, raw_dir: Path, out_dir: Path,
                     staged: StagedOutputs) -> dict[str, int]:
    counts: dict[str, int] = {}
    for name, key in tqdm(cfg.outputs(), desc="preprocess", unit="dataset"):
        spec = cfg.datasets[key]
        df, meta = read_dataset(raw_dir / f"{name}.parquet")
        rate = float(meta["sample_rate_hz"])
        sc = scenario_table(meta)
        prov = {"source": name, "seed": meta["seed"], "vehicle": meta["vehicle"], "scenarios": meta["scenarios"]}
        if isinstance(spec, SupervisorSpec):
            out = prepare_supervisor(df, rate, criteria, name)
            if not out["usable"].any():
                raise ConfigError(f"preprocess.criteria = {pp.get('criteria')}: no sample of dataset '{name}' "
                                  "meets them; expected criteria its driving meets (the gear it drives in, its "
                                  "speed band)")
            prov.update(sample_rate_hz=rate, criteria=criteria.__dict__)
        else:
            group = pp["bus"] if isinstance(spec, BusSpec) else pp["truck"]
            features = list(group["features"])
            segments = None
            if isinstance(spec, CycleTestSpec):
                # T1..T6: consecutive segments from the window start, in the run's own time
                t0 = spec.window_start_s - spec.cycle_start_s
                n_seg = int(round(spec.window_length_s / spec.segment_s))
                segments = [(t0 + j * spec.segment_s, t0 + (j + 1) * spec.segment_s) for j in range(n_seg)]
                test_ids = sc.loc[sc["split"] == "test", "scenario_id"]
                df = df[df["scenario_id"].isin(test_ids)]
            seq_s = spec.segment_s if isinstance(spec, CycleTestSpec) else float(group["sequence_s"])
            if isinstance(spec, EstimatorSpec) and seq_s > spec.duration_s:
                raise ConfigError(f"preprocess.truck.sequence_s = {seq_s}: longer than the {spec.duration_s} s runs")
            derived_s = float(group.get("derived_window_s", DEFAULT_WINDOW_S))
            out = prepare_sequences(df, sc, features, rate, float(group["rate_hz"]), seq_s, name, segments,
                                    derived_window_s=derived_s)
            prov.update(sample_rate_hz=float(group["rate_hz"]), sequence_s=seq_s, features=features,
                        derived_window_s=derived_s)
            if (out["split"] == "train").any():
                stats = minmax_stats(out, features)
                staged.path(out_dir / f"{name}.norm.json").write_text(json.dumps(stats, indent=1) + "\n")
                prov["normalisation"] = stats
        target = out_dir / f"{name}.parquet"
        counts[name] = write_dataset(staged.path(target), [out], prov, shown_as=target)
    return counts
