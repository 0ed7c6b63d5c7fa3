"""The measured-data loop: residual -> missing effect -> add it -> error before and after.

Given a data set (a folder of measured drop tests, :mod:`headform_lab.measured`, or a scalar data
set of peak/HIC results, :func:`read_scalar_dataset`), :func:`run_loop`

1. simulates every test at its declared conditions with the current model and passes the result
   through the measurement chain of :mod:`headform_lab.effects` (anti-alias, sampling on the test's
   own sample instants, the declared CFC filter); an unfiltered record is CFC 1000-filtered on
   both sides. Time is aligned by contact onset, then refined: every fit below carries one time
   shift per test as a nuisance parameter (within +-0.5 ms of the onset alignment);
2. computes the residual and the errors per test and for the set (peak, HIC15, HIC36 in %, the
   NRMSE of the resultant over the pulse, the ISO/TS 18571 rating, :mod:`headform_lab.rating`) and
   the noise floor from the record's quiet segment (pre-trigger, else the free flight after
   the rebound, else the tail: :func:`headform_lab.measured.record_noise_floor`; per axis,
   pooled over the tests of one sample rate and filter), plus the
   diagnostic signatures (delta-v against the model's, residual scaling with impact speed,
   residual spectrum, lateral channels, pre-trigger level, tail after the pulse);
3. fits every effect of the library over the whole series and ranks them. The statistic is the
   noise-weighted chi-square of all samples and axes, chi2 = rho sum ((model - measured) /
   sigma_axis)^2, where rho = n_eff / n is the white-noise bandwidth fraction of the declared
   filter (the record's samples are correlated by the filter; for residuals within the
   filter's pass band rho chi2 is the exact Gaussian log-likelihood ratio). With
   c = max(1, min chi2 / (n_eff - k)) (quasi-likelihood overdispersion: what no candidate
   explains inflates the noise), the score of an effect is its BIC gain over the current model,
   dBIC = (chi2_effect - chi2_none) / c + k ln n_eff, and its leave-one-test-out gain is
   dLOO = (sum_i chi2_i(fitted without test i) - chi2_none) / c. An effect is claimed when both
   are below -10 (strong evidence). A claim whose fitted parameter ended at a bound of its range
   is not a clean claim: it ranks below every claim inside its range (``effects_ranked`` lists
   the claims inside their range by dBIC, then those at a bound, then the rest), and when it is
   the one chosen, ``effect_at_bound`` names its parameters at the bound (the data ask for more
   than the range allows: another cause, or a range to widen). When another effect with dBIC
   below -10 comes within 10 of the chosen claim's dBIC (or beats it), the result is
   "ambiguous" (and no effect is added); when nothing is claimable, "none";
4. the chosen effect is added (model effects: the fitted solver inputs, which are real solver
   parameters; measurement effects: the corrected measurement chain) and the errors are
   reported before and after.

Model effects are fitted on a quadratic surrogate: the effect's design points (3 simulations
per test for one parameter, 6 for two) give a quadratic interpolation of the chain output in
the unit coordinates; the fitted point is then simulated ("verified"), the surrogate is shifted
to pass through that simulation (space mapping) and refitted for ``refine_rounds`` more rounds.
Every reported score and error of a verified effect comes from real simulations; the
leave-one-out refits use the corrected surrogate. Simulations are cached by their inputs
(frozen parameter dataclasses), so the design points are shared between data sets.
"""

from __future__ import annotations

import csv
import json
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from functools import lru_cache
from pathlib import Path

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.optimize import least_squares

from headform.metrics import hic
from headform.params import (
    G_UNIT_M_PER_S2,
    GRAVITY_M_PER_S2,
    MODEL_VERSION,
    DropConditions,
    HeadformParams,
    InvalidParameterError,
)
from headform.solver import SimulationError, simulate_drop
from headform_lab.effects import (
    EFFECT_NAMES,
    ChainSettings,
    Effect,
    anti_aliased,
    effect,
    fast_cfc_filter,
    lab_processing,
    mounted_spline,
    noise_bandwidth_fraction,
    sample_splines,
    sampled_trace,
)
from headform_lab.measured import NoiseFloor, contact_onset_s, read_dataset, record_noise_floor
from headform_lab.mismatch import base_mismatch
from headform_lab.rating import hic_error_pct, iso18571, nrmse, peak_error_pct
from headform_lab.records import FILTERS, HEADFORMS, DataFormatError, MeasuredTest, TestConditions

SCALAR_FILE = "scalar_results.csv"
"""A data set folder holding this file is a scalar data set (peak/HIC per test)."""
ONSET_FRACTION = 0.05
"""Contact onset and pulse end: the resultant crossing 5 % of its peak."""
ONSET_MIN_DURATION_S = 2.0e-4
PULSE_MARGIN_S = 5.0e-4
"""The pulse window extends this far before the onset and after the pulse end."""
ALIGN_FALLBACK_FRACTION = 0.5
"""A record that starts above 5 % of its peak (exported from a trigger inside the rise) is
aligned on the resultant's rise through this fraction of its peak instead."""
MIN_NOISE_G = 1.0e-3
"""Lower bound of the noise floor per axis (a noise-free record would give infinite weights)."""
SCALAR_SPAN_S = (-2.0e-3, 1.6e-2)
"""Model-time span of the synthetic record on which scalar results are computed."""
SIM_CACHE_SIZE = 4096
LOCAL_WIDTH_U = 0.5
"""Width (unit coordinates) of the weights of the surrogate refit around the best simulation."""
LOCAL_WEIGHT_FLOOR = 1e-3


# ---------------------------------------------------------------------- simulations
@dataclass(frozen=True)
class ModelTrace:
    """Raw solver accelerometer (body frame, g) on the solver's uniform time grid."""

    time_s: np.ndarray
    accel_g: np.ndarray
    peak_g: float
    wall_s: float


_SIMULATIONS = {"count": 0, "wall_s": 0.0}


@lru_cache(maxsize=SIM_CACHE_SIZE)
def simulate_trace(params: HeadformParams, conditions: DropConditions) -> ModelTrace:
    """One drop (cached by its frozen inputs); the arrays are read-only."""
    result = simulate_drop(params, conditions)
    _SIMULATIONS["count"] += 1
    _SIMULATIONS["wall_s"] += result.wall_s
    t = result.time_s.copy()
    a = result.accel_body_g.copy()
    t.setflags(write=False)
    a.setflags(write=False)
    return ModelTrace(t, a, result.peak_g, result.wall_s)


def simulation_count() -> int:
    """Simulations run so far in this process (cache misses of :func:`simulate_trace`)."""
    return int(_SIMULATIONS["count"])


# ---------------------------------------------------------------------- configuration
@dataclass(frozen=True)
class LoopConfig:
    """Settings of the loop.

    ``verify_top``: model effects whose surrogate fit ranks among the best this many candidates
    are simulated at their fitted point (None: every model effect). ``refine_rounds``: surrogate
    corrections after the first verification. ``loo_top``: the leave-one-test-out check runs for
    this many of the significant candidates with the best dBIC (and for every rival within the
    ambiguity margin of the best). ``base_params``: (field, value) pairs of
    :class:`~headform.params.HeadformParams` that replace the preset's in every test's base model
    (a recalibrated base, :mod:`headform_lab.reference`); empty: the preset.
    """

    effects: tuple[str, ...] = EFFECT_NAMES
    verify_top: int | None = None
    refine_rounds: int = 2
    claim_threshold: float = 10.0
    ambiguity_margin: float = 10.0
    shift_window_s: float = 5.0e-4
    loo_top: int = 3
    max_nfev: int = 200
    base_params: tuple[tuple[str, float], ...] = ()

    def validate(self) -> LoopConfig:
        for name in self.effects:
            effect(name)
        fields = set(HeadformParams.__dataclass_fields__)
        for item in self.base_params:
            if len(item) != 2 or item[0] not in fields or item[0] == "headform":
                raise InvalidParameterError(
                    "base_params", item, "(name, value) pairs of HeadformParams fields"
                )
        if self.verify_top is not None and self.verify_top < 0:
            raise InvalidParameterError("verify_top", self.verify_top, "None or >= 0")
        if self.refine_rounds < 0:
            raise InvalidParameterError("refine_rounds", self.refine_rounds, ">= 0")
        for name in ("claim_threshold", "ambiguity_margin", "shift_window_s"):
            if not getattr(self, name) > 0.0:
                raise InvalidParameterError(name, getattr(self, name), "> 0")
        return self


# ---------------------------------------------------------------------- scalar data sets
SCALAR_COLUMNS = (
    "name", "headform", "drop_height_m", "impact_angle_deg", "sample_rate_hz", "filter",
    "peak_g", "hic15", "hic36", "peak_uncertainty_pct", "hic_uncertainty_pct",
)  # fmt: skip


@dataclass(frozen=True)
class ScalarTest:
    """Scalar results of one drop: peak resultant (g) and HIC15/HIC36 (None when not given),
    with their one-sigma uncertainties in % of the value."""

    name: str
    conditions: TestConditions
    peak_g: float
    hic15: float | None
    hic36: float | None
    peak_uncertainty_pct: float
    hic_uncertainty_pct: float
    line: int

    __test__ = False

    def metrics(self) -> dict[str, float]:
        out = {"peak_g": self.peak_g}
        if self.hic15 is not None:
            out["hic15"] = self.hic15
        if self.hic36 is not None:
            out["hic36"] = self.hic36
        return out


@dataclass(frozen=True)
class ScalarDataset:
    """A scalar data set: its tests and the ``# source:`` lines of its file."""

    path: Path
    sources: tuple[str, ...]
    tests: tuple[ScalarTest, ...]


def read_scalar_dataset(folder: Path | str) -> ScalarDataset:
    """Read ``folder/scalar_results.csv``.

    The file starts with one or more ``# source: ...`` lines (where the numbers come from), then
    the header :data:`SCALAR_COLUMNS` and one row per test; ``hic15`` or ``hic36`` may be empty
    (not both). Errors name the file and line.
    """
    path = Path(folder) / SCALAR_FILE
    if not path.is_file():
        raise DataFormatError(path, None, "scalar data set file does not exist")
    lines = path.read_text(encoding="utf-8").splitlines()
    sources = []
    k = 0
    while k < len(lines) and lines[k].startswith("#"):
        text = lines[k][1:].strip()
        if text.startswith("source:"):
            sources.append(text[len("source:") :].strip())
        k += 1
    if not sources:
        raise DataFormatError(path, 1, "a scalar data set must start with '# source: ...' lines")
    if k >= len(lines):
        raise DataFormatError(path, k + 1, "missing header line")
    header = tuple(c.strip() for c in lines[k].split(","))
    if header != SCALAR_COLUMNS:
        raise DataFormatError(path, k + 1, f"header must be {','.join(SCALAR_COLUMNS)!r}")
    tests = []
    names = set()
    for line_no, row in enumerate(csv.reader(lines[k + 1 :]), start=k + 2):
        if not row or not "".join(row).strip():
            continue
        if len(row) != len(SCALAR_COLUMNS):
            raise DataFormatError(
                path, line_no, f"expected {len(SCALAR_COLUMNS)} columns, got {len(row)}"
            )
        cells = dict(zip(SCALAR_COLUMNS, (c.strip() for c in row), strict=True))
        tests.append(_scalar_row(path, line_no, cells))
        if cells["name"] in names:
            raise DataFormatError(path, line_no, f"test name {cells['name']!r} repeated")
        names.add(cells["name"])
    if not tests:
        raise DataFormatError(path, None, "no test rows")
    return ScalarDataset(path, tuple(sources), tuple(tests))


def _scalar_row(path: Path, line_no: int, cells: dict[str, str]) -> ScalarTest:
    def number(key: str, optional: bool = False) -> float | None:
        text = cells[key]
        if text == "" and optional:
            return None
        try:
            value = float(text)
        except ValueError:
            raise DataFormatError(path, line_no, f"{key}: not a number: {text!r}") from None
        if not (math.isfinite(value) and value > 0.0) and key != "impact_angle_deg":
            raise DataFormatError(path, line_no, f"{key}: must be a finite value > 0, not {text}")
        return value

    if cells["headform"] not in HEADFORMS:
        raise DataFormatError(path, line_no, f"headform must be one of {list(HEADFORMS)}")
    if cells["filter"] not in FILTERS:
        raise DataFormatError(path, line_no, f"filter must be one of {list(FILTERS)}")
    hic15, hic36 = number("hic15", True), number("hic36", True)
    if hic15 is None and hic36 is None:
        raise DataFormatError(path, line_no, "give hic15 or hic36 (or both)")
    try:
        conditions = TestConditions(
            headform=cells["headform"],
            drop_height_m=number("drop_height_m"),
            sample_rate_hz=number("sample_rate_hz"),
            filter=cells["filter"],
            impact_angle_deg=number("impact_angle_deg"),
        )
    except InvalidParameterError as exc:
        raise DataFormatError(path, line_no, str(exc)) from None
    return ScalarTest(
        name=cells["name"],
        conditions=conditions,
        peak_g=number("peak_g"),
        hic15=hic15,
        hic36=hic36,
        peak_uncertainty_pct=number("peak_uncertainty_pct"),
        hic_uncertainty_pct=number("hic_uncertainty_pct"),
        line=line_no,
    )


def load_dataset(folder: Path | str) -> list[MeasuredTest] | ScalarDataset:
    """A scalar data set if the folder holds ``scalar_results.csv`` (and nothing else but
    documentation), else the measured tests of :func:`headform_lab.measured.read_dataset`."""
    folder = Path(folder)
    if (folder / SCALAR_FILE).is_file():
        for path in sorted(folder.iterdir()):
            if path.name != SCALAR_FILE and path.suffix.lower() not in (".md", ".txt"):
                raise DataFormatError(
                    path, None, f"a scalar data set folder holds only {SCALAR_FILE} and docs"
                )
        return read_scalar_dataset(folder)
    return read_dataset(folder)


# ---------------------------------------------------------------------- problem set-up
@dataclass
class _Case:
    """One test as the loop sees it."""

    name: str
    conditions: TestConditions
    params: HeadformParams
    drop: DropConditions
    time_s: np.ndarray
    measured_g: np.ndarray | None
    analysis_cfc: int | None
    rho: float
    onset_s: float
    window_s: tuple[float, float]
    domain_s: tuple[float, float]
    shift0_s: float
    noise: NoiseFloor | None = None
    scalar: ScalarTest | None = None
    onset_fraction: float = ONSET_FRACTION
    axis_mask: np.ndarray = field(default_factory=lambda: np.ones(3, dtype=bool))
    notes: tuple[str, ...] = ()

    @property
    def speed_m_per_s(self) -> float:
        return math.sqrt(2.0 * GRAVITY_M_PER_S2 * self.conditions.drop_height_m)


Predict = Callable[[int, np.ndarray, float], np.ndarray]


class _Problem:
    """The tests, their weights and the residual of a model output against each."""

    def __init__(self, cases: list[_Case], scalar: bool, sigma_axis_g: np.ndarray) -> None:
        """``sigma_axis_g`` is (n_tests, 3): the noise floor per test and axis."""
        self.cases = cases
        self.scalar = scalar
        self.sigma_axis_g = sigma_axis_g
        self.uses_shift = not scalar
        self.n_eff = (
            float(sum(len(c.scalar.metrics()) for c in cases))
            if scalar
            else float(sum(c.rho * int(c.axis_mask.sum()) * c.time_s.size for c in cases))
        )

    def output(
        self, i: int, splines: list[CubicSpline], weights: np.ndarray, shift_s: float,
        settings: ChainSettings | None = None,
    ) -> np.ndarray:  # fmt: skip
        """Model chain output for test i on its sample instants (zero on the axes the test did
        not record, as the measured record is)."""
        c = self.cases[i]
        fs = c.conditions.sample_rate_hz
        y = sample_splines(splines, weights, c.time_s, shift_s)
        y = lab_processing(y, fs, c.conditions.filter, settings)
        if c.analysis_cfc is not None:
            y = fast_cfc_filter(y, fs, c.analysis_cfc)
        if not c.axis_mask.all():
            y = y * c.axis_mask
        return y

    def residual(self, i: int, y: np.ndarray) -> np.ndarray:
        c = self.cases[i]
        if not self.scalar:
            return ((y - c.measured_g) * (math.sqrt(c.rho) / self.sigma_axis_g[i])).ravel()
        model = _scalar_metrics(c.time_s, y, tuple(c.scalar.metrics()))
        out = []
        for key, measured in c.scalar.metrics().items():
            unc = c.scalar.peak_uncertainty_pct if key == "peak_g" else c.scalar.hic_uncertainty_pct
            out.append(math.log(max(model[key], 1e-9) / measured) / (0.01 * unc))
        return np.array(out)

    def residual_size(self, i: int) -> int:
        c = self.cases[i]
        return len(c.scalar.metrics()) if self.scalar else 3 * c.time_s.size


def _scalar_metrics(t: np.ndarray, y: np.ndarray, keys: tuple[str, ...]) -> dict[str, float]:
    ar = np.sqrt(np.sum(y * y, axis=1))
    out = {"peak_g": float(ar.max())}
    for key, window in (("hic15", 0.015), ("hic36", 0.036)):
        if key in keys:
            out[key] = float(hic(t, ar, window).value)
    return out


def _onset(time_s: np.ndarray, ar: np.ndarray, where: str) -> tuple[float, float]:
    """(contact onset, fraction of the peak it is taken at): the rise through 5 % of the peak,
    or through :data:`ALIGN_FALLBACK_FRACTION` of it when the record starts above 5 %."""
    peak = float(ar.max())
    fraction = ONSET_FRACTION if ar[0] < ONSET_FRACTION * peak else ALIGN_FALLBACK_FRACTION
    try:
        onset = contact_onset_s(time_s, ar, fraction * peak, min_duration_s=ONSET_MIN_DURATION_S)
    except ValueError as exc:
        raise DataFormatError(
            where, None, f"no contact onset found (the pulse's rise is not recorded): {exc}"
        ) from None
    return onset, fraction


def _base_params(cond: TestConditions, config: LoopConfig) -> HeadformParams:
    """The test's base model: its preset with ``config.base_params``."""
    return replace(cond.headform_params(), **dict(config.base_params)).validate()


def _series_case(test: MeasuredTest, config: LoopConfig) -> _Case:
    cond = test.conditions
    fs = cond.sample_rate_hz
    analysis = 1000 if cond.filter == "none" else None
    accel = test.accel_g if analysis is None else fast_cfc_filter(test.accel_g, fs, analysis)
    if not test.axis_mask.all():
        accel = accel * test.axis_mask
    filtered = (
        test
        if analysis is None
        else MeasuredTest(test.name, cond, test.time_s, accel, source=test.source,
                          axes=test.axes)  # fmt: skip
    )
    ar = filtered.resultant_g
    threshold = ONSET_FRACTION * float(ar.max())
    where = test.source or test.name
    onset, fraction = _onset(test.time_s, ar, where)
    after = np.flatnonzero((ar >= threshold) & (test.time_s > onset))
    end = float(test.time_s[after[-1]]) if after.size else onset
    rho = noise_bandwidth_fraction(cond.filter if analysis is None else "CFC1000", fs)
    noise = record_noise_floor(filtered, onset, end, bandwidth_fraction=rho)
    lo = max(float(test.time_s[0]), onset - PULSE_MARGIN_S)
    hi = min(float(test.time_s[-1]), end + PULSE_MARGIN_S)
    params, drop = _base_params(cond, config), cond.drop_conditions()
    notes = list(test.notes)
    if fraction != ONSET_FRACTION:
        notes.append(
            f"the record starts at {ar[0]:.4g} g, above 5 % of its {ar.max():.4g} g peak: "
            f"aligned on the rise through {fraction:.0%} of the peak"
        )
    if noise.note:
        notes.append(f"noise floor: {noise.note}")
    return _Case(
        name=test.name,
        conditions=cond,
        params=params,
        drop=drop,
        time_s=np.asarray(test.time_s),
        measured_g=np.asarray(accel),
        analysis_cfc=analysis,
        rho=rho,
        onset_s=onset,
        window_s=(lo, hi),
        domain_s=(0.0, 0.0),
        shift0_s=0.0,
        noise=noise,
        onset_fraction=fraction,
        axis_mask=test.axis_mask,
        notes=tuple(notes),
    )


def _chain_key(c: _Case) -> tuple[float, str]:
    return (c.conditions.sample_rate_hz, "CFC1000" if c.analysis_cfc else c.conditions.filter)


def _pooled_noise(cases: list[_Case]) -> np.ndarray:
    """Noise floor (n_tests, 3) per test and axis: the RMS over the tests of the same chain
    (sample rate and filter as analysed, which set the noise a laboratory's amplifier leaves)
    that recorded the axis, at least :data:`MIN_NOISE_G`."""
    var = np.array([np.square(c.noise.axis_std_g) for c in cases])
    mask = np.array([c.axis_mask for c in cases])
    keys = [_chain_key(c) for c in cases]
    out = np.empty((len(cases), 3))
    for key in set(keys):
        group = np.array([k == key for k in keys])
        count = mask[group].sum(axis=0)
        total = (var[group] * mask[group]).sum(axis=0)
        pooled = np.where(count > 0, total / np.maximum(count, 1), 0.0)
        out[group] = np.maximum(np.sqrt(pooled), MIN_NOISE_G)
    return out


def _noise_groups(cases: list[_Case], sigma: np.ndarray) -> list[dict[str, object]]:
    groups: dict[tuple[float, str], list[int]] = {}
    for i, c in enumerate(cases):
        groups.setdefault(_chain_key(c), []).append(i)
    return [
        {"sample_rate_hz": rate, "filter": filt, "tests": [cases[i].name for i in members],
         "axis_g": [float(v) for v in sigma[members[0]]]}
        for (rate, filt), members in sorted(groups.items())
    ]  # fmt: skip


def _scalar_case(test: ScalarTest, config: LoopConfig) -> _Case:
    cond = test.conditions
    fs = cond.sample_rate_hz
    t = SCALAR_SPAN_S[0] + np.arange(int(round((SCALAR_SPAN_S[1] - SCALAR_SPAN_S[0]) * fs))) / fs
    return _Case(
        name=test.name,
        conditions=cond,
        params=_base_params(cond, config),
        drop=cond.drop_conditions(),
        time_s=t,
        measured_g=None,
        analysis_cfc=1000 if cond.filter == "none" else None,
        rho=1.0,
        onset_s=0.0,
        window_s=(float(t[0]), float(t[-1])),
        domain_s=(float(t[0]), float(t[-1])),
        shift0_s=0.0,
        scalar=test,
    )


def _align(problem: _Problem, config: LoopConfig) -> None:
    """Initial shift per test from the contact onsets; spline domains that cover the shift
    window."""
    w = config.shift_window_s
    for i, c in enumerate(problem.cases):
        trace = simulate_trace(c.params, c.drop)
        t_end = float(trace.time_s[-1])
        guess = c.onset_s
        lo, hi = float(c.time_s[0]) - guess, float(c.time_s[-1]) - guess
        spline = sampled_trace(trace.time_s, trace.accel_g, min(lo, -1e-3), max(hi, t_end),
                               c.conditions.sample_rate_hz)  # fmt: skip
        c.domain_s = (min(lo, -1e-3) - 1e-3, max(hi, t_end) + 1e-3)
        y = problem.output(i, [spline], np.ones(1), guess)
        ar = np.sqrt(np.sum(y * y, axis=1))
        try:
            onset_model = contact_onset_s(c.time_s, ar, c.onset_fraction * float(ar.max()),
                                          min_duration_s=ONSET_MIN_DURATION_S)  # fmt: skip
        except ValueError as exc:
            raise DataFormatError(
                c.name, None, f"the model's pulse cannot be aligned with the record: {exc}"
            ) from None
        c.shift0_s = guess + (c.onset_s - onset_model)
        c.domain_s = (
            float(c.time_s[0]) - c.shift0_s - w - 1e-3,
            float(c.time_s[-1]) - c.shift0_s + w + 1e-3,
        )


# ---------------------------------------------------------------------- fitting
@dataclass
class _Fit:
    u: np.ndarray
    shifts_s: np.ndarray
    chi2_per_test: np.ndarray

    @property
    def chi2(self) -> float:
        return float(self.chi2_per_test.sum())


def _fit(
    problem: _Problem,
    predict: Predict,
    k: int,
    bounds_u: tuple[tuple[float, float], ...],
    u0: np.ndarray,
    tests: list[int],
    shifts0_s: np.ndarray,
    config: LoopConfig,
) -> _Fit:
    """Least squares over the k unit coordinates and one shift per test (of ``tests``)."""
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
        return np.concatenate(
            [problem.residual(i, predict(i, u, s[j])) for j, i in enumerate(tests)]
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
    return _Fit(u=x[:k].copy(), shifts_s=shifts(x), chi2_per_test=chi2)


class _Surrogate:
    """Quadratic model of the chain input over an effect's unit coordinates, per test.

    Before any verification it interpolates the design points. Each verified simulation is
    added as a node; the quadratic is then a weighted least-squares fit centred on the best
    verified point (Gaussian weights of width ``LOCAL_WIDTH_U`` in unit coordinates, so that
    nearby simulations dominate), shifted to pass exactly through that point (space mapping).
    """

    def __init__(self, fx: Effect, problem: _Problem) -> None:
        self.fx = fx
        self.problem = problem
        self.nodes = [np.array(u, dtype=float) for u in fx.design]
        self.splines = [
            [self._spline(i, u) for u in self.nodes] for i in range(len(problem.cases))
        ]
        self.anchor: int | None = None
        self._solve()

    def _spline(self, i: int, u: np.ndarray) -> CubicSpline:
        return _model_spline(self.problem, i, self.fx, u)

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

    def predict(self, i: int, u: np.ndarray, shift_s: float) -> np.ndarray:
        return self.problem.output(i, self.splines[i], self.weights(u), shift_s)


def _quad_terms(u: np.ndarray) -> np.ndarray:
    u = np.asarray(u, dtype=float)
    terms = [1.0, *u]
    for a in range(u.size):
        for b in range(a, u.size):
            terms.append(u[a] * u[b])
    return np.array(terms)


def _model_spline(problem: _Problem, i: int, fx: Effect | None, u: np.ndarray) -> CubicSpline:
    c = problem.cases[i]
    params, drop = c.params, c.drop
    if fx is not None:
        params, drop = fx.apply_model(params, drop, fx.values(u))
    trace = simulate_trace(params, drop)
    return sampled_trace(trace.time_s, trace.accel_g, *c.domain_s, c.conditions.sample_rate_hz)


@dataclass
class _Candidate:
    """One fitted hypothesis (the current model is the candidate ``None``)."""

    name: str | None
    k: int
    fit: _Fit
    values: dict[str, float | str]
    predict_fixed: Callable[[int, float], np.ndarray]
    verified: bool = True
    loo_chi2: float | None = None
    simulations: int = 0
    note: str = ""
    refine_log: list[dict[str, float]] = field(default_factory=list)


def _fixed(predict: Predict, u: np.ndarray) -> Callable[[int, float], np.ndarray]:
    return lambda i, s: predict(i, u, s)


def _fit_shifts(problem: _Problem, predict_fixed: Callable, shifts0: np.ndarray,
                config: LoopConfig, tests: list[int] | None = None) -> _Fit:  # fmt: skip
    tests = list(range(len(problem.cases))) if tests is None else tests
    return _fit(problem, lambda i, u, s: predict_fixed(i, s), 0, (), np.zeros(0), tests,
                shifts0, config)  # fmt: skip


def _null_candidate(problem: _Problem, config: LoopConfig) -> _Candidate:
    splines = [_model_spline(problem, i, None, np.zeros(0)) for i in range(len(problem.cases))]

    def predict_fixed(i: int, s: float) -> np.ndarray:
        return problem.output(i, [splines[i]], np.ones(1), s)

    shifts0 = np.array([c.shift0_s for c in problem.cases])
    fit = _fit_shifts(problem, predict_fixed, shifts0, config)
    return _Candidate(None, 0, fit, {}, predict_fixed)


def _measurement_candidate(
    problem: _Problem, fx: Effect, null: _Candidate, config: LoopConfig
) -> _Candidate:
    all_tests = list(range(len(problem.cases)))
    predict = _measurement_predict(problem, fx)
    discrete = fx.parameters[0].choices
    if discrete:
        best = None
        for index, choice in enumerate(discrete):
            declared = {c.conditions.filter for c in problem.cases}
            if declared == {choice}:
                continue
            u = np.array([float(index)])
            try:
                fit = _fit_shifts(problem, _fixed(predict, u), null.fit.shifts_s, config)
            except InvalidParameterError:
                continue  # e.g. a record shorter than one period of the class (CFC 60)
            fit.u = u
            if best is None or fit.chi2 < best.chi2:
                best = fit
        return _Candidate(fx.name, 1, best, fx.values(best.u), _fixed(predict, best.u))
    starts = fx.starts_u or (tuple([0.0] * fx.n_parameters),)
    if fx.name == "sensor_offset" and not problem.scalar:
        starts = (tuple(_pretrigger_offset(problem)),)
    best = None
    for start in starts:
        fit = _fit(problem, predict, fx.n_parameters, fx.bounds_u, np.array(start), all_tests,
                   null.fit.shifts_s, config)  # fmt: skip
        if best is None or fit.chi2 < best.chi2:
            best = fit
    return _Candidate(fx.name, fx.n_parameters, best, fx.values(best.u), _fixed(predict, best.u))


def _pretrigger_offset(problem: _Problem) -> np.ndarray:
    means = np.array([c.noise.axis_mean_g for c in problem.cases])
    return np.clip(means.mean(axis=0), -50.0, 50.0)


def _model_candidate(
    problem: _Problem, fx: Effect, null: _Candidate, config: LoopConfig
) -> tuple[_Candidate, _Surrogate]:
    surrogate = _Surrogate(fx, problem)
    all_tests = list(range(len(problem.cases)))
    fit = _fit(problem, surrogate.predict, fx.n_parameters, fx.bounds_u,
               np.zeros(fx.n_parameters), all_tests, null.fit.shifts_s, config)  # fmt: skip
    cand = _Candidate(fx.name, fx.n_parameters, fit, fx.values(fit.u),
                      _fixed(surrogate.predict, fit.u), verified=False)  # fmt: skip
    return cand, surrogate


def _verify(
    problem: _Problem, cand: _Candidate, surrogate: _Surrogate, config: LoopConfig
) -> _Candidate:
    """Simulate the surrogate's optimum, correct the surrogate through it and refit."""
    fx = surrogate.fx
    all_tests = list(range(len(problem.cases)))
    u = cand.fit.u
    shifts = cand.fit.shifts_s
    best: tuple[float, np.ndarray, list[CubicSpline], _Fit] | None = None
    log = []
    for round_no in range(config.refine_rounds + 1):
        splines = [_model_spline(problem, i, fx, u) for i in all_tests]

        def fixed(i: int, s: float, splines: list[CubicSpline] = splines) -> np.ndarray:
            return problem.output(i, [splines[i]], np.ones(1), s)

        true_fit = _fit_shifts(problem, fixed, shifts, config)
        log.append({"round": round_no, "u": [float(v) for v in u], "chi2": true_fit.chi2})
        improved = best is None or true_fit.chi2 < best[0]
        surrogate.add_verified(u, splines, improved)
        if improved:
            best = (true_fit.chi2, u.copy(), splines, true_fit)
        if round_no == config.refine_rounds:
            break
        refit = _fit(problem, surrogate.predict, fx.n_parameters, fx.bounds_u, best[1],
                     all_tests, best[3].shifts_s, config)  # fmt: skip
        if np.max(np.abs(refit.u - best[1])) < 1e-3:
            break
        u, shifts = refit.u, refit.shifts_s
    _, u_best, splines_best, fit_best = best
    fit_best.u = u_best

    def predict_fixed(i: int, s: float) -> np.ndarray:
        return problem.output(i, [splines_best[i]], np.ones(1), s)

    return _Candidate(fx.name, fx.n_parameters, fit_best, fx.values(u_best), predict_fixed,
                      verified=True, refine_log=log)  # fmt: skip


def _loo(problem: _Problem, cand: _Candidate, fx: Effect, predict: Predict,
         config: LoopConfig) -> float:  # fmt: skip
    """Sum over tests of the chi-square of test i predicted by the effect fitted without it."""
    n = len(problem.cases)
    total = 0.0
    for i in range(n):
        others = [j for j in range(n) if j != i]
        if fx.parameters[0].choices:
            best = None
            for index, choice in enumerate(fx.parameters[0].choices):
                if {problem.cases[j].conditions.filter for j in others} == {choice}:
                    continue
                u = np.array([float(index)])
                try:
                    fit = _fit_shifts(problem, _fixed(predict, u), cand.fit.shifts_s[others],
                                      config, others)  # fmt: skip
                except InvalidParameterError:
                    continue
                if best is None or fit.chi2 < best[0]:
                    best = (fit.chi2, u)
            u = best[1]
        else:
            fit = _fit(problem, predict, fx.n_parameters, fx.bounds_u, cand.fit.u, others,
                       cand.fit.shifts_s[others], config)  # fmt: skip
            u = fit.u
        pred = _fit_shifts(problem, _fixed(predict, u), cand.fit.shifts_s[[i]], config, [i])
        total += pred.chi2
    return total


# ---------------------------------------------------------------------- errors and signatures
ERROR_KEYS = ("peak_pct", "hic15_pct", "hic36_pct", "nrmse", "iso18571")


def _series_errors(c: _Case, model_g: np.ndarray) -> dict[str, float]:
    t = c.time_s
    meas = np.sqrt(np.sum(c.measured_g**2, axis=1))
    model = np.sqrt(np.sum(model_g**2, axis=1))
    lo, hi = c.window_s
    return {
        "peak_pct": peak_error_pct(float(model.max()), float(meas.max())),
        "hic15_pct": hic_error_pct(hic(t, model, 0.015).value, hic(t, meas, 0.015).value),
        "hic36_pct": hic_error_pct(hic(t, model, 0.036).value, hic(t, meas, 0.036).value),
        "nrmse": nrmse(t, meas, model, t_start_s=lo, t_end_s=hi),
        "iso18571": iso18571(t, meas, model, t_start_s=lo, t_end_s=hi).overall,
    }


def _scalar_errors(c: _Case, model_g: np.ndarray) -> dict[str, float | None]:
    measured = c.scalar.metrics()
    model = _scalar_metrics(c.time_s, model_g, tuple(measured))
    out: dict[str, float | None] = dict.fromkeys(ERROR_KEYS)
    out["peak_pct"] = peak_error_pct(model["peak_g"], measured["peak_g"])
    for key in ("hic15", "hic36"):
        if key in measured:
            out[f"{key}_pct"] = hic_error_pct(model[key], measured[key])
    return out


def _set_errors(per_test: list[dict[str, float | None]]) -> dict[str, float | None]:
    out: dict[str, float | None] = {}
    for key in ERROR_KEYS:
        values = [abs(e[key]) if key.endswith("_pct") else e[key] for e in per_test
                  if e[key] is not None]  # fmt: skip
        out[key] = float(np.mean(values)) if values else None
    return out


def _signatures(problem: _Problem, cand: _Candidate, outputs: list[np.ndarray]) -> dict:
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
        meas_ar = np.sqrt(np.sum(c.measured_g**2, axis=1))
        model_ar = np.sqrt(np.sum(y**2, axis=1))
        dv_meas = G_UNIT_M_PER_S2 * np.trapezoid(meas_ar[pulse], t[pulse])
        dv_model = G_UNIT_M_PER_S2 * np.trapezoid(model_ar[pulse], t[pulse])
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


# ---------------------------------------------------------------------- the loop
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


def run_loop(
    data: list[MeasuredTest] | ScalarDataset, config: LoopConfig | None = None
) -> LoopResult:
    """Run the loop on a data set (see the module docstring)."""
    config = (config or LoopConfig()).validate()
    t_start = time.perf_counter()
    sims_start = simulation_count()
    problem = _set_up(data, config)
    scalar, cases, sigma = problem.scalar, problem.cases, problem.sigma_axis_g
    null = _null_candidate(problem, config)
    names = [n for n in config.effects if not scalar or effect(n).scalar_identifiable]
    skipped = [n for n in config.effects if n not in names]
    candidates: dict[str, _Candidate] = {}
    surrogates: dict[str, _Surrogate] = {}
    predicts: dict[str, Predict] = {}
    failures: dict[str, str] = {}
    for name in names:
        fx = effect(name)
        sims0 = simulation_count()
        try:
            if fx.is_model:
                cand, sur = _model_candidate(problem, fx, null, config)
                surrogates[name] = sur
                predicts[name] = sur.predict
            else:
                cand = _measurement_candidate(problem, fx, null, config)
        except (SimulationError, InvalidParameterError) as exc:
            failures[name] = f"{type(exc).__name__}: {exc}"
            continue
        cand.simulations = simulation_count() - sims0
        candidates[name] = cand

    def provisional_order() -> list[str]:
        return sorted(candidates, key=lambda n: candidates[n].fit.chi2 + candidates[n].k)

    order = provisional_order()
    limit = len(order) if config.verify_top is None else config.verify_top
    for rank, name in enumerate(order):
        fx = effect(name)
        if not fx.is_model or rank >= limit:
            continue
        sims0 = simulation_count()
        try:
            verified = _verify(problem, candidates[name], surrogates[name], config)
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
            predicts[name] = _measurement_predict(problem, effect(name))

    chi2_values = [null.fit.chi2] + [c.fit.chi2 for c in candidates.values()]
    k_max = max([0] + [c.k for c in candidates.values()])
    dispersion = max(1.0, min(chi2_values) / max(problem.n_eff - k_max, 1.0))
    log_n = math.log(max(problem.n_eff, 2.0))

    def dbic(c: _Candidate) -> float:
        return (c.fit.chi2 - null.fit.chi2) / dispersion + c.k * log_n

    significant = sorted(
        (c for c in candidates.values() if c.verified and dbic(c) < -config.claim_threshold),
        key=dbic,
    )
    for rank, cand in enumerate(significant):
        within = rank and dbic(cand) - dbic(significant[0]) < config.ambiguity_margin
        if rank < config.loo_top or within:
            cand.loo_chi2 = _loo(problem, cand, effect(cand.name), predicts[cand.name], config)

    def dloo(c: _Candidate) -> float | None:
        return None if c.loo_chi2 is None else (c.loo_chi2 - null.fit.chi2) / dispersion

    def at_bound(c: _Candidate) -> list[str]:
        return _at_bound(effect(c.name), c.fit.u)

    by_score = sorted(candidates.values(), key=dbic)
    claimable = sorted(
        (c for c in by_score
         if c.verified and dbic(c) < -config.claim_threshold
         and dloo(c) is not None and dloo(c) < -config.claim_threshold),
        key=lambda c: bool(at_bound(c)),
    )  # fmt: skip
    ranked = claimable + [c for c in by_score if c not in claimable]
    decision, chosen, ambiguous_with = "none", None, []
    if claimable:
        best = claimable[0]
        rivals = [
            c for c in ranked
            if c is not best and dbic(c) < -config.claim_threshold
            and dbic(c) - dbic(best) < config.ambiguity_margin
        ]  # fmt: skip
        if rivals:
            decision, ambiguous_with = "ambiguous", [best.name] + [c.name for c in rivals]
        else:
            decision, chosen = "effect", best

    def outputs(c: _Candidate) -> list[np.ndarray]:
        return [c.predict_fixed(i, c.fit.shifts_s[i]) for i in range(len(cases))]

    def errors(c: _Candidate) -> list[dict[str, float | None]]:
        f = _scalar_errors if scalar else _series_errors
        return [f(case, y) for case, y in zip(cases, outputs(c), strict=True)]

    before = errors(null)
    after_cand = chosen or null
    after = errors(after_cand)
    ranked_report = []
    for c in ranked:
        fx = effect(c.name)
        ranked_report.append({
            "name": c.name,
            "kind": fx.kind,
            "parameters": c.values,
            "score": dbic(c),
            "delta_bic": dbic(c),
            "delta_loo": dloo(c),
            "chi2": c.fit.chi2,
            "n_parameters": c.k,
            "verified": c.verified,
            "claimable": c in claimable,
            "at_bound": at_bound(c),
            "error_after": _set_errors(errors(c)),
            "solver_inputs": _solver_inputs(fx, c.values, cases[0]) if fx.is_model else None,
            "simulations": c.simulations,
            "note": c.note,
            "refine_log": c.refine_log,
        })  # fmt: skip
    per_test = []
    for i, case in enumerate(cases):
        entry = {
            "name": case.name,
            "conditions": case.conditions.to_dict(),
            "before": before[i],
            "after": after[i],
            "shift_before_s": float(null.fit.shifts_s[i]),
            "shift_after_s": float(after_cand.fit.shifts_s[i]),
            "chi2_before": float(null.fit.chi2_per_test[i]),
            "chi2_after": float(after_cand.fit.chi2_per_test[i]),
        }
        if scalar:
            entry["measured"] = case.scalar.metrics()
            for label, cand in (("model_before", null), ("model_after", after_cand)):
                y = cand.predict_fixed(i, cand.fit.shifts_s[i])
                entry[label] = _scalar_metrics(case.time_s, y, tuple(case.scalar.metrics()))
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
                "weight_axis_g": [float(v) for v in sigma[i]],
            }
            entry["recorded_axes"] = "".join(a for a, m in zip("xyz", case.axis_mask,
                                                               strict=True) if m)  # fmt: skip
            entry["filter_source"] = data[i].filter_source
        entry["reading_notes"] = list(case.notes)
        per_test.append(entry)
    report = {
        "model_version": MODEL_VERSION,
        "base_mismatch": base_mismatch(per_test),
        "effect": chosen.name if chosen else None,
        "effect_at_bound": at_bound(chosen) if chosen else [],
        "decision": decision,
        "ambiguous_between": ambiguous_with,
        "effects_ranked": ranked_report,
        "error_before": _set_errors(before),
        "error_after": _set_errors(after),
        "per_test": per_test,
        "data": {
            "kind": "scalar" if scalar else "time series",
            "n_tests": len(cases),
            "sources": list(data.sources) if scalar else [t.source for t in data],
            "noise_floor_sources": None if scalar else {
                src: [c.name for c in cases if c.noise.source == src]
                for src in sorted({c.noise.source for c in cases})
            },
            "reading_notes": [f"{c.name}: {n}" for c in cases for n in c.notes],
        },
        "statistics": {
            "chi2_none": null.fit.chi2,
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
            "noise_floor_groups": None if scalar else _noise_groups(cases, sigma),
            "noise_bandwidth_fraction": None if scalar else [c.rho for c in cases],
        },
        "not_identifiable_from_data": skipped,
        "failed": failures,
        "config": {
            "effects": list(config.effects),
            "verify_top": config.verify_top,
            "refine_rounds": config.refine_rounds,
            "shift_window_s": config.shift_window_s,
            "base_params": dict(config.base_params),
        },
        "simulations": simulation_count() - sims_start,
        "wall_s": time.perf_counter() - t_start,
    }
    if not scalar:
        report["signatures"] = {
            "before": _signatures(problem, null, outputs(null)),
            "after": _signatures(problem, after_cand, outputs(after_cand)),
        }
    if chosen is not None and effect(chosen.name).is_model:
        report["model_change"] = _solver_inputs(effect(chosen.name), chosen.values, cases[0])
    curves = []
    shown = chosen or (claimable[0] if decision == "ambiguous" else null)
    report["plotted_after"] = shown.name
    before_out, after_out = outputs(null), outputs(shown)
    for i, case in enumerate(cases):
        curves.append(TestCurves(
            name=case.name,
            time_s=case.time_s,
            measured_g=case.measured_g,
            before_g=before_out[i],
            after_g=after_out[i],
            window_s=case.window_s,
            scalar_measured=case.scalar.metrics() if scalar else None,
        ))  # fmt: skip
    report["wall_s"] = time.perf_counter() - t_start
    return LoopResult(report=_jsonable(report), curves=curves, scalar=scalar)


def _set_up(data: list[MeasuredTest] | ScalarDataset, config: LoopConfig) -> _Problem:
    """The tests as the loop sees them, their noise floor and (series) time alignment."""
    scalar = isinstance(data, ScalarDataset)
    if scalar:
        cases = [_scalar_case(t, config) for t in data.tests]
        sigma = np.ones((len(cases), 3))
    else:
        if not data:
            raise InvalidParameterError("data", "an empty list", "at least one test")
        cases = [_series_case(t, config) for t in data]
        sigma = _pooled_noise(cases)
    problem = _Problem(cases, scalar, sigma)
    if not scalar:
        _align(problem, config)
    return problem


def base_fit(
    data: list[MeasuredTest] | ScalarDataset, config: LoopConfig | None = None,
    *, errors: bool = False,
) -> tuple[np.ndarray, list[dict[str, float | None]] | None]:  # fmt: skip
    """The base model's (``config.base_params``) noise-weighted residual on a data set at its
    fitted time shifts, whose sum of squares is the loop's chi2 of the current model, and with
    ``errors`` its errors per test (the report's keys); for a recalibration of the base model
    (:mod:`headform_lab.reference`)."""
    config = (config or LoopConfig()).validate()
    problem = _set_up(data, config)
    null = _null_candidate(problem, config)
    outputs = [null.predict_fixed(i, null.fit.shifts_s[i]) for i in range(len(problem.cases))]
    residual = np.concatenate([problem.residual(i, y) for i, y in enumerate(outputs)])
    if not errors:
        return residual, None
    f = _scalar_errors if problem.scalar else _series_errors
    return residual, [f(c, y) for c, y in zip(problem.cases, outputs, strict=True)]


def _at_bound(fx: Effect, u: np.ndarray) -> list[str]:
    """Names of the continuous parameters that ended at a bound of their range."""
    out = []
    for p, ui, (lo, hi) in zip(fx.parameters, u, fx.bounds_u, strict=True):
        if not p.choices and min(ui - lo, hi - ui) < 1e-3 * (hi - lo):
            out.append(p.name)
    return out


def _measurement_predict(problem: _Problem, fx: Effect) -> Predict:
    base = [_model_spline(problem, i, None, np.zeros(0)) for i in range(len(problem.cases))]
    aa = []
    for c in problem.cases:
        trace = simulate_trace(c.params, c.drop)
        aa.append(anti_aliased(trace.time_s, trace.accel_g, *c.domain_s,
                               c.conditions.sample_rate_hz))  # fmt: skip

    def predict(i: int, u: np.ndarray, s: float) -> np.ndarray:
        settings = fx.chain(fx.values(u))
        if settings.resonance_hz is None:
            return problem.output(i, [base[i]], np.ones(1), s, settings)
        spline = mounted_spline(*aa[i], settings)
        return problem.output(i, [spline], np.ones(1), s, replace(settings, resonance_hz=None))

    return predict


def _solver_inputs(fx: Effect, values: dict, case: _Case) -> dict[str, object]:
    """The solver inputs the effect changes, for the first test of the set."""
    params, drop = fx.apply_model(case.params, case.drop, values)
    out: dict[str, object] = {}
    for key, value in params.to_dict().items():
        if value != case.params.to_dict()[key]:
            out[key] = value
    for key in ("drop_height_m", "impact_angle_deg", "angular_velocity_rad_per_s"):
        if getattr(drop, key) != getattr(case.drop, key):
            out[f"{case.name}.{key}"] = getattr(drop, key)
    return out


def _jsonable(value: object) -> object:
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return [_jsonable(v) for v in value.tolist()]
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


def run_folder(folder: Path | str, config: LoopConfig | None = None) -> LoopResult:
    """:func:`run_loop` on a data set folder (:func:`load_dataset`)."""
    return run_loop(load_dataset(folder), config)
