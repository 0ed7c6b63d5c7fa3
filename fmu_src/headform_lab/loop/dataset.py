"""The data set as the loop sees it: reading (a folder of measured tests, or a scalar data set of
peak/HIC results), one :class:`Case` per test with its noise floor (pooled per measurement chain)
and its time alignment on the model's pulse, and the :class:`Problem` (the residual of a model
output against each test)."""

from __future__ import annotations

import csv
import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
from scipy.interpolate import CubicSpline

from headform.metrics import hic
from headform.params import GRAVITY_M_PER_S2, DropConditions, HeadformParams, InvalidParameterError
from headform_lab.effects import (
    ChainSettings,
    fast_cfc_filter,
    frame_turn,
    lab_processing,
    noise_bandwidth_fraction,
    record_chain_change,
    reference_noise_whitening,
    sample_splines,
    sampled_trace,
)
from headform_lab.loop.config import LoopConfig
from headform_lab.loop.simulation import prefetch, simulate_trace
from headform_lab.measured import NoiseFloor, contact_onset_s, read_dataset, record_noise_floor
from headform_lab.records import (
    FILTERS,
    HEADFORMS,
    DataFormatError,
    MeasuredTest,
    TestConditions,
)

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


# ---------------------------------------------------------------------- scalar data sets
SCALAR_COLUMNS = (
    "name", "headform", "drop_height_m", "impact_angle_deg", "sample_rate_hz", "filter",
    "peak_g", "hic15", "hic36", "peak_uncertainty_pct", "hic_uncertainty_pct",
)  # fmt: skip
SCALAR_SETUP_COLUMN = "setup"
"""An optional last column naming each test's set-up (empty: the tests without one)."""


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
    the header :data:`SCALAR_COLUMNS` (optionally followed by :data:`SCALAR_SETUP_COLUMN`) and
    one row per test; ``hic15`` or ``hic36`` may be empty (not both). Errors name the file and
    line.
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
    if header not in (SCALAR_COLUMNS, (*SCALAR_COLUMNS, SCALAR_SETUP_COLUMN)):
        raise DataFormatError(
            path, k + 1, f"header must be {','.join(SCALAR_COLUMNS)!r} (then optionally "
            f"',{SCALAR_SETUP_COLUMN}')",
        )  # fmt: skip
    tests = []
    names = set()
    for line_no, row in enumerate(csv.reader(lines[k + 1 :]), start=k + 2):
        if not row or not "".join(row).strip():
            continue
        if len(row) != len(header):
            raise DataFormatError(path, line_no, f"expected {len(header)} columns, got {len(row)}")
        cells = dict(zip(header, (c.strip() for c in row), strict=True))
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
            setup=cells.get(SCALAR_SETUP_COLUMN, ""),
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


# ---------------------------------------------------------------------- the tests
@dataclass
class Case:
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
    anchor: Callable[[np.ndarray], np.ndarray] | None = None
    reference_var_g2: np.ndarray | None = None
    """A paired test's share of its reference records' noise variance per axis (g^2): the
    reference's noise floor squared over the number of its records."""
    """The paired reference's mismatch to the base model, in model time
    (:class:`headform_lab.loop.pairing.Anchor`); subtracted from every model output."""

    @property
    def analysed_filter(self) -> str:
        """The filter class of the record as the loop analyses it."""
        return f"CFC{self.analysis_cfc}" if self.analysis_cfc else self.conditions.filter

    @property
    def speed_m_per_s(self) -> float:
        return math.sqrt(2.0 * GRAVITY_M_PER_S2 * self.conditions.drop_height_m)


class Problem:
    """The tests, their weights and the residual of a model output against each."""

    def __init__(self, cases: list[Case], scalar: bool, sigma_axis_g: np.ndarray) -> None:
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

    @property
    def setups(self) -> tuple[str, ...]:
        """The distinct declared set-ups of the tests (``""``: the tests without one)."""
        return tuple(sorted({c.conditions.setup for c in self.cases}))

    def output(
        self, i: int, splines: list[CubicSpline], weights: np.ndarray, shift_s: float,
        settings: ChainSettings | None = None, tilt_deg: float = 0.0,
    ) -> np.ndarray:  # fmt: skip
        """Model chain output for test i on its sample instants (zero on the axes the test did
        not record, as the measured record is); for a test paired with a reference record,
        minus the reference's mismatch (:mod:`headform_lab.loop.pairing`): the reference record
        as the model sees it, to which the chain change of ``settings`` then applies
        (:func:`~headform_lab.effects.record_chain_change`).

        ``tilt_deg`` (:meth:`headform_lab.effects.Effect.tilt_deg`): the effect turns the body
        frame against the plate by Q (:func:`~headform_lab.effects.frame_turn`), so the
        mismatch, which belongs to the impact (the pulse's shape along the plate's normal),
        turns with it: the prediction is M(theta) - Q D, and a pure turn of the axes gives Q R
        exactly, the reference record's own pulse seen from the turned axes."""
        c = self.cases[i]
        fs = c.conditions.sample_rate_hz
        y = sample_splines(splines, weights, c.time_s, shift_s)
        y = lab_processing(y, fs, c.conditions.filter, None if c.anchor else settings)
        if c.analysis_cfc is not None:
            y = fast_cfc_filter(y, fs, c.analysis_cfc)
        if c.anchor is not None:
            d = c.anchor(c.time_s - shift_s)
            y = y - (d @ frame_turn(tilt_deg).T if tilt_deg else d)
            if settings is not None:
                y = record_chain_change(y, fs, c.analysed_filter, settings)
        if not c.axis_mask.all():
            y = y * c.axis_mask
        return y

    def residual(self, i: int, y: np.ndarray, settings: ChainSettings | None = None) -> np.ndarray:
        """Test i's noise-weighted residual of the output ``y``.

        A paired test's noise is its own and its reference record's. Where ``settings`` change
        the chain, the reference's noise reaches the prediction through the change too, with
        power |change(f)|^2 at each frequency (a resonance amplifies it near its frequency, a
        lower class removes some): the difference is whitened to the errors-in-variables
        weight, its spectrum scaled by sqrt((s_d^2 + s_r^2) / (s_d^2 + |change(f)|^2 s_r^2))
        per axis (s_d, s_r the data's and the reference's noise floors), so that a change is
        neither credited for the noise it removes from the reference nor blamed for the noise
        it amplifies."""
        c = self.cases[i]
        if not self.scalar:
            d = y - c.measured_g
            if settings is not None and c.reference_var_g2 is not None:
                d = self._whiten(i, d, settings)
            return (d * (math.sqrt(c.rho) / self.sigma_axis_g[i])).ravel()
        model = scalar_metrics(c.time_s, y, tuple(c.scalar.metrics()))
        out = []
        for key, measured in c.scalar.metrics().items():
            unc = c.scalar.peak_uncertainty_pct if key == "peak_g" else c.scalar.hic_uncertainty_pct
            out.append(math.log(max(model[key], 1e-9) / measured) / (0.01 * unc))
        return np.array(out)

    def _whiten(self, i: int, d: np.ndarray, settings: ChainSettings) -> np.ndarray:
        c = self.cases[i]
        return reference_noise_whitening(d, c.conditions.sample_rate_hz, c.analysed_filter,
                                         settings, self.sigma_axis_g[i] ** 2,
                                         c.reference_var_g2)  # fmt: skip

    def residual_size(self, i: int) -> int:
        c = self.cases[i]
        return len(c.scalar.metrics()) if self.scalar else 3 * c.time_s.size


def scalar_metrics(t: np.ndarray, y: np.ndarray, keys: tuple[str, ...]) -> dict[str, float]:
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


def _series_case(test: MeasuredTest, config: LoopConfig) -> Case:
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
    return Case(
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


def _chain_key(c: Case) -> tuple[float, str]:
    return (c.conditions.sample_rate_hz, c.analysed_filter)


def _pooled_noise(cases: list[Case]) -> np.ndarray:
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


def noise_groups(cases: list[Case], sigma: np.ndarray) -> list[dict[str, object]]:
    groups: dict[tuple[float, str], list[int]] = {}
    for i, c in enumerate(cases):
        groups.setdefault(_chain_key(c), []).append(i)
    return [
        {"sample_rate_hz": rate, "filter": filt, "tests": [cases[i].name for i in members],
         "axis_g": [float(v) for v in sigma[members[0]]]}
        for (rate, filt), members in sorted(groups.items())
    ]  # fmt: skip


def _scalar_case(test: ScalarTest, config: LoopConfig) -> Case:
    cond = test.conditions
    fs = cond.sample_rate_hz
    t = SCALAR_SPAN_S[0] + np.arange(int(round((SCALAR_SPAN_S[1] - SCALAR_SPAN_S[0]) * fs))) / fs
    return Case(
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


def _align(problem: Problem, config: LoopConfig) -> None:
    """Initial shift per test from the contact onsets; spline domains that cover the shift
    window."""
    w = config.shift_window_s
    prefetch([(c.params, c.drop) for c in problem.cases], config.n_workers)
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


def set_up(data: list[MeasuredTest] | ScalarDataset, config: LoopConfig) -> Problem:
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
    problem = Problem(cases, scalar, sigma)
    if not scalar:
        _align(problem, config)
    return problem
