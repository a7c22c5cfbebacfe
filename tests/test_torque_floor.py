"""The accuracy floor of the ECU torque's gain error: bookkeeping that the reports rely on."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from hdvmass.errors import DataError
from hdvmass.evaluation.torque_floor import floor_summary, torque_implied_abs_pct_error, gain_sensitivity, run_gains


@given(st.floats(6000, 20000), st.floats(-0.1, 0.1))
def test_an_estimate_that_only_carries_the_gain_has_no_error_left(mass_kg, gain):
    # m = F / a: an exact estimator fed a torque (1 + g) too large returns (1 + g) m
    m = np.array([mass_kg])
    e = torque_implied_abs_pct_error(m, m * (1.0 + gain), np.array([gain]))
    assert e[0] == pytest.approx(0.0, abs=1e-9)


def test_floor_summary_is_the_largest_and_mean_gain_and_the_remaining_error():
    m = np.array([7000.0, 8000.0, 9000.0])
    g = np.array([0.02, -0.04, 0.01])
    m_hat = m * (1 + g + np.array([0.0, 0.01, -0.03]))  # 0, 1 and 3 % left beside the gain's share
    s = floor_summary(m, m_hat, g, "t1_t4")
    assert s["t1_t4_torque_gain_floor_max_pct"] == pytest.approx(4.0)
    k = np.array([1.0, 2.0, 1.0])
    assert floor_summary(m, m * (1 + g * k), g, "x", k)["x_max_abs_pct_err_vs_torque_implied"] == pytest.approx(0.0)
    assert floor_summary(m, m, g, "x", k)["x_torque_gain_floor_max_pct"] == pytest.approx(8.0)
    assert s["t1_t4_torque_gain_floor_mean_pct"] == pytest.approx(7.0 / 3)
    assert s["t1_t4_max_abs_pct_err_vs_torque_implied"] == pytest.approx(3.0)
    assert s["t1_t4_mean_abs_pct_err_vs_torque_implied"] == pytest.approx(4.0 / 3)


def test_run_gains_maps_rows_to_their_run_and_names_a_missing_one():
    scenarios = [{"scenario_id": 0, "torque_gain_error": 0.01}, {"scenario_id": 3, "torque_gain_error": -0.02}]
    assert run_gains(np.array([3, 0, 3]), scenarios, "t.parquet").tolist() == [-0.02, 0.01, -0.02]
    with pytest.raises(DataError, match=r"t.parquet.*scenario_id \[7\]"):
        run_gains(np.array([0, 7]), scenarios, "t.parquet")


@given(st.floats(6000, 12000), st.floats(0.05, 1.0), st.floats(0.0, 3000.0), st.floats(-0.05, 0.05))
def test_sensitivity_is_what_a_gain_does_to_the_least_squares_mass(mass_kg, accel_mps2, resist_n, gain):
    # a window obeying F_t = m a + F_res; the least-squares mass from the reported (1 + g) F_t
    t = np.linspace(0.0, 10.0, 101)
    a = accel_mps2 * (1.0 + 0.5 * np.sin(t))
    f_t = mass_kg * a + resist_n
    k = gain_sensitivity(f_t[None], a[None], np.array([mass_kg]))[0]
    m_ls = np.sum(((1.0 + gain) * f_t - resist_n) * a) / np.sum(a * a)
    assert m_ls / mass_kg - 1.0 == pytest.approx(gain * k, rel=1e-9, abs=1e-12)
    assert k >= 1.0 - 1e-12  # resistances only ever amplify a gain error
    if resist_n == 0.0:
        assert k == pytest.approx(1.0)


def test_sensitivity_without_acceleration_is_unbounded():
    k = gain_sensitivity(np.full((1, 5), 2000.0), np.zeros((1, 5)), np.array([8000.0]))
    assert np.isinf(k[0])


def test_a_gain_of_minus_one_or_less_is_refused():
    with pytest.raises(DataError, match="exceed -1"):
        torque_implied_abs_pct_error(np.array([1.0]), np.array([1.0]), np.array([-1.0]))
