"""A reference series: recalibrate the base model on drops declared free of effects, then search
a data set for an effect relative to that base.

Real data always differ from the model in ways nobody declared (its speed trend, its pulse
shape); without a reference the loop reads that mismatch as an effect. A laboratory's own series
of reference drops (same heights and headforms, same formats, no effect) lets the loop first
refit the base model's free skin constants, the viscoelastic branch of the skin:

- ``skin_relaxation_modulus_pa`` (G1) and ``skin_relaxation_time_s`` (tau), within
  :data:`RELATIVE_BOUNDS` x the preset's value (and the parameter table's envelope),
- ``skin_flow_exponent`` (the branch's power-law dashpot, 1 = linear), within
  :data:`FLOW_EXPONENT_BOUNDS`,

by ``scipy.optimize.least_squares`` on the peak and HIC36 of every reference test (the loop's
scalar residual, :func:`headform_lab.loop.driver.base_fit` on :func:`scalar_summary`: log
ratios over 1 % and 2 %). The recalibrated constants become the loop's base
(``LoopConfig.base_params``) for the search of the data set, and the report records the
calibration under ``reference_calibration``: the constants before and after, which ended at a
bound, and the loop's errors per reference test before and after.

Why peak and HIC36, not the loop's time-series chi2: on the independent generator's data
(:mod:`headform_lab.independent`, a pulse longer than the FE model's) a fit of the chi2 trades the
peak for the pulse's width (adult 376/500/880 mm + child 376 mm: chi2 -41 %, peak error
8.6 -> 14.4 %), and the effect-free control then asks for a gain of 1.10 or a drop height
+60 mm; fitted on peak and HIC36 the control asks for nothing among gain, height and support
(tests/test_reference.py). The skin's viscoelastic effect of the library can still absorb the
remaining shape mismatch (see the tests' expected failures).
"""

from __future__ import annotations

import math
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares

from headform.metrics import hic
from headform.params import RANGES, InvalidParameterError, preset
from headform_lab.effects import effect, fast_cfc_filter
from headform_lab.loop.config import LoopConfig
from headform_lab.loop.dataset import ScalarDataset, ScalarTest, load_dataset
from headform_lab.loop.driver import base_fit, run_loop
from headform_lab.loop.errors import set_errors
from headform_lab.loop.report import LoopResult, jsonable
from headform_lab.records import MeasuredTest

CALIBRATED = ("skin_relaxation_modulus_pa", "skin_relaxation_time_s", "skin_flow_exponent")
"""The base model's free constants, refitted on the reference drops."""
RELATIVE_BOUNDS = (0.1, 10.0)
"""G1 and tau stay within these factors of the preset's value."""
FLOW_EXPONENT_BOUNDS = (1.0, 4.0)
DIFF_STEP = 0.02
"""Finite-difference step in the fit's coordinates (log G1, log tau, m)."""
MAX_NFEV = 40
FIT_TOLERANCE = 1e-4
"""ftol and xtol of the fit (residuals in units of 1-2 % of a peak or HIC: 1e-4 is far below
what the data resolve)."""
SCALAR_UNCERTAINTY_PCT = (1.0, 2.0)
"""Peak and HIC36 uncertainties (%) given to the reference records' scalars."""


def scalar_summary(tests: list[MeasuredTest]) -> ScalarDataset:
    """The peak resultant and HIC36 of each record (CFC 1000 if it is unfiltered), as a scalar
    data set of the loop."""
    rows = []
    for t in tests:
        ar = t.resultant_g
        if t.conditions.filter == "none":
            accel = fast_cfc_filter(t.accel_g, t.conditions.sample_rate_hz, 1000)
            ar = np.sqrt(np.sum(accel**2, axis=1))
        rows.append(ScalarTest(
            name=t.name, conditions=t.conditions, peak_g=float(ar.max()), hic15=None,
            hic36=float(hic(t.time_s, ar, 0.036).value),
            peak_uncertainty_pct=SCALAR_UNCERTAINTY_PCT[0],
            hic_uncertainty_pct=SCALAR_UNCERTAINTY_PCT[1], line=0,
        ))  # fmt: skip
    return ScalarDataset(Path(tests[0].source).parent, ("peak and HIC36 of the records",),
                         tuple(rows))  # fmt: skip


def _coordinates(preset_values: dict[str, float]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(start, lower, upper) of (log G1, log tau, m): G1 and tau within RELATIVE_BOUNDS of the
    preset and within the parameter table's envelope divided by the largest factor of the
    library's viscoelastic effect (which must still be able to scale them)."""
    visco = effect("skin_viscoelasticity")
    lo, hi = [], []
    for name, p, (_, u_hi) in zip(CALIBRATED[:2], visco.parameters, visco.bounds_u, strict=True):
        v = preset_values[name]
        lo.append(math.log(max(RELATIVE_BOUNDS[0] * v, RANGES[name][0] / p.value(-u_hi))))
        hi.append(math.log(min(RELATIVE_BOUNDS[1] * v, RANGES[name][1] / p.value(u_hi))))
    lo.append(max(FLOW_EXPONENT_BOUNDS[0], RANGES["skin_flow_exponent"][0]))
    hi.append(min(FLOW_EXPONENT_BOUNDS[1], RANGES["skin_flow_exponent"][1]))
    x0 = np.array([
        math.log(preset_values[CALIBRATED[0]]),
        math.log(preset_values[CALIBRATED[1]]),
        preset_values[CALIBRATED[2]],
    ])  # fmt: skip
    lo_a, hi_a = np.array(lo), np.array(hi)
    return np.clip(x0, lo_a, hi_a), lo_a, hi_a


def _values(x: np.ndarray) -> dict[str, float]:
    return {
        CALIBRATED[0]: float(math.exp(x[0])),
        CALIBRATED[1]: float(math.exp(x[1])),
        CALIBRATED[2]: float(x[2]),
    }


def calibrate_base(
    reference: list[MeasuredTest] | ScalarDataset, config: LoopConfig | None = None
) -> tuple[dict[str, float], dict]:
    """(the recalibrated constants, the calibration's report) on the reference drops: fitted
    on their peak and HIC36 (:func:`scalar_summary`, the loop's scalar residual); the errors
    reported per test are the loop's (time series: peak, HIC, NRMSE, ISO/TS 18571)."""
    config = (config or LoopConfig()).validate()
    if config.base_params:
        raise InvalidParameterError("base_params", config.base_params, "empty (the preset)")
    t0 = time.perf_counter()
    tests = reference.tests if isinstance(reference, ScalarDataset) else reference
    if not tests:
        raise InvalidParameterError("reference", "an empty data set", "at least one test")
    fitted = reference if isinstance(reference, ScalarDataset) else scalar_summary(reference)
    headforms = sorted({t.conditions.headform for t in tests})
    presets = {h: preset(h) for h in headforms}
    before_values = {n: float(getattr(presets[headforms[0]], n)) for n in CALIBRATED}
    for h in headforms[1:]:
        other = {n: float(getattr(presets[h], n)) for n in CALIBRATED}
        if other != before_values:
            raise InvalidParameterError(
                "reference", headforms, "headforms whose presets share the skin constants"
            )
    x0, lo, hi = _coordinates(before_values)
    evaluations = {"count": 0}

    def residual(x: np.ndarray) -> np.ndarray:
        evaluations["count"] += 1
        overrides = tuple(_values(x).items())
        return base_fit(fitted, replace(config, base_params=overrides))[0]

    r0 = base_fit(fitted, config)[0]
    errors_before = base_fit(reference, config, errors=True)[1]
    sol = least_squares(residual, x0, bounds=(lo, hi), diff_step=DIFF_STEP, max_nfev=MAX_NFEV,
                        x_scale=1.0, ftol=FIT_TOLERANCE, xtol=FIT_TOLERANCE)  # fmt: skip
    after_values = _values(sol.x)
    after_config = replace(config, base_params=tuple(after_values.items()))
    r1 = base_fit(fitted, after_config)[0]
    errors_after = base_fit(reference, after_config, errors=True)[1]
    at_bound = [
        name for name, xi, a, b in zip(CALIBRATED, sol.x, lo, hi, strict=True)
        if min(xi - a, b - xi) < 1e-3 * (b - a)
    ]  # fmt: skip
    names = [t.name for t in tests]
    report = {
        "constants": CALIBRATED,
        "before": before_values,
        "after": after_values,
        "bounds": {name: [_values(lo)[name], _values(hi)[name]] for name in CALIBRATED},
        "at_bound": at_bound,
        "chi2_before": float(r0 @ r0),
        "chi2_after": float(r1 @ r1),
        "measure": "peak and HIC36 of each reference test (log ratios over "
        f"{SCALAR_UNCERTAINTY_PCT[0]:g} % and {SCALAR_UNCERTAINTY_PCT[1]:g} %)",
        "tests": names,
        "per_test": [
            {"name": n, "before": b, "after": a}
            for n, b, a in zip(names, errors_before, errors_after, strict=True)
        ],
        "error_before": set_errors(errors_before),
        "error_after": set_errors(errors_after),
        "evaluations": evaluations["count"],
        "optimizer": sol.message,
        "wall_s": time.perf_counter() - t0,
    }
    return after_values, jsonable(report)


def run_with_reference(
    data: list[MeasuredTest] | ScalarDataset,
    reference: list[MeasuredTest] | ScalarDataset,
    config: LoopConfig | None = None,
) -> LoopResult:
    """Calibrate the base on ``reference`` (:func:`calibrate_base`), then
    :func:`headform_lab.loop.driver.run_loop` on ``data`` relative to it; the report gains
    ``reference_calibration``."""
    config = (config or LoopConfig()).validate()
    values, calibration = calibrate_base(reference, config)
    result = run_loop(data, replace(config, base_params=tuple(values.items())), reference)
    result.report["reference_calibration"] = calibration
    return result


def run_folder_with_reference(
    folder: Path | str, reference_folder: Path | str, config: LoopConfig | None = None
) -> LoopResult:
    """:func:`run_with_reference` on two data set folders
    (:func:`headform_lab.loop.dataset.load_dataset`); the report names the reference folder."""
    result = run_with_reference(load_dataset(folder), load_dataset(reference_folder), config)
    result.report["reference_calibration"]["folder"] = str(reference_folder)
    return result
