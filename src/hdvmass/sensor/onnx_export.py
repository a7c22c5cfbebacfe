"""The step function of a thesis network as an ONNX graph: one sample and the state in, output and state out.

Built node by node with ``onnx.helper`` from the checkpoint's weights (no
tracing, so nothing depends on the PyTorch exporter of the day); opset 17
(LayerNormalization). Graph, for batch B, L layers of n units::

    inputs   x      (B, n_inputs) float32, physical units (the checkpoint's
                    input normalisation is the graph's first node)
             h_in   (L, B, n) float32
             c_in   (L, B, n) float32            LSTM only
    outputs  y      (B,) mass in kg (estimator) or P(reliable) (supervisor)
             y_raw  (B,) the dense head's output (normalised mass or logit)
             h_out, c_out                        the new state

The arithmetic is that of :mod:`hdvmass.sensor.recurrent_step` (PyTorch's
LSTM/GRU equations); a test runs it with onnxruntime against
``EstimatorNet.forward`` to 1e-5.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from hdvmass.errors import ConfigError
from hdvmass.learning.checkpoint import Checkpoint
from hdvmass.sensor.recurrent_step import RecurrentStep

__all__ = ["OPSET", "onnx_step_model", "save_onnx_step"]

OPSET = 17


def onnx_step_model(ckpt: Checkpoint):
    """The ``onnx.ModelProto`` of ``ckpt``'s one-step function."""
    import onnx
    from onnx import TensorProto, helper, numpy_helper

    if ckpt.input_normaliser is None:
        raise ConfigError("export-onnx: the checkpoint carries no input normalisation")
    rs = RecurrentStep.from_module(ckpt.model)
    n, n_l, n_in = rs.n_hidden, rs.n_layers, rs.n_inputs
    lstm = rs.cell == "lstm"
    inits, nodes = [], []

    def const(name: str, value: np.ndarray) -> str:
        inits.append(numpy_helper.from_array(np.asarray(value, dtype=np.float32), name))
        return name

    def node(op: str, inputs: list[str], out: str | list[str], **attrs) -> str | list[str]:
        outs = [out] if isinstance(out, str) else out
        nodes.append(helper.make_node(op, inputs, outs, **attrs))
        return out

    norm = ckpt.input_normaliser
    # z = (x - x_min) / span
    z = node("Div", [node("Sub", ["x", const("x_min", norm.x_min)], "x_c"), const("x_span", norm.span)], "z")
    inp = z
    h_outs, c_outs = [], []
    const_int(inits, "axes0", [0])
    for layer in range(n_l):
        width = n_in if layer == 0 else n
        idx = numpy_helper.from_array(np.array(layer, dtype=np.int64), f"l{layer}")
        inits.append(idx)
        h = node("Gather", ["h_in", f"l{layer}"], f"h{layer}", axis=0)
        w_ih = const(f"w_ih{layer}", rs.w_ih[layer, :, :width].T)
        w_hh = const(f"w_hh{layer}", rs.w_hh[layer].T)
        gx = node("Add", [node("MatMul", [inp, w_ih], f"gx_m{layer}"), const(f"b_ih{layer}", rs.b_ih[layer])],
                  f"gx{layer}")
        gh = node("Add", [node("MatMul", [h, w_hh], f"gh_m{layer}"), const(f"b_hh{layer}", rs.b_hh[layer])],
                  f"gh{layer}")
        if lstm:
            c = node("Gather", ["c_in", f"l{layer}"], f"c{layer}", axis=0)
            s = node("Add", [gx, gh], f"s{layer}")
            i_, f_, g_, o_ = node("Split", [s], [f"si{layer}", f"sf{layer}", f"sg{layer}", f"so{layer}"], axis=1)
            ig = node("Sigmoid", [i_], f"ig{layer}")
            fg = node("Sigmoid", [f_], f"fg{layer}")
            gg = node("Tanh", [g_], f"gg{layer}")
            og = node("Sigmoid", [o_], f"og{layer}")
            c_new = node("Add", [node("Mul", [fg, c], f"fc{layer}"), node("Mul", [ig, gg], f"igg{layer}")],
                         f"c_new{layer}")
            h_new = node("Mul", [og, node("Tanh", [c_new], f"tc{layer}")], f"h_new{layer}")
            c_outs.append(node("Unsqueeze", [c_new, "axes0"], f"c_u{layer}"))
        else:
            xr, xz, xn = node("Split", [gx], [f"xr{layer}", f"xz{layer}", f"xn{layer}"], axis=1)
            hr, hz, hn = node("Split", [gh], [f"hr{layer}", f"hz{layer}", f"hn{layer}"], axis=1)
            r = node("Sigmoid", [node("Add", [xr, hr], f"ar{layer}")], f"r{layer}")
            zg = node("Sigmoid", [node("Add", [xz, hz], f"az{layer}")], f"z{layer}")
            cand = node("Tanh", [node("Add", [xn, node("Mul", [r, hn], f"rhn{layer}")], f"an{layer}")], f"n{layer}")
            # h' = (1 - z) n + z h = n + z (h - n)
            h_new = node("Add", [cand, node("Mul", [zg, node("Sub", [h, cand], f"hmn{layer}")], f"zd{layer}")],
                         f"h_new{layer}")
        h_outs.append(node("Unsqueeze", [h_new, "axes0"], f"h_u{layer}"))
        inp = h_new
        if layer == 0 and rs.ln_w.size:
            inp = node("LayerNormalization", [h_new, const("ln_w", rs.ln_w), const("ln_b", rs.ln_b)], "ln0",
                       axis=-1, epsilon=float(rs.ln_eps))
    head = node("Add", [node("MatMul", [inp, const("head_w", rs.head_w[:, None])], "head_m"),
                        const("head_b", np.array([rs.head_b]))], "head")
    y_raw = node("Squeeze", [head, const_int(inits, "axes1", [1])], "y_raw")
    if ckpt.kind == "estimator":
        if ckpt.label_normaliser is None:
            raise ConfigError("export-onnx: the estimator checkpoint carries no label normalisation")
        lab = ckpt.label_normaliser
        node("Add", [node("Mul", [y_raw, const("y_span", lab.span)], "y_s"), const("y_min", lab.x_min)], "y")
    else:
        node("Sigmoid", [y_raw], "y")
    node("Concat", h_outs, "h_out", axis=0)
    if lstm:
        node("Concat", c_outs, "c_out", axis=0)
    f32 = TensorProto.FLOAT
    inputs = [helper.make_tensor_value_info("x", f32, ["batch", n_in]),
              helper.make_tensor_value_info("h_in", f32, [n_l, "batch", n])]
    outputs = [helper.make_tensor_value_info("y", f32, ["batch"]),
               helper.make_tensor_value_info("y_raw", f32, ["batch"]),
               helper.make_tensor_value_info("h_out", f32, [n_l, "batch", n])]
    if lstm:
        inputs.append(helper.make_tensor_value_info("c_in", f32, [n_l, "batch", n]))
        outputs.append(helper.make_tensor_value_info("c_out", f32, [n_l, "batch", n]))
    graph = helper.make_graph(nodes, f"hdvmass_{ckpt.kind}_step", inputs, outputs, initializer=inits)
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", OPSET)],
                              producer_name="hdvmass")
    model.ir_version = 8  # readable by onnxruntime releases of the last years
    meta = {"kind": ckpt.kind, "vehicle": ckpt.vehicle, "feature_names": ",".join(ckpt.feature_names),
            "cell": rs.cell, "n_layers": str(n_l), "hidden_units": str(n)}
    for k, v in meta.items():
        model.metadata_props.append(onnx.StringStringEntryProto(key=k, value=v))
    onnx.checker.check_model(model)
    return model


def const_int(inits: list, name: str, values: list[int]) -> str:
    from onnx import numpy_helper

    inits.append(numpy_helper.from_array(np.array(values, dtype=np.int64), name))
    return name


def save_onnx_step(ckpt: Checkpoint, path: str | os.PathLike[str]) -> Path:
    """Write the step graph atomically (a temporary file renamed over the target)."""
    from hdvmass.io.atomic import atomic_save

    model = onnx_step_model(ckpt)
    return atomic_save(path, lambda tmp: Path(tmp).write_bytes(model.SerializeToString()))
