"""DVC stage `evaluate`: every trained model on its test set, the thesis's tables and figures."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from hdvmass.config import load_params
from hdvmass.errors import run_user_command
from hdvmass.io.evaluate import evaluate_all


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--params", type=Path, default=Path("params.yaml"))
    ap.add_argument("--labelled", type=Path, required=True)
    ap.add_argument("--raw", type=Path, required=True)
    ap.add_argument("--prepared", type=Path, required=True)
    ap.add_argument("--supervisor", type=Path, required=True, help="folder of supervisor*.pt")
    ap.add_argument("--estimators", type=Path, required=True, help="folder of estimator_<name>.pt")
    ap.add_argument("--reports", type=Path, required=True)
    args = ap.parse_args(argv)

    def work() -> None:
        m = evaluate_all(load_params(args.params), args.labelled, args.raw, args.prepared, args.supervisor,
                         args.estimators, args.reports)
        s, r = m["supervisor"], m["supervised_rls"]
        print(f"supervisor: test accuracy {s['test_accuracy']:.4f}, precision {s['test_precision']:.4f}, "
              f"unseen-mass precision {s['unseen_mass_precision']}")
        print(f"supervised RLS, WLTC 12 t: reliable share {r['wltc_12t_reliable_share']:.3f}, "
              f"max error when reliable {r['wltc_12t_max_abs_pct_err_reliable']} %")
        for name, e in m["estimator"].items():
            keys = [k for k in ("t1_t4_max_abs_pct_err", "t1_t4_mean_abs_pct_err", "t5_t6_mean_abs_pct_err",
                                "val_pct_err", "test_mean_abs_pct_err") if k in e]
            print(f"{name}: " + ", ".join(f"{k} {e[k]:.2f}" for k in keys if e[k] is not None))

    return run_user_command(work)


if __name__ == "__main__":
    sys.exit(main())
