"""examples/support_hypothesis.py: a compliant plate support lets the FE model, calibrated on
376 mm, meet the Table 5 bounds, but only with a skin that fails the certification corridor on
a rigid plate."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from example_helpers import import_example


@pytest.fixture(scope="module")
def study(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict, Path]:
    support_hypothesis = import_example("support_hypothesis").support_hypothesis
    out = tmp_path_factory.mktemp("support_hypothesis")
    return support_hypothesis(out, supports=((1.0e7, 0.5),), workers=1), out


def test_the_study_writes_its_table(study: tuple[dict, Path]) -> None:
    result, out = study
    assert json.loads((out / "study.json").read_text()) == result
    assert "| 1e+07 | 0.5 |" in (out / "study.md").read_text()


def test_a_soft_support_meets_the_bounds_with_a_skin_too_stiff_to_certify(
    study: tuple[dict, Path],
) -> None:
    (series,) = study[0]["series"]
    assert series["support_damping_ratio"] == 0.5
    # measured: 376 mm matched, then +0.7 / +7.9 / +7.9 % peak, HIC +5.4 % (500), +5.9 % (950)
    assert abs(series["residual_peak_pct"]) < 0.1 and abs(series["residual_hic36_pct"]) < 0.1
    assert series["meets_issue_criterion"]
    # the fitted skin (G1 37 MPa, tau0 1.3 ms) on a rigid plate: adult 325 g, child 364 g, far
    # above the corridors (225-275 g, 245-300 g) that real headforms pass on a rigid plate
    rigid = series["rigid_plate_certification_peak_g"]
    assert rigid["adult"] > 300.0 and rigid["child"] > 330.0
