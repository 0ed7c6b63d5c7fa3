"""The effect library of the measured-data loop, and the measurement chain it acts on.

An *effect* is something the model or the comparison may lack, as a parameterised extension:

- **model effects** change the solver's inputs (:class:`~headform.params.HeadformParams` or
  :class:`~headform.params.DropConditions`) and need new simulations;
- **measurement effects** change the *measurement chain*, the path from the headform's true
  acceleration to the recorded samples, and need none.

Each effect has a null setting (the effect absent: the current model and the declared test) and
parameters mapped from unit coordinates ``u`` (the fit works in ``u``; ``u = 0`` is the null
setting of every effect that has one). Model effects carry a small *design*: the points in ``u``
at which the loop simulates to build a quadratic surrogate of the response (see
:mod:`headform_lab.loop`); the design's extent is the fit's bound. The library also declares
which pairs of effects are fitted together (:data:`JOINT_EFFECTS`), which effects belong to a
test set-up (``setup_effect``: tried on each declared set-up alone, ``NAME@SETUP``) and the
recalibration of the base model every other claim must beat (:data:`RECALIBRATION`).

The measurement chain (:func:`sampled_trace`, :func:`chain_output`) models a laboratory
acquisition: true body-frame acceleration (the solver's raw accelerometer, zero in the free flight
before and after contact) -> optional accelerometer-mount resonance -> anti-alias low-pass and
sampling at the test's rate -> the laboratory's CFC filter -> gain -> zero offset. Synthetic data
(:mod:`headform_lab.synthetic`) and the model side of every comparison go through the same
functions.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from functools import lru_cache

import numpy as np
from scipy import signal as sp_signal
from scipy.interpolate import CubicSpline

from headform.filters import cfc_filter
from headform.params import RANGES, DropConditions, HeadformParams, InvalidParameterError
from headform.rigid import y_rotation
from headform_lab.identification import LAWS
from headform_lab.records import FILTERS, TestConditions

ANTI_ALIAS_FRACTION = 0.4
"""Anti-alias corner of the sampling model as a fraction of the sample rate (0.8 x Nyquist)."""
ANTI_ALIAS_ORDER = 4
SUPPORT_RIGID_BELOW_M_PER_N = 1e-9
"""Support compliances below this (stiffness above 1e9 N/m, the solver's limit) are rigid."""
MATRIX_FILTER_MAX_SAMPLES = 2500
"""Records up to this length are CFC-filtered by a cached linear operator (same result)."""


# ---------------------------------------------------------------------- measurement chain
@dataclass(frozen=True)
class ChainSettings:
    """Settings of the measurement chain; the defaults are the declared, ideal chain.

    ``lab_filter`` None means the filter the test declares; otherwise one of
    :data:`headform_lab.records.FILTERS` (a filter class mismatch). ``resonance_hz`` None means no
    mount resonance.
    """

    gain: float = 1.0
    offset_g: tuple[float, float, float] = (0.0, 0.0, 0.0)
    resonance_hz: float | None = None
    resonance_damping_ratio: float = 0.1
    lab_filter: str | None = None

    def validate(self) -> ChainSettings:
        if not (math.isfinite(self.gain) and 0.0 < self.gain < 10.0):
            raise InvalidParameterError("gain", self.gain, "(0, 10)")
        if len(self.offset_g) != 3 or not all(math.isfinite(v) for v in self.offset_g):
            raise InvalidParameterError("offset_g", self.offset_g, "three finite values in g")
        if self.resonance_hz is not None:
            if not (math.isfinite(self.resonance_hz) and self.resonance_hz > 0.0):
                raise InvalidParameterError("resonance_hz", self.resonance_hz, "> 0 Hz")
            if not (math.isfinite(self.resonance_damping_ratio) and
                    0.0 < self.resonance_damping_ratio <= 2.0):  # fmt: skip
                raise InvalidParameterError(
                    "resonance_damping_ratio", self.resonance_damping_ratio, "(0, 2]"
                )
        if self.lab_filter is not None and self.lab_filter not in FILTERS:
            raise InvalidParameterError("lab_filter", self.lab_filter, f"one of {list(FILTERS)}")
        return self


def mount_transmissibility(
    frequency_hz: float, damping_ratio: float, sample_rate_hz: float
) -> tuple[np.ndarray, np.ndarray]:
    """Digital (b, a) of a base-excited accelerometer mount: the absolute acceleration of a
    mass on a spring-damper, T(s) = (2 zeta w s + w^2) / (s^2 + 2 zeta w s + w^2).

    Bilinear transform (s = 2 fs (z - 1) / (z + 1), written out for this second-order section)
    with the resonance frequency pre-warped, so that the digital resonance is at
    ``frequency_hz`` exactly.
    """
    nyquist = 0.5 * sample_rate_hz
    if not 0.0 < frequency_hz < 0.9 * nyquist:
        raise InvalidParameterError(
            "frequency_hz", frequency_hz, f"(0, {0.9 * nyquist:.4g}) Hz at {sample_rate_hz:g} Hz"
        )
    w = 2.0 * sample_rate_hz * math.tan(math.pi * frequency_hz / sample_rate_hz)
    k = 2.0 * sample_rate_hz
    b1, b0 = 2.0 * damping_ratio * w, w * w
    a1, a0 = b1, b0
    d = k * k + a1 * k + a0
    bd = np.array([b1 * k + b0, 2.0 * b0, b0 - b1 * k]) / d
    ad = np.array([1.0, (2.0 * a0 - 2.0 * k * k) / d, (k * k - a1 * k + a0) / d])
    return bd, ad


def sampled_trace(
    time_s: np.ndarray,
    accel_g: np.ndarray,
    t_lo_s: float,
    t_hi_s: float,
    sample_rate_hz: float,
    settings: ChainSettings | None = None,
) -> CubicSpline:
    """The model's true acceleration through the anti-alias filter and the mount, as a cubic
    spline in model time over ``[t_lo_s, t_hi_s]`` (evaluate it at the sample instants).

    ``time_s`` is the solver's uniform grid and ``accel_g`` (n, 3) its raw accelerometer; outside
    the simulated span the headform is in free flight (zero specific force). The anti-alias
    filter is a zero-phase Butterworth of order 4 at 0.4 x the sample rate; both filters are
    linear and time-invariant, so their order does not matter.
    """
    grid, x = anti_aliased(time_s, accel_g, t_lo_s, t_hi_s, sample_rate_hz)
    return mounted_spline(grid, x, settings)


def anti_aliased(
    time_s: np.ndarray, accel_g: np.ndarray, t_lo_s: float, t_hi_s: float, sample_rate_hz: float
) -> tuple[np.ndarray, np.ndarray]:
    """(grid, acceleration) on the solver's grid extended with free flight to cover
    ``[t_lo_s - 2 ms, t_hi_s + 2 ms]``, anti-alias filtered for ``sample_rate_hz``."""
    time_s = np.asarray(time_s, dtype=np.float64)
    accel_g = np.asarray(accel_g, dtype=np.float64)
    dt = float(time_s[1] - time_s[0])
    if not t_lo_s < t_hi_s:
        raise InvalidParameterError("t_lo_s/t_hi_s", (t_lo_s, t_hi_s), "t_lo_s < t_hi_s")
    margin = 2.0e-3
    k_lo = int(math.floor((t_lo_s - margin - time_s[0]) / dt))
    k_hi = int(math.ceil((t_hi_s + margin - time_s[0]) / dt))
    index = np.arange(k_lo, k_hi + 1)
    grid = time_s[0] + dt * index
    x = np.zeros((grid.size, 3))
    keep = (index >= 0) & (index < time_s.size)
    x[keep] = accel_g[index[keep]]
    rate = 1.0 / dt
    corner = ANTI_ALIAS_FRACTION * sample_rate_hz
    if corner < 0.45 * rate:
        x = sp_signal.sosfiltfilt(_anti_alias_sos(round(corner, 6), round(rate, 6)), x, axis=0)
    return grid, x


def mounted_spline(
    grid_s: np.ndarray, accel_g: np.ndarray, settings: ChainSettings | None = None
) -> CubicSpline:
    """Cubic spline of a uniformly sampled acceleration after the mount resonance of
    ``settings`` (none by default); the record starts at rest."""
    settings = (settings or ChainSettings()).validate()
    x = accel_g
    if settings.resonance_hz is not None:
        rate = 1.0 / float(grid_s[1] - grid_s[0])
        b, a = mount_transmissibility(settings.resonance_hz, settings.resonance_damping_ratio, rate)
        x = sp_signal.lfilter(b, a, x, axis=0)
    return CubicSpline(grid_s, x, axis=0, extrapolate=False)


def chain_output(
    splines: list[CubicSpline],
    weights: np.ndarray,
    sample_times_s: np.ndarray,
    shift_s: float,
    sample_rate_hz: float,
    declared_filter: str,
    settings: ChainSettings | None = None,
) -> np.ndarray:
    """Samples (n, 3) the laboratory would record: :func:`sample_splines` then
    :func:`lab_processing` (no noise)."""
    samples = sample_splines(splines, weights, sample_times_s, shift_s)
    return lab_processing(samples, sample_rate_hz, declared_filter, settings)


def sample_splines(
    splines: list[CubicSpline], weights: np.ndarray, sample_times_s: np.ndarray, shift_s: float
) -> np.ndarray:
    """sum_j weights[j] splines[j](t - shift_s) at the sample instants, (n, 3); ``shift_s`` is
    the measurement's time of model time zero. Zero outside the splines' span (free flight).

    The sum lets a surrogate combine simulations (the chain is linear); pass one spline and
    ``weights = [1.0]`` for a single model result.
    """
    t = np.asarray(sample_times_s, dtype=np.float64) - shift_s
    y = np.zeros((t.size, 3))
    for spline, w in zip(splines, weights, strict=True):
        if w != 0.0:
            y += w * spline(t)
    return np.nan_to_num(y, copy=False, nan=0.0)


def lab_processing(
    samples_g: np.ndarray,
    sample_rate_hz: float,
    declared_filter: str,
    settings: ChainSettings | None = None,
) -> np.ndarray:
    """The laboratory's processing of sampled data: its CFC filter (``settings.lab_filter`` or
    the declared one), then the gain and the zero offset."""
    settings = settings or ChainSettings()
    lab = settings.lab_filter or declared_filter
    y = samples_g
    if lab != "none":
        y = fast_cfc_filter(y, sample_rate_hz, int(lab[3:]))
    return settings.gain * y + np.asarray(settings.offset_g)


def record_chain_change(
    record_g: np.ndarray,
    sample_rate_hz: float,
    record_filter: str,
    settings: ChainSettings | None = None,
) -> np.ndarray:
    """A measurement chain's change from the declared one applied to a record already processed
    by the declared chain (a reference record, :mod:`headform_lab.loop.pairing`), with
    ``record_filter`` the class the record is filtered to as analysed.

    The mount resonance is applied in the frequency domain (its exact transmissibility on the
    zero-padded record; the filters are linear and time-invariant, so it commutes with them);
    a laboratory filter of a lower class than ``record_filter`` is applied to the record (the
    cascade of the two is the lower class within its pass band); one of a higher class, or
    none, cannot be undone from the record and leaves it as it is; then the gain and the
    offset.
    """
    settings = settings or ChainSettings()
    y = record_g
    if settings.resonance_hz is not None:
        n = y.shape[0]
        h = _mount_response(np.fft.rfftfreq(2 * n, 1.0 / sample_rate_hz), settings)
        y = np.fft.irfft(np.fft.rfft(y, 2 * n, axis=0) * h[:, None], 2 * n, axis=0)[:n]
    lower = _lower_class(settings, record_filter)
    if lower is not None:
        y = fast_cfc_filter(y, sample_rate_hz, lower)
    if settings.gain == 1.0 and not any(settings.offset_g):
        return y
    return settings.gain * y + np.asarray(settings.offset_g)


@lru_cache(maxsize=64)
def _filter_power(n_fft: int, sample_rate_hz: float, cfc: int) -> np.ndarray:
    """|F(f)|^2 of the CFC filter (zero phase) on the grid of an ``n_fft``-point real FFT,
    from its response to a unit impulse."""
    impulse = np.zeros(n_fft)
    impulse[n_fft // 2] = 1.0
    return np.abs(np.fft.rfft(cfc_filter(impulse, sample_rate_hz, cfc))) ** 2


def _mount_response(f: np.ndarray, settings: ChainSettings) -> np.ndarray:
    """The mount's transmissibility T(2 pi i f) (ones without a resonance)."""
    if settings.resonance_hz is None:
        return np.ones_like(f, dtype=complex)
    s = 2j * math.pi * f
    w = 2.0 * math.pi * settings.resonance_hz
    c = 2.0 * settings.resonance_damping_ratio * w
    return (c * s + w * w) / (s * s + c * s + w * w)


def _lower_class(settings: ChainSettings, record_filter: str) -> int | None:
    """The laboratory class a chain change applies to a record filtered to ``record_filter``
    (None when it cannot: the same, a higher class or none)."""
    lab = settings.lab_filter
    if lab in (None, "none", record_filter):
        return None
    if record_filter == "none" or int(lab[3:]) < int(record_filter[3:]):
        return int(lab[3:])
    return None


def chain_change_power(
    n_fft: int, sample_rate_hz: float, record_filter: str, settings: ChainSettings
) -> np.ndarray:
    """|change(f)|^2 of :func:`record_chain_change` on the grid of an ``n_fft``-point real FFT:
    gain^2 x the mount's |T|^2 x a lower laboratory class's |F|^2. The factor by which the
    change multiplies the power of a record's noise at each frequency (for the weights of a
    paired test, :meth:`headform_lab.loop.dataset.Problem.residual`)."""
    f = np.fft.rfftfreq(n_fft, 1.0 / sample_rate_hz)
    power = settings.gain**2 * np.abs(_mount_response(f, settings)) ** 2
    lower = _lower_class(settings, record_filter)
    if lower is not None:
        power = power * _filter_power(n_fft, float(sample_rate_hz), lower)
    return power


def reference_noise_whitening(
    difference_g: np.ndarray, sample_rate_hz: float, record_filter: str,
    settings: ChainSettings, total_var_g2: np.ndarray, reference_var_g2: np.ndarray,
) -> np.ndarray:  # fmt: skip
    """A paired test's difference (prediction - data, (n, 3)) with its spectrum scaled by
    sqrt(total / (total - ref + |change(f)|^2 ref)) per axis: the errors-in-variables weight of
    the chain change applied to a reference record whose noise variance ``reference_var_g2``
    is part of ``total_var_g2`` (the data's plus the reference's): the whitened difference has
    the noise power of ``total_var_g2`` at every frequency whatever the change."""
    n = difference_g.shape[0]
    change = chain_change_power(2 * n, sample_rate_hz, record_filter, settings)
    weight = np.sqrt(total_var_g2 / (total_var_g2 - reference_var_g2
                                     + change[:, None] * reference_var_g2))  # fmt: skip
    spectrum = np.fft.rfft(difference_g, 2 * n, axis=0) * weight
    return np.fft.irfft(spectrum, 2 * n, axis=0)[:n]


def fast_cfc_filter(signal: np.ndarray, sample_rate_hz: float, cfc: int) -> np.ndarray:
    """:func:`headform.filters.cfc_filter` (constant end extension), evaluated as a cached
    linear operator for records up to 2500 samples (the filter is linear in the signal)."""
    n = signal.shape[0]
    if n > MATRIX_FILTER_MAX_SAMPLES:
        return cfc_filter(signal, sample_rate_hz, cfc)
    return _filter_matrix(n, float(sample_rate_hz), int(cfc)) @ signal


@lru_cache(maxsize=32)
def _filter_matrix(n: int, sample_rate_hz: float, cfc: int) -> np.ndarray:
    matrix = cfc_filter(np.eye(n), sample_rate_hz, cfc)
    matrix.setflags(write=False)
    return matrix


@lru_cache(maxsize=32)
def _anti_alias_sos(corner_hz: float, rate_hz: float) -> np.ndarray:
    return sp_signal.butter(ANTI_ALIAS_ORDER, corner_hz, fs=rate_hz, output="sos")


def noise_bandwidth_fraction(declared_filter: str, sample_rate_hz: float) -> float:
    """n_eff / n of white noise after the declared filter: the mean of |H|^2 over [0, fs/2]
    of the (forward-backward) CFC filter, 1 for an unfiltered record."""
    if declared_filter == "none":
        return 1.0
    from headform.filters import cfc_sos

    _, h = sp_signal.sosfreqz(cfc_sos(sample_rate_hz, int(declared_filter[3:])), worN=8192)
    return float(np.mean(np.abs(h) ** 4))


# ---------------------------------------------------------------------- effects
@dataclass(frozen=True)
class EffectParameter:
    """One parameter: ``value = center * exp(scale * u)`` if ``log`` else ``center + scale * u``.

    ``choices`` makes it discrete (the fit tries each value).
    """

    name: str
    center: float
    scale: float
    log: bool = False
    choices: tuple[str, ...] = ()
    tolerance: float = 0.0
    """The smallest change from the null setting that is a finding (parameter units; a log
    parameter: the change of its logarithm): the tolerance of the thing it changes (a drop
    height's, an accelerometer calibration's). 0: every change."""

    def value(self, u: float) -> float:
        return self.center * math.exp(self.scale * u) if self.log else self.center + self.scale * u

    def unit(self, value: float) -> float:
        if self.log:
            return math.log(value / self.center) / self.scale
        return (value - self.center) / self.scale


ModelApply = Callable[[HeadformParams, DropConditions, dict], tuple[HeadformParams, DropConditions]]
ChainApply = Callable[[dict], ChainSettings]
FrameTilt = Callable[[dict], float]


@dataclass(frozen=True)
class Effect:
    """A parameterised extension of the model or of the measurement chain.

    ``bounds_u`` bounds each unit coordinate; for model effects ``design`` lists the surrogate's
    simulation points in ``u`` (the bounds are its extent). ``has_null`` is False when the null
    setting is not inside the parameter space (a resonance, a different filter class).
    ``signatures`` says how the effect shows in the data; ``scalar_identifiable`` whether peak
    and HIC alone can reveal it; ``solver_parameters`` names the solver/FMU parameters that carry
    a model effect. ``starts_u`` are the fit's start points (default: the null setting);
    ``starts_at_quiet_level``: the fit starts instead at the mean level per axis of the records'
    quiet segments (a zero offset shows there directly). ``declared_choice`` (discrete effects):
    the choice that reproduces a test as declared, which the fit does not try when it is the
    same for every test.

    ``setup_effect``: the effect belongs to a test set-up (the support, the drop rig, the
    release), so it may apply to the tests of one declared set-up only; ``setup`` (None: every
    test) is the set-up such an effect is restricted to (:func:`effect` of ``NAME@SETUP``).
    ``recalibrates_base``: the effect changes only base-model constants that the loop's
    recalibration candidate (:data:`RECALIBRATION`) refits, so it is not asked to beat that
    recalibration. ``base_form``: the effect replaces the base model's form (a skin law,
    :data:`LAW_EFFECTS`), which a reference series fixes: with one it is not fitted
    (the report lists it under ``fixed_by_reference``). ``components``: the effects of a joint
    effect (:data:`JOINT_EFFECTS`). ``keeps_velocity_change``: the effect is a linear filter of
    unit static gain in the measurement chain whose response is short against the pulse (the
    mount resonance: 1-9 kHz), so it leaves the record's velocity change over the pulse as it
    is (it only reshapes the pulse) and cannot be the cause of a velocity change the data show
    (:func:`headform_lab.loop.selection.select`). A lower filter class has unit static gain too,
    but its response spills out of the loop's pulse window (a 4 ms half-sine's integral inside
    it: +5.4 % after CFC 60, whose negative lobes fall outside; +1.5 % after CFC 180): not
    flagged. ``frame_tilt``: the turn of the body frame (the accelerometer's axes) against the
    plate that the effect makes, about the body y axis in degrees, from its values
    (:meth:`tilt_deg`).
    """

    name: str
    kind: str
    parameters: tuple[EffectParameter, ...]
    description: str
    signatures: str
    scalar_identifiable: bool
    bounds_u: tuple[tuple[float, float], ...]
    design: tuple[tuple[float, ...], ...] = ()
    has_null: bool = True
    solver_parameters: tuple[str, ...] = ()
    starts_u: tuple[tuple[float, ...], ...] = ()
    starts_at_quiet_level: bool = False
    setup_effect: bool = False
    setup: str | None = None
    recalibrates_base: bool = False
    base_form: bool = False
    keeps_velocity_change: bool = False
    components: tuple[Effect, ...] = field(default=(), repr=False, compare=False)
    declared_choice: Callable[[TestConditions], str] | None = field(
        default=None, repr=False, compare=False
    )
    model_apply: ModelApply | None = field(default=None, repr=False, compare=False)
    chain_apply: ChainApply | None = field(default=None, repr=False, compare=False)
    frame_tilt: FrameTilt | None = field(default=None, repr=False, compare=False)

    @property
    def n_parameters(self) -> int:
        return len(self.parameters)

    @property
    def is_model(self) -> bool:
        return self.kind == "model"

    def applies_to(self, conditions: TestConditions) -> bool:
        """Whether the effect acts on a test of these conditions (its set-up, if restricted)."""
        return self.setup is None or conditions.setup == self.setup

    @property
    def model_part(self) -> tuple[Effect, tuple[int, ...]]:
        """(the model effect whose simulations a fit needs, the indices of its coordinates in
        this effect's): the effect itself, or the model component of a joint effect with a
        measurement component."""
        if not self.is_model:
            raise TypeError(f"effect {self.name!r} is a measurement effect")
        if all(c.is_model for c in self.components):
            return self, tuple(range(self.n_parameters))
        start = 0
        for c in self.components:
            if c.is_model:
                return c, tuple(range(start, start + c.n_parameters))
            start += c.n_parameters
        raise TypeError(f"effect {self.name!r} has no model component")

    def chain_part(self, u: np.ndarray) -> ChainSettings | None:
        """The measurement chain of a joint effect's measurement component at ``u`` (None for
        an effect without one)."""
        start = 0
        for c in self.components:
            if not c.is_model:
                return c.chain(c.values(u[start : start + c.n_parameters]))
            start += c.n_parameters
        return None

    def tilt_deg(self, conditions: TestConditions, u: np.ndarray) -> float:
        """The turn of the body frame about y (deg) that the effect (or a pair's components)
        makes on a test of these conditions at ``u``: 0 for an effect that turns none. The
        anchored prediction turns the reference's mismatch with it (:func:`frame_turn`,
        :meth:`headform_lab.loop.dataset.Problem.output`)."""
        if not self.applies_to(conditions):
            return 0.0
        tilt, start = 0.0, 0
        for fx in self.components or (self,):
            part = np.asarray(u[start : start + fx.n_parameters])
            start += fx.n_parameters
            if fx.frame_tilt is not None and fx.applies_to(conditions):
                tilt += fx.frame_tilt(fx.values(part))
        return tilt

    def values(self, u: np.ndarray | tuple[float, ...]) -> dict[str, float | str]:
        """Physical parameter values at unit coordinates ``u`` (a choice index for discrete)."""
        out: dict[str, float | str] = {}
        for p, ui in zip(self.parameters, u, strict=True):
            out[p.name] = p.choices[int(ui)] if p.choices else p.value(float(ui))
        return out

    def unit(self, values: dict[str, float | str]) -> np.ndarray:
        """Unit coordinates of physical values (the inverse of :meth:`values`)."""
        self._check_names(values)
        return np.array(
            [
                p.choices.index(values[p.name]) if p.choices else p.unit(float(values[p.name]))
                for p in self.parameters
            ]
        )

    def starts(self, quiet_mean_g: np.ndarray | None) -> tuple[tuple[float, ...], ...]:
        """Start points of the fit in unit coordinates; ``quiet_mean_g`` is the mean level per
        axis of the records' quiet segments (None for scalar data)."""
        if self.starts_at_quiet_level and quiet_mean_g is not None:
            lo, hi = np.array(self.bounds_u).T
            u = [p.unit(float(v)) for p, v in zip(self.parameters, quiet_mean_g, strict=True)]
            return (tuple(np.clip(u, lo, hi)),)
        return self.starts_u or (tuple([0.0] * self.n_parameters),)

    def choices_to_try(self, conditions: list[TestConditions]) -> list[int]:
        """Indices of the choices a fit tries on tests of these conditions (discrete effects):
        all but the :attr:`declared_choice` when it is the same for every test."""
        declared = {self.declared_choice(c) for c in conditions} if self.declared_choice else set()
        return [i for i, choice in enumerate(self.parameters[0].choices) if declared != {choice}]

    def within_tolerance(self, u: np.ndarray) -> list[str]:
        """Names of the effects (this one, or the components of a pair) whose fitted change is
        within the tolerance of every parameter that declares one (an effect without a null
        setting is never within it)."""
        parts = self.components or (self,)
        out, start = [], 0
        for fx in parts:
            values = fx.values(np.asarray(u[start : start + fx.n_parameters]))
            start += fx.n_parameters
            tolerant = [p for p in fx.parameters if p.tolerance > 0.0]
            if not fx.has_null or not tolerant:
                continue
            change = [
                abs(math.log(values[p.name] / p.center)) if p.log
                else abs(values[p.name] - p.center) for p in tolerant
            ]  # fmt: skip
            if all(c <= p.tolerance for c, p in zip(change, tolerant, strict=True)):
                out.append(fx.name)
        return out

    def at_bound(self, u: np.ndarray) -> list[str]:
        """Names of the continuous parameters that ended at a bound of their range."""
        out = []
        for p, ui, (lo, hi) in zip(self.parameters, u, self.bounds_u, strict=True):
            if not p.choices and min(ui - lo, hi - ui) < 1e-3 * (hi - lo):
                out.append(p.name)
        return out

    def apply_model(
        self, params: HeadformParams, conditions: DropConditions, values: dict
    ) -> tuple[HeadformParams, DropConditions]:
        """Solver inputs with the effect applied (model effects); validated."""
        if self.model_apply is None:
            raise TypeError(f"effect {self.name!r} is a measurement effect")
        self._check_names(values)
        p, c = self.model_apply(params, conditions, values)
        return p.validate(), c.validate()

    def apply_to_test(
        self, conditions: TestConditions, params: HeadformParams, drop: DropConditions,
        values: dict,
    ) -> tuple[HeadformParams, DropConditions]:  # fmt: skip
        """The solver inputs of a test of ``conditions`` with the effect applied where it acts:
        not at all outside its set-up, and a pair's component restricted to a set-up
        (``A@SETUP+B``) on the tests of that set-up only."""
        if not self.applies_to(conditions):
            return params, drop
        if not self.components:
            return self.apply_model(params, drop, values)
        self._check_names(values)
        for fx in self.components:
            if fx.is_model and fx.applies_to(conditions):
                params, drop = fx.apply_model(
                    params, drop, {q.name: values[q.name] for q in fx.parameters}
                )
        return params, drop

    def chain(self, values: dict) -> ChainSettings:
        """Measurement chain with the effect applied (measurement effects); validated."""
        if self.chain_apply is None:
            raise TypeError(f"effect {self.name!r} is a model effect")
        self._check_names(values)
        return self.chain_apply(values).validate()

    def _check_names(self, values: dict) -> None:
        expected = {p.name for p in self.parameters}
        if set(values) != expected:
            raise InvalidParameterError(
                f"{self.name} parameters", sorted(values), f"exactly {sorted(expected)}"
            )


def _quadratic_design(k: int) -> tuple[tuple[float, ...], ...]:
    """Points that determine a full quadratic in k = 1 or 2 unit coordinates."""
    if k == 1:
        return ((0.0,), (-1.0,), (1.0,))
    return ((0.0, 0.0), (-1.0, 0.0), (1.0, 0.0), (0.0, -1.0), (0.0, 1.0), (1.0, 1.0))


def _joint_design(designs: list[tuple[tuple[float, ...], ...]]) -> tuple[tuple[float, ...], ...]:
    """Points that determine a full quadratic over the coordinates of several designs: the
    centre (each design's first point), the two other levels of each coordinate in its own
    design, and one point per pair of coordinates at both their highest levels (1 + 2k +
    k(k-1)/2 points, the number of a quadratic's terms). Where the designs share points, the
    simulations are shared (cached)."""
    centre = [v for d in designs for v in d[0]]
    levels = []
    for d in designs:
        for j in range(len(d[0])):
            values = sorted({p[j] for p in d} - {d[0][j]})
            if len(values) != 2:
                raise ValueError("each coordinate needs two levels besides its centre")
            levels.append(values)
    points = [tuple(centre)]
    for j, values in enumerate(levels):
        for v in values:
            points.append(tuple(v if m == j else c for m, c in enumerate(centre)))
    for j in range(len(centre)):
        for m in range(j + 1, len(centre)):
            point = list(centre)
            point[j], point[m] = levels[j][1], levels[m][1]
            points.append(tuple(point))
    return tuple(points)


def _visco(p: HeadformParams, c: DropConditions, v: dict) -> tuple[HeadformParams, DropConditions]:
    return replace(
        p,
        skin_relaxation_modulus_pa=p.skin_relaxation_modulus_pa * v["relaxation_modulus_factor"],
        skin_relaxation_time_s=p.skin_relaxation_time_s * v["relaxation_time_factor"],
    ), c


def _stiffness(
    p: HeadformParams, c: DropConditions, v: dict
) -> tuple[HeadformParams, DropConditions]:
    f = v["stiffness_factor"]
    return replace(p, skin_c10_pa=p.skin_c10_pa * f, skin_c01_pa=p.skin_c01_pa * f), c


def support_stiffness_n_per_m(compliance_m_per_n: float) -> float:
    """Solver support stiffness of a compliance (0 = rigid, the solver's convention)."""
    if compliance_m_per_n < SUPPORT_RIGID_BELOW_M_PER_N:
        return 0.0
    return 1.0 / compliance_m_per_n


def _support(
    p: HeadformParams, c: DropConditions, v: dict
) -> tuple[HeadformParams, DropConditions]:
    k = support_stiffness_n_per_m(v["support_compliance_m_per_n"])
    return replace(p, support_stiffness_n_per_m=k), c


def _friction(
    p: HeadformParams, c: DropConditions, v: dict
) -> tuple[HeadformParams, DropConditions]:
    return replace(p, friction_coefficient=v["friction_coefficient"]), c


def _height(p: HeadformParams, c: DropConditions, v: dict) -> tuple[HeadformParams, DropConditions]:
    return p, replace(c, drop_height_m=c.drop_height_m + v["drop_height_offset_m"])


def _misalign(
    p: HeadformParams, c: DropConditions, v: dict
) -> tuple[HeadformParams, DropConditions]:
    """The headform tilted and spun; its skin mesh turned with the tilt, so that the plate
    meets the mesh where it meets it in the declared drop: the tilt's change is then free of the
    mesh's orientation error (the default mesh's 500 mm peak moves +2.5 % at 3 deg unturned;
    turned, a sphere with its CG at its centre only turns its axes, as it physically does)."""
    w = c.angular_velocity_rad_per_s
    return replace(p, mesh_turn_deg=p.mesh_turn_deg + v["tilt_deg"]), replace(
        c,
        impact_angle_deg=c.impact_angle_deg + v["tilt_deg"],
        angular_velocity_rad_per_s=(w[0], w[1] + v["spin_rad_per_s"], w[2]),
    )


def frame_turn(tilt_deg: float) -> np.ndarray:
    """Q (3 x 3) of a body frame tilted by ``tilt_deg`` about y: the solver turns the headform
    body to world by R_y(impact angle), so the tilt turns a base body-frame vector a into
    Q a = R_y(tilt)^T a."""
    return y_rotation(math.radians(tilt_deg)).T


def _tilt(v: dict) -> float:
    return float(v["tilt_deg"])


def _gain(v: dict) -> ChainSettings:
    return ChainSettings(gain=v["gain"])


def _offset(v: dict) -> ChainSettings:
    return ChainSettings(offset_g=(v["offset_x_g"], v["offset_y_g"], v["offset_z_g"]))


def _resonance(v: dict) -> ChainSettings:
    return ChainSettings(resonance_hz=v["frequency_hz"], resonance_damping_ratio=v["damping_ratio"])


def _declared_filter(conditions: TestConditions) -> str:
    return conditions.filter


def _filter(v: dict) -> ChainSettings:
    return ChainSettings(lab_filter=str(v["lab_filter"]))


LAB_FILTER_CHOICES = ("CFC60", "CFC180", "CFC600", "CFC1000", "none")

EFFECTS: dict[str, Effect] = {
    e.name: e
    for e in (
        Effect(
            name="skin_viscoelasticity",
            kind="model",
            parameters=(
                EffectParameter("relaxation_modulus_factor", 1.0, math.log(2.0), log=True,
                                tolerance=0.05),
                EffectParameter("relaxation_time_factor", 1.0, math.log(4.0), log=True,
                                tolerance=0.1),
            ),
            description="skin rate dependence: the Prony branch's modulus G1 scaled 0.5x..2x and "
            "its relaxation time tau 0.25x..4x (0.11..1.8 ms around the calibrated 0.44 ms: the "
            "time is the less known of the two, and 0.5x..2x left fits at its bound)",
            signatures="pulse shape and rebound change with a rate-dependent trend: the residual "
            "grows with impact speed differently from a pure stiffness change; delta-v "
            "(restitution) changes; no lateral, pre-trigger or high-frequency signature",
            scalar_identifiable=True,
            bounds_u=((-1.0, 1.0), (-1.0, 1.0)),
            design=_quadratic_design(2),
            solver_parameters=("skin_relaxation_modulus_pa", "skin_relaxation_time_s"),
            recalibrates_base=True,
            model_apply=_visco,
        ),
        Effect(
            name="skin_stiffness_shift",
            kind="model",
            parameters=(EffectParameter("stiffness_factor", 1.0, math.log(1.5), log=True,
                                        tolerance=0.03),),
            description="skin hyperelastic stiffness shift (temperature): C10 and C01 scaled "
            "together (0.67x..1.5x)",
            signatures="peak up and pulse shorter (or down and longer) at every speed, roughly "
            "rate-independent; delta-v nearly unchanged",
            scalar_identifiable=True,
            bounds_u=((-1.0, 1.0),),
            design=_quadratic_design(1),
            solver_parameters=("skin_c10_pa", "skin_c01_pa"),
            model_apply=_stiffness,
        ),
        Effect(
            name="support_compliance",
            kind="model",
            parameters=(EffectParameter("support_compliance_m_per_n", 0.0, 1.0e-8,
                                        tolerance=SUPPORT_RIGID_BELOW_M_PER_N),),
            description="compliant support under the plate: 5 kg plate mass (the solver's "
            "default) on an undamped spring of compliance 0..2e-8 m/N (stiffness >= 5e7 N/m)",
            signatures="softer, longer pulse whose loss grows with impact speed; a plate mode "
            "(hundreds of Hz) modulates the pulse; delta-v changes",
            scalar_identifiable=True,
            bounds_u=((0.0, 2.0),),
            design=((0.0,), (1.0,), (2.0,)),
            solver_parameters=("support_stiffness_n_per_m", "support_mass_kg"),
            setup_effect=True,
            model_apply=_support,
        ),
        Effect(
            name="friction",
            kind="model",
            parameters=(EffectParameter("friction_coefficient", 0.41, 0.3, tolerance=0.05),),
            description="skin-plate Coulomb friction coefficient (0.11..0.77; declared 0.41)",
            signatures="in oblique drops the lateral (body x) channel and the rotation; in "
            "vertical drops the contact patch's spreading (peak)",
            scalar_identifiable=True,
            bounds_u=((-1.0, 1.2),),
            design=((0.0,), (-1.0,), (1.2,)),
            solver_parameters=("friction_coefficient",),
            model_apply=_friction,
        ),
        Effect(
            name="drop_height_error",
            kind="model",
            parameters=(EffectParameter("drop_height_offset_m", 0.0, 0.06, tolerance=0.002),),
            description="actual drop height = declared + one offset for the series (-60..+60 mm)",
            signatures="integral of the acceleration (delta-v) differs from the declared impact "
            "speed by the same height offset in every test: relatively more at low heights",
            scalar_identifiable=True,
            bounds_u=((-1.0, 1.0),),
            design=_quadratic_design(1),
            solver_parameters=(),
            setup_effect=True,
            model_apply=_height,
        ),
        Effect(
            name="impact_misalignment",
            kind="model",
            parameters=(
                EffectParameter("tilt_deg", 0.0, 6.0, tolerance=0.5),
                EffectParameter("spin_rad_per_s", 0.0, 15.0, tolerance=1.0),
            ),
            description="headform axis tilted from the declared angle about y (-6..6 deg) and a "
            "spin about y at impact (-15..15 rad/s), the same in every test; the skin mesh "
            "turns with the tilt, and a paired reference's mismatch with the axes",
            signatures="lateral (body x) channel proportional to the tilt; rotation; small change "
            "of the resultant",
            scalar_identifiable=False,
            bounds_u=((-1.0, 1.0), (-1.0, 1.0)),
            design=_quadratic_design(2),
            solver_parameters=(),
            setup_effect=True,
            model_apply=_misalign,
            frame_tilt=_tilt,
        ),
        Effect(
            name="sensor_gain_error",
            kind="measurement",
            parameters=(EffectParameter("gain", 1.0, 0.1, tolerance=0.02),),
            description="accelerometer sensitivity error: every axis times one gain (0.7..1.3)",
            signatures="residual proportional to the signal at every speed and axis; delta-v "
            "ratio equal in every test; no pre-trigger or spectral signature",
            scalar_identifiable=True,
            bounds_u=((-3.0, 3.0),),
            chain_apply=_gain,
        ),
        Effect(
            name="sensor_offset",
            kind="measurement",
            parameters=(
                EffectParameter("offset_x_g", 0.0, 1.0, tolerance=0.1),
                EffectParameter("offset_y_g", 0.0, 1.0, tolerance=0.1),
                EffectParameter("offset_z_g", 0.0, 1.0, tolerance=0.1),
            ),
            description="zero offset of each accelerometer axis (-50..50 g)",
            signatures="non-zero pre-trigger and tail level, constant through the record and "
            "independent of the impact speed",
            scalar_identifiable=False,
            bounds_u=((-50.0, 50.0),) * 3,
            starts_at_quiet_level=True,
            chain_apply=_offset,
        ),
        Effect(
            name="sensor_mount_resonance",
            kind="measurement",
            parameters=(
                EffectParameter("frequency_hz", 3000.0, math.log(3.0), log=True),
                EffectParameter("damping_ratio", 0.2, math.log(5.0), log=True),
            ),
            description="accelerometer mount resonance: base-excited 2nd-order transmissibility "
            "(1..9 kHz, damping ratio 0.04..1) on the true acceleration before filtering",
            signatures="residual spectrum peaked at the resonance; ringing in the tail after the "
            "pulse; no pre-trigger signature",
            scalar_identifiable=False,
            bounds_u=((-1.0, 1.0), (-1.0, 1.0)),
            has_null=False,
            starts_u=((-0.6, -0.5), (0.0, -0.5), (0.6, -0.5)),
            keeps_velocity_change=True,
            chain_apply=_resonance,
        ),
        Effect(
            name="filter_mismatch",
            kind="measurement",
            parameters=(EffectParameter("lab_filter", 0.0, 1.0, choices=LAB_FILTER_CHOICES),),
            description="the laboratory filtered with another channel frequency class than the "
            "one it declared",
            signatures="residual confined to high frequencies; the measured pulse smoother and "
            "lower (CFC 600/180) or sharper (unfiltered) than the model's at every speed",
            scalar_identifiable=True,
            bounds_u=((0.0, len(LAB_FILTER_CHOICES) - 1.0),),
            has_null=False,
            declared_choice=_declared_filter,
            chain_apply=_filter,
        ),
    )
}
"""The library, by name (the names of the loop's report)."""

EFFECT_NAMES: tuple[str, ...] = tuple(EFFECTS)
"""The effects a test series may carry (the hidden effects of the synthetic generators)."""

SKIN_LAW_FREE: dict[str, EffectParameter] = {
    "skin_flow_exponent": EffectParameter("skin_flow_exponent", 2.0, 1.0),
    "shear_scale": EffectParameter("shear_scale", 1.0, math.log(3.0), log=True),
    "instantaneous_poisson_ratio": EffectParameter("instantaneous_poisson_ratio", 0.33, 0.12),
    "skin_relaxation_modulus_2_pa": EffectParameter("skin_relaxation_modulus_2_pa", 5.0e6,
                                                    math.log(10.0), log=True),
    "skin_relaxation_modulus_3_pa": EffectParameter("skin_relaxation_modulus_3_pa", 1.0e6,
                                                    math.log(10.0), log=True),
    "surface_layer_stiffness_pa_per_m": EffectParameter("surface_layer_stiffness_pa_per_m",
                                                        1.0e10, math.log(10.0), log=True),
    "surface_layer_damping_pa_s_per_m": EffectParameter("surface_layer_damping_pa_s_per_m",
                                                        4.0e6, math.log(10.0), log=True),
    "skin_mullins_damage": EffectParameter("skin_mullins_damage", 0.45, 0.4),
    "skin_mullins_energy_pa": EffectParameter("skin_mullins_energy_pa", 2.0e4, math.log(10.0),
                                              log=True),
    "skin_core_friction_coefficient": EffectParameter("skin_core_friction_coefficient", 0.3,
                                                      math.log(3.0), log=True),
}
"""The law effects' parameters beyond the relaxation branch's: the flow exponent m 1..4
(linear, so that m = 1 is exactly reached), the compressible law's shear scale 0.33..3 and
instantaneous Poisson ratio 0.21..0.45 (around their identification on seed Table 5: 0.99,
0.33), the Prony series' second and third moduli 0.5..50 and 0.1..10 MPa (its 0.7 and 10 ms
branches; identified with the ground plate on seed Table 5: 6.4 and 0.55 MPa), the surface
layer's stiffness 1e9..1e11 Pa/m and damping 4e5..4e7 Pa s/m (identified: 7.1e9 / 1.3e7 under
the elastic skin, 1.9e10 / 3.0e6 under the Prony branch), the stress softening's damage
0.05..0.85 and energy scale 2e3..2e5 J/m^3, an unbonded skin's friction on the core 0.1..0.9."""
SKIN_LAW_BOUNDS_U = {"skin_flow_exponent": (-1.0, 2.0)}


def _law_apply(name: str) -> ModelApply:
    law = LAWS[name]

    def apply(
        p: HeadformParams, c: DropConditions, v: dict
    ) -> tuple[HeadformParams, DropConditions]:
        values = {k: float(x) for k, x in v.items() if not k.endswith("_factor")}
        for field_name, factor in (("skin_relaxation_modulus_pa", "relaxation_modulus_factor"),
                                   ("skin_relaxation_time_s", "relaxation_time_factor")):
            if factor not in v:
                continue
            lo, hi = RANGES[field_name]
            values[field_name] = min(max(getattr(p, field_name) * v[factor], lo), hi)
        seed = {f: HeadformParams.__dataclass_fields__[f].default for f in SEED_ELASTIC_FIELDS}
        return replace(p, **{**seed, **law.to_params(values)}), c

    return apply


def _law_effect(name: str) -> Effect:
    """The skin law ``name`` of :data:`headform_lab.identification.LAWS` in place of the base
    model's: its relaxation branch's modulus and time as factors of the base's (0.25x..4x) and
    its other constants (:data:`SKIN_LAW_FREE`) free; the elastic constants the law does not
    set are the seed's (a law whose relaxation time is fixed, the Prony series, has no time
    factor). The branch's constants stay inside the solver's parameter table
    (:data:`headform.params.RANGES`: a base calibrated near 1e8 Pa is not moved past it)."""
    law = LAWS[name]
    visco = EFFECTS["skin_viscoelasticity"].parameters
    fitted = {c.name for c in law.constants}
    branch = tuple(
        replace(q, scale=math.log(4.0), tolerance=0.0)
        for q, field_name in zip(visco, ("skin_relaxation_modulus_pa", "skin_relaxation_time_s"),
                                 strict=True)
        if field_name in fitted
    )  # fmt: skip
    extra = tuple(SKIN_LAW_FREE[c.name] for c in law.constants if c.name in SKIN_LAW_FREE)
    parameters = extra + branch
    bounds = tuple(SKIN_LAW_BOUNDS_U.get(q.name, (-1.0, 1.0)) for q in parameters)
    return Effect(
        name=name,
        kind="model",
        parameters=parameters,
        description=f"the skin law in place of the base model's: {law.description}",
        signatures="the speed trend of peak and HIC and the pulse shape change together in the "
        "way the law's rate dependence or compressibility sets; delta-v changes",
        scalar_identifiable=True,
        bounds_u=bounds,
        design=_joint_design([_quadratic_design(1)] * len(parameters)),
        has_null=False,
        base_form=True,
        solver_parameters=tuple(
            sorted({"skin_relaxation_modulus_pa", "skin_relaxation_time_s", "skin_flow_exponent",
                    *law.to_params({c.name: c.start for c in law.constants})})
        ),
        model_apply=_law_apply(name),
    )


SEED_ELASTIC_FIELDS = ("skin_c10_pa", "skin_c01_pa", "skin_bulk_modulus_pa")
LAW_EFFECTS: dict[str, Effect] = {name: _law_effect(name) for name in LAWS}
"""Each candidate skin law of the identification as a model effect, under its name: a
hypothesis about the base model's form rather than an effect of a test series. The loop skips
the law of its base model (:attr:`~headform_lab.loop.config.LoopConfig.base_law`)."""
LIBRARY_NAMES: tuple[str, ...] = EFFECT_NAMES + tuple(LAW_EFFECTS)
"""The loop's full library: the effects and the skin laws."""

RECALIBRATION_G1_FACTOR = (0.2, 2.5)
"""Physical bounds of the recalibration's relaxation modulus factor (2.5 x the preset's
3.87e7 Pa stays below the parameter table's 1e8 Pa)."""
RECALIBRATION_TAU_FACTOR = (0.1, 10.0)
"""Physical bounds of the recalibration's relaxation time factor (0.03..3 ms)."""

RECALIBRATION = Effect(
    name="base_recalibration",
    kind="model",
    parameters=EFFECTS["skin_viscoelasticity"].parameters,
    description="the base model's own free skin constants refitted on the data: the Prony "
    "branch's modulus G1 (0.2x..2.5x) and relaxation time tau (0.1x..10x); not an effect but "
    "what every claim of another effect must beat (the loop without a reference series)",
    signatures="whatever the base model's own mismatch with the data is",
    scalar_identifiable=True,
    bounds_u=tuple(
        (math.log(lo) / p.scale, math.log(hi) / p.scale)
        for p, (lo, hi) in zip(
            EFFECTS["skin_viscoelasticity"].parameters,
            (RECALIBRATION_G1_FACTOR, RECALIBRATION_TAU_FACTOR),
            strict=True,
        )
    ),
    design=EFFECTS["skin_viscoelasticity"].design,
    solver_parameters=EFFECTS["skin_viscoelasticity"].solver_parameters,
    recalibrates_base=True,
    model_apply=_visco,
)
"""The recalibration candidate: the same parameters (and design points, so the simulations are
shared) as ``skin_viscoelasticity``, over the physical bounds of the constants instead of the
effect's moderate range."""

JOINT_EFFECTS: tuple[tuple[str, str], ...] = (
    ("support_compliance", "skin_viscoelasticity"),
    ("support_compliance", "skin_stiffness_shift"),
    ("sensor_gain_error", "drop_height_error"),
    ("sensor_gain_error", "support_compliance"),
    ("support_compliance", "mooney_rivlin_prony"),
    ("support_compliance", "mooney_rivlin_power_law_flow"),
)
"""The pairs of effects the loop also fits together (``A+B``): a compliant support with a
refitted skin (both lengthen and soften the pulse), a sensor gain with a drop-height error (both
scale the amplitude) or with a support compliance, and a compliant support with a skin law of
the identification (seed Table 5's hand-release drops on their ground plate: the support
restricted to that set-up, ``support_compliance@SETUP+LAW``). Not every pair of everything: each
pair costs simulations, and only pairs whose effects can mask each other need a joint fit."""


def _joint(a: Effect, b: Effect) -> Effect:
    """``a`` and ``b`` fitted together: their parameters side by side; at least one is a model
    effect, and a measurement component must be a continuous chain change with a null setting
    and without a resonance."""
    components = (a, b)
    model = [c for c in components if c.is_model]
    measurement = [c for c in components if not c.is_model]
    if not model or len(measurement) > 1 or any(
        c.parameters[0].choices or c.components for c in components
    ) or any(not c.has_null for c in measurement):  # fmt: skip
        raise InvalidParameterError("joint effect", f"{a.name}+{b.name}", "a declared pair")
    if any(c.chain(c.values(np.zeros(c.n_parameters))).resonance_hz for c in measurement):
        raise InvalidParameterError("joint effect", f"{a.name}+{b.name}", "no resonance")
    names = [p.name for c in components for p in c.parameters]
    if len(set(names)) != len(names):
        raise InvalidParameterError("joint effect", f"{a.name}+{b.name}", "distinct parameters")

    def model_apply(
        p: HeadformParams, c: DropConditions, v: dict
    ) -> tuple[HeadformParams, DropConditions]:
        for fx in model:
            p, c = fx.model_apply(p, c, {q.name: v[q.name] for q in fx.parameters})
        return p, c

    design = (
        _joint_design([c.design for c in components]) if len(model) == 2 else model[0].design
    )
    return Effect(
        name=f"{a.name}+{b.name}",
        kind="model",
        parameters=a.parameters + b.parameters,
        description=f"{a.name} and {b.name} fitted together",
        signatures=f"both: {a.signatures}; and {b.signatures}",
        scalar_identifiable=a.scalar_identifiable and b.scalar_identifiable,
        bounds_u=a.bounds_u + b.bounds_u,
        design=design,
        solver_parameters=a.solver_parameters + b.solver_parameters,
        setup_effect=a.setup_effect or b.setup_effect,
        base_form=a.base_form or b.base_form,
        keeps_velocity_change=a.keeps_velocity_change and b.keeps_velocity_change,
        components=components,
        model_apply=model_apply,
    )


def setup_label(setup: str) -> str:
    """The name of a set-up in a candidate's name (``no_setup`` for tests without one)."""
    return setup or "no_setup"


@lru_cache(maxsize=256)
def effect(name: str) -> Effect:
    """The effect of that name: a library effect, ``A+B`` for a declared pair of
    :data:`JOINT_EFFECTS` (``A@SETUP+B``: its set-up effect A restricted to one set-up),
    ``NAME@SETUP`` for a set-up effect restricted to the tests of one set-up (``NAME@no_setup``:
    the tests without one), or :data:`RECALIBRATION`."""
    if name == RECALIBRATION.name:
        return RECALIBRATION
    if "+" in name:
        a, _, b = name.partition("+")
        if (a.split("@")[0], b.split("@")[0]) not in JOINT_EFFECTS:
            raise InvalidParameterError("effect", name, f"a pair of {list(JOINT_EFFECTS)}")
        return _joint(effect(a), effect(b))
    if "@" in name:
        base, setup = name.split("@", 1)
        fx = effect(base)
        if not fx.setup_effect or fx.components or not setup:
            raise InvalidParameterError(
                "effect", name, "NAME@SETUP with a set-up effect NAME and a set-up"
            )
        return replace(fx, name=name, setup="" if setup == "no_setup" else setup)
    if name in LAW_EFFECTS:
        return LAW_EFFECTS[name]
    if name not in EFFECTS:
        raise InvalidParameterError("effect", name, f"one of {list(LIBRARY_NAMES)}")
    return EFFECTS[name]


JOINT_NAMES: tuple[str, ...] = tuple(effect(f"{a}+{b}").name for a, b in JOINT_EFFECTS)
"""The names of the declared pairs (built here, so a bad declaration fails at import)."""
