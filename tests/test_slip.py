"""The driven wheels' slip in the speed signal (hdvmass.sensor.slip, RlsSensorConfig.slip_correction)."""

from dataclasses import replace
from unittest import mock

import numpy as np
import pytest

from hdvmass.errors import ConfigError, DataError
from hdvmass.estimation.regressors import RegressorConfig
from hdvmass.io.estimate import estimate_file, load_vehicle
from hdvmass.physics.effects import Effects
from hdvmass.sensor import batch
from hdvmass.sensor.batch import SUPERVISED_RLS, SupervisorSettings, rls_core, rls_required, rls_trace, supervised_trace
from hdvmass.sensor.config import RlsSensorConfig
from hdvmass.sensor.log_check import check_log
from hdvmass.sensor.simlogs import random_pedal_logs
from hdvmass.sensor.slip import modelled_slip, slip_acceleration_mps2
from hdvmass.sensor.streaming import RlsStream, SupervisedRlsStream, run_stream

VEHICLE = load_vehicle("truck")
MASS_KG = 9000.0


def _log(effects: Effects, seed: int = 5, duration_s: float = 600.0):
    (df, scenario), = random_pedal_logs(VEHICLE, [MASS_KG], duration_s, seed=seed, speed_band_kph=(62.0, 92.0),
                                        hold_s=(1.5, 11.0), effects=effects)
    return df


def _rows(log, columns=None):
    """The log's samples as dicts; ``columns``: take the values from there (a frame with gaps) instead."""
    cols = list(log.signals)
    src = log.signals if columns is None else columns
    return [dict(zip(cols, vals)) for vals in zip(*[np.asarray(src[c]) for c in cols])]


def _assert_equals_trace(stream_out: np.ndarray, trace) -> None:
    """A stream's (mass, std, reliable) rows equal a batch trace's."""
    np.testing.assert_allclose(stream_out[:, 0], trace.mass_kg, rtol=1e-9)
    np.testing.assert_allclose(stream_out[:, 1], trace.mass_std_kg, rtol=1e-9)
    np.testing.assert_array_equal(stream_out[:, 2].astype(bool), trace.reliable)


def _estimate_pct(df, config: RlsSensorConfig) -> float:
    """The RLS's signed error over the log's second half, where the window holds driving only."""
    log = check_log(df.drop(columns=[c for c in df.columns if c.startswith("true_")]), VEHICLE,
                    rls_required(config))
    mass = rls_trace(log, VEHICLE, config).mass_kg
    return 100.0 * (mass[mass.size // 2:].mean() / MASS_KG - 1.0)


def test_modelled_slip_is_the_simulators():
    df = _log(Effects(), duration_s=120.0)
    r = VEHICLE.tyres.wheel_radius_m
    # the force at the contact patch before the wheels' own inertia takes its share: the shaft torque over r
    f_x = df["true_traction_force_n"].to_numpy() + VEHICLE.driveline.inertia_wheels_kgm2 \
        * df["true_accel_mps2"].to_numpy() / r**2
    s = modelled_slip(f_x, np.full(len(df), MASS_KG),
                      df["true_grade_rad"].to_numpy(), VEHICLE.tyres)
    true = df["true_slip"].to_numpy()
    # the simulator logs the slip of the step before (its state), set from that step's shaft torque; the log
    # stores float32
    assert np.abs(true).max() > 0.005
    np.testing.assert_allclose(s[:-1], true[1:], rtol=1e-5, atol=1e-9)


def test_slip_acceleration_is_the_derivative_of_v_times_s():
    rate = 100.0
    t = np.arange(0.0, 30.0, 1.0 / rate)
    v = 20.0 + 0.4 * t
    tyres = VEHICLE.tyres
    f = 1.5e4 + 5e3 * np.sin(0.5 * t)
    m = np.full(t.size, 8000.0)
    s = f / (tyres.slip_stiffness * tyres.driven_axle_load_share * m * 9.80665)
    v_w = v * (1.0 + s)
    got = slip_acceleration_mps2(v_w, f, m, 0.0, tyres, rate)
    # d(v s)/dt, analytically
    ds = 5e3 * 0.5 * np.cos(0.5 * t) / (tyres.slip_stiffness * tyres.driven_axle_load_share * m * 9.80665)
    want = 0.4 * s + v * ds
    inner = slice(50, -50)
    np.testing.assert_allclose(got[inner], want[inner], rtol=1e-4, atol=1e-6)
    assert np.abs(want[inner]).max() > 0.05  # not a test of zeros


def test_slip_correction_recovers_the_mass_the_slip_hides():
    # an exact ECU torque: the slip is the main error left in eq. 4.1
    df = _log(Effects(ecu_torque_error=False))
    plain = _estimate_pct(df, RlsSensorConfig())
    corrected = _estimate_pct(df, RlsSensorConfig(slip_correction=True))
    assert plain < -0.5
    assert abs(corrected) < 0.2 * abs(plain)
    # without slip in the log the correction errs the other way, by about as much: what the docs warn of
    df0 = _log(Effects(ecu_torque_error=False, tyre_slip=False))
    shift = _estimate_pct(df0, RlsSensorConfig(slip_correction=True)) - _estimate_pct(df0, RlsSensorConfig())
    assert 0.5 * (corrected - plain) < shift < 2.0 * (corrected - plain)


def test_the_supervisor_still_reads_the_uncorrected_rls(mass_weighted_supervisor):
    from hdvmass.sensor.batch import SupervisorSettings, supervised_trace

    df = _log(Effects(), duration_s=300.0)
    sup = mass_weighted_supervisor
    config = replace(SUPERVISED_RLS, slip_correction=True)
    log = check_log(df.drop(columns=[c for c in df.columns if c.startswith("true_")]), VEHICLE,
                    rls_required(config) + ["accel_mps2"])
    settings = SupervisorSettings(10.0, 0.5, average_s=5.0)
    seen = []
    real_inputs = batch.supervisor_inputs

    def recording(log_, core, *args):
        seen.append(core.mass_kg.copy())
        return real_inputs(log_, core, *args)

    with mock.patch.object(batch, "supervisor_inputs", recording):
        corrected = supervised_trace(log, VEHICLE, sup, settings, config)
        plain = supervised_trace(log, VEHICLE, sup, settings, SUPERVISED_RLS)
    uncorrected = rls_core(log, VEHICLE, replace(SUPERVISED_RLS, offset="none")).mass_kg
    # both times the supervisor read the RLS it was trained on, to the last bit
    np.testing.assert_array_equal(seen[0], uncorrected)
    np.testing.assert_array_equal(seen[1], uncorrected)
    assert corrected.info["flag_share"] == plain.info["flag_share"] > 0.5
    # under the same flags, another RLS gives the estimate
    assert np.abs(corrected.mass_kg - plain.mass_kg).max() > 10.0


def test_without_the_offset_correction_the_uncorrected_rls_runs_once(mass_weighted_supervisor):
    """With the slip correction and offset none, the RLS the supervisor reads is the one the slip is modelled
    at: the batch call runs it once, and the result is that of modelling the slip at it explicitly."""
    df = _log(Effects(), duration_s=200.0)
    config = replace(SUPERVISED_RLS, offset="none", slip_correction=True)
    log = check_log(df.drop(columns=[c for c in df.columns if c.startswith("true_")]), VEHICLE,
                    rls_required(config) + ["accel_mps2"])
    settings = SupervisorSettings(10.0, 0.5, average_s=5.0)
    with mock.patch.object(batch, "rls_core", wraps=batch.rls_core) as counted:
        got = supervised_trace(log, VEHICLE, mass_weighted_supervisor, settings, config)
    assert counted.call_count == 2                  # the uncorrected RLS, then the corrected one
    real_core = batch.rls_core

    def recomputing(*args, slip_mass_kg=None, **kwargs):   # models the slip at a fresh uncorrected RLS
        return real_core(*args, **kwargs)

    with mock.patch.object(batch, "rls_core", recomputing):
        want = supervised_trace(log, VEHICLE, mass_weighted_supervisor, settings, config)
    np.testing.assert_array_equal(got.mass_kg, want.mass_kg)
    np.testing.assert_array_equal(got.mass_std_kg, want.mass_std_kg)
    np.testing.assert_array_equal(got.reliable, want.reliable)
    assert got.reliable.mean() > 0.3


def test_the_corrected_estimate_uses_no_later_samples():
    df = _log(Effects(), duration_s=300.0)
    log_df = df.drop(columns=[c for c in df.columns if c.startswith("true_")])
    config = RlsSensorConfig(slip_correction=True)
    t0 = 200.0
    later = log_df.copy()
    later.loc[later["t_s"] > t0, "engine_speed_rpm"] *= 1.1
    later.loc[later["t_s"] > t0, "engine_torque_nm"] *= 0.9
    a = rls_trace(check_log(log_df, VEHICLE, rls_required(config)), VEHICLE, config)
    b = rls_trace(check_log(later, VEHICLE, rls_required(config)), VEHICLE, config)
    upto = a.t_s <= t0
    np.testing.assert_array_equal(a.mass_kg[upto], b.mass_kg[upto])
    np.testing.assert_array_equal(a.mass_std_kg[upto], b.mass_std_kg[upto])
    assert np.abs(a.mass_kg[~upto] - b.mass_kg[~upto]).max() > 1.0
    # it reports twice the derivative window's half later than the uncorrected RLS
    assert a.info["delay_s"] == pytest.approx(2 * rls_trace(check_log(log_df, VEHICLE, rls_required(config)),
                                                            VEHICLE, RlsSensorConfig()).info["delay_s"])


def test_bad_slip_settings_are_refused():
    with pytest.raises(ConfigError, match=r"slip_correction = 'yes': expected true or false"):
        RlsSensorConfig(slip_correction="yes")
    with pytest.raises(ConfigError, match=r"slip_correction with accel_source = 'accelerometer'"):
        RlsSensorConfig(slip_correction=True, regressors=RegressorConfig(accel_source="accelerometer"))
    with pytest.raises(DataError, match=r"mass 0.0 kg at sample 1: expected a finite mass > 0"):
        modelled_slip(np.ones(3), np.array([9000.0, 0.0, 9000.0]), 0.0, VEHICLE.tyres)
    with pytest.raises(DataError, match=r"mass of shape \(2,\), expected one per force sample, \(3,\)"):
        modelled_slip(np.ones(3), np.array([9000.0, 9000.0]), 0.0, VEHICLE.tyres)


def test_cli_refuses_the_slip_correction_for_the_networks(tmp_path):
    df = _log(Effects(), duration_s=60.0)
    path = tmp_path / "log.parquet"
    df.drop(columns=[c for c in df.columns if c.startswith("true_")]).to_parquet(path)
    with pytest.raises(ConfigError, match=r"--slip-correction with --method lstm"):
        estimate_file(path, "truck", "lstm", "no_model.pt", slip_correction=True)
    trace = estimate_file(path, "truck", "rls", slip_correction=True)
    assert trace.info["slip_correction"] is True


@pytest.mark.parametrize("config", [
    RlsSensorConfig(slip_correction=True),
    replace(SUPERVISED_RLS, slip_correction=True),
    RlsSensorConfig(slip_correction=True, variant="vahidi"),
    RlsSensorConfig(slip_correction=True, variant="constant_forgetting", window_s=30.0),
    RlsSensorConfig(slip_correction=True, update="pooled", min_net_force_n=None),
], ids=["sliding_window", "offset_pooled", "vahidi", "constant_forgetting", "update_pooled"])
def test_slip_corrected_stream_equals_batch(config):
    df = _log(Effects(), duration_s=240.0)
    log = check_log(df.drop(columns=[c for c in df.columns if c.startswith("true_")]), VEHICLE,
                    rls_required(config))
    want = rls_trace(log, VEHICLE, config)
    stream = RlsStream(VEHICLE, log.rate_hz, config)
    assert stream.half_window == 2 * RlsStream(VEHICLE, log.rate_hz, replace(config, slip_correction=False)).half_window
    out = run_stream(stream, _rows(log))
    _assert_equals_trace(out, want)
    # the correction is in it: the uncorrected stream reads otherwise
    plain = run_stream(RlsStream(VEHICLE, log.rate_hz, replace(config, slip_correction=False)), _rows(log))
    assert np.abs(out[:, 0] - plain[:, 0]).max() > 10.0
    # reset starts over
    stream.reset()
    np.testing.assert_array_equal(run_stream(stream, _rows(log)[:3000]), out[:3000])


def test_slip_corrected_stream_equals_batch_across_masked_gaps():
    # a NaN run keeps every sample whose slip window (2h either side) touches it out, in both paths: the batch
    # path interpolates the gap, the stream holds the last good value
    df = _log(Effects(), duration_s=240.0)
    df = df.drop(columns=[c for c in df.columns if c.startswith("true_")])
    gappy = df.copy()
    gaps = {"engine_torque_nm": [(4000, 2)], "speed_mps": [(9000, 1), (16000, 3)], "engine_speed_rpm": [(12000, 3)]}
    for col, runs in gaps.items():
        for start, length in runs:
            gappy.loc[start:start + length - 1, col] = np.nan
    config = replace(SUPERVISED_RLS, slip_correction=True)
    log = check_log(gappy, VEHICLE, rls_required(config))
    assert log.masked.sum() == 9
    want = rls_trace(log, VEHICLE, config)
    out = run_stream(RlsStream(VEHICLE, log.rate_hz, config), _rows(log, gappy))
    assert np.isfinite(out).all()
    _assert_equals_trace(out, want)
    # and the gaps cost samples: the corrected RLS used fewer than on the clean log
    clean = rls_core(check_log(df, VEHICLE, rls_required(config)), VEHICLE, config).used
    used = rls_core(log, VEHICLE, config).used
    h2 = want.info["delay_s"] * log.rate_hz
    assert not used[int(9000 - h2): int(9001 + h2)].any() and clean[int(9000 - h2): int(9001 + h2)].any()


def _torque_weighted_supervisor():
    """A small untrained supervisor whose flags follow the engine torque: they rise and fall with the pedal."""
    import torch

    from hdvmass.learning.checkpoint import Checkpoint
    from hdvmass.learning.models import NetConfig, SupervisorNet
    from hdvmass.learning.normalise import MinMaxNormaliser

    torch.manual_seed(1)
    feats = ("speed_mps", "engine_speed_rpm", "engine_torque_nm", "accel_mps2", "mass_hat_kg")
    net = SupervisorNet(NetConfig(cell="lstm", hidden_units=4, n_layers=1, dropout=0.0, n_inputs=5)).eval()
    with torch.no_grad():
        net.body.layer1.weight_ih_l0[:, 2] *= 20.0
    norm = MinMaxNormaliser(np.array([15, 600, 0, -1, 9000.0]), np.array([27, 2000, 2000, 1, 12000.0]), feats)
    return Checkpoint(net, "supervisor", "truck", feats, norm, None, {"rate_hz": 10.0, "threshold": 0.5})


def test_slip_corrected_supervised_stream(mass_weighted_supervisor):
    df = _log(Effects(), duration_s=300.0)
    config = replace(SUPERVISED_RLS, slip_correction=True)
    log = check_log(df.drop(columns=[c for c in df.columns if c.startswith("true_")]), VEHICLE,
                    rls_required(config) + ["accel_mps2"])
    rows = _rows(log)

    def run(stream):
        out, flags = [], []
        for r in rows:
            out.append(stream.update(r))
            flags.append(stream._flag)
        return np.array(out, dtype=float), np.array(flags)

    # the supervisor reads the uncorrected RLS's mass: the same flags as without the correction
    near_threshold = SupervisorSettings(10.0, 0.8)
    flags = run(SupervisedRlsStream(VEHICLE, log.rate_hz, mass_weighted_supervisor, near_threshold, config))[1]
    plain_flags = run(SupervisedRlsStream(VEHICLE, log.rate_hz, mass_weighted_supervisor, near_threshold,
                                          SUPERVISED_RLS))[1]
    np.testing.assert_array_equal(flags, plain_flags)
    assert 0.05 < flags.mean() < 0.95
    # the estimate follows the corrected RLS where the flag of its own sample (judged h samples earlier,
    # when that sample was the supervisor's newest) is up and the sample was used, and holds otherwise
    sup, settings = _torque_weighted_supervisor(), SupervisorSettings(10.0, 0.5)
    out, flags = run(SupervisedRlsStream(VEHICLE, log.rate_hz, sup, settings, config))
    assert (np.diff(flags.astype(int)) != 0).sum() > 10
    corrected = RlsStream(VEHICLE, log.rate_hz, config, ("clutch_engaged", "brake_pct", "grade_rad", "accel_mps2"))
    detail = [corrected.update_detail(r) for r in rows]
    est = np.array([d[0].mass_kg for d in detail])
    used = np.array([d[2] for d in detail])
    h = corrected.half_window // 2

    def expected(flag_of_sample):
        m, mass = 0.5 * (VEHICLE.body.mass_unladen_kg + VEHICLE.body.mass_max_kg), []
        for k in range(len(rows)):
            if flag_of_sample[k] and used[k]:
                m = est[k]
            mass.append(m)
        return np.array(mass)

    delayed = np.r_[np.zeros(h, dtype=bool), flags[:-h]]
    np.testing.assert_array_equal(out[:, 0], expected(delayed))
    assert np.abs(expected(flags) - out[:, 0]).max() > 1.0  # the delay matters
    plain_out = run(SupervisedRlsStream(VEHICLE, log.rate_hz, sup, settings, SUPERVISED_RLS))[0]
    assert np.abs(out[:, 0] - plain_out[:, 0]).max() > 10.0
    # always reliable (threshold 0): the stream equals the batch path
    always = SupervisorSettings(10.0, 0.0, average_s=5.0)
    want = supervised_trace(log, VEHICLE, sup, always, config)
    got = run_stream(SupervisedRlsStream(VEHICLE, log.rate_hz, sup, always, config), rows)
    _assert_equals_trace(got, want)


@pytest.mark.parametrize("slip_correction", [False, True])
def test_streamed_mass_free_supervisor_inputs_equal_the_batch_ones(slip_correction):
    # the gain_free / mass_free supervisors read the window's excitation and the RLS mass's rate of change:
    # the stream computes them sample by sample, the batch path over the log; each supervisor step sees the
    # mean of one block of them
    from hdvmass.estimation.labelling import excitation_features
    from hdvmass.learning.checkpoint import Checkpoint
    from hdvmass.learning.models import NetConfig, SupervisorNet
    from hdvmass.learning.normalise import MinMaxNormaliser

    feats = ("speed_mps", "engine_speed_rpm", "engine_torque_nm", "accel_mps2", "excitation_db",
             "mass_hat_rate_pct_per_s")
    net = SupervisorNet(NetConfig(cell="lstm", hidden_units=4, n_layers=1, dropout=0.0, n_inputs=6)).eval()
    norm = MinMaxNormaliser(np.array([15, 600, -200, -1, 50.0, 0.0]), np.array([27, 2000, 1000, 1, 120.0, 5.0]),
                            feats)
    sup = Checkpoint(net, "supervisor", "truck", feats, norm, None, {"rate_hz": 10.0, "threshold": 0.5})
    df = _log(Effects(), duration_s=200.0)
    config = replace(SUPERVISED_RLS, slip_correction=slip_correction, window_s=30.0)
    log = check_log(df.drop(columns=[c for c in df.columns if c.startswith("true_")]), VEHICLE,
                    rls_required(config) + ["accel_mps2"])
    stream = SupervisedRlsStream(VEHICLE, log.rate_hz, sup, SupervisorSettings(10.0, 0.5), config)
    seen_z = []
    real_step = stream.net.step

    def recording(z, state):
        seen_z.append(np.asarray(z, dtype=float)[0].copy())
        return real_step(z, state)

    stream.net.step = recording
    run_stream(stream, _rows(log))
    # the batch path's inputs, from the RLS the supervisor reads (offset none, no slip), per regressor sample
    core = rls_core(log, VEHICLE, replace(config, offset="none", slip_correction=False))
    x = batch.supervisor_inputs(log, core, feats, config.window_s)
    extra = excitation_features(core.phi_n[None], core.mass_kg[None], log.rate_hz, config.window_s)
    assert np.ptp(extra["excitation_db"]) > 10.0 and extra["mass_hat_rate_pct_per_s"].max() > 0.1
    block = stream.block
    n = len(seen_z)
    want = norm.transform(x[: n * block].reshape(n, block, -1).mean(axis=1).astype(np.float32))
    np.testing.assert_allclose(np.array(seen_z), want, rtol=1e-6, atol=1e-6)
