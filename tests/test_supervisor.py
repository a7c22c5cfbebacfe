"""The supervised RLS and the train_supervisor stage on smoke data."""

import copy
import json

import numpy as np
import pytest

from hdvmass.errors import ConfigError
from hdvmass.estimation.supervised import supervised_estimate
from hdvmass.io.train_supervisor import choose_threshold, train_all
from hdvmass.learning.checkpoint import load_checkpoint


def test_supervised_estimate_updates_only_when_reliable():
    m = np.array([[9000.0, 9100, 9200, 9300, 9400, 9500]])
    ok = np.array([[False, True, False, False, True, False]])
    out = supervised_estimate(m, ok, 10000.0)
    np.testing.assert_array_equal(out, [[10000.0, 9100, 9100, 9100, 9400, 9400]])
    np.testing.assert_array_equal(supervised_estimate(m, np.zeros_like(ok), 8000.0), np.full((1, 6), 8000.0))
    np.testing.assert_array_equal(supervised_estimate(m, np.ones_like(ok), 8000.0), m)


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
