"""Reference-anchored predictions: each test of a data set predicted as its paired reference
record plus the change an effect makes to the model.

A model never matches a laboratory's drops exactly (its speed trend, its pulse shape); fitting
an effect to the raw difference reads that model-form mismatch as the effect. With a reference
series (drops declared free of effects, at the same headforms, heights and angles, recorded the
same way) the loop predicts test i of the data set as

    y_i(theta, s) = R_i(t - s) + [M_i(theta)(t - s) - M_i(0)(t - s)]

with M_i the model's chain output (:meth:`~headform_lab.loop.dataset.Problem.output`) and R_i
the paired reference record in model time. It does so by subtracting the reference's *mismatch*
D_i = M_i(0) - R_i (the base model against the reference record, at the time shift that best
aligns the two) from every model output: the model then supplies only the effect's change, the
reference the pulse's shape. A measurement effect's chain change is applied to the anchored
record itself (:func:`~headform_lab.effects.record_chain_change`), so it is exact for a gain, an
offset and a mount resonance, not first order in the mismatch.

Pairing rules (:func:`pair`): same headform, drop height within :data:`HEIGHT_TOLERANCE`, impact
angle within :data:`ANGLE_TOLERANCE_DEG`, same sample rate and the same filter as analysed;
reference tests of the data test's own set-up are preferred, and several matching references
(repeats) are averaged. The residual's noise floor becomes that of the difference of two
records, sqrt(sigma_data^2 + sigma_ref^2 / k) per axis. A data test without a matching reference
keeps the model's own prediction (the report lists it). Scalar data sets (peak/HIC only) are not
paired.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicSpline

from headform_lab.loop.config import LoopConfig
from headform_lab.loop.dataset import Case, Problem, ScalarDataset, set_up
from headform_lab.loop.fitting import null_candidate
from headform_lab.records import MeasuredTest

HEIGHT_TOLERANCE = 0.01
"""Relative drop-height difference up to which a reference test pairs with a data test."""
ANGLE_TOLERANCE_DEG = 0.5


@dataclass(frozen=True)
class Anchor:
    """The mismatch D = M(0) - R of the base model against the paired reference records (one
    spline per reference, in model time, averaged on evaluation) and their names."""

    references: tuple[str, ...]
    mismatch: tuple[CubicSpline, ...]

    def __call__(self, model_time_s: np.ndarray) -> np.ndarray:
        """D at the model times (n, 3); zero where no reference record covers them."""
        total = np.zeros((model_time_s.size, 3))
        for spline in self.mismatch:
            total += np.nan_to_num(spline(model_time_s), nan=0.0)
        return total / len(self.mismatch)


def matches(data: Case, ref: Case) -> bool:
    """Whether the reference test ``ref`` pairs with the data test ``data``."""
    a, b = data.conditions, ref.conditions
    return (
        a.headform == b.headform
        and abs(a.drop_height_m - b.drop_height_m) <= HEIGHT_TOLERANCE * a.drop_height_m
        and abs(a.impact_angle_deg - b.impact_angle_deg) <= ANGLE_TOLERANCE_DEG
        and math.isclose(a.mass_kg, b.mass_kg, rel_tol=1e-6)
        and math.isclose(a.diameter_m, b.diameter_m, rel_tol=1e-6)
        and a.sample_rate_hz == b.sample_rate_hz
        and data.analysed_filter == ref.analysed_filter
    )


def pair(
    problem: Problem, reference: list[MeasuredTest] | ScalarDataset, config: LoopConfig
) -> dict[str, object]:
    """Anchor every test of ``problem`` that has a matching reference test (see the module):
    sets its ``anchor`` and widens its noise floor; returns the report's ``pairing`` entry."""
    if problem.scalar or isinstance(reference, ScalarDataset):
        return {
            "paired": False,
            "reason": "scalar data sets are not paired: the model's own prediction is used",
        }
    ref_problem = set_up(reference, config)
    null = null_candidate(ref_problem, config)
    mismatch = []
    for j, c in enumerate(ref_problem.cases):
        s = float(null.fit.shifts_s[j])
        d = null.predict_fixed(j, s) - c.measured_g
        mismatch.append(CubicSpline(c.time_s - s, d, axis=0, extrapolate=False))
    entries, unpaired = [], []
    for i, c in enumerate(problem.cases):
        found = [j for j, r in enumerate(ref_problem.cases) if matches(c, r)]
        setup = c.conditions.setup
        found = [j for j in found if ref_problem.cases[j].conditions.setup == setup] or found
        if not found:
            unpaired.append(c.name)
            continue
        names = tuple(ref_problem.cases[j].name for j in found)
        c.anchor = Anchor(names, tuple(mismatch[j] for j in found))
        ref_var = np.mean([ref_problem.sigma_axis_g[j] ** 2 for j in found], axis=0)
        c.reference_var_g2 = ref_var / len(found)
        problem.sigma_axis_g[i] = np.sqrt(problem.sigma_axis_g[i] ** 2 + c.reference_var_g2)
        entries.append({"test": c.name, "references": list(names)})
    return {
        "paired": bool(entries),
        "prediction": "reference record + (model with the effect - base model)",
        "pairs": entries,
        "unpaired": unpaired,
        "reference_shifts_s": [float(s) for s in null.fit.shifts_s],
    }
