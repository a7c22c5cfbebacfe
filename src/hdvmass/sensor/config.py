"""Typed configuration of the virtual load sensor's model-based estimators.

The RLS numbers default to the thesis profile (``params.yaml`` ``rls``:
sliding window of 2 min, R = 1e6 N^2, theta0 = 1e-4 1/kg) and the
selection criteria to thesis 4.3 (top gear, 60-95 km/h, clutch closed, no
braking). The RLS config itself is built by
:func:`hdvmass.estimation.labelling.rls_config`, so the sensor and the
``rls_label`` stage cannot drift apart.

Uncertainty (what ``mass_std_kg`` means; measured in
``benchmarks/bench_estimate_accuracy.py``)::

    Var(theta) = sigma^2 P c                 sigma^2: residual variance, estimated online
                                             P: the RLS covariance of theta = 1/m
                                             c: samples per independent residual
    std_stat   = m^2 sqrt(Var(theta))        (dm/dtheta = -m^2)
    std        = sqrt(std_stat^2 + (g m)^2)  g: torque gain error std of the vehicle

sigma^2 is the exponentially weighted mean of the a-priori errors
y - phi theta_{k-1} over used samples, with the memory of the RLS window.
The residuals are far from white - what the RLS model lacks (torque build-up
lag, driveline shuffle, speed-dependent rolling resistance, tyre slip) lasts
from a fraction of a second to seconds - so sigma^2 P alone is much too
small; c counts samples per independent residual. Its default, the
derivative window in samples (51 at 100 Hz), is an empirical choice checked
on 40 thesis-cycle runs separate from the benchmark's: +-2 std held 97.5 %
of the final estimates (c = 20: 87.5 %, c = 1: 60 %). No residual sees the
ECU's torque gain error (it scales phi and the estimate together), so its
std, documented per vehicle (``sensors.torque_gain_error_std``), is added
as a floor.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from hdvmass.dataprep.prepare import Criteria
from hdvmass.errors import ConfigError
from hdvmass.estimation import rls
from hdvmass.estimation.labelling import VARIANTS, rls_config
from hdvmass.estimation.regressors import (
    RADPS_PER_RPM,
    RegressorConfig,
    derivative_window_samples,
    torque_shift_samples,
)
from hdvmass.estimation.supervised import average_samples
from hdvmass.physics.vehicle import G_MPS2, VehicleParams
from hdvmass.sensor import rls_kernel as K
from hdvmass.sensor.pooled import PHI_SCALE_N, STANDSTILL_MPS, standstill_samples
from hdvmass.sensor.slip import MAX_SLIP

# RlsSensorConfig.min_net_force_n of the one-parameter variants
DRIVE_FORCE_N = 2000.0
UPDATES = ("window", "pooled")  # RlsSensorConfig.update
OFFSETS = ("none", "pooled")    # RlsSensorConfig.offset
# How far a vehicle's rolling coefficient may be off the file's (tyre wear, pressure, temperature, road surface):
# engineering estimate, one term of RlsSensorConfig.offset_prior (the other is the file's ECU torque offset)
ROLLING_COEF_REL_ERR = 0.05

__all__ = ["RlsSensorConfig", "derivative_window_samples", "default_criteria"]


def default_criteria(vehicle: VehicleParams) -> Criteria:
    """Thesis 4.3 selection for ``vehicle``: its top gear, 60 km/h up to its top speed, clutch closed, no braking."""
    top = float(vehicle.body.top_speed_kph)
    return Criteria(gear=vehicle.driveline.n_gears, speed_band_kph=(min(60.0, 0.6 * top), top))


@dataclass(frozen=True)
class RlsSensorConfig:
    """What the RLS virtual sensor runs; ``None`` fields take the vehicle's or the window's value.

    variant: one of sliding_window, constant_forgetting, exponential_resetting, vahidi.
    residual_memory_s: memory of the residual variance estimate (None: window_s).
    residual_correlation_samples: c above (None: the derivative window in samples).
    torque_gain_std: g above (None: ``vehicle.sensors.torque_gain_error_std``).
    reliable_pct: ``reliable`` when std_stat / m <= reliable_pct / 100 (the thesis's 3 %).
    prior_std_kg: std before any usable sample (None: a quarter of the vehicle's
        unladen-to-maximum mass span).
    min_net_force_n: besides the thesis 4.3 criteria, use only samples with
        phi = F_traction - F_aero >= this (None: no such selection). With
        the accelerator released a retarder may brake unseen by the brake
        signal (a force eq. 4.1 lacks), and the traction force comes from the
        ECU's drag-torque estimate and the inverse driveline efficiency, the
        least known parts of the model: on the WLTC cycle with an exact ECU
        torque such samples biased the sliding-window RLS by -10 %, and 2 kN of
        drive force as a selection took the bias to 0.1 %; on the
        press-and-release cycle it changed nothing with an exact torque and
        cost 0.5 points of mean error with the simulated ECU
        (benchmarks/bench_estimate_accuracy.py). The supervised RLS runs
        without it: its supervisor learnt from the thesis RLS. ``"auto"``
        (the default): 2 kN for the one-parameter variants, None for Vahidi's
        mass + grade model, which the selection breaks: its second parameter
        is an intercept, identified by the spread of phi, and keeping only
        phi >= 2 kN narrows that spread until the torque's noise flattens the
        slope (errors-in-variables attenuation, the mass reads high). On 20
        press-and-release runs of 900 s the final error went from +38 %
        mean (std 39 %) with the selection to +2.3 % (std 0.24 %) without,
        torque gain removed; the combination is refused. The pooled update
        (below) fits the same intercept and takes the same ``"auto"``: None.
    update: ``"window"``: the estimate is the RLS's (the sliding window's by
        default). ``"pooled"``: one least-squares fit of y = phi / m + theta_2
        over every selected sample since the last standstill of ``standstill_s``
        (:mod:`hdvmass.sensor.pooled`), adopted once it holds ``pooled_min_s``
        of them; its std adds ``model_rel_std`` of the mass, in quadrature with
        the fit's own and the torque gain's, for what the fit does not model:
        on the simulator's logs the driven wheels' slip, which the wheel-speed
        signal carries, left a -1.1 to -2.2 % bias
        (benchmarks/pooled_bias_sources.py, docs/virtual_load_sensor.md).
    offset: ``"none"``: the RLS fits eq. 4.1 as the thesis writes it.
        ``"pooled"``: each selected sample enters the one-parameter RLS as
        y - theta_2, theta_2 the constant term of the pooled fit over the
        selected samples so far (since the last standstill of
        ``standstill_s``), with a zero-mean prior of std
        ``offset_prior_mps2`` on it (:func:`hdvmass.sensor.pooled.offset_from_sums`;
        None: :meth:`offset_prior`, from the vehicle file).
        The window then tracks the mass without the ECU torque's offset in it.
        One-parameter variants with ``update="window"`` only.
    slip_correction: take the driven wheels' slip off the speed before it is
        differentiated (:mod:`hdvmass.sensor.slip`): the speed signal reads the
        driven wheels, v_w = v (1 + s), so the acceleration in eq. 4.1's y holds
        d(v s)/dt too, and the mass reads low (-0.5 to -0.8 % on
        press-and-release driving, -1.9 to -2.2 % on the WLTC in
        benchmarks/slip_correction.py). s is modelled from the traction force,
        the vehicle file's slip stiffness and driven-axle share, and the mass of
        the uncorrected RLS run beside it. Where the tyres slip less than the
        file says, the correction errs the other way (it moved the estimate by
        +0.7 % and +1.1 % on logs without slip), so it is off by default. The
        estimate then needs the log up to twice the derivative window's half
        after each sample, and is reported that much later, by the batch call
        and the streaming one alike. Speed-derived acceleration only (an
        accelerometer reads the body).
    """

    variant: str = "sliding_window"
    window_s: float = 120.0
    regularisation: float = 1.0e6
    theta0_per_kg: float = 1.0e-4
    forgetting: float = 0.9999
    forgetting_grade: float = 0.999
    regressors: RegressorConfig = field(default_factory=RegressorConfig)
    criteria: Criteria | None = None
    residual_memory_s: float | None = None
    residual_correlation_samples: float | None = None
    torque_gain_std: float | None = None
    reliable_pct: float = 3.0
    prior_std_kg: float | None = None
    min_net_force_n: float | None | Literal["auto"] = "auto"
    update: str = "window"
    standstill_s: float = 120.0   # loading takes minutes; a stop at a traffic light is shorter
    pooled_min_s: float = 5.0
    model_rel_std: float = 0.015
    offset: str = "none"
    offset_prior_mps2: float | None = None
    slip_correction: bool = False

    def __post_init__(self) -> None:
        if not isinstance(self.slip_correction, bool):
            raise ConfigError(f"RlsSensorConfig.slip_correction = {self.slip_correction!r}: expected true or false")
        if self.slip_correction and self.regressors.accel_source != "speed":
            raise ConfigError("RlsSensorConfig.slip_correction with accel_source = "
                              f"{self.regressors.accel_source!r}: an accelerometer reads the body, not the wheels; "
                              "expected accel_source 'speed' or slip_correction false")
        if self.variant not in VARIANTS:
            raise ConfigError(f"rls variant = {self.variant!r}: expected one of {list(VARIANTS)}")
        if self.update not in UPDATES:
            raise ConfigError(f"RlsSensorConfig.update = {self.update!r}: expected one of {list(UPDATES)}")
        if self.offset not in OFFSETS:
            raise ConfigError(f"RlsSensorConfig.offset = {self.offset!r}: expected one of {list(OFFSETS)}")
        if self.offset == "pooled" and (self.variant == "vahidi" or self.update == "pooled"):
            what = "the 'vahidi' variant" if self.variant == "vahidi" else "update='pooled'"
            raise ConfigError(f"RlsSensorConfig.offset = 'pooled' with {what}: that fit has its own constant term; "
                              "expected offset='none' there")
        if isinstance(self.min_net_force_n, str) and self.min_net_force_n == "auto":
            intercept = self.variant == "vahidi" or self.update == "pooled"
            object.__setattr__(self, "min_net_force_n", None if intercept else DRIVE_FORCE_N)
        for name in ("window_s", "regularisation", "theta0_per_kg", "reliable_pct", "standstill_s", "pooled_min_s",
                     "offset_prior_mps2"):
            v = getattr(self, name)
            if v is None and name == "offset_prior_mps2":
                continue
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
                raise ConfigError(f"RlsSensorConfig.{name} = {v!r}: expected a number > 0")
        f = self.min_net_force_n
        if f is not None and (isinstance(f, bool) or not isinstance(f, (int, float)) or not math.isfinite(f)):
            raise ConfigError(f"RlsSensorConfig.min_net_force_n = {f!r}: expected 'auto', None or a finite force in N")
        if f is not None and self.variant == "vahidi":
            raise ConfigError(f"RlsSensorConfig.min_net_force_n = {f!r} with the 'vahidi' variant: the drive-force "
                              "selection removes the low-force samples that identify its grade parameter and the "
                              "mass reads high (+38 % on press-and-release runs); expected None or 'auto'")
        for name in ("residual_memory_s", "residual_correlation_samples", "prior_std_kg"):
            v = getattr(self, name)
            if v is not None and (not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0):
                raise ConfigError(f"RlsSensorConfig.{name} = {v!r}: expected None or a number > 0")
        g = self.torque_gain_std
        if g is not None and (not isinstance(g, (int, float)) or not 0 <= g < 0.5):
            raise ConfigError(f"RlsSensorConfig.torque_gain_std = {g!r}: expected None or 0 <= g < 0.5")
        r = self.model_rel_std
        if isinstance(r, bool) or not isinstance(r, (int, float)) or not 0 <= r < 0.5:
            raise ConfigError(f"RlsSensorConfig.model_rel_std = {r!r}: expected 0 <= fraction < 0.5")

    @classmethod
    def from_params(cls, rls_params: dict[str, Any], **overrides: Any) -> RlsSensorConfig:
        """From a ``params.yaml`` ``rls`` block (unknown keys of that block are ignored)."""
        from hdvmass.estimation.labelling import regressor_config

        kw: dict[str, Any] = {k: rls_params[k] for k in ("variant", "window_s", "regularisation", "forgetting",
                                                         "forgetting_grade") if k in rls_params}
        if "theta0_per_kg" in rls_params:
            kw["theta0_per_kg"] = rls_params["theta0_per_kg"]
        kw["regressors"] = regressor_config(rls_params)
        kw.update(overrides)
        return cls(**kw)

    def rls_params(self) -> dict[str, Any]:
        """The ``rls`` block :func:`hdvmass.estimation.labelling.rls_config` reads."""
        return {"variant": self.variant, "window_s": self.window_s, "regularisation": self.regularisation,
                "theta0_per_kg": self.theta0_per_kg, "forgetting": self.forgetting,
                "forgetting_grade": self.forgetting_grade}

    def rls(self, rate_hz: float) -> Any:
        return rls_config(self.rls_params(), rate_hz, self.variant)

    def criteria_for(self, vehicle: VehicleParams) -> Criteria:
        return self.criteria if self.criteria is not None else default_criteria(vehicle)

    def half_window(self, rate_hz: float) -> int:
        return derivative_window_samples(self.regressors, rate_hz) // 2

    def residual_forgetting(self, rate_hz: float) -> float:
        memory_s = self.residual_memory_s if self.residual_memory_s is not None else self.window_s
        return 1.0 - 1.0 / max(memory_s * rate_hz, 1.0)

    def correlation_samples(self, rate_hz: float) -> float:
        if self.residual_correlation_samples is not None:
            return float(self.residual_correlation_samples)
        return float(derivative_window_samples(self.regressors, rate_hz))

    def gain_std(self, vehicle: VehicleParams) -> float:
        return float(vehicle.sensors.torque_gain_error_std if self.torque_gain_std is None else self.torque_gain_std)

    def offset_prior(self, vehicle: VehicleParams) -> float:
        """The prior std [m/s^2] of the offset correction's theta_2 (``offset_prior_mps2``, or from ``vehicle``).

        theta_2 is eq. 4.1's constant force error per unit mass. Two sources, in quadrature: the ECU torque's
        offset spread (``sensors.engine_torque_nm.bias_std``) through the top gear and final drive (ratio and
        efficiency) to the wheels, over the unladen mass, where a force error moves y the most; and the rolling
        coefficient off by ROLLING_COEF_REL_ERR. Truck: 10 N m x 3.2 x 0.94 / 0.506 m = 59 N over 7 t,
        0.0085 m/s^2; 5 % of 0.00738 g, 0.0036 m/s^2; 0.0092 m/s^2 (checked, not chosen, on logs of another
        seed than the accuracy benchmark's: benchmarks/offset_prior.py).
        """
        if self.offset_prior_mps2 is not None:
            return float(self.offset_prior_mps2)
        d = vehicle.driveline
        top = d.n_gears
        wheel_force_n = (vehicle.sensors.engine_torque_nm.bias_std * float(vehicle.total_ratio(top))
                         * d.gear_efficiencies[top - 1] * d.final_drive_efficiency / vehicle.tyres.wheel_radius_m)
        torque_mps2 = wheel_force_n / vehicle.body.mass_unladen_kg
        rolling_mps2 = ROLLING_COEF_REL_ERR * vehicle.tyres.rolling_coef * G_MPS2
        prior = math.hypot(torque_mps2, rolling_mps2)
        if not prior > 0.0:
            raise ConfigError(f"vehicle '{vehicle.name}': the offset correction's prior std is {prior!r} m/s^2 "
                              "(no torque offset spread and no rolling resistance): expected > 0; "
                              "set RlsSensorConfig.offset_prior_mps2")
        return prior

    def prior_std(self, vehicle: VehicleParams) -> float:
        if self.prior_std_kg is not None:
            return float(self.prior_std_kg)
        return 0.25 * float(vehicle.body.mass_max_kg - vehicle.body.mass_unladen_kg)

    # -- the compiled kernel's constants ------------------------------------
    def kernel_arrays(self, vehicle: VehicleParams, rate_hz: float, has_clutch: bool,
                      has_brake: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(cfg (N_CFG,), per-gear table (n_gears, 3), derivative coefficients (L,)) for rls_kernel.step."""
        from scipy.signal import savgol_coeffs

        cfg = np.zeros(K.N_CFG)
        r_cfg = self.rls(rate_hz)
        variant = {"sliding_window": K.SLIDING_WINDOW, "constant_forgetting": K.CONSTANT_FORGETTING,
                   "exponential_resetting": K.EXPONENTIAL_RESETTING, "vahidi": K.VAHIDI}[self.variant]
        cfg[K.C_VARIANT] = variant
        window = derivative_window_samples(self.regressors, rate_hz)
        cfg[K.C_H] = window // 2
        if isinstance(r_cfg, rls.VahidiConfig):
            cfg[K.C_R], cfg[K.C_R2] = r_cfg.regularisation
            cfg[K.C_TH0], cfg[K.C_TH20] = r_cfg.theta0
            cfg[K.C_LAM], cfg[K.C_LAM2] = r_cfg.forgetting_mass, r_cfg.forgetting_grade
            cfg[K.C_PMAX], cfg[K.C_PMAX2] = r_cfg.p_max_vector
        else:
            cfg[K.C_R] = r_cfg.regularisation[0][0]
            cfg[K.C_TH0] = r_cfg.theta0[0]
            cfg[K.C_R2] = 1.0
        if isinstance(r_cfg, rls.SlidingWindowConfig):
            cfg[K.C_NW] = r_cfg.window_samples
            cfg[K.C_W] = r_cfg.min_data_weight
        if isinstance(r_cfg, rls.ConstantForgettingConfig):
            cfg[K.C_LAM] = r_cfg.forgetting
            cfg[K.C_PMAX] = r_cfg.trace_max
        if isinstance(r_cfg, rls.ExponentialResettingConfig):
            cfg[K.C_LAM] = r_cfg.forgetting
            cfg[K.C_RESET] = (1.0 - r_cfg.forgetting) * r_cfg.regularisation_inf[0][0]
        cfg[K.C_THMIN] = r_cfg.mass_range.theta_min_per_kg
        cfg[K.C_THMAX] = r_cfg.mass_range.theta_max_per_kg
        cfg[K.C_LAMRES] = self.residual_forgetting(rate_hz)
        cfg[K.C_CORR] = self.correlation_samples(rate_hz)
        cfg[K.C_GAIN] = self.gain_std(vehicle)
        cfg[K.C_PRIOR_STD] = self.prior_std(vehicle)
        cfg[K.C_REL] = self.reliable_pct / 100.0
        b = vehicle.body
        cfg[K.C_KAERO] = 0.5 * b.air_density_kgpm3 * b.drag_coef * b.frontal_area_m2
        t = vehicle.tyres
        # mu(v) = mu + slope (v - v_ref) (hdvmass.physics.road_load.rolling_coef)
        cfg[K.C_MU] = t.rolling_coef
        cfg[K.C_MU_SLOPE] = t.rolling_coef_slope_per_mps if self.regressors.speed_dependent_rolling else 0.0
        cfg[K.C_V_REF] = t.rolling_ref_speed_mps
        cfg[K.C_TQ_SHIFT], cfg[K.C_TQ_FRAC] = torque_shift_samples(self.regressors, vehicle, rate_hz)
        cfg[K.C_R_WHEEL] = vehicle.tyres.wheel_radius_m
        cfg[K.C_EFF] = float(self.regressors.driveline_efficiency)
        cfg[K.C_ACC_SRC] = float(self.regressors.accel_source == "accelerometer")
        cfg[K.C_USE_WIND] = float(self.regressors.use_wind)
        cfg[K.C_HAS_CLUTCH] = float(has_clutch)
        cfg[K.C_HAS_BRAKE] = float(has_brake)
        crit = self.criteria_for(vehicle)
        cfg[K.C_CRIT_GEAR] = -1.0 if crit.gear is None else float(crit.gear)
        cfg[K.C_V_LO], cfg[K.C_V_HI] = crit.speed_band_kph
        cfg[K.C_CRIT_CLUTCH] = float(crit.clutch_engaged)
        cfg[K.C_CRIT_BRAKE] = float(crit.no_braking)
        n_gears = vehicle.driveline.n_gears
        cfg[K.C_N_GEARS] = n_gears
        cfg[K.C_MIN_PHI] = -np.inf if self.min_net_force_n is None else float(self.min_net_force_n)
        cfg[K.C_EXCL_PEDAL] = float(getattr(self.regressors, "exclude_pedal_released", False))
        cfg[K.C_POOLED] = float(self.update == "pooled")
        cfg[K.C_OFFSET] = float(self.offset == "pooled")
        if self.update == "pooled" or self.offset == "pooled":
            cfg[K.C_NSTILL] = standstill_samples(self.standstill_s, rate_hz)
            cfg[K.C_PMIN] = max(average_samples(self.pooled_min_s, rate_hz), 3)
            cfg[K.C_MODEL] = self.model_rel_std
            cfg[K.C_STILL_V] = STANDSTILL_MPS
            cfg[K.C_PHI_SCALE] = PHI_SCALE_N
            cfg[K.C_OFFSET_PRIOR] = self.offset_prior(vehicle)
        cfg[K.C_SLIP_K] = vehicle.tyres.slip_stiffness * vehicle.tyres.driven_axle_load_share
        cfg[K.C_SLIP_MAX] = MAX_SLIP
        gears = np.arange(1, n_gears + 1)
        d = vehicle.driveline
        tab = np.stack([vehicle.total_ratio(gears), vehicle.equivalent_inertia_kgm2(gears),
                        np.asarray(d.gear_efficiencies) * d.final_drive_efficiency], axis=1).astype(float)
        # coefficients for a dot product with x[j - h .. j + h], in time order
        coef = savgol_coeffs(window, self.regressors.derivative_polyorder, deriv=1, delta=1.0 / rate_hz, use="dot")
        return cfg, np.ascontiguousarray(tab), np.ascontiguousarray(coef, dtype=float)


OMEGA_PER_RPM = RADPS_PER_RPM
