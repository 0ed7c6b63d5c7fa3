"""The loop's report: the JSON-ready dict of :func:`build_result` (written as ``report.json`` by
:func:`write_report_json`; ``headform_tools.loop_report`` adds ``report.md`` and the plots), the
diagnostic signatures of a residual and the curves of the plots."""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from headform.params import MODEL_VERSION
from headform_lab.effects import Effect, effect, setup_label
from headform_lab.loop.config import LoopConfig
from headform_lab.loop.dataset import Case, Problem, ScalarDataset, noise_groups, scalar_metrics
from headform_lab.loop.errors import (
    delta_v_m_per_s,
    peak_note,
    scalar_errors,
    series_errors,
    set_errors,
    velocity_change_note,
)
from headform_lab.loop.fitting import Candidate
from headform_lab.loop.selection import Selection
from headform_lab.loop.simulation import simulation_count
from headform_lab.mismatch import base_mismatch
from headform_lab.records import MeasuredTest


@dataclass
class TestCurves:
    """What the report's plots need for one test: ``after_g`` is the chosen effect's output, or
    the best candidate's when the result is ambiguous (``report["plotted_after"]``)."""

    name: str
    time_s: np.ndarray
    measured_g: np.ndarray | None
    before_g: np.ndarray
    after_g: np.ndarray
    window_s: tuple[float, float]
    scalar_measured: dict[str, float] | None = None

    __test__ = False


@dataclass
class LoopResult:
    """The report (JSON-ready dict) and the curves for the plots."""

    report: dict
    curves: list[TestCurves]
    scalar: bool


def build_result(
    problem: Problem,
    data: list[MeasuredTest] | ScalarDataset,
    config: LoopConfig,
    sel: Selection,
    skipped: list[str],
    fixed: list[str],
    failures: dict[str, str],
    sims_start: int,
    t_start: float,
) -> LoopResult:
    """The report (the base model's mismatch, the decision, the ranked candidates, errors before
    and after, per test, the data set, the statistics, the diagnostic signatures) and the curves
    of the plots. ``skipped``: effects the kind of data cannot identify; ``fixed``: the skin
    laws a reference series fixes (not fitted)."""
    scalar, cases = problem.scalar, problem.cases
    null, chosen = sel.null, sel.chosen

    def outputs(c: Candidate) -> list[np.ndarray]:
        return [c.predict_fixed(i, c.fit.shifts_s[i]) for i in range(len(cases))]

    def errors(c: Candidate) -> list[dict[str, float | None]]:
        f = scalar_errors if scalar else series_errors
        return [f(case, y) for case, y in zip(cases, outputs(c), strict=True)]

    before = errors(null)
    after_cand = chosen or null
    after = errors(after_cand)
    ranked_report = [_candidate_entry(sel, c, errors(c), cases) for c in sel.ranked]
    joint_report = [_candidate_entry(sel, c, errors(c), cases) for c in sel.joint]
    per_test = [
        _test_entry(problem, data, i, (null, after_cand), (before[i], after[i]))
        for i in range(len(cases))
    ]
    set_before, set_after = set_errors(before), set_errors(after)
    report = {
        "model_version": MODEL_VERSION,
        "base_mismatch": base_mismatch(per_test),
        "effect": _single_best(sel),
        "claimed_effects": list(sel.claimed),
        "effect_at_bound": sel.at_bound(chosen) if chosen else [],
        "decision": sel.decision,
        "ambiguous_between": sel.ambiguous_with,
        "velocity_change_excluded": sel.velocity_change_excluded,
        "effects_ranked": ranked_report,
        "recalibration": _recalibration_entry(sel, errors, cases),
        "joint_effects_ranked": joint_report,
        "error_before": set_before,
        "error_after": set_after,
        "velocity_change_note": velocity_change_note(set_before, set_after),
        "peak_note": peak_note(set_before, set_after),
        "per_test": per_test,
        "data": _data_entry(problem, data),
        "statistics": _statistics(problem, sel, config),
        "not_identifiable_from_data": skipped,
        "fixed_by_reference": fixed,
        "failed": failures,
        "config": {
            "effects": list(config.effects),
            "verify_top": config.verify_top,
            "refine_rounds": config.refine_rounds,
            "shift_window_s": config.shift_window_s,
            "base_params": dict(config.base_params),
            "recalibrate": config.recalibrates,
            "joint": config.joint,
            "base_law": config.base_law,
        },
        "simulations": simulation_count() - sims_start,
        "wall_s": time.perf_counter() - t_start,
    }
    if not scalar:
        report["signatures"] = {
            "before": signatures(problem, null, outputs(null)),
            "after": signatures(problem, after_cand, outputs(after_cand)),
        }
    if chosen is not None and effect(chosen.name).is_model:
        report["model_change"] = solver_inputs(effect(chosen.name), chosen.values, cases)
    shown = chosen or (sel.claimable[0] if sel.decision == "ambiguous" else null)
    report["plotted_after"] = shown.name
    curves = _curves(problem, outputs(null), outputs(shown))
    report["wall_s"] = time.perf_counter() - t_start
    return LoopResult(report=jsonable(report), curves=curves, scalar=scalar)


def _single_best(sel: Selection) -> str | None:
    """The report's ``effect``: the chosen effect, or of a chosen pair the effect with the
    better dBIC alone (None when nothing is claimed)."""
    if sel.chosen is None:
        return None
    names = [fx.name for fx in effect(sel.chosen.name).components]
    if not names:
        return sel.chosen.name
    singles = [c for c in sel.ranked if c.name in names]
    return min(singles, key=sel.dbic).name if singles else names[0]


def _recalibration_entry(
    sel: Selection, errors: Callable[[Candidate], list[dict[str, float | None]]],
    cases: list[Case],
) -> dict[str, object] | None:
    """The report's ``recalibration``: the recalibration candidate's fit, its dBIC, the rule
    every other claim must meet against it and what it found (None with a reference series)."""
    r = sel.recalibration
    if r is None:
        return None
    fx = effect(r.name)
    best = min((c for c in sel.ranked if not effect(c.name).recalibrates_base), key=sel.dbic,
               default=None)  # fmt: skip
    explains = sel.dbic(r) < -sel.claim_threshold
    if not explains:
        finding = "a recalibration of the base model's skin constants explains nothing significant"
    elif best is not None and sel.beats_recalibration(best):
        finding = (f"the base model's skin constants recalibrated explain dBIC "
                   f"{sel.dbic(r):.1f}; {best.name} explains more, by "
                   f"{-sel.dbic_vs_recalibration(best):.1f}")  # fmt: skip
    else:
        finding = (f"the base model's skin constants recalibrated explain dBIC "
                   f"{sel.dbic(r):.1f}: no other effect explains more by "
                   f"{sel.claim_threshold:g}, so none is claimed over it")  # fmt: skip
    return {
        "name": r.name,
        "constants": list(fx.solver_parameters),
        "parameters": r.values,
        "bounds": {p.name: [p.value(lo), p.value(hi)]
                   for p, (lo, hi) in zip(fx.parameters, fx.bounds_u, strict=True)},
        "at_bound": sel.at_bound(r),
        "delta_bic": sel.dbic(r),
        "chi2": r.fit.chi2,
        "n_parameters": r.k,
        "verified": r.verified,
        "error_after": set_errors(errors(r)),
        "solver_inputs": solver_inputs(fx, r.values, cases),
        "rule": f"a claim of an effect other than a recalibration of the same constants needs "
        f"dBIC at least {sel.claim_threshold:g} below the recalibration's",
        "finding": finding,
        "simulations": r.simulations,
    }  # fmt: skip


def _candidate_entry(
    sel: Selection, c: Candidate, errors: list[dict[str, float | None]], cases: list[Case]
) -> dict[str, object]:
    """One candidate of ``effects_ranked`` or ``joint_effects_ranked`` (``errors``: its errors
    per test)."""
    fx = effect(c.name)
    extra: dict[str, object] = {}
    if fx.components:
        extra = {"components": [f.name for f in fx.components],
                 "delta_bic_vs_components": sel.dbic_vs_components(c),
                 "within_tolerance": fx.within_tolerance(c.fit.u)}  # fmt: skip
    if fx.setup is not None:
        extra = {"setup": fx.setup}
    return {
        "name": c.name,
        "kind": fx.kind,
        "parameters": c.values,
        "score": sel.dbic(c),
        "delta_bic": sel.dbic(c),
        "delta_loo": sel.dloo(c),
        "chi2": c.fit.chi2,
        "n_parameters": c.k,
        "verified": c.verified,
        "claimable": c in sel.claimable,
        "at_bound": sel.at_bound(c),
        "error_after": set_errors(errors),
        "solver_inputs": solver_inputs(fx, c.values, cases) if fx.is_model else None,
        "simulations": c.simulations,
        "note": c.note,
        "refine_log": c.refine_log,
        "delta_bic_vs_recalibration": sel.dbic_vs_recalibration(c),
        "beats_recalibration": sel.beats_recalibration(c),
        **extra,
    }


def _test_entry(
    problem: Problem,
    data: list[MeasuredTest] | ScalarDataset,
    i: int,
    candidates: tuple[Candidate, Candidate],
    errors: tuple[dict[str, float | None], dict[str, float | None]],
) -> dict[str, object]:
    """Test i of ``per_test``: its errors, shifts and chi2 before and after (the current model,
    the chosen effect), and its measured and model results (scalar) or noise floor (series)."""
    case = problem.cases[i]
    null, after_cand = candidates
    entry = {
        "name": case.name,
        "conditions": case.conditions.to_dict(),
        "before": errors[0],
        "after": errors[1],
        "shift_before_s": float(null.fit.shifts_s[i]),
        "shift_after_s": float(after_cand.fit.shifts_s[i]),
        "chi2_before": float(null.fit.chi2_per_test[i]),
        "chi2_after": float(after_cand.fit.chi2_per_test[i]),
    }
    if problem.scalar:
        entry["measured"] = case.scalar.metrics()
        for label, cand in (("model_before", null), ("model_after", after_cand)):
            y = cand.predict_fixed(i, cand.fit.shifts_s[i])
            entry[label] = scalar_metrics(case.time_s, y, tuple(case.scalar.metrics()))
    else:
        entry["noise_floor"] = {
            "source": case.noise.source,
            "duration_s": case.noise.t_end_s - case.noise.t_start_s,
            "n_samples": case.noise.n_samples,
            "n_effective": case.noise.n_effective,
            "axis_std_g": list(case.noise.axis_std_g),
            "axis_mean_g": list(case.noise.axis_mean_g),
            "resultant_rms_g": case.noise.rms_g,
            "pre_trigger_s": max(case.onset_s - float(case.time_s[0]), 0.0),
            "weight_axis_g": [float(v) for v in problem.sigma_axis_g[i]],
        }
        entry["recorded_axes"] = "".join(a for a, m in zip("xyz", case.axis_mask,
                                                           strict=True) if m)  # fmt: skip
        entry["filter_source"] = data[i].filter_source
    entry["reading_notes"] = list(case.notes)
    return entry


def _data_entry(
    problem: Problem, data: list[MeasuredTest] | ScalarDataset
) -> dict[str, object]:
    """The report's ``data``: kind, sources, where the noise floors come from, reading notes."""
    scalar, cases = problem.scalar, problem.cases
    return {
        "kind": "scalar" if scalar else "time series",
        "n_tests": len(cases),
        "sources": list(data.sources) if scalar else [t.source for t in data],
        "noise_floor_sources": None if scalar else {
            src: [c.name for c in cases if c.noise.source == src]
            for src in sorted({c.noise.source for c in cases})
        },
        "reading_notes": [f"{c.name}: {n}" for c in cases for n in c.notes],
    }  # fmt: skip


def _statistics(problem: Problem, sel: Selection, config: LoopConfig) -> dict[str, object]:
    """The report's ``statistics``: chi2 of the current model, n_eff, the dispersion and what it
    says, the thresholds, the noise floor."""
    scalar, cases, sigma = problem.scalar, problem.cases, problem.sigma_axis_g
    dispersion = sel.dispersion
    return {
        "chi2_none": sel.null.fit.chi2,
        "n_effective": problem.n_eff,
        "dispersion": dispersion,
        "remaining_misfit": "none beyond the noise floor" if dispersion < 1.5 else (
            f"the best candidate leaves chi2 {dispersion:.3g} x its degrees of freedom: "
            "no single effect of the library explains the data down to the noise floor"
        ),
        "claim_threshold": config.claim_threshold,
        "ambiguity_margin": config.ambiguity_margin,
        "noise_floor_axis_g": None if scalar else [
            float(v) for v in np.sqrt(np.mean(np.square(sigma), axis=0))
        ],
        "noise_floor_groups": None if scalar else noise_groups(cases, sigma),
        "noise_bandwidth_fraction": None if scalar else [c.rho for c in cases],
    }  # fmt: skip


def _curves(
    problem: Problem, before_out: list[np.ndarray], after_out: list[np.ndarray]
) -> list[TestCurves]:
    return [
        TestCurves(
            name=case.name,
            time_s=case.time_s,
            measured_g=case.measured_g,
            before_g=before_out[i],
            after_g=after_out[i],
            window_s=case.window_s,
            scalar_measured=case.scalar.metrics() if problem.scalar else None,
        )
        for i, case in enumerate(problem.cases)
    ]


def signatures(problem: Problem, cand: Candidate, outputs: list[np.ndarray]) -> dict:
    """Diagnostic signatures of the residual of a candidate (series data)."""
    per_test = []
    rms_pulse, speeds = [], []
    spectrum_sum = None
    freqs = None
    for i, c in enumerate(problem.cases):
        y = outputs[i]
        t = c.time_s
        fs = c.conditions.sample_rate_hz
        r = y - c.measured_g
        lo, hi = c.window_s
        pulse = (t >= lo) & (t <= hi)
        tail = t > hi
        dv_meas = delta_v_m_per_s(c, c.measured_g)
        dv_model = delta_v_m_per_s(c, y)
        lateral_meas = np.sqrt(np.sum(c.measured_g[pulse, :2] ** 2, axis=1))
        lateral_model = np.sqrt(np.sum(y[pulse, :2] ** 2, axis=1))
        spec = np.abs(np.fft.rfft(r - r.mean(axis=0), axis=0)) ** 2
        f = np.fft.rfftfreq(t.size, 1.0 / fs)
        if freqs is None or f.size == freqs.size:
            freqs = f
            spectrum_sum = spec.sum(axis=1) if spectrum_sum is None else spectrum_sum + spec.sum(1)
        energy = spec.sum(axis=1)
        sigma = problem.sigma_axis_g[i]
        n_pre = c.noise.n_samples
        per_test.append({
            "name": c.name,
            "impact_speed_m_per_s": c.speed_m_per_s,
            "delta_v_measured_m_per_s": float(dv_meas),
            "delta_v_model_m_per_s": float(dv_model),
            "delta_v_ratio": float(dv_meas / dv_model) if dv_model > 0 else None,
            "residual_rms_pulse_g": float(np.sqrt(np.mean(r[pulse] ** 2))),
            "residual_high_frequency_fraction": float(energy[f > 1000.0].sum() / energy.sum()),
            "lateral_peak_measured_g": float(lateral_meas.max()),
            "lateral_peak_model_g": float(lateral_model.max()),
            "pre_trigger_mean_g": list(c.noise.axis_mean_g),
            "pre_trigger_mean_significance": [
                float(abs(m) / (s / math.sqrt(max(c.rho * n_pre, 1.0))))
                for m, s in zip(c.noise.axis_mean_g, sigma, strict=True)
            ],
            "tail_rms_over_noise": float(np.sqrt(np.mean((r[tail] / sigma) ** 2)))
            if tail.any() else None,
        })  # fmt: skip
        rms_pulse.append(per_test[-1]["residual_rms_pulse_g"])
        speeds.append(c.speed_m_per_s)
    exponent = None
    if len(set(speeds)) > 1:
        exponent = float(np.polyfit(np.log(speeds), np.log(np.maximum(rms_pulse, 1e-12)), 1)[0])
    peak_hz = float(freqs[1:][np.argmax(spectrum_sum[1:])]) if freqs is not None else None
    return {
        "candidate": cand.name,
        "residual_speed_exponent": exponent,
        "residual_spectrum_peak_hz": peak_hz,
        "per_test": per_test,
    }


def solver_inputs(fx: Effect, values: dict, cases: list[Case]) -> dict[str, object]:
    """The solver inputs the effect changes, for the first test of each set-up: a headform
    input under its name where every set-up's change is the same, under ``SETUP.name`` where it
    is not (a pair with a component restricted to a set-up); a drop condition under
    ``TEST.name``."""
    per_setup: dict[str, dict[str, object]] = {}
    out: dict[str, object] = {}
    firsts = {c.conditions.setup: c for c in reversed(cases)}
    for setup, case in sorted(firsts.items()):
        params, drop = fx.apply_to_test(case.conditions, case.params, case.drop, values)
        base = case.params.to_dict()
        per_setup[setup] = {k: v for k, v in params.to_dict().items() if v != base[k]}
        for key in ("drop_height_m", "impact_angle_deg", "angular_velocity_rad_per_s"):
            if getattr(drop, key) != getattr(case.drop, key):
                out[f"{case.name}.{key}"] = getattr(drop, key)
    changes = list(per_setup.values())
    for key in sorted({k for change in changes for k in change}):
        if all(key in c and c[key] == changes[0].get(key) for c in changes):
            out[key] = changes[0][key]
        else:
            out.update(
                {f"{setup_label(s)}.{key}": c[key] for s, c in per_setup.items() if key in c}
            )
    return out


def jsonable(value: object) -> object:
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return [jsonable(v) for v in value.tolist()]
    if isinstance(value, np.floating | np.integer):
        return value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def write_report_json(result: LoopResult, out_dir: Path | str) -> Path:
    """``out_dir/report.json``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    path = out / "report.json"
    path.write_text(json.dumps(result.report, indent=2) + "\n", encoding="utf-8")
    return path
