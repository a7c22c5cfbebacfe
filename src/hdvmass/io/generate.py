"""Edge of the `generate` stage: catalogues -> simulator -> Parquet files, with progress."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
from joblib import Parallel, delayed
from tqdm import tqdm

from hdvmass.config import GenerateConfig, dataset_seed
from hdvmass.errors import ConfigError
from hdvmass.io.atomic import StagedOutputs
from hdvmass.io.parquet import write_dataset
from hdvmass.scenarios import generate as gen
from hdvmass.scenarios.catalogues import build_catalogue


def plan_all(cfg: GenerateConfig, only: list[str] | None = None) -> list[gen.Plan]:
    """Build every catalogue first: a bad value stops here, before any simulation."""
    outputs = cfg.outputs()
    known = [name for name, _ in outputs]
    if only:
        unknown = sorted(set(only) - set(known))
        if unknown:
            raise ConfigError(f"--only {unknown}: unknown dataset, expected some of {known}")
        outputs = [o for o in outputs if o[0] in only]
    plans = []
    for name, key in outputs:
        spec = cfg.datasets[key]
        seed = dataset_seed(cfg.seed, name)
        cat_seed, sim_seed = seed.spawn(2)
        cat = build_catalogue(name, spec, cfg.vehicles[spec.vehicle], np.random.default_rng(cat_seed), cfg.dt_s)
        plans.append(gen.plan(cat, cfg.effects, sim_seed, cfg.dt_s))
    return plans


def generate_all(cfg: GenerateConfig, out_dir: Path, only: list[str] | None = None) -> dict[str, float]:
    plans = plan_all(cfg, only)
    # longest first, so two workers finish together
    plans.sort(key=lambda p: -p.n_steps_total)
    jobs = min(cfg.n_jobs, len(plans))
    # every dataset in place together: a run that fails on the way leaves all of them as they were
    with StagedOutputs() as staged:
        targets = [staged.path(out_dir / f"{p.catalogue.name}.parquet") for p in plans]
        results = Parallel(n_jobs=jobs, backend="loky")(
            delayed(_write_one)(p, target, cfg.seed, position=i % jobs)
            for i, (p, target) in enumerate(zip(plans, targets)))
    return dict(results)


def _write_one(plan: gen.Plan, target: Path, seed: int, position: int) -> tuple[str, float]:
    cat = plan.catalogue
    t0 = time.perf_counter()
    bar = tqdm(total=plan.n_steps_total, desc=f"generate {cat.name}", unit="step", unit_scale=True,
               position=position, mininterval=1.0, leave=True)
    counter = {"k": 0}

    def progress(k: int) -> None:
        # update the bar every 1000 steps: tqdm per step would cost more than the physics
        if k % 1000 == 999:
            bar.update(1000)
            counter["k"] += 1000

    metadata = {
        "dataset": cat.name,
        "seed": seed,
        "vehicle": cat.vehicle.model_dump(),
        "effects": plan.effects.model_dump(),
        "spec": cat.spec.model_dump(),
        "dt_s": plan.dt_s,
        "sample_rate_hz": cat.spec.sample_rate_hz,
        "scenarios": plan.scenario_table.to_dict(orient="records"),
    }
    write_dataset(target, gen.run(plan, progress), metadata, shown_as=target.parent / f"{cat.name}.parquet")
    bar.update(plan.n_steps_total - counter["k"])
    bar.close()
    return cat.name, time.perf_counter() - t0
