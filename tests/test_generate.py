"""The generate stage: Parquet tables with the schema, provenance, and seeded noise."""

import hashlib
import re
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
import yaml

from hdvmass.config import REPO_ROOT, compose_params, generate_config
from hdvmass.errors import run_user_command
from hdvmass.io.generate import generate_all
from hdvmass.io.parquet import read_dataset, scenario_table

SCHEMA = ["scenario_id", "t_s", "speed_mps", "accel_mps2", "engine_torque_nm", "engine_speed_rpm", "pedal_pct",
          "brake_pct", "gear", "clutch_engaged", "grade_rad", "elevation_m", "wind_mps", "mass_kg"]
ONLY = ["supervisor", "bus_test", "estimator_R1"]


def smoke(seed=None):
    p = compose_params(["profile=smoke"])
    p["sim"]["n_jobs"] = 1
    p["datasets"]["supervisor"]["duration_s"] = 120
    if seed is not None:
        p["seed"] = seed
    return p


@pytest.fixture(scope="module")
def generated(tmp_path_factory):
    out = tmp_path_factory.mktemp("raw")
    generate_all(generate_config(smoke()), out, only=ONLY)
    return out


def test_tables_have_the_schema_and_provenance(generated):
    for name in ONLY:
        df, meta = read_dataset(generated / f"{name}.parquet")
        assert list(df.columns[: len(SCHEMA)]) == SCHEMA
        assert any(c.startswith("true_") for c in df.columns)
        assert meta["dataset"] == name and meta["seed"] == smoke()["seed"]
        assert meta["vehicle"]["name"] in ("truck", "city_bus")
        sc = scenario_table(meta)
        assert sorted(df["scenario_id"].unique()) == list(sc["scenario_id"])
        assert {"mass_kg", "torque_gain_error", "split", "duration_s"} <= set(sc.columns)
        # samples at the dataset's rate, time monotonic inside every run
        rate = meta["sample_rate_hz"]
        for _, g in df.groupby("scenario_id"):
            np.testing.assert_allclose(np.diff(g["t_s"].to_numpy()), 1.0 / rate, rtol=1e-9)
        assert np.isfinite(df.select_dtypes("number").to_numpy()).all()
    bus, meta = read_dataset(generated / "bus_test.parquet")
    assert meta["sample_rate_hz"] == 20 and bus["gear"].max() > 1 and (~bus["clutch_engaged"]).any()
    sup, _ = read_dataset(generated / "supervisor.parquet")
    v_kph = sup["true_speed_mps"] * 3.6
    assert v_kph.min() > 57 and v_kph.max() < 97  # held in the 60-95 km/h band
    assert (sup["gear"] == 8).all() and sup["brake_pct"].max() == 0


def test_same_seed_same_tables_other_seed_other_noise(generated, tmp_path):
    generate_all(generate_config(smoke()), tmp_path / "a", only=["supervisor"])
    generate_all(generate_config(smoke(seed=7)), tmp_path / "b", only=["supervisor"])
    first, _ = read_dataset(generated / "supervisor.parquet")
    again, _ = read_dataset(tmp_path / "a" / "supervisor.parquet")
    other, _ = read_dataset(tmp_path / "b" / "supervisor.parquet")
    pd.testing.assert_frame_equal(first, again)
    assert (first["accel_mps2"] != other["accel_mps2"]).mean() > 0.9
    assert not np.allclose(first["true_speed_mps"], other["true_speed_mps"])


def test_ecu_torque_error_is_drawn_per_run_and_stored(generated):
    df, meta = read_dataset(generated / "estimator_R1.parquet")
    sc = scenario_table(meta).set_index("scenario_id")
    assert sc["torque_gain_error"].std() > 0.005
    # the reported torque is (1 + g) T + offset, plus quantisation/noise/delay: check the gain per run
    for sid, g in list(df.groupby("scenario_id"))[:20]:
        t_true = g["true_engine_torque_nm"].to_numpy()[10:]
        t_rep = g["engine_torque_nm"].to_numpy()[10:]
        if np.ptp(t_true) < 200:
            continue
        gain = np.polyfit(np.roll(t_true, 5)[10:], t_rep[10:], 1)[0] - 1.0
        assert gain == pytest.approx(sc.loc[sid, "torque_gain_error"], abs=0.01)


def test_bad_config_stops_before_work_and_keeps_existing_data(generated, tmp_path):
    good = generated / "supervisor.parquet"
    digest = hashlib.sha256(good.read_bytes()).hexdigest()
    bad = smoke()
    bad["datasets"]["estimator"]["gear"] = 9
    params = tmp_path / "params.yaml"
    params.write_text(yaml.safe_dump(bad))
    res = subprocess.run([sys.executable, str(REPO_ROOT / "stages" / "generate.py"), "--params", str(params),
                          "--out", str(generated)], capture_output=True, text=True)
    assert res.returncode == 2
    assert "datasets.estimator.gear = 9" in res.stderr and "Traceback" not in res.stderr
    assert hashlib.sha256(good.read_bytes()).hexdigest() == digest
    assert not list(generated.glob(".*.tmp"))


def test_an_output_folder_under_a_file_is_one_error_line_and_the_file_is_kept(tmp_path):
    blocker = tmp_path / "data"
    blocker.write_text("not a folder\n")
    res = subprocess.run([sys.executable, str(REPO_ROOT / "stages" / "generate.py"), "--out",
                          str(blocker / "raw"), "--only", "supervisor"], capture_output=True, text=True)
    assert res.returncode == 1, res.stderr
    assert res.stderr == f"error: Not a directory: '{blocker / 'raw'}'\n"
    assert blocker.read_text() == "not a folder\n"


def test_a_failure_on_a_later_dataset_leaves_every_file_as_it_was(tmp_path, monkeypatch, capsys):
    """generate puts its datasets in place together: a disk that fills up while the second file is written
    leaves the first one staged, not in place, so both targets keep their previous content and no staged or
    temporary file is left behind; the same call with room to write puts both in place."""
    import errno

    import hdvmass.io.generate as io_generate

    only = ["supervisor", "bus_test"]
    cfg = generate_config(smoke())  # n_jobs 1: joblib runs the datasets in this process, in order
    for name in only:
        (tmp_path / f"{name}.parquet").write_text("previous\n")
    real_write = io_generate.write_dataset
    written = []

    def write_until_full(path, *args, **kwargs):
        if written:
            path.write_bytes(b"PAR1 half a file")
            raise OSError(errno.ENOSPC, "No space left on device", str(path))
        written.append(path)
        return real_write(path, *args, **kwargs)

    monkeypatch.setattr(io_generate, "write_dataset", write_until_full)
    with pytest.raises(OSError, match="No space left"):
        generate_all(cfg, tmp_path, only=only)
    assert sorted(f.name for f in tmp_path.iterdir()) == sorted(f"{n}.parquet" for n in only)
    assert all(f.read_text() == "previous\n" for f in tmp_path.iterdir())
    # as the stage reports it: one line naming the file, exit 1, no traceback
    written.clear()
    assert run_user_command(lambda: generate_all(cfg, tmp_path, only=only)) == 1
    err = capsys.readouterr().err   # the progress bars' lines, and the error's
    errors = re.findall(r"error: [^\r\n]*", err)
    assert len(errors) == 1 and errors[0].startswith("error: No space left on device: '") and "bus_test" in errors[0]
    assert "Traceback" not in err
    assert all(f.read_text() == "previous\n" for f in tmp_path.iterdir())
    assert len(written) == 1  # the first dataset was written whole before the disk filled
    monkeypatch.setattr(io_generate, "write_dataset", real_write)
    generate_all(cfg, tmp_path, only=only)
    assert sorted(f.name for f in tmp_path.iterdir()) == sorted(f"{n}.parquet" for n in only)
    assert [read_dataset(tmp_path / f"{n}.parquet")[1]["dataset"] for n in only] == only
