"""Sweep app: one estimator training per Hydra job, a multirun as one MLflow parent run.

    python -m hdvmass.sweep -m +sweep=table_5_3                 # thesis table 5.3, joblib, 2 jobs
    python -m hdvmass.sweep -m +sweep=table_5_4                 # thesis table 5.4 (GRU)
    python -m hdvmass.sweep -m +sweep=cell_seeds                # LSTM 15 / GRU 18 over three seeds
    python -m hdvmass.sweep -m sweep.name=cells train_estimator.bus.hidden_units=8,12,16
    python -m hdvmass.sweep -m +sweep=table_5_3 hydra/launcher=slurm hydra.launcher.partition=NAME
    hdvmass sweep-table --parent table_5_3                      # the table from the MLflow runs

The primary config is ``conf/estimator_sweep.yaml``: the project's
``conf/config.yaml`` plus a ``sweep`` section (name, network, prepared data
folder, table rows). Jobs read the prepared data of ``dvc repro``
(``sweep.prepared``) and write nothing DVC tracks: checkpoints go to the
job's folder under ``multirun/<name>/`` and to MLflow.
"""

from __future__ import annotations

from pathlib import Path

import hydra
from omegaconf import DictConfig

# conf/ of the repository (src layout: src/hdvmass/sweep.py -> repo root)
CONF_DIR = str(Path(__file__).resolve().parents[2] / "conf")


@hydra.main(config_path=CONF_DIR, config_name="estimator_sweep", version_base="1.3")
def main(cfg: DictConfig) -> float:
    from hdvmass.errors import USER_ERRORS, report_user_error
    from hdvmass.io.sweep import run_sweep_job

    try:
        return run_sweep_job(cfg)
    except USER_ERRORS as exc:
        # one line, as every other command gives it, instead of Hydra's job traceback (the job's value is
        # the sweep's objective, so run_user_command, which returns an exit code, does not fit here)
        raise SystemExit(report_user_error(exc)) from None


if __name__ == "__main__":
    main()
