"""Instantiate/free cycles, memory, start-up time and the per-user runtime cache of the FMU."""

from __future__ import annotations

import os
import shutil
import stat
from pathlib import Path

import pytest

from fmu_helpers import CACHE_ENV, fmu_env, headform_fmu, run_python  # noqa: F401 - fixtures
from headform_fmu import boot

CYCLES = """
import ctypes, gc, sys
libc = ctypes.CDLL("libc.so.6")

def rss_kb():
    gc.collect()
    libc.malloc_trim(0)  # count memory that is still in use, not freed heap kept by malloc
    with open("/proc/self/status") as status:
        return next(int(l.split()[1]) for l in status if l.startswith("VmRSS:"))

path_before = list(sys.path)
unzip, md, vr = open_fmu(FMU)
report = {}
for kind, n in (("bare", N_BARE), ("full", N_FULL)):
    marks = {}
    for i in range(n):
        f = FMU2Slave(guid=md.guid, unzipDirectory=unzip, instanceName="cycle",
                      modelIdentifier=md.coSimulation.modelIdentifier)
        f.instantiate(callbacks=CALLBACKS)
        if kind == "full":
            f.setupExperiment(startTime=0.0)
            f.enterInitializationMode()
            f.exitInitializationMode()
            f.doStep(0.0, 1e-4)
            f.terminate()
        f.freeInstance()
        if i in (n // 5, n - 1):
            marks[i] = rss_kb()
    (i0, r0), (i1, r1) = sorted(marks.items())
    report[kind] = {"kb_per_cycle": (r1 - r0) / (i1 - i0), "rss_kb": r1}
from fmpy import simulate_fmu
for _ in range(3):
    simulate_fmu(FMU, stop_time=1e-3)  # a new extraction folder each time
report["sys_path_added"] = [p for p in sys.path if p not in path_before]
report["log"] = LOG
result = report
"""


def test_instantiate_free_cycles_keep_memory_bounded(headform_fmu: Path, fmu_env: dict) -> None:  # noqa: F811
    code = f"FMU = {str(headform_fmu)!r}\nN_BARE = 300\nN_FULL = 60\n" + CYCLES
    r = run_python(code, env=fmu_env, fmpy=True)
    assert r["bare"]["kb_per_cycle"] < 30.0, r
    assert r["full"]["kb_per_cycle"] < 60.0, r
    assert r["sys_path_added"] == []  # pythonfmu adds the resources folder at each instantiation
    assert not [m for m in r["log"] if m[0] >= 2]


TIMING = """
t0 = time.perf_counter()
unzip, md, vr = open_fmu(FMU)
t1 = time.perf_counter()
cpu1 = time.process_time()
fmu = new_slave(md, unzip)
fmu.setupExperiment(startTime=0.0)
fmu.enterInitializationMode()
fmu.exitInitializationMode()
fmu.doStep(0.0, 1e-4)
t2 = time.perf_counter()
cpu2 = time.process_time()
import re, sys
runtime = [m for m in sys.modules if re.match(r"headform(_fmu)?_[0-9a-f]{12}(\\.|$)", m)]
result = {"extract_s": t1 - t0, "start_s": t2 - t1, "cpu_s": cpu2 - cpu1, "log": LOG,
          "n_modules": len(runtime),
          "files": sorted({sys.modules[m].__file__ for m in runtime})}
"""


def test_second_process_starts_from_the_persistent_cache(
    headform_fmu: Path,  # noqa: F811
    tmp_path: Path,
) -> None:
    """Cold: a new user, whose per-user folder receives the kernels shipped in the FMU (no
    compilation); warm: a new process and a new extraction folder load them from there
    (target: instantiate + first step <= 1 s)."""
    env = {CACHE_ENV: str(tmp_path / "cache")}
    code = f"FMU = {str(headform_fmu)!r}\n" + TIMING
    cold = run_python(code, env=env, fmpy=True)
    warm = run_python(code, env=env, fmpy=True)
    print(
        f"\ninstantiate + first step: cold {cold['start_s']:.2f} s ({cold['cpu_s']:.2f} s CPU), "
        f"warm {warm['start_s']:.2f} s ({warm['cpu_s']:.2f} s CPU)"
    )
    # compiling the kernels takes ~18 s of CPU: below 3 s, neither start compiled anything.
    # The start's own cost (0.5-0.6 s CPU on an idle 2-core machine, 1.6-1.8 s at load 1.4-2.7:
    # CPU time still grows with the load on a shared machine) is measured by benchmarks/bench_fmu.py
    assert cold["cpu_s"] < 3.0
    assert warm["cpu_s"] < 3.0
    (installed,) = (tmp_path / "cache").iterdir()
    assert (installed / boot.MARKER).is_file()
    assert list(installed.glob("headform_*/__pycache__/*.nbi"))
    for run in (cold, warm):
        assert run["n_modules"] > 5
        assert all(f.startswith(str(installed)) for f in run["files"]), run
        assert not [m for m in run["log"] if m[0] >= 1]


def _package_tree(root: Path, digest: str) -> Path:
    resources = root / "resources"
    for package in boot.runtime_packages(digest):
        (resources / package).mkdir(parents=True)
        (resources / package / "__init__.py").write_text("VALUE = 1\n")
        (resources / package / "__pycache__").mkdir()
        (resources / package / "__pycache__" / "junk.pyc").write_bytes(b"x")
    return resources


def test_install_runtime_copies_once_and_falls_back(tmp_path: Path, monkeypatch) -> None:
    resources = _package_tree(tmp_path, "0123456789ab")
    monkeypatch.setenv(CACHE_ENV, str(tmp_path / "cache"))
    first = boot.install_runtime(resources, "0123456789ab")
    assert first == tmp_path / "cache" / "0123456789ab"
    assert (first / "headform_0123456789ab" / "__init__.py").read_text() == "VALUE = 1\n"
    assert not (first / "headform_0123456789ab" / "__pycache__").exists()
    (resources / "headform_0123456789ab" / "__init__.py").write_text("VALUE = 2\n")
    assert boot.install_runtime(resources, "0123456789ab") == first  # not copied again
    assert (first / "headform_0123456789ab" / "__init__.py").read_text() == "VALUE = 1\n"
    assert [p.name for p in (tmp_path / "cache").iterdir()] == ["0123456789ab"]

    monkeypatch.setenv(CACHE_ENV, "")
    assert boot.install_runtime(resources, "0123456789ab") == resources
    blocker = tmp_path / "not_a_folder"
    blocker.write_text("")
    monkeypatch.setenv(CACHE_ENV, str(blocker / "cache"))
    assert boot.install_runtime(resources, "0123456789ab") == resources


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_install_runtime_falls_back_on_a_read_only_root(tmp_path: Path, monkeypatch) -> None:
    resources = _package_tree(tmp_path, "0123456789ab")
    root = tmp_path / "ro"
    root.mkdir()
    root.chmod(stat.S_IRUSR | stat.S_IXUSR)
    monkeypatch.setenv(CACHE_ENV, str(root))
    try:
        assert boot.install_runtime(resources, "0123456789ab") == resources
    finally:
        root.chmod(stat.S_IRWXU)


def test_concurrent_install_keeps_the_first_complete_copy(tmp_path: Path, monkeypatch) -> None:
    """Another process renames its copy into place first: ours is discarded, theirs used."""
    resources = _package_tree(tmp_path, "0123456789ab")
    monkeypatch.setenv(CACHE_ENV, str(tmp_path / "cache"))
    real_replace = os.replace

    def racing_replace(src: Path, dst: Path) -> None:
        shutil.copytree(src, dst)  # the other process wins the race
        real_replace(src, dst)  # ours: the destination is no longer empty

    monkeypatch.setattr(boot.os, "replace", racing_replace)
    dest = boot.install_runtime(resources, "0123456789ab")
    assert dest == tmp_path / "cache" / "0123456789ab" and (dest / boot.MARKER).is_file()
    assert [p.name for p in (tmp_path / "cache").iterdir()] == ["0123456789ab"]
