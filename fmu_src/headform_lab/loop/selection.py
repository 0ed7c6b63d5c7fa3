"""Selecting the effect: the BIC gain of every candidate over the current model, the
leave-one-test-out gain of the significant ones, and the decision (one effect, ambiguous, or
none); the statistics are explained in :mod:`headform_lab.loop`."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from headform.params import InvalidParameterError
from headform_lab.effects import Effect, effect
from headform_lab.loop.config import LoopConfig
from headform_lab.loop.dataset import Problem
from headform_lab.loop.fitting import (
    Candidate,
    CandidateFits,
    Predict,
    fit_shifts,
    fixed_at,
    lsq_fit,
)


@dataclass
class Selection:
    """The scores of the candidates against the current model (``null``) and the decision.

    ``claimable``: the candidates with dBIC and dLOO below ``-claim_threshold``, those inside
    their range first; ``ranked``: the claimable, then the rest by dBIC; ``decision``: "effect"
    (``chosen``), "ambiguous" (``ambiguous_with`` names the best claim and its rivals) or
    "none"."""

    null: Candidate
    dispersion: float
    log_n: float
    claimable: list[Candidate] = field(default_factory=list)
    ranked: list[Candidate] = field(default_factory=list)
    decision: str = "none"
    chosen: Candidate | None = None
    ambiguous_with: list[str] = field(default_factory=list)

    def dbic(self, c: Candidate) -> float:
        return (c.fit.chi2 - self.null.fit.chi2) / self.dispersion + c.k * self.log_n

    def dloo(self, c: Candidate) -> float | None:
        return None if c.loo_chi2 is None else (c.loo_chi2 - self.null.fit.chi2) / self.dispersion

    @staticmethod
    def at_bound(c: Candidate) -> list[str]:
        return effect(c.name).at_bound(c.fit.u)


def select(
    problem: Problem, null: Candidate, fits: CandidateFits, config: LoopConfig
) -> Selection:
    """Score every candidate (dBIC; dLOO for the best ``config.loo_top`` significant ones and
    every rival within the ambiguity margin of the best) and decide."""
    candidates = fits.candidates
    chi2_values = [null.fit.chi2] + [c.fit.chi2 for c in candidates.values()]
    k_max = max([0] + [c.k for c in candidates.values()])
    dispersion = max(1.0, min(chi2_values) / max(problem.n_eff - k_max, 1.0))
    sel = Selection(null, dispersion, math.log(max(problem.n_eff, 2.0)))
    dbic, dloo, at_bound = sel.dbic, sel.dloo, sel.at_bound

    significant = sorted(
        (c for c in candidates.values() if c.verified and dbic(c) < -config.claim_threshold),
        key=dbic,
    )
    for rank, cand in enumerate(significant):
        within = rank and dbic(cand) - dbic(significant[0]) < config.ambiguity_margin
        if rank < config.loo_top or within:
            cand.loo_chi2 = _loo(problem, cand, effect(cand.name), fits.predicts[cand.name],
                                 config)  # fmt: skip

    by_score = sorted(candidates.values(), key=dbic)
    sel.claimable = sorted(
        (c for c in by_score
         if c.verified and dbic(c) < -config.claim_threshold
         and dloo(c) is not None and dloo(c) < -config.claim_threshold),
        key=lambda c: bool(at_bound(c)),
    )  # fmt: skip
    sel.ranked = sel.claimable + [c for c in by_score if c not in sel.claimable]
    if sel.claimable:
        best = sel.claimable[0]
        rivals = [
            c for c in sel.ranked
            if c is not best and dbic(c) < -config.claim_threshold
            and dbic(c) - dbic(best) < config.ambiguity_margin
        ]  # fmt: skip
        if rivals:
            sel.decision, sel.ambiguous_with = "ambiguous", [best.name] + [c.name for c in rivals]
        else:
            sel.decision, sel.chosen = "effect", best
    return sel


def _loo(problem: Problem, cand: Candidate, fx: Effect, predict: Predict,
         config: LoopConfig) -> float:  # fmt: skip
    """Sum over tests of the chi-square of test i predicted by the effect fitted without it."""
    n = len(problem.cases)
    total = 0.0
    for i in range(n):
        others = [j for j in range(n) if j != i]
        if fx.parameters[0].choices:
            best = None
            for index in fx.choices_to_try([problem.cases[j].conditions for j in others]):
                u = np.array([float(index)])
                try:
                    fit = fit_shifts(problem, fixed_at(predict, u), cand.fit.shifts_s[others],
                                     config, others)  # fmt: skip
                except InvalidParameterError:
                    continue
                if best is None or fit.chi2 < best[0]:
                    best = (fit.chi2, u)
            u = best[1]
        else:
            fit = lsq_fit(problem, predict, fx.n_parameters, fx.bounds_u, cand.fit.u, others,
                          cand.fit.shifts_s[others], config)  # fmt: skip
            u = fit.u
        pred = fit_shifts(problem, fixed_at(predict, u), cand.fit.shifts_s[[i]], config, [i])
        total += pred.chi2
    return total
