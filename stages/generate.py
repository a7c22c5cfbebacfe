"""DVC stage `generate`: simulate every dataset of params.yaml into data/raw/<name>.parquet."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from hdvmass.errors import run_user_command
from hdvmass.config import generate_config, load_params
from hdvmass.io.generate import generate_all


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--params", type=Path, default=Path("params.yaml"))
    ap.add_argument("--out", type=Path, required=True, help="folder for the dataset files")
    ap.add_argument("--only", nargs="*", help="generate only these datasets")
    args = ap.parse_args(argv)

    def work() -> None:
        cfg = generate_config(load_params(args.params))
        generate_all(cfg, args.out, only=args.only)

    return run_user_command(work)


if __name__ == "__main__":
    sys.exit(main())
