"""`hdvmass` console entry point."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from hdvmass.errors import HdvmassError, run_user_command  # noqa: F401  (re-exported)
from hdvmass.io.atomic import write_text_output


def main(argv: list[str] | None = None) -> int:
    try:
        return _main(argv)
    except BrokenPipeError:
        # the reader of the output left (`hdvmass estimate ... | head`): what it wanted it got; the
        # interpreter's own flush at exit must not fail on the closed pipe either (Python's signal docs)
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 0


def _main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="hdvmass", description="Heavy-duty vehicle mass estimation")
    sub = ap.add_subparsers(dest="command", required=True)
    cp = sub.add_parser("compose-params", help="compose conf/ with Hydra into params.yaml")
    cp.add_argument("overrides", nargs="*", help="Hydra overrides, e.g. profile=smoke")
    cp.add_argument("--out", type=Path, default=Path("params.yaml"))
    rp = sub.add_parser("realism", help="print the simulator realism table (markdown)")
    rp.add_argument("--out", type=Path, default=None)
    st = sub.add_parser("sweep-table", help="table 5.3/5.4 of a sweep from its MLflow runs (markdown)")
    st.add_argument("--parent", required=True, help="parent run name (latest of that name) or run id")
    st.add_argument("--experiment", default=None, help="MLflow experiment (default: search all)")
    st.add_argument("--out", type=Path, default=None)
    et = sub.add_parser("estimator-test", help="errors of trained estimators on the truck/bus test windows")
    et.add_argument("--models", type=Path, default=Path("models/estimators"))
    et.add_argument("--prepared", type=Path, default=Path("data/prepared"))
    et.add_argument("--json", type=Path, default=None)
    pt = sub.add_parser("plots-template", help="HTML template for `dvc plots show` with vega inlined (offline)")
    pt.add_argument("--out", type=Path, default=Path("build/dvc_plots_offline.html"))
    pt.add_argument("--npm-dir", type=Path, default=Path("build/npm"), help="where npm installs vega once")
    from hdvmass.io.estimate import add_sensor_commands, run_sensor_command

    add_sensor_commands(sub)  # estimate, export-onnx (the virtual load sensor)
    args = ap.parse_args(argv)

    if args.command in ("estimate", "export-onnx"):
        return run_sensor_command(args)

    if args.command == "plots-template":
        from hdvmass.io.plots_template import write_template

        def template() -> None:
            out = write_template(args.out, args.npm_dir)
            print(f"wrote {out}; use: dvc plots show --html-template {out}")

        return run_user_command(template)
    if args.command == "compose-params":
        from hdvmass.config import compose_params
        from hdvmass.io.params_file import write_params
        from hdvmass.params_check import check_params

        def compose() -> None:
            params = compose_params(args.overrides)
            check_params(params)  # every stage's settings, before the file is replaced
            out = write_params(args.out, params)
            print(f"wrote {out.resolve()} (overrides: {' '.join(args.overrides) or 'none'})")

        return run_user_command(compose)
    if args.command == "realism":
        from hdvmass.evaluation.realism import realism_markdown

        def work() -> None:
            text = realism_markdown()
            if args.out:
                write_text_output(args.out, text)
            print(text)

        return run_user_command(work)
    if args.command == "sweep-table":
        from hdvmass.io.sweep import format_sweep_table, sweep_table

        def table() -> None:
            run, rows = sweep_table(args.parent, args.experiment)
            text = f"sweep {run.info.run_name} ({run.info.run_id}, {run.info.status}), {len(rows)} runs\n\n"
            text += format_sweep_table(rows)
            if args.out:
                write_text_output(args.out, text)
            print(text, end="")

        return run_user_command(table)
    if args.command == "estimator-test":
        import json

        from hdvmass.io.train_estimator import estimator_test_errors, format_test_errors

        def test_sets() -> None:
            errors = estimator_test_errors(args.models, args.prepared)
            if args.json:
                write_text_output(args.json, json.dumps(errors, indent=1) + "\n", "--json")
            print(format_test_errors(errors), end="")

        return run_user_command(test_sets)
    return 1


if __name__ == "__main__":
    sys.exit(main())
