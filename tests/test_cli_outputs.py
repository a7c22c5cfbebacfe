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
