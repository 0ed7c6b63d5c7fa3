"""The errors of a model output against a test (peak, HIC15, HIC36 in %, NRMSE of the resultant
over the pulse, NRMSE of the three channels (the vector difference; what an effect on the lateral
channels changes), the ISO/TS 18571 rating, the velocity change over the pulse in %) and over a
set.

The velocity change is the momentum check of a drop: the integral of the specific force over the
pulse window is the headform's velocity change (gravity adds under 0.3 % over a 5 ms window and
is the same in model and record). Its error tells a change of the impact's dissipation (the
rebound) from one of its shape: a stiffness change or a filter of the sensor chain leaves it
almost unchanged, a damping change moves it (the independent sphere's damping x 1.6: -8 %)."""

from __future__ import annotations

import numpy as np

from headform.metrics import hic
from headform.params import G_UNIT_M_PER_S2
from headform_lab.loop.dataset import Case, scalar_metrics
from headform_lab.rating import hic_error_pct, iso18571, nrmse, peak_error_pct

ERROR_KEYS = (
    "peak_pct", "hic15_pct", "hic36_pct", "nrmse", "nrmse_axes", "iso18571", "delta_v_pct",
)  # fmt: skip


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
        "delta_v_pct": delta_v_error_pct(c, model_g),
    }


def delta_v_error_pct(c: Case, model_g: np.ndarray) -> float:
    """Error (%) of ``model_g``'s velocity change over the pulse against the record's."""
    return 100.0 * (delta_v_m_per_s(c, model_g) / delta_v_m_per_s(c, c.measured_g) - 1.0)


def delta_v_m_per_s(c: Case, accel_g: np.ndarray) -> float:
    """Magnitude of the velocity change over the pulse window (m/s): the trapezoidal integral of
    the recorded axes of ``accel_g`` (the test's time grid)."""
    lo, hi = c.window_s
    inside = (c.time_s >= lo) & (c.time_s <= hi)
    impulse = np.trapezoid(accel_g[inside] * c.axis_mask, c.time_s[inside], axis=0)
    return float(np.sqrt(np.sum(impulse**2)) * G_UNIT_M_PER_S2)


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


VELOCITY_CHANGE_FINDING_PCT = 2.0
"""Mean |velocity change error| after the decision above which the report says the data's
momentum is not explained: 13 times the error that 1 g of noise makes over a 5 ms pulse of the
certification drop (0.15 %), and above the difference between the effect-free control and its
reference (under 0.5 %) in the independent study."""


def velocity_change_note(before: dict[str, float | None], after: dict[str, float | None]) -> str:
    """The report's sentence on the set's velocity-change error after the decision: empty when
    it is within :data:`VELOCITY_CHANGE_FINDING_PCT`; else whether the data carry a change of
    the dissipation the decision leaves, or the decision brings in one the data do not have."""
    b, a = before.get("delta_v_pct"), after.get("delta_v_pct")
    if a is None or b is None or a <= VELOCITY_CHANGE_FINDING_PCT:
        return ""
    if a > b + VELOCITY_CHANGE_FINDING_PCT:
        return (
            f"the decision's prediction misses the velocity change over the pulse by {a:.1f} % "
            f"on average where the base model missed it by {b:.1f} %: the claimed effect "
            "matches the pulse's shape but changes a dissipation (a rebound) the data do not "
            "show; a claim to doubt"
        )
    return (
        f"the velocity change over the pulse still differs by {a:.1f} % on average after the "
        f"decision ({b:.1f} % before): the data carry a change of the impact's dissipation (its "
        "rebound) that the decision does not explain"
    )


PEAK_WORSENED_PCT = 0.5
"""Percentage points by which the decision's mean |peak error| may exceed the base model's
before the report says the decision gives up the peak: above the noise's share of a peak error
(0.09-0.18 % on the independent study's effect-free controls)."""


def peak_note(before: dict[str, float | None], after: dict[str, float | None]) -> str:
    """The report's sentence when the decision's prediction misses the resultant's peak by more
    than the base model did (by :data:`PEAK_WORSENED_PCT` points): the effect's fitted values
    trade the peak for the rest of the records (a response of the data the effect's model form
    does not have: a rigid ball's slipping friction under a misalignment's spin, 68 g lateral
    where the FE skin shears at 12 g, traded 1.1 % of peak); empty otherwise."""
    b, a = before.get("peak_pct"), after.get("peak_pct")
    if a is None or b is None or a <= b + PEAK_WORSENED_PCT:
        return ""
    return (
        f"the decision's prediction misses the resultant's peak by {a:.2f} % on average where "
        f"the base model missed it by {b:.2f} %: the fitted effect trades the peak for the "
        "records' other features, a response of the data its model form does not have in full"
    )


def set_errors(per_test: list[dict[str, float | None]]) -> dict[str, float | None]:
    out: dict[str, float | None] = {}
    for key in ERROR_KEYS:
        values = [abs(e[key]) if key.endswith("_pct") else e[key] for e in per_test
                  if e[key] is not None]  # fmt: skip
        out[key] = float(np.mean(values)) if values else None
    return out
