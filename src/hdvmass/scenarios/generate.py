"""Run a catalogue through the simulator and the sensors, chunk by chunk.

Pure: yields long-format tables (one row per sample, DESIGN §4 columns);
writing them is ``hdvmass.io.parquet``'s job.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Iterator

import numpy as np
import pandas as pd

from hdvmass.physics.effects import Effects
from hdvmass.physics.sensors import SensorDraws, draw_sensor_errors, measure
from hdvmass.physics.simulate import simulate
from hdvmass.scenarios.catalogues import Catalogue

SIGNAL_COLUMNS = ("speed_mps", "accel_mps2", "engine_torque_nm", "engine_speed_rpm", "pedal_pct", "brake_pct",
                  "gear", "clutch_engaged", "grade_rad", "elevation_m", "wind_mps")
# truth stored with the data: what estimators and reports compare against; the simulator
# computes more (shaft twist, positions, ...), available from ``simulate`` directly
TRUE_COLUMNS = ("true_speed_mps", "true_accel_mps2", "true_engine_torque_nm", "true_engine_speed_radps",
                "true_engine_accel_radps2", "true_traction_force_n", "true_aero_force_n", "true_rolling_force_n",
                "true_grade_force_n", "true_brake_force_n", "true_grade_rad", "true_slip")
INT_COLUMNS = {"gear": np.int8}
BOOL_COLUMNS = ("clutch_engaged",)


@dataclass(frozen=True)
class Plan:
    """A catalogue with its sensor draws fixed and one seed per chunk."""

    catalogue: Catalogue
    effects: Effects
    draws: SensorDraws
    chunk_rows: list[np.ndarray]
    chunk_seeds: list[np.random.SeedSequence]
    dt_s: float

    @property
    def scenario_table(self) -> pd.DataFrame:
        sc = self.catalogue.scenarios.copy()
        sc.insert(0, "scenario_id", np.arange(len(sc)))
        sc["torque_gain_error"] = self.draws.torque_gain_error
        sc["torque_offset_nm"] = self.draws.torque_offset_nm
        sc["accel_bias_mps2"] = self.draws.accel_bias_mps2
        sc["duration_s"] = self.catalogue.duration_s
        return sc

    @property
    def n_steps_total(self) -> int:
        return int(sum(round(self.catalogue.duration_s[r].max() / self.dt_s) for r in self.chunk_rows))


def plan(catalogue: Catalogue, effects: Effects, seed: np.random.SeedSequence, dt_s: float) -> Plan:
    n = len(catalogue.scenarios)
    draw_seed, chunk_seed = seed.spawn(2)
    draws = draw_sensor_errors(catalogue.vehicle, effects, n, np.random.default_rng(draw_seed))
    size = catalogue.spec.chunk_scenarios
    rows = [np.arange(i, min(i + size, n)) for i in range(0, n, size)]
    return Plan(catalogue, effects, draws, rows, chunk_seed.spawn(len(rows)), dt_s)


def engine_torque_scale(effects: Effects, draws: SensorDraws) -> np.ndarray | None:
    """The delivered torque relative to the nominal maps, per run; None where the engines are nominal.

    With ``engine_torque_spread`` the run's gain error g is the engine's: it delivers T_nom / (1 + g),
    and the ECU's (1 + g) T (``measure``) is then the nominal-map torque, which is what it reports.
    """
    if not effects.engine_torque_spread:
        return None
    return 1.0 / (1.0 + draws.torque_gain_error)


def run(plan_: Plan, progress: Callable[[int], None] | None = None) -> Iterator[pd.DataFrame]:
    """Simulate chunk after chunk; each yields a long table sampled at the dataset's rate."""
    cat, dt_s = plan_.catalogue, plan_.dt_s
    decimate = int(round(1.0 / (cat.spec.sample_rate_hz * dt_s)))
    if abs(decimate * cat.spec.sample_rate_hz * dt_s - 1.0) > 1e-9:
        raise ValueError(f"sample_rate_hz = {cat.spec.sample_rate_hz}: must divide the simulation rate "
                         f"{1.0 / dt_s:g} Hz")
    for rows, seed in zip(plan_.chunk_rows, plan_.chunk_seeds):
        rng = np.random.default_rng(seed)
        batch, driver, n_steps = cat.batch(rows, dt_s, rng)
        draws = SensorDraws(plan_.draws.torque_gain_error[rows], plan_.draws.torque_offset_nm[rows],
                            plan_.draws.accel_bias_mps2[rows])
        truth = simulate(cat.vehicle, plan_.effects, batch, driver, dt_s, progress,
                         engine_torque_scale=engine_torque_scale(plan_.effects, draws))
        signals = measure(cat.vehicle, plan_.effects, truth, draws, rng, dt_s)
        yield _long_table(rows, signals, truth, batch.mass_kg, cat.duration_s[rows], dt_s, decimate)


def _long_table(rows, signals, truth, mass_kg, duration_s, dt_s, decimate) -> pd.DataFrame:
    n, n_steps = signals["speed_mps"].shape
    idx = np.arange(0, n_steps, decimate)
    t = idx * dt_s
    # each scenario keeps only its own duration (bus runs differ in length)
    keep = t[None, :] < duration_s[:, None] - 1e-9
    cols: dict[str, np.ndarray] = {
        "scenario_id": np.broadcast_to(rows[:, None], keep.shape)[keep].astype(np.int32),
        "t_s": np.broadcast_to(t[None, :], keep.shape)[keep],
    }
    for name in SIGNAL_COLUMNS:
        values = signals[name][:, idx][keep]
        if name in INT_COLUMNS:
            values = values.astype(INT_COLUMNS[name])
        elif name in BOOL_COLUMNS:
            values = values.astype(bool)
        else:
            values = values.astype(np.float32)
        cols[name] = values
    cols["mass_kg"] = np.broadcast_to(mass_kg[:, None], keep.shape)[keep].astype(np.float32)
    for name in TRUE_COLUMNS:
        cols[name] = truth[name][:, idx][keep].astype(np.float32)
    return pd.DataFrame(cols)
