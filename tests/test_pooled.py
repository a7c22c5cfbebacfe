"""The pooled fit of the RLS sensor: batch least squares with a constant term, restarted by a long
standstill, the same in the batch and the streaming path."""

import numpy as np
import pytest

from hdvmass.errors import ConfigError
from hdvmass.estimation.regressors import RegressorConfig
from hdvmass.physics.effects import Effects
from hdvmass.sensor.batch import rls_core, rls_required, rls_trace
from hdvmass.sensor.config import RlsSensorConfig
from hdvmass.sensor.log_check import check_log
from hdvmass.sensor.pooled import pooled_fit
from hdvmass.sensor.simlogs import random_pedal_logs, with_standstill
from hdvmass.sensor.streaming import RlsStream, run_stream

POOLED = RlsSensorConfig(update="pooled", regressors=RegressorConfig(exclude_pedal_released=True))


def _rows(log):
    cols = list(log.signals)
    return [dict(zip(cols, vals)) for vals in zip(*[log.signals[c] for c in cols])]


def test_pooled_fit_equals_batch_least_squares_with_an_intercept():
    rng = np.random.default_rng(3)
    n = 4000
    phi = rng.uniform(2e3, 4e4, n)
    y = phi / 9300.0 - 0.1 + rng.normal(0.0, 0.02, n)   # 0.1 m/s2: a constant 930 N missing from phi
    sel = rng.random(n) < 0.7
    speed = np.full(n, 20.0)
    fit = pooled_fit(phi, y, sel, speed, 100.0, 120.0, 50, 1.0)
    for j in (200, 1999, n - 1):
        a = np.c_[phi[: j + 1][sel[: j + 1]], np.ones(sel[: j + 1].sum())]
        b = y[: j + 1][sel[: j + 1]]
        th, rss, *_ = np.linalg.lstsq(a, b, rcond=None)
        assert fit.mass_kg[j] == pytest.approx(1.0 / th[0], rel=1e-9)
        cov = rss[0] / (len(b) - 2) * np.linalg.inv(a.T @ a)
        assert fit.std_stat_kg[j] == pytest.approx(np.sqrt(cov[0, 0]) / th[0] ** 2, rel=1e-6)
    # the constant term takes up a constant force error that would bias a fit through the origin
    one_param = (phi[sel] @ phi[sel]) / (phi[sel] @ y[sel])
    assert abs(fit.mass_kg[-1] / 9300.0 - 1) < 0.005 < abs(one_param / 9300.0 - 1)
    # too few samples, or phi without spread: no fit
    assert not fit.valid[:10].any()
    flat = pooled_fit(np.full(n, 1e4), y, sel, speed, 100.0, 120.0, 50, 1.0)
    assert not flat.valid.any()


def test_a_long_standstill_restarts_the_fit_a_short_one_does_not():
    rng = np.random.default_rng(4)
    n = 6000
    phi = rng.uniform(2e3, 4e4, n)
    y = np.where(np.arange(n) < 3000, phi / 8000.0, phi / 11000.0) + rng.normal(0.0, 0.01, n)
    speed = np.full(n, 20.0)
    speed[1000:1500] = 0.0     # 5 s: a traffic light
    speed[3000:3300] = 0.0     # 3 s ... standstill_s = 2 s: the load may change
    sel = speed > 0.0
    fit = pooled_fit(phi, y, sel, speed, 100.0, 2.0, 50, 1.0)
    assert fit.restart.sum() == 2 and fit.restart[1199] and fit.restart[3199]
    fit = pooled_fit(phi, y, sel, speed, 100.0, 4.0, 50, 1.0)
    assert fit.restart.sum() == 1 and fit.restart[1399]
    fit = pooled_fit(phi, y, sel, speed, 100.0, 4.5, 50, 1.0)
    assert fit.restart.sum() == 1
    # after the second stop of 3 s (< 4.5 s) the old and new loads mix; with 2 s the new fit is the new load
    mixed = pooled_fit(phi, y, sel, speed, 100.0, 4.5, 50, 1.0).mass_kg[-1]
    fresh = pooled_fit(phi, y, sel, speed, 100.0, 2.0, 50, 1.0).mass_kg[-1]
    assert fresh == pytest.approx(11000.0, rel=2e-3)
    assert 8500.0 < mixed < 10500.0
    with pytest.raises(ValueError, match=r"standstill_s = 0: expected a number of seconds > 0"):
        pooled_fit(phi, y, sel, speed, 100.0, 0, 50, 1.0)


def test_pooled_sensor_stream_equals_batch(truck):
    df, _ = random_pedal_logs(truck, [9800.0], duration_s=330.0, seed=21)[0]
    # a standstill of 15 s in the middle, longer than standstill_s = 10 s, restarts the pooled sums
    df = with_standstill(df, 150.0, 165.0)
    log = check_log(df, truck, rls_required(POOLED))
    cfg = RlsSensorConfig(update="pooled", standstill_s=10.0, regressors=RegressorConfig(exclude_pedal_released=True))
    batch = rls_trace(log, truck, cfg)
    out = run_stream(RlsStream(truck, log.rate_hz, cfg, ("clutch_engaged", "brake_pct", "grade_rad")), _rows(log))
    np.testing.assert_allclose(out[:, 0], batch.mass_kg, rtol=1e-9)
    np.testing.assert_allclose(out[:, 1], batch.mass_std_kg, rtol=1e-6)
    np.testing.assert_array_equal(out[:, 2].astype(bool), batch.reliable)
    assert batch.reliable.any()
    # not reliable from the standstill until the new fit holds pooled_min_s of samples again
    t = log.t_s
    assert batch.reliable[(t > 148.0) & (t < 160.0)].all()
    assert not batch.reliable[(t > 160.5) & (t < 171.0)].any()
    assert batch.reliable[-1]


@pytest.mark.parametrize("mass_kg,seed", [(7400.0, 41), (11900.0, 42)])
def test_pooled_sensor_recovers_the_mass_on_the_rls_model(truck, mass_kg, seed):
    df, _ = random_pedal_logs(truck, [mass_kg], duration_s=200.0, seed=seed, effects=Effects.all_off())[0]
    # the ideal simulator has a lossless driveline, no signal delay and one rolling coefficient: so must the
    # regressor
    ideal = RegressorConfig(driveline_efficiency=False, torque_latency_s=0.0, speed_dependent_rolling=False,
                            exclude_pedal_released=True)
    cfg = RlsSensorConfig(update="pooled", torque_gain_std=0.0, model_rel_std=0.0, regressors=ideal)
    tr = rls_trace(check_log(df, truck, rls_required(cfg)), truck, cfg)
    assert tr.reliable[-1]
    assert abs(tr.mass_kg[-1] / mass_kg - 1) < 0.002
    assert tr.mass_std_kg[-1] < 0.01 * mass_kg


def test_pooled_fit_takes_up_a_torque_offset(truck):
    # the simulator's ECU torque with a gain error of 0 and an offset: the one-parameter window RLS is
    # biased, the pooled fit's constant term absorbs it
    df, row = random_pedal_logs(truck, [9000.0], duration_s=600.0, seed=43,
                                effects=Effects(tyre_slip=False))[0]
    g = row["torque_gain_error"]
    off = 40.0
    df = df.copy()
    df["engine_torque_nm"] = df["engine_torque_nm"] + off
    pooled = rls_trace(check_log(df, truck, rls_required(POOLED)), truck, POOLED)
    window_cfg = RlsSensorConfig(regressors=RegressorConfig(exclude_pedal_released=True), min_net_force_n=None)
    window = rls_core(check_log(df, truck, rls_required(window_cfg)), truck, window_cfg)
    ref = 9000.0 * (1 + g)
    assert abs(pooled.mass_kg[-1] / ref - 1) < 0.01
    assert abs(window.mass_kg[-1] / ref - 1) > 2 * abs(pooled.mass_kg[-1] / ref - 1)


def test_pooled_config_is_checked():
    with pytest.raises(ConfigError, match=r"update = 'all': expected one of \['window', 'pooled'\]"):
        RlsSensorConfig(update="all")
    with pytest.raises(ConfigError, match=r"standstill_s = -1: expected a number > 0"):
        RlsSensorConfig(update="pooled", standstill_s=-1)
    with pytest.raises(ConfigError, match=r"model_rel_std = 0.7: expected 0 <= fraction < 0.5"):
        RlsSensorConfig(update="pooled", model_rel_std=0.7)
    # the intercept needs the spread of phi: no drive-force selection by default
    assert RlsSensorConfig(update="pooled").min_net_force_n is None


def test_a_gap_as_long_as_a_standstill_restarts_the_fit_in_batch_and_stream(truck):
    # no speed is logged through a gap, so it may hide a standstill and a load change: the pooled sums count
    # its samples as stopped, and one of standstill_s restarts the fit as a standstill would
    df, _ = random_pedal_logs(truck, [9800.0], duration_s=420.0, seed=21)[0]
    df = df.copy()
    t = df["t_s"].to_numpy()
    gap = (t >= 150.0) & (t < 162.0)      # 12 s of NaN while driving
    df.loc[gap, ["speed_mps", "engine_speed_rpm", "engine_torque_nm"]] = np.nan
    cfg = RlsSensorConfig(update="pooled", standstill_s=10.0, regressors=RegressorConfig(exclude_pedal_released=True))
    log = check_log(df, truck, rls_required(cfg), max_gap_s=15.0)
    batch = rls_trace(log, truck, cfg)
    # the stream takes the log's rows, NaN and all
    out = run_stream(RlsStream(truck, log.rate_hz, cfg, ("clutch_engaged", "brake_pct", "grade_rad")), df)
    np.testing.assert_allclose(out[:, 0], batch.mass_kg, rtol=1e-9)
    np.testing.assert_array_equal(out[:, 2].astype(bool), batch.reliable)
    assert batch.reliable[(t > 145.0) & (t < 159.5)].all()     # held through the first 10 s of the gap
    assert not batch.reliable[(t > 160.5) & (t < 163.0)].any()  # then no longer: the fit starts again
    assert batch.reliable[-1]                                   # the new fit, 2 min of driving later
    # a gap shorter than standstill_s keeps the fit
    short = rls_trace(check_log(df, truck, rls_required(cfg), max_gap_s=15.0), truck,
                      RlsSensorConfig(update="pooled", standstill_s=20.0,
                                      regressors=RegressorConfig(exclude_pedal_released=True)))
    assert short.reliable[(t > 145.0) & (t < 170.0)].all()
