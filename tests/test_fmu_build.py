"""build_fmu.py: the built FMU's modelDescription, resources and names; import rewriting."""

from __future__ import annotations

import ast
import importlib.util
import re
import shutil
import tomllib
import uuid
import zipfile
from pathlib import Path

import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

from fmu_helpers import CACHE_ENV, REPO, headform_fmu, run_python  # noqa: F401 - fixture
from headform.params import MODEL_VERSION
from headform_fmu.interface import CALCULATED_PARAMETER, INTEGER, OUTPUT, VARIABLES

spec = importlib.util.spec_from_file_location("build_fmu_under_test", REPO / "build_fmu.py")
build_fmu = importlib.util.module_from_spec(spec)
spec.loader.exec_module(build_fmu)


def test_fmpy_validation_reports_no_problem(headform_fmu: Path) -> None:  # noqa: F811
    assert validate_fmu(str(headform_fmu)) == []


def test_model_description_has_units_structure_capabilities_and_experiment(
    headform_fmu: Path,  # noqa: F811
) -> None:
    md = read_model_description(str(headform_fmu))
    assert [v.name for v in md.modelVariables] == [v.name for v in VARIABLES]
    units = {u.name for u in md.unitDefinitions}
    for var, spec_ in zip(md.modelVariables, VARIABLES, strict=True):
        assert var.description and var.causality == spec_.causality
        if spec_.type == INTEGER:
            assert var.type == "Integer"
        else:
            assert var.unit == spec_.unit and var.unit in units, var.name
        if spec_.causality in (OUTPUT, CALCULATED_PARAMETER):
            assert var.start is None and var.initial in (None, "calculated")
            assert (var.min, var.max) == (None, None)
        else:  # every parameter and input: its range, with the start value inside
            assert float(var.start) == spec_.start, var.name
            assert (float(var.min), float(var.max)) == (spec_.min, spec_.max), var.name
            assert float(var.min) <= float(var.start) <= float(var.max), var.name
    gn = next(u for u in md.unitDefinitions if u.name == "gn")
    assert gn.baseUnit.factor == 9.80665 and (gn.baseUnit.m, gn.baseUnit.s) == (1, -2)
    deg = next(u for u in md.unitDefinitions if u.name == "deg")
    assert deg.baseUnit.rad == 1 and deg.baseUnit.factor == pytest.approx(0.0174532925199433)

    outputs = [v for v in md.modelVariables if v.causality == "output"]
    assert [u.variable for u in md.outputs] == outputs
    assert all(u.dependencies == [] for u in md.outputs)  # no direct feedthrough
    calculated = [v for v in md.modelVariables if v.causality == "calculatedParameter"]
    assert [v.name for v in calculated] == ["solver_time_step_s"]
    unknowns = [v for v in md.modelVariables if v in outputs or v in calculated]
    assert [u.variable for u in md.initialUnknowns] == unknowns  # in index order

    cs = md.coSimulation
    assert cs.modelIdentifier == "HeadformImpactor"
    assert cs.canGetAndSetFMUstate and cs.canSerializeFMUstate
    assert cs.canHandleVariableCommunicationStepSize and cs.needsExecutionTool
    assert not cs.canBeInstantiatedOnlyOncePerProcess and not cs.canInterpolateInputs
    exp = md.defaultExperiment
    assert (exp.startTime, exp.stopTime, exp.stepSize) == ("0.0", "0.012", "0.0001")
    project = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]
    # the package version and the model version of the defaults, so results stay traceable
    assert md.version == f"{project['version']}+model{MODEL_VERSION}"


def test_resources_use_digest_names_and_ship_requirements(headform_fmu: Path) -> None:  # noqa: F811
    with zipfile.ZipFile(headform_fmu) as zf:
        names = zf.namelist()
        entry = zf.read("resources/slavemodule.txt").decode().strip()
        requirements = zf.read("resources/requirements.txt").decode().split()
        sources = {n: zf.read(n).decode() for n in names if n.endswith(".py")}
        documentation = zf.read("documentation/index.html").decode()
    digest = re.fullmatch(r"headform_impactor_([0-9a-f]{12})", entry).group(1)
    top = {n.split("/")[1] for n in names if n.startswith("resources/")}
    assert top == {
        f"{entry}.py", f"headform_impactor_boot_{digest}.py", f"headform_{digest}",
        f"headform_fmu_{digest}", "numba_cache", "pythonfmu", "requirements.txt",
        "slavemodule.txt",
    }  # fmt: skip
    assert "binaries/linux64/HeadformImpactor.so" in names
    assert all(f"<code>{v.name}</code>" in documentation for v in VARIABLES)
    caches = [n for n in names if "__pycache__" in n or n.endswith((".nbi", ".nbc"))]
    assert caches and all(n.startswith("resources/numba_cache/") for n in caches)
    project = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]
    assert requirements == project["dependencies"]
    assert {r.split(">")[0] for r in requirements} == {"numpy", "numba", "scipy"}
    assert all(">=" in r for r in requirements)
    for name, text in sources.items():
        if "/pythonfmu/" in name:
            continue
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, ast.ImportFrom) and node.level == 0:
                assert node.module.split(".")[0] not in ("headform", "headform_fmu"), name


def test_only_the_modules_the_fmu_runs_are_bundled(headform_fmu: Path) -> None:  # noqa: F811
    files = build_fmu.model_files(REPO / "fmu_src")
    with zipfile.ZipFile(headform_fmu) as zf:
        digest = zf.read("resources/slavemodule.txt").decode().strip().rpartition("_")[2]
        bundled = {
            n.removeprefix("resources/").replace(f"_{digest}/", "/", 1)
            for n in zf.namelist()
            if re.match(rf"resources/\w+_{digest}/", n)
        }
    assert bundled == {f.as_posix() for f in files}
    # the digest (package names, GUID) covers these files only, not the shipped kernels
    assert digest == build_fmu.source_digest(REPO / "fmu_src", files)
    guid = uuid.uuid5(uuid.NAMESPACE_URL, f"headform-impactor-fmu/{digest}")
    assert read_model_description(str(headform_fmu)).guid == str(guid)
    solver = {f.name for f in files if f.parts[0] == "headform"}
    assert {"solver.py", "integrator.py", "element.py", "contact.py", "params.py"} <= solver
    assert "headform_lab" not in {f.parts[0] for f in files}
    assert "data" not in {f.parts[1] for f in files}
    assert {f.name for f in files if f.parts[0] == "headform_fmu"} == {
        p.name for p in (REPO / "fmu_src" / "headform_fmu").glob("*.py")
    }


def test_model_files_follow_every_kind_of_import(tmp_path: Path) -> None:
    modules = {
        "glue/__init__.py": "",
        "glue/slave.py": "from . import helper\nimport importlib\n"
        "m = importlib.import_module('model.late')\n",
        "glue/helper.py": "from model import kernels as k\nfrom .sub.deep import X\n",
        "glue/sub/__init__.py": "",
        "glue/sub/deep.py": "import numpy as np\nX = 1\n",
        "model/__init__.py": "",
        "model/kernels.py": "def f():\n    from model.tables import T\n"
        "    return files('model.data')\n",
        "model/tables.py": "T = 1\n",
        "model/late.py": "",
        "model/data/table.csv": "a,b\n",
        "model/unused.py": "from model import kernels\n",
        "lab/__init__.py": "from model import kernels\n",
    }
    for name, text in modules.items():
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_text(text)
    files = {f.as_posix() for f in build_fmu.model_files(tmp_path, "glue")}
    assert files == {
        "glue/__init__.py", "glue/slave.py", "glue/helper.py", "glue/sub/__init__.py",
        "glue/sub/deep.py", "model/__init__.py", "model/kernels.py", "model/tables.py",
        "model/late.py", "model/data/table.csv",
    }  # fmt: skip


MAPPING = {"headform": "headform_abc", "headform_fmu": "headform_fmu_abc"}


@pytest.mark.parametrize(
    ("source", "expected"),
    [
        ("from headform.params import preset\n", "from headform_abc.params import preset\n"),
        ("from headform import integrator as i\n", "from headform_abc import integrator as i\n"),
        ("from headform_fmu.core import X\n", "from headform_fmu_abc.core import X\n"),
        ("import headform.solver as hs, os\n", "import headform_abc.solver as hs, os\n"),
        ("from headformx import y\nfrom .params import z\n", None),
        ("def f():\n    from  headform.metrics import hic\n",
         "def f():\n    from  headform_abc.metrics import hic\n"),
        ('r = resources.files("headform").joinpath("data")\n',
         'r = resources.files("headform_abc").joinpath("data")\n'),
        ("m = importlib.import_module('headform.solver')\n",
         "m = importlib.import_module('headform_abc.solver')\n"),
        ('PRESETS = {"headform": "adult"}\nerr("headform", 3)\n', None),
        ('s = "é"; from headform import a\n', 's = "é"; from headform_abc import a\n'),
    ],
)  # fmt: skip
def test_rewrite_imports(source: str, expected: str | None) -> None:
    assert build_fmu.rewrite_imports(source, MAPPING) == (expected or source)


def test_rewrite_refuses_a_bare_package_import() -> None:
    with pytest.raises(build_fmu.BuildError, match="binds the package name"):
        build_fmu.rewrite_imports("import headform.solver\n", MAPPING, "x.py")


def _source_tree(root: Path) -> Path:
    for name in ("headform", "headform_fmu", "headform_lab"):
        shutil.copytree(
            REPO / "fmu_src" / name, root / name, ignore=shutil.ignore_patterns("__pycache__")
        )
    return root


def test_digest_follows_only_the_bundled_model(tmp_path: Path) -> None:
    source = _source_tree(tmp_path / "src")
    first = build_fmu.source_digest(source, build_fmu.model_files(source))
    (source / "headform" / "__pycache__").mkdir(exist_ok=True)
    (source / "headform" / "__pycache__" / "x.nbi").write_bytes(b"cache")
    with open(source / "headform_lab" / "measured.py", "a") as f:
        f.write("\n# changed\n")
    with open(source / "headform_lab" / "data" / "table5_lab_drops.csv", "a") as f:
        f.write("\n")
    assert build_fmu.source_digest(source, build_fmu.model_files(source)) == first
    with open(source / "headform_fmu" / "interface.py", "a") as f:
        f.write("\n# changed\n")
    assert build_fmu.source_digest(source, build_fmu.model_files(source)) != first


def test_a_lab_edit_stages_the_same_build(tmp_path: Path) -> None:
    """Two stagings of trees that differ in measured.py: same digest (so GUID), same files."""
    source = _source_tree(tmp_path / "src")
    digest, _, project_files = build_fmu.stage(tmp_path / "a", source)
    with open(source / "headform_lab" / "measured.py", "a") as f:
        f.write("\n# changed\n")
    again, _, _ = build_fmu.stage(tmp_path / "b", source)
    assert again == digest
    staged = {p.relative_to(tmp_path / "a") for p in (tmp_path / "a").rglob("*") if p.is_file()}
    assert staged == {p.relative_to(tmp_path / "b") for p in (tmp_path / "b").rglob("*")
                      if p.is_file()}  # fmt: skip
    assert all((tmp_path / "a" / p).read_bytes() == (tmp_path / "b" / p).read_bytes()
               for p in staged)  # fmt: skip
    assert {p.name for p in project_files} >= {f"headform_{digest}", f"headform_fmu_{digest}"}
    assert not any(p.parts[0].startswith("headform_lab") for p in staged)


DROP = """
unzip, md, vr = open_fmu(FMU)
fmu = new_slave(md, unzip)
fmu.setupExperiment(startTime=0.0)
fmu.enterInitializationMode()
fmu.exitInitializationMode()
for k in range(120):
    fmu.doStep(k * 1e-4, 1e-4)
result = {"peak_g": fmu.getReal([vr["peak_g"]])[0], "log": LOG}
fmu.terminate()
fmu.freeInstance()
"""


def _kernel_files(folder: Path) -> dict[str, bytes]:
    return {
        p.relative_to(folder).as_posix(): p.read_bytes()
        for p in folder.rglob("__pycache__/*")
        if p.suffix in (".nbi", ".nbc")
    }


def test_a_new_user_gets_the_shipped_kernels_and_another_cpu_compiles(
    headform_fmu: Path,  # noqa: F811
    tmp_path: Path,
) -> None:
    """A fresh per-user folder receives the shipped cache and numba loads it without writing;
    with another CPU (NUMBA_CPU_NAME=generic) numba misses, compiles and adds its own entries."""
    with zipfile.ZipFile(headform_fmu) as zf:
        prefix = "resources/numba_cache/"
        shipped = {n[len(prefix) :]: zf.read(n) for n in zf.namelist() if n.startswith(prefix)}
    kernels = {name.split("/")[-1].split("-")[0] for name in shipped}
    assert {"integrator.run_steps", "element.element_forces", "contact.plane_contact",
            "running_metrics._append_kernel"} <= kernels  # fmt: skip
    code = f"FMU = {str(headform_fmu)!r}\n" + DROP
    runs = {}
    for case, extra in (("same", {}), ("other", {"NUMBA_CPU_NAME": "generic"})):
        cache = tmp_path / case
        runs[case] = run_python(code, env={CACHE_ENV: str(cache), **extra}, fmpy=True)
        assert not [m for m in runs[case]["log"] if m[0] >= 2], runs[case]["log"]
        (installed,) = cache.iterdir()
        runs[case]["files"] = _kernel_files(installed)
    assert runs["same"]["files"] == shipped  # installed, used, nothing recompiled
    other = runs["other"]["files"]
    assert set(other) > set(shipped)  # new data files for the generic CPU
    assert all(other[n] != shipped[n] for n in shipped if n.endswith(".nbi"))
    assert all(other[n] == shipped[n] for n in shipped if n.endswith(".nbc"))
    assert runs["other"]["peak_g"] == pytest.approx(runs["same"]["peak_g"], rel=1e-6)
    assert 200.0 < runs["same"]["peak_g"] < 300.0
