"""Virtual load sensor: streaming estimators against the batch path, and known masses recovered."""

import math
from dataclasses import replace

import numpy as np
import pytest
import torch
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hdvmass.dataprep.derived import source_columns
from hdvmass.errors import ConfigError, DataError
from hdvmass.estimation.regressors import RegressorConfig
from hdvmass.learning.checkpoint import Checkpoint
from hdvmass.learning.models import EstimatorNet, NetConfig, SupervisorNet
from hdvmass.learning.normalise import MinMaxNormaliser
from hdvmass.physics.effects import Effects
from hdvmass.sensor.batch import (LearnedSettings, SupervisorSettings, learned_prior_std_kg, learned_trace, rls_core,
                                  rls_required, rls_trace, supervised_trace)
from hdvmass.sensor.calibration import RelStdModel
from hdvmass.sensor.config import RlsSensorConfig
from hdvmass.sensor.log_check import check_log
from hdvmass.sensor.recurrent_step import RecurrentStep
from hdvmass.sensor.simlogs import random_pedal_logs
from hdvmass.sensor.streaming import (Estimate, LearnedStream, RlsStream, StreamingEstimator, SupervisedRlsStream,
                                      run_stream)

VARIANTS = ("sliding_window", "constant_forgetting", "exponential_resetting", "vahidi")


@pytest.fixture(scope="module")
def log_9t(truck):
    df, row = random_pedal_logs(truck, [9100.0], duration_s=120.0, seed=5)[0]
    return df, row


@pytest.fixture(scope="module")
def ideal_logs(truck):
    # every simulator effect off: the simulator is the RLS model (thesis eq. 4.1)
    return random_pedal_logs(truck, [7400.0, 11600.0], duration_s=120.0, seed=9, effects=Effects.all_off())


def _rows(log):
    cols = list(log.signals)
    return [dict(zip(cols, vals)) for vals in zip(*[log.signals[c] for c in cols])]


@pytest.mark.parametrize("variant,min_net_force_n,pedal_gate", [(v, "auto", False) for v in VARIANTS]
                         + [("constant_forgetting", None, False), ("sliding_window", None, True)])
def test_stream_equals_batch(truck, log_9t, variant, min_net_force_n, pedal_gate):
    regressors = RegressorConfig(exclude_pedal_released=True) if pedal_gate else RegressorConfig()
    cfg = RlsSensorConfig(variant=variant, window_s=30.0, min_net_force_n=min_net_force_n, regressors=regressors)
    log = check_log(log_9t[0], truck, rls_required(cfg))
    batch = rls_trace(log, truck, cfg)
    stream = RlsStream(truck, log.rate_hz, cfg)
    assert isinstance(stream, StreamingEstimator)
    out = run_stream(stream, _rows(log))
    np.testing.assert_allclose(out[:, 0], batch.mass_kg, rtol=1e-9)
    np.testing.assert_allclose(out[:, 1], batch.mass_std_kg, rtol=1e-9)
    np.testing.assert_array_equal(out[:, 2].astype(bool), batch.reliable)
    # reset starts over: the same first estimates again
    stream.reset()
    again = run_stream(stream, _rows(log)[:500])
    np.testing.assert_array_equal(again, out[:500])


def test_stream_equals_batch_with_half_a_sample_of_torque_latency(truck, log_9t):
    # at 10 Hz the truck's 50 ms latency is half a sample: both paths interpolate the torque
    df = log_9t[0].iloc[::10].reset_index(drop=True)
    # a weaker prior than the 100 Hz default: 10x fewer samples must move it within the 2 min log
    cfg = RlsSensorConfig(window_s=30.0, regularisation=1e4)
    log = check_log(df, truck, rls_required(cfg))
    assert log.rate_hz == 10.0
    batch = rls_trace(log, truck, cfg)
    out = run_stream(RlsStream(truck, log.rate_hz, cfg), _rows(log))
    np.testing.assert_allclose(out[:, 0], batch.mass_kg, rtol=1e-9)
    np.testing.assert_allclose(out[:, 1], batch.mass_std_kg, rtol=1e-9)
    np.testing.assert_array_equal(out[:, 2].astype(bool), batch.reliable)
    assert np.ptp(batch.mass_kg) > 1000.0  # the estimate moved
    # and the interpolation matters: the whole-sample shifts give other estimates
    for lat in (0.0, 0.1):
        whole = RlsSensorConfig(window_s=30.0, regularisation=1e4, regressors=RegressorConfig(torque_latency_s=lat))
        assert not np.allclose(rls_trace(log, truck, whole).mass_kg, batch.mass_kg, rtol=1e-6)


def test_rls_recovers_known_mass_on_the_rls_model(truck, ideal_logs):
    # the ideal simulator has a lossless driveline, no signal delay and one rolling coefficient: so must the
    # regressor
    ideal = RegressorConfig(driveline_efficiency=False, torque_latency_s=0.0, speed_dependent_rolling=False)
    cfg = RlsSensorConfig(regressors=ideal, torque_gain_std=0.0)
    for df, row in ideal_logs:
        tr = rls_trace(check_log(df, truck, rls_required(cfg)), truck, cfg)
        m = row["mass_kg"]
        assert abs(tr.mass_kg[-1] - m) / m < 0.005
        # no residual, no gain error: the statistical std is tiny and the sensor says reliable
        assert tr.info["final_mass_std_stat_kg"] < 0.005 * m
        assert tr.reliable[-1]


def test_std_is_calibrated_scale(truck, log_9t):
    """The uncertainty is not decoration: it includes the torque gain floor and shrinks with data."""
    cfg = RlsSensorConfig()
    tr = rls_trace(check_log(log_9t[0], truck, rls_required(cfg)), truck, cfg)
    gain_floor = truck.sensors.torque_gain_error_std * tr.mass_kg[-1]
    assert tr.mass_std_kg[-1] >= gain_floor * (1 - 1e-12)
    assert tr.mass_std_kg[0] == pytest.approx(cfg.prior_std(truck))
    assert tr.mass_std_kg[-1] < tr.mass_std_kg[0]


def test_stream_masks_nan_and_refuses_missing_keys(truck, log_9t):
    cfg = RlsSensorConfig()
    log = check_log(log_9t[0], truck, rls_required(cfg))
    rows = _rows(log)[:3000]
    rows[1500] = {**rows[1500], "engine_torque_nm": float("nan")}
    out = run_stream(RlsStream(truck, log.rate_hz, cfg), rows)
    assert np.isfinite(out).all()
    with pytest.raises(DataError, match="engine_speed_rpm"):
        RlsStream(truck, log.rate_hz, cfg).update({"speed_mps": 20.0, "engine_torque_nm": 100.0, "gear": 8})


@pytest.mark.parametrize("col", ["engine_speed_rpm", "speed_mps"])
@pytest.mark.parametrize("update", ["window", "pooled"])
def test_a_dropout_to_zero_is_a_gap_in_stream_and_batch_alike(truck, log_9t, col, update):
    df = log_9t[0].copy()
    df.loc[5000:5002, col] = 0.0          # 0.03 s of the value lost on the bus
    cfg = RlsSensorConfig(update=update)
    log = check_log(df, truck, rls_required(cfg))
    assert log.masked.sum() == 3          # the batch call masks it as a gap...
    batch = rls_trace(log, truck, cfg)
    out = run_stream(RlsStream(truck, log.rate_hz, cfg), df)   # ...and the stream, fed the raw zeros, too
    _assert_stream_equals(out, batch)
    clean = rls_trace(check_log(log_9t[0], truck, rls_required(cfg)), truck, cfg)
    assert abs(batch.mass_kg[-1] - clean.mass_kg[-1]) < 0.005 * clean.mass_kg[-1]


def _assert_stream_equals(out: np.ndarray, batch) -> None:
    np.testing.assert_allclose(out[:, 0], batch.mass_kg, rtol=1e-9)
    # the pooled fit's std while its sums are nearly singular (~1e9 kg) is a difference of large sums
    np.testing.assert_allclose(out[:, 1], batch.mass_std_kg, rtol=1e-6)
    np.testing.assert_array_equal(out[:, 2].astype(bool), batch.reliable)


@pytest.mark.parametrize("col,value", [("speed_mps", 1e10), ("speed_mps", 60.0), ("engine_torque_nm", 1e38),
                                       ("engine_speed_rpm", -50.0), ("gear", 99.0), ("gear", 7.5),
                                       ("clutch_engaged", 0.5), ("grade_rad", 0.5), ("brake_pct", None)])
def test_a_sample_outside_the_vehicle_s_range_is_a_gap(truck, log_9t, col, value):
    """One sample the vehicle cannot produce (the ranges check_log refuses a log for) is what a NaN is: the
    previous value stands in and the sample is not used; the estimate neither jumps nor turns NaN."""
    from hdvmass.sensor.log_check import sample_bounds

    cfg = RlsSensorConfig(update="pooled")
    log = check_log(log_9t[0], truck, rls_required(cfg))
    rows = _rows(log)
    bad, gap = [dict(r) for r in rows], [dict(r) for r in rows]
    bad[4000][col], gap[4000][col] = value, float("nan")
    got = run_stream(RlsStream(truck, log.rate_hz, cfg), bad)
    np.testing.assert_array_equal(got, run_stream(RlsStream(truck, log.rate_hz, cfg), gap))
    assert np.isfinite(got).all()
    lo, hi = sample_bounds(truck)[col]
    if value is not None and not lo <= value <= hi:
        # the batch call refuses a log with that value, naming it
        frame = log_9t[0].copy()
        frame.loc[4000, col] = value
        with pytest.raises(DataError, match=f"column '{col}'"):
            check_log(frame, truck, rls_required(cfg))


def test_streams_refuse_a_model_for_another_vehicle_kind_or_rate(truck, log_9t, mass_weighted_supervisor):
    other = truck.model_copy(update={"name": "other_truck"})
    est = _estimator_ckpt(FEATURES, n_steps=40, rate_hz=10.0)
    settings = LearnedSettings(n_steps=40, rate_hz=10.0, rel_std=0.03)
    sup_settings = SupervisorSettings(10.0, 0.5)
    with pytest.raises(ConfigError, match="trained for vehicle 'truck', not 'other_truck'"):
        LearnedStream(other, est, settings)
    log = check_log(log_9t[0].iloc[::10].reset_index(drop=True), other, source_columns(FEATURES) + ["gear"])
    with pytest.raises(ConfigError, match="trained for vehicle 'truck', not 'other_truck'"):
        learned_trace(log, other, est, settings)
    with pytest.raises(ConfigError, match="trained for vehicle 'truck', not 'other_truck'"):
        SupervisedRlsStream(other, 100.0, mass_weighted_supervisor, sup_settings)
    with pytest.raises(ConfigError, match="expected a supervisor checkpoint, got 'estimator'"):
        SupervisedRlsStream(truck, 100.0, est, sup_settings)
    with pytest.raises(ConfigError, match="expected an estimator checkpoint, got 'supervisor'"):
        LearnedStream(truck, mass_weighted_supervisor, settings)
    for rate in (25.0, 5.0, 10.5):
        with pytest.raises(ConfigError, match=f"rate_hz = {rate:g}: expected the network's 10 Hz or a whole multiple"):
            LearnedStream(truck, est, settings, rate_hz=rate)
    assert LearnedStream(truck, est, settings, rate_hz=10.0).block == 1
    assert LearnedStream(truck, est, settings, rate_hz=np.float64(100.0)).block == 10
    for rate in (float("nan"), "100", None, True):
        with pytest.raises(ConfigError, match="rate_hz"):
            RlsStream(truck, rate)
        with pytest.raises(ConfigError, match="rate_hz"):
            SupervisedRlsStream(truck, rate, mass_weighted_supervisor, sup_settings)
    RlsStream(truck, np.float32(100.0))   # a NumPy number is a number
    for bad in ({"start_mass_kg": float("nan")}, {"start_mass_kg": "9000"}, {"sequence_s": -1.0}):
        with pytest.raises(ConfigError, match=next(iter(bad))):
            SupervisorSettings(10.0, 0.5, **bad)
    for bad in ({"hop_s": float("nan")}, {"onset_quiet_s": "1"}, {"n_steps": 1.5}):
        with pytest.raises(ConfigError, match=next(iter(bad))):
            LearnedSettings(**{"n_steps": 40, "rate_hz": 10.0, "rel_std": 0.03, **bad})


def test_a_clutch_flag_as_text_reads_as_check_log_reads_it(truck, log_9t):
    cfg = RlsSensorConfig()
    rows = _rows(check_log(log_9t[0], truck, rls_required(cfg)))[:3000]
    text = [{**r, "clutch_engaged": " True" if r["clutch_engaged"] else "false"} for r in rows]
    np.testing.assert_array_equal(run_stream(RlsStream(truck, 100.0, cfg), text),
                                  run_stream(RlsStream(truck, 100.0, cfg), rows))
    with pytest.raises(DataError, match="sample 'clutch_engaged' = 'yes': expected a number"):
        RlsStream(truck, 100.0, cfg).update({**rows[0], "clutch_engaged": "yes"})


def test_run_stream_takes_a_frame_and_refuses_other_rows(truck, log_9t):
    cfg = RlsSensorConfig()
    df = log_9t[0].iloc[:2000]
    rows = df.to_dict(orient="records")
    np.testing.assert_array_equal(run_stream(RlsStream(truck, 100.0, cfg), df),
                                  run_stream(RlsStream(truck, 100.0, cfg), rows))
    np.testing.assert_array_equal(run_stream(RlsStream(truck, 100.0, cfg), iter(rows)),
                                  run_stream(RlsStream(truck, 100.0, cfg), rows))
    with pytest.raises(DataError, match="sample 0 is a Pandas: expected a mapping"):
        run_stream(RlsStream(truck, 100.0, cfg), list(df.itertuples(index=False)))


@pytest.mark.parametrize("cell,layer_norm,n_layers", [("lstm", True, 2), ("gru", True, 2), ("lstm", False, 1)])
def test_recurrent_step_equals_torch(cell, layer_norm, n_layers):
    torch.manual_seed(3)
    net = EstimatorNet(NetConfig(cell=cell, hidden_units=8, n_layers=n_layers, layer_norm=layer_norm,
                                 n_inputs=4)).eval()
    x = np.random.default_rng(0).normal(size=(3, 40, 4)).astype(np.float32)
    ref = net(torch.from_numpy(x)).detach().double().numpy()
    got = RecurrentStep.from_module(net).run(x)[:, -1]
    np.testing.assert_allclose(got, ref, atol=1e-5)


def _estimator_ckpt(features, n_steps, rate_hz, seed=0):
    torch.manual_seed(seed)
    net = EstimatorNet(NetConfig(cell="lstm", hidden_units=8, n_layers=2, n_inputs=len(features))).eval()
    lo = {"speed_mps": 15.0, "accel_mps2": -1.0, "engine_torque_nm": -200.0, "engine_speed_rpm": 600.0,
          "pedal_pct": 0.0, "accel_from_speed_mps2": -1.0, "elevation_m": -50.0}
    hi = {"speed_mps": 27.0, "accel_mps2": 1.0, "engine_torque_nm": 1000.0, "engine_speed_rpm": 2000.0,
          "pedal_pct": 100.0, "accel_from_speed_mps2": 1.0, "elevation_m": 50.0}
    xn = MinMaxNormaliser(np.array([lo[f] for f in features]), np.array([hi[f] for f in features]), tuple(features))
    yn = MinMaxNormaliser(np.array([6800.0]), np.array([10800.0]), ("mass_kg",))
    extra = {"metrics": {"n_steps": n_steps, "rate_hz": rate_hz, "val_mape_pct": 3.0}}
    return Checkpoint(net, "estimator", "truck", tuple(features), xn, yn, extra)


FEATURES = ("speed_mps", "accel_mps2", "engine_torque_nm", "engine_speed_rpm", "pedal_pct")
# the pipeline's truck inputs: the acceleration derived from the speed (hdvmass.dataprep.derived)
DERIVED_FEATURES = ("speed_mps", "accel_from_speed_mps2", "engine_torque_nm", "engine_speed_rpm", "pedal_pct")


# a window std that grows as the excitation falls (hdvmass.sensor.calibration)
STD_MODEL = RelStdModel(s0=0.01, kappa_mps2=0.002, scale=1.3, coverage=0.95, k_std=2.0, n_fit=100,
                        n_conformal=100, accel_min_mps2=0.05)


def test_a_checkpoint_std_model_is_read_and_guards_its_acceleration_range():
    ckpt = _estimator_ckpt(DERIVED_FEATURES, n_steps=40, rate_hz=10.0)
    ckpt.extra["metrics"]["std_model"] = STD_MODEL.to_dict()
    assert LearnedSettings.from_checkpoint(ckpt).std_model == STD_MODEL
    # windows weaker than the calibration saw would get a std that is too small: refused
    for weaker in (0.01, None):
        with pytest.raises(ConfigError, match=r"accel_min_mps2 = .*calibrated on windows with a >= 0.05"):
            LearnedSettings.from_checkpoint(ckpt, accel_min_mps2=weaker)
    assert LearnedSettings.from_checkpoint(ckpt, accel_min_mps2=0.1).std_model == STD_MODEL


@pytest.mark.parametrize("features,std_model", [(FEATURES, None), (DERIVED_FEATURES, None),
                                                (DERIVED_FEATURES, STD_MODEL)],
                         ids=["accelerometer", "speed_slope", "speed_slope_std_model"])
@pytest.mark.parametrize("window_start", ["onset", "rolling"])
def test_learned_stream_equals_batch_windows(truck, log_9t, window_start, features, std_model):
    df = log_9t[0].iloc[::10].reset_index(drop=True)  # the network's own 10 Hz
    ckpt = _estimator_ckpt(features, n_steps=40, rate_hz=10.0)
    settings = LearnedSettings(n_steps=40, rate_hz=10.0, rel_std=0.03, window_start=window_start, hop_s=1.0,
                               accel_min_mps2=-1.0, max_windows=3, std_model=std_model)
    log = check_log(df, truck, source_columns(features) + ["gear"])
    batch = learned_trace(log, truck, ckpt, settings)
    stream = LearnedStream(truck, ckpt, settings)
    out = run_stream(stream, _rows(log))
    assert batch.info["n_windows"] >= 5
    np.testing.assert_allclose(out[:, 0], batch.mass_kg, rtol=1e-5)
    np.testing.assert_allclose(out[:, 1], batch.mass_std_kg, rtol=1e-5)
    np.testing.assert_array_equal(out[:, 2].astype(bool), batch.reliable)
    assert batch.info["reliable_windows"] > 0
    # before the first window ends: the network's range as a uniform prior, span / sqrt(12)
    before = np.isclose(batch.mass_std_kg, learned_prior_std_kg(ckpt), rtol=1e-9)
    n_before = int(before.sum())
    assert n_before >= 39 and before[:n_before].all() and not batch.reliable[before].any()
    rel = batch.mass_std_kg[~before] / batch.mass_kg[~before]
    if std_model is None:
        np.testing.assert_allclose(rel, 0.03)
    else:  # the mean of the reliable windows' stds: between the model's extremes, and not constant
        assert np.all(rel <= std_model.rel_std(0.0) + 1e-12) and np.all(rel >= std_model.scale * 0.01 - 1e-12)
        assert np.ptp(rel) > 0


def _block_means(rows, block, gaps):
    """The network-rate samples a stream at ``block`` times its rate averages ``rows`` to: each block's mean
    (summed in order, as the stream sums), NaN for a channel with a gap (``gaps``: (row, key) pairs, or a NaN)
    in the block; the gear where every sample has it, else NaN; the clutch engaged only if in every sample;
    the brake's most; the block's last time stamp."""
    out = []
    for b in range(len(rows) // block):
        part = rows[b * block:(b + 1) * block]
        mean = {}
        for key in part[0]:
            vals = [r[key] for r in part]
            gap = any(math.isnan(v) or (b * block + i, key) in gaps for i, v in enumerate(vals))
            mean[key] = math.nan if gap else sum(vals) / block
        mean["gear"] = part[0]["gear"] if all(r["gear"] == part[0]["gear"] for r in part) else math.nan
        mean["clutch_engaged"] = 1.0 if all(r["clutch_engaged"] == 1.0 for r in part) else 0.0
        mean["brake_pct"] = max(r["brake_pct"] for r in part)
        mean["t_s"] = part[-1]["t_s"]
        out.append(mean)
    return out


@pytest.mark.parametrize("window_start", ["onset", "rolling"])
def test_a_stream_at_ten_times_the_network_rate_is_the_stream_of_its_block_means(truck, log_9t, window_start):
    ckpt = _estimator_ckpt(DERIVED_FEATURES, n_steps=40, rate_hz=10.0)
    settings = LearnedSettings(n_steps=40, rate_hz=10.0, rel_std=0.03, window_start=window_start, hop_s=1.0,
                               accel_min_mps2=-1.0, max_windows=3)
    log = check_log(log_9t[0], truck, source_columns(DERIVED_FEATURES) + ["gear"])
    assert log.rate_hz == 100.0
    rows = [{**r, "t_s": 0.01 * i, "clutch_engaged": float(r["clutch_engaged"])} for i, r in enumerate(_rows(log))]
    clean = run_stream(LearnedStream(truck, ckpt, settings, rate_hz=100.0), rows)
    # one sample of a block: another gear, the brake, a NaN, a dropout of the engine speed to 0
    rows[3004]["gear"] = 7.0
    rows[5007]["brake_pct"] = 5.0
    rows[7001]["speed_mps"] = math.nan
    rows[9009]["engine_speed_rpm"] = 0.0
    stream = LearnedStream(truck, ckpt, settings, rate_hz=100.0)
    out = run_stream(stream, rows)
    ref = run_stream(LearnedStream(truck, ckpt, settings), _block_means(rows, 10, {(9009, "engine_speed_rpm")}))
    # each block's estimate, held until the next block ends; the prior before the first
    np.testing.assert_allclose(out[9::10], ref, rtol=1e-12)
    np.testing.assert_array_equal(out[10:].reshape(-1, 10, 3)[:, :-1], np.repeat(out[9:-1:10, None], 9, axis=1))
    assert not out[:9, 2].any() and np.allclose(out[:9, 1], learned_prior_std_kg(ckpt))
    assert np.isfinite(out).all() and stream._count > 0   # windows were reliable
    if window_start == "rolling":   # every block lies in windows: the four failed theirs, and those windows
        assert not np.array_equal(out, clean)
    # reset starts over, the block included
    stream.reset()
    np.testing.assert_array_equal(run_stream(stream, rows[:2005]), out[:2005])


def test_the_elevation_input_is_the_climb_since_the_last_standstill():
    from hdvmass.sensor.batch import elevation_since_standstill

    z = np.array([100, 101, 102, 105, 110, 120, 130, 131, 140, 150], dtype=np.float32)
    v = np.array([3.0, 0.2, 0.0, 2.0, 5.0, 6.0, 0.4, 0.0, 4.0, 5.0], dtype=np.float32)
    usable = np.ones(10, dtype=bool)
    np.testing.assert_array_equal(elevation_since_standstill(z, v, usable), [0, 0, 0, 3, 8, 18, 0, 0, 9, 19])
    usable[7] = False   # a masked sample is no standstill: the reference stays at sample 6
    np.testing.assert_array_equal(elevation_since_standstill(z, v, usable), [0, 0, 0, 3, 8, 18, 0, 1, 10, 20])
    # moving from the start: the first sample is the reference
    np.testing.assert_array_equal(elevation_since_standstill(z[3:6], v[3:6], usable[3:6]), [0, 5, 15])


ELEVATION_FEATURES = ("speed_mps", "engine_torque_nm", "engine_speed_rpm", "elevation_m")


@pytest.mark.parametrize("rate_hz", [10.0, 100.0])
def test_a_network_reading_the_elevation_sees_the_same_inputs_at_any_height(truck, log_9t, rate_hz):
    """The bus network's inputs include the elevation; it saw the climb since each run's start at rest, so
    the sensor gives it the elevation above the last standstill: a log 300 m higher gives the same estimate,
    the stream (fed 10 Hz or 100 Hz samples) as the batch call."""
    from hdvmass.sensor.simlogs import with_standstill

    df = with_standstill(log_9t[0], 60.0, 70.0, margin_s=6.0)   # ramps of 3 s: no one-sample drop at 10 Hz
    df["elevation_m"] = np.cumsum(df["speed_mps"].to_numpy() * 0.01 * 0.03)   # a 3 % climb from 0 m
    ckpt = _estimator_ckpt(ELEVATION_FEATURES, n_steps=40, rate_hz=10.0)
    settings = LearnedSettings(n_steps=40, rate_hz=10.0, rel_std=0.03, window_start="rolling", hop_s=1.0,
                               accel_min_mps2=None, require_criteria=False)
    step = int(round(100.0 / rate_hz))
    outs = []
    for lift_m in (0.0, 300.0):
        frame = df.assign(elevation_m=df["elevation_m"] + lift_m).iloc[::step].reset_index(drop=True)
        log = check_log(frame, truck, list(ELEVATION_FEATURES))
        batch = learned_trace(log, truck, ckpt, settings)
        out = run_stream(LearnedStream(truck, ckpt, settings, rate_hz=rate_hz), _rows(log))
        if rate_hz == 10.0:   # at the network's rate the stream is the batch call
            np.testing.assert_allclose(out[:, 0], batch.mass_kg, rtol=1e-5)
            np.testing.assert_array_equal(out[:, 2].astype(bool), batch.reliable)
        outs.append((batch.mass_kg, out[:, 0]))
    (batch0, stream0), (batch300, stream300) = outs
    np.testing.assert_allclose(batch300, batch0, rtol=1e-5)
    np.testing.assert_allclose(stream300, stream0, rtol=1e-5)
    # the climb counts: from the standstill on, the inputs are not those of the log's start
    flat = df.assign(elevation_m=0.0).iloc[::step].reset_index(drop=True)
    base = learned_trace(check_log(flat, truck, list(ELEVATION_FEATURES)), truck, ckpt, settings).mass_kg
    assert np.abs(base / batch0 - 1.0).max() > 1e-3
    # elevation_reference "none": the log's elevation as it is, which the lift moves
    absolute = replace(settings, elevation_reference="none")
    lifted = df.assign(elevation_m=df["elevation_m"] + 300.0).iloc[::step].reset_index(drop=True)
    log = check_log(lifted, truck, list(ELEVATION_FEATURES))
    as_is = learned_trace(log, truck, ckpt, absolute).mass_kg
    assert np.abs(as_is / batch300 - 1.0).max() > 1e-2
    if rate_hz == 10.0:
        np.testing.assert_allclose(run_stream(LearnedStream(truck, ckpt, absolute), _rows(log))[:, 0], as_is,
                                   rtol=1e-5)
    with pytest.raises(ConfigError, match=r"elevation_reference = 'sea': expected one of \['standstill', 'none'\]"):
        replace(settings, elevation_reference="sea")


def test_a_derived_input_needs_only_its_source_column(truck, log_9t):
    df = log_9t[0].iloc[::10].reset_index(drop=True).drop(columns=["accel_mps2"])
    ckpt = _estimator_ckpt(DERIVED_FEATURES, n_steps=40, rate_hz=10.0)
    settings = LearnedSettings(n_steps=40, rate_hz=10.0, rel_std=0.03, window_start="rolling", hop_s=1.0)
    log = check_log(df, truck, source_columns(DERIVED_FEATURES) + ["gear"])
    assert np.isfinite(learned_trace(log, truck, ckpt, settings).mass_kg).all()
    no_speed = check_log(df.drop(columns=["speed_mps"]), truck, ["engine_torque_nm", "engine_speed_rpm",
                                                                    "pedal_pct", "gear"])
    with pytest.raises(DataError, match=r"missing column\(s\) \['speed_mps'\]"):
        learned_trace(no_speed, truck, ckpt, settings)


def test_onset_windows_start_at_the_last_steady_sample():
    from hdvmass.sensor.batch import window_starts

    s = LearnedSettings(n_steps=5, rate_hz=10.0, rel_std=0.0, onset_quiet_s=0.3, max_windows=1)
    pedal = np.array([0, 0, 0, 0, 0, 30, 60, 60, 60, 60, 60, 60, 0, 0, 0, 0, 0, 0, 0, 0], dtype=float)
    # onsets: 0 -> 30 at sample 5 (window from 4); 60 -> 0 at 12 (window from 11); 30 -> 60 at 6 is no onset
    np.testing.assert_array_equal(window_starts(pedal, pedal.size, s), [4, 11])
    # a window that would run past the log's end is not started
    np.testing.assert_array_equal(window_starts(pedal[:15], 15, s), [4])


@pytest.mark.parametrize("min_net_force_n", [None, 2000.0])
def test_supervised_stream_follows_or_holds(truck, log_9t, min_net_force_n):
    cfg = RlsSensorConfig(window_s=30.0, min_net_force_n=min_net_force_n)
    torch.manual_seed(0)
    feats = ("speed_mps", "engine_speed_rpm", "engine_torque_nm", "accel_mps2", "mass_hat_kg")
    net = SupervisorNet(NetConfig(cell="lstm", hidden_units=4, n_layers=2, dropout=0.2, n_inputs=5)).eval()
    norm = MinMaxNormaliser(np.array([15, 600, -200, -1, 5000.0]), np.array([27, 2000, 1000, 1, 15000.0]), feats)
    sup = Checkpoint(net, "supervisor", "truck", feats, norm, None, {"rate_hz": 10.0, "threshold": 0.0})
    log = check_log(log_9t[0], truck, rls_required(cfg) + ["accel_mps2"])
    rows = _rows(log)
    rls_out = run_stream(RlsStream(truck, log.rate_hz, cfg), rows)
    # threshold 0: always reliable -> the RLS itself at every sample the RLS uses, held in between
    always = run_stream(SupervisedRlsStream(truck, log.rate_hz, sup, SupervisorSettings(10.0, 0.0), cfg), rows)
    core = rls_core(log, truck, cfg)
    h = core.half_window
    used = np.r_[np.zeros(h, bool), core.used[:-h]]  # the output at k is the regressor sample k - h
    assert used.sum() > 1000 and (~used[h:]).sum() > (100 if min_net_force_n else 0)
    np.testing.assert_allclose(always[used, 0], rls_out[used, 0], rtol=1e-12)
    held = np.flatnonzero(~used)
    held = held[held > np.argmax(used)]
    np.testing.assert_array_equal(always[held, 0], always[held - 1, 0])
    # threshold above 1: never reliable -> the start value throughout, and so says the batch path
    never_settings = SupervisorSettings(10.0, 1.5)
    never = run_stream(SupervisedRlsStream(truck, log.rate_hz, sup, never_settings, cfg), rows)
    start = 0.5 * (truck.body.mass_unladen_kg + truck.body.mass_max_kg)
    assert np.all(never[:, 0] == start) and not never[:, 2].any()
    b = supervised_trace(log, truck, sup, never_settings, cfg)
    assert np.all(b.mass_kg == start) and not b.reliable.any()
    b_always = supervised_trace(log, truck, sup, SupervisorSettings(10.0, 0.0), cfg)
    np.testing.assert_allclose(b_always.mass_kg, always[:, 0], rtol=1e-9)
    # averaged over 2 s of reliable time: the mean of the last 200 RLS estimates it used, in both paths
    avg = SupervisorSettings(10.0, 0.0, average_s=2.0)
    s_avg = run_stream(SupervisedRlsStream(truck, log.rate_hz, sup, avg, cfg), rows)
    b_avg = supervised_trace(log, truck, sup, avg, cfg)
    np.testing.assert_allclose(b_avg.mass_kg, s_avg[:, 0], rtol=1e-9)
    np.testing.assert_allclose(b_avg.mass_std_kg, s_avg[:, 1], rtol=1e-9)
    n = int(2.0 * log.rate_hz)
    used_m = rls_out[used, 0]
    expect = np.array([used_m[max(0, i + 1 - n): i + 1].mean() for i in range(used_m.size)])
    np.testing.assert_allclose(s_avg[used, 0], expect, rtol=1e-9)
    assert np.abs(s_avg[used, 0] - rls_out[used, 0]).max() > 1.0  # it does average


def test_supervisor_settings_check_the_average_window():
    with pytest.raises(ConfigError, match=r"average_s = -1.0: expected a number of seconds >= 0"):
        SupervisorSettings(10.0, 0.5, average_s=-1.0)
    feats = ("speed_mps", "engine_speed_rpm", "engine_torque_nm", "accel_mps2", "mass_hat_kg")
    net = SupervisorNet(NetConfig(cell="lstm", hidden_units=4, n_layers=2, dropout=0.2, n_inputs=5)).eval()
    extra = {"rate_hz": 10.0, "threshold": 0.4, "average_reliable_s": 60.0}
    ckpt = Checkpoint(net, "supervisor", "truck", feats, None, None, extra)
    assert SupervisorSettings.from_checkpoint(ckpt).average_s == 60.0  # the stage's, stored with the network
    assert SupervisorSettings.from_checkpoint(ckpt, average_s=0.0).average_s == 0.0
    old = Checkpoint(net, "supervisor", "truck", feats, None, None, {"rate_hz": 10.0, "threshold": 0.4})
    assert SupervisorSettings.from_checkpoint(old).average_s == 0.0
    for value in ("60", -5.0, float("nan")):
        bad = Checkpoint(net, "supervisor", "truck", feats, None, None, {**extra, "average_reliable_s": value})
        with pytest.raises(DataError, match=r"average_reliable_s = .*: expected seconds >= 0"):
            SupervisorSettings.from_checkpoint(bad)


def test_estimate_is_a_named_triple():
    e = Estimate(9000.0, 100.0, True)
    m, s, r = e
    assert (m, s, r) == (9000.0, 100.0, True) and math.isfinite(e.mass_std_kg)


def test_vahidi_runs_without_the_drive_force_selection():
    assert RlsSensorConfig().min_net_force_n == 2000.0
    assert RlsSensorConfig(variant="vahidi").min_net_force_n is None
    assert RlsSensorConfig(variant="vahidi", min_net_force_n="auto").min_net_force_n is None
    with pytest.raises(ConfigError, match=r"min_net_force_n = 2000.0 with the 'vahidi' variant.*expected None"):
        replace(RlsSensorConfig(), variant="vahidi")
    with pytest.raises(ConfigError, match=r"min_net_force_n = 'always': expected 'auto', None or a finite force"):
        RlsSensorConfig(min_net_force_n="always")


@pytest.mark.parametrize("mass_kg,seed", [(7600.0, 31), (11800.0, 32)])
def test_vahidi_sensor_recovers_the_mass_on_a_realistic_log(truck, mass_kg, seed):
    # every simulator effect on (torque noise, offset, latency, slip); the gain error is the torque's, not the RLS's
    df, row = random_pedal_logs(truck, [mass_kg], duration_s=600.0, seed=seed, speed_band_kph=(62.0, 92.0),
                                hold_s=(1.5, 11.0))[0]
    cfg = RlsSensorConfig(variant="vahidi")
    log = check_log(df.drop(columns=[c for c in df.columns if c.startswith("true_")]), truck, rls_required(cfg))
    m_hat = float(rls_trace(log, truck, cfg).mass_kg[-1])
    assert abs(m_hat / (mass_kg * (1.0 + float(row["torque_gain_error"]))) - 1.0) < 0.04


# --- time stamps (hdvmass.sensor.sample_clock) ------------------------------------------------------------

def _streams(truck, sup, slip=False):
    """An RLS, a supervised RLS and a learned stream (10 Hz network), each made afresh by the call."""
    cfg = RlsSensorConfig(window_s=30.0, slip_correction=slip)
    est = _estimator_ckpt(FEATURES, n_steps=40, rate_hz=10.0)
    return {"rls": (lambda: RlsStream(truck, 100.0, cfg), 100.0),
            "supervised-rls": (lambda: SupervisedRlsStream(truck, 100.0, sup, SupervisorSettings(10.0, 0.5), cfg,
                                                           ("clutch_engaged", "brake_pct", "grade_rad",
                                                            "accel_mps2")), 100.0),
            "lstm": (lambda: LearnedStream(truck, est, LearnedSettings(n_steps=40, rate_hz=10.0, rel_std=0.03,
                                                                       accel_min_mps2=-1.0, max_windows=3)), 10.0)}


def _timed_rows(truck, log_9t, rate_hz, t0_s=0.0):
    df = log_9t[0] if rate_hz == 100.0 else log_9t[0].iloc[::10].reset_index(drop=True)
    log = check_log(df, truck, ["speed_mps", "engine_torque_nm", "engine_speed_rpm", "gear", "clutch_engaged",
                                "brake_pct", "grade_rad", "accel_mps2", "pedal_pct"])
    rows = _rows(log)
    return rows, [{**r, "t_s": t0_s + t} for r, t in zip(rows, log.t_s)]


@pytest.mark.parametrize("kind", ["rls", "supervised-rls", "lstm"])
@pytest.mark.parametrize("slip", [False, True], ids=["plain", "slip"])
def test_a_pause_in_the_time_stamps_is_the_gap_samples_it_skipped(truck, log_9t, mass_weighted_supervisor, kind,
                                                                  slip):
    """Samples missing from a timed stream are taken as gap samples: the estimate is the one a stream fed
    NaN rows in their place gives, sample for sample; closing the pause up would differ."""
    if slip and kind == "lstm":
        pytest.skip("the learned stream has no slip correction")
    make, rate = _streams(truck, mass_weighted_supervisor, slip)[kind]
    rows, timed = _timed_rows(truck, log_9t, rate)
    n = len(rows) * 3 // 4
    # two pauses (0.05 s and 0.3 s at 100 Hz, 0.1 and 0.3 s at 10 Hz) where the estimate is moving
    moving = np.flatnonzero(np.diff(run_stream(make(), rows[:n])[:, 0]) != 0)
    a, b = moving[len(moving) // 3], moving[2 * len(moving) // 3]
    pause = [a + i for i in range(max(1, int(rate // 20)))] + [b + i for i in range(3 * int(rate // 10))]
    gap_rows = [{k: (math.nan if i in pause else v) for k, v in r.items()} for i, r in enumerate(rows[:n])]
    kept = [i for i in range(n) if i not in pause]
    want = run_stream(make(), gap_rows)[kept]
    got = run_stream(make(), [timed[i] for i in kept])
    np.testing.assert_array_equal(got, want)
    assert not np.array_equal(run_stream(make(), [rows[i] for i in kept]), want)
    # a stamp off by a fifth of a period and a float epoch clock read the same
    jitter = np.random.default_rng(0).uniform(-0.2, 0.2, n) / rate
    epoch = [{**timed[i], "t_s": 1.7e9 + timed[i]["t_s"] + jitter[i]} for i in kept]
    np.testing.assert_array_equal(run_stream(make(), epoch), want)


@pytest.mark.parametrize("kind", ["rls", "supervised-rls", "lstm"])
def test_a_time_stamp_out_of_order_is_refused_and_changes_nothing(truck, log_9t, mass_weighted_supervisor, kind):
    make, rate = _streams(truck, mass_weighted_supervisor)[kind]
    _, timed = _timed_rows(truck, log_9t, rate)
    n = len(timed) // 2
    want = run_stream(make(), timed[:n + 200])
    t = timed[n - 1]["t_s"]
    period = 1.0 / rate
    bad = {"goes back": t - 5 * period, "repeats": t, "faster than": t + 0.3 * period,
           "expected a finite time stamp": math.nan}
    for words, t_bad in [*bad.items(), ("expected a finite time stamp", "12.5"), ("expected a finite", None)]:
        stream = make()
        run_stream(stream, timed[:n])
        with pytest.raises(DataError, match=f"'t_s' = .*{words}"):
            stream.update({**timed[n], "t_s": t_bad})
        # a pause before a value that is not a number: refused before the gap samples are fed
        with pytest.raises(DataError, match="sample 'speed_mps' = 'fast': expected a number"):
            stream.update({**timed[n], "t_s": t + 3 * period, "speed_mps": "fast"})
        np.testing.assert_array_equal(np.vstack([want[:n], run_stream(stream, timed[n:n + 200])]), want)
    stream = make()
    run_stream(stream, timed[:10])
    with pytest.raises(DataError, match="sample lacks 't_s', which the earlier samples carried"):
        stream.update({k: v for k, v in timed[10].items() if k != "t_s"})
    untimed = make()
    untimed.update({k: v for k, v in timed[0].items() if k != "t_s"})
    with pytest.raises(DataError, match="carries 't_s' = .* which the earlier samples did not"):
        untimed.update(timed[1])
    untimed.reset()   # starts afresh, with time stamps now
    run_stream(untimed, timed[:10])


def test_samples_at_another_rate_than_the_stream_s_are_refused(truck, log_9t, mass_weighted_supervisor):
    """A network stream fed the log's 100 Hz samples (it runs at its own 10 Hz) is refused at the second
    sample, not run as ten times slower driving; the 10 Hz samples fed to a 100 Hz RLS are gaps."""
    make, _ = _streams(truck, mass_weighted_supervisor)["lstm"]
    _, fast = _timed_rows(truck, log_9t, 100.0)
    stream = make()
    stream.update(fast[0])
    with pytest.raises(DataError, match=r"steps 0\.01 s, faster than the stream's 0\.1 s .*at 10 Hz"):
        stream.update(fast[1])
    make_rls, _ = _streams(truck, mass_weighted_supervisor)["rls"]
    _, slow = _timed_rows(truck, log_9t, 10.0)
    out = run_stream(make_rls(), slow)
    assert not out[:, 2].any() and np.all(out[:, 0] == out[0, 0])   # nothing usable: nine gaps in ten


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(steps=st.lists(st.tuples(st.sampled_from([1.0, 1.0, 1.0, 1.3, 2.0, 7.0, 0.0, -1.0, 0.2, math.nan, math.inf]),
                                st.sampled_from([None, "speed_mps", "gear", "engine_torque_nm"]),
                                st.sampled_from([math.nan, "x", None, -1e9, 0.0])),
                      min_size=1, max_size=25))
def test_a_timed_stream_refuses_or_masks_and_never_turns_nan(truck, log_9t, steps):
    """Malformed time stamps and values thrown at a timed stream: each sample is refused with a DataError,
    leaving the stream as a stream that never saw it, or taken (as a gap where it is one); never a
    traceback of another kind and never a NaN estimate."""
    cfg = RlsSensorConfig(window_s=30.0)
    _, timed = _timed_rows(truck, log_9t, 100.0)
    stream, shadow = RlsStream(truck, 100.0, cfg), RlsStream(truck, 100.0, cfg)
    t, i = 0.0, 3000
    for periods, col, value in steps:
        t_next = t + periods * 0.01
        sample = {**timed[i], "t_s": t_next}
        if col is not None:
            sample[col] = value
        try:
            est = stream.update(sample)
        except DataError:
            continue
        assert est == shadow.update(sample) and np.isfinite(est[:2]).all()
        t, i = t_next, i + 1
    follow = [{**r, "t_s": t + 0.01 * (k + 1)} for k, r in enumerate(timed[i:i + 300])]
    np.testing.assert_array_equal(run_stream(stream, follow), run_stream(shadow, follow))


def test_a_short_pause_in_a_log_is_masked_as_the_rows_it_skipped(truck, log_9t):
    """The batch call takes a pause in a log's time stamps (a dropped stretch of frames) as the NaN rows it
    skipped: the same checked log, masked samples and estimate as the log with NaN rows there, and the
    stream fed the log's timed samples gives it too; a pause longer than max_gap_s is refused."""
    from hdvmass.sensor.log_check import OPTIONAL

    cfg = RlsSensorConfig(window_s=30.0)
    df = log_9t[0].reset_index(drop=True)
    req = rls_required(cfg)
    used = [c for c in [*req, *OPTIONAL] if c in df.columns]
    cut = [*range(3000, 3005), *range(7000, 7015)]   # 0.05 s and 0.15 s at 100 Hz (max_gap_s 0.2 s)
    paused = df.drop(index=cut).reset_index(drop=True)
    nan_rows = df.astype({c: float for c in used})
    nan_rows.loc[cut, used] = np.nan
    log_p, log_n = check_log(paused, truck, req), check_log(nan_rows, truck, req)
    assert log_p.n_samples == len(df) and log_p.masked.sum() == log_n.masked.sum() >= len(cut)
    np.testing.assert_allclose(log_p.t_s, log_n.t_s, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(log_p.masked, log_n.masked)
    for col in log_n.signals:
        np.testing.assert_allclose(log_p.signals[col], log_n.signals[col], rtol=1e-9, err_msg=col)
    batch = rls_trace(log_p, truck, cfg)
    _assert_stream_equals(np.c_[rls_trace(log_n, truck, cfg).mass_kg, rls_trace(log_n, truck, cfg).mass_std_kg,
                                rls_trace(log_n, truck, cfg).reliable], batch)
    timed = [{**{c: r[c] for c in used}, "t_s": r["t_s"]} for r in paused.to_dict(orient="records")]
    out = run_stream(RlsStream(truck, 100.0, cfg, [c for c in used if c in RlsStream._OPTIONAL]), timed)
    kept = np.flatnonzero(~np.isin(np.arange(len(df)), cut))
    _assert_stream_equals(out, type(batch)(batch.method, batch.t_s[kept], batch.mass_kg[kept],
                                           batch.mass_std_kg[kept], batch.reliable[kept]))
    with pytest.raises(DataError, match=r"'t_s' jumps 0.310 s at row 3000 .* 30 samples skipped at 100 Hz: "
                                        r"pauses up to 20 samples"):
        check_log(df.drop(index=range(3000, 3030)), truck, req)
