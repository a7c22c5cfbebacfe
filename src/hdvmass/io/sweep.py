"""Edge of the estimator sweeps: Hydra multirun <-> MLflow parent/child runs, and the sweep table.

A Hydra multirun of ``python -m hdvmass.sweep`` is one MLflow parent run
with one child per job (DESIGN section 7):

* :class:`MlflowSweepCallback` (``hydra.callbacks`` of
  ``conf/estimator_sweep.yaml``) creates the SQLite store once and the
  parent run in the launching process, before any job starts
  (``on_multirun_start``: parallel jobs opening a fresh store race on its
  schema migrations). The parent's id reaches the jobs through the
  environment (:data:`PARENT_ENV`, inherited by joblib's worker processes
  and by SLURM jobs submitted afterwards) and a file in the sweep folder
  (for launchers that do not pass the environment on);
* :func:`run_sweep_job` trains one network per job as a child run;
* :func:`sweep_table` reads a parent's children back into the table of
  thesis 5.3/5.4: one row per job, training and validation error in %.
"""

from __future__ import annotations

import atexit
import copy
import os
import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from hdvmass.errors import ConfigError, HdvmassError

__all__ = [
    "PARENT_ENV",
    "PARENT_FILE",
    "MlflowSweepCallback",
    "find_parent_run",
    "format_sweep_table",
    "prepared_folder",
    "run_sweep_job",
    "sweep_params",
    "sweep_table",
]

PARENT_ENV = "HDVMASS_SWEEP_PARENT_RUN_ID"
PARENT_FILE = "mlflow_parent_run_id"
DEFAULT_SWEEP_EXPERIMENT = "estimator_sweep"

try:  # the callback base class; hydra is a dependency, this only keeps imports cheap elsewhere
    from hydra.experimental.callback import Callback as _HydraCallback
except ImportError:  # pragma: no cover
    _HydraCallback = object  # type: ignore[assignment,misc]


def _sweep_section(config: Any) -> dict[str, Any]:
    from omegaconf import OmegaConf

    sweep = OmegaConf.to_container(config.sweep, resolve=True) if "sweep" in config else {}
    return dict(sweep or {})


class MlflowSweepCallback(_HydraCallback):  # type: ignore[misc]
    """Opens the sweep's MLflow parent run before the jobs and closes it after them."""

    def __init__(self) -> None:
        self._context: Any = None
        self._parent: Any = None

    def __getstate__(self) -> dict[str, Any]:
        # Launchers pickle the Hydra context, callbacks included, to ship it
        # to the workers; the open run stays with the launching process.
        return {"_context": None, "_parent": None}

    def on_multirun_start(self, config: Any, **kwargs: Any) -> None:
        from hdvmass.errors import report_user_error
        from hdvmass.io.tracking import ensure_database, sweep_parent

        sweep = _sweep_section(config)
        overrides = list(config.hydra.overrides.task) if "hydra" in config else []
        if not any(_override_key(o) == "sweep.prepared" for o in overrides):
            # Run from another folder, every job would fail on the missing data after the store, the
            # parent run and the multirun folder were created there: refuse before any of them.
            try:
                prepared_folder(sweep)
            except ConfigError as exc:
                raise SystemExit(report_user_error(exc)) from None
        uri = ensure_database()
        self._context = sweep_parent(
            str(sweep.get("experiment") or DEFAULT_SWEEP_EXPERIMENT),
            str(sweep.get("name") or "sweep"),
            params={"overrides": " ".join(overrides), "network": sweep.get("network"),
                    "launcher": str(config.hydra.launcher._target_) if "hydra" in config else ""},
            tags={"hdvmass.sweep": sweep.get("name")},
            uri=uri,
        )
        self._parent = self._context.__enter__()
        run_id = self._parent.run_id
        os.environ[PARENT_ENV] = run_id
        sweep_dir = Path(str(config.hydra.sweep.dir))
        sweep_dir.mkdir(parents=True, exist_ok=True)
        (sweep_dir / PARENT_FILE).write_text(run_id + "\n")
        # A job that fails stops the multirun before on_multirun_end: the
        # parent must not stay RUNNING.
        atexit.register(self._close_failed)

    def on_multirun_end(self, config: Any, **kwargs: Any) -> None:
        if self._context is not None:
            self._context.__exit__(None, None, None)
            self._context = None
        os.environ.pop(PARENT_ENV, None)

    def _close_failed(self) -> None:
        if self._context is not None:
            err = RuntimeError("multirun ended before all jobs finished")
            try:
                self._context.__exit__(RuntimeError, err, None)
            except RuntimeError:
                pass
            self._context = None


def _override_key(override: str) -> str:
    """``+sweep.prepared=a,b`` -> ``sweep.prepared``."""
    return override.split("=", 1)[0].lstrip("+~")


def prepared_folder(sweep: Mapping[str, Any]) -> Path:
    """The sweep's prepared data folder (``sweep.prepared``), refused when it is not there."""
    prepared = Path(str(sweep.get("prepared") or "data/prepared"))
    if not prepared.is_dir():
        raise ConfigError(f"sweep.prepared = {str(prepared)!r}: no such folder; expected the prepared datasets "
                          f"(`dvc repro preprocess`), relative to the folder the sweep runs in ({Path.cwd()})")
    return prepared


def _parent_run_id() -> str | None:
    """The parent of this job: environment first, else the file in the sweep folder."""
    from hydra.core.hydra_config import HydraConfig

    run_id = os.environ.get(PARENT_ENV)
    if run_id:
        return run_id
    if not HydraConfig.initialized():
        return None
    hc = HydraConfig.get()
    if str(hc.mode) != "RunMode.MULTIRUN":
        return None
    f = Path(str(hc.sweep.dir)) / PARENT_FILE
    return f.read_text().strip() if f.exists() else None


def sweep_params(config: Mapping[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    """(project params with the sweep row applied, the sweep section) from a composed app config."""
    from hdvmass.learning.sweep_rows import THESIS_BUS_EPOCHS, apply_row

    params = copy.deepcopy(dict(config))
    sweep = dict(params.pop("sweep", {}) or {})
    params.pop("hydra", None)
    network = str(sweep.get("network") or "bus")
    te = params.get("train_estimator")
    if not isinstance(te, dict):
        raise ConfigError("sweep: the configuration has no train_estimator section")
    te["networks"] = [network]
    row_index = sweep.get("row")
    if row_index is not None:
        rows = sweep.get("rows") or []
        if isinstance(row_index, bool) or not isinstance(row_index, int) or not 0 <= row_index < len(rows):
            raise ConfigError(f"sweep.row = {row_index!r}: expected an index into the {len(rows)} rows of sweep.rows")
        block = "bus" if network == "bus" else "truck"
        te[block] = apply_row(te[block], rows[row_index], int(sweep.get("thesis_epochs") or THESIS_BUS_EPOCHS))
        sweep["row_values"] = dict(rows[row_index])
    return params, sweep


def _run_name(spec: Any, sweep: Mapping[str, Any], job_num: int | None) -> str:
    t = spec.train
    head = f"row {sweep['row']}" if sweep.get("row") is not None else (f"job {job_num}" if job_num is not None else "run")
    return (f"{head}: {spec.sequence_s:g} s {spec.net.cell} {spec.net.hidden_units} lr {t.lr_initial:g}"
            f" drop {t.lr_drop_factor:g}/{t.lr_drop_period_epochs}")


def run_sweep_job(config: Any) -> float:
    """One Hydra job: train the sweep's network on the prepared data, as a child of the sweep's parent.

    Returns the validation mean abs % error (what a Hydra optimiser sweeper would minimise).
    """
    from hydra.core.hydra_config import HydraConfig
    from omegaconf import OmegaConf

    from hdvmass.io.tracking import ensure_database
    from hdvmass.io.train_estimator import Tracking, checkpoint_path, train_network
    from hdvmass.learning.estimator_config import estimator_specs

    raw = OmegaConf.to_container(config, resolve=True)
    params, sweep = sweep_params(raw)  # type: ignore[arg-type]
    try:
        (spec,) = estimator_specs(params)
    except ConfigError as exc:
        # the sweep sets train_estimator.networks from sweep.network: name the key the user set
        raise ConfigError(f"sweep.network = {sweep.get('network')!r}: {exc}") from None
    prepared = prepared_folder(sweep)
    job_num, out_dir, overrides = None, Path("."), []
    if HydraConfig.initialized():
        hc = HydraConfig.get()
        out_dir = Path(str(hc.runtime.output_dir))
        overrides = list(hc.overrides.task)
        if str(hc.mode) == "RunMode.MULTIRUN":
            job_num = int(hc.job.num)
    parent = _parent_run_id()
    uri = ensure_database() if parent is None else None
    row = sweep.get("row_values", {})
    extra = {
        "sweep": {"name": sweep.get("name"), "row": sweep.get("row"), "job_num": job_num,
                  "overrides": " ".join(overrides),
                  **{k: row[k] for k in ("thesis_train_error_pct", "thesis_val_error_pct",
                                         "drop_period_thesis_iterations") if k in row}},
    }
    tracking = Tracking(str(sweep.get("experiment") or DEFAULT_SWEEP_EXPERIMENT), parent, uri,
                        {"hdvmass.sweep": str(sweep.get("name"))})
    summary = train_network(spec, prepared,
                            checkpoint_path(out_dir, spec.name), tracking,
                            run_name=_run_name(spec, sweep, job_num), extra_params=extra,
                            log_every_epochs=int(sweep.get("log_every_epochs") or 0))
    print(f"{_run_name(spec, sweep, job_num)}: train {summary['train_mape_pct']:.2f} %"
          f" val {summary['val_mape_pct']:.2f} % ({summary['epochs_run']} epochs, {summary['wall_s']:.0f} s)",
          flush=True)
    return float(summary["val_mape_pct"])


# ---------------------------------------------------------------------------
# Reading a sweep back
# ---------------------------------------------------------------------------

_RUN_ID = re.compile(r"^[0-9a-f]{32}$")


def find_parent_run(client: Any, parent: str, experiment: str | None = None) -> Any:
    """The parent run named ``parent`` (latest of that name) or with that run id."""
    from mlflow.exceptions import MlflowException

    if _RUN_ID.match(parent):
        try:
            return client.get_run(parent)
        except MlflowException:
            pass
    names = [experiment] if experiment else [e.name for e in client.search_experiments()]
    ids = [e.experiment_id for n in names if (e := client.get_experiment_by_name(n)) is not None]
    if not ids:
        raise ConfigError(f"sweep-table: no parent run {parent!r}: experiment {experiment!r} not found in the "
                          "tracking store")
    safe = parent.replace("'", "\\'")
    runs = client.search_runs(ids, filter_string=f"tags.`mlflow.runName` = '{safe}'",
                              order_by=["attributes.start_time DESC"], max_results=50)
    runs = [r for r in runs if "mlflow.parentRunId" not in r.data.tags]
    if not runs:
        raise ConfigError(f"sweep-table: no parent run named or with id {parent!r}"
                          f"{f' in experiment {experiment!r}' if experiment else ''}")
    return runs[0]


_COLUMNS = [
    # (header, source, key, format)
    ("row", "params", "sweep.row", "{}"),
    ("job", "params", "sweep.job_num", "{}"),
    ("network", "params", "name", "{}"),
    ("sequence [s]", "params", "sequence_s", "{:g}"),
    ("cell", "params", "net.cell", "{}"),
    ("cells per layer", "params", "net.hidden_units", "{}"),
    ("parameters (thesis 2.2.9)", "metrics", "parameter_count_thesis", "{:.0f}"),
    ("optimiser", "params", "train.optimiser", "{}"),
    ("initial lr", "params", "train.lr_initial", "{:g}"),
    ("drop factor", "params", "train.lr_drop_factor", "{:g}"),
    ("drop period [epochs]", "params", "train.lr_drop_period_epochs", "{}"),
    ("thesis drop period [iterations]", "params", "sweep.drop_period_thesis_iterations", "{}"),
    ("training error [%]", "metrics", "final_train_mape_pct", "{:.2f}"),
    ("validation error [%]", "metrics", "final_val_mape_pct", "{:.2f}"),
    ("thesis training error [%]", "params", "sweep.thesis_train_error_pct", "{}"),
    ("thesis validation error [%]", "params", "sweep.thesis_val_error_pct", "{}"),
    ("epochs", "metrics", "epochs_run", "{:.0f}"),
    ("best epoch", "metrics", "final_best_epoch", "{:.0f}"),
    ("wall [s]", "metrics", "wall_s", "{:.0f}"),
]


def sweep_table(parent: str, experiment: str | None = None, uri: str | None = None) -> tuple[Any, list[dict[str, str]]]:
    """(parent run, one dict per child job in row/job order) with the columns of the thesis tables."""
    from mlflow import MlflowClient

    from hdvmass.io.tracking import tracking_uri

    uri = uri or tracking_uri()
    if uri.startswith("sqlite:///") and not Path(uri[len("sqlite:///"):]).is_file():
        # MLflow would create an empty store there (and its folder): a table of nothing, in the wrong place
        raise ConfigError(f"--parent {parent}: no MLflow store at {uri} ({Path(uri[len('sqlite:///'):]).resolve()}); "
                          "expected the store the sweep logged to: run from the repository root or set "
                          "MLFLOW_TRACKING_URI")
    try:
        client = MlflowClient(tracking_uri=uri)
        run = find_parent_run(client, parent, experiment)
    except HdvmassError as exc:
        raise type(exc)(f"{exc} (store {uri})") from None
    except Exception as exc:  # noqa: BLE001 - MLflow raises its own kinds for an unknown scheme or a bad store
        first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise ConfigError(f"MLflow store {uri}: {first}; expected sqlite:///PATH or a tracking server URL") from None
    children = client.search_runs([run.info.experiment_id],
                                  filter_string=f"tags.`mlflow.parentRunId` = '{run.info.run_id}'",
                                  max_results=5000)
    rows = []
    for child in children:
        row: dict[str, str] = {}
        for header, source, key, fmt in _COLUMNS:
            value = getattr(child.data, source).get(key)
            if value is None or value in ("None", ""):
                row[header] = ""
                continue
            try:
                row[header] = fmt.format(float(value) if fmt != "{}" else value)
            except (TypeError, ValueError):
                row[header] = str(value)
        row["status"] = child.info.status
        rows.append(row)

    def order(r: dict[str, str]) -> tuple[int, int, str]:
        def num(s: str) -> int:
            return int(s) if s.lstrip("-").isdigit() else 10**9
        return num(r["row"]), num(r["job"]), r["network"]

    rows.sort(key=order)
    return run, rows


def format_sweep_table(rows: list[dict[str, str]]) -> str:
    """Markdown table; columns empty for every row are left out."""
    if not rows:
        return "(no child runs)\n"
    headers = [h for h in rows[0] if any(r.get(h) for r in rows)]
    lines = ["| " + " | ".join(headers) + " |", "|" + "|".join("---" for _ in headers) + "|"]
    lines += ["| " + " | ".join(r.get(h, "") for h in headers) + " |" for r in rows]
    return "\n".join(lines) + "\n"
