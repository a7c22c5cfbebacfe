"""The whole DVC pipeline on the `smoke` profile, in a temporary copy of the repository.

Checks the metrics file's keys and ranges, that a second `dvc repro` does
nothing, that changing one estimator parameter makes only the stages that
read it stale, and that a run killed during training is completed by the
next `dvc repro` with the results of an uninterrupted run.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]

REQUIRED_KEYS = [
    "supervisor.test_accuracy", "supervisor.test_precision", "supervisor.unseen_mass_precision",
    "supervised_rls.wltc_12t_max_abs_pct_err_reliable", "supervised_rls.wltc_12t_reliable_share",
    "rls.wltc_12t_final_abs_pct_err",
    *[f"estimator.N{i}.{k}" for i in range(1, 5)
      for k in ("t1_t4_max_abs_pct_err", "t1_t4_mean_abs_pct_err", "t5_t6_mean_abs_pct_err")],
    "estimator.bus.val_pct_err", "estimator.bus.test_mean_abs_pct_err",
]


def _flatten(d: dict, prefix: str = "") -> dict[str, object]:
    out: dict[str, object] = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(_flatten(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def _dvc(repo: Path, *args: str, check: bool = True) -> subprocess.CompletedProcess:
    env = {**os.environ, "MLFLOW_TRACKING_URI": f"sqlite:///{repo / 'mlflow.db'}", "DVC_NO_ANALYTICS": "1"}
    res = subprocess.run([sys.executable, "-m", "dvc", *args], cwd=repo, env=env, capture_output=True, text=True)
    if check and res.returncode != 0:
        raise AssertionError(f"dvc {' '.join(args)} failed ({res.returncode}):\n{res.stdout[-3000:]}\n{res.stderr[-3000:]}")
    return res


@pytest.fixture(scope="module")
def smoke_repo(tmp_path_factory) -> Path:
    if shutil.which("git") is None:
        pytest.skip("git is needed for a DVC repository")
    repo = tmp_path_factory.mktemp("repo")
    files = subprocess.run(["git", "ls-files", "--cached", "--others", "--exclude-standard", "-z"], cwd=ROOT,
                           capture_output=True, text=True, check=True).stdout.split("\0")
    for rel in filter(None, files):
        src = ROOT / rel
        if src.is_file() and not rel.startswith(("data/", "models/", "reports/")):
            dst = repo / rel
            dst.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dst)
    subprocess.run(["git", "init", "-q"], cwd=repo, check=True)
    from hdvmass.config import compose_params
    from hdvmass.io.params_file import write_params

    write_params(repo / "params.yaml", compose_params(["profile=smoke"]))
    _dvc(repo, "repro")
    return repo


def test_metrics_have_the_keys_and_ranges(smoke_repo):
    metrics = _flatten(json.loads((smoke_repo / "reports" / "metrics.json").read_text()))
    missing = [k for k in REQUIRED_KEYS if k not in metrics]
    assert not missing, f"metrics.json lacks {missing}"
    for k in REQUIRED_KEYS:
        v = metrics[k]
        if v is None:  # undefined (a precision with no positive prediction) is written as null
            assert k.endswith("precision") or k.endswith("reliable"), k
            continue
        assert isinstance(v, (int, float)) and math.isfinite(v), (k, v)
        if k.startswith("supervisor.") or k.endswith("share"):
            assert 0.0 <= v <= 1.0, (k, v)
        else:
            assert v >= 0.0, (k, v)
    shown = _dvc(smoke_repo, "metrics", "show", "--json").stdout
    assert "estimator" in shown and "t1_t4_max_abs_pct_err" in shown
    comparison = (smoke_repo / "reports" / "thesis_comparison.md").read_text()
    assert "93.35 %" in comparison and "`estimator.N4.t1_t4_max_abs_pct_err`" in comparison
    for name in ("supervisor_thesis_wltc", "estimator_N1_truck_test", "estimator_bus_test", "truck_test_window"):
        assert (smoke_repo / "reports" / "figures" / f"{name}.png").stat().st_size > 10_000


def _refuse_constant(token):
    raise ValueError(f"{token} is not JSON")


def test_every_report_is_strict_json(smoke_repo):
    # NaN / Infinity are bare tokens that strict readers (jq, DVC's metrics diff) refuse
    reports = sorted((smoke_repo / "reports").glob("*.json"))
    assert {"metrics.json", "train_supervisor.json", "train_estimator.json"} <= {p.name for p in reports}
    for path in reports:
        json.loads(path.read_text(), parse_constant=_refuse_constant)


def test_plots_section_files_exist(smoke_repo):
    spec = yaml.safe_load((smoke_repo / "dvc.yaml").read_text())
    for entry in spec["plots"]:
        (plot,) = entry.values()
        for path in plot["y"]:
            assert (smoke_repo / path).is_file(), path
    out = smoke_repo / "plots_html"
    _dvc(smoke_repo, "plots", "show", "-o", str(out))
    html = (out / "index.html").read_text()
    assert html.count("vegaEmbed") >= len(spec["plots"])


def test_second_repro_does_nothing_and_a_param_reruns_only_its_stages(smoke_repo):
    status = _dvc(smoke_repo, "status", "--json").stdout
    assert json.loads(status) == {}
    again = _dvc(smoke_repo, "repro").stdout
    assert "Running stage" not in again
    params_path = smoke_repo / "params.yaml"
    original = params_path.read_text()
    try:
        params = yaml.safe_load(original)
        params["train_estimator"]["truck"]["lr_initial"] = 0.003
        params_path.write_text(yaml.safe_dump(params, sort_keys=False))
        stale = set(json.loads(_dvc(smoke_repo, "status", "--json").stdout))
        assert stale == {"train_estimator"}, stale  # evaluate follows once its model deps change
        out = _dvc(smoke_repo, "repro").stdout
        ran = {line.split("'")[1] for line in out.splitlines() if line.startswith("Running stage")}
        assert ran == {"train_estimator", "evaluate"}, ran
    finally:
        params_path.write_text(original)
    _dvc(smoke_repo, "repro")  # back to the committed parameters (DVC's run cache restores the outputs)
    assert json.loads(_dvc(smoke_repo, "status", "--json").stdout) == {}


def test_killed_during_training_then_repro_equals_uninterrupted(smoke_repo):
    metrics_path = smoke_repo / "reports" / "metrics.json"
    before = json.loads(metrics_path.read_text())
    lock_before = yaml.safe_load((smoke_repo / "dvc.lock").read_text())["stages"]
    env = {**os.environ, "MLFLOW_TRACKING_URI": f"sqlite:///{smoke_repo / 'mlflow.db'}", "DVC_NO_ANALYTICS": "1"}
    # Empty DVC's cache: the next repro cannot check the last good models out again and must train them.
    shutil.rmtree(smoke_repo / ".dvc" / "cache", ignore_errors=True)
    proc = subprocess.Popen([sys.executable, "-m", "dvc", "repro", "--force", "--single-item", "train_estimator"],
                            cwd=smoke_repo,
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            start_new_session=True)
    seen = ""
    t0 = time.monotonic()
    try:
        # wait until the training process has started, then kill the whole process group
        while time.monotonic() - t0 < 120:
            line = proc.stdout.readline()
            if not line:
                break
            seen += line
            if "train_estimator.py" in line:
                time.sleep(4.0)
                break
        os.killpg(proc.pid, signal.SIGKILL)
    finally:
        proc.wait(timeout=60)
    assert proc.returncode != 0, f"dvc finished before it was killed:\n{seen}"
    out = _dvc(smoke_repo, "repro").stdout
    assert "Running stage 'train_estimator'" in out and "Running stage 'evaluate'" in out, out[-2000:]
    assert json.loads(_dvc(smoke_repo, "status", "--json").stdout) == {}
    after = json.loads(metrics_path.read_text())
    assert after == before
    lock_after = yaml.safe_load((smoke_repo / "dvc.lock").read_text())["stages"]
    # the checkpoints hold their training times, so they are new files: evaluate ran again on them
    assert lock_after["evaluate"]["deps"] != lock_before["evaluate"]["deps"]


def _chromium() -> str | None:
    return next((p for p in (shutil.which("chromium"), shutil.which("chromium-browser"),
                             shutil.which("google-chrome")) if p), None)


def _rendered_charts(browser: str, page: Path) -> int:
    """Charts vega drew in ``page``, in headless Chromium with every host name unresolvable (no network)."""
    dom = subprocess.run([browser, "--headless", "--no-sandbox", "--disable-gpu",
                          "--host-resolver-rules=MAP * ~NOTFOUND", "--virtual-time-budget=15000", "--dump-dom",
                          page.as_uri()], capture_output=True, text=True, timeout=180).stdout
    return dom.count('class="marks"')


def test_plots_render_offline_with_the_template(smoke_repo, tmp_path):
    browser = _chromium()
    if browser is None or shutil.which("npm") is None:
        pytest.skip("needs Chromium and npm (README: offline plots check)")
    from hdvmass.io.plots_template import write_template

    template = write_template(tmp_path / "offline.html", tmp_path / "npm")
    n_plots = len(yaml.safe_load((smoke_repo / "dvc.yaml").read_text())["plots"])
    _dvc(smoke_repo, "plots", "show", "--html-template", str(template), "-o", str(tmp_path / "ours"))
    _dvc(smoke_repo, "plots", "show", "-o", str(tmp_path / "default"))
    assert _rendered_charts(browser, tmp_path / "ours" / "index.html") == n_plots
    # DVC's own page loads vega from the network: offline it draws nothing (what the template is for)
    assert _rendered_charts(browser, tmp_path / "default" / "index.html") == 0
