"""The exported ONNX step function, run with onnxruntime, equals the PyTorch network."""

import numpy as np
import onnxruntime as ort
import pytest
import torch

from hdvmass.cli import main
from hdvmass.learning.checkpoint import Checkpoint, save_checkpoint
from hdvmass.learning.models import EstimatorNet, NetConfig, SupervisorNet
from hdvmass.learning.normalise import MinMaxNormaliser
from hdvmass.sensor.onnx_export import onnx_step_model

N_IN = 5


def _ckpt(kind: str, cell: str, layer_norm: bool, n_layers: int) -> Checkpoint:
    torch.manual_seed(7)
    cfg = NetConfig(cell=cell, hidden_units=12, n_layers=n_layers, layer_norm=layer_norm, dropout=0.2, n_inputs=N_IN)
    net = (EstimatorNet(cfg) if kind == "estimator" else SupervisorNet(cfg)).eval()
    xn = MinMaxNormaliser(np.array([10.0, -1.0, -200.0, 600.0, 0.0]), np.array([30.0, 1.0, 1000.0, 2200.0, 100.0]))
    yn = MinMaxNormaliser(np.array([6800.0]), np.array([10800.0])) if kind == "estimator" else None
    return Checkpoint(net, kind, "truck", ("a", "b", "c", "d", "e"), xn, yn)


def _session(model) -> ort.InferenceSession:
    so = ort.SessionOptions()
    so.intra_op_num_threads = 1
    return ort.InferenceSession(model.SerializeToString(), so, providers=["CPUExecutionProvider"])


def _run_steps(sess, x: np.ndarray, lstm: bool, n_layers: int, n: int) -> tuple[np.ndarray, np.ndarray]:
    """x (B, T, F) physical -> per-step y and y_raw (B, T), the state carried from step to step."""
    b, t, _ = x.shape
    h = np.zeros((n_layers, b, n), np.float32)
    c = np.zeros_like(h)
    ys, raws = [], []
    for k in range(t):
        feeds = {"x": x[:, k], "h_in": h}
        if lstm:
            feeds["c_in"] = c
        out = sess.run(None, feeds)
        ys.append(out[0])
        raws.append(out[1])
        h = out[2]
        if lstm:
            c = out[3]
    return np.stack(ys, 1), np.stack(raws, 1)


def _inputs(ckpt: Checkpoint) -> np.ndarray:
    rng = np.random.default_rng(1)
    lo, hi = ckpt.input_normaliser.x_min, ckpt.input_normaliser.x_max
    return (lo + (hi - lo) * rng.uniform(-0.2, 1.2, size=(3, 60, N_IN))).astype(np.float32)


@pytest.mark.parametrize("cell,layer_norm,n_layers", [("lstm", True, 2), ("gru", True, 2), ("lstm", False, 1),
                                                      ("gru", False, 3)])
def test_estimator_step_equals_torch(cell, layer_norm, n_layers):
    ckpt = _ckpt("estimator", cell, layer_norm, n_layers)
    x = _inputs(ckpt)
    y, raw = _run_steps(_session(onnx_step_model(ckpt)), x, cell == "lstm", n_layers, 12)
    z = torch.from_numpy(ckpt.input_normaliser.transform(x))
    with torch.no_grad():
        # seq-to-one: the network's output after every prefix is the step function's output at that step
        ref = np.stack([ckpt.model(z[:, : k + 1]).numpy() for k in (0, 9, 29, 59)], 1)
    np.testing.assert_allclose(raw[:, [0, 9, 29, 59]], ref, atol=1e-5)
    np.testing.assert_allclose(y[:, -1], ckpt.label_normaliser.inverse(ref[:, -1].astype(np.float64)), rtol=1e-5)


def test_supervisor_step_equals_torch():
    ckpt = _ckpt("supervisor", "lstm", True, 2)
    x = _inputs(ckpt)
    y, _ = _run_steps(_session(onnx_step_model(ckpt)), x, True, 2, 12)
    with torch.no_grad():
        ref = ckpt.model.predict_proba(torch.from_numpy(ckpt.input_normaliser.transform(x))).numpy()
    np.testing.assert_allclose(y, ref, atol=1e-5)


def test_cli_export_onnx(tmp_path, capsys):
    ckpt = _ckpt("estimator", "lstm", True, 2)
    path = tmp_path / "estimator_N4.pt"
    save_checkpoint(path, ckpt.model, vehicle="truck", feature_names=ckpt.feature_names,
                    input_normaliser=ckpt.input_normaliser, label_normaliser=ckpt.label_normaliser)
    assert main(["export-onnx", str(path)]) == 0
    onnx_path = tmp_path / "estimator_N4.onnx"
    sess = ort.InferenceSession(str(onnx_path), providers=["CPUExecutionProvider"])
    assert sess.get_modelmeta().custom_metadata_map["vehicle"] == "truck"
    assert [i.name for i in sess.get_inputs()] == ["x", "h_in", "c_in"]
    # a file that is not a checkpoint: one line, exit 2, and no output file
    bad = tmp_path / "not_a_model.pt"
    bad.write_bytes(b"\x00garbage")
    assert main(["export-onnx", str(bad), "--out", str(tmp_path / "x.onnx")]) == 2
    assert "not a PyTorch checkpoint" in capsys.readouterr().err
    assert not (tmp_path / "x.onnx").exists()
