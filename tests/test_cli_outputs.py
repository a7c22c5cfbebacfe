"""The pipeline-side commands refuse a wrong store, file or output path in one line, and create nothing."""

import pytest

from hdvmass.cli import main


def test_sweep_table_without_a_store_creates_none(tmp_path, monkeypatch, capsys):
    # MLflow would create an empty sqlite store in the current folder and report "no parent run"
    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("MLFLOW_TRACKING_URI", raising=False)
    assert main(["sweep-table", "--parent", "table_5_3"]) == 2
    err = capsys.readouterr().err
    assert "no MLflow store at sqlite:///mlflow.db" in err and "run from the repository root" in err
    assert list(tmp_path.iterdir()) == []
    monkeypatch.setenv("MLFLOW_TRACKING_URI", "bogus://x")
    assert main(["sweep-table", "--parent", "table_5_3"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: MLflow store bogus://x:") and len(err.splitlines()) == 1


@pytest.mark.parametrize("content", [b"", b"not a checkpoint"])
def test_estimator_test_on_a_broken_checkpoint_is_one_line(tmp_path, capsys, content):
    (tmp_path / "estimator_N1.pt").write_bytes(content)
    assert main(["estimator-test", "--models", str(tmp_path), "--prepared", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"error: {tmp_path / 'estimator_N1.pt'}: ") and len(err.splitlines()) == 1
    assert "weights_only" not in err


def test_text_outputs_refuse_a_folder(tmp_path, capsys):
    assert main(["realism", "--out", str(tmp_path)]) == 2
    assert f"--out {tmp_path}: is a folder; expected a file path" in capsys.readouterr().err


def test_a_sweep_without_prepared_data_creates_no_store_run_or_folder(tmp_path):
    import os
    import subprocess
    import sys

    # from a folder without data/prepared every job would fail after the store and the parent were made
    env = {k: v for k, v in os.environ.items() if k not in ("MLFLOW_TRACKING_URI", "HDVMASS_SWEEP_PARENT_RUN_ID")}
    cmd = [sys.executable, "-m", "hdvmass.sweep", "-m", "+sweep=table_5_3", "hydra/launcher=basic", "sweep.row=5,6"]
    proc = subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stderr[-2000:]
    err = proc.stderr.strip()
    assert err == (f"error: sweep.prepared = 'data/prepared': no such folder; expected the prepared datasets "
                   f"(`dvc repro preprocess`), relative to the folder the sweep runs in ({tmp_path})")
    assert list(tmp_path.iterdir()) == []
