"""DVC stage `train_estimator`: the truck mass estimators N1-N4 and the bus estimator (thesis chapter 5)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from hdvmass.errors import run_user_command
from hdvmass.config import load_params
from hdvmass.io.train_estimator import train_all


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--params", type=Path, default=Path("params.yaml"))
    ap.add_argument("--prepared", type=Path, required=True, help="folder of estimator_R<i>/bus_train Parquet files")
    ap.add_argument("--models", type=Path, required=True, help="folder for estimator_<name>.pt")
    ap.add_argument("--metrics", type=Path, required=True, help="metrics JSON (per network)")
    args = ap.parse_args(argv)
    return run_user_command(lambda: train_all(load_params(args.params), args.prepared, args.models, args.metrics))


if __name__ == "__main__":
    sys.exit(main())
