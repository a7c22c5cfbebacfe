"""Edge of the `preprocess` stage: raw Parquet in, prepared Parquet + normalisation JSON out."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from tqdm import tqdm

from hdvmass.config import generate_config
from hdvmass.dataprep.derived import DEFAULT_WINDOW_S
from hdvmass.dataprep.prepare import Criteria, minmax_stats, prepare_sequences, prepare_supervisor
from hdvmass.errors import ConfigError
from hdvmass.io.parquet import read_dataset, scenario_table, write_dataset
from hdvmass.scenarios.catalogues import BusSpec, CycleTestSpec, EstimatorSpec, SupervisorSpec


def criteria_from_params(raw: dict[str, Any]) -> Criteria:
    """The selection criteria of ``params['preprocess']['criteria']``."""
    try:
        return Criteria(gear=raw.get("gear"), speed_band_kph=tuple(raw.get("speed_band_kph", (60, 95))),
                        clutch_engaged=bool(raw.get("clutch_engaged", True)),
                        no_braking=bool(raw.get("no_braking", True)),
                        pedal_applied=bool(raw.get("pedal_applied", False)))
    except TypeError as exc:
        raise ConfigError(f"preprocess.criteria: {exc}") from None


def preprocess_all(params: dict[str, Any], raw_dir: Path, out_dir: Path) -> dict[str, int]:
    cfg = generate_config(params)
    pp = params.get("preprocess")
    if not isinstance(pp, dict):
        raise ConfigError("params: required key 'preprocess' is missing")
    criteria = criteria_from_params(pp.get("criteria", {}))
    counts: dict[str, int] = {}
    for name, key in tqdm(cfg.outputs(), desc="preprocess", unit="dataset"):
        spec = cfg.datasets[key]
        df, meta = read_dataset(raw_dir / f"{name}.parquet")
        rate = float(meta["sample_rate_hz"])
        sc = scenario_table(meta)
        prov = {"source": name, "seed": meta["seed"], "vehicle": meta["vehicle"], "scenarios": meta["scenarios"]}
        if isinstance(spec, SupervisorSpec):
            out = prepare_supervisor(df, rate, criteria, name)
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
                (out_dir / f"{name}.norm.json").parent.mkdir(parents=True, exist_ok=True)
                (out_dir / f"{name}.norm.json").write_text(json.dumps(stats, indent=1) + "\n")
                prov["normalisation"] = stats
        counts[name] = write_dataset(out_dir / f"{name}.parquet", [out], prov)
    return counts
