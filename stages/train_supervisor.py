"""DVC stage `train_supervisor`: the LSTM supervisor of thesis 4.2 and the supervised RLS."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from hdvmass.errors import run_user_command
from hdvmass.config import load_params
from hdvmass.io.train_supervisor import train_all


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--params", type=Path, default=Path("params.yaml"))
    ap.add_argument("--labelled", type=Path, required=True)
    ap.add_argument("--raw", type=Path, required=True, help="raw datasets (the WLTC 12 t run)")
    ap.add_argument("--models", type=Path, required=True)
    ap.add_argument("--metrics", type=Path, required=True)
    args = ap.parse_args(argv)

    def work() -> None:
        res = train_all(load_params(args.params), args.labelled, args.raw, args.models, args.metrics)
        for v, r in res.items():
            print(f"{v}: test accuracy {r['test']['accuracy']:.4f} precision {r['test']['precision']:.4f}; "
                  f"unseen-mass precision {r['unseen_masses']['precision']:.4f}; "
                  f"WLTC 12 t reliable share {r['wltc_12t']['reliable_share']:.3f}, "
                  f"max error when reliable {r['wltc_12t']['supervised_max_abs_pct_err_reliable']:.2f} %; "
                  f"{r['train_s']:.0f} s")

    return run_user_command(work)


if __name__ == "__main__":
    sys.exit(main())
