"""Edge of ``hdvmass estimate`` and ``hdvmass export-onnx``: files in, the virtual sensor, files out.

Reading: a log (Parquet or CSV, DESIGN section 4 columns, one run, any
sample rate), a vehicle (a name under ``conf/vehicle`` or a YAML file) and a
checkpoint (weights-only load; refused when made for another vehicle or with
other inputs). Writing: the per-sample estimate (``t_s, mass_kg,
mass_std_kg, reliable``) as Parquet or CSV, atomically - written to a
temporary file beside the target and renamed over it only when complete, so
an error never clobbers an existing file - and only after the estimate
exists. Every user error is a :class:`~hdvmass.errors.HdvmassError`.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import stat
from pathlib import Path
from typing import Any

import pandas as pd
import yaml

from hdvmass.io.atomic import atomic_save
from hdvmass.errors import ConfigError, DataError, HdvmassError, run_user_command

__all__ = ["METHODS", "add_sensor_commands", "estimate_file", "export_onnx_file", "format_summary", "load_vehicle",
           "read_log", "run_sensor_command", "write_trace"]

METHODS = ("rls", "supervised-rls", "lstm")
OUT_SUFFIXES = (".parquet", ".csv")


def read_log(path: str | os.PathLike[str]) -> pd.DataFrame:
    """A log as a DataFrame; refuses a missing, empty or unreadable file with its name."""
    path = Path(path)
    if path.is_dir():
        raise DataError(f"{path}: is a directory; expected a log file (.parquet or .csv)")
    if not path.is_file():
        raise DataError(f"{path}: no such log file")
    if path.stat().st_size == 0:
        raise DataError(f"{path}: the file is empty (0 bytes)")
    suffix = path.suffix.lower()
    try:
        if suffix in (".parquet", ".pq"):
            return pd.read_parquet(path)
        if suffix == ".csv":
            df = pd.read_csv(path)
    except pd.errors.EmptyDataError:
        raise DataError(f"{path}: the CSV file has no columns (empty)") from None
    except Exception as exc:  # noqa: BLE001 - readers raise many kinds on a corrupt file
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
        raise DataError(f"{path}: not a readable {suffix[1:]} log ({type(exc).__name__}: {first[:200]})") from None
    if suffix != ".csv":
        raise DataError(f"{path}: unknown log format {suffix!r}: expected .parquet or .csv")
    if len(df.columns) == 1:
        # one column: a header like "t_s;speed_mps;..." read whole
        head = str(df.columns[0])
        for sep, what in ((";", "semicolon"), ("\t", "tab"), ("|", "pipe")):
            if sep in head:
                raise DataError(f"{path}: the CSV header {head[:60]!r} is {what}-separated: expected "
                                "comma-separated columns (and '.' as the decimal point)")
    return df


def load_vehicle(name_or_yaml: str):
    """A vehicle by name (``conf/vehicle/<name>.yaml``) or from a YAML file."""
    from hdvmass.config import CONF_DIR
    from hdvmass.physics.vehicle import VehicleParams

    path = Path(name_or_yaml)
    if path.suffix.lower() not in (".yaml", ".yml"):
        known = sorted(p.stem for p in (CONF_DIR / "vehicle").glob("*.yaml"))
        if name_or_yaml not in known:
            raise ConfigError(f"--vehicle {name_or_yaml!r}: unknown vehicle; expected one of {known} "
                              "or a vehicle YAML file")
        path = CONF_DIR / "vehicle" / f"{name_or_yaml}.yaml"
    if not path.is_file():
        raise ConfigError(f"--vehicle {path}: no such file")
    try:
        raw = yaml.safe_load(path.read_text(encoding="utf-8"))
    except UnicodeDecodeError as exc:
        raise ConfigError(f"--vehicle {path}: not UTF-8 text (byte 0x{exc.object[exc.start]:02x} at offset "
                          f"{exc.start}); expected a UTF-8 YAML file") from None
    except yaml.YAMLError as exc:
        raise ConfigError(f"--vehicle {path}: not valid YAML ({str(exc).splitlines()[0]})") from None
    if not isinstance(raw, dict):
        raise ConfigError(f"--vehicle {path}: expected a mapping of vehicle parameters")
    try:
        return VehicleParams.from_dict(raw)
    except ConfigError as exc:
        # one line naming the file; pydantic reports each bad field on a line of its own
        raise ConfigError(f"--vehicle {path}: " + "; ".join(str(exc).splitlines())) from None


def _checkpoint(path: Path, kind: str, vehicle_name: str):
    from hdvmass.learning.checkpoint import load_checkpoint

    if path.is_dir():
        pattern = "supervisor*.pt" if kind == "supervisor" else "estimator_*.pt"
        found = sorted(path.glob(pattern))
        if len(found) != 1:
            raise ConfigError(f"--model {path}: a directory with {len(found)} {pattern} files "
                              f"{[p.name for p in found]}; name one file")
        path = found[0]
    return load_checkpoint(path, expected_kind=kind, expected_vehicle=vehicle_name)


def _model_settings(model: str | None, read):
    """``read()`` (a checkpoint's run settings), its refusal naming the --model file."""
    try:
        return read()
    except HdvmassError as exc:
        raise type(exc)(f"--model {model}: {exc}") from None


def _check_out(out: Path | None, suffixes: tuple[str, ...] = OUT_SUFFIXES,
               keep: Path | None = None) -> None:
    """A writable output file name; ``keep``: an input the output must not replace."""
    if out is None:
        return
    if out.suffix.lower() not in suffixes:
        raise ConfigError(f"--out {out}: unknown format {out.suffix!r}; expected one of {list(suffixes)}")
    if out.exists() and out.is_dir():
        raise ConfigError(f"--out {out}: is a directory; expected a file name")
    if out.exists() and not (out.stat().st_mode & stat.S_IWUSR):
        # the atomic rename would replace it all the same (it needs only the directory writable)
        raise ConfigError(f"--out {out}: the existing file is read-only; expected a writable file or a new name")
    if out.is_symlink() and not out.exists():
        raise ConfigError(f"--out {out}: a link to {os.readlink(out)}, which does not exist; expected a file name")
    if not out.parent.exists():
        raise ConfigError(f"--out {out}: directory {out.parent} does not exist")
    if not out.parent.is_dir():
        raise ConfigError(f"--out {out}: {out.parent} is a file, not a directory")
    if keep is not None and out.exists() and keep.exists() and os.path.samefile(out, keep):
        raise ConfigError(f"--out {out}: is the input {keep} itself; expected another file name "
                          "(the input would be replaced by the estimate)")


def _save(path: Path, save) -> Path:
    """atomic_save, with the operating system's refusal (disk full, permissions) as a user error."""
    try:
        return atomic_save(path, save)
    except OSError as exc:
        raise _write_error(path, exc) from None


def _write_error(path: Path, exc: OSError) -> DataError:
    return DataError(f"--out {path}: could not write ({exc.strerror or type(exc).__name__}); "
                     "an existing file there is unchanged")


def write_trace(path: str | os.PathLike[str], table: pd.DataFrame) -> Path:
    """Write the per-sample estimate atomically as Parquet or CSV."""
    path = Path(path)
    _check_out(path)
    if path.suffix.lower() == ".csv":
        return _save(path, lambda tmp: table.to_csv(tmp, index=False))
    return _save(path, lambda tmp: table.to_parquet(tmp, index=False))


def estimate_file(log_path: str | os.PathLike[str], vehicle: str, method: str, model: str | None = None,
                  out: str | os.PathLike[str] | None = None, rls_variant: str = "sliding_window",
                  max_gap_s: float = 0.2, average_s: float | None = None, update: str = "window",
                  offset: str | None = None, slip_correction: bool = False):
    """The virtual sensor over one log file; returns the :class:`~hdvmass.sensor.batch.EstimateTrace`.

    ``update`` (``--method rls`` only): ``"window"``, the RLS's own estimate, or ``"pooled"``, one fit
    with a constant term over every selected sample since the last long standstill
    (:mod:`hdvmass.sensor.pooled`).

    ``offset`` (the RLS methods): ``"pooled"`` takes the pooled fit's constant term off eq. 4.1's y before the
    RLS (:attr:`~hdvmass.sensor.config.RlsSensorConfig.offset`), ``"none"`` fits eq. 4.1 as the thesis writes
    it; None: ``"pooled"`` for the supervised RLS (``"none"`` with Vahidi's variant, which has its own
    constant term), ``"none"`` for the plain RLS.

    ``slip_correction`` (the RLS methods): take the driven wheels' slip, modelled from the vehicle file's tyres,
    off the speed before it is differentiated (:attr:`~hdvmass.sensor.config.RlsSensorConfig.slip_correction`).

    ``average_s`` (supervised RLS only): seconds of reliable time the estimate averages the RLS over;
    None: the value the supervisor checkpoint carries (the stage's ``supervisor.average_reliable_s``).
    """
    from hdvmass.sensor import batch
    from hdvmass.sensor.config import RlsSensorConfig
    from hdvmass.sensor.log_check import check_log

    if method not in METHODS:
        raise ConfigError(f"--method {method!r}: expected one of {list(METHODS)}")
    out_path = Path(out) if out is not None else None
    if not (isinstance(max_gap_s, (int, float)) and math.isfinite(max_gap_s) and max_gap_s >= 0):
        raise ConfigError(f"--max-gap-s {max_gap_s}: expected a finite number of seconds >= 0")
    if average_s is not None:
        if method != "supervised-rls":
            raise ConfigError(f"--average-s {average_s:g}: only --method supervised-rls averages its RLS estimate")
        if not (math.isfinite(average_s) and average_s >= 0):
            raise ConfigError(f"--average-s {average_s}: expected a finite number of seconds >= 0")
    if update not in ("window", "pooled"):
        raise ConfigError(f"--update {update!r}: expected 'window' or 'pooled'")
    if update == "pooled" and method != "rls":
        raise ConfigError(f"--update pooled with --method {method}: only --method rls has the pooled fit")
    if offset is not None and offset not in ("none", "pooled"):
        raise ConfigError(f"--offset {offset!r}: expected 'none' or 'pooled'")
    if offset is not None and method == "lstm":
        raise ConfigError(f"--offset {offset} with --method lstm: only the RLS methods correct eq. 4.1's offset")
    if not isinstance(slip_correction, bool):
        raise ConfigError(f"slip_correction = {slip_correction!r}: expected true or false")
    if slip_correction and method == "lstm":
        raise ConfigError("--slip-correction with --method lstm: only the RLS methods differentiate the speed; "
                          "the networks learnt the wheel-speed signal as it is")
    if offset is None:
        # Vahidi's variant fits its own intercept, so it has nothing to correct
        offset = "pooled" if method == "supervised-rls" and rls_variant != "vahidi" else "none"
    # before any work: a bad --out must not cost the estimate, nor overwrite the log
    _check_out(out_path, keep=Path(log_path))
    veh = load_vehicle(vehicle)
    # the supervised RLS runs the selection of the RLS its supervisor was trained on (hdvmass.sensor.batch.THESIS_RLS;
    # by default with the offset correction, SUPERVISED_RLS); the
    # pooled fit the same selection: the accelerator pressed (a retarder may act unseen with it released), no
    # drive-force selection (the intercept is identified by the spread of phi, RlsSensorConfig)
    if method == "supervised-rls" or update == "pooled":
        from dataclasses import replace

        config = replace(batch.THESIS_RLS, variant=rls_variant, update=update, offset=offset,
                         slip_correction=slip_correction)
    else:
        # the sensor default: the drive-force selection for the one-parameter variants, none for Vahidi
        config = RlsSensorConfig(variant=rls_variant, offset=offset, slip_correction=slip_correction)
    ckpt = None
    if method == "rls" and model is not None:
        # the plain RLS has no learned part: a checkpoint given here was meant for another method
        raise ConfigError(f"--model {model}: --method rls takes no checkpoint; use --method supervised-rls "
                          "(a supervisor) or --method lstm (an estimator)")
    if method != "rls":
        if model is None:
            raise ConfigError(f"--method {method} needs --model PATH "
                              f"({'a supervisor' if method == 'supervised-rls' else 'an estimator'} checkpoint)")
        ckpt = _checkpoint(Path(model), "supervisor" if method == "supervised-rls" else "estimator", veh.name)
    df = read_log(log_path)
    name = str(log_path)
    if method == "lstm":
        assert ckpt is not None
        settings = _model_settings(model, lambda: batch.LearnedSettings.from_checkpoint(ckpt))
        from hdvmass.dataprep.derived import source_columns

        # a derived input (the slope of the speed) is computed from its logged source; the gear only where
        # it selects the windows (not for the bus network, whose every window counts)
        needed = list(dict.fromkeys([*source_columns(ckpt.feature_names), "speed_mps",
                                     *(["gear"] if settings.require_criteria else [])]))
        log = check_log(df, veh, needed, name, max_gap_s)
        trace = batch.learned_trace(log, veh, ckpt, settings, config)
    else:
        needed = batch.rls_required(config)
        if ckpt is not None:
            needed += [f for f in batch.supervisor_log_columns(ckpt) if f not in needed]
        log = check_log(df, veh, needed, name, max_gap_s)
        if ckpt is None:
            trace = batch.rls_trace(log, veh, config)
        else:
            settings = _model_settings(model, lambda: batch.SupervisorSettings.from_checkpoint(ckpt,
                                                                                            average_s=average_s))
            trace = batch.supervised_trace(log, veh, ckpt, settings, config)
    if out_path is not None:
        write_trace(out_path, trace.table())
    return trace


def format_summary(summary: dict[str, Any]) -> str:
    m, s = summary["final_mass_kg"], summary["final_mass_std_kg"]
    pause = summary.get("pause_samples", 0)
    paused = f"; {pause} of them put back where 't_s' paused" if pause else ""
    lines = [
        f"method          {summary['method']}",
        f"final estimate  {m:.0f} kg +- {s:.0f} kg (1 std, {100 * s / m:.1f} %)"
        f"{'' if summary['final_reliable'] else '  [not reliable]'}",
        *([f"note            {summary['note']}"] if summary.get("note") else []),
        *([f"update          mean RLS mass over the last {summary['average_s']:g} s of reliable samples"
           if summary["average_s"] > 0 else "update          the latest reliable RLS estimate (thesis figure 4.1)"]
          if "average_s" in summary else []),
        *([f"update          one fit with a constant term over every selected sample since the last standstill "
           f"of {summary['standstill_s']:g} s"] if summary.get("update") == "pooled" else []),
        *([f"offset          {summary['final_offset_mps2']:+.4f} m/s^2 taken off eq. 4.1's y (the pooled fit's "
           "constant term)"] if "final_offset_mps2" in summary else []),
        *(["slip            the driven wheels' modelled slip taken off the speed"]
          if summary.get("slip_correction") else []),
        f"reliable        {100 * summary['reliable_share']:.1f} % of the {summary['duration_s']:.0f} s log",
        f"samples         {summary['n_samples']} at {summary.get('rate_hz', float('nan')):g} Hz"
        f", {summary.get('masked_samples', 0)} masked (filled gaps{paused})",
    ]
    return "\n".join(lines)


def export_onnx_file(model: str | os.PathLike[str], out: str | os.PathLike[str] | None = None) -> Path:
    """Export a supervisor or estimator checkpoint's step function as ONNX (default: MODEL with .onnx)."""
    from hdvmass.learning.checkpoint import checkpoint_from_dict, read_checkpoint_dict
    from hdvmass.sensor.onnx_export import save_onnx_step

    path = Path(model)
    if path.is_dir():
        raise DataError(f"{path}: is a directory; expected a checkpoint file (.pt)")
    if not path.is_file():
        raise DataError(f"{path}: checkpoint file not found")
    out_path = Path(out) if out is not None else path.with_suffix(".onnx")
    _check_out(out_path, (".onnx",), keep=path)
    data = read_checkpoint_dict(path)
    kind = data.get("kind") if isinstance(data, dict) else None
    if kind not in ("supervisor", "estimator"):
        raise DataError(f"{path}: not an hdvmass supervisor or estimator checkpoint (kind = {kind!r})")
    vehicle = data.get("vehicle")
    if not isinstance(vehicle, str) or not vehicle:
        raise DataError(f"{path}: vehicle = {vehicle!r}: expected the name of the vehicle it was trained for")
    ckpt = checkpoint_from_dict(data, expected_kind=kind, expected_vehicle=vehicle, source=str(path))
    try:
        return save_onnx_step(ckpt, out_path)
    except OSError as exc:
        raise _write_error(out_path, exc) from None


def add_sensor_commands(sub: argparse._SubParsersAction) -> None:
    """The ``estimate`` and ``export-onnx`` subcommands."""
    es = sub.add_parser("estimate", help="virtual load sensor: estimate the mass over a CAN log")
    es.add_argument("log", type=Path, help="Parquet or CSV log, DESIGN section 4 columns, one run")
    es.add_argument("--vehicle", required=True, help="vehicle name (conf/vehicle) or a vehicle YAML file")
    es.add_argument("--method", required=True, choices=METHODS)
    es.add_argument("--model", default=None, help="supervisor (supervised-rls) or estimator (lstm) checkpoint")
    es.add_argument("--out", type=Path, default=None, help="per-sample estimate, .parquet or .csv")
    es.add_argument("--rls-variant", default="sliding_window",
                    choices=("sliding_window", "constant_forgetting", "exponential_resetting", "vahidi"))
    es.add_argument("--max-gap-s", type=float, default=0.2, help="NaN runs, dropouts to 0 and pauses in t_s up to this long are masked, longer ones refused")
    es.add_argument("--average-s", type=float, default=None,
                    help="supervised-rls: average the RLS over this many seconds of reliable time "
                         "(default: the supervisor checkpoint's; 0: the latest reliable estimate, thesis figure 4.1)")
    es.add_argument("--update", default="window", choices=("window", "pooled"),
                    help="rls: 'window' (default): the RLS's own estimate; 'pooled': one least-squares fit with "
                         "a constant force term over every selected sample since the last standstill of 2 min "
                         "(the mass changes only while the vehicle stands)")
    es.add_argument("--offset", default=None, choices=("none", "pooled"),
                    help="rls, supervised-rls: 'pooled' takes the constant force error (the ECU torque's offset) "
                         "off eq. 4.1 with the pooled fit's constant term before the RLS; 'none': eq. 4.1 as the "
                         "thesis writes it (default: pooled for supervised-rls, none for rls and for the vahidi variant)")
    es.add_argument("--slip-correction", action="store_true",
                    help="rls, supervised-rls: take the driven wheels' slip, modelled from the vehicle file's slip "
                         "stiffness and driven-axle share, off the speed before it is differentiated (the mass "
                         "otherwise reads 0.5-2 %% low; wrong by as much the other way if the tyres slip much "
                         "less than the file says)")
    es.add_argument("--json", action="store_true", help="print the summary as JSON")
    ox = sub.add_parser("export-onnx", help="export a checkpoint's one-step function as ONNX")
    ox.add_argument("model", type=Path)
    ox.add_argument("--out", type=Path, default=None)


def run_sensor_command(args: argparse.Namespace) -> int:
    """Run ``estimate`` / ``export-onnx``; a user error prints one line and returns 2 (a file system's
    refusal: 1, :func:`hdvmass.errors.run_user_command`)."""
    def work() -> None:
        if args.command == "estimate":
            trace = estimate_file(args.log, args.vehicle, args.method, args.model, args.out, args.rls_variant,
                                  args.max_gap_s, args.average_s, args.update, args.offset, args.slip_correction)
            summary = trace.summary()
            print(json.dumps(summary, indent=1) if args.json else format_summary(summary))
            if args.out is not None:
                print(f"per-sample estimate written to {args.out}")
        else:
            path = export_onnx_file(args.model, args.out)
            print(f"ONNX step function written to {path}")

    return run_user_command(work)
