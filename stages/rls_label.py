"""DVC stage `rls_label`: RLS mass estimate and 0/1 reliability label per sample of the supervisor datasets."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from hdvmass.errors import run_user_command
from hdvmass.config import load_params
from hdvmass.io.rls_label import label_all


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--params", type=Path, default=Path("params.yaml"))
    ap.add_argument("--prepared", type=Path, required=True, help="folder of the prepared datasets")
    ap.add_argument("--out", type=Path, required=True, help="folder for the labelled datasets")
    ap.add_argument("--metrics", type=Path, required=True)
    ap.add_argument("--variants", type=Path, required=True, help="markdown table of the RLS variants")
    args = ap.parse_args(argv)

    def work() -> None:
        for name, m in label_all(load_params(args.params), args.prepared, args.out, args.metrics,
                                 args.variants).items():
            print(f"{name}: reliable {m['reliable_share']:.3f} of all samples, "
                  f"{m['reliable_share_usable']:.3f} of the usable ones")

    return run_user_command(work)


if __name__ == "__main__":
    sys.exit(main())
