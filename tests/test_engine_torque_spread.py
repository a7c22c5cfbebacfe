"""Where the torque gain error lives: in the ECU's report, or in the engine (``Effects.engine_torque_spread``).

Each test compares the logged signals with the engine's nominal maps, read at the
logged pedal and engine speed, so it fails if the gain error is applied on the
wrong side of the ECU.
"""

import numpy as np
import pytest
from pydantic import ValidationError

from hdvmass.physics.effects import Effects
from hdvmass.physics.simulate import RPM_PER_RADPS, simulate
from hdvmass.sensor.simlogs import random_pedal_logs

from test_physics import batch, constant_pedal

# exact signals, torque without lag: the delivered torque is then the pedal's point of the maps at once
EXACT = dict(torque_lag=False, sensor_noise=False, sensor_bias=False, sensor_quantisation=False,
             sensor_delay=False)


def nominal_torque_nm(vehicle, pedal_pct, engine_speed_rpm):
    """T = p T_full(w) - (1 - p) T_drag(w), the engine's nominal maps (physics/simulate.py)."""
    eng = vehicle.engine
    p = pedal_pct / 100.0
    return (p * np.interp(engine_speed_rpm, eng.full_load_speed_rpm, eng.full_load_torque_nm)
            - (1 - p) * np.interp(engine_speed_rpm, eng.drag_speed_rpm, eng.drag_torque_nm))


def logged(truck, spread: bool):
    # speed band below the 95 km/h limiter, so the limiter never scales the pedal
    logs = random_pedal_logs(truck, [8000.0, 11000.0, 9500.0], duration_s=120.0, seed=5,
                             speed_band_kph=(60.0, 85.0), effects=Effects(**EXACT, engine_torque_spread=spread))
    for df, row in logs:
        nominal = nominal_torque_nm(truck, df["pedal_pct"].to_numpy(float),
                                    df["true_engine_speed_radps"].to_numpy(float) * RPM_PER_RADPS)
        yield df, row, nominal


@pytest.mark.parametrize("spread", [False, True])
def test_gain_error_sits_on_the_configured_side_of_the_ecu(truck, spread):
    gains = []
    for df, row, nominal in logged(truck, spread):
        g, offset = float(row["torque_gain_error"]), float(row["torque_offset_nm"])
        gains.append(g)
        true_nm = df["true_engine_torque_nm"].to_numpy(float)
        reported_nm = df["engine_torque_nm"].to_numpy(float)
        scale = 1.0 / (1.0 + g) if spread else 1.0
        # the engine delivers its maps (report off) or 1 / (1 + g) of them (engine off) ...
        np.testing.assert_allclose(true_nm, scale * nominal, rtol=2e-5, atol=2e-3)
        # ... and the ECU reports (1 + g) of what is delivered, plus its offset, either way
        np.testing.assert_allclose(reported_nm, (1.0 + g) * true_nm + offset, rtol=2e-5, atol=2e-3)
        if spread:
            # so the report is the nominal map: pedal and engine speed tell nothing the torque signal does not
            np.testing.assert_allclose(reported_nm - offset, nominal, rtol=2e-5, atol=2e-3)
        assert np.ptp(nominal) > 500.0  # the pedal moved the torque over a wide range
    assert max(abs(g) for g in gains) > 1e-2  # a gain error large enough for the checks to tell the sides apart


def test_engine_torque_scale_scales_the_delivered_torque(truck):
    # lossless rigid truck in top gear, full pedal from the same state: m_eff a = N T / r - F_road (eq. 3.34)
    fx = Effects.all_off()
    m_kg = 9000.0
    out = simulate(truck, fx, batch(2, m_kg, 70 / 3.6, 3), constant_pedal(2, 100.0),
                   engine_torque_scale=np.array([1.0, 0.9]))
    np.testing.assert_allclose(out["true_engine_torque_nm"][1], 0.9 * out["true_engine_torque_nm"][0], rtol=1e-12)
    n_tot, r_m = float(truck.total_ratio(8)), truck.tyres.wheel_radius_m
    m_eff = m_kg + float(truck.equivalent_inertia_kgm2(8)) * n_tot**2 / r_m**2
    drive_n = m_eff * out["true_accel_mps2"][:, 0] + out["true_aero_force_n"][:, 0] + out["true_rolling_force_n"][:, 0]
    np.testing.assert_allclose(drive_n[1], 0.9 * drive_n[0], rtol=1e-9)


@pytest.mark.parametrize("scale", [np.array([1.0]), np.array([1.0, 0.0]), np.array([1.0, np.nan])])
def test_engine_torque_scale_refuses_bad_factors(truck, scale):
    with pytest.raises(ValueError, match="engine_torque_scale: expected 2 finite positive factors"):
        simulate(truck, Effects.all_off(), batch(2, 9000.0, 70 / 3.6, 3), constant_pedal(2, 100.0),
                 engine_torque_scale=scale)


def test_spread_needs_the_gain_draw():
    with pytest.raises(ValidationError, match="engine_torque_spread = true needs ecu_torque_error = true"):
        Effects(engine_torque_spread=True, ecu_torque_error=False)
