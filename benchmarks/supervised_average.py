"""How long the supervised RLS should average: the WLTC 12 t figures per averaging window and variant.

The supervised estimate is updated from the RLS while the supervisor says
"reliable" (thesis figure 4.1); ``supervisor.average_reliable_s`` makes that
update the mean RLS mass over the last so many seconds of reliable samples
(0: the latest one, as the thesis). This script runs every supervisor
checkpoint of ``dvc repro`` over the whole WLTC class 2 run at 12 t, as the
``evaluate`` stage does, once per window, and reports the largest error of
the supervised estimate where it is flagged reliable, the same against the
torque-implied mass m (1 + g), the final error and the 95th percentile.

    python benchmarks/supervised_average.py [--windows 0 10 30 60 120] \
        [--json benchmarks/results/supervised_average.json]
"""

from __future__ import annotations

import argparse
import copy
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from hdvmass.config import load_params  # noqa: E402
from hdvmass.io.evaluate import wltc_gain_metrics, whole_cycle_gain, supervisor_checkpoint_path  # noqa: E402
from hdvmass.io.parquet import read_metadata  # noqa: E402
from hdvmass.io.train_supervisor import supervised_wltc, wltc_run  # noqa: E402
from hdvmass.learning.checkpoint import load_checkpoint  # noqa: E402

KEYS = ("supervised_max_abs_pct_err_reliable", "supervised_max_abs_pct_err_reliable_vs_torque_implied",
        "supervised_p95_abs_pct_err_reliable", "supervised_final_abs_pct_err", "reliable_share")


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--params", type=Path, default=ROOT / "params.yaml")
    ap.add_argument("--raw", type=Path, default=ROOT / "data" / "raw")
    ap.add_argument("--models", type=Path, default=ROOT / "models" / "supervisor")
    ap.add_argument("--windows", type=float, nargs="+", default=[0.0, 10.0, 30.0, 60.0, 120.0])
    ap.add_argument("--json", type=Path, default=ROOT / "benchmarks" / "results" / "supervised_average.json")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    params = load_params(args.params)
    sp = params["supervisor"]
    wltc = wltc_run(params, args.raw)
    wltc_path = args.raw / f"{sp['wltc_dataset']}.parquet"
    gain = whole_cycle_gain(wltc_path)
    vehicle = read_metadata(wltc_path)["vehicle"]["name"]
    rows: dict[str, dict[str, dict[str, float]]] = {}
    for variant, vcfg in sp["variants"].items():
        ckpt = load_checkpoint(supervisor_checkpoint_path(args.models, variant), expected_kind="supervisor",
                               expected_vehicle=vehicle, expected_feature_names=list(vcfg["inputs"]))
        thr, rate = float(ckpt.extra["threshold"]), float(ckpt.extra["rate_hz"])
        rows[variant] = {}
        for window_s in args.windows:
            sp_w = copy.deepcopy(sp)
            sp_w["average_reliable_s"] = float(window_s)
            metrics, trace = supervised_wltc(ckpt.model, ckpt.input_normaliser, list(vcfg["inputs"]), wltc, rate, thr,
                                             sp_w, params)
            metrics.update(wltc_gain_metrics(trace, gain))
            rows[variant][f"{window_s:g}"] = {k: float(metrics[k]) for k in KEYS}
            r = rows[variant][f"{window_s:g}"]
            print(f"{variant:10s} average {window_s:5g} s: max where reliable {r[KEYS[0]]:6.2f} % "
                  f"(vs torque-implied {r[KEYS[1]]:5.2f} %), p95 {r[KEYS[2]]:5.2f} %, final {r[KEYS[3]]:5.2f} %")
    report = {"wltc_mass_kg": wltc["mass_kg"], "torque_gain_error_pct": 100 * gain,
              "configured_average_reliable_s": float(sp["average_reliable_s"]), "variants": rows,
              "wall_s": round(time.perf_counter() - t0, 1)}
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(report, indent=1) + "\n")
    return report


if __name__ == "__main__":
    main()
