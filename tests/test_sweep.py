"""The seed's 68-run sensitivity sweep through the FMU (examples/sensitivity_matrix.py), once.

The assertions are the physics of a rigid core under a vertical impact, which hold whatever the
skin constants: no effect of offsets along the drop axis, +-symmetry and x/y equivalence of the
lateral CG steps, the rigid-body lever arm of the accelerometer offsets (a sensor moved towards
the CG reads less; the x/y ratio of the effect is x_cg / y_cg), a thicker skin lowers peak and
HIC, a heavier headform lowers HIC.
"""

from __future__ import annotations

import csv
import os
import runpy
import subprocess
import sys
from itertools import pairwise
from pathlib import Path

import pytest

from fmu_helpers import CACHE_ENV, REPO, fmu_env, headform_fmu
from headform_lab.seed_data import HEADFORMS, madymo_results, requirements, sensitivity_matrix
from headform_tools.cli import main
from headform_tools.sweep import (
    SWEEP_COLUMNS,
    SweepData,
    comparison,
    load_sweep,
    pct,
    table10,
)

__all__ = ["fmu_env", "headform_fmu"]


@pytest.fixture(scope="module")
def sweep(
    headform_fmu: Path, fmu_env: dict[str, str], tmp_path_factory: pytest.TempPathFactory
) -> tuple[Path, SweepData]:
    out = tmp_path_factory.mktemp("sweep")
    example = runpy.run_path(str(REPO / "examples" / "sensitivity_matrix.py"))
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv(CACHE_ENV, fmu_env[CACHE_ENV])
        outcome = example["sensitivity_matrix"](
            out, headform_fmu, workers=2, show_plot=False, progress=False
        )
    assert outcome.matrix.n_done == 68 and not outcome.matrix.failures
    assert outcome.extra is not None and not outcome.extra.failures
    return out, load_sweep(out)


def test_csv_has_the_issue_header_and_all_68_runs(sweep: tuple[Path, SweepData]) -> None:
    out, data = sweep
    with open(out / "sensitivity.csv", newline="") as fh:
        assert fh.readline().strip() == (
            "headform,test_no,mass_kg,diameter_m,cg_x_m,cg_y_m,cg_z_m,accel_x_m,accel_y_m,"
            "accel_z_m,peak_g,hic36,hic15,wall_s"
        )
        fh.seek(0)
        rows = list(csv.DictReader(fh))
    assert tuple(rows[0]) == SWEEP_COLUMNS and len(rows) == 68
    for headform in HEADFORMS:
        mine = [r for r in rows if r["headform"] == headform]
        for run, row in zip(sensitivity_matrix(headform), mine, strict=True):
            assert int(row["test_no"]) == run.test_no
            assert float(row["mass_kg"]) == run.mass_kg
            assert float(row["diameter_m"]) == run.diameter_m
            assert tuple(float(row[f"cg_{a}_m"]) for a in "xyz") == run.cg_offset_m
            assert tuple(float(row[f"accel_{a}_m"]) for a in "xyz") == run.accel_offset_m
        # the seed's claim: every variant stays inside the certification corridor
        req = requirements(headform)
        peaks = [data.matrix[(headform, n)].peak_g for n in range(1, 35)]
        assert req.cert_peak_min_g < min(peaks) and max(peaks) < req.cert_peak_max_g
        # the pulse is shorter than 15 ms, so both HIC windows find the same maximum
        assert all(data.matrix[(headform, n)].hic15 == data.matrix[(headform, n)].hic36
                   for n in range(1, 35))  # fmt: skip
    # runs 3 and 8 are the same headform: the same result to the last digit
    for headform in HEADFORMS:
        assert data.matrix[(headform, 3)] == data.matrix[(headform, 8)]


@pytest.mark.parametrize("headform", HEADFORMS)
def test_offsets_along_the_drop_axis_change_nothing(
    sweep: tuple[Path, SweepData], headform: str
) -> None:
    _, data = sweep
    for table in (8, 9):
        for c in comparison(data, table, headform):
            if c.seed.s_no in (2, 3, 4, 5):  # z offsets
                assert abs(c.our_peak_pct) < 0.05 and abs(c.our_hic_pct) < 0.1, c


@pytest.mark.parametrize("headform", HEADFORMS)
def test_lateral_cg_steps_are_symmetric_and_axisymmetric(
    sweep: tuple[Path, SweepData], headform: str
) -> None:
    _, data = sweep
    c = {r.seed.s_no: r for r in comparison(data, 8, headform)}
    for plus, minus in ((6, 8), (7, 9), (10, 12), (11, 13)):  # +-y 5/10 mm, +-x 5/10 mm
        assert c[plus].ours.peak_g == pytest.approx(c[minus].ours.peak_g, rel=1e-4)
        assert c[plus].ours.hic36 == pytest.approx(c[minus].ours.hic36, rel=1e-4)
    for y, x in ((6, 10), (7, 11)):
        assert c[y].ours.peak_g == pytest.approx(c[x].ours.peak_g, rel=5e-4)
    assert abs(c[11].our_peak_pct) > 2 * abs(c[10].our_peak_pct) * 0.9  # grows like r^2


@pytest.mark.parametrize("headform", HEADFORMS)
def test_accelerometer_offsets_follow_the_rigid_body_lever_arm(
    sweep: tuple[Path, SweepData], headform: str
) -> None:
    """A sensor moved towards the (off-centre) CG reads less; the change is linear in the
    offset (+-5 mm half of +-10 mm, antisymmetric) and the x/y ratio is x_cg / y_cg."""
    _, data = sweep
    c = {r.seed.s_no: r for r in comparison(data, 9, headform)}
    x_cg, y_cg, _ = madymo_results(9, headform)[0].cg_offset_m
    assert c[11].our_peak_pct < 0 < c[13].our_peak_pct  # x_cg > 0: +x is towards the CG
    assert c[10].our_peak_pct == pytest.approx(c[11].our_peak_pct / 2, rel=0.1)
    assert c[11].our_peak_pct == pytest.approx(-c[13].our_peak_pct, rel=0.05)
    x_effect = c[13].our_peak_pct - c[11].our_peak_pct
    y_effect = c[9].our_peak_pct - c[7].our_peak_pct
    assert x_effect / y_effect == pytest.approx(x_cg / y_cg, rel=0.2)


def test_the_adult_series_with_cg_y_minus_4_mm_gives_the_seeds_y_effect(
    sweep: tuple[Path, SweepData],
) -> None:
    _, data = sweep
    base = data.extra["adult_cg_y_-4mm_accel_y_+0mm"]
    seed = {r.s_no: r for r in madymo_results(9, "adult")}
    for y_mm, s_no in ((10, 7), (-10, 9)):
        ours = pct(data.extra[f"adult_cg_y_-4mm_accel_y_{y_mm:+d}mm"].peak_g, base.peak_g)
        theirs = pct(seed[s_no].peak_accel_g, seed[1].peak_accel_g)
        assert ours == pytest.approx(theirs, rel=0.25)
    printed = {c.seed.s_no: c for c in comparison(data, 9, "adult")}
    assert abs(printed[7].our_peak_pct) < 0.25 * abs(
        pct(data.extra["adult_cg_y_-4mm_accel_y_+10mm"].peak_g, base.peak_g)
    )


@pytest.mark.parametrize("headform", HEADFORMS)
def test_diameter_and_mass_trends(sweep: tuple[Path, SweepData], headform: str) -> None:
    _, data = sweep
    diam = [data.matrix[(headform, n)] for n in range(6, 11)]  # 164 ... 166 mm
    assert all(a.peak_g > b.peak_g and a.hic36 > b.hic36 for a, b in pairwise(diam))
    mass = [data.matrix[(headform, n)] for n in range(1, 6)]  # -0.1 ... +0.1 kg
    assert all(a.hic36 > b.hic36 for a, b in pairwise(mass))
    assert mass[0].peak_g > mass[-1].peak_g


def test_tables_markdown_and_plots(sweep: tuple[Path, SweepData]) -> None:
    out, data = sweep
    text = (out / "sensitivity_tables.md").read_text()
    for header in ("Table 6", "Table 7", "Table 8", "Table 9", "Table 10"):
        assert f"## {header}" in text
    assert "| adult | 1 | 4.40 kg | 1 | 234.2 | " in text  # the seed's value beside ours
    adult_run1 = data.matrix[("adult", 1)]
    assert f"| 234.2 | {adult_run1.peak_g:.1f} |" in text
    rows = table10(data)
    assert len(rows) == 32 and all(r.our_changes is not None for r in rows)
    assert text.count("\n| cg ") + text.count("\n| accelerometer ") + text.count(
        "\n| mass ") + text.count("\n| diameter ") == 32  # fmt: skip
    assert "## Why the trends agree or differ" in text
    assert "mu = 0" in text  # the friction comparison of the lateral steps
    for name in ("sensitivity_bars.png", "sensitivity_runs.png"):
        data_bytes = (out / name).read_bytes()
        assert data_bytes[:8] == b"\x89PNG\r\n\x1a\n" and len(data_bytes) > 20_000


def test_cli_sweep_subset_help_and_errors(
    sweep: tuple[Path, SweepData],
    headform_fmu: Path,
    fmu_env: dict[str, str],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    out, data = sweep
    env = {**os.environ, **fmu_env}
    cmd = [sys.executable, "-m", "headform_tools.cli", "sweep"]
    done = subprocess.run([*cmd, "--out", str(out), "--fmu", str(headform_fmu), "--no-progress"],
                          capture_output=True, text=True, env=env, timeout=300)  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert "68 runs (68 already done, 0 new" in done.stdout
    sub = subprocess.run([*cmd, "--out", str(tmp_path), "--fmu", str(headform_fmu), "--tests",
                          "3", "--headform", "child", "--workers", "1", "--no-progress"],
                         capture_output=True, text=True, env=env, timeout=300)  # fmt: skip
    assert sub.returncode == 0, sub.stderr
    with open(tmp_path / "sensitivity.csv", newline="") as fh:
        [row] = list(csv.DictReader(fh))
    assert float(row["peak_g"]) == data.matrix[("child", 3)].peak_g
    assert not (tmp_path / "extra_runs.csv").exists()
    assert "n/a" in (tmp_path / "sensitivity_tables.md").read_text()
    # help and refused arguments: the same command's entry point, in this process
    rc, helped, _ = _cli(["sweep", "--help"], capsys)
    assert rc == 0 and "--scheduler ADDR" in helped and "--matrix" in helped
    rc, _, err = _cli(["sweep", "--out", str(tmp_path), "--fmu", str(tmp_path / "x.fmu")], capsys)
    assert rc == 2 and "FMU not found" in err
    rc, _, err = _cli(["sweep", "--out", str(tmp_path), "--tests", "a-b"], capsys)
    assert rc == 2 and "test numbers" in err


def _cli(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    """``headform ARGV`` run by the CLI's ``main``: exit status, stdout, stderr."""
    try:
        rc = main(argv)
    except SystemExit as exc:  # argparse's own exits (help, usage errors)
        rc = int(exc.code or 0)
    captured = capsys.readouterr()
    return rc, captured.out, captured.err
