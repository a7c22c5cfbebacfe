"""Logs from the simulator for checking the virtual sensor (new masses, new cycles).

Pure: the project's scenario catalogues and simulator (``hdvmass.scenarios``,
``hdvmass.physics``) produce long tables in the DESIGN section 4 schema, one
per run, with the true mass in ``mass_kg`` and the run's draws (torque gain
error, ...) in its scenario row. Used by the tests and by
``benchmarks/bench_estimate_accuracy.py``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pandas as pd

from hdvmass.physics.effects import Effects
from hdvmass.physics.vehicle import VehicleParams
from hdvmass.scenarios import generate as gen
from hdvmass.scenarios.catalogues import CycleTestSpec, SupervisorSpec, build_catalogue

__all__ = ["ramp_logs", "random_pedal_logs", "random_ramp_logs", "with_standstill", "wltc_logs"]


def _run(cat, effects: Effects, seed: int, dt_s: float) -> list[tuple[pd.DataFrame, dict]]:
    plan = gen.plan(cat, effects, np.random.SeedSequence(seed), dt_s)
    table = pd.concat(list(gen.run(plan)), ignore_index=True)
    rows = plan.scenario_table.to_dict(orient="records")
    return [(g.reset_index(drop=True), rows[int(sid)]) for sid, g in table.groupby("scenario_id", sort=True)]


def random_pedal_logs(vehicle: VehicleParams, masses_kg: Sequence[float], duration_s: float, seed: int,
                      sample_rate_hz: float = 100.0, speed_band_kph: tuple[float, float] = (60.0, 95.0),
                      hold_s: tuple[float, float] = (2.0, 15.0), effects: Effects | None = None,
                      dt_s: float = 0.01) -> list[tuple[pd.DataFrame, dict]]:
    """Top-gear press-and-release driving (the thesis 4.3 cycle) at the given masses, one run each."""
    spec = SupervisorSpec(vehicle=vehicle.name, sample_rate_hz=sample_rate_hz, n_runs=1, duration_s=duration_s,
                          mass_kg=tuple(float(m) for m in masses_kg), gear=vehicle.driveline.n_gears,
                          speed_band_kph=speed_band_kph, hold_s=hold_s, chunk_scenarios=len(masses_kg))
    cat = build_catalogue("sensor_check", spec, vehicle, np.random.default_rng(seed), dt_s)
    return _run(cat, effects or Effects(), seed + 1, dt_s)


def wltc_logs(vehicle: VehicleParams, mass_min_kg: float, load_step_kg: float, n_loads: int, seed: int,
              sample_rate_hz: float = 100.0, cycle_start_s: float = 1474.0, effects: Effects | None = None,
              dt_s: float = 0.01) -> list[tuple[pd.DataFrame, dict]]:
    """WLTC class 2 cut at the vehicle's top speed (thesis 5.2) from ``cycle_start_s``, at
    mass_min_kg + i load_step_kg, i = 0..n_loads-1."""
    spec = CycleTestSpec(vehicle=vehicle.name, sample_rate_hz=sample_rate_hz, mass_min_kg=mass_min_kg,
                         load_max_kg=load_step_kg * (n_loads - 1), load_step_kg=load_step_kg,
                         whole_cycle_mass_kg=mass_min_kg, cycle_start_s=cycle_start_s,
                         window_start_s=cycle_start_s, window_length_s=1.0, segment_s=1.0,
                         chunk_scenarios=n_loads + 1)
    cat = build_catalogue("sensor_check_wltc", spec, vehicle, np.random.default_rng(seed), dt_s)
    return _run(cat, effects or Effects(), seed + 1, dt_s)[:n_loads]


def ramp_logs(vehicle: VehicleParams, masses_kg: Sequence[float], initial_speeds_kph: Sequence[float],
              initial_pedals_pct: Sequence[float], final_pedals_pct: Sequence[float], ramp_times_s: Sequence[float],
              duration_s: float, seed: int, sample_rate_hz: float = 100.0, effects: Effects | None = None,
              dt_s: float = 0.01) -> list[tuple[pd.DataFrame, dict]]:
    """Top-gear pedal steps and ramps (the thesis 5.2 manoeuvre), one run per combination of the values."""
    from hdvmass.scenarios.catalogues import EstimatorSpec

    masses = sorted(float(m) for m in masses_kg)
    if len(masses) > 1 and not np.allclose(np.diff(masses), masses[1] - masses[0]):
        raise ValueError(f"masses_kg = {masses}: the catalogue takes equally spaced masses")
    spec = EstimatorSpec(vehicle=vehicle.name, sample_rate_hz=sample_rate_hz, mass_min_kg=masses[0],
                         ranges_t=((masses[-1] - masses[0]) / 1000.0 or 1e-3,), n_masses=len(masses),
                         initial_speeds_kph=tuple(initial_speeds_kph), initial_pedals_pct=tuple(initial_pedals_pct),
                         final_pedals_pct=tuple(final_pedals_pct), ramp_times_s=tuple(ramp_times_s),
                         duration_s=duration_s, n_validation=0, gear=vehicle.driveline.n_gears,
                         chunk_scenarios=1000)
    name = f"sensor_check_R{spec.ranges_t[0]:g}"
    cat = build_catalogue(name, spec, vehicle, np.random.default_rng(seed), dt_s)
    return _run(cat, effects or Effects(), seed + 1, dt_s)


def random_ramp_logs(vehicle: VehicleParams, mass_range_kg: tuple[float, float], n_logs: int, seed: int,
                     initial_speed_kph: tuple[float, float], pedal_pct: tuple[float, float],
                     ramp_time_s: tuple[float, float], duration_s: float, sample_rate_hz: float = 100.0,
                     effects: Effects | None = None, dt_s: float = 0.01) -> list[tuple[pd.DataFrame, dict]]:
    """Top-gear pedal ramps (the thesis 5.2 manoeuvre) with every value drawn, not on a grid.

    Masses, initial speeds, start and end pedals uniform over their ranges,
    ramp times log-uniform (the training grid spaces them so): the training
    catalogue's manoeuvres between its grid points, one run each.
    """
    import dataclasses

    from hdvmass.scenarios.catalogues import KPH, EstimatorSpec

    ranges = {"mass_range_kg": mass_range_kg, "initial_speed_kph": initial_speed_kph, "pedal_pct": pedal_pct,
              "ramp_time_s": ramp_time_s}
    bad = {k: v for k, v in ranges.items() if len(v) != 2 or not 0 <= v[0] <= v[1]}
    if bad or n_logs < 1 or (ramp_time_s[0] <= 0) or duration_s <= 0:
        raise ValueError(f"random_ramp_logs: {bad or ranges}, n_logs = {n_logs}, duration_s = {duration_s}: "
                         "expected (low, high) ranges with 0 <= low <= high (ramp times > 0), n_logs >= 1")
    rng = np.random.default_rng(seed)
    lo, hi = (float(m) for m in mass_range_kg)
    spec = EstimatorSpec(vehicle=vehicle.name, sample_rate_hz=sample_rate_hz, mass_min_kg=lo,
                         ranges_t=(max((hi - lo) / 1000.0, 1e-3),), n_masses=1,
                         initial_speeds_kph=(float(np.mean(initial_speed_kph)),),
                         initial_pedals_pct=(float(pedal_pct[0]),), final_pedals_pct=(float(pedal_pct[1]),),
                         ramp_times_s=(float(ramp_time_s[0]),), duration_s=duration_s, n_validation=0,
                         gear=vehicle.driveline.n_gears, chunk_scenarios=1000)
    # the catalogue checks gear and masses; its one grid row is replaced by the draws
    cat = build_catalogue(f"sensor_calibration_R{spec.ranges_t[0]:g}", spec, vehicle, rng, dt_s)
    log_t = np.log(np.asarray(ramp_time_s, dtype=float))
    sc = pd.DataFrame({
        "mass_kg": rng.uniform(lo, hi, n_logs),
        "initial_speed_mps": rng.uniform(*initial_speed_kph, n_logs) * KPH,
        "initial_gear": np.full(n_logs, spec.gear),
        "pedal_start_pct": rng.uniform(*pedal_pct, n_logs),
        "pedal_end_pct": rng.uniform(*pedal_pct, n_logs),
        "ramp_time_s": np.exp(rng.uniform(log_t[0], log_t[1], n_logs)),
        "wind_mps": np.zeros(n_logs), "grade_rad": np.zeros(n_logs), "split": "all",
        "range_t": spec.ranges_t[0],
    })
    for i, m in enumerate(sc["mass_kg"]):
        vehicle.check_mass(float(m), f"random_ramp_logs: log {i} mass_kg")
    cat = dataclasses.replace(cat, scenarios=sc, duration_s=np.full(n_logs, float(duration_s)))
    return _run(cat, effects or Effects(), seed + 1, dt_s)


def with_standstill(df: pd.DataFrame, start_s: float, end_s: float, margin_s: float = 1.0) -> pd.DataFrame:
    """``df`` with the vehicle standing from ``start_s`` to ``end_s``: the gear in neutral ``margin_s`` either
    side, the speed ramped linearly to 0 over the half of the margin next to the stop and back to the log's
    after it. An edited log, not a simulated stop: the ramps lie half a margin inside the neutral stretch, so
    no derivative window of a sample in gear spans them (with the default margin, while the window is under
    1 s), and they have no one-sample jump, which would read as a signal dropout."""
    out = df.copy()
    t = out["t_s"].to_numpy()
    out.loc[(t >= start_s - margin_s) & (t < end_s + margin_s), "gear"] = 0
    v = out["speed_mps"].to_numpy(dtype=float).copy()
    ramp_s = 0.5 * margin_s
    before = np.interp(start_s - ramp_s, t, v)
    after = np.interp(end_s + ramp_s, t, v)
    down = (t >= start_s - ramp_s) & (t < start_s)
    up = (t >= end_s) & (t < end_s + ramp_s)
    v[down] = before * (start_s - t[down]) / ramp_s
    v[(t >= start_s) & (t < end_s)] = 0.0
    v[up] = after * (t[up] - end_s) / ramp_s
    out["speed_mps"] = v
    return out
