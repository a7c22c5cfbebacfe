"""dvc.yaml against the code: each stage lists every package module it imports, and params that exist."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src"


def _imports(path: Path) -> set[str]:
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("hdvmass"):
            out.add(node.module)
            out.update(f"{node.module}.{a.name}" for a in node.names)
        elif isinstance(node, ast.Import):
            out.update(a.name for a in node.names if a.name.startswith("hdvmass"))
    return out


def _module_file(module: str) -> Path | None:
    p = SRC.joinpath(*module.split("."))
    if (p / "__init__.py").exists():
        return p / "__init__.py"
    return p.with_suffix(".py") if p.with_suffix(".py").exists() else None


def imported_files(script: Path) -> set[Path]:
    """Package files a script may run: its imports, transitively, lazy ones included, with parent packages."""
    seen: set[Path] = set()
    todo = [script]
    while todo:
        for module in _imports(todo.pop()):
            parts = module.split(".")
            for i in range(1, len(parts) + 1):
                f = _module_file(".".join(parts[:i]))
                if f is not None and f not in seen:
                    seen.add(f)
                    todo.append(f)
    return seen


STAGES = yaml.safe_load((ROOT / "dvc.yaml").read_text())["stages"]


@pytest.mark.parametrize("name", sorted(STAGES))
def test_stage_deps_cover_its_imports(name):
    stage = STAGES[name]
    script = next(tok for tok in stage["cmd"].split() if tok.startswith("stages/"))
    deps = [ROOT / d for d in stage["deps"]]
    assert ROOT / script in deps, f"{name}: {script} is not a dep"
    missing = sorted(str(f.relative_to(ROOT)) for f in imported_files(ROOT / script)
                     if not any(f == d or d in f.parents for d in deps))
    assert not missing, f"stage {name} imports {missing} but does not list them in deps"


@pytest.mark.parametrize("name", sorted(STAGES))
def test_stage_params_exist(name):
    params = yaml.safe_load((ROOT / "params.yaml").read_text())
    for key in STAGES[name].get("params", []):
        node = params
        for part in str(key).split("."):
            assert isinstance(node, dict) and part in node, f"stage {name}: params.yaml has no {key}"
            node = node[part]


def test_the_check_sees_a_missing_dep(tmp_path):
    # the coverage check itself: a stage importing the evaluate edge needs io/evaluate.py
    script = tmp_path / "stage.py"
    script.write_text("from hdvmass.io.evaluate import evaluate_all\n")
    files = {str(f.relative_to(ROOT)) for f in imported_files(script)}
    assert "src/hdvmass/io/evaluate.py" in files and "src/hdvmass/io/parquet.py" in files
