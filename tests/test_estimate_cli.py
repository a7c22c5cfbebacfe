"""`hdvmass estimate` end to end: good logs give finite estimates, bad logs one clear line and exit 2."""

import numpy as np
import pandas as pd
import pytest
import torch
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hdvmass.cli import main
from hdvmass.learning.checkpoint import save_checkpoint
from hdvmass.learning.models import EstimatorNet, NetConfig, SupervisorNet
from hdvmass.learning.normalise import MinMaxNormaliser
from hdvmass.sensor.simlogs import random_pedal_logs

COLUMNS = ["t_s", "speed_mps", "accel_mps2", "engine_torque_nm", "engine_speed_rpm", "pedal_pct", "brake_pct",
           "gear", "clutch_engaged", "grade_rad"]
FEATURES = ("speed_mps", "accel_mps2", "engine_torque_nm", "engine_speed_rpm", "pedal_pct")


@pytest.fixture(scope="module")
def base_log(truck) -> pd.DataFrame:
    df, _ = random_pedal_logs(truck, [9000.0], duration_s=60.0, seed=21, sample_rate_hz=50.0)[0]
    return df[COLUMNS + ["mass_kg"]].reset_index(drop=True)


@pytest.fixture(scope="module")
def models(tmp_path_factory):
    root = tmp_path_factory.mktemp("models")
    torch.manual_seed(0)
    est = EstimatorNet(NetConfig(cell="lstm", hidden_units=6, n_layers=2, n_inputs=5)).eval()
    xn = MinMaxNormaliser(np.array([15, -1, -200, 600, 0.0]), np.array([27, 1, 1000, 2000, 100.0]), FEATURES)
    yn = MinMaxNormaliser(np.array([6800.0]), np.array([10800.0]), ("mass_kg",))
    extra = {"metrics": {"n_steps": 50, "rate_hz": 10.0, "val_mape_pct": 3.0}}
    save_checkpoint(root / "estimator_N4.pt", est, vehicle="truck", feature_names=FEATURES, input_normaliser=xn,
                    label_normaliser=yn, extra=extra)
    save_checkpoint(root / "estimator_bus.pt", est, vehicle="city_bus", feature_names=FEATURES, input_normaliser=xn,
                    label_normaliser=yn, extra=extra)
    other = ("speed_mps", "accel_mps2", "engine_torque_nm", "engine_speed_rpm", "wind_mps")
    save_checkpoint(root / "estimator_wind.pt", est, vehicle="truck", feature_names=other,
                    input_normaliser=MinMaxNormaliser(xn.x_min, xn.x_max, other), label_normaliser=yn, extra=extra)
    sfeat = ("speed_mps", "engine_speed_rpm", "engine_torque_nm", "accel_mps2", "mass_hat_kg")
    sup = SupervisorNet(NetConfig(cell="lstm", hidden_units=4, n_layers=2, dropout=0.2, n_inputs=5)).eval()
    sn = MinMaxNormaliser(np.array([15, 600, -200, -1, 5000.0]), np.array([27, 2000, 1000, 1, 15000.0]), sfeat)
    save_checkpoint(root / "supervisor.pt", sup, vehicle="truck", feature_names=sfeat, input_normaliser=sn,
                    extra={"rate_hz": 10.0, "threshold": 0.5})
    return root


def _estimate(path, *extra) -> list[str]:
    return ["estimate", str(path), "--vehicle", "truck", *extra]


@pytest.mark.parametrize("fmt", ["parquet", "csv"])
def test_rls_estimate_writes_per_sample_table(tmp_path, base_log, capsys, fmt):
    log = tmp_path / f"log.{fmt}"
    (base_log.to_parquet if fmt == "parquet" else base_log.to_csv)(log, index=False)
    out = tmp_path / f"est.{fmt}"
    assert main(_estimate(log, "--method", "rls", "--out", str(out))) == 0
    text = capsys.readouterr().out
    assert "final estimate" in text and "reliable" in text
    table = pd.read_parquet(out) if fmt == "parquet" else pd.read_csv(out)
    assert list(table.columns) == ["t_s", "mass_kg", "mass_std_kg", "reliable"]
    assert len(table) == len(base_log)
    assert np.isfinite(table[["mass_kg", "mass_std_kg"]].to_numpy()).all()
    # 60 s of top-gear driving: already near the 9 t truth (the torque gain error sets the floor)
    assert abs(table["mass_kg"].iloc[-1] - 9000.0) / 9000.0 < 0.1


def test_learned_and_supervised_methods_run(tmp_path, base_log, models, capsys):
    log = tmp_path / "log.parquet"
    base_log.to_parquet(log)
    for method, model in (("lstm", "estimator_N4.pt"), ("supervised-rls", "supervisor.pt")):
        out = tmp_path / f"{method}.csv"
        assert main(_estimate(log, "--method", method, "--model", str(models / model), "--out", str(out))) == 0
        assert np.isfinite(pd.read_csv(out)[["mass_kg", "mass_std_kg"]].to_numpy()).all()
    assert main(_estimate(log, "--method", "lstm")) == 2
    assert "needs --model" in capsys.readouterr().err


def test_supervised_average_window_from_the_command_line(tmp_path, base_log, models, capsys):
    log = tmp_path / "log.parquet"
    base_log.to_parquet(log)
    ckpt = torch.load(models / "supervisor.pt", weights_only=True)
    ckpt["extra"]["threshold"] = 0.0  # always "reliable": the estimate moves with every used RLS sample
    always = tmp_path / "supervisor_always.pt"
    torch.save(ckpt, always)
    tables = {}
    for avg in ("0", "20"):
        out = tmp_path / f"avg{avg}.csv"
        argv = _estimate(log, "--method", "supervised-rls", "--model", str(always), "--average-s", avg, "--out", str(out))
        assert main(argv) == 0
        tables[avg] = pd.read_csv(out)["mass_kg"].to_numpy()
    # the 20 s mean moves less from sample to sample than the estimate it averages
    assert np.abs(np.diff(tables["20"])).sum() < 0.5 * np.abs(np.diff(tables["0"])).sum()
    text = capsys.readouterr().out
    assert "update          the latest reliable RLS estimate" in text
    assert "update          mean RLS mass over the last 20 s of reliable samples" in text
    assert main(_estimate(log, "--method", "rls", "--average-s", "20")) == 2
    assert "only --method supervised-rls averages" in capsys.readouterr().err
    assert main(_estimate(log, "--method", "supervised-rls", "--model", str(always), "--average-s", "-3")) == 2
    assert "--average-s -3.0: expected a finite number of seconds >= 0" in capsys.readouterr().err


def test_pooled_rls_from_the_command_line(tmp_path, base_log, models, capsys):
    log = tmp_path / "log.parquet"
    base_log.to_parquet(log)
    out = tmp_path / "pooled.parquet"
    assert main(_estimate(log, "--method", "rls", "--update", "pooled", "--out", str(out), "--json")) == 0
    text = capsys.readouterr().out
    assert '"update": "pooled"' in text
    table = pd.read_parquet(out)
    assert np.isfinite(table[["mass_kg", "mass_std_kg"]].to_numpy()).all()
    # 60 s of press-and-release driving: near the 9 t truth (the torque gain error sets the floor)
    assert abs(table["mass_kg"].iloc[-1] - 9000.0) / 9000.0 < 0.08
    # its std carries the torque gain's 2 % and the unmodelled 1.5 % at least
    assert table["mass_std_kg"].iloc[-1] >= 0.025 * table["mass_kg"].iloc[-1]
    assert main(_estimate(log, "--method", "rls", "--update", "pooled")) == 0
    assert "update          one fit with a constant term over every selected sample" in capsys.readouterr().out
    assert main(_estimate(log, "--method", "supervised-rls", "--model", str(models / "supervisor.pt"),
                          "--update", "pooled")) == 2
    err = capsys.readouterr().err
    assert "--update pooled with --method supervised-rls: only --method rls has the pooled fit" in err
    # an unknown rule is argparse's refusal (exit 2, one line), not a traceback
    with pytest.raises(SystemExit) as exc:
        main(_estimate(log, "--method", "rls", "--update", "mean"))
    assert exc.value.code == 2
    assert "invalid choice: 'mean'" in capsys.readouterr().err


def test_offset_from_the_command_line(tmp_path, base_log, models, capsys):
    log = tmp_path / "log.parquet"
    base_log.to_parquet(log)
    sup = str(models / "supervisor.pt")
    # the supervised RLS corrects the offset by default, the plain RLS does not
    assert main(_estimate(log, "--method", "supervised-rls", "--model", sup, "--json")) == 0
    assert '"offset": "pooled"' in capsys.readouterr().out
    assert main(_estimate(log, "--method", "supervised-rls", "--model", sup, "--offset", "none", "--json")) == 0
    assert '"offset": "none"' in capsys.readouterr().out
    assert main(_estimate(log, "--method", "rls", "--json")) == 0
    assert '"offset": "none"' in capsys.readouterr().out
    assert main(_estimate(log, "--method", "rls", "--offset", "pooled")) == 0
    assert "offset          " in capsys.readouterr().out
    # the correction moves the estimate (a supervisor that trusts every sample: the RLS shows through)
    ckpt = torch.load(models / "supervisor.pt", weights_only=True)
    ckpt["extra"]["threshold"] = 0.0
    always = tmp_path / "supervisor_always.pt"
    torch.save(ckpt, always)
    outs = {}
    for off in ("none", "pooled"):
        outs[off] = tmp_path / f"sup_{off}.csv"
        assert main(_estimate(log, "--method", "supervised-rls", "--model", str(always), "--offset", off,
                              "--out", str(outs[off]))) == 0
    m_none, m_pooled = (pd.read_csv(outs[k])["mass_kg"].to_numpy() for k in ("none", "pooled"))
    assert np.abs(m_pooled - m_none).max() > 1.0
    assert main(_estimate(log, "--method", "rls", "--update", "pooled", "--offset", "pooled")) == 2
    assert "offset = 'pooled' with update='pooled'" in capsys.readouterr().err
    # Vahidi's variant has its own constant term: no correction by default, a clear refusal when asked for
    assert main(_estimate(log, "--method", "supervised-rls", "--model", sup, "--rls-variant", "vahidi",
                          "--json")) == 0
    assert '"offset": "none"' in capsys.readouterr().out
    assert main(_estimate(log, "--method", "rls", "--rls-variant", "vahidi", "--offset", "pooled")) == 2
    assert "offset = 'pooled' with the 'vahidi' variant" in capsys.readouterr().err
    assert main(_estimate(log, "--method", "lstm", "--model", str(models / "estimator_N4.pt"),
                          "--offset", "none")) == 2
    assert "--offset none with --method lstm" in capsys.readouterr().err


def _mutations(df: pd.DataFrame) -> dict[str, tuple[pd.DataFrame, str]]:
    nan_run = df.copy()
    nan_run.loc[100:160, "engine_torque_nm"] = np.nan
    kph = df.assign(speed_mps=df["speed_mps"] * 3.6)
    rads = df.assign(engine_speed_rpm=df["engine_speed_rpm"] * 2 * np.pi / 60)
    dup = df.copy()
    dup.loc[50, "t_s"] = dup.loc[49, "t_s"]
    back = df.copy()
    back.loc[70, "t_s"] = back.loc[68, "t_s"]
    text = df.astype({"gear": str})  # a text column, as a CSV export with a stray label gives
    text.loc[33, "gear"] = "eight"
    pct_grade = df.assign(grade_rad=df["grade_rad"] + 5.0)
    return {
        "dead torque": (df.assign(engine_torque_nm=0.0), "a dead channel?"),
        "torque in kN m": (df.assign(engine_torque_nm=df["engine_torque_nm"] / 1000.0), "(kN m?)"),
        # a clock 4x fast reads as 200 Hz, a plausible rate: only the accelerometer gives it away
        "clock 4x fast": (df.assign(t_s=df["t_s"] / 4.0), "is 't_s' in seconds"),
        "speed as true/false": (df.assign(speed_mps=df["speed_mps"] > 20.0), "column 'speed_mps' holds true/false"),
        "elevation in mm": (df.assign(elevation_m=250_000.0), "expected -500..6000 m above sea level"),
        "elevation in feet": (_graded(df).assign(elevation_m=lambda d: d["elevation_m"] / 0.3048),
                              "(the elevation in feet?)"),
        # without the grade to compare with, feet show only on a steep road: 10 % reads 33 %
        "elevation in feet, no grade": (_graded(df, amplitude=0.10).drop(columns="grade_rad")
                                        .assign(elevation_m=lambda d: d["elevation_m"] / 0.3048),
                                        "steeper than a road, expected at most 25 % (the elevation in feet?)"),
        "grade's sign turned": (_graded(df).assign(grade_rad=lambda d: -d["grade_rad"]),
                                "(the grade's sign turned?); expected metres and radians, positive uphill"),
        "elevation constant on a graded road": (_graded(df).assign(elevation_m=312.0),
                                                "leave the column out where it is not measured"),
        "missing column": (df.drop(columns="engine_torque_nm"), "missing column(s) ['engine_torque_nm']"),
        "NaN run": (nan_run, "column 'engine_torque_nm' is nan for 61 rows from row 100"),
        "speed in km/h": (kph, "is the speed in km/h"),
        "engine speed in rad/s": (rads, "engine_speed_rpm"),
        "duplicated time stamp": (dup, "repeats the time stamp"),
        "time going back": (back, "goes back in time at row 70"),
        "text in a number column": (text, "column 'gear' holds 'eight' at row 33"),
        "grade in percent": (pct_grade, "grade_rad"),
        "two runs": (pd.concat([df.assign(scenario_id=0), df.assign(scenario_id=1)]), "2 runs"),
        "no rows": (df.iloc[:0], "empty"),
        "accelerometer in g": (df.assign(accel_mps2=df["accel_mps2"] / 9.81), "(the accelerometer in g?)"),
        "accelerometer in g, no grade": (df.assign(accel_mps2=df["accel_mps2"] / 9.81).drop(columns="grade_rad"),
                                         "(the accelerometer in g?)"),
        "stuck torque": (df.assign(engine_torque_nm=600.0), "column 'engine_torque_nm' is 600 in all 3000 rows"),
        "never moves": (df.assign(speed_mps=0.0), "the vehicle never moves"),
        "engine speed dropout of 1 s": (_zeroed(df, "engine_speed_rpm", 1000, 50),
                                        "column 'engine_speed_rpm' drops from"),
        "time as dates": (df.assign(t_s=pd.to_datetime(df["t_s"], unit="s")), "holds dates and times"),
        "name with a space": (df.rename(columns={"speed_mps": " speed_mps"}), "found ' speed_mps'"),
        "pedal as a fraction": (df.assign(pedal_pct=df["pedal_pct"] / 100.0), "a fraction 0..1? expected 0..100 %"),
        "gear a hair below 8": (df.astype({"gear": float}).assign(gear=lambda d: d["gear"].where(d.index != 7, 7.9999999)),
                                "column 'gear' = 7.9999999 at row 7"),
    }


def _graded(df: pd.DataFrame, noise_m: float = 0.0, seed: int = 0, amplitude: float = 0.04) -> pd.DataFrame:
    """``df`` on a rolling road (an edited log): grade +-4 % (``amplitude``) over a 1500 m period of the
    distance driven, and the elevation it climbs to from 120 m, plus GNSS-like noise of ``noise_m`` std."""
    t, v = df["t_s"].to_numpy(), df["speed_mps"].to_numpy()
    x = np.r_[0.0, np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(t))]
    grade = amplitude * np.sin(2 * np.pi * x / 1500.0)
    climb = np.r_[0.0, np.cumsum(0.5 * (v[1:] * np.sin(grade[1:]) + v[:-1] * np.sin(grade[:-1])) * np.diff(t))]
    z = 120.0 + climb + np.random.default_rng(seed).normal(0.0, noise_m, t.size)
    return df.assign(grade_rad=grade, elevation_m=z)


def _zeroed(df: pd.DataFrame, col: str, start: int, n_rows: int) -> pd.DataFrame:
    """``col`` at exactly 0 for ``n_rows`` rows from ``start``: the value lost on the bus."""
    out = df.copy()
    out.loc[start: start + n_rows - 1, col] = 0.0
    return out


BAD_CASES = ["dead torque", "torque in kN m", "clock 4x fast", "speed as true/false", "elevation in mm", "missing column", "NaN run", "speed in km/h", "engine speed in rad/s", "duplicated time stamp",
             "time going back", "text in a number column", "grade in percent", "two runs", "no rows",
             "accelerometer in g", "accelerometer in g, no grade", "stuck torque", "never moves",
             "engine speed dropout of 1 s", "time as dates", "name with a space",
             "gear a hair below 8", "pedal as a fraction", "elevation in feet", "elevation in feet, no grade",
             "grade's sign turned",
             "elevation constant on a graded road"]


@pytest.mark.parametrize("case", BAD_CASES)
def test_bad_log_gives_one_clear_line(tmp_path, base_log, capsys, case):
    bad, expected = _mutations(base_log)[case]
    log = tmp_path / "bad.parquet"
    bad.to_parquet(log, index=False)
    out = tmp_path / "est.csv"
    out.write_text("previous result\n")
    assert main(_estimate(log, "--method", "rls", "--out", str(out))) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and len(err.splitlines()) == 1
    assert expected in err
    assert out.read_text() == "previous result\n"  # never clobbered on error


def test_short_pedal_steps_pass_the_accelerometer_check(truck):
    # over 10 s the wheels' slip transient at a pedal step moves the wheel speed's slope against the body's
    # accelerometer (the estimator datasets give 0.61-1.73): honest short logs are judged in the wide band
    from hdvmass.sensor.log_check import ACCEL_RATIO_BAND_NO_GRADE, accel_gain, check_log
    from hdvmass.sensor.simlogs import ramp_logs

    logs = ramp_logs(truck, [6900.0, 8700.0, 10500.0], [60.0, 70.0, 80.0, 90.0], [0.0, 20.0], [60.0, 80.0, 100.0],
                     [0.5, 1.5], 10.0, seed=5)
    gains = []
    for df, _ in logs:
        log = check_log(df.drop(columns=[c for c in df.columns if c.startswith("true_")]), truck,
                        ["speed_mps", "engine_torque_nm", "engine_speed_rpm", "gear"])
        found = accel_gain(log.signals, log.t_s)
        if found is not None:
            gains.append(found[0])
    lo, hi = ACCEL_RATIO_BAND_NO_GRADE
    assert len(gains) >= 10 and all(lo <= g <= hi for g in gains), gains


@pytest.mark.parametrize("noise_m", [0.0, 0.3, 15.0])
def test_an_elevation_that_follows_the_grade_passes(tmp_path, base_log, capsys, noise_m):
    # metres that climb with the grade pass, and so does a GNSS height too noisy to judge (15 m std over a
    # climb of 19 m): the check refuses only what it can tell
    log = tmp_path / "graded.parquet"
    _graded(base_log, noise_m).to_parquet(log, index=False)
    assert main(_estimate(log, "--method", "rls", "--json")) == 0, capsys.readouterr().err
    # the same noisy height in feet is no clearer: passed too, where metres in feet without noise are refused
    _graded(base_log, noise_m).assign(elevation_m=lambda d: d["elevation_m"] / 0.3048).to_parquet(log, index=False)
    assert main(_estimate(log, "--method", "rls", "--json")) == (0 if noise_m > 1.0 else 2)


@pytest.mark.parametrize("noise_m", [0.0, 15.0])
def test_a_steep_road_in_metres_passes_without_its_grade(tmp_path, base_log, capsys, noise_m):
    # a 10 % road, as steep as mountain passes get, with a GNSS height of up to 15 m noise: the fit over
    # 200 m of road averages the noise out (the difference of two samples 200 m apart: 11 % std on it)
    log = tmp_path / "steep.parquet"
    _graded(base_log, noise_m, amplitude=0.10).drop(columns="grade_rad").to_parquet(log, index=False)
    assert main(_estimate(log, "--method", "rls", "--json")) == 0, capsys.readouterr().err


def test_a_network_that_selects_no_windows_needs_no_gear(tmp_path, base_log, models, capsys):
    # a network without a pedal input (the bus's) counts every window: its log needs no gear column, while
    # the truck networks' windows are selected in top gear
    log = tmp_path / "no_gear.parquet"
    base_log.drop(columns="gear").assign(wind_mps=0.0).to_parquet(log, index=False)
    assert main(_estimate(log, "--method", "lstm", "--model", str(models / "estimator_wind.pt"))) == 0, \
        capsys.readouterr().err
    assert main(_estimate(log, "--method", "lstm", "--model", str(models / "estimator_N4.pt"))) == 2
    assert "missing column(s) ['gear']" in capsys.readouterr().err


def test_short_nan_gap_is_masked_and_reported(tmp_path, base_log, capsys):
    df = base_log.copy()
    df.loc[1000:1004, "engine_speed_rpm"] = np.nan  # 0.1 s at 50 Hz
    log = tmp_path / "gap.csv"
    df.to_csv(log, index=False)
    assert main(_estimate(log, "--method", "rls", "--json")) == 0
    text = capsys.readouterr().out
    assert '"masked_samples": 5' in text


def test_a_short_pause_in_the_time_stamps_is_masked_and_reported(tmp_path, base_log, capsys):
    log = tmp_path / "pause.csv"
    base_log.drop(index=range(1000, 1006)).to_csv(log, index=False)   # 0.12 s of frames lost at 50 Hz
    out = tmp_path / "est.csv"
    assert main(_estimate(log, "--method", "rls", "--out", str(out))) == 0
    text = capsys.readouterr().out
    assert "6 masked (filled gaps; 6 of them put back where 't_s' paused)" in text
    table = pd.read_csv(out)
    assert len(table) == len(base_log) and np.allclose(np.diff(table["t_s"]), 0.02)
    # a longer pause is refused, saying how to let it through
    base_log.drop(index=range(1000, 1020)).to_csv(log, index=False)
    assert main(_estimate(log, "--method", "rls")) == 2
    assert "20 samples skipped at 50 Hz: pauses up to 10 samples (max_gap_s 0.2 s)" in capsys.readouterr().err
    assert main(_estimate(log, "--method", "rls", "--max-gap-s", "0.5")) == 0


@pytest.mark.parametrize("col", ["engine_speed_rpm", "speed_mps"])
def test_short_dropout_to_zero_is_masked_like_a_gap(tmp_path, base_log, capsys, col):
    import json

    clean, dropped = tmp_path / "clean.parquet", tmp_path / "dropped.parquet"
    base_log.to_parquet(clean, index=False)
    _zeroed(base_log, col, 1000, 6).to_parquet(dropped, index=False)  # 0.12 s at 50 Hz
    assert main(_estimate(clean, "--method", "rls", "--json")) == 0
    want = json.loads(capsys.readouterr().out)
    assert main(_estimate(dropped, "--method", "rls", "--json")) == 0
    got = json.loads(capsys.readouterr().out)
    assert got["masked_samples"] == 6 and want["masked_samples"] == 0
    # the masked samples and their derivative windows are not used: the estimate barely moves
    assert abs(got["final_mass_kg"] - want["final_mass_kg"]) < 0.01 * want["final_mass_kg"]


def test_a_float_epoch_clock_reads_as_the_round_rate(tmp_path, base_log, capsys):
    """Time stamps in seconds since 1970 (float64 rounds each to 2.4e-7 s) give the same estimate at the
    same rate as seconds from the start."""
    import json

    results = []
    for offset in (0.0, 1.7e9):
        log = tmp_path / f"log{offset:.0f}.parquet"
        base_log.iloc[::5].assign(t_s=lambda d: d["t_s"] + offset).to_parquet(log, index=False)   # 10 Hz
        assert main(_estimate(log, "--method", "rls", "--json")) == 0
        results.append(json.loads(capsys.readouterr().out))
    assert results[0]["rate_hz"] == results[1]["rate_hz"] == 10.0
    assert results[1]["final_mass_kg"] == pytest.approx(results[0]["final_mass_kg"], rel=1e-6)


def test_header_and_run_settings_errors(tmp_path, base_log, models, capsys):
    from hdvmass.errors import DataError
    from hdvmass.io.estimate import load_vehicle
    from hdvmass.sensor.log_check import check_log

    twice = pd.concat([base_log, base_log[["speed_mps"]]], axis=1)
    with pytest.raises(DataError, match=r"column\(s\) \['speed_mps'\] appear more than once"):
        check_log(twice, load_vehicle("truck"), ["speed_mps"])
    two_level = base_log.set_axis(pd.MultiIndex.from_tuples([(c, "SI") for c in base_log]), axis=1)
    with pytest.raises(DataError, match="the header has 2 levels"):
        check_log(two_level, load_vehicle("truck"), ["speed_mps"])
    log = tmp_path / "log.parquet"
    base_log.to_parquet(log, index=False)
    short = tmp_path / "short.parquet"
    base_log.iloc[:40].to_parquet(short, index=False)
    broken = torch.load(models / "supervisor.pt", weights_only=True)
    broken["extra"]["rate_hz"] = float("nan")
    torch.save(broken, tmp_path / "sup_nan.pt")
    (tmp_path / "notes.pt").write_text("not a checkpoint\n")
    latin1 = tmp_path / "truck_de.yaml"
    from hdvmass.config import CONF_DIR

    latin1.write_bytes((CONF_DIR / "vehicle" / "truck.yaml").read_bytes() + "# Prüfstand\n".encode("cp1252"))
    readonly = tmp_path / "readonly.csv"
    readonly.write_text("kept\n")
    readonly.chmod(0o444)
    cases = [
        # the slip correction's window is longer than a 0.8 s log: the prior, not a traceback
        (_estimate(short, "--method", "rls", "--slip-correction", "--json"), 0, '"final_reliable": false'),
        (_estimate(base_log.iloc[:20].to_parquet(tmp_path / "s20.parquet") or tmp_path / "s20.parquet",
                   "--method", "rls"), 2, "20 samples (0.40 s at 50 Hz) are fewer than the 27-sample"),
        (_estimate(log, "--method", "rls", "--max-gap-s", "1e307"), 0, "final estimate"),
        (_estimate(log, "--method", "supervised-rls", "--model", str(tmp_path / "sup_nan.pt")), 2,
         f"--model {tmp_path / 'sup_nan.pt'}: supervisor checkpoint: supervisor rate_hz = nan"),
        (_estimate(log, "--method", "lstm", "--model", str(tmp_path / "notes.pt")), 2,
         "not a PyTorch checkpoint (the file begins b'not a ch')"),
        (_estimate(log, "--method", "lstm", "--model", str(log)), 2, "not a PyTorch checkpoint"),
        (["estimate", str(log), "--vehicle", str(latin1), "--method", "rls"], 2, "not UTF-8 text (byte 0xfc"),
        (_estimate(log, "--method", "rls", "--out", str(readonly)), 2, "the existing file is read-only"),
        (["export-onnx", str(tmp_path)], 2, "is a directory; expected a checkpoint file"),
    ]
    for argv, code, expected in cases:
        assert main(argv) == code, argv
        captured = capsys.readouterr()
        text = captured.err.strip() if code else captured.out
        assert expected in text, (argv, text)
        if code:
            assert text.startswith("error: ") and len(text.splitlines()) == 1 and "weights_only" not in text
    assert readonly.read_text() == "kept\n"


def test_wrong_vehicle_model_and_files(tmp_path, base_log, models, capsys):
    log = tmp_path / "log.parquet"
    base_log.to_parquet(log)
    cases = [
        (["estimate", str(log), "--vehicle", "city_bus", "--method", "rls"], "vehicle 'city_bus'"),
        (["estimate", str(log), "--vehicle", "lorry", "--method", "rls"], "unknown vehicle"),
        (_estimate(log, "--method", "lstm", "--model", str(models / "estimator_bus.pt")),
         "trained for vehicle 'city_bus', expected 'truck'"),
        (_estimate(log, "--method", "lstm", "--model", str(models / "estimator_wind.pt")), "'wind_mps'"),
        (_estimate(log, "--method", "lstm", "--model", str(models / "supervisor.pt")), "holds a network of kind 'supervisor'"),
        (_estimate(tmp_path / "none.parquet", "--method", "rls"), "no such log file"),
        (_estimate(log, "--method", "rls", "--out", str(tmp_path / "x.xlsx")), "unknown format '.xlsx'"),
    ]
    not_a_dir = tmp_path / "plain_file"
    not_a_dir.write_text("")
    (tmp_path / "model.onnx").mkdir()
    semicolons = tmp_path / "semicolons.csv"
    base_log.to_csv(semicolons, sep=";", index=False)
    cases += [
        (_estimate(log, "--method", "rls", "--max-gap-s", "inf"), "--max-gap-s inf: expected a finite number"),
        (_estimate(log, "--method", "rls", "--model", str(models / "supervisor.pt")), "--method rls takes no checkpoint"),
        (_estimate(log, "--method", "rls", "--out", str(not_a_dir / "est.csv")), "is a file, not a directory"),
        (_estimate(log, "--method", "rls", "--out", str(log)), "is the input"),
        (_estimate(tmp_path, "--method", "rls"), "is a directory; expected a log file"),
        (_estimate(semicolons, "--method", "rls"), "semicolon-separated"),
        (["export-onnx", str(models / "supervisor.pt"), "--out", str(tmp_path / "model.onnx")], "is a directory"),
    ]
    empty = tmp_path / "empty.csv"
    empty.write_text("")
    cases.append((_estimate(empty, "--method", "rls"), "empty"))
    header_only = tmp_path / "header.csv"
    header_only.write_text(",".join(COLUMNS) + "\n")
    cases.append((_estimate(header_only, "--method", "rls"), "empty"))
    for argv, expected in cases:
        assert main(argv) == 2, argv
        err = capsys.readouterr().err.strip()
        assert err.startswith("error: ") and len(err.splitlines()) == 1 and expected in err, (argv, err)


# --- property: no malformed log makes the CLI raise or print a NaN -----------------------------------------

def _numeric_or_text(col: pd.Series) -> pd.Series:
    # a column already holding text stays text (object); the others become float
    try:
        return col.astype(float)
    except (TypeError, ValueError):
        return col.astype(object)


_OPS = st.sampled_from(["drop", "nan", "nan_run", "scale", "shuffle", "dup", "truncate", "negate", "text", "inf",
                        "constant", "jitter", "pause"])


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(ops=st.lists(st.tuples(_OPS, st.sampled_from(COLUMNS), st.integers(0, 10**6), st.floats(0.01, 1000.0)),
                    min_size=1, max_size=3),
       fmt=st.sampled_from(["parquet", "csv"]),
       method=st.sampled_from(["rls", "rls-pooled", "supervised-rls", "lstm"]))
def test_malformed_logs_never_traceback_nor_nan(tmp_path, base_log, models, capsys, ops, fmt, method):
    df = base_log.iloc[::5].reset_index(drop=True).copy()  # 10 Hz: fast
    for op, col, pos, factor in ops:
        n = len(df)
        if n == 0:
            break
        i = pos % n
        if op == "drop" and col in df:
            df = df.drop(columns=col)
        elif col not in df:
            continue
        elif op == "nan":
            df[col] = _numeric_or_text(df[col])
            df.loc[i, col] = np.nan
        elif op == "nan_run":
            df[col] = _numeric_or_text(df[col])
            df.loc[i: i + int(factor) % 50, col] = np.nan
        elif op == "scale":
            df[col] = pd.to_numeric(df[col], errors="coerce") * factor
        elif op == "shuffle":
            df = df.sample(frac=1.0, random_state=pos % 1000).reset_index(drop=True)
        elif op == "dup":
            df = pd.concat([df.iloc[: i + 1], df.iloc[i:]], ignore_index=True)
        elif op == "truncate":
            df = df.iloc[: i].reset_index(drop=True)
        elif op == "pause":   # rows lost: a pause in the time stamps, masked up to --max-gap-s, else refused
            df = df.drop(index=range(i, min(n, i + 1 + int(factor) % 5))).reset_index(drop=True)
        elif op == "negate":
            df[col] = -pd.to_numeric(df[col], errors="coerce")
        elif op == "text":
            df[col] = df[col].astype(object)
            df.loc[i, col] = "n/a"
        elif op == "inf":
            df[col] = _numeric_or_text(df[col])
            df.loc[i, col] = np.inf
        elif op == "constant":
            df[col] = float(factor)
        elif op == "jitter":
            df[col] = pd.to_numeric(df[col], errors="coerce") + np.random.default_rng(pos).normal(0, factor, n)
    log = tmp_path / f"m.{fmt}"
    if fmt == "parquet":
        try:
            df.to_parquet(log, index=False)
        except Exception:  # a column pyarrow cannot store (mixed text and numbers): write it as CSV instead
            log = tmp_path / "m.csv"
            df.to_csv(log, index=False)
    else:
        df.to_csv(log, index=False)
    out = tmp_path / "est.csv"
    if out.exists():
        out.unlink()
    argv = _estimate(log, "--method", method, "--out", str(out))
    if method == "rls-pooled":
        argv = _estimate(log, "--method", "rls", "--update", "pooled", "--out", str(out))
    elif method != "rls":
        argv += ["--model", str(models / ("supervisor.pt" if method == "supervised-rls" else "estimator_N4.pt"))]
    code = main(argv)  # any exception here is a failure of the property
    captured = capsys.readouterr()
    assert code in (0, 2)
    if code == 2:
        err = captured.err.strip()
        assert err.startswith("error: ") and len(err.splitlines()) == 1
        assert not out.exists()
    else:
        assert "nan" not in captured.out.lower()
        table = pd.read_csv(out)
        assert np.isfinite(table[["mass_kg", "mass_std_kg"]].to_numpy()).all()


# --- the plausibility guards: a number the method calls good but physics does not is not reliable ----------------


def test_a_mass_the_vehicle_cannot_have_is_not_reliable(tmp_path, truck, models, capsys):
    import json

    import yaml

    from tests.conftest import ROOT

    df, _ = random_pedal_logs(truck, [9000.0], duration_s=300.0, seed=22, sample_rate_hz=50.0)[0]
    log = tmp_path / "log.parquet"
    df[COLUMNS].to_parquet(log)
    # the same truck, said to weigh 3-5 t: the 9 t the log shows is a mass it cannot have
    raw = yaml.safe_load((ROOT / "conf" / "vehicle" / "truck.yaml").read_text())
    raw["body"]["mass_unladen_kg"], raw["body"]["mass_max_kg"] = 3000.0, 5000.0
    light = tmp_path / "light_truck.yaml"
    light.write_text(yaml.safe_dump(raw))
    ckpt = torch.load(models / "supervisor.pt", weights_only=True)
    ckpt["extra"]["threshold"] = 0.0  # a supervisor that always says "reliable"
    always = tmp_path / "supervisor_always.pt"
    torch.save(ckpt, always)
    for method in (["rls"], ["supervised-rls", "--model", str(always)]):
        assert main(["estimate", str(log), "--vehicle", "truck", "--method", *method, "--json"]) == 0
        ok = json.loads(capsys.readouterr().out)
        assert ok["final_reliable"] is True and abs(ok["final_mass_kg"] - 9000.0) < 900.0, ok
        assert main(["estimate", str(log), "--vehicle", str(light), "--method", *method, "--json"]) == 0
        bad = json.loads(capsys.readouterr().out)
        assert bad["final_mass_kg"] > 5500.0 and bad["final_reliable"] is False
        assert "outside the masses vehicle 'truck' can have (2700..5500 kg)" in bad["note"]


def test_a_network_answer_at_its_range_edge_is_not_reliable(tmp_path, base_log, models, capsys):
    import json

    ckpt = torch.load(models / "estimator_N4.pt", weights_only=True)
    state = ckpt["state_dict"] if "state_dict" in ckpt else ckpt["weights"]
    head_w = next(k for k in state if k.endswith("head.weight"))
    for key, value in (("weight", 0.0), ("bias", 1.0)):  # the normalised output is 1: the top of 6.8..10.8 t
        state[head_w.replace("weight", key)] = torch.full_like(state[head_w.replace("weight", key)], value)
    edge = tmp_path / "estimator_edge.pt"
    torch.save(ckpt, edge)
    log = tmp_path / "log.parquet"
    base_log.to_parquet(log)
    assert main(_estimate(log, "--method", "lstm", "--model", str(edge), "--json")) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["reliable_windows"] > 0 and abs(summary["final_mass_kg"] - 10800.0) < 1.0
    assert summary["final_reliable"] is False and "edge of the network's training range" in summary["note"]


def test_out_replaces_atomically_keeping_permissions_and_links(tmp_path, base_log):
    import os
    import stat

    log = tmp_path / "log.parquet"
    base_log.to_parquet(log)
    private = tmp_path / "private.csv"
    private.write_text("old\n")
    os.chmod(private, 0o600)
    assert main(_estimate(log, "--method", "rls", "--out", str(private))) == 0
    assert stat.S_IMODE(private.stat().st_mode) == 0o600 and private.read_text().startswith("t_s,mass_kg")
    target = tmp_path / "target.csv"
    target.write_text("old\n")
    link = tmp_path / "link.csv"
    link.symlink_to(target)
    assert main(_estimate(log, "--method", "rls", "--out", str(link))) == 0
    assert link.is_symlink() and target.read_text().startswith("t_s,mass_kg")
    fresh = tmp_path / "fresh.csv"
    assert main(_estimate(log, "--method", "rls", "--out", str(fresh))) == 0
    assert stat.S_IMODE(fresh.stat().st_mode) == 0o644


def test_the_rls_path_and_the_settings_checks_do_not_load_torch(tmp_path, base_log):
    # PyTorch takes 1.5-3 s to import here: the CLI's model-free method and `compose-params` must not pay it
    import subprocess
    import sys

    log = tmp_path / "log.parquet"
    base_log.to_parquet(log, index=False)
    code = (
        "import sys\n"
        "from hdvmass.cli import main\n"
        f"assert main(['estimate', {str(log)!r}, '--vehicle', 'truck', '--method', 'rls', "
        f"'--out', {str(tmp_path / 'est.parquet')!r}]) == 0\n"
        f"assert main(['compose-params', '--out', {str(tmp_path / 'params.yaml')!r}]) == 0\n"
        "print('torch' in sys.modules)\n"
    )
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert run.stdout.strip().splitlines()[-1] == "False", run.stdout + run.stderr
    assert (tmp_path / "est.parquet").is_file() and (tmp_path / "params.yaml").is_file()


def test_a_reader_that_goes_away_is_not_an_error(tmp_path, base_log):
    # `hdvmass estimate ... | head -1`: the summary has nowhere to go, the per-sample file is still written
    import subprocess
    import sys

    log = tmp_path / "log.parquet"
    base_log.to_parquet(log, index=False)
    out = tmp_path / "est.parquet"
    proc = subprocess.Popen([sys.executable, "-m", "hdvmass.cli", "estimate", str(log), "--vehicle", "truck",
                             "--method", "rls", "--out", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    proc.stdout.close()  # the reader is gone before the command prints
    err = proc.stderr.read().decode()
    assert proc.wait() == 1
    assert err == "", err
    assert len(pd.read_parquet(out)) == len(base_log)
