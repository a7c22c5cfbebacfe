"""Mass estimators N1-N4 and bus (thesis chapter 5): configs, data, the stage, sweeps and their MLflow runs.

Everything runs on small synthetic prepared tables made here, so the
module stays fast and independent of `dvc repro`.
"""

import copy
import functools
import json
import os
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
import torch
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf, open_dict

from hdvmass.config import CONF_DIR, REPO_ROOT, compose_params
from hdvmass.errors import ConfigError
from hdvmass.io.parquet import write_dataset
from hdvmass.learning.checkpoint import load_checkpoint
from hdvmass.learning.estimator_config import estimator_specs, spec_from_block
from hdvmass.learning.estimator_data import (
    estimator_arrays,
    normalisers_from_stats,
    predict_mass_kg,
    rewindow,
)
from hdvmass.learning.estimator_eval import truck_test_errors
from hdvmass.learning.models import EstimatorNet, parameter_count_thesis, parameter_count_torch
from hdvmass.learning.sweep_rows import apply_row, scaled_drop_period

RATE_HZ = 2.0  # synthetic tables: a few steps per window keep the trainings instant


@pytest.fixture(autouse=True)
def _restore_torch_threads():
    before = torch.get_num_threads()
    yield
    torch.set_num_threads(before)


# ---------------------------------------------------------------------------
# Synthetic prepared data
# ---------------------------------------------------------------------------


def fake_windows(features, n_windows, n_steps, masses_kg, splits, seed, segments=None):
    """A prepared long table: the acceleration falls with the mass (a = F / m) so there is something to learn."""
    rng = np.random.default_rng(seed)
    rows = []
    for w in range(n_windows):
        m = masses_kg[w % len(masses_kg)]
        force = rng.uniform(2000.0, 8000.0)
        row = {
            "window_id": np.full(n_steps, w),
            "step": np.arange(n_steps),
            "scenario_id": np.full(n_steps, w // 2),
            "mass_kg": np.full(n_steps, float(m)),
            "t_s": np.arange(n_steps) / RATE_HZ,
            "split": np.full(n_steps, splits[w % len(splits)]),
        }
        for f in features:
            row[f] = rng.normal(0.0, 1.0, n_steps).astype(np.float32)
        row["engine_torque_nm"] = np.full(n_steps, force / 10.0, dtype=np.float32)
        row["accel_mps2"] = (force / m + 0.01 * rng.standard_normal(n_steps)).astype(np.float32)
        if segments is not None:
            row["segment"] = np.full(n_steps, segments[w % len(segments)])
        rows.append(pd.DataFrame(row))
    return pd.concat(rows, ignore_index=True)


def write_prepared(root, name, df, features):
    write_dataset(root / f"{name}.parquet", [df], {"sample_rate_hz": RATE_HZ, "features": list(features)})
    train = df[df["split"] == "train"]
    if len(train):
        stats = {c: [float(train[c].min()), float(train[c].max())] for c in [*features, "mass_kg"]}
        (root / f"{name}.norm.json").write_text(json.dumps(stats))


@functools.lru_cache(maxsize=None)
def _composed(*overrides):
    # a Hydra composition takes a second or more: once per set of overrides
    return compose_params(list(overrides))


def tiny_params(**train_overrides):
    """The smoke profile at the synthetic rate, 2 epochs, in-process."""
    p = copy.deepcopy(_composed("profile=smoke", f"preprocess.truck.rate_hz={RATE_HZ}",
                                f"preprocess.bus.rate_hz={RATE_HZ}"))
    te = p["train_estimator"]
    te.update(n_jobs=1, progress=False, seed=3)
    for block, seq in (("truck", 5), ("bus", 10)):
        te[block].update(sequence_s=seq, hidden_units=4, max_epochs=2, patience_epochs=None, batch_size=16)
        te[block].update(train_overrides)
    return p


@pytest.fixture(scope="module")
def prepared(tmp_path_factory):
    root = tmp_path_factory.mktemp("prepared")
    p = tiny_params()
    truck_f, bus_f = p["preprocess"]["truck"]["features"], p["preprocess"]["bus"]["features"]
    for i in p["datasets"]["estimator"]["ranges_t"]:
        masses = np.linspace(6800, 6800 + 1000 * i, 5)
        write_prepared(root, f"estimator_R{i}", fake_windows(truck_f, 40, 10, masses, ["train"] * 4 + ["val"], i),
                       truck_f)
    # bus: 20 s windows (40 steps at 2 Hz), cut to 10 s by the stage
    write_prepared(root, "bus_train", fake_windows(bus_f, 30, 40, [14000, 16000, 18000], ["train"] * 2 + ["val"], 9),
                   bus_f)
    write_prepared(root, "bus_test", fake_windows(bus_f, 6, 40, [15250, 16750], ["test"], 10), bus_f)
    write_prepared(root, "truck_test", fake_windows(truck_f, 36, 10, [6800, 8800, 10800], ["test"], 11,
                                                    segments=[1, 1, 1, 2, 2, 2, 3, 3, 3, 4, 4, 4, 5, 5, 5, 6, 6, 6]),
                   truck_f)
    return root


@pytest.fixture(scope="module")
def mlflow_store(tmp_path_factory):
    """One SQLite store for the module (its schema takes seconds to create); cwd holds ./mlruns."""
    root = tmp_path_factory.mktemp("mlflow")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("MLFLOW_TRACKING_URI", f"sqlite:///{root / 'mlflow.db'}")
        mp.chdir(root)
        from hdvmass.io.tracking import ensure_database

        ensure_database()
        yield root


# ---------------------------------------------------------------------------
# Configuration and parameter counts (thesis 2.2.9)
# ---------------------------------------------------------------------------


def test_composed_networks_follow_table_5_1_and_the_thesis_counts():
    specs = {s.name: s for s in estimator_specs(_composed())}
    assert list(specs) == ["N1", "N2", "N3", "N4", "bus"]
    for name in ("N1", "N2", "N3", "N4"):
        s = specs[name]
        # table 5.1: 2 x 16 LSTM, dropout 50 %, Adam 0.0025, gradient threshold 1; 5 inputs (thesis 5.1)
        assert (s.net.cell, s.net.n_layers, s.net.hidden_units, s.net.dropout) == ("lstm", 2, 16, 0.5)
        assert (s.train.optimiser, s.train.lr_initial, s.train.grad_clip_norm) == ("adam", 0.0025, 1.0)
        assert s.dataset == f"estimator_R{name[1]}" and s.vehicle == "truck" and s.net.n_inputs == 5
        # 4*16*(5+16+1) + 4*16*(16+16+1) + 2*16 (layer norm) + 17 (dense)
        assert parameter_count_thesis(s.net) == 1408 + 2112 + 32 + 17 == 3569
    bus = specs["bus"]
    # thesis 5.5/5.6: 2 x 15 LSTM with 7 inputs has 3286 parameters
    assert (bus.net.hidden_units, bus.net.n_inputs, bus.vehicle) == (15, 7, "city_bus")
    assert parameter_count_thesis(bus.net) == 3286
    for s in specs.values():
        # PyTorch's second bias vector per gate (b_hh): 4 n per LSTM layer
        assert parameter_count_torch(EstimatorNet(s.net)) == parameter_count_thesis(s.net) + 2 * 4 * s.net.hidden_units
        # conf/config.yaml: the trucks at 5 Hz (preprocess.truck.rate_hz), the bus at 10 Hz
        assert s.rate_hz == (10 if s.vehicle == "city_bus" else 5) and s.train.n_threads == 1


def test_profiles_pick_their_networks_and_smoke_trains_in_seconds():
    smoke = _composed("profile=smoke")
    assert [s.name for s in estimator_specs(smoke)] == ["N1", "N2", "N3", "N4", "bus"]
    only_r1 = _composed("profile=smoke", "datasets.estimator.ranges_t=[1]")
    assert [s.name for s in estimator_specs(only_r1)] == ["N1", "bus"]
    assert all(s.train.max_epochs <= 3 for s in estimator_specs(smoke))
    only_bus = _composed("train_estimator.networks=[bus]")
    assert [s.name for s in estimator_specs(only_bus)] == ["bus"]


def test_bad_settings_are_refused_with_their_key():
    p = _composed()
    bad = copy.deepcopy(p)
    bad["train_estimator"]["bus"]["celll"] = "gru"
    with pytest.raises(ConfigError, match=r"train_estimator.bus.*celll"):
        estimator_specs(bad)
    bad = copy.deepcopy(p)
    bad["train_estimator"]["truck"]["cell"] = "rnn"
    with pytest.raises(ConfigError, match=r"train_estimator.truck.*cell"):
        estimator_specs(bad)
    bad = copy.deepcopy(p)
    bad["train_estimator"]["networks"] = ["N7"]
    with pytest.raises(ConfigError, match="N7"):
        estimator_specs(bad)


# ---------------------------------------------------------------------------
# Arrays
# ---------------------------------------------------------------------------


def test_rewindow_cuts_consecutive_windows_and_keeps_the_parent():
    x = np.arange(2 * 8 * 3, dtype=float).reshape(2, 8, 3)
    y, parent = rewindow(x, 4)
    assert y.shape == (4, 4, 3) and list(parent) == [0, 0, 1, 1]
    np.testing.assert_array_equal(np.concatenate([y[0], y[1]]), x[0])  # no overlap, no gap
    np.testing.assert_array_equal(rewindow(x, 8)[0], x)
    with pytest.raises(ConfigError, match="does not divide"):
        rewindow(x, 3)


def test_arrays_keep_splits_and_scale_on_training_ranges():
    stats = {"a": [0.0, 2.0], "mass_kg": [14000.0, 18000.0]}
    xn, yn = normalisers_from_stats(stats, ["a"], scaling="minmax")
    x = np.ones((3, 4, 1))
    arr = estimator_arrays(x, np.array([14000.0, 18000.0, 16000.0]), np.array(["train", "val", "train"]), 2, xn, yn)
    assert arr.x_train.shape == (4, 2, 1) and arr.x_val.shape == (2, 2, 1)
    np.testing.assert_allclose(arr.x_train, 0.5)
    # [-1, 1]: min -> -1, middle -> 0, max -> 1, and back
    sym, _ = normalisers_from_stats(stats, ["a"], scaling="minmax_symmetric")
    np.testing.assert_allclose(sym.transform(np.array([[0.0], [1.0], [2.0]])), [[-1.0], [0.0], [1.0]])
    np.testing.assert_allclose(sym.inverse(np.array([[-1.0], [1.0]])), [[0.0], [2.0]])
    # standard: zero mean, unit variance on the training samples
    x_tr = np.random.default_rng(0).normal(3.0, 2.0, (50, 7, 1))
    std, _ = normalisers_from_stats(stats, ["a"], scaling="standard", x_train=x_tr)
    z = std.transform(x_tr)
    assert abs(z.mean()) < 1e-9 and abs(z.std() - 1.0) < 1e-9
    np.testing.assert_allclose(arr.y_train, [0.0, 0.0, 0.5, 0.5])
    np.testing.assert_allclose(arr.mass_val_kg, [18000.0, 18000.0])


def test_truck_test_errors_per_segment_within_the_range():
    m = np.array([6800.0, 7800.0, 6800.0, 7800.0, 9000.0])
    m_hat = m * np.array([1.01, 0.98, 1.10, 1.00, 2.0])
    res = truck_test_errors(m, m_hat, np.array([1, 1, 5, 5, 1]), (6800.0, 7800.0))
    assert res["masses_kg"] == [6800.0, 7800.0]  # 9 t is outside R1
    assert res["segments"]["T1"]["max_ape_pct"] == pytest.approx(2.0)
    assert res["segments"]["T1"]["mean_ape_pct"] == pytest.approx(1.5)
    assert res["segments"]["T5"]["mean_ape_pct"] == pytest.approx(5.0)
    assert res["T1_T4_max_ape_pct"] == pytest.approx(2.0)


# ---------------------------------------------------------------------------
# The stage
# ---------------------------------------------------------------------------


def test_same_seed_same_weights(prepared):
    from hdvmass.io.train_estimator import train_network

    p = tiny_params()
    p["train_estimator"]["networks"] = ["N1"]
    (spec,) = estimator_specs(p)
    states = []
    for _ in range(2):
        train_network(spec, prepared, prepared / "same_seed.pt", tracking=None, log_every_epochs=0)
        ckpt = load_checkpoint(prepared / "same_seed.pt", expected_kind="estimator", expected_vehicle="truck")
        states.append(ckpt.model.state_dict())
    for k in states[0]:
        assert torch.equal(states[0][k], states[1][k]), k


@pytest.fixture(scope="module")
def stage_run(prepared, mlflow_store):
    from hdvmass.io.train_estimator import train_all

    out = mlflow_store / "stage"
    report = train_all(tiny_params(), prepared, out / "models", out / "train_estimator.json")
    return out, report


def test_stage_writes_checkpoints_that_return_kg(stage_run, prepared):
    from hdvmass.io.train_estimator import load_estimator_data

    out, report = stage_run
    assert json.loads((out / "train_estimator.json").read_text()) == json.loads(json.dumps(report))
    assert sorted(p.name for p in (out / "models").iterdir()) == [f"estimator_N{i}.pt" for i in range(1, 5)] + [
        "estimator_bus.pt"]
    for name, r in report["networks"].items():
        for key in ("train_mape_pct", "val_mape_pct", "best_epoch", "epochs_run", "wall_s",
                    "parameter_count_thesis", "parameter_count_torch"):
            assert key in r, (name, key)
        assert r["epochs_run"] == 2 and 1 <= r["best_epoch"] <= 2
    assert report["networks"]["bus"]["n_steps"] == 20  # 20 s prepared windows cut to 10 s
    # the truck networks carry a window std calibrated on simulated logs; the sensor reads it, the bus has none
    from hdvmass.sensor.batch import LearnedSettings

    for name in ("N1", "bus"):
        settings = LearnedSettings.from_checkpoint(load_checkpoint(
            out / "models" / f"estimator_{name}.pt", expected_kind="estimator",
            expected_vehicle="truck" if name == "N1" else "city_bus"))
        assert (settings.std_model is not None) == (name == "N1")
    n1 = report["networks"]["N1"]
    assert n1["std_model"]["n_fit"] + n1["std_model"]["n_conformal"] == n1["calibration_n_reliable_windows"]
    assert "std_model" not in report["networks"]["bus"]
    ckpt = load_checkpoint(out / "models" / "estimator_bus.pt", expected_kind="estimator", expected_vehicle="city_bus")
    data = load_estimator_data(prepared / "bus_test.parquet", ckpt.feature_names)
    m_hat = predict_mass_kg(ckpt, rewindow(data.x, 20)[0])
    assert m_hat.shape == (12,)
    # the label scaler maps the network's output back to kg around the training range 14-18 t
    assert np.all((m_hat > 8000.0) & (m_hat < 24000.0))


def test_calibration_settings_are_checked_before_training():
    from hdvmass.io.train_estimator import calibration_jobs

    p = tiny_params()
    specs = estimator_specs(p)
    assert sorted(calibration_jobs(p, specs)) == ["N1", "N2", "N3", "N4"]  # the bus is not calibrated
    p["train_estimator"]["calibration"]["duration_s"] = 2.0
    with pytest.raises(ConfigError, match=r"calibration.duration_s = 2 s: network N1 needs logs of at least"):
        calibration_jobs(p, specs)
    p["train_estimator"]["calibration"] = {"n_logs": 10, "logs": 3}
    with pytest.raises(ConfigError, match=r"unknown key\(s\) \['logs'\]"):
        calibration_jobs(p, specs)
    p["train_estimator"]["calibration"] = None
    assert calibration_jobs(p, specs) == {}


def test_stage_runs_are_children_of_one_parent(stage_run):
    from mlflow import MlflowClient

    _, report = stage_run
    client = MlflowClient()
    runs = [client.get_run(r["mlflow_run_id"]) for r in report["networks"].values()]
    parents = {r.data.tags["mlflow.parentRunId"] for r in runs}
    assert len(parents) == 1 and client.get_run(parents.pop()).info.status == "FINISHED"
    bus = client.get_run(report["networks"]["bus"]["mlflow_run_id"])
    assert bus.data.params["net.hidden_units"] == "4" and bus.data.params["sequence_s"] == "10.0"
    assert len(client.get_metric_history(bus.info.run_id, "val_mape_pct")) == 2  # one point per epoch
    final = bus.data.metrics["final_val_mape_pct"]
    assert final == pytest.approx(report["networks"]["bus"]["val_mape_pct"])
    assert [a.path for a in client.list_artifacts(bus.info.run_id, "model")] == ["model/estimator_bus.pt"]


def test_test_set_errors_from_checkpoints(stage_run, prepared):
    from hdvmass.io.train_estimator import estimator_test_errors, format_test_errors

    out, _ = stage_run
    errors = estimator_test_errors(out / "models", prepared)
    assert errors["N1"]["masses_kg"] == [6800.0]  # only the 6.8 t load lies in R1 of the synthetic test set
    assert set(errors["N4"]["segments"]) == {f"T{j}" for j in range(1, 7)}
    assert errors["bus"]["n_windows"] == 12
    assert "T1-T4 max" in format_test_errors(errors)


# ---------------------------------------------------------------------------
# Sweeps
# ---------------------------------------------------------------------------


def _compose_app(overrides):
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        return compose(config_name="estimator_sweep", overrides=overrides, return_hydra_config=True)


@pytest.mark.parametrize(("table", "n_rows", "cell"), [("table_5_3", 17, "lstm"), ("table_5_4", 12, "gru")])
def test_table_sweeps_compose_and_every_row_is_a_valid_network(table, n_rows, cell):
    cfg = _compose_app([f"+sweep={table}"])
    assert cfg.hydra.launcher._target_.endswith("JoblibLauncher") and cfg.hydra.launcher.n_jobs == 2
    assert cfg.hydra.sweeper.params["sweep.row"] == f"range(0,{n_rows})"
    assert "${hydra:" not in OmegaConf.to_yaml(cfg.sweep)
    with open_dict(cfg):
        del cfg["hydra"]  # its job fields exist only inside a running job
    p = OmegaConf.to_container(cfg, resolve=True)
    rows = p["sweep"]["rows"]
    assert len(rows) == n_rows and {r["cell"] for r in rows} == {cell}
    bus = p["train_estimator"]["bus"]
    feats = p["preprocess"]["bus"]["features"]
    for row in rows:
        spec = spec_from_block("bus", "city_bus", "bus_train", feats, apply_row(bus, row), p["train_estimator"], "row")
        assert spec.sequence_s in (5.0, 10.0, 20.0) and spec.net.hidden_units == row["hidden_units"]
    if table == "table_5_4":
        # thesis 5.6 quotes 4170 for the 2 x 20 GRU; the 2.2.9 formula with layer norm and dense gives 4201
        g20 = spec_from_block("bus", "city_bus", "bus_train", feats, apply_row(bus, rows[1]), p["train_estimator"], "r")
        assert parameter_count_thesis(g20.net) == 4201


def test_cell_seed_sweep_pairs_cells_of_about_equal_size_over_seeds():
    cfg = _compose_app(["+sweep=cell_seeds"])
    assert cfg.hydra.sweeper.params["train_estimator.seed"] == "101,102,103"
    with open_dict(cfg):
        del cfg["hydra"]
    p = OmegaConf.to_container(cfg, resolve=True)
    bus, feats = p["train_estimator"]["bus"], p["preprocess"]["bus"]["features"]
    lstm, gru = (spec_from_block("bus", "city_bus", "bus_train", feats, apply_row(bus, r), p["train_estimator"], "r")
                 for r in p["sweep"]["rows"])
    assert (lstm.net.cell, gru.net.cell) == ("lstm", "gru")
    n_lstm, n_gru = parameter_count_thesis(lstm.net), parameter_count_thesis(gru.net)
    assert (n_lstm, n_gru) == (3286, 3457) and abs(n_gru - n_lstm) / n_lstm < 0.06  # "equal parameters"


def test_drop_periods_keep_the_thesis_fraction_of_training():
    # 0.95 every 500 of 20000 iterations -> every 5 of 200 epochs: 40 drops either way
    assert scaled_drop_period(500, 200) == 5
    assert scaled_drop_period(100, 150) == 1  # never below one epoch
    assert apply_row({"max_epochs": 200, "cell": "lstm"}, {"cell": "gru", "drop_period_thesis_iterations": 1000})[
        "lr_drop_period_epochs"] == 10


def test_slurm_launcher_composes():
    cfg = _compose_app(["+sweep=table_5_3", "hydra/launcher=slurm", "hydra.launcher.partition=cpu"])
    launcher = cfg.hydra.launcher
    assert launcher._target_ == "hydra_plugins.hydra_submitit_launcher.submitit_launcher.SlurmLauncher"
    assert (launcher.partition, launcher.cpus_per_task, launcher.timeout_min) == ("cpu", 2, 60)


def test_multirun_is_one_parent_with_a_child_per_job(prepared, mlflow_store):
    from hdvmass.io.sweep import format_sweep_table, sweep_table

    env = {**os.environ, "MLFLOW_TRACKING_URI": f"sqlite:///{mlflow_store / 'mlflow.db'}"}
    env.pop("HDVMASS_SWEEP_PARENT_RUN_ID", None)
    cmd = [sys.executable, "-m", "hdvmass.sweep", "-m", "+sweep=table_5_3", "hydra/launcher=basic",
           "sweep.name=pytest_5_3", "sweep.row=5,6", f"sweep.prepared={prepared}",
           f"hydra.sweep.dir={mlflow_store / 'multirun'}", "profile=smoke",
           f"preprocess.bus.rate_hz={RATE_HZ}", "train_estimator.bus.max_epochs=1",
           "train_estimator.bus.batch_size=16", "train_estimator.progress=false"]
    proc = subprocess.run(cmd, cwd=mlflow_store, env=env, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-3000:]
    parent, rows = sweep_table("pytest_5_3", "estimator_sweep")
    assert parent.info.status == "FINISHED"
    assert [r["row"] for r in rows] == ["5", "6"] and [r["cells per layer"] for r in rows] == ["15", "14"]
    assert [r["thesis validation error [%]"] for r in rows] == ["2", "7"]
    assert all(r["validation error [%]"] and r["status"] == "FINISHED" for r in rows)
    table = format_sweep_table(rows)
    assert "| row |" in table and "validation error [%]" in table
    assert (mlflow_store / "multirun" / "0" / "estimator_bus.pt").exists()


def test_cli_sweep_table_names_a_missing_parent(mlflow_store, capsys):
    from hdvmass.cli import main

    assert main(["sweep-table", "--parent", "no_such_sweep", "--experiment", "estimator_sweep"]) == 2
    assert "no_such_sweep" in capsys.readouterr().err


def test_dvc_stage_lists_its_paths():
    import yaml

    stage = yaml.safe_load((REPO_ROOT / "dvc.yaml").read_text())["stages"]["train_estimator"]
    assert "src/hdvmass/learning/train.py" in stage["deps"] and "data/prepared" in stage["deps"]
    assert "train_estimator" in stage["params"] and "models/estimators" in stage["outs"]
    assert stage["metrics"] == [{"reports/train_estimator.json": {"cache": False}}]


def test_sweep_callback_survives_pickling_to_the_workers():
    import pickle

    from hdvmass.io.sweep import MlflowSweepCallback

    # the joblib and submitit launchers pickle the Hydra context, callbacks included
    cb = MlflowSweepCallback()
    cb._context = (x for x in range(2))  # an open run's context manager is a generator
    clone = pickle.loads(pickle.dumps(cb))
    assert clone._context is None and cb._context is not None


def test_a_sequence_that_does_not_divide_the_windows_names_the_key(prepared):
    from hdvmass.io.train_estimator import train_network

    p = tiny_params()
    p["train_estimator"]["networks"] = ["bus"]
    p["train_estimator"]["bus"]["sequence_s"] = 7  # 14 steps into windows of 40
    (spec,) = estimator_specs(p)
    with pytest.raises(ConfigError, match=r"train_estimator.bus.sequence_s = 7 s.*does not divide"):
        train_network(spec, prepared, None, tracking=None)
    p["train_estimator"]["bus"]["sequence_s"] = 10
    p["train_estimator"]["bus"]["rate_hz"] = 10  # the synthetic data is at 2 Hz
    (spec,) = estimator_specs(p)
    with pytest.raises(ConfigError, match=r"train_estimator.bus.rate_hz = 10.*2 Hz"):
        train_network(spec, prepared, None, tracking=None)


def test_a_run_of_some_networks_keeps_the_others_figures():
    """train_estimator.networks=[N1] run by hand: the report keeps N2-N4 and the bus where their checkpoints
    are still there and the previous report is of the same profile; it never keeps a network it retrained,
    one whose checkpoint is gone (dvc repro removes the stage's outputs first), or another profile's."""
    from hdvmass.io.train_estimator import merge_report

    previous = {"profile": "thesis", "trained": ["N1", "N2", "bus"],
                "networks": {"N1": {"val_mape_pct": 2.0}, "N2": {"val_mape_pct": 3.0}, "bus": {"val_mape_pct": 4.0}}}
    run = {"profile": "thesis", "trained": ["N1"], "networks": {"N1": {"val_mape_pct": 1.5}}}
    merged = merge_report(previous, run, kept=lambda name: True)
    assert merged["networks"] == {"N1": {"val_mape_pct": 1.5}, "N2": {"val_mape_pct": 3.0}, "bus": {"val_mape_pct": 4.0}}
    assert list(merged["networks"]) == ["N1", "N2", "bus"] and merged["trained"] == ["N1"]
    assert merge_report(previous, run, kept=lambda name: name != "N2")["networks"].keys() == {"N1", "bus"}
    assert merge_report({**previous, "profile": "quick"}, run, kept=lambda name: True) == run
    assert merge_report(None, run, kept=lambda name: True) == run
    # the order is training order however the runs came: N<i> ascending (N10 after N2), then the bus
    later = {"profile": "thesis", "trained": ["N10", "bus"], "networks": {"bus": {}, "N10": {}}}
    assert list(merge_report(previous, later, kept=lambda name: True)["networks"]) == ["N1", "N2", "N10", "bus"]
