"""Scenario catalogues: the thesis's exact counts and splits."""

import numpy as np
import pytest

from hdvmass.config import compose_params, generate_config
from hdvmass.scenarios.catalogues import build_catalogue, dataset_names


THESIS_PEDAL_GRID = ["datasets.estimator.initial_pedals_pct=[0,100]",
                     "datasets.estimator.final_pedals_pct=[0,10,20,30,40,50,60,70,80,90,100]",
                     "datasets.estimator.n_validation=495"]


@pytest.fixture(scope="module")
def thesis_cfg():
    """The thesis profile with the thesis's own pedal grid (the profile's default is denser, see conf/)."""
    return generate_config(compose_params(["profile=thesis", *THESIS_PEDAL_GRID]))


def test_default_estimator_grid_keeps_the_ranges_and_the_validation_share():
    cfg = generate_config(compose_params(["profile=thesis"]))
    sc = catalogue(cfg, "estimator_R1", "estimator").scenarios
    assert len(sc) == 9 * 4 * 6 * 6 * 5
    assert (sc["split"] == "val").sum() * 8 == len(sc)  # 1/8 as in the thesis (495 of 3960)
    assert sorted(np.unique(sc["pedal_start_pct"])) == [0, 20, 40, 60, 80, 100]
    assert sorted(np.unique(sc["pedal_end_pct"])) == [0, 20, 40, 60, 80, 100]


def catalogue(cfg, name, key=None):
    key = key or name
    spec = cfg.datasets[key]
    return build_catalogue(name, spec, cfg.vehicles[spec.vehicle], np.random.default_rng(0), cfg.dt_s)


def test_supervisor_catalogue(thesis_cfg):
    cat = catalogue(thesis_cfg, "supervisor")
    assert len(cat.scenarios) == 8
    assert np.all(cat.duration_s == 3000.0)
    assert np.all(cat.scenarios["mass_kg"] == 12000.0)
    assert cat.spec.sample_rate_hz == 100
    assert cat.duration_s.sum() / 60 == 400  # "a total of 400 min of data" (thesis 4.3)


@pytest.mark.parametrize("i", [1, 2, 3, 4])
def test_estimator_catalogues(thesis_cfg, i):
    assert dataset_names("estimator", thesis_cfg.datasets["estimator"]) == [f"estimator_R{r}" for r in (1, 2, 3, 4)]
    cat = catalogue(thesis_cfg, f"estimator_R{i}", "estimator")
    sc = cat.scenarios
    assert len(sc) == 3960
    assert (sc["split"] == "train").sum() == 3465 and (sc["split"] == "val").sum() == 495
    masses = np.unique(sc["mass_kg"])
    np.testing.assert_allclose(masses, np.linspace(6800, 6800 + 1000 * i, 9))
    assert sorted(np.unique(sc["initial_speed_mps"] * 3.6).round(6)) == [60, 70, 80, 90]
    assert sorted(np.unique(sc["pedal_start_pct"])) == [0, 100]
    assert sorted(np.unique(sc["pedal_end_pct"])) == list(range(0, 101, 10))
    assert sorted(np.unique(sc["ramp_time_s"])) == [0.5, 1, 2, 5, 10]
    # 55 manoeuvres (11 end pedals x 5 ramps) for each of the 8 start conditions, per mass
    per_start = sc.groupby(["mass_kg", "initial_speed_mps", "pedal_start_pct"]).size()
    assert len(per_start) == 9 * 8 and np.all(per_start == 55)
    # every combination once; 10 s each: 11 h of driving per range
    assert not sc.duplicated(["mass_kg", "initial_speed_mps", "pedal_start_pct", "pedal_end_pct",
                              "ramp_time_s"]).any()
    assert cat.duration_s.sum() / 3600 == pytest.approx(11.0)


def test_estimator_split_is_seeded():
    cfg = generate_config(compose_params(["profile=smoke"]))
    spec = cfg.datasets["estimator"]
    a = build_catalogue("estimator_R1", spec, cfg.vehicles["truck"], np.random.default_rng(1))
    b = build_catalogue("estimator_R1", spec, cfg.vehicles["truck"], np.random.default_rng(1))
    c = build_catalogue("estimator_R1", spec, cfg.vehicles["truck"], np.random.default_rng(2))
    assert a.scenarios["split"].equals(b.scenarios["split"])
    assert not a.scenarios["split"].equals(c.scenarios["split"])


def test_truck_test_catalogue(thesis_cfg):
    cat = catalogue(thesis_cfg, "truck_test")
    sc = cat.scenarios
    test = sc[sc["split"] == "test"]
    np.testing.assert_allclose(test["load_kg"], np.arange(0, 4001, 200))  # 0-4 t in 200 kg steps
    np.testing.assert_allclose(test["mass_kg"], 6800 + np.arange(0, 4001, 200))
    whole = sc[sc["split"] == "whole_cycle"]
    assert len(whole) == 1 and whole["mass_kg"].iloc[0] == 12000.0
    # the cycle is WLTC class 2 without the stretches above the truck's top speed
    v_kph = cat.cycle_mps[0] * 3.6
    assert v_kph.max() <= cat.vehicle.body.top_speed_kph + 1e-9
    assert cat.duration_s[0] == 1618.0
    spec = cat.spec
    assert (spec.window_start_s, spec.window_length_s, spec.segment_s) == (1520, 60, 10)  # T1-T6


def test_truck_test_window_shape(thesis_cfg):
    # thesis 5.2: T1-T3 acceleration, T4 mixed, T5 about constant speed, T6 slow deceleration
    cat = catalogue(thesis_cfg, "truck_test")
    v = cat.cycle_mps[0]
    seg = [v[int((1520 + 10 * j) / 0.01): int((1530 + 10 * j) / 0.01)] for j in range(6)]
    mean_accel = [(s[-1] - s[0]) / 10 for s in seg]
    assert all(a > 0.1 for a in mean_accel[:3])
    assert np.ptp(seg[4]) * 3.6 < 2.5
    assert -0.5 < mean_accel[5] < -0.05
    assert min(s.min() for s in seg) * 3.6 > 60  # all in top gear range


def test_bus_catalogues(thesis_cfg):
    train = catalogue(thesis_cfg, "bus_train")
    sc = train.scenarios
    assert len(sc) == 405
    assert len(np.unique(sc["mass_kg"])) == 9 and len(np.unique(sc["wind_mps"])) == 5
    assert sorted(np.unique(sc["grade_pct"])) == [-8, -6, -4, -2, 0, 2, 4, 6, 8]
    assert (sc["split"] == "val").sum() == 45  # one ninth (thesis 5.5)
    assert train.cycle_mps.max() * 3.6 == pytest.approx(50.0)
    hours = train.duration_s.sum() / 3600
    assert 10.0 < hours < 13.0  # "approximately 11 h of driving" (thesis 5.4)
    assert train.spec.sample_rate_hz == 20
    test = catalogue(thesis_cfg, "bus_test")
    st = test.scenarios
    assert len(st) == 24
    np.testing.assert_allclose(sorted(np.unique(st["mass_kg"])), 14250 + 500 * np.arange(8))
    np.testing.assert_allclose(sorted(np.unique(st["wind_mps"] * 3.6)), [12, 24, 36])
    # each test run drives flat, uphill and downhill (table 5.2: 0, +-5 %)
    np.testing.assert_allclose(np.tan(test.road.grade_rad[0]) * 100, [0, 5, -5])
    assert set(np.unique(sc["mass_kg"])).isdisjoint(np.unique(st["mass_kg"]))
