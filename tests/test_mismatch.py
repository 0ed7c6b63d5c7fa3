"""The base model's mismatch with a data set, stated before any claim (headform_lab.mismatch)."""

from __future__ import annotations

import math

import pytest

from headform_lab.mismatch import base_mismatch


def _test(headform: str, height_m: float, peak_pct: float, hic36_pct: float | None) -> dict:
    return {"conditions": {"headform": headform, "drop_height_m": height_m},
            "before": {"peak_pct": peak_pct, "hic36_pct": hic36_pct}}  # fmt: skip


def test_mean_errors_and_the_trend_with_impact_speed() -> None:
    per_test = [_test("adult", 0.376, 5.0, 10.0), _test("adult", 0.95, 20.0, 30.0),
                _test("child", 0.376, -3.0, None)]  # fmt: skip
    m = base_mismatch(per_test)
    adult, child = m["adult"], m["child"]
    assert adult["mean_peak_pct"] == pytest.approx(12.5) and adult["mean_hic36_pct"] == 20.0
    v = [math.sqrt(2 * 9.81 * h) for h in (0.376, 0.95)]
    assert adult["peak_trend_pct_per_m_per_s"] == pytest.approx(15.0 / (v[1] - v[0]), rel=1e-9)
    assert "above" in adult["finding"] and "speed dependence" in adult["finding"]
    assert adult["by_height"]["0.95"] == {"peak_pct": 20.0, "hic36_pct": 30.0}
    # one speed: no trend; no HIC: none stated
    assert child["peak_trend_pct_per_m_per_s"] is None and child["mean_hic36_pct"] is None
    assert "below" in child["finding"] and "HIC36" not in child["finding"]


def test_a_uniform_offset_is_not_a_speed_dependence() -> None:
    m = base_mismatch([_test("adult", h, 4.0, 8.0) for h in (0.2, 0.5, 0.9)])["adult"]
    assert m["peak_trend_pct_per_m_per_s"] == pytest.approx(0.0, abs=1e-9)
    assert "speed dependence" not in m["finding"]
