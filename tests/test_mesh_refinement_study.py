"""examples/mesh_refinement_study.py: the seed mesh's error is in-plane resolution, not layers."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from example_helpers import import_example


@pytest.fixture(scope="module")
def study(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict, Path]:
    mesh_refinement_study = import_example("mesh_refinement_study").mesh_refinement_study
    out = tmp_path_factory.mktemp("mesh_refinement")
    result = mesh_refinement_study(
        out, meshes=((10, 2), (10, 4), (14, 2)), heights_m=(0.2, 0.376), reference_level=2
    )
    return result, out


def test_the_study_writes_its_table_and_figure(study: tuple[dict, Path]) -> None:
    result, out = study
    assert json.loads((out / "study.json").read_text()) == result
    table = (out / "study.md").read_text()
    assert "| 10 | 2 | 600 |" in table and "| 14 | 2 | 1176 |" in table
    assert (out / "errors.png").stat().st_size > 10_000


def test_in_plane_divisions_not_layers_converge_the_seed_mesh(study: tuple[dict, Path]) -> None:
    # against mesh level 2 (the full study uses level 3): measured seed -6.0 / +5.9 %,
    # 4 layers -7.2 / +4.6 %, 14 divisions +0.2 / -1.0 % at 200 / 376 mm
    seed, layers, divisions = (row["peak_error_pct"] for row in study[0]["meshes"])
    assert max(abs(e) for e in seed) > 5.0
    assert max(abs(e) for e in layers) > 4.0
    assert max(abs(e) for e in divisions) < 3.0
