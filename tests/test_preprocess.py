"""preprocess and rls_label stages on smoke data; bad input stops with column and row."""

import json

import numpy as np
import pandas as pd
import pytest

from hdvmass.dataprep.prepare import Criteria
from hdvmass.errors import ConfigError
from hdvmass.dataprep.resample import resample_continuous
from hdvmass.dataprep.validate import validate_log
from hdvmass.errors import DataError
from hdvmass.io.parquet import read_dataset


@pytest.fixture(scope="module")
def pipeline(smoke_pipeline):
    return smoke_pipeline


def test_estimator_windows_split_and_normalisation(pipeline):
    p, root, _ = pipeline
    win, meta = read_dataset(root / "prepared" / "estimator_R1.parquet")
    rate, seq = p["preprocess"]["truck"]["rate_hz"], p["preprocess"]["truck"]["sequence_s"]
    sizes = win.groupby("window_id").size()
    assert (sizes == rate * seq).all()
    spec = p["datasets"]["estimator"]
    per_split = win.groupby("window_id")["split"].first().value_counts()
    assert per_split["val"] == spec["n_validation"]
    stats = json.loads((root / "prepared" / "estimator_R1.norm.json").read_text())
    train = win[win["split"] == "train"]
    for c in p["preprocess"]["truck"]["features"] + ["mass_kg"]:
        assert stats[c] == [pytest.approx(float(train[c].min())), pytest.approx(float(train[c].max()))]
    assert meta["normalisation"] == stats


def test_truck_test_windows_are_t1_to_t6(pipeline):
    p, root, _ = pipeline
    win, _ = read_dataset(root / "prepared" / "truck_test.parquet")
    assert sorted(win["segment"].unique()) == [1, 2, 3, 4, 5, 6]
    spec = p["datasets"]["truck_test"]
    first = win[win["segment"] == 1]
    t0 = spec["window_start_s"] - spec["cycle_start_s"]
    assert first["t_s"].min() == pytest.approx(t0)
    assert win.groupby("window_id").size().eq(10 * p["preprocess"]["truck"]["rate_hz"]).all()


def test_bus_windows(pipeline):
    p, root, _ = pipeline
    win, _ = read_dataset(root / "prepared" / "bus_train.parquet")
    assert set(p["preprocess"]["bus"]["features"]) <= set(win.columns)
    assert set(win["split"]) == {"train", "val"}


def test_rls_label_outputs(pipeline):
    p, root, metrics = pipeline
    lab, _ = read_dataset(root / "labelled" / "supervisor.parquet")
    assert {"mass_hat_kg", "label", "window_id", "split", "usable"} <= set(lab.columns)
    err = np.abs(lab["mass_hat_kg"] - lab["mass_kg"]) / lab["mass_kg"] * 100
    np.testing.assert_array_equal(lab["label"], (err <= p["rls"]["reliable_threshold_pct"]).astype(int))
    assert set(metrics) == {"supervisor", "supervisor_multi", "supervisor_unseen"}
    assert 0.0 <= metrics["supervisor"]["reliable_share"] <= 1.0
    unseen, _ = read_dataset(root / "labelled" / "supervisor_unseen.parquet")
    assert set(unseen["split"]) == {"test"} and not (root / "labelled" / "supervisor_unseen.norm.json").exists()
    assert {"excitation_db", "mass_hat_rate_pct_per_s"} <= set(lab.columns)
    assert json.loads((root / "reports" / "rls_label.json").read_text()) == metrics
    stats = json.loads((root / "labelled" / "supervisor.norm.json").read_text())
    train = lab[lab["split"] == "train"]
    assert stats["mass_hat_kg"] == [pytest.approx(float(train["mass_hat_kg"].min())),
                                    pytest.approx(float(train["mass_hat_kg"].max()))]
    table = (root / "reports" / "rls_variants.md").read_text()
    for v in ("sliding_window", "constant_forgetting", "exponential_resetting", "vahidi"):
        assert f"| {v} |" in table


def test_criteria_select_the_thesis_samples():
    df = pd.DataFrame({"clutch_engaged": [True, True, False, True, True], "gear": [8, 8, 8, 7, 8],
                       "speed_mps": np.array([70, 100, 70, 70, 50]) / 3.6, "brake_pct": [0, 0, 0, 0, 0]})
    assert Criteria().mask(df).tolist() == [True, False, False, False, False]


def test_pedal_criterion_keeps_out_the_released_pedal():
    df = pd.DataFrame({"clutch_engaged": [True] * 3, "gear": [8] * 3, "speed_mps": np.full(3, 70 / 3.6),
                       "brake_pct": [0, 0, 0], "pedal_pct": [0.0, 0.5, 40.0]})
    assert Criteria().mask(df).tolist() == [True, True, True]
    assert Criteria(pedal_applied=True).mask(df).tolist() == [False, True, True]
    with pytest.raises(ConfigError, match="pedal_pct"):
        Criteria(pedal_applied=True).mask(df.drop(columns="pedal_pct"))


def test_resampling_is_anti_aliased():
    # a 30 Hz tone sampled at 100 Hz folds to 0 Hz at 10 Hz without a filter; the filter removes it
    t = np.arange(0, 20, 0.01)
    slow = np.sin(2 * np.pi * 0.2 * t)
    x = slow + 0.5 * np.cos(2 * np.pi * 30 * t)
    y = resample_continuous(x, 100, 10)
    naive = x[::10]
    ref = slow[::10]
    core = slice(10, -10)
    assert np.abs(y[core] - ref[core]).max() < 0.02
    assert np.abs(naive[core] - ref[core]).max() > 0.3


def good_log():
    return pd.DataFrame({"scenario_id": [0] * 5 + [1] * 5, "t_s": [0, .1, .2, .3, .4] * 2,
                         "speed_mps": np.linspace(20, 21, 10), "engine_torque_nm": 300.0})


@pytest.mark.parametrize("mutate, pattern", [
    (lambda d: d.drop(columns="engine_torque_nm"), r"missing column\(s\) \['engine_torque_nm'\]"),
    (lambda d: d.assign(speed_mps=d["speed_mps"].where(d.index != 7)), r"'speed_mps' is nan at row 7"),
    (lambda d: d.assign(t_s=[0, .1, .3, .4, .5] * 2), r"'t_s' jumps 0.200 s at row 2"),
    (lambda d: d.assign(t_s=[0, .1, .2, .1, .4] * 2), r"'t_s' goes back in time at row 3"),
    (lambda d: d.assign(t_s=[0, .1, .1, .3, .4] * 2), r"repeats the time stamp 0.1 s at row 2"),
    (lambda d: d.iloc[:0], r"empty"),
])
def test_bad_logs_name_column_and_row(mutate, pattern):
    validate_log(good_log(), ["speed_mps", "engine_torque_nm"], 10.0)
    with pytest.raises(DataError, match=pattern):
        validate_log(mutate(good_log()), ["speed_mps", "engine_torque_nm"], 10.0)


def test_a_refused_dataset_leaves_every_prepared_file_as_it_was(pipeline, tmp_path):
    """preprocess puts its datasets in place together: a raw file that cannot be read, the last of ten,
    stops the stage with the earlier nine prepared but not yet in place, so every file there stays as it
    was and no staged file is left behind."""
    import shutil

    from hdvmass.io.preprocess import preprocess_all

    p, root, _ = pipeline
    raw, out = tmp_path / "raw", tmp_path / "prepared"
    shutil.copytree(root / "raw", raw)
    (raw / "bus_test.parquet").write_bytes(b"not a parquet file")
    out.mkdir()
    for f in (root / "prepared").iterdir():
        (out / f.name).write_text("previous\n")
    before = sorted(f.name for f in out.iterdir())
    with pytest.raises(DataError, match="bus_test.parquet"):
        preprocess_all(p, raw, out)
    assert sorted(f.name for f in out.iterdir()) == before
    assert all(f.read_text() == "previous\n" for f in out.iterdir())
    # and from the mended raw files, every dataset is written, none staged
    shutil.copy(root / "raw" / "bus_test.parquet", raw / "bus_test.parquet")
    preprocess_all(p, raw, out)
    assert sorted(f.name for f in out.iterdir()) == before
    assert read_dataset(out / "bus_test.parquet")[0].equals(read_dataset(root / "prepared" / "bus_test.parquet")[0])


def test_rls_label_refused_on_a_later_dataset_leaves_its_outputs_as_they_were(pipeline, tmp_path):
    """rls_label stages its labelled datasets and reports: a prepared file that cannot be read, the last
    of three, leaves every earlier output (and the reports) as it was."""
    import shutil

    from hdvmass.io.rls_label import label_all

    p, root, metrics = pipeline
    prepared, out, reports = tmp_path / "prepared", tmp_path / "labelled", tmp_path / "reports"
    shutil.copytree(root / "prepared", prepared)
    (prepared / "supervisor_unseen.parquet").write_bytes(b"PAR1 cut short")
    shutil.copytree(root / "labelled", out)
    reports.mkdir()
    files = [*out.iterdir(), reports / "rls_label.json", reports / "rls_variants.md"]
    for f in files:
        f.write_text("previous\n")
    with pytest.raises(DataError, match="supervisor_unseen.parquet: cannot be read as a Parquet dataset"):
        label_all(p, prepared, out, reports / "rls_label.json", reports / "rls_variants.md")
    assert all(f.read_text() == "previous\n" for f in files)
    assert sorted(f.name for f in [*out.iterdir(), *reports.iterdir()]) == sorted(f.name for f in files)
    shutil.copy(root / "prepared" / "supervisor_unseen.parquet", prepared / "supervisor_unseen.parquet")
    assert label_all(p, prepared, out, reports / "rls_label.json", reports / "rls_variants.md") == metrics
    assert json.loads((reports / "rls_label.json").read_text()) == metrics
