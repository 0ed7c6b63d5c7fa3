"""The analysis package headform_lab stays outside the FMU, and its modules import without a
cycle (in any order)."""

from __future__ import annotations

import ast
import importlib.util
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SOURCE = ROOT / "fmu_src"
LAB = SOURCE / "headform_lab"

spec = importlib.util.spec_from_file_location("build_fmu_for_lab_test", ROOT / "build_fmu.py")
build_fmu = importlib.util.module_from_spec(spec)
spec.loader.exec_module(build_fmu)


def _module(path: Path) -> str:
    parts = path.relative_to(SOURCE).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


LAB_MODULES = sorted(_module(p) for p in LAB.rglob("*.py"))


def _lab_imports(path: Path) -> set[str]:
    """The headform_lab modules a file imports anywhere (also inside functions)."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names = [node.module] + [f"{node.module}.{a.name}" for a in node.names]
        else:
            continue
        out.update(n for n in names if n in LAB_MODULES)
    return out - {"headform_lab"}


def test_the_fmu_bundles_no_lab_file() -> None:
    files = build_fmu.model_files(SOURCE)
    assert files, "the FMU's closure is empty"
    assert {"headform", "headform_fmu"} <= {f.parts[0] for f in files}
    assert [f for f in files if f.parts[0] == "headform_lab"] == []
    # the model floor imports nothing of the analysis package
    for path in (SOURCE / "headform").rglob("*.py"):
        assert _lab_imports(path) == set(), path


def test_lab_import_graph_has_no_cycle() -> None:
    graph = {_module(p): _lab_imports(p) - {_module(p)} for p in LAB.rglob("*.py")}
    assert "headform_lab.measured" not in graph["headform_lab.iso_mme"]
    assert "headform_lab.iso_mme" not in graph["headform_lab.records"]
    done: set[str] = set()

    def visit(name: str, path: tuple[str, ...]) -> None:
        assert name not in path, f"import cycle: {' -> '.join(path[path.index(name):] + (name,))}"
        if name in done:
            return
        for other in sorted(graph[name]):
            visit(other, path + (name,))
        done.add(name)

    for name in sorted(graph):
        visit(name, ())


@pytest.mark.parametrize(
    "module", ["headform_lab.iso_mme", "headform_lab.measured", "headform_lab.records"]
)
def test_readers_import_alone(module: str) -> None:
    """Each reader first in a fresh interpreter (the order that used to need a lazy import)."""
    run = subprocess.run(
        [sys.executable, "-c", f"import {module}"], capture_output=True, text=True, timeout=300
    )
    assert run.returncode == 0, run.stderr
