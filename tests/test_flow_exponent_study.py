"""examples/flow_exponent_study.py: a power-law dashpot in the skin's viscoelastic branch lowers
the speed dependence of the model calibrated on the 376 mm drop (seed Table 5)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from example_helpers import import_example


@pytest.fixture(scope="module")
def study(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict, Path]:
    flow_exponent_study = import_example("flow_exponent_study").flow_exponent_study
    out = tmp_path_factory.mktemp("flow_exponent")
    result = flow_exponent_study(out, series=((1.0, 1, 1.5e8), (6.0, 1, 1.5e8)), mesh_heights_m=())
    return result, out


def test_the_study_writes_its_tables_and_figure(study: tuple[dict, Path]) -> None:
    result, out = study
    assert json.loads((out / "study.json").read_text()) == result
    table = (out / "study.md").read_text()
    assert table.count("\n| 1 |") == 2  # one row per series
    assert (out / "errors.png").stat().st_size > 10_000


def test_power_law_dashpot_lowers_the_speed_exponent(study: tuple[dict, Path]) -> None:
    linear, power = study[0]["series"]
    assert (linear["flow_exponent"], power["flow_exponent"]) == (1.0, 6.0)
    # the linear branch cannot reach the 376 mm peak exactly (-0.9 %); m = 6 can
    assert abs(power["residual_peak_pct"]) < 0.1 and abs(power["residual_hic36_pct"]) < 0.1
    assert abs(linear["residual_peak_pct"]) < 1.5 and abs(linear["residual_hic36_pct"]) < 1.0
    # d ln(peak) / d ln(v), 376 -> 950 mm: laboratory 1.12; measured 1.51 (m = 1), 1.21 (m = 6)
    assert linear["peak_speed_exponent"] == pytest.approx(1.51, abs=0.03)
    assert power["peak_speed_exponent"] == pytest.approx(1.21, abs=0.03)
    # m = 6 brings every peak within the seed's 8.2 % (measured at most +5.0 %, at 880 mm) and
    # the 500 mm HIC within 10 % (+9.6 %), but not the 950 mm HIC (+15.4 %)
    peaks = [d["peak_error_pct"] for d in power["drops"]]
    assert max(abs(p) for p in peaks) == pytest.approx(5.0, abs=0.3)
    hic = {d["drop_height_m"]: d["hic36_error_pct"] for d in power["drops"]}
    assert hic[0.5] == pytest.approx(9.6, abs=0.3)
    assert hic[0.95] == pytest.approx(15.4, abs=0.5)
    assert not power["meets_issue_criterion"] and not linear["meets_issue_criterion"]
    # the seed's mesh is stiffer than the 4800-element one at 376 mm: +5.9 % with the default
    # constants (the README's mesh table), +8.8 % with the m = 6 ones
    assert linear["seed_mesh_error_376_pct"] == pytest.approx(5.8, abs=0.5)
    assert power["seed_mesh_error_376_pct"] == pytest.approx(8.8, abs=0.5)
