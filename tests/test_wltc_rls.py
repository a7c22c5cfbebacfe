"""RLS with an auxiliary brake inside the selection criteria (the WLTC case, docs/wltc_rls_diagnosis.md).

A retarder decelerates the truck while the service-brake signal reads 0, so
its samples pass the "no braking" criterion; eq. 4.1 has no term for it.
The log here is built from eq. 4.1 itself (top gear, lossless driveline,
no sensor errors) plus a retarder force while the pedal is released, so the
only model gap is the retarder.
"""

import numpy as np
import pytest

from hdvmass.errors import DataError
from hdvmass.estimation.labelling import estimate_mass
from hdvmass.estimation.regressors import RADPS_PER_RPM, RegressorConfig, compute_regressors
from hdvmass.physics.vehicle import G_MPS2

RATE_HZ = 100.0
MASS_KG = 12_000.0
RETARDER_N = 3_000.0  # ~0.25 m/s2 at 12 t, within the 12 kN of the truck's retarder


def rls_params(exclude_pedal_released: bool) -> dict:
    return {"window_s": 120, "regularisation": 1e6, "theta0_per_kg": 1e-4,
            "regressors": {"accel_source": "speed", "driveline_efficiency": False, "torque_latency_s": 0.0,
                           "speed_dependent_rolling": False, "exclude_pedal_released": exclude_pedal_released}}


def retarder_log(truck, seconds: float = 240.0) -> dict[str, np.ndarray]:
    """Pedal pressed (smooth torque swings) for 20 s, then released with the retarder on for 10 s, repeated."""
    n = int(seconds * RATE_HZ)
    t_s = np.arange(n) / RATE_HZ
    phase = t_s % 30.0
    released = phase >= 20.0
    # smooth torque while pressed (no steps the derivative filter would smear), full engine drag when released
    torque_nm = np.where(released, -120.0, 450.0 + 250.0 * np.sin(2 * np.pi * phase / 10.0))
    n_tot = float(truck.total_ratio(8))
    j_eq = float(truck.equivalent_inertia_kgm2(8))
    r = truck.tyres.wheel_radius_m
    b = truck.body
    half_rho_cda = 0.5 * b.air_density_kgpm3 * b.drag_coef * b.frontal_area_m2
    # eq. 3.41 with dw/dt = N a / r moved to the left: (m + J_eq N^2 / r^2) a = N T / r - F_aero - mu m g - F_ret
    m_eff = MASS_KG + j_eq * n_tot**2 / r**2
    speed = np.empty(n)
    v = 75 / 3.6
    for k in range(n):
        speed[k] = v
        f = (n_tot * torque_nm[k] / r - half_rho_cda * v * v - truck.tyres.rolling_coef * MASS_KG * G_MPS2
             - (RETARDER_N if released[k] else 0.0))
        v += f / m_eff / RATE_HZ
    one = np.ones((1, n))
    return {"speed_mps": speed[None], "engine_torque_nm": torque_nm[None],
            "engine_speed_rpm": speed[None] * n_tot / r / RADPS_PER_RPM, "gear": 8 * one.astype(int),
            "clutch_engaged": one.astype(bool), "grade_rad": 0 * one, "brake_pct": 0 * one,
            "pedal_pct": np.where(released, 0.0, 40.0)[None]}


def final_error_pct(truck, exclude: bool) -> float:
    sig = retarder_log(truck)
    usable = np.ones(sig["speed_mps"].shape, bool)  # brake_pct = 0 throughout: all of it passes the criteria
    m_hat = estimate_mass(sig, usable, truck, RATE_HZ, rls_params(exclude))
    return float((m_hat[0, -1] - MASS_KG) / MASS_KG * 100)


def test_retarder_biases_the_mass_low_when_released_pedal_samples_are_kept(truck):
    # the model gap this gate exists for: several percent low, beyond the 3 % label threshold
    assert final_error_pct(truck, exclude=False) < -3.0


def test_excluding_released_pedal_removes_the_retarder_bias(truck):
    # what is left (~0.5 %) is the derivative filter smearing the acceleration steps at press and release
    assert abs(final_error_pct(truck, exclude=True)) < 1.0


def test_released_pedal_samples_are_invalid_only_with_the_gate(truck):
    sig = retarder_log(truck, seconds=60.0)
    # the synthetic log's torque has no latency
    off = compute_regressors(sig, truck, RATE_HZ, RegressorConfig(exclude_pedal_released=False, torque_latency_s=0.0))
    on = compute_regressors(sig, truck, RATE_HZ, RegressorConfig(exclude_pedal_released=True, torque_latency_s=0.0))
    released = sig["pedal_pct"] <= 0.0
    assert off.valid[released].all()
    assert not on.valid[released].any() and on.valid[~released].all()
    assert (on.phi_n[released] == 0).all()


def test_gate_without_a_pedal_signal_is_named(truck):
    sig = retarder_log(truck, seconds=10.0)
    del sig["pedal_pct"]
    with pytest.raises(DataError, match="pedal_pct"):
        compute_regressors(sig, truck, RATE_HZ, RegressorConfig(exclude_pedal_released=True))
