"""examples/lab_response_analysis.py: which one-degree-of-freedom contact laws reproduce the
laboratory drops of seed Table 5 from a fit on the 376 mm drop alone."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from example_helpers import import_example


@pytest.fixture(scope="module")
def analysis() -> object:
    return import_example("lab_response_analysis")


@pytest.fixture(scope="module")
def study(analysis: object, tmp_path_factory: pytest.TempPathFactory) -> tuple[dict, Path]:
    out = tmp_path_factory.mktemp("lab_response")
    laws = (
        ("linear spring, constant dashpot", 1.0, 0.0),
        ("Hertz, constant dashpot", 1.5, 0.0),
        ("FE-like layer, Hunt-Crossley damping", 2.5, 2.5),
    )
    return analysis.lab_response_analysis(out, laws=laws), out


def test_undamped_linear_contact_is_a_half_sine(analysis: object) -> None:
    # k = 1e4 N at 3 mm on 4.5 kg: omega = sqrt(k / (d0 m)), peak v omega, duration pi / omega,
    # the speed restored exactly at separation
    speed = 3.0
    t, accel = analysis.contact_pulse(1.0e4, 0.0, 1.0, 0.0, speed)
    omega = math.sqrt(1.0e4 / (3.0e-3 * 4.5))
    g = analysis.G_UNIT_M_PER_S2
    assert accel[:, 2].max() * g == pytest.approx(speed * omega, rel=1e-4)
    duration = t[accel[:, 2] > 0.0][-1]
    assert duration == pytest.approx(math.pi / omega, abs=2e-5)
    assert accel[:, 2].sum() * analysis.SAMPLE_S * g == pytest.approx(2.0 * speed, rel=2e-3)


def test_the_study_writes_its_table_and_figure(study: tuple[dict, Path]) -> None:
    result, out = study
    assert json.loads((out / "study.json").read_text()) == result
    assert (out / "study.md").read_text().count("\n| ") == 4  # header + three laws
    assert (out / "errors.png").stat().st_size > 10_000


def test_the_laboratory_drops_need_a_soft_contact_and_size_independent_damping(
    study: tuple[dict, Path],
) -> None:
    result = study[0]
    assert result["lab_peak_speed_exponent"] == pytest.approx(1.12, abs=0.01)
    linear, hertz, layer = result["laws"]
    for law in (linear, hertz, layer):  # every law reaches the 376 mm drop exactly
        assert abs(law["drops"][0]["peak_error_pct"]) < 0.1
        assert abs(law["drops"][0]["hic36_error_pct"]) < 0.1
    # measured: linear within -5.3 % peak (HIC -11.8 % at 950 mm); Hertz + constant dashpot
    # within 2.3 % peak, HIC +3.8 / +2.0 % at 500 / 950 mm (the bounds met)
    assert max(abs(d["peak_error_pct"]) for d in linear["drops"]) < 6.0
    assert max(abs(d["peak_error_pct"]) for d in hertz["drops"]) < 3.0
    hic = {d["drop_height_m"]: d["hic36_error_pct"] for d in hertz["drops"]}
    assert abs(hic[0.5]) < 5.0 and abs(hic[0.95]) < 5.0
    # the FE skin's kind of contact (stiffening like d^2.5, damping growing with the contact)
    # over-predicts the 880 / 950 mm peaks by +17.4 / +17.7 % (the FE model: +17.6 / +18.0 %)
    peaks = {d["drop_height_m"]: d["peak_error_pct"] for d in layer["drops"]}
    assert peaks[0.88] == pytest.approx(17.4, abs=1.0)
    assert peaks[0.95] == pytest.approx(17.7, abs=1.0)
