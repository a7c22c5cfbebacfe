"""Wall time of one command-line call: `hdvmass compose-params` and `hdvmass estimate --method rls`.

A user who estimates many logs one call each, or switches profiles, pays the
interpreter start and the imports every time. Each command runs ``--repeat``
times in a new process (median and minimum reported); the estimate reads a
60 s, 100 Hz simulated log (the per-log work is a few milliseconds of it, see
``bench_latency.py``). Also records whether the call imported PyTorch.

    python benchmarks/bench_cli_startup.py [--repeat 7] [--json benchmarks/results/cli_startup.json]
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

# the CLI's own entry point, then whether torch came in with it
PROBE = "import sys; from hdvmass.cli import main; rc = main(sys.argv[1:]); print('torch' in sys.modules); sys.exit(rc)"


def _time(argv: list[str], repeat: int) -> dict:
    walls, torch_loaded = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        run = subprocess.run([sys.executable, "-c", PROBE, *argv], capture_output=True, text=True, cwd=ROOT)
        walls.append(time.perf_counter() - t0)
        if run.returncode != 0:
            raise SystemExit(f"{' '.join(argv)}: exit {run.returncode}\n{run.stderr}")
        torch_loaded = run.stdout.strip().splitlines()[-1] == "True"
    return {"median_s": statistics.median(walls), "min_s": min(walls), "runs_s": [round(w, 3) for w in walls],
            "imports_torch": torch_loaded}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--json", type=Path, default=ROOT / "benchmarks" / "results" / "cli_startup.json")
    args = ap.parse_args(argv)
    import yaml

    from hdvmass.physics.vehicle import VehicleParams
    from hdvmass.sensor.simlogs import random_pedal_logs

    veh = VehicleParams.from_dict(yaml.safe_load((ROOT / "conf" / "vehicle" / "truck.yaml").read_text()))
    df, _ = random_pedal_logs(veh, [9000.0], 60.0, seed=5)[0]
    with tempfile.TemporaryDirectory(prefix="hdvmass-startup-") as tmp:
        log = Path(tmp) / "log.parquet"
        df.drop(columns=[c for c in df.columns if c.startswith("true_")]).to_parquet(log, index=False)
        result = {
            "python": platform.python_version(), "machine": platform.processor() or platform.machine(),
            "repeat": args.repeat,
            "compose_params": _time(["compose-params", "--out", str(Path(tmp) / "params.yaml")], args.repeat),
            "estimate_rls_60s_log": _time(["estimate", str(log), "--vehicle", "truck", "--method", "rls",
                                           "--out", str(Path(tmp) / "est.parquet")], args.repeat),
        }
    for name in ("compose_params", "estimate_rls_60s_log"):
        r = result[name]
        print(f"{name}: median {r['median_s']:.2f} s, min {r['min_s']:.2f} s, imports torch: {r['imports_torch']}")
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(result, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
