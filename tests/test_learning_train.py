"""Training loop: learns simple tasks, is reproducible, schedules the rate, keeps the best weights."""

import math

import numpy as np
import pytest
import torch

from hdvmass.errors import ConfigError, DataError
from hdvmass.learning.models import EstimatorNet, NetConfig
from hdvmass.learning.normalise import MinMaxNormaliser
from hdvmass.learning.train import (
    TrainConfig,
    evaluate,
    fit,
    lr_at_epoch,
    predict,
    train_estimator,
    train_supervisor,
)

# One thread: the suite must stay fast on a shared 2-core machine, where a
# second OpenMP thread competing with other processes is slower, not faster.
FAST = {"n_threads": 1, "progress": False}


@pytest.fixture(autouse=True)
def _restore_torch_threads():
    # fit() sets the process-wide thread count; leave other test modules as found
    before = torch.get_num_threads()
    yield
    torch.set_num_threads(before)


def mean_task(n, seed):
    """Sequences whose label is the mean of feature 0, as a mass in kg."""
    rng = np.random.default_rng(seed)
    level = rng.uniform(0.0, 1.0, (n, 1))
    x = rng.uniform(-1.0, 1.0, (n, 16, 3))
    x[:, :, 0] = level + 0.3 * rng.standard_normal((n, 16))
    mass_kg = 10_000.0 + 10_000.0 * x[:, :, 0].mean(axis=1)
    return x.astype(np.float32), mass_kg


def sign_task(n, seed):
    rng = np.random.default_rng(seed)
    x = rng.standard_normal((n, 40, 2)).astype(np.float32)
    return x, (x[:, :, 0] > 0).astype(np.float32)


def test_estimator_learns_the_mean_of_a_feature():
    x_tr, m_tr = mean_task(320, 1)
    x_va, m_va = mean_task(80, 2)
    scaler = MinMaxNormaliser.fit(m_tr)
    cfg = TrainConfig(lr_initial=0.01, batch_size=32, max_epochs=25, seed=3, **FAST)
    res = train_estimator(
        x_tr,
        scaler.transform(m_tr),
        x_va,
        scaler.transform(m_va),
        net=NetConfig(hidden_units=8, n_inputs=3, dropout=0.0),
        config=cfg,
        label_scaler=scaler,
    )
    m_hat_kg = scaler.inverse(predict(res.model, x_va))
    trivial_mse = np.mean((m_va - m_tr.mean()) ** 2)
    assert np.mean((m_hat_kg - m_va) ** 2) < 0.05 * trivial_mse
    trivial_mape = np.mean(np.abs(m_tr.mean() - m_va) / m_va) * 100
    assert res.history.column("val_mape_pct")[res.best_epoch - 1] < 0.25 * trivial_mape
    assert {"train_mape_pct", "val_mape_pct", "val_max_ape_pct", "lr", "epoch_s"} <= set(res.history.records[0])
    assert not res.model.training


def test_supervisor_learns_a_per_step_rule():
    x_tr, y_tr = sign_task(64, 1)
    x_va, y_va = sign_task(16, 2)
    cfg = TrainConfig(lr_initial=0.02, batch_size=16, max_epochs=25, **FAST)
    res = train_supervisor(x_tr, y_tr, x_va, y_va, net=NetConfig(hidden_units=8, n_inputs=2, dropout=0.0), config=cfg)
    assert evaluate(res.model, x_va, y_va)["accuracy"] > 0.9
    assert res.history.column("val_accuracy")[res.best_epoch - 1] > 0.9
    assert {"train_accuracy", "val_accuracy", "val_precision", "val_recall"} <= set(res.history.records[0])
    proba = predict(res.model, x_va)
    assert proba.shape == y_va.shape and proba.min() >= 0 and proba.max() <= 1


def _state(model):
    return {k: v.clone() for k, v in model.state_dict().items()}


@pytest.mark.parametrize("cell", ["lstm", "gru"])
def test_same_seed_gives_identical_weights(cell):
    x_tr, y_tr = sign_task(24, 1)
    x_va, y_va = sign_task(8, 2)
    net = NetConfig(cell=cell, hidden_units=4, n_inputs=2, dropout=0.2)

    def run(seed):
        cfg = TrainConfig(batch_size=8, max_epochs=3, seed=seed, **FAST)
        return _state(train_supervisor(x_tr, y_tr, x_va, y_va, net=net, config=cfg).model)

    a, b, c = run(5), run(5), run(6)
    assert all(torch.equal(a[k], b[k]) for k in a)
    assert any(not torch.equal(a[k], c[k]) for k in a)


def test_learning_rate_drops_piecewise():
    # thesis 4.2: 0.002, -1 % every 100 epochs
    thesis = TrainConfig(lr_initial=0.002, lr_drop_factor=0.99, lr_drop_period_epochs=100)
    assert lr_at_epoch(thesis, 1) == lr_at_epoch(thesis, 100) == 0.002
    assert lr_at_epoch(thesis, 101) == pytest.approx(0.002 * 0.99)
    assert lr_at_epoch(thesis, 201) == pytest.approx(0.002 * 0.99**2)

    x_tr, m_tr = mean_task(16, 1)
    cfg = TrainConfig(lr_initial=0.01, lr_drop_factor=0.5, lr_drop_period_epochs=2, batch_size=8, max_epochs=5, **FAST)
    seen = []
    model = EstimatorNet(NetConfig(hidden_units=2, n_inputs=3))

    def on_epoch(epoch, metrics):
        # the rate the optimiser really used is the one reported
        seen.append((epoch, metrics["lr"]))

    res = fit(model, x_tr, m_tr / 20_000.0, x_tr, m_tr / 20_000.0, cfg, on_epoch=on_epoch)
    expected = [0.01, 0.01, 0.005, 0.005, 0.0025]
    assert res.history.column("lr") == pytest.approx(expected)
    assert seen == [(e + 1, pytest.approx(v)) for e, v in enumerate(expected)]


def test_lr_schedule_reaches_the_optimiser(monkeypatch):
    used = []
    real_step = torch.optim.SGD.step

    def spy(self, *a, **k):
        used.append(self.param_groups[0]["lr"])
        return real_step(self, *a, **k)

    monkeypatch.setattr(torch.optim.SGD, "step", spy)
    x_tr, m_tr = mean_task(8, 1)
    cfg = TrainConfig(optimiser="sgd", lr_initial=0.1, lr_drop_factor=0.1, lr_drop_period_epochs=1, batch_size=8,
                      max_epochs=3, **FAST)
    fit(EstimatorNet(NetConfig(hidden_units=2, n_inputs=3)), x_tr, m_tr / 2e4, x_tr, m_tr / 2e4, cfg)
    assert used == pytest.approx([0.1, 0.01, 0.001])


def test_best_validation_weights_are_restored():
    # Validation labels are the mirror image of the training labels: the
    # better the net fits the training set, the worse it does on validation,
    # so the best validation epoch is early and later epochs are worse.
    x_tr, m_tr = mean_task(64, 1)
    y_tr = (m_tr - 10_000.0) / 10_000.0
    net = NetConfig(hidden_units=6, n_inputs=3, dropout=0.0)
    cfg = TrainConfig(lr_initial=0.02, batch_size=16, max_epochs=12, seed=1, **FAST)
    res = train_estimator(x_tr, y_tr, x_tr, 1.0 - y_tr, net=net, config=cfg)
    val = res.history.column("val_loss")
    assert res.best_epoch < len(val) and val[-1] > min(val)
    assert res.best_val_loss == min(val) == val[res.best_epoch - 1]
    assert evaluate(res.model, x_tr, 1.0 - y_tr)["loss"] == pytest.approx(res.best_val_loss, rel=1e-5)
    # the restored weights are exactly those after the best epoch
    short = train_estimator(x_tr, y_tr, x_tr, 1.0 - y_tr, net=net,
                            config=TrainConfig(**{**cfg.to_dict(), "max_epochs": res.best_epoch}))
    ref = short.model.state_dict()
    assert all(torch.equal(v, ref[k]) for k, v in res.model.state_dict().items())


def test_moving_average_of_the_weights_is_validated_and_kept(monkeypatch):
    # the raw weights after every optimiser step, recorded where the average takes them in; the kept network
    # must be their moving average at the best epoch, W_ema(1) = W(1), W_ema(k) = d W_ema(k - 1) + (1 - d) W(k)
    from torch.optim import swa_utils

    steps = []
    real_update = swa_utils.AveragedModel.update_parameters

    def spy(self, model):
        steps.append({k: v.detach().clone() for k, v in model.state_dict().items()})
        return real_update(self, model)

    monkeypatch.setattr(swa_utils.AveragedModel, "update_parameters", spy)
    x_tr, m_tr = mean_task(32, 1)
    x_va, m_va = mean_task(16, 2)
    y_tr, y_va = (m_tr - 10_000.0) / 10_000.0, (m_va - 10_000.0) / 10_000.0
    net = NetConfig(hidden_units=4, n_inputs=3, dropout=0.3)
    decay = 0.6
    cfg = TrainConfig(lr_initial=0.05, batch_size=16, max_epochs=6, seed=2, ema_decay=decay, **FAST)
    res = train_estimator(x_tr, y_tr, x_va, y_va, net=net, config=cfg)
    assert len(steps) == 2 * 6  # two mini-batches an epoch
    ema = steps[0]
    for w in steps[1: 2 * res.best_epoch]:
        ema = {k: decay * ema[k] + (1 - decay) * w[k] for k in ema}
    got = res.model.state_dict()
    assert all(torch.allclose(got[k], ema[k], rtol=1e-5, atol=1e-7) for k in got)
    assert any(not torch.allclose(got[k], steps[2 * res.best_epoch - 1][k]) for k in got)
    # the validation loss in the history is the averaged network's
    assert evaluate(res.model, x_va, y_va)["loss"] == pytest.approx(res.best_val_loss, rel=1e-5)
    # the raw trajectory is the one without the average: same seed, same steps
    monkeypatch.setattr(swa_utils.AveragedModel, "update_parameters", real_update)
    plain = train_estimator(x_tr, y_tr, x_va, y_va, net=net, config=TrainConfig(**{**cfg.to_dict(), "ema_decay": None}))
    assert res.history.column("train_loss") == plain.history.column("train_loss")


def test_early_stopping_after_patience():
    x_tr, m_tr = mean_task(32, 1)
    y_tr = (m_tr - 10_000.0) / 10_000.0
    cfg = TrainConfig(lr_initial=0.02, batch_size=16, max_epochs=50, patience_epochs=3, **FAST)
    res = train_estimator(x_tr, y_tr, x_tr, 1.0 - y_tr, net=NetConfig(hidden_units=4, n_inputs=3), config=cfg)
    assert res.stop_reason == "early_stopping" and res.stopped_early
    assert len(res.history) == res.best_epoch + 3


@pytest.mark.parametrize("optimiser", ["adam", "rmsprop", "sgd"])
@pytest.mark.parametrize("clip_mode", ["per_parameter", "global"])
def test_optimisers_and_clipping_run(optimiser, clip_mode):
    x_tr, m_tr = mean_task(16, 1)
    y = (m_tr - 10_000.0) / 10_000.0
    cfg = TrainConfig(optimiser=optimiser, grad_clip_norm=0.5, grad_clip_mode=clip_mode, l2_regularisation=1e-4,
                      batch_size=8, max_epochs=2, **FAST)
    res = fit(EstimatorNet(NetConfig(hidden_units=2, n_inputs=3)), x_tr, y, x_tr, y, cfg)
    assert all(math.isfinite(v) for v in res.history.column("train_loss"))


def test_per_parameter_clipping_rescales_each_tensor_on_its_own():
    from hdvmass.learning.train import _clip_gradients

    torch.manual_seed(0)
    params = [torch.nn.Parameter(torch.zeros(shape)) for shape in ((4, 3), (7,), (2, 2, 2))]
    grads = [torch.randn(p.shape) * scale for p, scale in zip(params, (10.0, 0.01, 3.0))]
    for p, g in zip(params, grads):
        p.grad = g.clone()
    _clip_gradients(params, TrainConfig(grad_clip_norm=1.0, grad_clip_mode="per_parameter"))
    for p, g in zip(params, grads):
        if float(g.norm()) > 1.0:  # too long: rescaled to the threshold, direction kept
            assert float(p.grad.norm()) == pytest.approx(1.0, rel=1e-5)
            assert torch.allclose(p.grad / p.grad.norm(), g / g.norm(), atol=1e-6)
        else:  # short enough: untouched, bit for bit
            assert torch.equal(p.grad, g)
        # the same numbers as torch's clip_grad_norm_ on this tensor alone
        ref = torch.nn.Parameter(torch.zeros(p.shape))
        ref.grad = g.clone()
        torch.nn.utils.clip_grad_norm_([ref], 1.0)
        assert torch.equal(p.grad, ref.grad)


def test_fit_sets_thread_count():
    x_tr, m_tr = mean_task(8, 1)
    y = m_tr / 2e4
    torch.set_num_threads(2)
    fit(EstimatorNet(NetConfig(hidden_units=2, n_inputs=3)), x_tr, y, x_tr, y,
        TrainConfig(max_epochs=1, n_threads=1, progress=False))
    assert torch.get_num_threads() == 1


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"optimiser": "adamw"}, "optimiser"),
        ({"lr_initial": 0}, "lr_initial"),
        ({"lr_drop_factor": 1.5}, "lr_drop_factor"),
        ({"lr_drop_period_epochs": 0}, "lr_drop_period_epochs"),
        ({"grad_clip_norm": -1.0}, "grad_clip_norm"),
        ({"grad_clip_mode": "value"}, "grad_clip_mode"),
        ({"batch_size": 0}, "batch_size"),
        ({"max_epochs": 2.5}, "max_epochs"),
        ({"patience_epochs": 0}, "patience_epochs"),
        ({"ema_decay": 1.0}, "ema_decay"),
        ({"ema_decay": "0.99"}, "ema_decay"),
        ({"seed": -1}, "seed"),
        ({"n_threads": 0}, "n_threads"),
    ],
)
def test_train_config_errors_name_the_field(kwargs, field):
    with pytest.raises(ConfigError, match=rf"TrainConfig\.{field} = .*must be"):
        TrainConfig(**kwargs)


def test_bad_arrays_are_data_errors():
    x, y = sign_task(4, 1)
    ok = {"net": NetConfig(hidden_units=2, n_inputs=2), "config": TrainConfig(max_epochs=1, **FAST)}
    with pytest.raises(DataError, match="x_train: expected shape"):
        train_supervisor(x[..., :1], y, x, y, **ok)
    with pytest.raises(DataError, match="0 or 1"):
        train_supervisor(x, y * 2, x, y, **ok)
    bad = x.copy()
    bad[1, 3, 0] = np.nan
    with pytest.raises(DataError, match="x_val: non-finite value at sequence 1, step 3, feature 0"):
        train_supervisor(x, y, bad, y, **ok)
    with pytest.raises(DataError, match="one \\(normalised\\) mass per sequence"):
        train_estimator(x, y, x, y, net=NetConfig(hidden_units=2, n_inputs=2), config=ok["config"])
