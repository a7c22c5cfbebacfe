"""RLS on simulated logs: regressors from CAN signals, every variant, labels and splits."""

import numpy as np
import pytest

from hdvmass.estimation.labelling import VARIANTS, balanced_window_split, estimate_mass, reliability_labels
from hdvmass.estimation.regressors import RegressorConfig, compute_regressors
from hdvmass.errors import ConfigError, DataError
from hdvmass.physics.drivers import RandomPedalDriver
from hdvmass.physics.effects import Effects
from hdvmass.physics.sensors import draw_sensor_errors, measure
from hdvmass.physics.simulate import Road, ScenarioBatch, simulate

RATE = 100.0
RLS = {"window_s": 120, "regularisation": 1e6, "theta0_per_kg": 1e-4, "forgetting": 0.9995,
       "forgetting_grade": 0.999, "regressors": {"accel_source": "speed"}}


def logged(truck, effects, masses, seconds, seed=0):
    n = len(masses)
    b = ScenarioBatch(np.asarray(masses, float), np.full(n, 75 / 3.6), np.full(n, 8), np.ones(n, bool),
                      np.zeros(n), Road.flat(n), int(seconds * RATE))
    rng = np.random.default_rng(seed)
    truth = simulate(truck, effects, b, RandomPedalDriver(n, rng, (60 / 3.6, 95 / 3.6), seconds))
    sig = measure(truck, effects, truth, draw_sensor_errors(truck, effects, n, rng), rng, 1 / RATE)
    return sig, truth


@pytest.fixture(scope="module")
def ideal_logs(truck):
    masses = [7000.0, 9500.0, 12000.0]
    sig, _ = logged(truck, Effects.all_off(), masses, 900)
    return sig, np.array(masses)


@pytest.mark.parametrize("variant", VARIANTS)
def test_every_variant_recovers_the_mass_without_model_gap(truck, ideal_logs, variant):
    sig, masses = ideal_logs
    usable = np.ones(sig["speed_mps"].shape, bool)
    # the ideal simulator has a lossless driveline, no delay and one rolling coefficient: so must the regressor
    ideal = {**RLS, "regressors": {"accel_source": "accelerometer", "driveline_efficiency": False,
                                   "torque_latency_s": 0.0, "speed_dependent_rolling": False}}
    m_hat = estimate_mass(sig, usable, truck, RATE, ideal, variant)
    err = np.abs(m_hat[:, -1] - masses) / masses
    assert err.max() < 1e-3, f"{variant}: {err}"


def test_regressors_match_the_truth_model(truck):
    # with the realistic powertrain but perfect sensors, phi/y built from signals are close to the truth
    fx = Effects(sensor_noise=False, sensor_bias=False, sensor_quantisation=False, sensor_delay=False,
                 ecu_torque_error=False, tyre_slip=False)
    sig, truth = logged(truck, fx, [11000.0], 300)
    reg = compute_regressors(sig, truck, RATE, RegressorConfig(accel_source="speed", torque_latency_s=0.0))
    f_true = truth["true_traction_force_n"]
    core = slice(100, -100)
    rel = np.abs(reg.f_traction_n[:, core] - f_true[:, core]) / np.abs(f_true[:, core]).mean()
    assert np.median(rel) < 0.03  # spin losses and the shaft's twist are the remaining model gap
    # the smoothing derivative of the wheel speed follows the true acceleration except at pedal steps
    da = np.abs(reg.accel_mps2[:, core] - truth["true_accel_mps2"][:, core])
    assert np.percentile(da, 99) < 0.02 and np.median(da) < 0.002


def test_no_excitation_no_nan_estimate_held(truck):
    # a coasting stretch with the clutch open: phi = y = 0 for minutes
    sig, _ = logged(truck, Effects(), [12000.0], 400)
    usable = np.ones(sig["speed_mps"].shape, bool)
    usable[:, 20000:] = False
    for variant in VARIANTS:
        m_hat = estimate_mass(sig, usable, truck, RATE, RLS, variant)
        assert np.isfinite(m_hat).all(), variant
        held = m_hat[:, 20000 + 12000:]
        assert np.ptp(held) < 1e-6 * held.mean(), f"{variant} drifts without excitation"


def test_missing_signal_is_named(truck):
    sig, _ = logged(truck, Effects(), [9000.0], 20)
    del sig["engine_torque_nm"]
    with pytest.raises(DataError, match="engine_torque_nm"):
        compute_regressors(sig, truck, RATE)


def test_labels_and_balanced_split():
    m = np.full((1, 5), 10000.0)
    lab = reliability_labels(np.array([[10000, 10290, 10310, 9700, 9690.0]]), m, 3.0)
    assert lab.tolist() == [[1, 1, 0, 1, 0]]
    with pytest.raises(ConfigError, match="reliable_threshold_pct"):
        reliability_labels(m, m, 0.0)
    rng = np.random.default_rng(0)
    share = rng.uniform(0, 1, 200)
    split = balanced_window_split(share, (0.8, 0.1, 0.1), rng)
    counts = {s: int((split == s).sum()) for s in ("train", "val", "test")}
    assert counts == {"train": 160, "val": 20, "test": 20}  # thesis 4.2: 160 / 20 / 20 instances
    means = [share[split == s].mean() for s in ("train", "val", "test")]
    assert max(means) - min(means) < 0.05  # similar share of ones in every split
    with pytest.raises(ConfigError, match="rls.split"):
        balanced_window_split(share, (0.8, 0.3, 0.1), rng)


def test_the_gain_free_label_sees_through_the_torque_gain_error(tmp_path):
    """Simulator = RLS model except the ECU torque (gain error 5 % std, offset): the thesis label follows the
    gain draw, the gain-free label only the excitation, so it is 1 once the window holds data."""
    from hdvmass.config import compose_params, generate_config
    from hdvmass.io.generate import generate_all
    from hdvmass.io.parquet import read_dataset, scenario_table
    from hdvmass.io.preprocess import preprocess_all
    from hdvmass.io.rls_label import label_all

    p = compose_params(["profile=smoke", "effects=ideal", "effects.ecu_torque_error=true",
                        "vehicles.truck.sensors.torque_gain_error_std=0.05"])
    p["sim"]["n_jobs"] = 1
    # the ideal simulator has a lossless driveline, no signal delay and one rolling coefficient: so must the
    # regressor
    p["rls"]["regressors"].update(accel_source="accelerometer", driveline_efficiency=False, torque_latency_s=0.0,
                                  speed_dependent_rolling=False)
    generate_all(generate_config(p), tmp_path / "raw")
    preprocess_all(p, tmp_path / "raw", tmp_path / "prepared")
    label_all(p, tmp_path / "prepared", tmp_path / "labelled", tmp_path / "rls_label.json", tmp_path / "v.md")
    table, meta = read_dataset(tmp_path / "labelled" / "supervisor_multi.parquet")
    late = table[table["usable"] & (table["t_s"] >= float(p["rls"]["window_s"]))]
    assert late["label_gain_free"].mean() > 0.99
    gains = scenario_table(meta).set_index("scenario_id")["torque_gain_error"]
    share = late.groupby("scenario_id")["label"].mean()
    off = gains.loc[share.index].abs() > 0.04
    assert off.any(), "the draw gave no run with a gain error above 4 %; pick another seed"
    # a run whose torque reads more than 4 % wrong is never within 3 % by the thesis label
    assert (share[off] < 0.05).all()


def test_the_torque_latency_is_undone_sample_for_sample(truck):
    # the same drive with and without the ECU's 50 ms delay: paired with the torque reported d samples
    # later, the delayed log gives the undelayed log's regressors wherever both have a torque
    base = dict(sensor_noise=False, sensor_bias=False, sensor_quantisation=False, tyre_slip=False)
    sig_late, _ = logged(truck, Effects(**base, sensor_delay=True), [10000.0], 60)
    sig_now, _ = logged(truck, Effects(**base, sensor_delay=False), [10000.0], 60)
    d = int(round(truck.sensors.engine_torque_nm.delay_s * RATE))
    assert d == 5
    assert not np.allclose(sig_late["engine_torque_nm"], sig_now["engine_torque_nm"])
    undone = compute_regressors(sig_late, truck, RATE, RegressorConfig())  # the vehicle's latency
    as_logged = compute_regressors(sig_late, truck, RATE, RegressorConfig(torque_latency_s=0.0))
    truth = compute_regressors(sig_now, truck, RATE, RegressorConfig(torque_latency_s=0.0))
    np.testing.assert_allclose(undone.phi_n[:, :-d], truth.phi_n[:, :-d], rtol=1e-12, atol=1e-9)
    assert not np.allclose(as_logged.phi_n, truth.phi_n)
    # the last d samples have no torque yet: not valid, not used
    assert not undone.valid[:, -d:].any() and (undone.phi_n[:, -d:] == 0).all()


def test_the_rolling_coefficient_follows_the_measured_speed(truck):
    sig, _ = logged(truck, Effects(), [9000.0], 30)
    on = compute_regressors(sig, truck, RATE, RegressorConfig())
    off = compute_regressors(sig, truck, RATE, RegressorConfig(speed_dependent_rolling=False))
    t = truck.tyres
    g = 9.80665
    expected = g * t.rolling_coef_slope_per_mps * (sig["speed_mps"] - t.rolling_ref_speed_mps) * np.cos(sig["grade_rad"])
    ok = on.valid & off.valid
    np.testing.assert_allclose((on.y_mps2 - off.y_mps2)[ok], expected[ok], atol=1e-12)
    np.testing.assert_array_equal(on.phi_n, off.phi_n)


def test_a_latency_of_half_a_sample_is_interpolated(truck):
    # at 10 Hz the truck's 50 ms is half a sample: the torque paired with sample j is the mean of T[j] and
    # T[j + 1], so wherever the drive torque is positive (one efficiency branch) the traction force is the
    # mean of the forces with no shift and with a whole sample
    sig, _ = logged(truck, Effects(), [9000.0], 60)
    sig10 = {k: v[:, ::10] for k, v in sig.items()}
    half = compute_regressors(sig10, truck, 10.0, RegressorConfig())
    none = compute_regressors(sig10, truck, 10.0, RegressorConfig(torque_latency_s=0.0))
    whole = compute_regressors(sig10, truck, 10.0, RegressorConfig(torque_latency_s=0.1))
    ok = half.valid & none.valid & whole.valid & (none.f_traction_n > 0) & (whole.f_traction_n > 0)
    assert ok.sum() > 300
    np.testing.assert_allclose(half.f_traction_n[ok], 0.5 * (none.f_traction_n[ok] + whole.f_traction_n[ok]),
                               rtol=1e-12)
    assert not half.valid[:, -1].any()  # its second neighbour has not arrived


@pytest.mark.parametrize("bad", [-0.01, 2.0, float("nan"), True, "50 ms"])
def test_a_bad_torque_latency_is_named(bad):
    with pytest.raises(ConfigError, match=r"torque_latency_s = .*expected null \(the vehicle's\) or seconds in \[0, 1\]"):
        RegressorConfig(torque_latency_s=bad)


def test_a_latency_beyond_half_the_derivative_window_is_refused(truck):
    sig, _ = logged(truck, Effects(), [9000.0], 10)
    # 0.3 s at 100 Hz is 30 samples, half the 0.51 s window is 25
    with pytest.raises(ConfigError, match=r"rls.regressors.torque_latency_s: .* 0\.3 s is 30 samples.*25 samples"):
        compute_regressors(sig, truck, RATE, RegressorConfig(torque_latency_s=0.3))
    # the same latency from the vehicle file names the vehicle's field
    slow = truck.model_copy(update={"sensors": truck.sensors.model_copy(update={
        "engine_torque_nm": truck.sensors.engine_torque_nm.model_copy(update={"delay_s": 0.3})})})
    with pytest.raises(ConfigError, match=r"vehicle 'truck' sensors.engine_torque_nm.delay_s: .* 0\.3 s"):
        compute_regressors(sig, slow, RATE, RegressorConfig())
