"""The loop's driver: a data set in, the report out (:func:`run_loop`), and the base model's
residual on a data set for a recalibration (:func:`base_fit`)."""

from __future__ import annotations

import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from headform_lab.effects import JOINT_EFFECTS, RECALIBRATION, effect, setup_label
from headform_lab.loop.config import LoopConfig
from headform_lab.loop.dataset import ScalarDataset, load_dataset, set_up
from headform_lab.loop.errors import scalar_errors, series_errors
from headform_lab.loop.fitting import CandidateFits, fit_candidates, null_candidate
from headform_lab.loop.pairing import pair
from headform_lab.loop.report import LoopResult, build_result, jsonable
from headform_lab.loop.selection import fixed_by_reference, select
from headform_lab.loop.simulation import simulation_count
from headform_lab.records import MeasuredTest


def run_loop(
    data: list[MeasuredTest] | ScalarDataset,
    config: LoopConfig | None = None,
    reference: list[MeasuredTest] | ScalarDataset | None = None,
) -> LoopResult:
    """Run the loop on a data set (see :mod:`headform_lab.loop`); with ``reference`` (drops
    declared free of effects) every test that has a matching reference test is predicted as
    that record plus the model's change (:mod:`headform_lab.loop.pairing`), and the report
    gains ``pairing``."""
    config = (config or LoopConfig()).validate()
    t_start = time.perf_counter()
    sims_start = simulation_count()
    problem = set_up(data, config)
    pairing = None if reference is None else pair(problem, reference, config)
    null = null_candidate(problem, config)
    effects = [n for n in config.effects if n != config.base_law]
    names = [n for n in effects if not problem.scalar or effect(n).scalar_identifiable]
    skipped = [n for n in effects if n not in names]
    fixed = [n for n in names if fixed_by_reference(problem, n)]
    names = [n for n in names if n not in fixed]
    names += setup_candidates(names, problem.setups)
    fits = fit_candidates(problem, names, null, config)
    extra_names = joint_candidates(names, fits) if config.joint else []
    if config.recalibrates:
        extra_names.insert(0, RECALIBRATION.name)
    extra = fit_candidates(problem, extra_names, null, replace(config, verify_top=None))
    selection = select(problem, null, fits, config, extra)
    failures = {**fits.failures, **extra.failures}
    result = build_result(problem, data, config, selection, skipped, fixed, failures,
                          sims_start, t_start)  # fmt: skip
    if pairing is not None:
        result.report["pairing"] = jsonable(pairing)
    return result


def setup_candidates(names: list[str], setups: tuple[str, ...]) -> list[str]:
    """``NAME@SETUP`` for every set-up effect of ``names`` and every set-up, when the tests
    carry more than one set-up (none otherwise: the effect on every test is the same)."""
    if len(setups) < 2:
        return []
    return [f"{n}@{setup_label(s)}" for n in names if effect(n).setup_effect for s in setups]


def joint_candidates(names: list[str], fits: CandidateFits | None = None) -> list[str]:
    """The declared pairs (:data:`~headform_lab.effects.JOINT_EFFECTS`) whose two effects are
    both among ``names``; and for a pair with a set-up effect, that effect restricted to a
    set-up (``A@SETUP+B``) for each set-up on which the single effect restricted to it fitted
    better (lower chi2, in ``fits``) than on every test: the data point at that set-up."""
    out = []
    chi2 = {} if fits is None else {n: c.fit.chi2 for n, c in fits.candidates.items()}
    for a, b in JOINT_EFFECTS:
        if a not in names or b not in names:
            continue
        out.append(f"{a}+{b}")
        for restricted in (a, b):
            variants = [n for n in chi2 if n.startswith(f"{restricted}@")]
            out += [
                f"{n}+{b}" if restricted == a else f"{a}+{n}"
                for n in variants if restricted in chi2 and chi2[n] < chi2[restricted]
            ]  # fmt: skip
    return out


def base_fit(
    data: list[MeasuredTest] | ScalarDataset, config: LoopConfig | None = None,
    *, errors: bool = False,
) -> tuple[np.ndarray, list[dict[str, float | None]] | None]:  # fmt: skip
    """The base model's (``config.base_params``) noise-weighted residual on a data set at its
    fitted time shifts, whose sum of squares is the loop's chi2 of the current model, and with
    ``errors`` its errors per test (the report's keys); for a recalibration of the base model
    (:mod:`headform_lab.reference`)."""
    config = (config or LoopConfig()).validate()
    problem = set_up(data, config)
    null = null_candidate(problem, config)
    outputs = [null.predict_fixed(i, null.fit.shifts_s[i]) for i in range(len(problem.cases))]
    residual = np.concatenate([problem.residual(i, y) for i, y in enumerate(outputs)])
    if not errors:
        return residual, None
    f = scalar_errors if problem.scalar else series_errors
    return residual, [f(c, y) for c, y in zip(problem.cases, outputs, strict=True)]


def run_folder(folder: Path | str, config: LoopConfig | None = None) -> LoopResult:
    """:func:`run_loop` on a data set folder (:func:`load_dataset`)."""
    return run_loop(load_dataset(folder), config)
