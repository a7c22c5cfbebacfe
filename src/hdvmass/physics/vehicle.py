"""Vehicle parameters: typed, validated on construction, every value sourced.

A vehicle YAML (``conf/vehicle/*.yaml``) holds the numbers and, under
``sources``, one citation per number. ``VehicleParams.from_dict`` refuses a
file whose parameters and sources do not match one to one, so a value can
never enter the project without saying where it comes from.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from hdvmass.errors import ConfigError, format_validation_error

G_MPS2 = 9.80665  # standard gravity, ISO 80000-3


class _Frozen(BaseModel):
    # a physical parameter is a finite number: .inf or .nan in a vehicle file is a typo, not a value
    model_config = ConfigDict(frozen=True, extra="forbid", arbitrary_types_allowed=True, allow_inf_nan=False)


class EngineParams(_Frozen):
    idle_speed_rpm: float = Field(gt=0)
    max_speed_rpm: float = Field(gt=0)
    full_load_speed_rpm: tuple[float, ...]
    full_load_torque_nm: tuple[float, ...]
    # motoring (drag) torque as a positive number: fuel cut-off, the engine brakes
    drag_speed_rpm: tuple[float, ...]
    drag_torque_nm: tuple[float, ...]
    inertia_kgm2: float = Field(gt=0)
    torque_lag_s: float = Field(gt=0)
    reference_torque_nm: float = Field(gt=0)

    @model_validator(mode="after")
    def _maps(self) -> "EngineParams":
        for name_x, name_y in (("full_load_speed_rpm", "full_load_torque_nm"),
                               ("drag_speed_rpm", "drag_torque_nm")):
            x, y = getattr(self, name_x), getattr(self, name_y)
            if len(x) != len(y) or len(x) < 2:
                raise ValueError(f"{name_x} and {name_y} must have the same length >= 2, "
                                 f"got {len(x)} and {len(y)}")
            if np.any(np.diff(x) <= 0):
                raise ValueError(f"{name_x} must be strictly increasing, got {list(x)}")
            if min(y) < 0:
                raise ValueError(f"{name_y} must be >= 0, got {list(y)}")
        if not self.idle_speed_rpm < self.max_speed_rpm:
            raise ValueError(f"idle_speed_rpm ({self.idle_speed_rpm}) must be below "
                             f"max_speed_rpm ({self.max_speed_rpm})")
        return self

    @property
    def peak_torque_nm(self) -> float:
        return float(max(self.full_load_torque_nm))


class DrivelineParams(_Frozen):
    gear_ratios: tuple[float, ...]
    gear_efficiencies: tuple[float, ...]
    final_drive_ratio: float = Field(gt=0)
    final_drive_efficiency: float = Field(gt=0, le=1)
    # spin (churning) loss at gearbox input: c0 + c1 * omega_eng
    spin_loss_torque_nm: float = Field(ge=0)
    spin_loss_torque_per_radps: float = Field(ge=0)
    # thesis fig. 3.3 / eq. 3.39: J_t engine..gearbox, J_d gearbox..differential, J_w wheels
    inertia_transmission_kgm2: float = Field(gt=0)   # J_t
    inertia_driveshaft_kgm2: float = Field(gt=0)     # J_d
    inertia_wheels_kgm2: float = Field(gt=0)         # J_w
    torsional_stiffness_nm_per_rad: float = Field(gt=0)  # at the wheels
    torsional_damping_nms_per_rad: float = Field(ge=0)
    shift_time_s: float = Field(gt=0)
    # after a shift, no shift the other way for this long (unless the engine falls below idle)
    shift_reversal_dwell_s: float = Field(ge=0)
    upshift_speed_rpm: tuple[float, float]    # at pedal 0 %, at pedal 100 %
    downshift_speed_rpm: tuple[float, float]  # at pedal 0 %, at pedal 100 %
    launch_speed_rpm: float = Field(gt=0)

    @model_validator(mode="after")
    def _gears(self) -> "DrivelineParams":
        if len(self.gear_ratios) < 1:
            raise ValueError("gear_ratios must list at least one gear")
        if len(self.gear_efficiencies) != len(self.gear_ratios):
            raise ValueError(f"gear_efficiencies has {len(self.gear_efficiencies)} entries, "
                             f"gear_ratios has {len(self.gear_ratios)}: one per gear expected")
        if any(r <= 0 for r in self.gear_ratios):
            raise ValueError(f"gear_ratios must be > 0, got {list(self.gear_ratios)}")
        if any(np.diff(self.gear_ratios) >= 0):
            raise ValueError(f"gear_ratios must decrease from gear 1 upwards, got {list(self.gear_ratios)}")
        if any(not 0 < e <= 1 for e in self.gear_efficiencies):
            raise ValueError(f"gear_efficiencies must lie in (0, 1], got {list(self.gear_efficiencies)}")
        return self

    @property
    def n_gears(self) -> int:
        return len(self.gear_ratios)


class TyreParams(_Frozen):
    wheel_radius_m: float = Field(gt=0)
    # mu(v) = rolling_coef + rolling_coef_slope_per_mps * (v - rolling_ref_speed_mps)
    rolling_coef: float = Field(gt=0, lt=0.05)
    rolling_coef_slope_per_mps: float = Field(ge=0)
    rolling_ref_speed_mps: float = Field(ge=0)
    # longitudinal slip stiffness: F_x / F_z per unit slip
    slip_stiffness: float = Field(gt=0)
    driven_axle_load_share: float = Field(gt=0, le=1)


class BodyParams(_Frozen):
    mass_unladen_kg: float = Field(gt=0)
    mass_max_kg: float = Field(gt=0)
    drag_coef: float = Field(gt=0, lt=2)
    frontal_area_m2: float = Field(gt=0, lt=20)
    air_density_kgpm3: float = Field(gt=0, lt=2)
    top_speed_kph: float = Field(gt=0)
    # body pitch per unit longitudinal acceleration (suspension squat/dive)
    pitch_rad_per_mps2: float = Field(ge=0)

    @model_validator(mode="after")
    def _masses(self) -> "BodyParams":
        if self.mass_max_kg < self.mass_unladen_kg:
            raise ValueError(f"mass_max_kg ({self.mass_max_kg}) must be >= mass_unladen_kg "
                             f"({self.mass_unladen_kg})")
        return self


class BrakeParams(_Frozen):
    # service brake: deceleration at 100 % pedal for the vehicle at mass_max_kg
    max_decel_mps2: float = Field(gt=0)
    retarder_max_force_n: float = Field(ge=0)
    retarder_full_speed_mps: float = Field(gt=0)


class SensorChannel(_Frozen):
    noise_std: float = Field(ge=0)
    bias_std: float = Field(ge=0)
    quantum: float = Field(ge=0)
    delay_s: float = Field(ge=0)


class SensorParams(_Frozen):
    speed_mps: SensorChannel
    accel_mps2: SensorChannel
    engine_torque_nm: SensorChannel
    engine_speed_rpm: SensorChannel
    pedal_pct: SensorChannel
    grade_rad: SensorChannel
    elevation_m: SensorChannel
    # ECU torque estimate: relative gain error drawn per run, N(0, std)
    torque_gain_error_std: float = Field(ge=0, lt=0.5)


class VehicleParams(_Frozen):
    name: str
    kind: str
    body: BodyParams
    engine: EngineParams
    driveline: DrivelineParams
    tyres: TyreParams
    brakes: BrakeParams
    sensors: SensorParams

    @classmethod
    def from_dict(cls, raw: dict[str, Any]) -> "VehicleParams":
        """Build from a vehicle YAML mapping; every parameter needs a source."""
        raw = dict(raw)
        sources = raw.pop("sources", None)
        where = f"vehicle '{raw.get('name', '?')}'"
        if not isinstance(sources, dict):
            raise ConfigError(f"{where}: a 'sources' mapping (one citation per parameter) is required")
        try:
            params = cls.model_validate(raw)
        except ValidationError as exc:
            raise ConfigError(format_validation_error(exc, f"{where}: ")) from None
        missing = sorted(set(params.parameter_keys()) - set(_flatten_keys(sources)))
        extra = sorted(set(_flatten_keys(sources)) - set(params.parameter_keys()))
        if missing:
            raise ConfigError(f"{where}: parameters without a source: {missing}")
        if extra:
            raise ConfigError(f"{where}: sources for unknown parameters: {extra}")
        return params

    def parameter_keys(self) -> list[str]:
        """Dotted names of every numeric parameter (what needs a source)."""
        dumped = self.model_dump()
        dumped.pop("name"), dumped.pop("kind")
        return _flatten_keys(dumped, leaf_dicts=("speed_mps", "accel_mps2", "engine_torque_nm",
                                                 "engine_speed_rpm", "pedal_pct", "grade_rad",
                                                 "elevation_m"))

    # -- derived quantities used by the simulator and the estimators ---------
    def total_ratio(self, gear: np.ndarray | int) -> np.ndarray:
        """N_g * N_fd for a gear number (1-based)."""
        ratios = np.asarray(self.driveline.gear_ratios)
        return ratios[np.asarray(gear) - 1] * self.driveline.final_drive_ratio

    def equivalent_inertia_kgm2(self, gear: np.ndarray | int) -> np.ndarray:
        """J_eq at the crankshaft, thesis eq. 3.42."""
        # J_eq = J_t + J_d / N_g^2 + J_w / (N_g^2 N_fd^2)
        d = self.driveline
        n_g = np.asarray(d.gear_ratios)[np.asarray(gear) - 1]
        return (d.inertia_transmission_kgm2 + d.inertia_driveshaft_kgm2 / n_g**2
                + d.inertia_wheels_kgm2 / (n_g**2 * d.final_drive_ratio**2))

    def check_gear(self, gear: int, key: str) -> None:
        if not 1 <= gear <= self.driveline.n_gears:
            raise ConfigError(f"{key} = {gear} is not a gear of vehicle '{self.name}': "
                              f"expected 1..{self.driveline.n_gears}")

    def check_mass(self, mass_kg: float, key: str) -> None:
        # a plausibility check, not a legal one: down to 10 % below the unladen mass, up to 20 % overload
        lo, hi = self.body.mass_unladen_kg * 0.9, self.body.mass_max_kg * 1.2
        if not np.isfinite(mass_kg) or not lo <= mass_kg <= hi:
            raise ConfigError(f"{key} = {mass_kg} kg is outside the plausible range of vehicle "
                              f"'{self.name}': expected {lo:.0f}..{hi:.0f} kg")


def _flatten_keys(tree: dict[str, Any], prefix: str = "", leaf_dicts: tuple[str, ...] = ()) -> list[str]:
    keys: list[str] = []
    for k, v in tree.items():
        name = f"{prefix}{k}"
        if isinstance(v, dict) and k not in leaf_dicts:
            keys.extend(_flatten_keys(v, name + ".", leaf_dicts))
        else:
            keys.append(name)
    return keys
