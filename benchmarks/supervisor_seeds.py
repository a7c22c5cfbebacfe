"""How much the supervisor's training depends on its seed, and what settles it.

The supervisor (thesis 4.2: 2 x 8 LSTM, per-step sigmoid, Adam 0.005 on
batches of 16 here) starts on a plateau: saying "reliable" everywhere is
already right on the majority of the steps (79.4 % of the validation steps
of the 12 t data are labelled reliable), and precise only at that share.
Whether and when a training leaves the plateau depends on the seed. This
script trains one variant for each seed and clipping setting on the
labelled data of the pipeline (``dvc repro`` first) for each seed and
each training setting (``--configs``: overrides of ``supervisor.train``,
``key=value`` joined by commas; an empty string is the configured
schedule), and records the validation accuracy along the way, the best
validation loss, and the test windows' precision and recall at the
threshold the stage would choose (the lowest reaching
``supervisor.target_precision`` on validation).

    python benchmarks/supervisor_seeds.py [--variant thesis] [--seeds 0 1 2]
        [--configs "grad_clip_norm=null" ""] [--epochs 150] [--jobs 2]
        [--json benchmarks/results/supervisor_seeds_thesis.json]

Trainings run side by side on ``--jobs`` processes, one torch thread each,
like the stage.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

CHECK_EPOCHS = (10, 20, 40, 60, 80, 100, 120, 150)


def parse_config(text: str) -> dict[str, object]:
    """``"grad_clip_norm=null,lr_drop_factor=0.5"`` -> {"grad_clip_norm": None, "lr_drop_factor": 0.5}."""
    import yaml

    out: dict[str, object] = {}
    for item in filter(None, (t.strip() for t in text.split(","))):
        key, sep, value = item.partition("=")
        if not sep:
            raise SystemExit(f"--configs: {item!r} is not key=value")
        out[key.strip()] = yaml.safe_load(value)
    return out


def train_one(job: tuple[str, int, str, int, str, str]) -> dict:
    variant, seed, config_text, epochs, params_path, labelled = job
    import torch

    from hdvmass.config import load_params
    from hdvmass.io.train_supervisor import choose_threshold, scores, variant_data
    from hdvmass.learning.models import NetConfig
    from hdvmass.learning.train import TrainConfig, predict, train_supervisor

    sp = load_params(Path(params_path))["supervisor"]
    inputs, _, _, _, _, xs, ys = variant_data(sp, variant, Path(labelled))  # the stage's data preparation
    net = NetConfig.from_dict({**sp["net"], "n_inputs": len(inputs)})
    overrides = parse_config(config_text)
    cfg = TrainConfig.from_dict({**sp["train"], "max_epochs": epochs, **overrides, "seed": seed, "progress": False})
    torch.set_flush_denormal(True)
    t0 = time.perf_counter()
    res = train_supervisor(xs["train"], ys["train"], xs["val"], ys["val"], net=net, config=cfg)
    acc = res.history.column("val_accuracy")
    thr = choose_threshold(predict(res.model, xs["val"]), ys["val"], float(sp["target_precision"]))
    test = scores(predict(res.model, xs["test"]), ys["test"], thr)
    out = {
        "variant": variant, "seed": seed, "overrides": overrides,
        "val_accuracy_at_epoch": {e: round(acc[e - 1], 4) for e in CHECK_EPOCHS if e <= len(acc)},
        "val_label_1_share": round(float(ys["val"].mean()), 4),  # the plateau's accuracy: "reliable" everywhere
        "best_epoch": res.best_epoch, "best_val_loss": round(res.best_val_loss, 4),
        "best_val_accuracy": round(acc[res.best_epoch - 1], 4), "threshold": round(thr, 4),
        "test_precision": round(test["precision"], 4), "test_recall": round(test["recall"], 4),
        "test_accuracy": round(test["accuracy"], 4), "train_s": round(time.perf_counter() - t0, 1),
    }
    print(json.dumps(out), flush=True)
    return out


def main(argv: list[str] | None = None) -> list[dict]:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--variant", default="thesis")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--configs", nargs="+", default=["grad_clip_norm=null", ""],
                    help='overrides of supervisor.train, "key=value,key=value"; "" = as configured')
    ap.add_argument("--epochs", type=int, default=150)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--params", default="params.yaml")
    ap.add_argument("--labelled", default="data/labelled")
    ap.add_argument("--json", type=Path)
    args = ap.parse_args(argv)
    for c in args.configs:
        parse_config(c)  # a typo fails here, not in a worker
    jobs = [(args.variant, s, c, args.epochs, args.params, args.labelled) for c in args.configs for s in args.seeds]
    with ProcessPoolExecutor(max_workers=args.jobs, mp_context=multiprocessing.get_context("spawn")) as pool:
        rows = list(pool.map(train_one, jobs))
    path = args.json or Path(f"benchmarks/results/supervisor_seeds_{args.variant}.json")
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(rows, indent=1) + "\n")
    return rows


if __name__ == "__main__":
    main()
