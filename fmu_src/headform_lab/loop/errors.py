"""The errors of a model output against a test (peak, HIC15, HIC36 in %, NRMSE of the resultant
over the pulse, NRMSE of the three channels (the vector difference; what an effect on the lateral
channels changes), the ISO/TS 18571 rating) and over a set."""

from __future__ import annotations

import numpy as np

from headform.metrics import hic
from headform_lab.loop.dataset import Case, scalar_metrics
from headform_lab.rating import hic_error_pct, iso18571, nrmse, peak_error_pct

ERROR_KEYS = ("peak_pct", "hic15_pct", "hic36_pct", "nrmse", "nrmse_axes", "iso18571")


def series_errors(c: Case, model_g: np.ndarray) -> dict[str, float]:
    t = c.time_s
    meas = np.sqrt(np.sum(c.measured_g**2, axis=1))
    model = np.sqrt(np.sum(model_g**2, axis=1))
    lo, hi = c.window_s
    return {
        "peak_pct": peak_error_pct(float(model.max()), float(meas.max())),
        "hic15_pct": hic_error_pct(hic(t, model, 0.015).value, hic(t, meas, 0.015).value),
        "hic36_pct": hic_error_pct(hic(t, model, 0.036).value, hic(t, meas, 0.036).value),
        "nrmse": nrmse(t, meas, model, t_start_s=lo, t_end_s=hi),
        "nrmse_axes": axes_nrmse(c, model_g),
        "iso18571": iso18571(t, meas, model, t_start_s=lo, t_end_s=hi).overall,
    }


def axes_nrmse(c: Case, model_g: np.ndarray) -> float:
    """RMS over the pulse window of the three channels' vector difference, over the measured
    resultant's peak."""
    lo, hi = c.window_s
    inside = (c.time_s >= lo) & (c.time_s <= hi)
    diff = model_g[inside] - c.measured_g[inside]
    peak = float(np.max(np.sqrt(np.sum(c.measured_g[inside] ** 2, axis=1))))
    return float(np.sqrt(np.mean(np.sum(diff**2, axis=1))) / peak)


def scalar_errors(c: Case, model_g: np.ndarray) -> dict[str, float | None]:
    measured = c.scalar.metrics()
    model = scalar_metrics(c.time_s, model_g, tuple(measured))
    out: dict[str, float | None] = dict.fromkeys(ERROR_KEYS)
    out["peak_pct"] = peak_error_pct(model["peak_g"], measured["peak_g"])
    for key in ("hic15", "hic36"):
        if key in measured:
            out[f"{key}_pct"] = hic_error_pct(model[key], measured[key])
    return out


def set_errors(per_test: list[dict[str, float | None]]) -> dict[str, float | None]:
    out: dict[str, float | None] = {}
    for key in ERROR_KEYS:
        values = [abs(e[key]) if key.endswith("_pct") else e[key] for e in per_test
                  if e[key] is not None]  # fmt: skip
        out[key] = float(np.mean(values)) if values else None
    return out
