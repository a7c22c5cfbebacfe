"""DVC stage `preprocess`: select, resample, window, split and normalise every raw dataset."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from hdvmass.errors import run_user_command
from hdvmass.config import load_params
from hdvmass.io.preprocess import preprocess_all


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--params", type=Path, default=Path("params.yaml"))
    ap.add_argument("--raw", type=Path, required=True)
    ap.add_argument("--out", type=Path, required=True)
    args = ap.parse_args(argv)
    return run_user_command(lambda: preprocess_all(load_params(args.params), args.raw, args.out))


if __name__ == "__main__":
    sys.exit(main())
