"""Fitting the candidates: every effect of the library over the whole series, by least squares
over its unit coordinates and one time shift per test.

Model effects are fitted on a quadratic surrogate (:class:`Surrogate`): the effect's design
points (3 simulations per test for one parameter, 6 for two) give a quadratic interpolation of
the chain output in the unit coordinates; the fitted
point is then simulated ("verified"), the surrogate is shifted to pass through that simulation
(space mapping) and refitted for ``refine_rounds`` more rounds; the leave-one-out refits use the
corrected surrogate. Measurement effects change the measurement chain of the current model's
simulations.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.optimize import least_squares

from headform.params import InvalidParameterError
from headform.solver import SimulationError
from headform_lab.effects import (
    ChainSettings,
    Effect,
    anti_aliased,
    effect,
    mounted_spline,
    sampled_trace,
)
from headform_lab.loop.config import LoopConfig
from headform_lab.loop.dataset import Problem
from headform_lab.loop.simulation import Inputs, prefetch, simulate_trace, simulation_count

LOCAL_WIDTH_U = 0.5
"""Width (unit coordinates) of the weights of the surrogate refit around the best simulation."""
LOCAL_WEIGHT_FLOOR = 1e-3
START_MARGIN = 0.01
"""A fit's start lies at least this fraction of each coordinate's range inside its bounds."""

Predict = Callable[[int, np.ndarray, float], np.ndarray]
SettingsOf = Callable[[np.ndarray], ChainSettings | None]


@dataclass
class Fit:
    u: np.ndarray
    shifts_s: np.ndarray
    chi2_per_test: np.ndarray

    @property
    def chi2(self) -> float:
        return float(self.chi2_per_test.sum())


def lsq_fit(
    problem: Problem,
    predict: Predict,
    k: int,
    bounds_u: tuple[tuple[float, float], ...],
    u0: np.ndarray,
    tests: list[int],
    shifts0_s: np.ndarray,
    config: LoopConfig,
    settings_of: SettingsOf | None = None,
) -> Fit:
    """Least squares over the k unit coordinates and one shift per test (of ``tests``);
    ``settings_of(u)``: the measurement chain change at ``u`` (a measurement effect's), whose
    change of a paired reference record's noise the residual's weights take
    (:meth:`~headform_lab.loop.dataset.Problem.residual`)."""
    n_s = len(tests) if problem.uses_shift else 0
    w_ms = config.shift_window_s * 1e3
    sizes = [problem.residual_size(i) for i in tests]

    def shifts(x: np.ndarray) -> np.ndarray:
        if not n_s:
            return np.array([problem.cases[i].shift0_s for i in tests])
        return np.array([problem.cases[i].shift0_s for i in tests]) + 1e-3 * x[k:]

    def fun(x: np.ndarray) -> np.ndarray:
        u = x[:k]
        s = shifts(x)
        settings = None if settings_of is None else settings_of(u)
        return np.concatenate(
            [problem.residual(i, predict(i, u, s[j]), settings) for j, i in enumerate(tests)]
        )

    x0 = np.concatenate([np.asarray(u0, dtype=float)[:k], np.zeros(n_s)])
    if n_s:
        x0[k:] = np.clip(
            1e3 * (shifts0_s - np.array([problem.cases[i].shift0_s for i in tests])),
            -w_ms, w_ms,
        )  # fmt: skip
    if x0.size:
        lo = np.array([b[0] for b in bounds_u[:k]] + [-w_ms] * n_s)
        hi = np.array([b[1] for b in bounds_u[:k]] + [w_ms] * n_s)
        x0 = np.clip(x0, lo, hi)
        # A start on a bound would be moved only 1e-10 inside, and the trust region's first
        # radius is |x0|: the fit then stops where it starts. Start 1 % of the range inside.
        margin = START_MARGIN * (hi[:k] - lo[:k])
        x0[:k] = np.clip(x0[:k], lo[:k] + margin, hi[:k] - margin)
        kwargs: dict[str, object] = {}
        if n_s and k + n_s > 1:
            sparsity = np.zeros((sum(sizes), k + n_s))
            row = 0
            for j, size in enumerate(sizes):
                sparsity[row : row + size, :k] = 1.0
                sparsity[row : row + size, k + j] = 1.0
                row += size
            kwargs["jac_sparsity"] = sparsity
        sol = least_squares(
            fun, x0, bounds=(lo, hi), diff_step=1e-3, max_nfev=config.max_nfev,
            x_scale=1.0, ftol=1e-6, xtol=1e-6, **kwargs,
        )  # fmt: skip
        x = sol.x
    else:
        x = x0
    r = fun(x)
    chi2 = np.add.reduceat(r * r, np.cumsum([0] + sizes[:-1])) if sizes else np.zeros(0)
    return Fit(u=x[:k].copy(), shifts_s=shifts(x), chi2_per_test=chi2)


class Surrogate:
    """Quadratic model of the chain input over an effect's unit coordinates, per test.

    Before any verification it interpolates the design points. Each verified simulation is
    added as a node; the quadratic is then a weighted least-squares fit centred on the best
    verified point (Gaussian weights of width ``LOCAL_WIDTH_U`` in unit coordinates, so that
    nearby simulations dominate), shifted to pass exactly through that point (space mapping).
    """

    def __init__(self, fx: Effect, problem: Problem, workers: int = 1) -> None:
        self.fx = fx
        self.problem = problem
        self.nodes = [np.array(u, dtype=float) for u in fx.design]
        prefetch([model_inputs(problem, i, fx, u) for u in self.nodes
                  for i in range(len(problem.cases))], workers)  # fmt: skip
        self.splines = [
            [self._spline(i, u) for u in self.nodes] for i in range(len(problem.cases))
        ]
        self.anchor: int | None = None
        self._solve()

    def _spline(self, i: int, u: np.ndarray) -> CubicSpline:
        return model_spline(self.problem, i, self.fx, u)

    def _solve(self) -> None:
        phi = np.array([_quad_terms(u) for u in self.nodes])
        if self.anchor is None:
            self.map = np.linalg.pinv(phi)
            return
        centre = self.nodes[self.anchor]
        d2 = np.array([float(np.sum((u - centre) ** 2)) for u in self.nodes])
        weight = np.maximum(np.exp(-d2 / LOCAL_WIDTH_U**2), LOCAL_WEIGHT_FLOOR)
        self.map = np.linalg.pinv(phi * weight[:, None]) * weight[None, :]

    def weights(self, u: np.ndarray) -> np.ndarray:
        w = _quad_terms(u) @ self.map
        if self.anchor is not None:
            w = w - _quad_terms(self.nodes[self.anchor]) @ self.map
            w[self.anchor] += 1.0
        return w

    def add_verified(self, u: np.ndarray, splines: list[CubicSpline], best: bool) -> None:
        """Add a simulated point (one spline per test); centre on it if it is the best."""
        self.nodes.append(np.asarray(u, dtype=float).copy())
        for i, spline in enumerate(splines):
            self.splines[i].append(spline)
        if best:
            self.anchor = len(self.nodes) - 1
        self._solve()

    def predict(
        self, i: int, u: np.ndarray, shift_s: float, settings: ChainSettings | None = None
    ) -> np.ndarray:
        tilt = self.fx.tilt_deg(self.problem.cases[i].conditions, u)
        return self.problem.output(i, self.splines[i], self.weights(u), shift_s, settings, tilt)


def _quad_terms(u: np.ndarray) -> np.ndarray:
    u = np.asarray(u, dtype=float)
    terms = [1.0, *u]
    for a in range(u.size):
        for b in range(a, u.size):
            terms.append(u[a] * u[b])
    return np.array(terms)


def model_inputs(problem: Problem, i: int, fx: Effect | None, u: np.ndarray) -> Inputs:
    """The solver inputs of test i with the model effect ``fx`` at ``u`` where it applies (an
    effect restricted to a set-up leaves the other set-ups' tests as they are)."""
    c = problem.cases[i]
    if fx is None:
        return c.params, c.drop
    return fx.apply_to_test(c.conditions, c.params, c.drop, fx.values(u))


def model_spline(problem: Problem, i: int, fx: Effect | None, u: np.ndarray) -> CubicSpline:
    """The test's model trace (:func:`model_inputs`) sampled for its chain."""
    c = problem.cases[i]
    trace = simulate_trace(*model_inputs(problem, i, fx, u))
    return sampled_trace(trace.time_s, trace.accel_g, *c.domain_s, c.conditions.sample_rate_hz)


@dataclass
class Candidate:
    """One fitted hypothesis (the current model is the candidate ``None``)."""

    name: str | None
    k: int
    fit: Fit
    values: dict[str, float | str]
    predict_fixed: Callable[[int, float], np.ndarray]
    verified: bool = True
    loo_chi2: float | None = None
    simulations: int = 0
    note: str = ""
    refine_log: list[dict[str, float]] = field(default_factory=list)


def fixed_at(predict: Predict, u: np.ndarray) -> Callable[[int, float], np.ndarray]:
    return lambda i, s: predict(i, u, s)


def fit_shifts(problem: Problem, predict_fixed: Callable, shifts0: np.ndarray,
               config: LoopConfig, tests: list[int] | None = None,
               settings: ChainSettings | None = None) -> Fit:  # fmt: skip
    """The time shifts alone (a prediction without parameters; ``settings``: its chain
    change, as in :func:`lsq_fit`)."""
    tests = list(range(len(problem.cases))) if tests is None else tests
    return lsq_fit(problem, lambda i, u, s: predict_fixed(i, s), 0, (), np.zeros(0), tests,
                   shifts0, config, lambda u: settings)  # fmt: skip


def settings_function(fx: Effect) -> SettingsOf | None:
    """The measurement chain change of ``fx`` at its unit coordinates (None for a model effect
    without a measurement component)."""
    if not fx.is_model:
        return lambda u: fx.chain(fx.values(u))
    if any(not c.is_model for c in fx.components):
        return fx.chain_part
    return None


def null_candidate(problem: Problem, config: LoopConfig) -> Candidate:
    prefetch([(c.params, c.drop) for c in problem.cases], config.n_workers)
    splines = [model_spline(problem, i, None, np.zeros(0)) for i in range(len(problem.cases))]

    def predict_fixed(i: int, s: float) -> np.ndarray:
        return problem.output(i, [splines[i]], np.ones(1), s)

    shifts0 = np.array([c.shift0_s for c in problem.cases])
    fit = fit_shifts(problem, predict_fixed, shifts0, config)
    return Candidate(None, 0, fit, {}, predict_fixed)


def _measurement_candidate(
    problem: Problem, fx: Effect, null: Candidate, config: LoopConfig
) -> Candidate:
    all_tests = list(range(len(problem.cases)))
    predict = measurement_predict(problem, fx)
    if fx.parameters[0].choices:
        best = None
        for index in fx.choices_to_try([c.conditions for c in problem.cases]):
            u = np.array([float(index)])
            try:
                fit = fit_shifts(problem, fixed_at(predict, u), null.fit.shifts_s, config,
                                 settings=fx.chain(fx.values(u)))  # fmt: skip
            except InvalidParameterError:
                continue  # e.g. a record shorter than one period of the class (CFC 60)
            fit.u = u
            if best is None or fit.chi2 < best.chi2:
                best = fit
        return Candidate(fx.name, 1, best, fx.values(best.u), fixed_at(predict, best.u))
    quiet_mean_g = (
        None if problem.scalar
        else np.array([c.noise.axis_mean_g for c in problem.cases]).mean(axis=0)
    )  # fmt: skip
    best = None
    for start in fx.starts(quiet_mean_g):
        fit = lsq_fit(problem, predict, fx.n_parameters, fx.bounds_u, np.array(start), all_tests,
                      null.fit.shifts_s, config, settings_function(fx))  # fmt: skip
        if best is None or fit.chi2 < best.chi2:
            best = fit
    return Candidate(fx.name, fx.n_parameters, best, fx.values(best.u), fixed_at(predict, best.u))


def _model_candidate(
    problem: Problem, fx: Effect, null: Candidate, config: LoopConfig
) -> tuple[Candidate, Surrogate, Predict]:
    """The surrogate fit of a model effect (or of a joint effect with a model component: the
    surrogate covers the model component's coordinates, the measurement component changes the
    chain)."""
    part, index = fx.model_part
    surrogate = Surrogate(part, problem, config.n_workers)
    index_a = np.array(index)

    def predict(i: int, u: np.ndarray, s: float) -> np.ndarray:
        return surrogate.predict(i, u[index_a], s, fx.chain_part(u))

    all_tests = list(range(len(problem.cases)))
    fit = lsq_fit(problem, predict, fx.n_parameters, fx.bounds_u, np.zeros(fx.n_parameters),
                  all_tests, null.fit.shifts_s, config, settings_function(fx))  # fmt: skip
    cand = Candidate(fx.name, fx.n_parameters, fit, fx.values(fit.u),
                     fixed_at(predict, fit.u), verified=False)  # fmt: skip
    return cand, surrogate, predict


def _verify(
    problem: Problem, fx: Effect, cand: Candidate, surrogate: Surrogate, predict: Predict,
    config: LoopConfig,
) -> Candidate:  # fmt: skip
    """Simulate the surrogate's optimum, correct the surrogate through it and refit."""
    part, index = fx.model_part
    index_a = np.array(index)
    all_tests = list(range(len(problem.cases)))
    u = cand.fit.u
    shifts = cand.fit.shifts_s
    best: tuple[float, np.ndarray, list[CubicSpline], Fit] | None = None
    log = []
    for round_no in range(config.refine_rounds + 1):
        prefetch([model_inputs(problem, i, part, u[index_a]) for i in all_tests],
                 config.n_workers)  # fmt: skip
        splines = [model_spline(problem, i, part, u[index_a]) for i in all_tests]
        settings = fx.chain_part(u)
        tilts = _tilts(problem, part, u[index_a])

        def fixed(i: int, s: float, splines: list[CubicSpline] = splines,
                  settings: ChainSettings | None = settings,
                  tilts: list[float] = tilts) -> np.ndarray:  # fmt: skip
            return problem.output(i, [splines[i]], np.ones(1), s, settings, tilts[i])

        true_fit = fit_shifts(problem, fixed, shifts, config, settings=settings)
        log.append({"round": round_no, "u": [float(v) for v in u], "chi2": true_fit.chi2})
        improved = best is None or true_fit.chi2 < best[0]
        surrogate.add_verified(u[index_a], splines, improved)
        if improved:
            best = (true_fit.chi2, u.copy(), splines, true_fit)
        if round_no == config.refine_rounds:
            break
        refit = lsq_fit(problem, predict, fx.n_parameters, fx.bounds_u, best[1],
                        all_tests, best[3].shifts_s, config, settings_function(fx))  # fmt: skip
        if np.max(np.abs(refit.u - best[1])) < 1e-3:
            break
        u, shifts = refit.u, refit.shifts_s
    _, u_best, splines_best, fit_best = best
    fit_best.u = u_best
    settings_best = fx.chain_part(u_best)
    tilts_best = _tilts(problem, part, u_best[index_a])

    def predict_fixed(i: int, s: float) -> np.ndarray:
        return problem.output(i, [splines_best[i]], np.ones(1), s, settings_best, tilts_best[i])

    return Candidate(fx.name, fx.n_parameters, fit_best, fx.values(u_best), predict_fixed,
                     verified=True, refine_log=log)  # fmt: skip


def _tilts(problem: Problem, fx: Effect, u: np.ndarray) -> list[float]:
    """The body frame's tilt of ``fx`` at ``u`` on each test (:meth:`Effect.tilt_deg`)."""
    return [fx.tilt_deg(c.conditions, u) for c in problem.cases]


def measurement_predict(problem: Problem, fx: Effect) -> Predict:
    base = [model_spline(problem, i, None, np.zeros(0)) for i in range(len(problem.cases))]
    aa = []  # the mount acts on the model's trace only where no reference record is paired
    for c in problem.cases:
        trace = simulate_trace(c.params, c.drop)
        aa.append(None if c.anchor is not None else anti_aliased(
            trace.time_s, trace.accel_g, *c.domain_s, c.conditions.sample_rate_hz))  # fmt: skip

    def predict(i: int, u: np.ndarray, s: float) -> np.ndarray:
        settings = fx.chain(fx.values(u))
        if settings.resonance_hz is None or aa[i] is None:
            return problem.output(i, [base[i]], np.ones(1), s, settings)
        spline = mounted_spline(*aa[i], settings)
        return problem.output(i, [spline], np.ones(1), s, replace(settings, resonance_hz=None))

    return predict


@dataclass
class CandidateFits:
    """The fitted candidates by name (in the order fitted), the predictor of each (what the
    leave-one-out refits use) and the effects whose fit or verification failed, with why."""

    candidates: dict[str, Candidate]
    predicts: dict[str, Predict]
    failures: dict[str, str]


def fit_candidates(
    problem: Problem, names: list[str], null: Candidate, config: LoopConfig
) -> CandidateFits:
    """Fit every effect of ``names`` over the whole series, then simulate ("verify") the fitted
    point of the model effects whose surrogate fit ranks among the best ``config.verify_top``."""
    candidates: dict[str, Candidate] = {}
    surrogates: dict[str, tuple[Surrogate, Predict]] = {}
    predicts: dict[str, Predict] = {}
    failures: dict[str, str] = {}
    for name in names:
        fx = effect(name)
        sims0 = simulation_count()
        try:
            if fx.is_model:
                cand, sur, predict = _model_candidate(problem, fx, null, config)
                surrogates[name] = (sur, predict)
                predicts[name] = predict
            else:
                cand = _measurement_candidate(problem, fx, null, config)
        except (SimulationError, InvalidParameterError) as exc:
            failures[name] = f"{type(exc).__name__}: {exc}"
            continue
        cand.simulations = simulation_count() - sims0
        candidates[name] = cand

    order = sorted(candidates, key=lambda n: candidates[n].fit.chi2 + candidates[n].k)
    limit = len(order) if config.verify_top is None else config.verify_top
    for rank, name in enumerate(order):
        fx = effect(name)
        if not fx.is_model or rank >= limit:
            continue
        sims0 = simulation_count()
        try:
            verified = _verify(problem, fx, candidates[name], *surrogates[name], config)
        except (SimulationError, InvalidParameterError) as exc:
            failures[name] = f"verification failed: {type(exc).__name__}: {exc}"
            del candidates[name]
            continue
        verified.simulations = candidates[name].simulations + simulation_count() - sims0
        candidates[name] = verified
    for name in order:
        if name in candidates and effect(name).is_model and not candidates[name].verified:
            candidates[name].note = "surrogate fit, not verified by simulation"
        if name in candidates and not effect(name).is_model:
            predicts[name] = measurement_predict(problem, effect(name))
    return CandidateFits(candidates, predicts, failures)
