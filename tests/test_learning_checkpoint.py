"""Checkpoints: round trip, weights-only loading, and every refusal."""

import io

import numpy as np
import pytest
import torch

from hdvmass.errors import ConfigError, DataError
from hdvmass.learning.checkpoint import checkpoint_to_dict, load_checkpoint, save_checkpoint
from hdvmass.learning.models import EstimatorNet, NetConfig, SupervisorNet
from hdvmass.learning.normalise import MinMaxNormaliser

FEATURES = ("speed_mps", "accel_mps2", "engine_torque_nm", "engine_speed_rpm", "pedal_pct")


def _estimator(cell="lstm"):
    torch.manual_seed(0)
    return EstimatorNet(NetConfig(cell=cell, hidden_units=6))


def _norms():
    rng = np.random.default_rng(0)
    return MinMaxNormaliser.fit(rng.normal(size=(10, 5)), FEATURES), MinMaxNormaliser.fit(
        rng.uniform(12_000, 18_000, 10)
    )


@pytest.fixture
def saved(tmp_path):
    model = _estimator()
    in_norm, label_norm = _norms()
    path = tmp_path / "estimator_truck.pt"
    save_checkpoint(path, model, vehicle="truck", feature_names=FEATURES, input_normaliser=in_norm,
                    label_normaliser=label_norm, extra={"train": {"lr_initial": 0.0025, "clip": None}, "best_epoch": 7})
    return path, model, in_norm, label_norm


def _load(path, **kw):
    args = {"expected_kind": "estimator", "expected_vehicle": "truck", "expected_feature_names": FEATURES, **kw}
    return load_checkpoint(path, **args)


@pytest.mark.parametrize("cell", ["lstm", "gru"])
def test_round_trip_gives_identical_outputs(tmp_path, cell):
    for model in (_estimator(cell), SupervisorNet(NetConfig(cell=cell, hidden_units=4))):
        kind = model.kind
        path = tmp_path / f"{kind}.pt"
        save_checkpoint(path, model, vehicle="city_bus", feature_names=FEATURES)
        ck = load_checkpoint(path, expected_kind=kind, expected_vehicle="city_bus")
        assert type(ck.model) is type(model) and ck.net_config == model.config
        x = torch.randn(3, 9, 5)
        model.eval()
        with torch.no_grad():
            assert torch.equal(ck.model(x), model(x))
        assert not ck.model.training


def test_metadata_round_trip(saved):
    path, model, in_norm, label_norm = saved
    ck = _load(path)
    assert ck.kind == "estimator" and ck.vehicle == "truck" and ck.feature_names == FEATURES
    assert ck.input_normaliser == in_norm and ck.label_normaliser == label_norm
    assert ck.extra == {"train": {"lr_initial": 0.0025, "clip": None}, "best_epoch": 7}
    assert ck.torch_version == str(torch.__version__)


def test_file_objects_work_too():
    buf = io.BytesIO()
    save_checkpoint(buf, _estimator(), vehicle="truck", feature_names=FEATURES)
    buf.seek(0)
    assert _load(buf).vehicle == "truck"


def test_refuses_other_vehicle(saved):
    with pytest.raises(ConfigError, match="trained for vehicle 'truck', expected 'city_bus'"):
        _load(saved[0], expected_vehicle="city_bus")


def test_refuses_other_kind(saved):
    with pytest.raises(ConfigError, match="holds a network of kind 'estimator', expected kind 'supervisor'"):
        _load(saved[0], expected_kind="supervisor")


@pytest.mark.parametrize(
    "names",
    [
        ("speed_mps", "accel_mps2", "engine_torque_nm", "engine_speed_rpm", "brake_pct"),  # other feature
        ("accel_mps2", "speed_mps", "engine_torque_nm", "engine_speed_rpm", "pedal_pct"),  # other order
        FEATURES[:4],
    ],
)
def test_refuses_other_input_names(saved, names):
    with pytest.raises(ConfigError, match="network inputs are"):
        _load(saved[0], expected_feature_names=names)


def test_refuses_state_dict_that_does_not_match_config(tmp_path):
    data = checkpoint_to_dict(_estimator(), vehicle="truck", feature_names=FEATURES)
    data["net_config"]["hidden_units"] = 7  # config says 7 cells, weights have 6
    path = tmp_path / "bad.pt"
    torch.save(data, path)
    with pytest.raises(DataError, match=r"state_dict does not match net_config.*weight_ih_l0 has shape \(24, 5\)"):
        _load(path)


def test_refuses_missing_and_unexpected_weights(tmp_path):
    data = checkpoint_to_dict(_estimator(), vehicle="truck", feature_names=FEATURES)
    data["net_config"]["layer_norm"] = False  # layer-norm weights now unexpected
    torch.save(data, tmp_path / "a.pt")
    with pytest.raises(DataError, match="unexpected body.norm1.weight"):
        _load(tmp_path / "a.pt")
    data = checkpoint_to_dict(_estimator(), vehicle="truck", feature_names=FEATURES)
    del data["state_dict"]["head.bias"]
    torch.save(data, tmp_path / "b.pt")
    with pytest.raises(DataError, match=r"missing head.bias \(1,\)"):
        _load(tmp_path / "b.pt")


def test_refuses_inconsistent_metadata(tmp_path):
    data = checkpoint_to_dict(_estimator(), vehicle="truck", feature_names=FEATURES)
    data["net_config"]["cell"] = "rnn"
    torch.save(data, tmp_path / "c.pt")
    with pytest.raises(DataError, match="invalid net_config.*NetConfig.cell"):
        _load(tmp_path / "c.pt")
    data = checkpoint_to_dict(_estimator(), vehicle="truck", feature_names=FEATURES)
    data["feature_names"] = list(FEATURES[:4])
    torch.save(data, tmp_path / "d.pt")
    with pytest.raises(DataError, match="4 feature names for a network with n_inputs = 5"):
        _load(tmp_path / "d.pt", expected_feature_names=None)


def test_refuses_foreign_files(tmp_path):
    torch.save({"weights": torch.zeros(3)}, tmp_path / "other.pt")
    with pytest.raises(DataError, match="not an hdvmass checkpoint"):
        _load(tmp_path / "other.pt")
    (tmp_path / "text.pt").write_text("hello")
    with pytest.raises(DataError, match="text.pt"):
        _load(tmp_path / "text.pt")
    with pytest.raises(DataError, match="not found"):
        _load(tmp_path / "absent.pt")


def _leave_mark(path):
    with open(path, "w") as f:
        f.write("code from the checkpoint ran")


class _Payload:
    def __init__(self, mark):
        self.mark = mark

    def __reduce__(self):
        return (_leave_mark, (self.mark,))


def test_code_in_the_file_never_runs(tmp_path):
    mark = tmp_path / "ran.txt"
    data = checkpoint_to_dict(_estimator(), vehicle="truck", feature_names=FEATURES)
    data["extra"] = {"payload": _Payload(str(mark))}
    torch.save(data, tmp_path / "evil.pt")
    with pytest.raises(DataError, match="refused, the file holds more than tensors and plain data"):
        _load(tmp_path / "evil.pt")
    assert not mark.exists()


def test_numpy_scalars_in_metadata_stay_loadable(tmp_path):
    extra = {"val_mape_pct": np.float64(2.5), "best_epoch": np.int64(12), "ok": np.bool_(True), "shape": (3, 4)}
    save_checkpoint(tmp_path / "n.pt", _estimator(), vehicle="truck", feature_names=FEATURES, extra=extra)
    got = _load(tmp_path / "n.pt").extra
    assert got == {"val_mape_pct": 2.5, "best_epoch": 12, "ok": True, "shape": [3, 4]}
    assert type(got["val_mape_pct"]) is float and type(got["best_epoch"]) is int


def test_save_validates_its_inputs(tmp_path):
    with pytest.raises(ConfigError, match="4 feature names"):
        save_checkpoint(tmp_path / "x.pt", _estimator(), vehicle="truck", feature_names=FEATURES[:4])
    with pytest.raises(ConfigError, match="extra.when"):
        save_checkpoint(tmp_path / "x.pt", _estimator(), vehicle="truck", feature_names=FEATURES,
                        extra={"when": object()})
    with pytest.raises(ConfigError, match="vehicle"):
        save_checkpoint(tmp_path / "x.pt", _estimator(), vehicle="", feature_names=FEATURES)
