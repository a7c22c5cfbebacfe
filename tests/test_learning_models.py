"""Network architecture and parameter counts (thesis 2.2.9, 4.2, 5.1, 5.6)."""

import pytest
import torch

from hdvmass.errors import ConfigError, DataError
from hdvmass.learning.models import (
    ESTIMATOR_NET,
    SUPERVISOR_NET,
    EstimatorNet,
    NetConfig,
    SupervisorNet,
    build_net,
    kernel_width,
    parameter_count_thesis,
    parameter_count_torch,
    torch_extra_bias_count,
)


def test_thesis_bus_network_has_3286_parameters():
    # Thesis 5.6: 2 x 15 LSTM, 7 inputs (speed, accel, torque, engine speed,
    # brake, elevation, wind) = 1380 + 1860 + 30 (layer norm) + 16 (dense)
    assert parameter_count_thesis(NetConfig(cell="lstm", hidden_units=15, n_inputs=7)) == 3286


@pytest.mark.parametrize(
    ("config", "expected"),
    [
        # hand arithmetic of 2.2.9: layers + 2n (layer norm) + (n + 1) (dense)
        (NetConfig(cell="lstm", hidden_units=8, n_inputs=5), 4 * 8 * 14 + 4 * 8 * 17 + 16 + 9),
        (NetConfig(cell="lstm", hidden_units=16, n_inputs=5), 4 * 16 * 22 + 4 * 16 * 33 + 32 + 17),
        (NetConfig(cell="gru", hidden_units=20, n_inputs=7), 3 * 20 * 28 + 3 * 20 * 41 + 40 + 21),
        (NetConfig(cell="gru", hidden_units=12, n_inputs=5, layer_norm=False), 3 * 12 * 18 + 3 * 12 * 25 + 13),
        (NetConfig(cell="lstm", hidden_units=10, n_layers=3, n_inputs=4), 4 * 10 * 15 + 2 * 4 * 10 * 21 + 20 + 11),
        (NetConfig(cell="gru", hidden_units=6, n_layers=1, n_inputs=3), 3 * 6 * 10 + 12 + 7),
    ],
)
def test_thesis_count_formula(config, expected):
    assert parameter_count_thesis(config) == expected


def test_thesis_gru_sentence_differs_from_its_own_formula():
    # Thesis 5.6 says the 2 x 20 GRU bus net has 4170 parameters; its own
    # formula of 2.2.9 (with the layer norm and dense layer that make the
    # LSTM's 3286 come out) gives 4201. The formula is what we implement.
    assert parameter_count_thesis(NetConfig(cell="gru", hidden_units=20, n_inputs=7)) == 4201


@pytest.mark.parametrize("kind", ["supervisor", "estimator"])
@pytest.mark.parametrize(
    "config",
    [
        NetConfig(cell="lstm", hidden_units=15, n_inputs=7),
        NetConfig(cell="gru", hidden_units=20, n_inputs=7),
        NetConfig(cell="lstm", hidden_units=8, n_layers=1, n_inputs=5, layer_norm=False),
        NetConfig(cell="gru", hidden_units=9, n_layers=3, n_inputs=4),
        SUPERVISOR_NET,
        ESTIMATOR_NET,
    ],
)
def test_torch_count_is_thesis_count_plus_second_bias_vector(kind, config):
    # nn.LSTM / nn.GRU keep b_ih and b_hh: one extra n-vector per gate per
    # layer, 4n per LSTM layer and 3n per GRU layer.
    model = build_net(kind, config)
    gates = 4 if config.cell == "lstm" else 3
    extra = config.n_layers * gates * config.hidden_units
    assert torch_extra_bias_count(config) == extra
    assert parameter_count_torch(model) == parameter_count_thesis(config) + extra
    bias_hh = sum(p.numel() for name, p in model.named_parameters() if "bias_hh" in name)
    assert bias_hh == extra


def test_defaults_follow_the_thesis():
    assert (SUPERVISOR_NET.cell, SUPERVISOR_NET.n_layers, SUPERVISOR_NET.hidden_units) == ("lstm", 2, 8)
    assert SUPERVISOR_NET.dropout == 0.2 and SUPERVISOR_NET.n_inputs == 5 and SUPERVISOR_NET.layer_norm
    assert (ESTIMATOR_NET.cell, ESTIMATOR_NET.n_layers, ESTIMATOR_NET.hidden_units) == ("lstm", 2, 16)
    assert ESTIMATOR_NET.dropout == 0.5
    # thesis 5.1: "more than 3000 weights and biases"
    assert parameter_count_thesis(ESTIMATOR_NET) > 3000
    assert SupervisorNet().config == SUPERVISOR_NET and EstimatorNet().config == ESTIMATOR_NET


@pytest.mark.parametrize("cell", ["lstm", "gru"])
def test_output_shapes_and_probabilities(cell):
    torch.manual_seed(0)
    x = torch.randn(3, 11, 5)
    sup = SupervisorNet(NetConfig(cell=cell, hidden_units=4, dropout=0.2))
    est = EstimatorNet(NetConfig(cell=cell, hidden_units=4))
    assert sup(x).shape == (3, 11)
    p = sup.predict_proba(x)
    assert p.shape == (3, 11) and bool(((p > 0) & (p < 1)).all())
    assert est(x).shape == (3,)


def test_supervisor_is_causal_per_step():
    # sequence-to-sequence: the output at step k depends on steps <= k only
    torch.manual_seed(0)
    net = SupervisorNet(NetConfig(hidden_units=4)).eval()
    x = torch.randn(1, 20, 5)
    y = x.clone()
    y[:, 12:] += 5.0
    with torch.no_grad():
        a, b = net(x), net(y)
    assert torch.equal(a[:, :12], b[:, :12]) and not torch.equal(a[:, 12:], b[:, 12:])


def test_layer_norm_follows_first_layer_only():
    net = EstimatorNet(NetConfig(hidden_units=6, n_layers=3))
    norms = [m for m in net.modules() if isinstance(m, torch.nn.LayerNorm)]
    assert len(norms) == 1 and norms[0].normalized_shape == (6,)
    assert not any(isinstance(m, torch.nn.LayerNorm) for m in EstimatorNet(NetConfig(layer_norm=False)).modules())


def test_lstm_forget_gate_bias_starts_at_one():
    # thesis 2.2.7: zero biases except the LSTM forget gate (one)
    net = EstimatorNet(NetConfig(hidden_units=4))
    b = net.body.layer1.bias_ih_l0.detach() + net.body.layer1.bias_hh_l0.detach()
    assert torch.equal(b[4:8], torch.ones(4))
    assert torch.equal(torch.cat([b[:4], b[8:]]), torch.zeros(12))


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"cell": "rnn"}, "cell"),
        ({"cell": "LSTM"}, "cell"),
        ({"hidden_units": 0}, "hidden_units"),
        ({"hidden_units": 8.0}, "hidden_units"),
        ({"n_layers": True}, "n_layers"),
        ({"dropout": 1.0}, "dropout"),
        ({"dropout": -0.1}, "dropout"),
        ({"layer_norm": 1}, "layer_norm"),
        ({"n_inputs": 0}, "n_inputs"),
    ],
)
def test_config_errors_name_the_field(kwargs, field):
    with pytest.raises(ConfigError, match=rf"NetConfig\.{field} = .*must be"):
        NetConfig(**kwargs)


def test_config_error_lists_allowed_cells():
    with pytest.raises(ConfigError, match="'lstm', 'gru'"):
        NetConfig(cell="rnn")


def test_config_dict_round_trip_and_unknown_keys():
    cfg = NetConfig(cell="gru", hidden_units=20, n_inputs=7, dropout=0.5)
    assert NetConfig.from_dict(cfg.to_dict()) == cfg
    with pytest.raises(ConfigError, match="unknown key.*'units'"):
        NetConfig.from_dict({"units": 8})


def test_wrong_input_width_is_a_data_error():
    with pytest.raises(DataError, match=r"\(batch, n_steps, 5\)"):
        EstimatorNet()(torch.zeros(2, 10, 4))


def test_build_net_rejects_unknown_kind():
    with pytest.raises(ConfigError, match="kind = 'classifier'"):
        build_net("classifier", SUPERVISOR_NET)


def _plain_forward(net, x):
    # The body's arithmetic with the configured-width modules called directly
    # (no kernel padding): the reference the padded kernel must reproduce.
    body = net.body
    h, _ = body.layer1(x)
    h = body.dropout1(body.norm1(h))
    if body.upper is not None:
        h, _ = body.upper(h)
    return net.head(h[:, -1, :]).squeeze(-1)


@pytest.mark.parametrize(
    "config",
    [
        NetConfig(cell="lstm", hidden_units=15, n_inputs=7),
        NetConfig(cell="lstm", hidden_units=10, n_layers=3, n_inputs=4),
        NetConfig(cell="lstm", hidden_units=5, n_layers=1, n_inputs=3, layer_norm=False),
    ],
)
def test_padded_kernel_gives_the_configured_network(config):
    # A 15-cell LSTM runs in a 16-cell kernel: same outputs, same gradients
    # on the configured parameters, state dict of the configured shape.
    torch.manual_seed(3)
    net = EstimatorNet(config).eval()
    assert net.body._kernels and net.body._kernels[0].hidden_size == kernel_width("lstm", config.hidden_units)
    x = torch.randn(6, 40, config.n_inputs)
    y, y_ref = net(x), _plain_forward(net, x)
    torch.testing.assert_close(y, y_ref, rtol=1e-5, atol=1e-6)
    grads = torch.autograd.grad(net(x).square().sum(), list(net.parameters()))
    grads_ref = torch.autograd.grad(_plain_forward(net, x).square().sum(), list(net.parameters()))
    for g, g_ref in zip(grads, grads_ref):
        torch.testing.assert_close(g, g_ref, rtol=1e-4, atol=1e-6)
    assert {k: tuple(v.shape) for k, v in net.state_dict().items()} == {
        k: tuple(v.shape) for k, v in EstimatorNet(config).state_dict().items()
    }
    assert parameter_count_torch(net) == parameter_count_thesis(config) + torch_extra_bias_count(config)


def test_padded_kernel_trains_the_configured_parameters():
    # One optimiser step through the padded kernel moves the real weights;
    # a second network stepped through the plain modules lands on the same.
    config = NetConfig(cell="lstm", hidden_units=12, n_inputs=5, dropout=0.0)
    torch.manual_seed(4)
    net = EstimatorNet(config)
    ref = EstimatorNet(config)
    ref.load_state_dict(net.state_dict())
    x, y = torch.randn(8, 30, 5), torch.randn(8)
    for model, forward in ((net, net), (ref, lambda v: _plain_forward(ref, v))):
        opt = torch.optim.SGD(model.parameters(), lr=0.1)
        ((forward(x) - y) ** 2).mean().backward()
        opt.step()
    for (name, a), b in zip(net.state_dict().items(), ref.state_dict().values()):
        torch.testing.assert_close(a, b, rtol=1e-5, atol=1e-6, msg=name)
    assert not torch.equal(net.state_dict()["body.layer1.weight_hh_l0"], EstimatorNet(config).state_dict()["body.layer1.weight_hh_l0"])


@pytest.mark.parametrize(("cell", "n", "width"), [("lstm", 5, 8), ("lstm", 8, 8), ("lstm", 9, 16), ("lstm", 15, 16),
                                                  ("lstm", 16, 16), ("lstm", 20, 20), ("gru", 15, 15)])
def test_kernel_width_rule(cell, n, width):
    assert kernel_width(cell, n) == width
    assert bool(EstimatorNet(NetConfig(cell=cell, hidden_units=n)).body._kernels) == (width != n)
