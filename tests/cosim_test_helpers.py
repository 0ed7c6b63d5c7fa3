"""Helpers of the co-simulation tests: FMU builds and Python hosts in subprocesses.

A pythonfmu FMU runs inside its host's interpreter, so every host here is a fresh process. The
built FMUs are cached per pytest session under its base temporary folder.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

import numpy as np
import pytest

import fmu_helpers

REPO = Path(__file__).resolve().parents[1]
PYTHON = sys.executable
BONNET_SOURCES = sorted((REPO / "fmu_src" / "bonnet_fmu").glob("*.py"))


def run_python(code: str, timeout_s: float = 600.0, env: dict[str, str] | None = None) -> dict:
    """Run ``code`` in a new interpreter (see :func:`fmu_helpers.run_python`); the result
    carries the host's stdout as ``_stdout``."""
    return fmu_helpers.run_python(code, env=env, timeout_s=timeout_s, with_stdout=True)


def damped_oscillator(
    t_s: np.ndarray,
    mass_kg: float,
    k_n_per_m: float,
    c_n_s_per_m: float,
    x0_m: float,
    v0_m_per_s: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Closed-form free response x(t), v(t) of m x'' + c x' + k x = 0 (all damping regimes)."""
    w0 = math.sqrt(k_n_per_m / mass_kg)
    zeta = c_n_s_per_m / (2.0 * math.sqrt(k_n_per_m * mass_kg))
    if zeta < 1.0:
        wd = w0 * math.sqrt(1.0 - zeta**2)
        a = zeta * w0
        b = (v0_m_per_s + a * x0_m) / wd
        decay = np.exp(-a * t_s)
        x = decay * (x0_m * np.cos(wd * t_s) + b * np.sin(wd * t_s))
        v = decay * (
            (b * wd - a * x0_m) * np.cos(wd * t_s) - (x0_m * wd + a * b) * np.sin(wd * t_s)
        )
    elif zeta == 1.0:
        b = v0_m_per_s + w0 * x0_m
        decay = np.exp(-w0 * t_s)
        x = decay * (x0_m + b * t_s)
        v = decay * (b - w0 * (x0_m + b * t_s))
    else:
        root = math.sqrt(zeta**2 - 1.0)
        r1, r2 = -w0 * (zeta - root), -w0 * (zeta + root)
        a1 = (v0_m_per_s - r2 * x0_m) / (r1 - r2)
        a2 = x0_m - a1
        x = a1 * np.exp(r1 * t_s) + a2 * np.exp(r2 * t_s)
        v = a1 * r1 * np.exp(r1 * t_s) + a2 * r2 * np.exp(r2 * t_s)
    return x, v


def build_bonnet_fmu(cache_dir: Path) -> Path:
    """Build BonnetTarget.fmu into ``cache_dir`` (in a subprocess) unless it is up to date."""
    fmu = cache_dir / "BonnetTarget.fmu"
    newest_source = max(p.stat().st_mtime for p in BONNET_SOURCES)
    if not fmu.is_file() or fmu.stat().st_mtime < newest_source:
        subprocess.run(
            [PYTHON, "-m", "bonnet_fmu.build", str(cache_dir)],
            check=True,
            capture_output=True,
            cwd=REPO,
            timeout=300,
        )
    return fmu


def extract_fmu(fmu: Path, dest: Path) -> Path:
    """Unzip ``fmu`` into ``dest`` (once) and return ``dest``."""
    if not (dest / "modelDescription.xml").is_file():
        with zipfile.ZipFile(fmu) as archive:
            archive.extractall(dest)
    return dest


@pytest.fixture(scope="session")
def bonnet_fmu(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Path of a freshly built bonnet FMU, shared by the whole session."""
    return build_bonnet_fmu(tmp_path_factory.getbasetemp() / "bonnet_fmu_build")


def run_bonnet_system(args: list[str], env: dict[str, str], timeout_s: float = 900.0) -> dict:
    """Run ``python -m cosim_tools.bonnet_system ARGS --out FILE`` and return its JSON."""
    with tempfile.TemporaryDirectory(prefix="cosim_system_") as tmp:
        out_file = Path(tmp) / "runs.json"
        proc = subprocess.run(
            [PYTHON, "-m", "cosim_tools.bonnet_system", *args, "--out", str(out_file)],
            capture_output=True,
            text=True,
            timeout=timeout_s,
            env={**os.environ, **env},
            cwd=tmp,
        )
        if proc.returncode != 0 or not out_file.is_file():
            raise AssertionError(
                f"bonnet_system {args[0]} failed ({proc.returncode}):\n"
                f"stdout:\n{proc.stdout[-4000:]}\nstderr:\n{proc.stderr[-4000:]}"
            )
        return json.loads(out_file.read_text())


def signals(run: dict) -> dict[str, np.ndarray]:
    """The recorded signals of one run of :func:`run_bonnet_system` as arrays."""
    return {name: np.asarray(values) for name, values in run["signals"].items()}
