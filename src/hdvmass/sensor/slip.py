"""The driven wheels' slip in a wheel-speed signal, and what it adds to the acceleration.

A CAN vehicle speed read from the driven wheels (or the gearbox output) is
v_w = v (1 + s), s the longitudinal slip. The simulator's tyre, like the
linear part of any tyre model (Pacejka (2012), Tire and Vehicle Dynamics,
the slip stiffness), has s = F_x / (C_x F_z,driven), with F_z,driven =
share m g cos(gamma). The acceleration eq. 4.1 differentiates from the speed
is then a_w = d(v (1 + s))/dt = a + d(v s)/dt: under drive both terms are
positive, and the mass reads low by about s plus the share of v ds/dt that
the selection keeps (-0.5 to -2.2 % on the simulator's logs, README
"Virtual load sensor").

:func:`slip_acceleration_mps2` models s from the traction force of eq. 3.41
and a mass, takes it off the speed, v = v_w / (1 + s), and returns a_w - a,
both derivatives by the regressors' own Savitzky-Golay filter, so that
y - (a_w - a) holds the vehicle's acceleration. The mass only scales s, so
the uncorrected RLS's running estimate is good enough for it (a 10 % mass
error leaves 10 % of a 1-3 % effect).
"""

from __future__ import annotations

import numpy as np

from hdvmass.errors import DataError
from hdvmass.estimation.regressors import RegressorConfig, derivative_window_samples, smooth_derivative
from hdvmass.physics.vehicle import G_MPS2, TyreParams

__all__ = ["MAX_SLIP", "modelled_slip", "slip_acceleration_mps2"]

# the simulator's tyre saturates there too (hdvmass.physics.simulate); beyond it the linear model is void
MAX_SLIP = 0.2


def modelled_slip(f_traction_n: np.ndarray, mass_kg: np.ndarray, grade_rad: np.ndarray | float,
                  tyres: TyreParams) -> np.ndarray:
    """s = F_x / (C_x share m g cos(gamma)) per sample; NaN where the force is (the torque latency's last
    samples), so that no derivative window across them passes for a value."""
    f = np.asarray(f_traction_n, dtype=float)
    m = np.asarray(mass_kg, dtype=float)
    if m.shape != f.shape:
        raise DataError(f"slip model: mass of shape {m.shape}, expected one per force sample, {f.shape}")
    bad = np.flatnonzero(~np.isfinite(m) | (m <= 0))
    if bad.size:
        raise DataError(f"slip model: mass {float(m[bad[0]])!r} kg at sample {int(bad[0])}: expected a finite mass > 0 "
                        "at every sample")
    f_z = tyres.driven_axle_load_share * m * G_MPS2 * np.cos(np.asarray(grade_rad, dtype=float))
    return np.clip(f / (tyres.slip_stiffness * f_z), -MAX_SLIP, MAX_SLIP)


def slip_acceleration_mps2(speed_mps: np.ndarray, f_traction_n: np.ndarray, mass_kg: np.ndarray,
                           grade_rad: np.ndarray | float, tyres: TyreParams, rate_hz: float,
                           config: RegressorConfig = RegressorConfig()) -> np.ndarray:
    """a_w - a: what the driven wheels' slip adds to the acceleration differentiated from ``speed_mps``.

    All arrays (T,); ``f_traction_n`` eq. 3.41's force (non-finite where no gear is engaged),
    ``mass_kg`` the mass to model the slip with. A non-finite speed or force gives non-finite values over
    the derivative window around it.
    """
    v_w = np.asarray(speed_mps, dtype=float)
    s = modelled_slip(f_traction_n, mass_kg, grade_rad, tyres)
    window, order = config.derivative_window_s, config.derivative_polyorder
    # the filter is linear: d(v_w)/dt - d(v_w / (1 + s))/dt = d(v_w s / (1 + s))/dt
    x = v_w * s / (1.0 + s)
    bad = ~np.isfinite(x)
    d = smooth_derivative(np.where(bad, 0.0, x)[None], rate_hz, window, order)[0]
    # the filter's own edge fits refuse NaN: mark the windows around a non-finite value by hand
    spoilt = np.convolve(bad.astype(float), np.ones(derivative_window_samples(config, rate_hz)), mode="same") > 0
    return np.where(spoilt, np.nan, d)
