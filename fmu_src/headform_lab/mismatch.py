"""The base model's mismatch with a data set, stated as a finding of its own.

Before the loop claims any effect, its report says how the base model differs from the data:
per headform, the mean signed error of the peak and of HIC36 (model minus measured, % of
measured) and, with two or more impact speeds, the least-squares trend of the peak error with
the impact speed (% per m/s). A trend means the base model's speed dependence differs from the
data's, which no effect that is the same in every test can remove; the report says so.
"""

from __future__ import annotations

import math

import numpy as np

from headform.params import GRAVITY_M_PER_S2

TREND_NOTED_PCT_PER_M_PER_S = 2.0
"""A peak-error trend steeper than this (in % per m/s of impact speed) is called out."""


def base_mismatch(per_test: list[dict[str, object]]) -> dict[str, dict[str, object]]:
    """Per headform: ``n_tests``, ``mean_peak_pct``, ``mean_hic36_pct`` (None without HIC),
    ``peak_trend_pct_per_m_per_s`` (None with a single speed), ``by_height`` (height m -> peak
    and HIC36 errors, the mean over the tests at that height) and a one-line ``finding``, from
    the loop's per-test ``before`` errors."""
    groups: dict[str, list[dict[str, object]]] = {}
    for t in per_test:
        groups.setdefault(str(t["conditions"]["headform"]), []).append(t)
    out = {}
    for headform, tests in sorted(groups.items()):
        heights = np.array([float(t["conditions"]["drop_height_m"]) for t in tests])
        peak = np.array([float(t["before"]["peak_pct"]) for t in tests])
        hic = [t["before"]["hic36_pct"] for t in tests]
        hic_values = np.array([float(h) for h in hic if h is not None])
        speeds = np.sqrt(2.0 * GRAVITY_M_PER_S2 * heights)
        trend = None
        if len(set(np.round(speeds, 6))) >= 2:
            trend = float(np.polyfit(speeds, peak, 1)[0])
        by_height = {}
        for h in sorted(set(heights.tolist())):
            at = heights == h
            row_hic = [float(x) for x, a in zip(hic, at, strict=True) if a and x is not None]
            by_height[f"{h:g}"] = {
                "peak_pct": float(peak[at].mean()),
                "hic36_pct": float(np.mean(row_hic)) if row_hic else None,
            }
        mean_hic = float(hic_values.mean()) if hic_values.size else None
        out[headform] = {
            "n_tests": len(tests),
            "mean_peak_pct": float(peak.mean()),
            "mean_hic36_pct": mean_hic,
            "peak_trend_pct_per_m_per_s": trend,
            "by_height": by_height,
            "finding": _finding(headform, float(peak.mean()), mean_hic, trend),
        }
    return out


def _finding(headform: str, peak: float, hic: float | None, trend: float | None) -> str:
    side = "above" if peak > 0.0 else "below"
    text = f"{headform}: the base model's peak is {abs(peak):.1f} % {side} the data on average"
    if hic is not None and math.isfinite(hic):
        text += f" (HIC36 {hic:+.1f} %)"
    if trend is not None:
        text += f"; its peak error changes by {trend:+.1f} % per m/s of impact speed"
        if abs(trend) > TREND_NOTED_PCT_PER_M_PER_S:
            text += (
                ": the base model's speed dependence differs from the data's, which an effect "
                "that is the same in every test cannot remove"
            )
    return text
