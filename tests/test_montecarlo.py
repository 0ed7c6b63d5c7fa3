"""Monte Carlo tolerance study: sampling of the tolerance ball, Saltelli design, Sobol' indices
on an analytic model, and a small study through the FMU and the command line."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from fmu_helpers import REPO, fmu_env, headform_fmu
from headform_lab.seed_data import requirements
from headform_tools import montecarlo as mc

__all__ = ["fmu_env", "headform_fmu"]


def test_ball_sampling_is_uniform_in_the_volume() -> None:
    x = mc.random_design("adult", 40_000, seed=3)
    params = mc.to_parameters("adult", x)
    cg = np.array([p["cg_offset_m"] for p in params])
    acc = np.array([p["accel_offset_m"] for p in params])
    radius = requirements("adult").cg_offset_max_m
    for pts in (cg, acc):
        r = np.linalg.norm(pts, axis=1)
        assert r.max() <= radius * (1 + 1e-12)
        # uniform in a ball: P(r < R/2) = 1/8, E[x_i] = 0, E[x_i^2] = R^2 / 5 per axis
        assert np.mean(r < radius / 2) == pytest.approx(1 / 8, abs=0.006)
        assert np.abs(pts.mean(axis=0)).max() < 0.02 * radius
        assert pts.var(axis=0) == pytest.approx(np.full(3, radius**2 / 5), rel=0.03)
    mass = np.array([p["mass_kg"] for p in params])
    assert 4.4 <= mass.min() and mass.max() <= 4.6 and mass.mean() == pytest.approx(4.5, abs=2e-3)
    # a larger study extends a smaller one with the same seed
    assert np.array_equal(mc.random_design("adult", 10, seed=3), x[:10])


def test_saltelli_design_size_and_bounds() -> None:
    for by, d in (("group", 4), ("variable", 8)):
        x = mc.sobol_design("child", 8, seed=1, by=by)
        assert x.shape == (8 * (2 * d + 2), 8)
        assert mc.design_sizes(1000, 8, by)["sobol"] == x.shape[0]
        lo, hi = np.array(mc.bounds("child")).T
        assert np.all(x >= lo) and np.all(x <= hi)
    with pytest.raises(ValueError, match="power of 2"):
        mc.sobol_design("adult", 6, seed=1)
    with pytest.raises(ValueError, match="sobol_by"):
        mc.salib_problem("adult", "axis")


def test_sobol_indices_of_an_additive_model() -> None:
    """y = 3 (mass - m0) / tol + (diameter - d0) / tol + |cg|^2 / R^2 * 0: the first two
    uniforms have variances in the ratio 9 : 1, so S1 = ST = 0.9 and 0.1, the others 0."""
    problem = mc.salib_problem("adult", "group")
    x = mc.sobol_design("adult", 512, seed=2)
    req = requirements("adult")
    y = 3 * (x[:, 0] - req.mass_kg) / 0.1 + (x[:, 1] - req.diameter_m) / 0.001
    s = mc.sobol_indices(problem, y)
    assert s["names"] == ["mass", "diameter", "cg", "accelerometer"]
    assert s["S1"] == pytest.approx([0.9, 0.1, 0.0, 0.0], abs=0.03)
    assert s["ST"] == pytest.approx([0.9, 0.1, 0.0, 0.0], abs=0.03)
    # the CG group (three variables) carries the variance of a function of the CG radius
    y2 = x[:, 2] + 0.01 * x[:, 0]
    assert mc.sobol_indices(problem, y2)["ST"][2] == pytest.approx(1.0, abs=0.03)


def test_small_study_through_the_fmu_and_the_cli(
    headform_fmu: Path, fmu_env: dict[str, str], tmp_path: Path
) -> None:
    env = {**os.environ, **fmu_env}
    cmd = [sys.executable, "-m", "headform_tools.cli", "montecarlo", "--headform", "child",
           "-n", "6", "--sobol-base", "2", "--out", str(tmp_path), "--fmu", str(headform_fmu),
           "--workers", "2", "--no-progress"]  # fmt: skip
    done = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=REPO, timeout=600)
    assert done.returncode == 0, done.stderr
    summary = json.loads((tmp_path / "montecarlo_child.json").read_text())
    assert summary["n"] == 6 and summary["n_runs"] == 1 + 6 + 2 * 10
    rows = (tmp_path / "montecarlo_child.csv").read_text().splitlines()
    assert len(rows) == 1 + 27
    peaks = [float(r.split(",")[-4]) for r in rows[1:]]
    nominal = summary["nominal"]["peak_g"]
    # every tolerance variant stays within a few per cent of the nominal headform
    assert all(abs(p / nominal - 1) < 0.05 for p in peaks)
    stats = summary["stats"]["peak_g"]
    assert stats["min"] <= stats["median"] <= stats["max"]
    lo, hi = summary["corridor_g"]
    assert summary["n_outside"] == sum(1 for p in peaks[1:7] if not lo <= p <= hi)
    assert 0.0 <= summary["p_outside_ci95"][0] <= summary["p_outside"]
    assert summary["p_outside"] <= summary["p_outside_ci95"][1] <= 1.0
    assert summary["sobol"]["peak_g"]["names"] == ["mass", "diameter", "cg", "accelerometer"]
    for name in ("montecarlo_child_hist.png", "montecarlo_child_sobol.png"):
        assert (tmp_path / name).read_bytes()[:4] == b"\x89PNG"
    assert "Outside the certification corridor" in (tmp_path / "montecarlo_child.md").read_text()
    assert "child: 6 drops" in done.stdout
    # a rerun with the same settings has nothing to do; other settings are refused
    again = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=REPO, timeout=600)
    assert again.returncode == 0 and "0 new runs" in again.stdout
    other = [*cmd[:-1], "--no-progress", "--seed", "2"]
    refused = subprocess.run(other, capture_output=True, text=True, env=env, cwd=REPO,
                             timeout=600)  # fmt: skip
    assert refused.returncode == 2 and "other settings" in refused.stderr
