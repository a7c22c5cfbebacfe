from pathlib import Path

import pytest
import yaml

from hdvmass.physics.vehicle import VehicleParams

ROOT = Path(__file__).resolve().parents[1]


def load_vehicle(name: str) -> VehicleParams:
    return VehicleParams.from_dict(yaml.safe_load((ROOT / "conf" / "vehicle" / f"{name}.yaml").read_text()))


@pytest.fixture(scope="session")
def truck() -> VehicleParams:
    return load_vehicle("truck")


@pytest.fixture(scope="session")
def bus() -> VehicleParams:
    return load_vehicle("city_bus")


@pytest.fixture
def mass_weighted_supervisor():
    """A small untrained supervisor whose flags hang on its RLS-mass input: one fed another RLS's mass
    flags otherwise. 10 Hz, threshold 0.5, the mass normalised over 9-12 t."""
    import numpy as np
    import torch

    from hdvmass.learning.checkpoint import Checkpoint
    from hdvmass.learning.models import NetConfig, SupervisorNet
    from hdvmass.learning.normalise import MinMaxNormaliser

    torch.manual_seed(1)
    feats = ("speed_mps", "engine_speed_rpm", "engine_torque_nm", "accel_mps2", "mass_hat_kg")
    net = SupervisorNet(NetConfig(cell="lstm", hidden_units=4, n_layers=1, dropout=0.0, n_inputs=5)).eval()
    with torch.no_grad():
        net.body.layer1.weight_ih_l0[:, 4] *= 20.0
    norm = MinMaxNormaliser(np.array([15, 600, -200, -1, 9000.0]), np.array([27, 2000, 1000, 1, 12000.0]), feats)
    return Checkpoint(net, "supervisor", "truck", feats, norm, None, {"rate_hz": 10.0, "threshold": 0.5})


@pytest.fixture(scope="session")
def smoke_pipeline(tmp_path_factory):
    """generate -> preprocess -> rls_label on the smoke profile, once per test session."""
    from hdvmass.config import compose_params, generate_config
    from hdvmass.io.generate import generate_all
    from hdvmass.io.preprocess import preprocess_all
    from hdvmass.io.rls_label import label_all

    root = tmp_path_factory.mktemp("pipe")
    p = compose_params(["profile=smoke"])
    p["sim"]["n_jobs"] = 1
    generate_all(generate_config(p), root / "raw")
    preprocess_all(p, root / "raw", root / "prepared")
    metrics = label_all(p, root / "prepared", root / "labelled", root / "reports" / "rls_label.json",
                        root / "reports" / "rls_variants.md")
    return p, root, metrics


@pytest.fixture(autouse=True)
def _restore_denormals():
    """Training turns flush-to-zero on for the whole process (a 2-5x speed-up on this CPU);
    tests that need IEEE subnormals (hypothesis' float strategies) must not inherit it."""
    yield
    import sys

    torch = sys.modules.get("torch")
    if torch is not None:
        torch.set_flush_denormal(False)
