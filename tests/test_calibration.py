"""Window std of the learned estimators: recovers a known error model, covers what it promises, refuses bad input."""

import math

import numpy as np
import pytest

from hdvmass.errors import ConfigError, DataError
from hdvmass.sensor.calibration import RelStdModel, conformal_quantile, fit_rel_std_model
from hdvmass.sensor.simlogs import random_ramp_logs


def heteroscedastic(n, seed, s0=0.006, kappa=0.0015):
    """Relative errors whose std is sqrt(s0^2 + (kappa / a)^2), accelerations over the reliable range."""
    rng = np.random.default_rng(seed)
    a = rng.uniform(0.05, 0.6, n)
    return rng.standard_normal(n) * np.sqrt(s0**2 + (kappa / a) ** 2), a


def test_fit_recovers_a_known_error_model():
    e, a = heteroscedastic(8000, 1)
    m = fit_rel_std_model(e, a)
    assert m.s0 == pytest.approx(0.006, rel=0.08)
    assert m.kappa_mps2 == pytest.approx(0.0015, rel=0.08)
    # Gaussian residuals: the 95 % quantile of |z| / 2 is 1.96 / 2
    assert m.scale == pytest.approx(1.96 / 2.0, rel=0.05)
    assert m.n_fit + m.n_conformal == 8000


def test_coverage_holds_on_fresh_draws_and_follows_the_excitation():
    e, a = heteroscedastic(2000, 2)
    m = fit_rel_std_model(e, a, coverage=0.9)
    e2, a2 = heteroscedastic(20000, 3)
    inside = np.abs(e2) <= m.k_std * m.rel_std(a2)
    assert inside.mean() == pytest.approx(0.9, abs=0.02)
    # weak excitation: a wider band, and still covered there (the model is heteroscedastic, not one width)
    weak = a2 < 0.1
    assert m.rel_std(0.06) > 2 * m.rel_std(0.5)
    assert inside[weak].mean() == pytest.approx(0.9, abs=0.04)


def test_a_constant_width_under_covers_weak_excitation():
    # what the model exists for: one width from all windows misses the weakly excited ones
    e, a = heteroscedastic(20000, 4)
    q = conformal_quantile(np.abs(e), 0.95)
    assert np.mean(np.abs(e[a < 0.1]) <= q) < 0.85


def test_conformal_quantile_is_the_finite_sample_rank():
    s = np.arange(1.0, 101.0)  # 1..100
    assert conformal_quantile(s, 0.95) == 96.0  # ceil(101 x 0.95) = 96
    assert np.mean(s <= conformal_quantile(s, 0.95)) >= 0.95
    assert conformal_quantile(s[:10], 0.95) == math.inf  # 10 scores cannot place a 95 % bound


@pytest.mark.parametrize("n", [238, 239, 240, 399])
def test_the_conformal_half_holds_the_coverage_after_rounding(n):
    # the window whose score sets the scale must itself lie inside k std (no 1-ulp loss)
    for seed in range(20):
        e, a = heteroscedastic(n, 100 + seed)
        m = fit_rel_std_model(e, a)
        inside = np.abs(e[1::2]) <= m.k_std * m.rel_std(a[1::2])
        assert inside.mean() >= 0.95, (n, seed)


def test_model_round_trips_and_clips_below_the_reliable_acceleration():
    m = fit_rel_std_model(*heteroscedastic(400, 5))
    assert RelStdModel.from_dict(m.to_dict()) == m
    assert m.rel_std(0.0) == m.rel_std(m.accel_min_mps2) == m.rel_std(-3.0)
    with pytest.raises(DataError, match="std model"):
        RelStdModel.from_dict({"s0": 0.01})


@pytest.mark.parametrize(
    ("args", "kwargs", "exc", "match"),
    [
        ((np.zeros(30), np.ones(30)), {}, DataError, "30 reliable windows"),
        ((np.zeros(100), np.ones(99)), {}, DataError, "100 errors but 99"),
        ((np.r_[np.zeros(99), np.nan], np.ones(100)), {}, DataError, "non-finite"),
        ((np.zeros(100), np.ones(100)), {"coverage": 1.2}, ConfigError, "coverage = 1.2"),
    ],
)
def test_bad_calibration_input_is_named(args, kwargs, exc, match):
    with pytest.raises(exc, match=match):
        fit_rel_std_model(*args, **kwargs)


def test_random_ramps_draw_inside_their_ranges_and_repeat_with_the_seed(truck):
    kw = dict(initial_speed_kph=(60.0, 90.0), pedal_pct=(0.0, 100.0), ramp_time_s=(0.5, 10.0), duration_s=3.0)
    logs = random_ramp_logs(truck, (7000.0, 9000.0), 6, seed=4, **kw)
    rows = [row for _, row in logs]
    assert len(logs) == 6 and all(7000.0 <= r["mass_kg"] <= 9000.0 for r in rows)
    assert all(0.5 <= r["ramp_time_s"] <= 10.0 and 0.0 <= r["pedal_end_pct"] <= 100.0 for r in rows)
    assert len({round(r["mass_kg"], 3) for r in rows}) == 6  # drawn, not a grid
    again = random_ramp_logs(truck, (7000.0, 9000.0), 6, seed=4, **kw)
    for (d1, _), (d2, _) in zip(logs, again):
        assert d1.equals(d2)
    with pytest.raises(ValueError, match=r"ramp times > 0"):
        random_ramp_logs(truck, (7000.0, 9000.0), 6, seed=4, **{**kw, "ramp_time_s": (0.0, 1.0)})
