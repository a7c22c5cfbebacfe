"""Generate and preprocess N4's two datasets (``estimator``, ``truck_test``) under extra Hydra overrides,
and train N4 on them over the seed study's seeds.

Shared by the benchmarks that train N4 on data ``dvc repro`` does not make
(``engine_torque_spread.py``, ``limiter_training.py``): it composes
``params.yaml`` with the overrides and only those two datasets into
``WORK/params.yaml``, runs ``stages/generate.py`` into ``WORK/data/raw`` and
``stages/preprocess.py`` into ``WORK/data/prepared``. Each dataset's seed
follows from its name, so runs that the overrides leave alone keep
``dvc repro``'s masses and draws where the catalogue's run order does.
A folder that already holds the prepared test set is reused as it is, and
only if it was composed with the same overrides.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from hdvmass.config import compose_params, load_params  # noqa: E402
from hdvmass.io.params_file import write_params  # noqa: E402

DATASETS = ("estimator", "truck_test")
SEEDS = (20240614, 1, 2, 3)  # the seed study's: the configured seed and three more


def run(cmd: list[str]) -> None:
    print("+", " ".join(cmd), file=sys.stderr, flush=True)
    proc = subprocess.run(cmd, cwd=ROOT)
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed (rc {proc.returncode})")


def prepare_data(work: Path, overrides: list[str]) -> Path:
    """WORK/data with raw/ and prepared/ for N4 under ``overrides``; generated unless already there."""
    data = work / "data"
    params = compose_params(list(overrides))
    params["datasets"] = {k: params["datasets"][k] for k in DATASETS}
    if (data / "prepared" / "truck_test.parquet").exists():
        if load_params(work / "params.yaml") != params:
            raise SystemExit(f"{data}: generated with other parameters than {list(overrides)} compose to now; "
                             "delete the folder to regenerate it, or give these overrides their own --work folder")
        return data
    work.mkdir(parents=True, exist_ok=True)
    write_params(work / "params.yaml", params)
    run([sys.executable, "stages/generate.py", "--params", str(work / "params.yaml"), "--out", str(data / "raw")])
    run([sys.executable, "stages/preprocess.py", "--params", str(work / "params.yaml"), "--raw", str(data / "raw"),
         "--out", str(data / "prepared")])
    return data


def train_n4_seeds(seeds: list[int], work: Path, data: Path, json_path: Path, overrides: list[str]) -> None:
    """Table 5.1's N4 at 5 Hz on each seed, trained on ``data`` (raw/ and prepared/) by ``truck_rate_seeds.py``
    with ``overrides`` (those the data were generated with, so that its std calibration and grid logs simulate
    the same vehicle); rows in ``json_path``."""
    run([sys.executable, "benchmarks/truck_rate_seeds.py", "--rates", "5", "--seeds", *map(str, seeds),
         "--work", str(work), "--data", str(data), "--json", str(json_path),
         *(["--set", *overrides] if overrides else [])])
