"""A log as the virtual sensor takes it: checked, short gaps masked, one run as 1-D arrays.

Pure: takes a DataFrame (read by :mod:`hdvmass.io.estimate`) and the vehicle.
Every refusal is a :class:`~hdvmass.errors.DataError` naming the column, the
row (0-based position in the table as read) and what was expected:

* empty table, a header of several levels or with a used column twice,
  missing required column (naming the columns found), non-numeric values
  or dates, several runs (``scenario_id``) in one log;
* time stamps: NaN, going back, repeated (``hdvmass.dataprep.validate``),
  steps under half a period, a pause that skipped more than ``max_gap_s``
  of samples, or a rate outside 1..1000 Hz;
* NaN/inf runs longer than ``max_gap_s`` (default 0.2 s) in a used column;
* implausible values for the unit in the name, judged against the vehicle:
  speed above 1.5 x its top speed (km/h logged as m/s), engine speed that
  does not match wheel speed through the gear ratios (rad/s logged as rpm,
  or another vehicle), torque above 1.5 x its peak, a gear it does not
  have, |acceleration| > 15 m/s^2, |grade| > 0.35 rad (% or degrees logged
  as rad), pedals outside 0..100 % (or an accelerator that never passes 1 %
  while the engine pulls: a fraction 0..1), a clutch flag other than 0/1, an
  elevation outside -500..6000 m;
* channels that contradict each other: an engine torque far below what the
  vehicle's full-load curve gives with the accelerator more than half down
  (a dead channel, or kN m / percent logged as N m), and an accelerometer
  that disagrees with the slope of the speed by more than 2x (3x when the
  grade is not logged or the log drives under 60 s; judged where the two
  correlate by 0.8 or more): time stamps in another unit, or the
  accelerometer in g; an elevation that climbs by other than the integral of sin(grade)
  over the distance driven (0.5..2 x): elevation in feet, or the grade's
  sign turned; an elevation steeper than a road, grade logged or not (over
  25 % over 200 m driven, a least-squares fit): feet on a road of 7.6 % or
  more;
* a speed, engine speed, torque or accelerometer that holds one value over
  the whole log (stuck or dead; a speed of 0 throughout: a parked vehicle);
* a dropout to 0 longer than ``max_gap_s`` (:data:`DROPOUT_LIMITS`);
* true/false in a number column other than the clutch flag.

Masking (documented, not silent): NaN runs up to ``max_gap_s``, dropouts
to 0 as short, and the samples a pause in the time stamps skipped (a step of
1.5 periods or more, up to ``max_gap_s``; put back as rows, one period
apart, so the returned log has them) are filled
(linear in time for continuous signals, the previous value for gear and
clutch) and flagged in ``masked``; the estimators never use a masked sample
nor any sample whose derivative window touches one, and the count is
reported in the summary.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

from hdvmass.dataprep.validate import validate_log
from hdvmass.errors import DataError
from hdvmass.physics.vehicle import G_MPS2, VehicleParams

__all__ = ["CheckedLog", "OPTIONAL", "accel_gain", "check_log", "dropout_jump", "elevation_gain", "sample_bounds",
           "sample_rate_hz"]

# columns an estimator uses when present (DESIGN section 4)
OPTIONAL = ("clutch_engaged", "brake_pct", "grade_rad", "accel_mps2", "wind_mps", "pedal_pct", "elevation_m")
DISCRETE = ("gear", "clutch_engaged")
FLAGS = ("clutch_engaged",)  # the only columns where true/false is a value
RATE_MIN_HZ, RATE_MAX_HZ = 1.0, 1000.0
# a time step of under this many sample periods is not the next sample (an irregular clock) ...
MIN_STEP_PERIODS = 0.5
# ... and one of more than this many is a pause in the logging, the samples it skipped a gap
MAX_STEP_PERIODS = 1.5


@dataclass(frozen=True)
class CheckedLog:
    signals: dict[str, np.ndarray]  # column -> (T,) float64 (gear: int64), gaps filled
    t_s: np.ndarray                 # (T,)
    rate_hz: float
    masked: np.ndarray              # (T,) bool: filled samples the estimators must not use
    name: str
    pause_samples: int = 0          # of them, rows put back where the time stamps paused (not in the table)

    @property
    def n_samples(self) -> int:
        return int(self.t_s.size)

    def wide(self) -> dict[str, np.ndarray]:
        """The signals as (1, T) arrays, the layout of the estimation library."""
        return {c: v[None, :] for c, v in self.signals.items()}


def _numeric(df: pd.DataFrame, col: str, name: str) -> np.ndarray:
    s = df[col]
    if s.dtype.kind in "mM" or isinstance(s.dtype, pd.DatetimeTZDtype):
        raise DataError(f"{name}: column '{col}' holds {'durations' if s.dtype.kind == 'm' else 'dates and times'} "
                        f"({s.dtype}): expected plain numbers ({'seconds from the start' if col == 't_s' else 'SI units'})")
    if s.dtype == bool:
        if col not in FLAGS:
            raise DataError(f"{name}: column '{col}' holds true/false values: expected numbers "
                            f"(true/false is a value of {list(FLAGS)} only)")
        return s.to_numpy(dtype=float)
    if s.dtype.kind in "iuf":
        return s.to_numpy(dtype=float)
    conv = pd.to_numeric(s, errors="coerce")
    bad = conv.isna().to_numpy() & s.notna().to_numpy()
    if s.dtype == object:
        # "true"/"false" from a CSV's clutch column
        low = s.astype(str).str.strip().str.lower()
        boolish = low.isin(["true", "false"]).to_numpy()
        if col in FLAGS:
            conv = conv.where(~boolish, (low == "true").astype(float))
            bad &= ~boolish
    if bad.any():
        row = int(np.argmax(bad))
        raise DataError(f"{name}: column '{col}' holds {s.iloc[row]!r} at row {row}: expected a number")
    return conv.to_numpy(dtype=float)


def _fill_gaps(x: np.ndarray, col: str, t: np.ndarray, max_gap: int, name: str,
               discrete: bool) -> tuple[np.ndarray, np.ndarray]:
    bad = ~np.isfinite(x)
    if not bad.any():
        return x, bad
    if bad.all():
        raise DataError(f"{name}: column '{col}' has no finite value ({x.size} rows)")
    # runs of bad samples
    edges = np.diff(np.r_[0, bad.astype(np.int8), 0])
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    lengths = ends - starts
    worst = int(np.argmax(lengths))
    if lengths[worst] > max_gap:
        raise DataError(f"{name}: column '{col}' is {x[starts[worst]]} for {lengths[worst]} rows from row "
                        f"{starts[worst]} (t = {t[starts[worst]]:g} s): gaps up to {max_gap} rows are masked, "
                        "longer ones refused")
    good = ~bad
    if discrete:
        # the value in force: the previous good sample (the next one at the start)
        idx = np.where(good, np.arange(x.size), 0)
        np.maximum.accumulate(idx, out=idx)
        first = int(np.argmax(good))
        idx[: first] = first
        filled = x[idx]
    else:
        filled = np.interp(t, t[good], x[good])
    return filled, bad


def sample_rate_hz(t_s: np.ndarray) -> float:
    """The log's sample rate from its time stamps (T,), a round number when the clock is one.

    From the span of the regular steps, not one step: a float epoch clock (t ~ 1.7e9 s) rounds each stamp
    to 2.4e-7 s, so one 0.1 s step reads 10.00001 Hz, where the span over many steps reads 10 Hz to 1e-7."""
    dt = np.diff(t_s)
    step = float(np.median(dt))
    regular = np.abs(dt - step) < 0.25 * step
    rate = float(regular.sum() / dt[regular].sum()) if step > 0 and regular.any() else 1.0 / step
    for digits in range(4):
        nice = round(rate, digits)
        if nice > 0 and abs(nice - rate) <= 2e-6 * rate:
            return float(nice)
    return float(np.round(rate, 6))


# A channel that falls to exactly 0 and comes back, each way by more than the vehicle can change in one
# sample, lost its value on the bus (a dropout): (rate limit per second, least jump per sample). A truck
# brakes at under 1 g, so 20 m/s^2 is twice the hardest stop. The least jump rules at 10 Hz and above: in
# one 100 Hz sample the simulator's logs (sensor noise and shifts included; truck_test, supervisor_multi,
# estimator_R4, bus_test) step at most 0.43 m/s and 243 rpm, the bus's 20 Hz ones 119 rpm.
DROPOUT_LIMITS = {"speed_mps": (20.0, 2.0), "engine_speed_rpm": (5000.0, 400.0)}


def _dropouts_as_gaps(x: np.ndarray, col: str, t: np.ndarray, rate: float, max_gap: int, name: str) -> np.ndarray:
    """``x`` with its dropouts to 0 as NaN, to be masked as gaps; one longer than ``max_gap`` rows is refused."""
    if col not in DROPOUT_LIMITS:
        return x
    zero = x == 0.0
    if not zero.any():
        return x
    jump = dropout_jump(col, rate)
    edges = np.diff(np.r_[0, zero.astype(np.int8), 0])
    out = x
    # as the streaming estimators judge it, sample by sample: a 0 reached by a fall of more than the jump
    # (whether the value comes back or not), and the 0s after it
    for start, end in zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)):
        if start == 0 or not abs(x[start - 1]) > jump:
            continue
        if end - start > max_gap:
            back = f"and back to {x[end]:.6g}" if end < x.size else "to the end of the log"
            raise DataError(f"{name}: column '{col}' drops from {x[start - 1]:.6g} to 0 for {end - start} rows from "
                            f"row {start} (t = {t[start]:g} s) {back}: a dropout; dropouts up "
                            f"to {max_gap} rows are masked, longer ones refused")
        out = out.copy() if out is x else out
        out[start:end] = np.nan
    return out


def sample_bounds(vehicle: VehicleParams) -> dict[str, tuple[float, float]]:
    """The range each DESIGN section 4 channel of ``vehicle`` can take, in its unit: what :func:`check_log`
    refuses a log for outside it, and what a streaming estimator takes as a gap (one sample cannot say whether
    the unit or the value is wrong)."""
    top_mps, peak = vehicle.body.top_speed_kph / 3.6, vehicle.engine.peak_torque_nm
    return {"speed_mps": (-1.0, 1.5 * top_mps), "engine_torque_nm": (-1.5 * peak, 1.5 * peak),
            "engine_speed_rpm": (-1.0, 1.5 * vehicle.engine.max_speed_rpm),
            "gear": (0.0, float(vehicle.driveline.n_gears)), "clutch_engaged": (0.0, 1.0),
            "brake_pct": (-1.0, 101.0), "pedal_pct": (-1.0, 101.0), "grade_rad": (-0.35, 0.35),
            # the highest road passes lie below 6 km, the lowest land 0.5 km below sea level
            "accel_mps2": (-15.0, 15.0), "wind_mps": (-40.0, 40.0), "elevation_m": (-500.0, 6000.0)}


def dropout_jump(col: str, rate_hz: float) -> float:
    """The least fall to exactly 0 in one sample at ``rate_hz`` that makes ``col`` a dropout (inf: never)."""
    if col not in DROPOUT_LIMITS:
        return math.inf
    per_s, least = DROPOUT_LIMITS[col]
    return max(per_s / rate_hz, least)


STUCK_MIN_S = 10.0  # over this long a live channel of these never holds one value to the last bit
STUCK_CHANNELS = ("speed_mps", "engine_speed_rpm", "engine_torque_nm", "accel_mps2")


def _not_stuck(sig: dict[str, np.ndarray], rate: float, name: str) -> None:
    """Refuses a channel that holds one value over the whole log: dead or stuck, it carries no excitation."""
    for col in STUCK_CHANNELS:
        x = sig.get(col)
        if x is None or x.size < STUCK_MIN_S * rate or np.ptp(x) > 0:
            continue
        if col == "speed_mps" and x[0] == 0.0:
            raise DataError(f"{name}: column 'speed_mps' is 0 in all {x.size} rows: the vehicle never moves, "
                            "so there is no mass to estimate; expected a log of driving")
        raise DataError(f"{name}: column '{col}' is {float(x[0]):.10g} in all {x.size} rows: a stuck or dead "
                        "channel; expected a live signal")


def _plausible(sig: dict[str, np.ndarray], vehicle: VehicleParams, name: str) -> None:
    def refuse(col: str, mask: np.ndarray, expected: str) -> None:
        if mask.any():
            row = int(np.argmax(mask))
            raise DataError(f"{name}: column '{col}' = {float(sig[col][row]):.10g} at row {row} ({int(mask.sum())} rows "
                            f"like it): {expected}")

    # the ranges the streaming estimators take a single sample as a gap outside of
    bounds = sample_bounds(vehicle)

    def below(col: str) -> np.ndarray:
        return sig[col] < bounds[col][0]

    def above(col: str) -> np.ndarray:
        return sig[col] > bounds[col][1]

    v = sig["speed_mps"] if "speed_mps" in sig else None
    if v is not None:
        refuse("speed_mps", below("speed_mps"), "expected >= 0 m/s (forward driving)")
        refuse("speed_mps", above("speed_mps"),
               f"above 1.5 x the top speed of vehicle '{vehicle.name}' ({bounds['speed_mps'][1]:.1f} m/s): "
               "is the speed in km/h? expected m/s")
    if "gear" in sig:
        g = sig["gear"]
        n = vehicle.driveline.n_gears
        refuse("gear", (g != np.round(g)) | below("gear") | above("gear"),
               f"expected a whole gear 0..{n} of vehicle '{vehicle.name}' (0 = neutral): wrong vehicle?")
    if "engine_torque_nm" in sig:
        refuse("engine_torque_nm", below("engine_torque_nm") | above("engine_torque_nm"),
               f"beyond +-1.5 x the peak torque of vehicle '{vehicle.name}' ({bounds['engine_torque_nm'][1]:.0f} N m): "
               "wrong unit (percent, kN m) or wrong vehicle?")
    if "engine_speed_rpm" in sig:
        rpm = sig["engine_speed_rpm"]
        refuse("engine_speed_rpm", below("engine_speed_rpm") | above("engine_speed_rpm"),
               f"expected 0..{bounds['engine_speed_rpm'][1]:.0f} rpm for vehicle '{vehicle.name}'")
        if v is not None and "gear" in sig:
            g = sig["gear"].astype(int)
            n = vehicle.driveline.n_gears
            moving = (g >= 1) & (g <= n) & (v > 5.0)
            if "clutch_engaged" in sig:
                moving &= sig["clutch_engaged"] > 0.5
            if moving.sum() >= 10:
                # engine speed through the gearbox: w_e = v N_g N_fd / r_wheel
                wheel_rpm = v[moving] * vehicle.total_ratio(g[moving]) / vehicle.tyres.wheel_radius_m * 60 / (2 * np.pi)
                ratio = float(np.median(rpm[moving] / wheel_rpm))
                if not 0.8 <= ratio <= 1.25:
                    hint = (" (engine speed in rad/s?)" if 0.08 <= ratio <= 0.13 else
                            " (speed in km/h?)" if 0.2 <= ratio <= 0.35 else "")
                    raise DataError(
                        f"{name}: column 'engine_speed_rpm' is {ratio:.3g} x the speed implied by 'speed_mps' "
                        f"and 'gear' through the ratios of vehicle '{vehicle.name}' (median over "
                        f"{int(moving.sum())} rows in gear above 5 m/s): expected about 1{hint}; wrong vehicle?")
    if "accel_mps2" in sig:
        refuse("accel_mps2", below("accel_mps2") | above("accel_mps2"),
               f"expected |a| <= {bounds['accel_mps2'][1]:g} m/s^2")
    if "grade_rad" in sig:
        refuse("grade_rad", below("grade_rad") | above("grade_rad"),
               f"expected |grade| <= {bounds['grade_rad'][1]:g} rad: is it in % or degrees? expected radians")
    for col in ("pedal_pct", "brake_pct"):
        if col in sig:
            refuse(col, below(col) | above(col), "expected 0..100 %")
    if "pedal_pct" in sig and "engine_torque_nm" in sig and sig["pedal_pct"].size >= 200:
        # a pedal that never passes 1 % while the engine pulls hard is a fraction 0..1 (under cruise control
        # the pedal reads exactly 0, which this leaves alone)
        pedal, tq_max = sig["pedal_pct"], float(np.max(sig["engine_torque_nm"]))
        peak = vehicle.engine.peak_torque_nm
        if 0.0 < pedal.max() <= 1.0 and np.any((pedal > 0.0) & (pedal < 1.0)) and tq_max > 0.3 * peak:
            raise DataError(f"{name}: column 'pedal_pct' is at most {float(pedal.max()):.4g} while "
                            f"'engine_torque_nm' reaches {tq_max:.0f} N m ({100 * tq_max / peak:.0f} % of the peak "
                            f"torque of vehicle '{vehicle.name}'): a fraction 0..1? expected 0..100 %")
    if "clutch_engaged" in sig:
        c = sig["clutch_engaged"]
        refuse("clutch_engaged", (c != 0.0) & (c != 1.0), "expected 0/1 or false/true")
    if "wind_mps" in sig:
        refuse("wind_mps", below("wind_mps") | above("wind_mps"),
               f"expected |wind| <= {bounds['wind_mps'][1]:g} m/s: is it in km/h?")
    if "elevation_m" in sig:
        lo, hi = bounds["elevation_m"]
        refuse("elevation_m", below("elevation_m") | above("elevation_m"),
               f"expected {lo:g}..{hi:g} m above sea level: is it in feet or mm?")
    _torque_matches_pedal(sig, vehicle, name)


# Below this share of what the full-load curve gives at the logged pedal, the torque channel is not N m
TORQUE_SHARE_MIN = 0.25
# accelerometer / slope of the speed: outside this band the time stamps (or the accelerometer) are not SI
ACCEL_RATIO_BAND = (0.5, 2.0)
ACCEL_RATIO_BAND_NO_GRADE = (1.0 / 3.0, 3.0)
ACCEL_SHORT_S = 60.0  # under this much moving time the wide band (_accel_matches_speed)
ACCEL_SPREAD_MIN_MPS2 = 0.1  # below this std of the (smoothed) accelerometer the comparison is noise
ACCEL_CORRELATION_MIN = 0.8  # below this correlation of the two, their noise sets the ratio: no verdict


def _torque_matches_pedal(sig: dict[str, np.ndarray], vehicle: VehicleParams, name: str) -> None:
    """With the accelerator more than half down, in gear, the engine gives at least half its full-load torque."""
    need = ("engine_torque_nm", "pedal_pct", "engine_speed_rpm", "gear", "speed_mps")
    if not all(c in sig for c in need):
        return
    g = sig["gear"]
    n = vehicle.driveline.n_gears
    top_mps = vehicle.body.top_speed_kph / 3.6
    # pedal > 50 % and the road-speed limiter not cutting in
    pressed = (g >= 1) & (g <= n) & (sig["pedal_pct"] > 50.0) & (sig["speed_mps"] > 2.0) & \
        (sig["speed_mps"] < 0.95 * top_mps)
    if "clutch_engaged" in sig:
        pressed &= sig["clutch_engaged"] > 0.5
    if pressed.sum() < 20:
        return
    e = vehicle.engine
    full = np.interp(sig["engine_speed_rpm"][pressed], e.full_load_speed_rpm, e.full_load_torque_nm)
    # T = p T_full - (1 - p) T_drag >= T_full / 2 - T_drag / 2 at p >= 50 %: compare with a quarter of T_full
    expected = 0.5 * full
    share = float(np.median(sig["engine_torque_nm"][pressed] / np.maximum(expected, 1.0)))
    if share < TORQUE_SHARE_MIN:
        hint = " (kN m?)" if 5e-4 <= share <= 2e-3 else " (percent of the reference torque?)" \
            if 0.03 <= share <= 0.2 else " (a dead channel?)" if abs(share) < 5e-4 else ""
        raise DataError(
            f"{name}: column 'engine_torque_nm' is {share:.3g} x half the full-load torque of vehicle "
            f"'{vehicle.name}' (median over {int(pressed.sum())} rows with the accelerator > 50 % in gear): "
            f"expected >= {TORQUE_SHARE_MIN:g}{hint}; expected N m")


def accel_gain(sig: dict[str, np.ndarray], t: np.ndarray) -> tuple[float, int] | None:
    """(gain, moving rows) of the accelerometer against the slope of the speed, less gravity where the grade
    is logged - about 1 for a log in SI units - or None where the log cannot tell (too short, too little
    driving or acceleration, the two not moving together)."""
    if not all(c in sig for c in ("accel_mps2", "speed_mps")):
        return None
    graded = "grade_rad" in sig
    n = t.size
    k = max(1, int(round(0.5 * (n - 1) / max(t[-1] - t[0], 1e-12))))  # +-0.5 s at the logged rate
    if n < 2 * k + 20:
        return None
    v = sig["speed_mps"]
    moving = v[k: n - k] > 2.0
    if moving.sum() < 20:
        return None  # too little driving to judge
    dv = (v[2 * k:] - v[: -2 * k]) / (t[2 * k:] - t[: -2 * k])

    def smoothed(a: np.ndarray) -> np.ndarray:
        # the same +-k samples' mean as the slope, so both are smoothed alike; centred over the moving
        # rows (an accelerometer bias shifts a, not its variation)
        c = np.r_[0.0, np.cumsum(a)]
        m = ((c[2 * k + 1:] - c[: -2 * k - 1]) / (2 * k + 1))[moving]
        return m - m.mean()

    x = dv[moving] - dv[moving].mean()
    y = smoothed(sig["accel_mps2"])
    # either one varying is enough: an accelerometer logged in g varies ten times less than the speed's slope
    if max(np.std(x), np.std(y)) < ACCEL_SPREAD_MIN_MPS2:
        return None  # too little acceleration to judge
    # a = gain dv/dt + gain_g g sin(grade): with the grade logged, its part is taken out of both first
    # (Frisch-Waugh), since a log in g has both gains near 0.1, which subtracting g sin(grade) at gain 1
    # would hide behind the grade's variation
    if graded:
        z = smoothed(G_MPS2 * np.sin(sig["grade_rad"]))
        zz = float(np.dot(z, z))
        if zz > 0:
            x, y = x - float(np.dot(x, z)) / zz * z, y - float(np.dot(y, z)) / zz * z
    xx, yy = float(np.dot(x, x)), float(np.dot(y, y))
    r = float(np.dot(x, y)) / math.sqrt(xx * yy) if xx > 0 and yy > 0 else 0.0
    if xx > 0 and yy > 0 and r * r < ACCEL_CORRELATION_MIN ** 2:
        return None  # the two hardly move together (a quantised speed over too few samples): no verdict
    # the gain as the ratio of the spreads (reduced major axis), not the least-squares slope: both carry
    # noise (the wheel speed its slip and quantum, the accelerometer vibration), which would pull a slope
    # of one on the other towards 0 by the correlation - on a 10 s pedal step down to 0.49 (r = 0.70)
    gain = math.copysign(math.sqrt(yy / xx), r) if xx > 0 else float("inf")
    return gain, int(moving.sum())


def _accel_matches_speed(sig: dict[str, np.ndarray], t: np.ndarray, name: str) -> None:
    """The accelerometer reads the slope of the speed plus g sin(grade); a scaled clock or another unit
    breaks that."""
    found = accel_gain(sig, t)
    if found is None:
        return
    gain, n_moving = found
    graded = "grade_rad" in sig
    moving_s = n_moving * (t[-1] - t[0]) / max(t.size - 1, 1)
    # without the grade the accelerometer also reads g sin(grade) unmodelled, and over a short log a pedal
    # step's slip transient moves the wheel speed's slope against the body's accelerometer (10 s steps of
    # the estimator datasets: 0.61-1.73, benchmarks/log_check_datasets.py): the wider band
    short = moving_s < ACCEL_SHORT_S
    lo, hi = ACCEL_RATIO_BAND if graded and not short else ACCEL_RATIO_BAND_NO_GRADE
    if not lo <= gain <= hi:
        ratio = 1.0 / gain if gain != 0 else float("inf")  # 0 when the speed does not change
        hint = " (the accelerometer in g?)" if 7.0 <= ratio <= 13.0 else ""
        raise DataError(
            f"{name}: the slope of 'speed_mps' over 't_s' is {ratio:.3g} x 'accel_mps2'"
            f"{' less gravity' if graded else ''} (over {n_moving} moving rows): expected about 1 "
            f"({lo:.3g}..{hi:.3g}){hint}; is 't_s' in seconds, 'accel_mps2' in m/s^2, and is 'speed_mps' live "
            "(not stuck)?")


# elevation change / the climb the grade gives over the distance driven: outside this band one of the two
# is not in its unit (feet: 3.28) or the grade's sign is turned
ELEVATION_RATIO_BAND = (0.5, 2.0)
ELEVATION_CLIMB_MIN_M = 10.0  # below this range of the grade's climb the comparison is noise
ELEVATION_CORRELATION_MIN = 0.5


def elevation_gain(sig: dict[str, np.ndarray], t: np.ndarray) -> tuple[float, float] | None:
    """(gain, climb range m) of the elevation against the climb the grade gives over the distance driven
    (dz = sin(gamma) dx) - about 1 for metres and radians, positive uphill - or None where the log cannot
    tell (under ELEVATION_CLIMB_MIN_M of climb, or the two not moving together)."""
    if not all(c in sig for c in ("elevation_m", "grade_rad", "speed_mps")):
        return None
    v, z = sig["speed_mps"], sig["elevation_m"]
    # the climb the grade gives: z_grade(t) = int v sin(gamma) dt (trapezoidal, the log's own clock)
    rate_of_climb = v * np.sin(sig["grade_rad"])
    climb = np.r_[0.0, np.cumsum(0.5 * (rate_of_climb[1:] + rate_of_climb[:-1]) * np.diff(t))]
    span = float(np.ptp(climb))
    if span < ELEVATION_CLIMB_MIN_M:
        return None  # too little climbing to judge
    x, y = climb - climb.mean(), z - z.mean()
    xx, yy = float(np.dot(x, x)), float(np.dot(y, y))
    if yy == 0.0:
        return 0.0, span  # an elevation that never changes while the grade climbs: stuck, or a flat map
    if float(np.dot(x, y)) ** 2 / (xx * yy) < ELEVATION_CORRELATION_MIN ** 2:
        return None  # the two hardly move together (a noisy GNSS height, another reference): no verdict
    return float(np.dot(x, y)) / xx, span


def _elevation_matches_grade(sig: dict[str, np.ndarray], t: np.ndarray, name: str) -> None:
    """Over the distance driven, the elevation climbs by the integral of sin(grade)."""
    found = elevation_gain(sig, t)
    if found is None:
        return
    gain, span = found
    lo, hi = ELEVATION_RATIO_BAND
    if not lo <= gain <= hi:
        hint = (" (the elevation in feet?)" if 2.8 <= gain <= 3.8 else
                " (the grade's sign turned?)" if -hi <= gain <= -lo else
                " (the elevation in mm or cm?)" if gain >= 50.0 else
                " (a constant elevation: leave the column out where it is not measured)" if gain == 0.0 else "")
        raise DataError(
            f"{name}: column 'elevation_m' changes {gain:.3g} x the climb that 'grade_rad' gives over the "
            f"distance driven ({span:.0f} m of climb over {t.size} rows): expected about 1 "
            f"({lo:g}..{hi:g}){hint}; expected metres and radians, positive uphill")


# the road's grade from the elevation alone: the least-squares slope of the elevation over the distance
# driven, in windows of this much road (a fit, not two points: a GNSS height's noise averages out)
ROAD_WINDOW_M = 200.0
ROAD_WINDOW_MIN_ROWS = 10
# steeper than any road a heavy vehicle drives (mountain passes reach 10-15 %; the simulated bus routes'
# steepest 200 m 8.1 %, benchmarks/log_check_datasets.py): metres logged in feet read 3.28 x as steep
ROAD_GRADE_MAX = 0.25


def steepest_climb(sig: dict[str, np.ndarray], t: np.ndarray) -> tuple[float, int, int] | None:
    """(grade, first row, last row) of the window of ROAD_WINDOW_M driven where the elevation's
    least-squares slope over the distance is steepest, or None where the log drives less than one window."""
    if not all(c in sig for c in ("elevation_m", "speed_mps")):
        return None
    v, z = np.clip(sig["speed_mps"], 0.0, None), sig["elevation_m"]
    x = np.r_[0.0, np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(t))]   # distance driven, trapezoidal
    end = np.searchsorted(x, x + ROAD_WINDOW_M)   # each window: rows i .. end[i] - 1
    starts = np.flatnonzero((end < x.size) & (end - np.arange(x.size) >= ROAD_WINDOW_MIN_ROWS))
    if starts.size == 0:
        return None
    # window sums by cumulative sums, about each window's first sample (no cancellation over a long log)
    stops = end[starts]
    n = (stops - starts).astype(float)

    def window_sum(a: np.ndarray) -> np.ndarray:
        c = np.r_[0.0, np.cumsum(a)]
        return c[stops] - c[starts]

    sx, sz, sxx, sxz = window_sum(x), window_sum(z), window_sum(x * x), window_sum(x * z)
    x0 = x[starts]
    # moments about x0: sum (x - x0) = sx - n x0, sum (x - x0)^2 = sxx - 2 x0 sx + n x0^2, likewise x z
    mx = sx - n * x0
    mxx = sxx - 2.0 * x0 * sx + n * x0 * x0
    mxz = sxz - x0 * sz
    var = n * mxx - mx * mx
    slope = np.where(var > 0.0, (n * mxz - mx * sz) / np.where(var > 0.0, var, 1.0), 0.0)
    k = int(np.argmax(np.abs(slope)))
    return float(slope[k]), int(starts[k]), int(stops[k] - 1)


def _elevation_fits_a_road(sig: dict[str, np.ndarray], t: np.ndarray, name: str) -> None:
    """The elevation climbs no steeper than a road, grade logged or not."""
    found = steepest_climb(sig, t)
    if found is None or abs(found[0]) <= ROAD_GRADE_MAX:
        return
    grade, first, last = found
    hint = (" (the elevation in feet?)" if abs(grade) <= 3.28 * 0.15 else
            " (the elevation in mm or cm, or the speed too low?)" if abs(grade) >= 2.0 else "")
    raise DataError(
        f"{name}: column 'elevation_m' {'climbs' if grade > 0 else 'falls'} {100 * abs(grade):.3g} % over "
        f"{ROAD_WINDOW_M:g} m driven, rows "
        f"{first}..{last} (t = {t[first]:g}..{t[last]:g} s): steeper than a road, expected at most "
        f"{100 * ROAD_GRADE_MAX:g} %{hint}; expected metres above sea level and 'speed_mps' in m/s")


def check_log(df: pd.DataFrame, vehicle: VehicleParams, required: Sequence[str], name: str = "log",
              max_gap_s: float = 0.2, optional: Sequence[str] = OPTIONAL) -> CheckedLog:
    """Check one run's table and return its signals; raises DataError naming column and row."""
    if not isinstance(df, pd.DataFrame) or len(df) == 0 or len(df.columns) == 0:
        raise DataError(f"{name}: the log is empty (no rows)")
    if isinstance(df.columns, pd.MultiIndex):
        raise DataError(f"{name}: the header has {df.columns.nlevels} levels (first column {df.columns[0]!r}): "
                        "expected one header row of column names")
    needed = list(dict.fromkeys(["t_s", *required]))
    used = [*needed, *optional]
    twice = sorted({str(c) for c in df.columns[df.columns.duplicated()] if c in used})
    if twice:
        raise DataError(f"{name}: column(s) {twice} appear more than once in the header: expected each once")
    missing = [c for c in needed if c not in df.columns]
    if missing:
        # a name that differs only in case or spaces is the usual cause: say which was found
        found = {str(c).strip().lower(): str(c) for c in df.columns}
        near = {c: found[c.lower()] for c in missing if c.lower() in found}
        hint = (f"; found {', '.join(repr(v) for v in near.values())} (names are exact: no spaces, lower case)"
                if near else "")
        shown = [str(c) for c in df.columns[:12]]
        raise DataError(f"{name}: missing column(s) {missing}; this estimator needs {needed} "
                        f"(DESIGN section 4 names and units); the log has {shown}"
                        f"{' ...' if len(df.columns) > 12 else ''}{hint}")
    if "scenario_id" in df.columns:
        runs = pd.unique(df["scenario_id"])
        if len(runs) > 1:
            raise DataError(f"{name}: holds {len(runs)} runs (scenario_id {[r.item() if hasattr(r, 'item') else r for r in runs[:5]]}...): "
                            "expected one run per log; split it by scenario_id")
    t = _numeric(df, "t_s", name)
    frame = pd.DataFrame({"t_s": t})
    validate_log(frame, [], None, name)  # NaN, backwards, repeated time stamps
    if t.size < 2:
        raise DataError(f"{name}: {t.size} row: expected a log of many samples")
    dt = np.diff(t)
    rate = sample_rate_hz(t)
    if not RATE_MIN_HZ <= rate <= RATE_MAX_HZ:
        raise DataError(f"{name}: column 't_s' gives a sample rate of {rate:g} Hz: expected "
                        f"{RATE_MIN_HZ:g}..{RATE_MAX_HZ:g} Hz (time in seconds?)")
    irregular = dt < MIN_STEP_PERIODS / rate
    if irregular.any():
        row = int(np.argmax(irregular)) + 1
        raise DataError(f"{name}: column 't_s' steps {dt[row - 1]:.4g} s at row {row}: expected a regular "
                        f"{1.0 / rate:g} s clock")
    max_gap = max(0, int(np.floor(min(max_gap_s * rate, t.size) + 1e-9)))
    # a pause in the logging (a step of 1.5 periods or more): the samples it skipped, as a gap
    skipped = np.where(dt > MAX_STEP_PERIODS / rate, np.rint(dt * rate).astype(np.int64) - 1, 0)
    if skipped.any():
        row = int(np.argmax(skipped)) + 1
        if skipped[row - 1] > max_gap:
            raise DataError(f"{name}: column 't_s' jumps {dt[row - 1]:.3f} s at row {row} ({t[row - 1]:.10g} -> "
                            f"{t[row]:.10g} s), {int(skipped[row - 1])} samples skipped at {rate:g} Hz: pauses up to "
                            f"{max_gap} samples (max_gap_s {max_gap_s:g} s) are masked as gaps, longer ones refused")
    signals: dict[str, np.ndarray] = {}
    masked = np.zeros(t.size, dtype=bool)
    for col in list(dict.fromkeys([*required, *[c for c in optional if c in df.columns]])):
        if col == "t_s":
            continue
        x = _numeric(df, col, name)
        x = _dropouts_as_gaps(x, col, t, rate, max_gap, name)
        x, bad = _fill_gaps(x, col, t, max_gap, name, discrete=col in DISCRETE)
        masked |= bad
        signals[col] = x
    _plausible(signals, vehicle, name)
    _accel_matches_speed(signals, t, name)
    _elevation_matches_grade(signals, t, name)
    _elevation_fits_a_road(signals, t, name)
    _not_stuck(signals, rate, name)
    if skipped.any():
        t, signals, masked = _fill_pauses(t, signals, masked, skipped, rate, name)
    if "gear" in signals:
        signals["gear"] = signals["gear"].astype(np.int64)
    return CheckedLog(signals=signals, t_s=t, rate_hz=rate, masked=masked, name=name,
                      pause_samples=int(skipped.sum()))


def _fill_pauses(t: np.ndarray, signals: dict[str, np.ndarray], masked: np.ndarray, skipped: np.ndarray,
                 rate: float, name: str) -> tuple[np.ndarray, dict[str, np.ndarray], np.ndarray]:
    """The log with the samples each pause skipped (``skipped[i]`` after row i) put back as masked rows,
    filled as a NaN row of the table is (:func:`_fill_gaps`), time stamped one period apart after the row
    before the pause: what the log would be had the logger written NaN rows, and what a stream takes a
    pause as (:class:`hdvmass.sensor.sample_clock.SampleClock`). The checks ran on the table's own rows."""
    pos = np.arange(t.size) + np.r_[0, np.cumsum(skipped)]
    n = int(pos[-1]) + 1
    kept = np.zeros(n, dtype=bool)
    kept[pos] = True
    before = np.maximum.accumulate(np.where(kept, np.arange(n), 0))   # the table's row before each sample
    t_new = np.empty(n)
    t_new[pos] = t
    t_new[~kept] = t_new[before[~kept]] + (np.arange(n) - before)[~kept] / rate
    out: dict[str, np.ndarray] = {}
    for col, x in signals.items():
        y = np.full(n, np.nan)
        y[pos] = x
        out[col] = _fill_gaps(y, col, t_new, n, name, discrete=col in DISCRETE)[0]
    m = ~kept
    m[pos] |= masked
    return t_new, out, m
