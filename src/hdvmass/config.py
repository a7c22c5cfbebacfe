"""The project's configuration: Hydra composes ``conf/`` into ``params.yaml``.

``conf/`` is the one source. ``compose_params`` runs the same composition
DVC runs for ``dvc exp run`` (``hydra.enabled``) and
``hdvmass.io.params_file.write_params`` stores it as ``params.yaml``, which
is what every stage reads; a test fails when the two differ. Stages never read ``conf/`` themselves.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from hdvmass.errors import ConfigError, require_number
from hdvmass.physics.effects import Effects
from hdvmass.physics.vehicle import VehicleParams
from hdvmass.scenarios.catalogues import DatasetSpec, dataset_names, parse_spec

REPO_ROOT = Path(__file__).resolve().parents[2]
CONF_DIR = REPO_ROOT / "conf"


def compose_params(overrides: list[str] | None = None, conf_dir: Path = CONF_DIR) -> dict[str, Any]:
    """Compose ``conf/config.yaml`` with Hydra overrides into a plain dict."""
    from hydra import compose, initialize_config_dir
    from hydra.errors import HydraException
    from omegaconf import OmegaConf
    from omegaconf.errors import OmegaConfBaseException

    try:
        with initialize_config_dir(config_dir=str(conf_dir.resolve()), version_base="1.3"):
            cfg = compose(config_name="config", overrides=list(overrides or []))
        return OmegaConf.to_container(cfg, resolve=True)  # type: ignore[return-value]
    except (HydraException, OmegaConfBaseException) as exc:
        raise ConfigError(f"overrides {list(overrides or [])}: {hydra_message(exc)}") from None


def hydra_message(exc: BaseException) -> str:
    """Hydra's or OmegaConf's report on one line: the problem and the options it lists, without the search
    path and the full key dump."""
    text = str(exc)
    cause = exc.__cause__ or exc.__context__
    if cause is not None and type(exc).__name__ == "ConfigCompositionException":
        # "Could not override 'a.b'." + the reason: which key is unknown, and how to add one
        text = f"{text.splitlines()[0]} {str(cause).splitlines()[0]}"
        if "not in struct" in str(cause) or "Could not append" in str(cause) or "Key '" in str(cause):
            text += " (a key that is not in conf/ is added with +key=value)"
    parts: list[str] = []
    listing = False  # the lines after "Available options in 'x':" are the options, one per line
    for line in text.splitlines():
        if line.startswith(("Config search path", "full_key", "object_type", "    ")):
            break
        line = line.strip()
        if not line or line.startswith("To append to your config use"):
            continue
        if listing and not line.endswith(":"):
            parts[-1] += (" " if parts[-1].endswith(":") else ", ") + line
            continue
        listing = line.endswith(":")
        parts.append(line)
    return "; ".join(parts)


def load_params(path: str | Path) -> dict[str, Any]:
    path = Path(path)
    if not path.exists():
        raise ConfigError(f"{path}: parameter file not found (compose it with `hdvmass compose-params`)")
    if path.is_dir():
        raise ConfigError(f"{path}: is a folder; expected the parameter file (params.yaml)")
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{path}: not UTF-8 text (byte 0x{exc.object[exc.start]:02x} at offset {exc.start}); "
                          "expected a YAML file") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise ConfigError(f"{path}{where}: invalid YAML ({problem}); expected the file `hdvmass compose-params` "
                          "writes") from None
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a mapping at the top level, got {type(data).__name__}")
    return data


@dataclass(frozen=True)
class GenerateConfig:
    seed: int
    dt_s: float
    n_jobs: int
    effects: Effects
    vehicles: dict[str, VehicleParams]
    datasets: dict[str, DatasetSpec]

    def outputs(self) -> list[tuple[str, str]]:
        """(output dataset name, config key) for every file `generate` writes."""
        return [(out, key) for key, spec in self.datasets.items() for out in dataset_names(key, spec)]


def generate_config(params: dict[str, Any]) -> GenerateConfig:
    """Validate everything `generate` needs before any simulation starts."""
    for key in ("seed", "sim", "effects", "vehicles", "datasets"):
        if key not in params:
            raise ConfigError(f"params: required key '{key}' is missing")
    seed = params["seed"]
    if not isinstance(seed, int) or seed < 0:
        raise ConfigError(f"seed = {seed!r}: expected a non-negative integer")
    sim = params["sim"]
    if not isinstance(sim, dict):
        raise ConfigError(f"sim = {sim!r}: expected a mapping with dt_s and n_jobs")
    dt_s = require_number(sim.get("dt_s", 0.01), "sim.dt_s", 0.0, 0.05, "a number of seconds, 0 < dt_s <= 0.05")
    n_jobs = sim.get("n_jobs", 1)
    if isinstance(n_jobs, bool) or not isinstance(n_jobs, int) or n_jobs < 1:
        raise ConfigError(f"sim.n_jobs = {n_jobs!r}: expected an integer >= 1")
    try:
        effects = Effects.model_validate(params["effects"])
    except Exception as exc:  # pydantic names the unknown/ill-typed switch
        raise ConfigError(f"effects: {exc}") from None
    for key in ("vehicles", "datasets"):
        if not isinstance(params[key], dict) or not params[key]:
            raise ConfigError(f"{key} = {params[key]!r}: expected a mapping of names to settings")
    vehicles = {name: VehicleParams.from_dict(raw) for name, raw in params["vehicles"].items()}
    datasets: dict[str, DatasetSpec] = {}
    for name, raw in params["datasets"].items():
        if not isinstance(raw, dict):
            raise ConfigError(f"datasets.{name} = {raw!r}: expected a mapping of the dataset's settings")
        spec = parse_spec(name, raw)
        if spec.vehicle not in vehicles:
            raise ConfigError(f"datasets.{name}.vehicle = {spec.vehicle!r}: unknown vehicle, "
                              f"expected one of {sorted(vehicles)}")
        for key, value in spec.model_dump().items():
            if isinstance(value, (list, tuple)) and len(value) == 0:
                raise ConfigError(f"datasets.{name}.{key} = []: expected a non-empty list")
        # the sensors sample the simulation every decimate-th step (hdvmass.scenarios.generate.run)
        decimate = 1.0 / (spec.sample_rate_hz * dt_s)
        if abs(decimate - round(decimate)) > 1e-9 or round(decimate) < 1:
            raise ConfigError(f"datasets.{name}.sample_rate_hz = {spec.sample_rate_hz:g}: must divide the "
                              f"simulator's {1.0 / dt_s:g} Hz (sim.dt_s = {dt_s:g} s)")
        datasets[name] = spec
    return GenerateConfig(seed, dt_s, n_jobs, effects, vehicles, datasets)


def dataset_seed(seed: int, name: str) -> np.random.SeedSequence:
    """Seed of one dataset: independent of the others and of their order."""
    import zlib

    return np.random.SeedSequence([seed, zlib.crc32(name.encode())])
