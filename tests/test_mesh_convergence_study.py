"""examples/mesh_convergence_study.py: mesh level 2 is not a converged reference at 500 mm."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from example_helpers import import_example


@pytest.fixture(scope="module")
def study(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict, Path]:
    example = import_example("mesh_convergence_study")
    out = tmp_path_factory.mktemp("mesh_convergence")
    result = example.mesh_convergence_study(
        out,
        reference=(28, 4),
        family_divisions=(20,),
        family_heights_m=(0.5,),
        candidates=((14, 2), example.GRADED),
        cases=(("adult", 0.5, 0.0),),
        alignment_meshes=((20, 4),),
        alignment_angles_deg=(0.0, 2.0),
    )
    return result, out


def test_the_study_writes_its_tables_and_figure(study: tuple[dict, Path]) -> None:
    result, out = study
    assert json.loads((out / "study.json").read_text()) == result
    table = (out / "study.md").read_text()
    assert "Reference: 28 x 4 (9408 elements)" in table
    assert "| 14 x 2 | 1176 |" in table and "| 20 | 4800 |" in table
    assert "| 22 x 3 graded (9 side rows, 0.22) | 3828 |" in table
    assert (out / "errors.png").stat().st_size > 10_000


def test_mesh_level_2_is_not_converged_at_500_mm(study: tuple[dict, Path]) -> None:
    """Measured against 28 x 4: 20 x 4 -4.7 % peak; its peak moves by 4.0 % when the headform
    is tilted by 2 deg (294.6 -> 306.4 g), the converged meshes' by 0.3 %."""
    result, _ = study
    (level_2,) = result["family"]["meshes"]
    assert level_2["peak_error_pct"][0] < -3.0
    (tilted,) = result["alignment"]["meshes"]
    assert tilted["peak_spread_pct"] > 3.0
    default, graded = result["candidates"]
    assert abs(default["peak_error_pct"][0]) < 3.5
    # the graded mesh: +0.2 % peak, +0.8 % HIC36 against 40 x 4 (28 x 4: -0.0 %, -0.1 %)
    assert max(abs(graded["peak_error_pct"][0]), abs(graded["hic36_error_pct"][0])) < 2.0
    assert graded["dt_s"] > default["dt_s"] / 2.0
