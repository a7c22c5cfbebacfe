"""Edge of the `train_estimator` stage: prepared Parquet in, checkpoints, MLflow runs and metrics out.

For every network of the profile (N<i> per truck mass range R_i, and the
bus, thesis 5.3 and 5.5):

1. read ``<prepared>/<dataset>.parquet`` and its ``.norm.json``, check the
   sampling rate against the configuration, cut the windows to the
   configured sequence length (:mod:`hdvmass.learning.estimator_data`);
2. train (:func:`hdvmass.learning.train.train_estimator`), logging params and
   per-epoch curves to an MLflow run;
3. write ``<models>/estimator_<name>.pt`` with the input and label
   normalisation inside (so :func:`predict_mass_kg` takes and returns
   physical units) and attach it to the run.

Networks train side by side in ``train_estimator.n_jobs`` processes of
``n_threads`` torch threads each (DESIGN section 8: two 1-thread processes
gave 1.6x the throughput of one 2-thread process). All networks of one call
are children of one MLflow parent run.
"""

from __future__ import annotations

import json
import multiprocessing
import os
import tempfile
import time
from collections.abc import Callable, Mapping
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from hdvmass.dataprep.derived import DEFAULT_WINDOW_S
from hdvmass.io.atomic import atomic_save
from hdvmass.errors import ConfigError, DataError
from hdvmass.learning.estimator_config import BUS_NETWORK, EstimatorSpec, estimator_specs

__all__ = [
    "CalibrationJob",
    "EstimatorData",
    "Tracking",
    "calibration_jobs",
    "checkpoint_path",
    "estimator_test_errors",
    "format_test_errors",
    "load_estimator_data",
    "train_all",
    "train_network",
]

DEFAULT_EXPERIMENT = "estimator"


def checkpoint_path(model_dir: str | os.PathLike[str], name: str) -> Path:
    """``<models>/estimator_<name>.pt`` (DESIGN section 2)."""
    return Path(model_dir) / f"estimator_{name}.pt"


@dataclass(frozen=True)
class Tracking:
    """Where a training is logged: experiment, parent run and store (None = environment/default)."""

    experiment: str = DEFAULT_EXPERIMENT
    parent_run_id: str | None = None
    uri: str | None = None
    tags: dict[str, str] = field(default_factory=dict)


@dataclass(frozen=True)
class EstimatorData:
    """Prepared windows of one dataset in physical units, with their per-window labels."""

    x: np.ndarray                 # (n_windows, n_steps, n_features)
    mass_kg: np.ndarray           # (n_windows,)
    split: np.ndarray             # (n_windows,) "train" / "val" / "test"
    rate_hz: float
    stats: dict[str, list[float]]  # {column: [min, max]} over the training windows
    extra: dict[str, np.ndarray]  # other per-window columns (segment, scenario_id)
    derived_window_s: float = DEFAULT_WINDOW_S  # slope window of the derived features (hdvmass.dataprep.derived)


def load_estimator_data(
    path: str | os.PathLike[str],
    features: list[str] | tuple[str, ...],
    norm_path: str | os.PathLike[str] | None = None,
    extra_columns: tuple[str, ...] = (),
) -> EstimatorData:
    """Read a prepared windowed table; ``norm_path`` defaults to ``<dataset>.norm.json`` beside it."""
    from hdvmass.dataprep.tables import windows_to_array
    from hdvmass.io.parquet import read_dataset

    path = Path(path)
    columns = ["window_id", "step", *features, "mass_kg", "split", *extra_columns]
    try:
        df, meta = read_dataset(path, columns=list(dict.fromkeys(columns)))
    except (KeyError, ValueError) as exc:
        if isinstance(exc, DataError):
            raise
        raise DataError(f"{path}: cannot read columns {columns}: {exc}") from None
    bad = [c for c in [*features, "mass_kg"] if not np.all(np.isfinite(df[c].to_numpy(dtype=np.float64)))]
    if bad:
        raise DataError(f"{path}: non-finite values in column(s) {bad}")
    x, first = windows_to_array(df, list(features))
    rate = meta.get("sample_rate_hz")
    if rate is None:
        raise DataError(f"{path}: metadata has no sample_rate_hz")
    stats: dict[str, list[float]] = {}
    if norm_path is None:
        norm_path = path.with_suffix("").with_suffix(".norm.json")
    norm_path = Path(norm_path)
    if norm_path.exists():
        stats = json.loads(norm_path.read_text())
    return EstimatorData(
        x=x,
        mass_kg=first["mass_kg"].to_numpy(dtype=np.float64),
        split=first["split"].to_numpy().astype(str),
        rate_hz=float(rate),
        stats=stats,
        extra={c: first[c].to_numpy() for c in extra_columns},
        derived_window_s=float(meta.get("derived_window_s", DEFAULT_WINDOW_S)),
    )


def _check_rate(spec: EstimatorSpec, data_rate_hz: float, source: Path) -> None:
    # The stage does not resample: anti-aliased resampling is preprocess's job
    # (preprocess.truck|bus.rate_hz), so the two must agree.
    if abs(spec.rate_hz - data_rate_hz) > 1e-9:
        raise ConfigError(
            f"train_estimator.{spec.block}.rate_hz = {spec.rate_hz:g}: the prepared"
            f" data {source} is sampled at {data_rate_hz:g} Hz (set preprocess.*.rate_hz and rerun preprocess)"
        )


def train_network(
    spec: EstimatorSpec,
    prepared_dir: str | os.PathLike[str],
    model_path: str | os.PathLike[str] | None,
    tracking: Tracking | None = Tracking(),
    *,
    run_name: str | None = None,
    extra_params: Mapping[str, Any] | None = None,
    log_every_epochs: int = 10,
    calibration: CalibrationJob | None = None,
) -> dict[str, Any]:
    """Train one network and return its summary metrics.

    ``model_path``: where the checkpoint goes (None: a temporary file, only
    logged to MLflow). ``tracking`` None: no MLflow (quick experiments).
    ``extra_params``: logged beside the spec (e.g. a sweep row's thesis values).
    ``calibration``: calibrate the window std on simulated logs after training
    (:mod:`hdvmass.sensor.calibrate`); the model goes into the checkpoint's
    metrics as ``std_model``, where the sensor finds it.
    """
    import torch

    from hdvmass.learning.checkpoint import save_checkpoint
    from hdvmass.learning.estimator_data import estimator_arrays, normalisers_from_stats
    from hdvmass.learning.models import parameter_count_thesis, parameter_count_torch
    from hdvmass.learning.train import evaluate, train_estimator

    t_start = time.perf_counter()
    prepared_dir = Path(prepared_dir)
    source = prepared_dir / f"{spec.dataset}.parquet"
    data = load_estimator_data(source, spec.features)
    _check_rate(spec, data.rate_hz, source)
    if not data.stats:
        raise DataError(f"{source}: normalisation statistics {spec.dataset}.norm.json missing beside it")
    x_norm, y_norm = normalisers_from_stats(data.stats, spec.features, scaling=spec.input_scaling,
                                            x_train=data.x[data.split == "train"])
    try:
        arrays = estimator_arrays(data.x, data.mass_kg, data.split, spec.n_steps, x_norm, y_norm)
    except ConfigError as exc:
        raise ConfigError(f"train_estimator.{spec.block}.sequence_s = {spec.sequence_s:g} s with {source}: {exc}") from None

    summary: dict[str, Any] = {
        "n_train_windows": int(arrays.x_train.shape[0]),
        "n_val_windows": int(arrays.x_val.shape[0]),
        "sequence_s": spec.sequence_s,
        "rate_hz": spec.rate_hz,
        "n_steps": spec.n_steps,
        "mass_range_kg": [float(y_norm.x_min[0]), float(y_norm.x_max[0])],
        "parameter_count_thesis": parameter_count_thesis(spec.net),
    }
    params = {**spec.to_params(), "data": {k: summary[k] for k in ("n_train_windows", "n_val_windows", "n_steps")},
              **dict(extra_params or {})}

    def run(handle) -> dict[str, Any]:
        def on_epoch(epoch: int, record: dict[str, float]) -> None:
            if handle is not None:
                handle.log_epoch(epoch, record)
            if log_every_epochs and (epoch % log_every_epochs == 0 or epoch == 1):
                print(f"{spec.name}: epoch {epoch}/{spec.train.max_epochs} train {record['train_mape_pct']:.2f} %"
                      f" val {record['val_mape_pct']:.2f} % best epoch {int(record['best_epoch'])}", flush=True)

        t0 = time.perf_counter()
        result = train_estimator(arrays.x_train, arrays.y_train, arrays.x_val, arrays.y_val,
                                 net=spec.net, config=spec.train, label_scaler=y_norm, on_epoch=on_epoch)
        train_s = time.perf_counter() - t0
        # Final errors of the kept (best-validation) weights in evaluation mode;
        # the per-epoch training curve is measured with dropout active.
        ev_train = evaluate(result.model, arrays.x_train, arrays.y_train, label_scaler=y_norm)
        ev_val = evaluate(result.model, arrays.x_val, arrays.y_val, label_scaler=y_norm)
        epochs_run = len(result.history)
        summary.update(
            train_mape_pct=ev_train["mape_pct"],
            train_max_ape_pct=ev_train["max_ape_pct"],
            val_mape_pct=ev_val["mape_pct"],
            val_max_ape_pct=ev_val["max_ape_pct"],
            best_epoch=int(result.best_epoch),
            epochs_run=int(epochs_run),
            stop_reason=result.stop_reason,
            train_s=train_s,
            s_per_epoch=train_s / max(epochs_run, 1),
            parameter_count_torch=parameter_count_torch(result.model),
            torch_threads=int(torch.get_num_threads()),
        )
        # the slope window travels with the model: a sensor derives its inputs from a log the same way
        def make_extra() -> dict[str, Any]:
            return {"name": spec.name, "dataset": spec.dataset, "spec": spec.to_params(),
                    "derived_window_s": data.derived_window_s,
                    "metrics": {k: v for k, v in summary.items() if k != "wall_s"},
                    "history": result.history.to_dict()}

        if calibration is not None:
            from hdvmass.learning.checkpoint import checkpoint_from_dict, checkpoint_to_dict
            from hdvmass.sensor.calibrate import calibrate_estimator

            t_cal = time.perf_counter()
            in_memory = checkpoint_from_dict(
                checkpoint_to_dict(result.model, vehicle=spec.vehicle, feature_names=spec.features,
                                   input_normaliser=x_norm, label_normaliser=y_norm, extra=make_extra()),
                expected_kind="estimator", expected_vehicle=spec.vehicle, source=spec.name)
            try:
                std_model, cal = calibrate_estimator(in_memory, calibration.vehicle, calibration.effects,
                                                     calibration.catalogue, calibration.design, calibration.seed,
                                                     calibration.dt_s)
            except (ConfigError, DataError) as exc:
                raise type(exc)(f"train_estimator.calibration, network {spec.name}: {exc}") from None
            summary["std_model"] = std_model.to_dict()
            summary.update({f"calibration_{k}": v for k, v in cal.items() if k != "mass_range_kg"})
            summary["calibration_s"] = time.perf_counter() - t_cal
        extra = make_extra()

        def save(target) -> None:
            save_checkpoint(target, result.model, vehicle=spec.vehicle, feature_names=spec.features,
                            input_normaliser=x_norm, label_normaliser=y_norm, extra=extra)

        if model_path is not None:
            atomic_save(Path(model_path), save)
            file_to_log = Path(model_path)
        elif handle is not None:
            tmpdir = Path(tempfile.mkdtemp(prefix="hdvmass-estimator-"))
            file_to_log = tmpdir / f"estimator_{spec.name}.pt"
            save(file_to_log)
        else:
            file_to_log = None
        summary["wall_s"] = time.perf_counter() - t_start
        if handle is not None:
            # MLflow shows a metric's value at its highest step: a final value
            # under a per-epoch curve's name would hide behind the last epoch.
            curves = set(result.history.records[0]) if len(result.history) else set()
            handle.log_final({(f"final_{k}" if k in curves else k): v for k, v in summary.items()
                              if isinstance(v, (int, float)) and not isinstance(v, bool)})
            handle.set_tags({"hdvmass.stop_reason": result.stop_reason, "hdvmass.network": spec.name})
            handle.log_model_file(file_to_log)
            if model_path is None:
                file_to_log.unlink()
                file_to_log.parent.rmdir()
            summary["mlflow_run_id"] = handle.run_id
        return summary

    if tracking is None:
        return run(None)
    from hdvmass.io.tracking import training_run

    with training_run(tracking.experiment, run_name or spec.name, params, tracking.parent_run_id,
                      tags={"hdvmass.network": spec.name, **tracking.tags}, uri=tracking.uri) as handle:
        return run(handle)


@dataclass(frozen=True)
class CalibrationJob:
    """What :func:`hdvmass.sensor.calibrate.calibrate_estimator` needs besides the network."""

    vehicle: Any      # VehicleParams
    effects: Any      # Effects of the profile: the logs carry the sensor errors the training data had
    catalogue: Any    # the training catalogue (scenarios.catalogues.EstimatorSpec): its manoeuvre ranges
    design: Any       # CalibrationDesign
    seed: int
    dt_s: float


def calibration_jobs(params: Mapping[str, Any], specs: list[EstimatorSpec]) -> dict[str, CalibrationJob]:
    """One job per onset-windowed (pedal-input, truck) network when ``train_estimator.calibration`` is set."""
    raw = params["train_estimator"].get("calibration")
    if raw is None:
        return {}
    from hdvmass.config import dataset_seed, generate_config
    from hdvmass.sensor.calibrate import CalibrationDesign

    if not isinstance(raw, Mapping):
        raise ConfigError(f"train_estimator.calibration = {raw!r}: expected a mapping or null")
    design = CalibrationDesign.from_params(raw)
    gen = generate_config(dict(params))
    catalogue = gen.datasets.get("estimator")
    jobs = {}
    for spec in specs:
        if spec.block != "truck" or "pedal_pct" not in spec.features:
            continue  # the std model describes pedal-onset windows of the truck manoeuvres
        if catalogue is None or getattr(catalogue, "vehicle", None) != spec.vehicle:
            raise ConfigError(f"train_estimator.calibration is set, but network {spec.name} has no training "
                              f"catalogue datasets.estimator for vehicle {spec.vehicle!r} to draw its logs from "
                              "(set train_estimator.calibration: null)")
        if design.duration_s < spec.sequence_s:
            raise ConfigError(f"train_estimator.calibration.duration_s = {design.duration_s:g} s: network "
                              f"{spec.name} needs logs of at least its {spec.sequence_s:g} s window")
        seed = int(dataset_seed(gen.seed, f"calibration_{spec.name}").generate_state(1)[0])
        jobs[spec.name] = CalibrationJob(gen.vehicles[spec.vehicle], gen.effects, catalogue, design, seed,
                                         gen.dt_s)
    return jobs


def _job(args: tuple[EstimatorSpec, str, str, Tracking, CalibrationJob | None]) -> tuple[str, dict[str, Any]]:
    spec, prepared_dir, model_path, tracking, calibration = args
    return spec.name, train_network(spec, prepared_dir, model_path, tracking, calibration=calibration)


def _n_jobs(te: Mapping[str, Any]) -> int:
    n = te.get("n_jobs", 1)
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ConfigError(f"train_estimator.n_jobs = {n!r} is invalid: must be an integer >= 1")
    return n


def train_all(
    params: Mapping[str, Any],
    prepared_dir: str | os.PathLike[str],
    model_dir: str | os.PathLike[str],
    metrics_path: str | os.PathLike[str],
) -> dict[str, Any]:
    """Train every network of ``params``; write checkpoints and the metrics JSON; return the metrics."""
    from hdvmass.io.tracking import ensure_database, sweep_parent

    specs = estimator_specs(params)  # every config error before any work
    calibrations = calibration_jobs(params, specs)
    te = params["train_estimator"]
    n_jobs = min(_n_jobs(te), len(specs))
    experiment = str(te.get("experiment") or DEFAULT_EXPERIMENT)
    prepared_dir, model_dir = Path(prepared_dir), Path(model_dir)
    for spec in specs:
        if not (prepared_dir / f"{spec.dataset}.parquet").exists():
            raise DataError(f"{prepared_dir / spec.dataset}.parquet: prepared data of network {spec.name} missing"
                            " (run the preprocess stage)")
    model_dir.mkdir(parents=True, exist_ok=True)

    t0 = time.perf_counter()
    # Schema migrations race when processes open a fresh SQLite store at once.
    uri = ensure_database()
    profile = str(params.get("profile", ""))
    with sweep_parent(experiment, f"train_estimator {profile}".strip(),
                      params={"networks": [s.name for s in specs], "n_jobs": n_jobs, "profile": profile},
                      tags={"hdvmass.stage": "train_estimator"}, uri=uri) as parent:
        tracking = Tracking(experiment, parent.run_id, uri, {"hdvmass.stage": "train_estimator"})
        jobs = [(s, str(prepared_dir), str(checkpoint_path(model_dir, s.name)), tracking, calibrations.get(s.name))
                for s in specs]
        if n_jobs == 1:
            results = dict(_job(j) for j in jobs)
        else:
            # spawn: a fresh interpreter per worker, no forked torch/MLflow state
            ctx = multiprocessing.get_context("spawn")
            with ProcessPoolExecutor(max_workers=n_jobs, mp_context=ctx) as pool:
                results = dict(pool.map(_job, jobs))
        wall_s = time.perf_counter() - t0
        parent.client.log_metric(parent.run_id, "wall_s", wall_s)

    report = {
        "profile": profile,
        "n_jobs": n_jobs,
        "wall_s": wall_s,
        "trained": [s.name for s in specs],
        "networks": {s.name: results[s.name] for s in specs},
    }
    metrics_path = Path(metrics_path)
    report = merge_report(_previous_report(metrics_path), report,
                          kept=lambda name: checkpoint_path(model_dir, name).exists())
    atomic_save(metrics_path, lambda tmp: Path(tmp).write_text(json.dumps(report, indent=1) + "\n"))
    return report


def _previous_report(path: Path) -> Mapping[str, Any] | None:
    # an unreadable or foreign file is replaced, as any stage output is; it has no networks to keep
    try:
        previous = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, ValueError):
        return None
    return previous if isinstance(previous, Mapping) else None


def merge_report(previous: Mapping[str, Any] | None, report: dict[str, Any],
                 kept: Callable[[str], bool]) -> dict[str, Any]:
    """``report`` of this run, with the networks of ``previous`` that this run did not train.

    A run of some networks (``train_estimator.networks=[N1]``, by hand) keeps the figures of the others
    whose checkpoints are still there (``kept``) when ``previous`` is of the same profile; under ``dvc
    repro`` the stage's outputs are removed before it runs, so nothing is kept there. The networks come
    in training order (N<i> ascending, then bus)."""
    nets = dict(report["networks"])
    if previous is not None and previous.get("profile") == report["profile"] \
            and isinstance(previous.get("networks"), Mapping):
        for name, figures in previous["networks"].items():
            if name not in nets and kept(str(name)):
                nets[str(name)] = figures
    order = sorted(nets, key=lambda n: (1, 0) if n == BUS_NETWORK else (0, int(n[1:]) if n[1:].isdigit() else 0))
    return {**report, "networks": {n: nets[n] for n in order}}


# ---------------------------------------------------------------------------
# Test sets: WLTC truck windows T1-T6 (thesis 5.2-5.3) and the bus test runs (table 5.2)
# ---------------------------------------------------------------------------


def _load_estimator(path: Path):
    from hdvmass.learning.checkpoint import checkpoint_from_dict, read_checkpoint_dict

    # vehicle and kind are read from the file itself: the names decide which test set applies
    data = read_checkpoint_dict(path)
    vehicle = data.get("vehicle") if isinstance(data, dict) else None
    return checkpoint_from_dict(data, expected_kind="estimator", expected_vehicle=str(vehicle), source=str(path))


def estimator_test_errors(model_dir: str | os.PathLike[str], prepared_dir: str | os.PathLike[str]) -> dict[str, Any]:
    """Errors of every ``estimator_<name>.pt`` in ``model_dir`` on its test set.

    N<i>: ``truck_test.parquet``, the loads inside the network's training
    range, per segment T1-T6 (:func:`hdvmass.learning.estimator_eval.truck_test_errors`).
    bus: ``bus_test.parquet`` (unseen masses, winds and grades), mean and max
    abs % error over all windows and per mass.
    """
    from hdvmass.learning.estimator_data import predict_mass_kg, rewindow
    from hdvmass.learning.estimator_eval import truck_test_errors
    from hdvmass.learning.metrics import abs_pct_error

    model_dir, prepared_dir = Path(model_dir), Path(prepared_dir)
    paths = sorted(model_dir.glob("estimator_*.pt"))
    if not paths:
        raise DataError(f"{model_dir}: no estimator_<name>.pt checkpoints")
    out: dict[str, Any] = {}
    for path in paths:
        ckpt = _load_estimator(path)
        name = path.stem[len("estimator_"):]
        n_steps = int(ckpt.extra.get("metrics", {}).get("n_steps", 0)) or None
        if ckpt.vehicle == "truck":
            data = load_estimator_data(prepared_dir / "truck_test.parquet", ckpt.feature_names, extra_columns=("segment",))
            x, parent = (data.x, np.arange(len(data.mass_kg))) if n_steps is None else rewindow(data.x, n_steps)
            m_hat = predict_mass_kg(ckpt, x)
            lo, hi = ckpt.label_normaliser.x_min[0], ckpt.label_normaliser.x_max[0]
            out[name] = truck_test_errors(data.mass_kg[parent], m_hat, data.extra["segment"][parent], (lo, hi))
        else:
            data = load_estimator_data(prepared_dir / "bus_test.parquet", ckpt.feature_names)
            x, parent = (data.x, np.arange(len(data.mass_kg))) if n_steps is None else rewindow(data.x, n_steps)
            m = data.mass_kg[parent]
            e = abs_pct_error(m, predict_mass_kg(ckpt, x))
            out[name] = {
                "n_windows": int(e.size),
                "mean_ape_pct": float(e.mean()),
                "max_ape_pct": float(e.max()),
                "per_mass_mean_ape_pct": {f"{mk:.0f}": float(e[m == mk].mean()) for mk in np.unique(m)},
            }
    return out


def format_test_errors(errors: Mapping[str, Any]) -> str:
    """Markdown: truck networks per segment (mean / max %), then the bus."""
    lines = []
    trucks = {k: v for k, v in errors.items() if "segments" in v}
    if trucks:
        segs = sorted({s for v in trucks.values() for s in v["segments"]}, key=lambda s: int(s[1:]))
        lines.append("| network | loads [t] | " + " | ".join(f"{s} mean / max [%]" for s in segs)
                     + " | T1-T4 mean [%] | T1-T4 max [%] |")
        lines.append("|" + "---|" * (len(segs) + 4))
        for name, v in trucks.items():
            masses = v["masses_kg"]
            cells = [f"{v['segments'][s]['mean_ape_pct']:.2f} / {v['segments'][s]['max_ape_pct']:.2f}"
                     if s in v["segments"] else "" for s in segs]
            lines.append(f"| {name} | {masses[0] / 1000:.1f}-{masses[-1] / 1000:.1f} ({len(masses)}) | "
                         + " | ".join(cells)
                         + f" | {v.get('T1_T4_mean_ape_pct', float('nan')):.2f} | {v.get('T1_T4_max_ape_pct', float('nan')):.2f} |")
    for name, v in errors.items():
        if "segments" not in v:
            lines.append("")
            lines.append(f"{name}: {v['n_windows']} test windows, mean {v['mean_ape_pct']:.2f} %,"
                         f" max {v['max_ape_pct']:.2f} %")
    return "\n".join(lines) + "\n"
