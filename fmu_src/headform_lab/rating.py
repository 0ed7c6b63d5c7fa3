"""Error metrics between a model signal and a measured one, and the ISO/TS 18571 rating.

Scalar errors (:func:`peak_error_pct`, :func:`hic_error_pct`) are signed, model minus
measurement relative to the measurement; the seed paper's Table 5 uses the opposite sign
(measurement minus model). :func:`nrmse` is the RMS difference over a window normalised by the
reference's peak magnitude in that window.

:func:`iso18571` implements the objective rating of ISO/TS 18571:2014 for non-ambiguous
signals. Both curves are resampled (linear interpolation) to 10 kHz on the evaluation
interval, then:

- corridor score Z: mean over the samples of 1 inside the inner corridor
  ``|C - T| <= a0 * T_norm``, 0 outside the outer corridor ``b0 * T_norm`` and
  ``((b0 T_norm - |C - T|) / ((b0 - a0) T_norm)) ** k_z`` between, ``T_norm = max |T|``,
  computed on the unshifted curves (a0 = 0.05, b0 = 0.5, k_z = 2);
- phase score E_P: the comparison is shifted against the reference by up to ``eps_p * N``
  samples (eps_p = 0.2) to maximise the Pearson correlation of the overlapping parts (on ties
  the smallest shift, left shift before right shift); E_P = 1 for no shift, 0 at ``eps_p * N``
  or beyond, ``((eps_p N - n) / (eps_p N)) ** k_p`` between (k_p = 1);
- magnitude score E_M: the time-shifted curves are aligned by dynamic time warping (squared
  difference cost, steps (1,0), (0,1), (1,1) of weight 1, Sakoe-Chiba band ``|i - j| <
  ceil(0.1 n)``); ``E_mag = sum |C_w - T_w| / sum |T_w|`` over the warping path, E_M =
  ``((eps_m - E_mag) / eps_m) ** k_m`` clipped to [0, 1] (eps_m = 0.5, k_m = 1);
- slope score E_S: derivatives of the time-shifted curves by central differences, smoothed by
  a centred moving average of 9 samples (shrinking symmetrically to 7, 5, 3, 1 near the ends);
  ``E_slope = sum |C' - T'| / sum |T'|``, E_S = ``((eps_s - E_slope) / eps_s) ** k_s`` clipped
  (eps_s = 2, k_s = 1);
- overall R = 0.4 Z + 0.2 E_P + 0.2 E_M + 0.2 E_S, graded excellent (R > 0.94), good
  (R > 0.80), fair (R > 0.58) or poor.

The band width, the tie rules and the end handling of the smoothing follow the openVT reference
implementation (``objective-rating-metrics`` 1.3, VSI TU Graz, MIT licence), which the tests use
as an independent cross-check when it is installed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba as nb
import numpy as np

from headform.params import InvalidParameterError


@dataclass(frozen=True)
class Iso18571Params:
    """Parameters of the ISO/TS 18571 rating (defaults: the standard's values)."""

    a0: float = 0.05
    b0: float = 0.5
    k_z: float = 2.0
    eps_p: float = 0.2
    k_p: float = 1.0
    eps_m: float = 0.5
    k_m: float = 1.0
    eps_s: float = 2.0
    k_s: float = 1.0
    w_z: float = 0.4
    w_p: float = 0.2
    w_m: float = 0.2
    w_s: float = 0.2
    dtw_band_fraction: float = 0.1
    sample_rate_hz: float = 10_000.0

    def validate(self) -> Iso18571Params:
        if not 0.0 <= self.a0 < self.b0:
            raise InvalidParameterError("a0/b0", (self.a0, self.b0), "0 <= a0 < b0")
        for name in ("k_z", "k_p", "k_m", "k_s", "eps_m", "eps_s", "sample_rate_hz"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise InvalidParameterError(name, value, "a finite number > 0")
        if not 0.0 < self.eps_p < 1.0:
            raise InvalidParameterError("eps_p", self.eps_p, "(0, 1)")
        if not 0.0 <= self.dtw_band_fraction <= 1.0:
            raise InvalidParameterError("dtw_band_fraction", self.dtw_band_fraction, "[0, 1]")
        weights = (self.w_z, self.w_p, self.w_m, self.w_s)
        if min(weights) < 0.0 or abs(sum(weights) - 1.0) > 1e-12:
            raise InvalidParameterError("w_z/w_p/w_m/w_s", weights, "weights >= 0 summing to 1")
        return self


@dataclass(frozen=True)
class Iso18571Rating:
    """Scores in [0, 1], the overall rating, its grade and the phase shift found.

    ``shift_s`` > 0 means the comparison lags the reference.
    """

    corridor: float
    phase: float
    magnitude: float
    slope: float
    overall: float
    grade: str
    shift_samples: int
    shift_s: float
    magnitude_error: float
    slope_error: float

    def to_dict(self) -> dict[str, float | int | str]:
        return {
            "corridor": self.corridor,
            "phase": self.phase,
            "magnitude": self.magnitude,
            "slope": self.slope,
            "overall": self.overall,
            "grade": self.grade,
            "shift_s": self.shift_s,
        }


def peak_error_pct(model_peak_g: float, measured_peak_g: float) -> float:
    """Signed peak error in percent: 100 (model - measured) / measured."""
    return _relative_error_pct(model_peak_g, measured_peak_g, "peak_g")


def hic_error_pct(model_hic: float, measured_hic: float) -> float:
    """Signed HIC error in percent: 100 (model - measured) / measured."""
    return _relative_error_pct(model_hic, measured_hic, "hic")


def nrmse(
    time_s: np.ndarray,
    reference: np.ndarray,
    comparison: np.ndarray,
    *,
    t_start_s: float | None = None,
    t_end_s: float | None = None,
) -> float:
    """RMS of ``comparison - reference`` over ``[t_start_s, t_end_s]`` over ``max |reference|``.

    Both signals share ``time_s``; the window defaults to the whole record.
    """
    time_s, reference, comparison = _window(time_s, reference, comparison, t_start_s, t_end_s)
    scale = float(np.max(np.abs(reference)))
    if scale == 0.0:
        raise ValueError("nrmse: the reference is identically zero in the window")
    return float(np.sqrt(np.mean((comparison - reference) ** 2)) / scale)


def iso18571(
    time_s: np.ndarray,
    reference: np.ndarray,
    comparison: np.ndarray,
    *,
    t_start_s: float | None = None,
    t_end_s: float | None = None,
    params: Iso18571Params | None = None,
) -> Iso18571Rating:
    """ISO/TS 18571 rating of ``comparison`` (e.g. the model) against ``reference`` (the test).

    Both signals share ``time_s``; they are resampled to ``params.sample_rate_hz`` (10 kHz) on
    the evaluation interval ``[t_start_s, t_end_s]`` (default: the whole record).
    """
    params = (params or Iso18571Params()).validate()
    time_s, reference, comparison = _check_pair(time_s, reference, comparison)
    lo, hi = _bounds(time_s, t_start_s, t_end_s)
    grid, t = resample(time_s, reference, lo, hi, params.sample_rate_hz)
    c = np.interp(grid, time_s, comparison)
    if grid.size < 10:
        raise ValueError(
            f"iso18571: the evaluation interval holds {grid.size} samples at "
            f"{params.sample_rate_hz:g} Hz, fewer than 10"
        )
    if float(np.max(np.abs(t))) == 0.0:
        raise ValueError("iso18571: the reference is identically zero in the interval")
    step_s = 1.0 / params.sample_rate_hz
    z = corridor_score(t, c, params)
    shift, phase = phase_score(t, c, params)
    t_s, c_s = shifted_pair(t, c, shift)
    magnitude, e_mag = magnitude_score(t_s, c_s, params)
    slope, e_slope = slope_score(t_s, c_s, params)
    overall = params.w_z * z + params.w_p * phase + params.w_m * magnitude + params.w_s * slope
    return Iso18571Rating(
        corridor=z,
        phase=phase,
        magnitude=magnitude,
        slope=slope,
        overall=overall,
        grade=iso18571_grade(overall),
        shift_samples=shift,
        shift_s=shift * step_s,
        magnitude_error=e_mag,
        slope_error=e_slope,
    )


def iso18571_grade(overall: float) -> str:
    """ISO/TS 18571 grade of an overall rating."""
    if overall > 0.94:
        return "excellent"
    if overall > 0.80:
        return "good"
    if overall > 0.58:
        return "fair"
    return "poor"


def corridor_score(reference: np.ndarray, comparison: np.ndarray, params: Iso18571Params) -> float:
    """Corridor score Z of two equally sampled curves."""
    t_norm = float(np.max(np.abs(reference)))
    inner = params.a0 * t_norm
    outer = params.b0 * t_norm
    diff = np.abs(comparison - reference)
    between = np.clip((outer - diff) / (outer - inner), 0.0, 1.0) ** params.k_z
    score = np.where(diff <= inner, 1.0, np.where(diff >= outer, 0.0, between))
    return float(np.mean(score))


def phase_score(
    reference: np.ndarray, comparison: np.ndarray, params: Iso18571Params
) -> tuple[int, float]:
    """(shift in samples, phase score E_P); shift > 0 when the comparison lags."""
    n = reference.size
    limit = params.eps_p * n
    best_rho = _pearson(reference, comparison)
    best_shift = 0
    for m in range(1, int(math.floor(limit)) + 1):
        rho_left = _pearson(reference[:-m], comparison[m:])
        if rho_left > best_rho:
            best_rho, best_shift = rho_left, m
        rho_right = _pearson(reference[m:], comparison[:-m])
        if rho_right > best_rho:
            best_rho, best_shift = rho_right, -m
    shift = abs(best_shift)
    if shift == 0:
        score = 1.0
    elif shift >= limit:
        score = 0.0
    else:
        score = ((limit - shift) / limit) ** params.k_p
    return best_shift, float(score)


def shifted_pair(
    reference: np.ndarray, comparison: np.ndarray, shift: int
) -> tuple[np.ndarray, np.ndarray]:
    """The overlapping parts after shifting the comparison back by ``shift`` samples."""
    if shift > 0:
        return reference[:-shift], comparison[shift:]
    if shift < 0:
        return reference[-shift:], comparison[:shift]
    return reference, comparison


def magnitude_score(
    reference: np.ndarray, comparison: np.ndarray, params: Iso18571Params
) -> tuple[float, float]:
    """(magnitude score E_M, magnitude error) of two time-shifted curves, after DTW."""
    n = reference.size
    if comparison.size != n:
        raise InvalidParameterError("comparison", comparison.size, f"{n} samples")
    band = max(int(math.ceil(params.dtw_band_fraction * n)) - 1, 0)
    cost = np.empty((n, n), dtype=np.float64)
    path = np.empty((2 * n - 1, 2), dtype=np.int64)
    length = _dtw_path(
        np.ascontiguousarray(comparison, dtype=np.float64),
        np.ascontiguousarray(reference, dtype=np.float64),
        band,
        cost,
        path,
    )
    c_w = comparison[path[:length, 0]]
    t_w = reference[path[:length, 1]]
    denominator = float(np.sum(np.abs(t_w)))
    if denominator == 0.0:
        raise ValueError("magnitude_score: the time-shifted reference is identically zero")
    error = float(np.sum(np.abs(c_w - t_w))) / denominator
    return _score(error, params.eps_m, params.k_m), error


def slope_score(
    reference: np.ndarray, comparison: np.ndarray, params: Iso18571Params
) -> tuple[float, float]:
    """(slope score E_S, slope error) of two time-shifted, equally sampled curves."""
    step_s = 1.0 / params.sample_rate_hz
    d_t = smoothed_derivative(reference, step_s)
    d_c = smoothed_derivative(comparison, step_s)
    denominator = float(np.sum(np.abs(d_t)))
    if denominator == 0.0:
        raise ValueError("slope_score: the reference's slope is identically zero")
    error = float(np.sum(np.abs(d_c - d_t))) / denominator
    return _score(error, params.eps_s, params.k_s), error


def smoothed_derivative(signal: np.ndarray, step_s: float, half_width: int = 4) -> np.ndarray:
    """Central-difference derivative, then a centred moving average of ``2 half_width + 1``
    samples whose window shrinks symmetrically near the ends."""
    derivative = np.gradient(np.asarray(signal, dtype=np.float64), step_s)
    n = derivative.size
    idx = np.arange(n)
    half = np.minimum(np.minimum(idx, n - 1 - idx), half_width)
    cumulative = np.concatenate(([0.0], np.cumsum(derivative)))
    return (cumulative[idx + half + 1] - cumulative[idx - half]) / (2 * half + 1)


def resample(
    time_s: np.ndarray, signal: np.ndarray, t_start_s: float, t_end_s: float, sample_rate_hz: float
) -> tuple[np.ndarray, np.ndarray]:
    """Linear interpolation of ``signal`` onto a uniform grid from ``t_start_s`` to ``t_end_s``."""
    time_s = np.asarray(time_s, dtype=np.float64)
    lo, hi = _bounds(time_s, t_start_s, t_end_s)
    if not (math.isfinite(sample_rate_hz) and sample_rate_hz > 0.0):
        raise InvalidParameterError("sample_rate_hz", sample_rate_hz, "a rate > 0 Hz")
    step_s = 1.0 / sample_rate_hz
    n = int(math.floor((hi - lo) / step_s * (1.0 + 1e-12))) + 1
    grid = lo + step_s * np.arange(n)
    return grid, np.interp(grid, time_s, np.asarray(signal, dtype=np.float64))


@nb.njit(cache=True)
def _dtw_path(x: np.ndarray, y: np.ndarray, band: int, cost: np.ndarray, path: np.ndarray) -> int:
    """Banded DTW of x (rows) against y (columns); writes the path end-first into ``path``
    and returns its length. Ties prefer the step (i-1, j), then (i, j-1), then (i-1, j-1)."""
    n = x.shape[0]
    m = y.shape[0]
    for i in range(n):
        for j in range(m):
            cost[i, j] = np.inf
    for i in range(n):
        lo = max(0, i - band)
        hi = min(m - 1, i + band)
        for j in range(lo, hi + 1):
            d = (x[i] - y[j]) * (x[i] - y[j])
            if i == 0 and j == 0:
                cost[i, j] = d
                continue
            best = np.inf
            if i > 0 and cost[i - 1, j] < best:
                best = cost[i - 1, j]
            if j > 0 and cost[i, j - 1] < best:
                best = cost[i, j - 1]
            if i > 0 and j > 0 and cost[i - 1, j - 1] < best:
                best = cost[i - 1, j - 1]
            cost[i, j] = d + best
    i = n - 1
    j = m - 1
    k = 0
    path[k, 0] = i
    path[k, 1] = j
    while i > 0 or j > 0:
        best = np.inf
        bi = -1
        bj = -1
        if i > 0 and cost[i - 1, j] < best:
            best = cost[i - 1, j]
            bi = i - 1
            bj = j
        if j > 0 and cost[i, j - 1] < best:
            best = cost[i, j - 1]
            bi = i
            bj = j - 1
        if i > 0 and j > 0 and cost[i - 1, j - 1] < best:
            bi = i - 1
            bj = j - 1
        i = bi
        j = bj
        k += 1
        path[k, 0] = i
        path[k, 1] = j
    return k + 1


def _pearson(a: np.ndarray, b: np.ndarray) -> float:
    a = a - np.mean(a)
    b = b - np.mean(b)
    denominator = math.sqrt(float(np.dot(a, a)) * float(np.dot(b, b)))
    if denominator == 0.0:
        return -math.inf
    return float(np.dot(a, b)) / denominator


def _score(error: float, limit: float, exponent: float) -> float:
    if error <= 0.0:
        return 1.0
    if error >= limit:
        return 0.0
    return float(((limit - error) / limit) ** exponent)


def _relative_error_pct(model: float, measured: float, name: str) -> float:
    for label, value in (("model", model), ("measured", measured)):
        if not (isinstance(value, int | float | np.floating) and math.isfinite(value)):
            raise InvalidParameterError(f"{label}_{name}", value, "a finite number")
    if measured == 0.0:
        raise InvalidParameterError(f"measured_{name}", measured, "a non-zero value")
    return 100.0 * (float(model) - float(measured)) / float(measured)


def _check_pair(
    time_s: np.ndarray, reference: np.ndarray, comparison: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    time_s = np.asarray(time_s, dtype=np.float64)
    reference = np.asarray(reference, dtype=np.float64)
    comparison = np.asarray(comparison, dtype=np.float64)
    if time_s.ndim != 1 or time_s.size < 2:
        raise InvalidParameterError("time_s", time_s.shape, "a 1-D array of >= 2 samples")
    for name, signal in (("reference", reference), ("comparison", comparison)):
        if signal.shape != time_s.shape:
            raise InvalidParameterError(name, signal.shape, f"shape {time_s.shape} like time_s")
        if not np.all(np.isfinite(signal)):
            raise InvalidParameterError(name, "non-finite values", "finite numbers")
    if not np.all(np.isfinite(time_s)) or np.any(np.diff(time_s) <= 0.0):
        raise InvalidParameterError("time_s", "not finite and increasing", "increasing times")
    return time_s, reference, comparison


def _bounds(
    time_s: np.ndarray, t_start_s: float | None, t_end_s: float | None
) -> tuple[float, float]:
    lo = float(time_s[0]) if t_start_s is None else float(t_start_s)
    hi = float(time_s[-1]) if t_end_s is None else float(t_end_s)
    if not (time_s[0] <= lo < hi <= time_s[-1]):
        raise InvalidParameterError(
            "t_start_s/t_end_s", (t_start_s, t_end_s), f"within [{time_s[0]}, {time_s[-1]}]"
        )
    return lo, hi


def _window(
    time_s: np.ndarray,
    reference: np.ndarray,
    comparison: np.ndarray,
    t_start_s: float | None,
    t_end_s: float | None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    time_s, reference, comparison = _check_pair(time_s, reference, comparison)
    lo, hi = _bounds(time_s, t_start_s, t_end_s)
    mask = (time_s >= lo) & (time_s <= hi)
    if np.count_nonzero(mask) < 2:
        raise InvalidParameterError("t_start_s/t_end_s", (t_start_s, t_end_s), ">= 2 samples")
    return time_s[mask], reference[mask], comparison[mask]
