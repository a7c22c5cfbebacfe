"""The RLS's offset correction (RlsSensorConfig.offset = "pooled"): eq. 4.1's y less the pooled fit's constant
term, with a prior on it; the same in the batch and the streaming path."""

from dataclasses import replace

import numpy as np
import pandas as pd
import pytest

from hdvmass.errors import ConfigError
from hdvmass.estimation.regressors import RegressorConfig
from hdvmass.physics.effects import Effects
from hdvmass.sensor.batch import SUPERVISED_RLS, THESIS_RLS, rls_core, rls_required, rls_trace
from hdvmass.sensor.config import RlsSensorConfig
from hdvmass.sensor.log_check import check_log
from hdvmass.sensor.pooled import N_SUMS, PHI_SCALE_N, offset_from_sums, pooled_sums
from hdvmass.sensor.simlogs import random_pedal_logs, with_standstill
from hdvmass.sensor.streaming import RlsStream, run_stream


def _rows(log, columns=None):
    """The log's samples as dicts; ``columns``: take the values from there (a frame with gaps) instead."""
    cols = list(log.signals)
    src = log.signals if columns is None else columns
    return [dict(zip(cols, vals)) for vals in zip(*[np.asarray(src[c]) for c in cols])]


def _sums(phi, y):
    p = phi / PHI_SCALE_N
    return np.array([p.size, p.sum(), (p * p).sum(), y.sum(), (p * y).sum(), (y * y).sum()])


def test_offset_without_prior_is_the_least_squares_intercept():
    rng = np.random.default_rng(3)
    phi = rng.uniform(1e3, 2e4, 4000)
    y = phi / 9000.0 - 0.012 + rng.normal(0.0, 0.05, phi.size)
    ls = np.linalg.lstsq(np.c_[phi, np.ones_like(phi)], y, rcond=None)[0]
    # a prior std far above the intercept: the plain least squares
    assert offset_from_sums(_sums(phi, y), 50, 1.0, 1e6) == pytest.approx(ls[1], rel=1e-9)
    # a tight prior pins it to 0; a prior of the order of the intercept shrinks it between the two
    assert abs(offset_from_sums(_sums(phi, y), 50, 1.0, 1e-9)) < 1e-9
    mid = offset_from_sums(_sums(phi, y), 50, 51.0, 0.01)
    assert ls[1] < mid < 0.0


def test_offset_is_shrunk_while_phi_has_no_spread():
    rng = np.random.default_rng(4)
    # phi nearly constant: the free intercept trades against the slope
    phi = 8000.0 + rng.normal(0.0, 20.0, 500)
    y = phi / 9000.0 + rng.normal(0.0, 0.05, phi.size)
    free = offset_from_sums(_sums(phi, y), 50, 1.0, 1e6)
    shrunk = offset_from_sums(_sums(phi, y), 50, 51.0, 0.01)
    assert abs(free) > 0.1
    assert abs(shrunk) < 0.01
    # below the minimum count, or with nothing pooled, no correction
    assert offset_from_sums(_sums(phi[:10], y[:10]), 50, 51.0, 0.01) == 0.0
    assert offset_from_sums(np.zeros(N_SUMS), 50, 51.0, 0.01) == 0.0


def test_pooled_sums_restart_after_a_long_standstill():
    n = 1000
    phi = np.full(n, 1e4)
    y = np.ones(n)
    sel = np.ones(n, bool)
    speed = np.full(n, 20.0)
    speed[400:700] = 0.0
    sel[400:700] = False
    sums, restart = pooled_sums(phi, y, sel, speed, 100.0, 2.0)
    assert np.flatnonzero(restart).tolist() == [599]
    assert sums[599, 0] == 0.0 and sums[-1, 0] == n - 700
    assert sums[598, 0] == 400


def test_offset_correction_removes_a_torque_offset(truck):
    # no slip, no gain error (taken out below): a 40 N m torque offset biases eq. 4.1's window; the
    # corrected window follows the mass
    df, row = random_pedal_logs(truck, [9000.0], duration_s=600.0, seed=43, effects=Effects(tyre_slip=False))[0]
    ref = 9000.0 * (1 + row["torque_gain_error"])
    df0, df = df, df.copy()
    df["engine_torque_nm"] = df["engine_torque_nm"] + 40.0
    plain = rls_core(check_log(df, truck, rls_required(THESIS_RLS)), truck, THESIS_RLS)
    corrected = rls_core(check_log(df, truck, rls_required(SUPERVISED_RLS)), truck, SUPERVISED_RLS)
    err_plain = abs(plain.mass_kg[-1] / ref - 1)
    err_corr = abs(corrected.mass_kg[-1] / ref - 1)
    assert err_plain > 0.02
    assert err_corr < 0.01 and err_corr < err_plain / 3
    # the constant term is the offset's force per unit mass, -F_offset / m (top gear, efficiency applied)
    d = truck.driveline
    f_off = 40.0 * truck.total_ratio(np.array([d.n_gears]))[0] * d.gear_efficiencies[-1] * d.final_drive_efficiency \
        / truck.tyres.wheel_radius_m
    free_cfg = RlsSensorConfig(offset="pooled", offset_prior_mps2=1e3, min_net_force_n=None,
                               regressors=THESIS_RLS.regressors)
    free = rls_core(check_log(df, truck, rls_required(free_cfg)), truck, free_cfg)
    free0 = rls_core(check_log(df0, truck, rls_required(free_cfg)), truck, free_cfg)
    # (the simulated ECU has an offset of its own, row["torque_offset_nm"]: compare with the log without ours)
    assert free.offset_mps2[-1] - free0.offset_mps2[-1] == pytest.approx(-f_off / 9000.0, rel=0.1)
    # the prior shrinks the constant term towards 0, never past it
    assert abs(corrected.offset_mps2[-1]) < abs(free.offset_mps2[-1])
    assert corrected.offset_mps2[-1] * free.offset_mps2[-1] > 0
    assert plain.offset_mps2 is None


@pytest.mark.parametrize("variant", ["sliding_window", "constant_forgetting"])
def test_offset_stream_equals_batch(truck, variant):
    df, _ = random_pedal_logs(truck, [9800.0], duration_s=330.0, seed=21)[0]
    # a standstill of 15 s in the middle, longer than standstill_s = 10 s, restarts the pooled sums
    df = with_standstill(df, 150.0, 165.0)
    cfg = RlsSensorConfig(variant=variant, offset="pooled", standstill_s=10.0, min_net_force_n=None,
                          regressors=RegressorConfig(exclude_pedal_released=True))
    log = check_log(df, truck, rls_required(cfg))
    batch = rls_trace(log, truck, cfg)
    out = run_stream(RlsStream(truck, log.rate_hz, cfg, ("clutch_engaged", "brake_pct", "grade_rad")), _rows(log))
    np.testing.assert_allclose(out[:, 0], batch.mass_kg, rtol=1e-9)
    np.testing.assert_allclose(out[:, 1], batch.mass_std_kg, rtol=1e-6)
    np.testing.assert_array_equal(out[:, 2].astype(bool), batch.reliable)
    # and the correction did something
    plain = rls_trace(log, truck, RlsSensorConfig(variant=variant, standstill_s=10.0, min_net_force_n=None,
                                                  regressors=RegressorConfig(exclude_pedal_released=True)))
    assert np.abs(plain.mass_kg - batch.mass_kg).max() > 10.0
    assert "final_offset_mps2" in batch.info


def test_offset_config_is_checked():
    with pytest.raises(ConfigError, match=r"offset = 'intercept': expected one of \['none', 'pooled'\]"):
        RlsSensorConfig(offset="intercept")
    with pytest.raises(ConfigError, match="offset = 'pooled' with the 'vahidi' variant"):
        RlsSensorConfig(variant="vahidi", offset="pooled")
    with pytest.raises(ConfigError, match="offset = 'pooled' with update='pooled'"):
        RlsSensorConfig(update="pooled", offset="pooled")
    with pytest.raises(ConfigError, match=r"offset_prior_mps2 = 0: expected a number > 0"):
        RlsSensorConfig(offset="pooled", offset_prior_mps2=0)
    assert SUPERVISED_RLS.offset == "pooled" and THESIS_RLS.offset == "none"


def test_supervised_rls_with_offset_stream_equals_batch_and_its_supervisor_sees_the_thesis_rls(
        truck, mass_weighted_supervisor):
    from hdvmass.sensor.batch import SupervisorSettings, supervised_trace
    from hdvmass.sensor.streaming import SupervisedRlsStream

    df, _ = random_pedal_logs(truck, [10400.0], duration_s=300.0, seed=23)[0]
    sup = mass_weighted_supervisor
    log = check_log(df, truck, rls_required(SUPERVISED_RLS) + ["accel_mps2"])
    rows = _rows(log)
    settings = SupervisorSettings(10.0, 0.5, average_s=5.0)
    corrected = supervised_trace(log, truck, sup, settings, SUPERVISED_RLS)
    thesis = supervised_trace(log, truck, sup, settings, THESIS_RLS)
    assert 0.01 < corrected.info["flag_share"] < 0.99
    assert corrected.info["flag_share"] == thesis.info["flag_share"]

    def flags(stream):
        out = []
        for r in rows:
            stream.update(r)
            out.append(stream._flag)
        return np.array(out)

    f_thesis = flags(SupervisedRlsStream(truck, log.rate_hz, sup, settings, THESIS_RLS))
    f_corrected = flags(SupervisedRlsStream(truck, log.rate_hz, sup, settings, SUPERVISED_RLS))
    np.testing.assert_array_equal(f_corrected, f_thesis)
    fed_corrected = SupervisedRlsStream(truck, log.rate_hz, sup, settings, SUPERVISED_RLS)
    fed_corrected.rls_seen = None  # the corrected mass into the supervisor: other flags
    assert (flags(fed_corrected) != f_thesis).sum() > 10
    # always reliable (threshold 0): the stream follows the batch path sample by sample
    always = SupervisorSettings(10.0, 0.0, average_s=5.0)
    b = supervised_trace(log, truck, sup, always, SUPERVISED_RLS)
    out = run_stream(SupervisedRlsStream(truck, log.rate_hz, sup, always, SUPERVISED_RLS), rows)
    np.testing.assert_allclose(out[:, 0], b.mass_kg, rtol=1e-9)
    np.testing.assert_allclose(out[:, 1], b.mass_std_kg, rtol=1e-9)
    np.testing.assert_array_equal(out[:, 2].astype(bool), b.reliable)
    assert np.abs(b.mass_kg - supervised_trace(log, truck, sup, always, THESIS_RLS).mass_kg).max() > 10.0


def test_offset_prior_comes_from_the_vehicle_file(truck):
    # the ECU torque's offset spread through the top gear over the unladen mass, and 5 % of the rolling force
    d = truck.driveline
    wheel_n = truck.sensors.engine_torque_nm.bias_std * truck.total_ratio(d.n_gears) * d.gear_efficiencies[-1] \
        * d.final_drive_efficiency / truck.tyres.wheel_radius_m
    by_hand = np.hypot(wheel_n / truck.body.mass_unladen_kg, 0.05 * truck.tyres.rolling_coef * 9.80665)
    assert SUPERVISED_RLS.offset_prior(truck) == pytest.approx(by_hand, rel=1e-12)
    assert 0.0085 < by_hand < 0.0095  # 59 N over 7 t, and 0.0036 m/s^2 of rolling
    assert replace(SUPERVISED_RLS, offset_prior_mps2=0.03).offset_prior(truck) == 0.03
    # a file whose torque has twice the offset spread gets (about) twice the prior
    noisy = truck.model_copy(update={"sensors": truck.sensors.model_copy(update={
        "engine_torque_nm": truck.sensors.engine_torque_nm.model_copy(update={"bias_std": 20.0})})})
    assert 1.8 < SUPERVISED_RLS.offset_prior(noisy) / by_hand < 2.0
    # nothing to build a prior from: refused, naming the vehicle and the setting that fixes it
    bare = noisy.model_copy(update={
        "sensors": truck.sensors.model_copy(update={
            "engine_torque_nm": truck.sensors.engine_torque_nm.model_copy(update={"bias_std": 0.0})}),
        "tyres": truck.tyres.model_copy(update={"rolling_coef": 0.0})})
    with pytest.raises(ConfigError, match=r"vehicle 'truck'.*expected > 0; set RlsSensorConfig.offset_prior_mps2"):
        SUPERVISED_RLS.offset_prior(bare)


def test_reported_offset_is_the_last_used_samples_after_a_final_standstill(truck):
    df, _ = random_pedal_logs(truck, [9000.0], duration_s=200.0, seed=5)[0]
    df = df[list(df.columns[:13])]
    # parked for 150 s at the end of the trip: a standstill long enough to restart the pooled sums
    dt = float(df["t_s"].iloc[1] - df["t_s"].iloc[0])
    n = int(round(150.0 / dt))
    stop = pd.DataFrame({c: np.repeat(df[c].iloc[-1:].to_numpy(), n) for c in df.columns})
    stop["t_s"] = df["t_s"].iloc[-1] + dt * np.arange(1, n + 1)
    # braked to 0 over the first second (a jump to 0 would read as a signal dropout), then parked
    stop["speed_mps"] = df["speed_mps"].iloc[-1] * np.clip(1.0 - dt * np.arange(1, n + 1), 0.0, None)
    stop["accel_mps2"] = 0.0
    stop["engine_torque_nm"] = 0.0
    stop["engine_speed_rpm"] = truck.engine.idle_speed_rpm
    stop["pedal_pct"] = 0.0
    stop["brake_pct"] = 30.0
    stop["gear"] = 0
    stop["clutch_engaged"] = False
    parked = pd.concat([df, stop], ignore_index=True)
    log = check_log(parked, truck, rls_required(SUPERVISED_RLS))
    core = rls_core(log, truck, SUPERVISED_RLS)
    last = np.flatnonzero(core.used)[-1]
    assert core.offset_mps2[-1] == 0.0 and core.offset_mps2[last] != 0.0
    cfg = RlsSensorConfig(offset="pooled", min_net_force_n=None, regressors=THESIS_RLS.regressors)
    trace = rls_trace(log, truck, cfg)
    assert trace.info["final_offset_mps2"] == pytest.approx(rls_core(log, truck, cfg).offset_mps2[last])
    assert trace.info["final_offset_mps2"] != 0.0


@pytest.mark.parametrize("offset", ["none", "pooled"])
def test_stream_equals_batch_with_masked_gaps(truck, offset):
    # short NaN runs (<= max_gap_s): the batch path fills them by interpolation, the stream holds the last
    # good value; neither uses a filled sample or a derivative window that touches one, so the two agree
    df, _ = random_pedal_logs(truck, [9400.0], duration_s=240.0, seed=29)[0]
    df0, df = df, df.copy()
    n = len(df)
    gaps = {"engine_torque_nm": [(4000, 2), (15000, 1)], "speed_mps": [(8000, 1), (18000, 3)],
            "engine_speed_rpm": [(12000, 3)]}
    for col, runs in gaps.items():
        for start, length in runs:
            df.loc[start:start + length - 1, col] = np.nan
    cfg = RlsSensorConfig(offset=offset, min_net_force_n=None, regressors=RegressorConfig(exclude_pedal_released=True))
    log = check_log(df, truck, rls_required(cfg))
    assert log.masked.sum() == sum(length for runs in gaps.values() for _, length in runs)
    batch = rls_trace(log, truck, cfg)
    raw = _rows(log, df)
    assert len(raw) == n and any(not np.isfinite(r["speed_mps"]) for r in raw)
    out = run_stream(RlsStream(truck, log.rate_hz, cfg, ("clutch_engaged", "brake_pct", "grade_rad")), raw)
    assert np.isfinite(out).all()
    # (the rows hold the file's float32 values: the stream keeps the engine speed in rad/s as float64, or the
    # two would part by about 6e-8; a used filled sample moves the estimate by far more)
    np.testing.assert_allclose(out[:, 0], batch.mass_kg, rtol=1e-9)
    np.testing.assert_allclose(out[:, 1], batch.mass_std_kg, rtol=1e-9)
    np.testing.assert_array_equal(out[:, 2].astype(bool), batch.reliable)
    # the masked samples never enter the RLS, and neither do the neighbours whose speed derivative touches a
    # filled speed
    used = rls_core(log, truck, cfg).used
    assert not used[log.masked].any()
    clean = rls_core(check_log(df0, truck, rls_required(cfg)), truck, cfg).used
    h = cfg.half_window(log.rate_hz)
    for start, length in gaps["speed_mps"]:
        near = slice(start - h, start + length + h)
        assert clean[near].any() and not used[near].any()
