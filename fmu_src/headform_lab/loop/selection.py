"""Selecting the effect: the BIC gain of every candidate over the current model, the
leave-one-test-out gain of the significant ones, and the decision (one effect, a pair of
effects, ambiguous, or none); the statistics are explained in :mod:`headform_lab.loop`.

Three rules beyond the single effects' BIC and leave-one-out:

- **beat the recalibration** (the loop without a reference series): a claim of an effect must
  score a dBIC at least ``claim_threshold`` below the recalibration candidate's
  (:data:`headform_lab.effects.RECALIBRATION`, the base model's own skin constants refitted);
  an effect that only changes those constants (``recalibrates_base``) is exempt: it *is* a
  recalibration;
- **a pair** (:data:`headform_lab.effects.JOINT_EFFECTS`) is named when it is claimable itself
  (dBIC and dLOO below ``-claim_threshold``, inside its range, beating the recalibration) and its
  dBIC is at least ``claim_threshold`` below that of each of its two effects alone and below
  the best single claim's, and each of its two effects is beyond its tolerance
  (:attr:`headform_lab.effects.EffectParameter.tolerance`): the data ask for both. The last
  rule is what keeps a model-form difference in one effect's response from being named as a
  second effect: with a reference series, a drop-height error of another model form was fitted
  better with a gain of 0.989 beside it (1.1 %, within an accelerometer calibration's
  tolerance);
- **the momentum the data show**: when every test is paired with a reference record and the
  base's paired predictions miss the data's velocity change over the pulse by more than
  :data:`~headform_lab.loop.errors.VELOCITY_CHANGE_FINDING_PCT` on average, the data carry a
  change of the impact's momentum, which a short linear filter of unit static gain in the
  measurement chain (``keeps_velocity_change``: the mount resonance) cannot make: such an
  effect is then neither claimed nor a rival (``velocity_change_excluded``). On the
  independent sphere's damping x 1.6 (velocity change -9 %) a mount resonance at the bound of
  its range (1 kHz, damping ratio 0.46, a smoothing of the reference record) outscored the
  viscoelastic change and left the decision ambiguous. The other way round, when the base
  predicts the data's velocity change within that margin, an effect whose fitted prediction
  misses it by more than the margin beyond the base's error changes a dissipation (a rebound)
  the data do not show (the report's "claim to doubt", ``velocity_change_note``): excluded as
  well. Without a reference the base model's own velocity change differs from the data's (the
  FE's restitution is its calibration's), so the rule does not apply.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from headform.params import InvalidParameterError
from headform_lab.effects import RECALIBRATION, Effect, effect
from headform_lab.loop.config import LoopConfig
from headform_lab.loop.dataset import Problem
from headform_lab.loop.errors import VELOCITY_CHANGE_FINDING_PCT, delta_v_error_pct
from headform_lab.loop.fitting import (
    Candidate,
    CandidateFits,
    Predict,
    fit_shifts,
    fixed_at,
    lsq_fit,
    settings_function,
)


@dataclass
class Selection:
    """The scores of the candidates against the current model (``null``) and the decision.

    ``claimable``: the candidates with dBIC and dLOO below ``-claim_threshold``, those inside
    their range first; ``ranked``: the claimable, then the rest by dBIC; ``decision``: "effect"
    (``chosen``), "ambiguous" (``ambiguous_with`` names the best claim and its rivals) or
    "none". ``recalibration``: the recalibration candidate (None with a reference series);
    ``joint``: the pairs by dBIC; ``claimed``: the names of the claimed effects (one, the two
    of a chosen pair, or none)."""

    null: Candidate
    dispersion: float
    log_n: float
    claimable: list[Candidate] = field(default_factory=list)
    ranked: list[Candidate] = field(default_factory=list)
    decision: str = "none"
    chosen: Candidate | None = None
    ambiguous_with: list[str] = field(default_factory=list)
    recalibration: Candidate | None = None
    joint: list[Candidate] = field(default_factory=list)
    claimed: list[str] = field(default_factory=list)
    claim_threshold: float = 10.0
    velocity_change_pct: float | None = None
    """Mean |velocity change error| (%) of the base's paired predictions (None: not every test
    is paired)."""
    velocity_change_excluded: list[str] = field(default_factory=list)
    velocity_change_of: dict[str, float] = field(default_factory=dict)
    """The same error of each significant candidate's fitted prediction (paired tests only)."""

    def excluded(self, c: Candidate) -> bool:
        """Whether the momentum rule (see the module) keeps ``c`` from a claim and a rivalry."""
        if self.velocity_change_pct is None:
            return False
        if self.velocity_change_pct > VELOCITY_CHANGE_FINDING_PCT:
            return effect(c.name).keeps_velocity_change
        after = self.velocity_change_of.get(c.name)
        return after is not None and after > self.velocity_change_pct + VELOCITY_CHANGE_FINDING_PCT

    def dbic(self, c: Candidate) -> float:
        return (c.fit.chi2 - self.null.fit.chi2) / self.dispersion + c.k * self.log_n

    def dloo(self, c: Candidate) -> float | None:
        return None if c.loo_chi2 is None else (c.loo_chi2 - self.null.fit.chi2) / self.dispersion

    def score(self, c: Candidate) -> float:
        """The weaker of dBIC and dLOO (dBIC where the leave-one-out was not run): what ranks
        the claims and what the ambiguity compares. A claim must be supported by the fit of
        every test and by the prediction of each left-out one; a dLOO far better than the dBIC
        flags a full fit stuck in a local minimum (a resonance of dBIC -305 and dLOO -1560)."""
        loo = self.dloo(c)
        return self.dbic(c) if loo is None else max(self.dbic(c), loo)

    @staticmethod
    def at_bound(c: Candidate) -> list[str]:
        return effect(c.name).at_bound(c.fit.u)

    def dbic_vs_recalibration(self, c: Candidate) -> float | None:
        """dBIC of ``c`` minus the recalibration's (None without a recalibration)."""
        if self.recalibration is None:
            return None
        return self.dbic(c) - self.dbic(self.recalibration)

    def beats_recalibration(self, c: Candidate) -> bool:
        """Whether ``c`` may be claimed against the recalibration (see the module)."""
        margin = self.dbic_vs_recalibration(c)
        return margin is None or effect(c.name).recalibrates_base or (
            margin < -self.claim_threshold
        )  # fmt: skip

    def dbic_vs_components(self, c: Candidate) -> float | None:
        """dBIC of a pair minus the better dBIC of its two effects alone (None if either was
        not fitted)."""
        names = [fx.name for fx in effect(c.name).components]
        singles = [s for s in self.ranked if s.name in names]
        if len(singles) != len(names):
            return None
        return self.dbic(c) - min(self.dbic(s) for s in singles)


def fixed_by_reference(problem: Problem, name: str) -> bool:
    """Whether effect ``name`` changes the base model's form (a skin law, alone or in a pair)
    while the tests are paired with a reference series, which fixes that form: such an effect
    is never claimed nor a rival, so the driver does not fit it."""
    paired = any(case.anchor is not None for case in problem.cases)
    return paired and effect(name).base_form


def select(
    problem: Problem, null: Candidate, fits: CandidateFits, config: LoopConfig,
    extra: CandidateFits | None = None,
) -> Selection:  # fmt: skip
    """Score every candidate (dBIC; dLOO for the best ``config.loo_top`` significant ones and
    every rival within the ambiguity margin of the best; with a reference series the driver
    fits no skin law, :func:`fixed_by_reference`) and decide. ``extra`` holds the
    recalibration candidate (:data:`~headform_lab.effects.RECALIBRATION`, by its name) and the
    pairs. The overdispersion c is the smallest chi2 / (n_eff - k) over every candidate (what
    no candidate explains), with k at least the largest k of the single effects (for those,
    the loop's original min chi2 / (n_eff - k_max)); a pair counts its own k."""
    candidates = fits.candidates
    others = dict(extra.candidates) if extra is not None else {}
    recalibration = others.pop(RECALIBRATION.name, None)
    singles = [*candidates.values()] + ([recalibration] if recalibration else [])
    k_max = max([0] + [c.k for c in singles])
    dispersion = max(1.0, min(
        c.fit.chi2 / max(problem.n_eff - max(c.k, k_max), 1.0)
        for c in [null, *singles, *others.values()]
    ))  # fmt: skip
    sel = Selection(null, dispersion, math.log(max(problem.n_eff, 2.0)),
                    recalibration=recalibration if recalibration and recalibration.verified
                    else None, claim_threshold=config.claim_threshold)  # fmt: skip
    dbic, dloo, at_bound = sel.dbic, sel.dloo, sel.at_bound
    sel.velocity_change_pct = paired_velocity_change_error_pct(problem, null)
    if sel.velocity_change_pct is not None:
        for c in [*candidates.values(), *others.values()]:
            if c.verified and dbic(c) < -config.claim_threshold:
                sel.velocity_change_of[c.name] = paired_velocity_change_error_pct(problem, c)

    significant = sorted(
        (c for c in candidates.values() if c.verified and dbic(c) < -config.claim_threshold),
        key=dbic,
    )  # fmt: skip
    for rank, cand in enumerate(significant):
        within = rank and dbic(cand) - dbic(significant[0]) < config.ambiguity_margin
        if rank < config.loo_top or within:
            cand.loo_chi2 = _loo(problem, cand, effect(cand.name), fits.predicts[cand.name],
                                 config)  # fmt: skip

    by_score = sorted(candidates.values(), key=dbic)
    sel.claimable = sorted(
        (c for c in by_score
         if c.verified and dbic(c) < -config.claim_threshold
         and dloo(c) is not None and dloo(c) < -config.claim_threshold
         and sel.beats_recalibration(c) and not sel.excluded(c)),
        key=lambda c: (bool(at_bound(c)), sel.score(c)),
    )  # fmt: skip
    sel.velocity_change_excluded = [
        c.name for c in by_score if sel.excluded(c) and dbic(c) < -config.claim_threshold
    ]  # fmt: skip
    sel.ranked = sel.claimable + [c for c in by_score if c not in sel.claimable]
    if sel.claimable:
        best = sel.claimable[0]
        rivals = [
            c for c in sel.ranked
            if c is not best and dbic(c) < -config.claim_threshold and not sel.excluded(c)
            and sel.score(c) - sel.score(best) < config.ambiguity_margin
        ]  # fmt: skip
        if rivals:
            sel.decision, sel.ambiguous_with = "ambiguous", [best.name] + [c.name for c in rivals]
        else:
            sel.decision, sel.chosen = "effect", best
    if extra is not None:
        _select_pair(problem, sel, others, extra, config)
    sel.claimed = (
        [] if sel.chosen is None
        else [fx.name for fx in effect(sel.chosen.name).components] or [sel.chosen.name]
    )  # fmt: skip
    return sel


def _select_pair(
    problem: Problem, sel: Selection, pairs: dict[str, Candidate], extra: CandidateFits,
    config: LoopConfig,
) -> None:  # fmt: skip
    """Score the pairs (dLOO for the significant ones) and choose the best pair the data ask
    for (see the module), replacing the single effects' decision."""
    thr = config.claim_threshold
    dbic = sel.dbic
    sel.joint = sorted(pairs.values(), key=dbic)
    for cand in sel.joint[: config.loo_top]:
        if cand.verified and dbic(cand) < -thr:
            cand.loo_chi2 = _loo(problem, cand, effect(cand.name), extra.predicts[cand.name],
                                 config)  # fmt: skip
    best_single = min((dbic(c) for c in sel.claimable), default=math.inf)
    for cand in sel.joint:
        versus = sel.dbic_vs_components(cand)
        if (cand.verified and dbic(cand) < -thr and sel.dloo(cand) is not None
                and sel.dloo(cand) < -thr and not sel.at_bound(cand)
                and not effect(cand.name).within_tolerance(cand.fit.u)
                and sel.beats_recalibration(cand) and not sel.excluded(cand)
                and versus is not None and versus < -thr
                and dbic(cand) - best_single < -thr):  # fmt: skip
            sel.decision, sel.chosen, sel.ambiguous_with = "effect", cand, []
            return


def paired_velocity_change_error_pct(problem: Problem, cand: Candidate) -> float | None:
    """Mean over the tests of |velocity change error| (%) of a candidate's fitted predictions
    (the base's: ``null``), when every test is paired with a reference record (the base's
    prediction then differs from the data only by what the data set changed; else None)."""
    if problem.scalar or any(c.anchor is None for c in problem.cases):
        return None
    return float(np.mean([
        abs(delta_v_error_pct(c, cand.predict_fixed(i, float(cand.fit.shifts_s[i]))))
        for i, c in enumerate(problem.cases)
    ]))  # fmt: skip


def _loo(problem: Problem, cand: Candidate, fx: Effect, predict: Predict,
         config: LoopConfig) -> float | None:  # fmt: skip
    """Sum over tests of the chi-square of test i predicted by the effect fitted without it
    (None for a single test: nothing is left to fit on, so nothing can be claimed)."""
    n = len(problem.cases)
    if n < 2:
        return None
    total = 0.0
    settings_of = settings_function(fx) or (lambda u: None)
    for i in range(n):
        others = [j for j in range(n) if j != i]
        if fx.parameters[0].choices:
            best = None
            for index in fx.choices_to_try([problem.cases[j].conditions for j in others]):
                u = np.array([float(index)])
                try:
                    fit = fit_shifts(problem, fixed_at(predict, u), cand.fit.shifts_s[others],
                                     config, others, settings_of(u))  # fmt: skip
                except InvalidParameterError:
                    continue
                if best is None or fit.chi2 < best[0]:
                    best = (fit.chi2, u)
            u = best[1]
        else:
            fit = lsq_fit(problem, predict, fx.n_parameters, fx.bounds_u, cand.fit.u, others,
                          cand.fit.shifts_s[others], config, settings_of)  # fmt: skip
            u = fit.u
        pred = fit_shifts(problem, fixed_at(predict, u), cand.fit.shifts_s[[i]], config, [i],
                          settings_of(u))  # fmt: skip
        total += pred.chi2
    return total
