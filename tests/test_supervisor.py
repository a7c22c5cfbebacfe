"""The supervised RLS and the train_supervisor stage on smoke data."""

import copy
import json

import numpy as np
import pytest

from hdvmass.errors import ConfigError
from hdvmass.estimation import rls
from hdvmass.estimation.supervised import rls_started, supervised_estimate
from hdvmass.io.train_supervisor import choose_threshold, train_all
from hdvmass.learning.checkpoint import load_checkpoint


def test_supervised_estimate_updates_only_when_reliable():
    m = np.array([[9000.0, 9100, 9200, 9300, 9400, 9500]])
    ok = np.array([[False, True, False, False, True, False]])
    out = supervised_estimate(m, ok, 10000.0)
    np.testing.assert_array_equal(out, [[10000.0, 9100, 9100, 9100, 9400, 9400]])
    np.testing.assert_array_equal(supervised_estimate(m, np.zeros_like(ok), 8000.0), np.full((1, 6), 8000.0))
    np.testing.assert_array_equal(supervised_estimate(m, np.ones_like(ok), 8000.0), m)


def test_averaged_update_is_the_mean_of_the_last_reliable_estimates():
    rng = np.random.default_rng(3)
    m = 9000 + 500 * rng.standard_normal((3, 400))
    ok = rng.random((3, 400)) < 0.3
    ok[2] = False
    for w in (2, 7, 50):
        out = supervised_estimate(m, ok, 8000.0, average_samples=w)
        for row in range(3):
            for t in range(400):
                seen = m[row, : t + 1][ok[row, : t + 1]]
                expect = seen[-w:].mean() if seen.size else 8000.0
                assert out[row, t] == pytest.approx(expect, rel=1e-12)
    # one sample is the thesis's update, bit for bit; a window longer than the log is the running mean
    np.testing.assert_array_equal(supervised_estimate(m, ok, 8000.0, 1), supervised_estimate(m, ok, 8000.0))
    full = supervised_estimate(m[:1], np.ones((1, 400), bool), 0.0, 10_000)
    np.testing.assert_allclose(full[0], np.cumsum(m[0]) / np.arange(1, 401), rtol=1e-12)


def test_nothing_is_reliable_while_the_rls_holds_its_prior():
    # eq. 4.1 on a 12 t truck: a = F / m, theta = 1/m; no drive force for 3 s, then excitation
    rng = np.random.default_rng(5)
    force_n = np.concatenate([np.zeros(300), 4000 + 2000 * rng.random(700)])[None]
    accel_mps2 = force_n / 12_000.0 + 0.002 * rng.standard_normal(force_n.shape)
    m_hat = rls.run(rls.SlidingWindowConfig(window_samples=500, theta0=1e-4), force_n, accel_mps2).mass_kg
    started = rls_started(m_hat)
    first = int(np.argmax(started[0]))
    # the hold keeps the prior exactly until the window's data carry the estimate, which takes excitation
    assert 300 <= first < 400
    np.testing.assert_array_equal(m_hat[0, :first], 10_000.0)
    assert started[0, first:].all() and not started[0, :first].any()
    # a supervisor that flags everything adopts the prior without the mask, never with it
    flag = np.ones_like(started)
    assert supervised_estimate(m_hat, flag, 9_000.0, 50)[0, 0] == 10_000.0
    masked = supervised_estimate(m_hat, flag & started, 9_000.0, 50)[0]
    assert np.all(masked[: first] == 9_000.0) and np.all(np.abs(masked[first:] / 12_000.0 - 1.0) < 0.05)
    with pytest.raises(ValueError, match="n_steps"):
        rls_started(np.ones((2, 0)))


@pytest.mark.parametrize("bad", [0, -1, 2.5, True])
def test_averaged_update_refuses_a_bad_window(bad):
    with pytest.raises(ValueError, match="average_samples"):
        supervised_estimate(np.ones((1, 3)), np.ones((1, 3), bool), 1.0, bad)


def test_average_window_config_is_checked():
    from hdvmass.errors import ConfigError
    from hdvmass.io.train_supervisor import average_reliable_s

    assert average_reliable_s({"average_reliable_s": 60}) == 60.0
    for bad in (-1.0, float("nan"), "60", None, True):
        with pytest.raises(ConfigError, match=r"supervisor.average_reliable_s = .* expected seconds >= 0"):
            average_reliable_s({"average_reliable_s": bad})


def test_threshold_reaches_the_target_precision():
    rng = np.random.default_rng(0)
    y = rng.uniform(size=20000) < 0.6
    # informative but noisy probabilities: a higher threshold buys precision
    p = np.clip(np.where(y, 0.65, 0.45) + rng.normal(0, 0.15, y.size), 0, 1)
    thr = choose_threshold(p, y.astype(float), 0.97)
    pred = p >= thr
    assert thr > 0.5 and y[pred].mean() >= 0.97
    assert choose_threshold(p, y.astype(float), 0.5) == 0.5


@pytest.fixture(scope="module")
def trained(smoke_pipeline, tmp_path_factory):
    p, root, _ = smoke_pipeline
    p = copy.deepcopy(p)
    p["supervisor"]["train"]["max_epochs"] = 2
    p["supervisor"]["train"]["progress"] = False
    out = tmp_path_factory.mktemp("sup")
    with pytest.MonkeyPatch.context() as mp:
        # MLflow's store and artifacts stay in the temporary folder
        mp.setenv("MLFLOW_TRACKING_URI", f"sqlite:///{out / 'mlflow.db'}")
        mp.chdir(out)
        res = train_all(p, root / "labelled", root / "raw", out / "models", out / "train_supervisor.json",
                        out / "figs")
    return p, out, res


def test_stage_writes_metrics_models_and_figures(trained):
    p, out, res = trained
    assert set(res) == set(p["supervisor"]["variants"])
    stored = json.loads((out / "train_supervisor.json").read_text())
    for variant, r in stored.items():
        for key in ("accuracy", "precision", "recall"):
            v = r["test"][key]
            # null (not NaN, which is not JSON) only where undefined: no positive prediction
            # (precision) or no positive label (recall) in the small test data
            assert (v is None and key != "accuracy") or 0.0 <= v <= 1.0
        assert 0.0 <= r["wltc_12t"]["reliable_share"] <= 1.0
        assert r["params_torch"] - r["params_thesis"] == 2 * 4 * 8  # b_hh of two 8-cell LSTM layers
        for fig in ("training", "test_windows", "wltc"):
            assert (out / "figs" / f"supervisor_{variant}_{fig}.png").stat().st_size > 10_000
    ck = load_checkpoint(out / "models" / "supervisor.pt", expected_kind="supervisor", expected_vehicle="truck",
                         expected_feature_names=p["supervisor"]["variants"]["thesis"]["inputs"])
    assert ck.extra["threshold"] == res["thesis"]["threshold"]
    with pytest.raises(ConfigError, match="city_bus"):
        load_checkpoint(out / "models" / "supervisor.pt", expected_kind="supervisor", expected_vehicle="city_bus")
