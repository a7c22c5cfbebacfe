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
from hdvmass.sensor.batch import SUPERVISED_RLS, rls_core, rls_required, rls_trace
from hdvmass.sensor.config import RlsSensorConfig
from hdvmass.sensor.log_check import check_log
from hdvmass.sensor.simlogs import random_pedal_logs
from hdvmass.sensor.slip import modelled_slip, slip_acceleration_mps2
from hdvmass.sensor.streaming import RlsStream

VEHICLE = load_vehicle("truck")
MASS_KG = 9000.0


def _log(effects: Effects, seed: int = 5, duration_s: float = 600.0):
    (df, scenario), = random_pedal_logs(VEHICLE, [MASS_KG], duration_s, seed=seed, speed_band_kph=(62.0, 92.0),
                                        hold_s=(1.5, 11.0), effects=effects)
    return df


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
    with pytest.raises(ConfigError, match=r"streaming RLS does not model the wheels' slip"):
        RlsStream(VEHICLE, 100.0, RlsSensorConfig(slip_correction=True))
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
