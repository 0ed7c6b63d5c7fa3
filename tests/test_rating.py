"""Error metrics and the ISO/TS 18571 objective rating."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from headform.params import InvalidParameterError
from headform_lab.rating import (
    Iso18571Params,
    _dtw_path,
    corridor_score,
    hic_error_pct,
    iso18571,
    iso18571_grade,
    magnitude_score,
    nrmse,
    peak_error_pct,
    phase_score,
    resample,
    slope_score,
)

FS_HZ = 10_000.0
T = np.arange(300) / FS_HZ  # 30 ms: N = 300, phase limit 0.2 N = 60 samples


def pulse(t: np.ndarray, start_s: float = 0.008, width_s: float = 0.008, peak: float = 100.0):
    x = np.clip((t - start_s) / width_s, 0.0, 1.0)
    return peak * np.sin(np.pi * x) ** 2


def test_identical_signals_rate_one() -> None:
    r = iso18571(T, pulse(T), pulse(T))
    assert (r.corridor, r.phase, r.magnitude, r.slope, r.overall) == (1.0, 1.0, 1.0, 1.0, 1.0)
    assert r.grade == "excellent" and r.shift_samples == 0


@pytest.mark.parametrize("shift", [5, 17, 30])
def test_pure_time_shift_sets_the_phase_score(shift: int) -> None:
    late = pulse(T, start_s=0.008 + shift / FS_HZ)
    r = iso18571(T, pulse(T), late)
    assert r.shift_samples == shift
    assert r.shift_s == pytest.approx(shift / FS_HZ)
    assert r.phase == pytest.approx((60 - shift) / 60, abs=1e-12)  # ((eps_p N - n) / eps_p N)^1
    # once shifted back the curves coincide: magnitude and slope are perfect
    assert r.magnitude == pytest.approx(1.0, abs=1e-12)
    assert r.slope == pytest.approx(1.0, abs=1e-9)
    assert r.corridor < 1.0
    early = iso18571(T, pulse(T), pulse(T, start_s=0.008 - shift / FS_HZ))
    assert early.shift_samples == -shift and early.phase == pytest.approx(r.phase)


def test_shift_at_the_limit_scores_zero() -> None:
    r = iso18571(T, pulse(T, start_s=0.004), pulse(T, start_s=0.010))  # 60 samples = 0.2 N
    assert r.shift_samples == 60
    assert r.phase == 0.0


def test_phase_takes_the_smallest_shift_on_ties() -> None:
    square = np.where((np.arange(300) // 10) % 2 == 0, 1.0, 0.0)  # period 20 samples
    assert phase_score(square, square, Iso18571Params()) == (0, 1.0)
    late = np.roll(square, 5)  # correlation 1 at shifts 5, -15, 25, -35, ...
    assert phase_score(square, late, Iso18571Params())[0] == 5


def test_phase_ignores_scale_and_offset() -> None:
    shift, score = phase_score(pulse(T), 3.0 * pulse(T) + 7.0, Iso18571Params())
    assert (shift, score) == (0, 1.0)


@pytest.mark.parametrize("scale", [0.7, 0.9, 1.2])
def test_scaled_signal_slope_and_diagonal_magnitude(scale: float) -> None:
    p = Iso18571Params()
    ref = pulse(T)
    score, error = slope_score(ref, scale * ref, p)
    assert error == pytest.approx(abs(scale - 1.0), rel=1e-12)  # derivatives scale exactly
    assert score == pytest.approx((2.0 - abs(scale - 1.0)) / 2.0, rel=1e-12)
    diagonal = Iso18571Params(dtw_band_fraction=0.0)  # warping off: E_mag = |s - 1|
    score, error = magnitude_score(ref, scale * ref, diagonal)
    assert error == pytest.approx(abs(scale - 1.0), rel=1e-12)
    assert score == pytest.approx((0.5 - abs(scale - 1.0)) / 0.5, rel=1e-12)
    warped, warped_error = magnitude_score(ref, scale * ref, p)
    assert warped_error < error  # warping pairs samples of similar level
    assert warped > score


def test_magnitude_beyond_eps_m_scores_zero() -> None:
    score, error = magnitude_score(pulse(T), 1.8 * pulse(T), Iso18571Params(dtw_band_fraction=0))
    assert error == pytest.approx(0.8) and score == 0.0


def test_dtw_absorbs_a_small_delay_in_the_magnitude() -> None:
    ref = pulse(T)
    late = pulse(T, start_s=0.008 + 4 / FS_HZ)  # 4 samples, inside the 10 % band
    score, error = magnitude_score(ref, late, Iso18571Params())
    assert error == pytest.approx(0.0, abs=1e-12)
    assert score == pytest.approx(1.0, abs=1e-12)


def test_corridor_of_a_scaled_ramp_matches_the_integral() -> None:
    # T = ramp 0..1, C = 1.5 T: |C - T| = 0.5 T; inner corridor 0.05, outer 0.5:
    # Z = 0.1 + int_0.1^1 ((0.5 - 0.5 T) / 0.45)^2 dT = 0.1 + 0.3 = 0.4
    ramp = np.linspace(0.0, 1.0, 100_001)
    assert corridor_score(ramp, 1.5 * ramp, Iso18571Params()) == pytest.approx(0.4, abs=1e-4)
    assert corridor_score(ramp, 1.04 * ramp, Iso18571Params()) == 1.0
    assert corridor_score(ramp, ramp + 0.6, Iso18571Params()) == 0.0


def test_overall_is_the_weighted_sum_and_graded() -> None:
    r = iso18571(T, pulse(T), 0.8 * pulse(T, start_s=0.0085, width_s=0.007))
    expected = 0.4 * r.corridor + 0.2 * r.phase + 0.2 * r.magnitude + 0.2 * r.slope
    assert r.overall == pytest.approx(expected, abs=1e-15)
    assert r.grade == iso18571_grade(r.overall)
    assert [iso18571_grade(x) for x in (0.95, 0.94, 0.81, 0.80, 0.59, 0.58)] == [
        "excellent",
        "good",
        "good",
        "fair",
        "fair",
        "poor",
    ]


def test_input_at_20_khz_is_resampled_to_10_khz() -> None:
    t20 = np.arange(600) / 20_000.0
    r = iso18571(t20, pulse(t20), pulse(t20, start_s=0.009))  # 1 ms = 10 samples at 10 kHz
    assert r.shift_samples == 10 and r.shift_s == pytest.approx(0.001)
    assert r.phase == pytest.approx((60 - 10) / 60, abs=1e-12)
    windowed = iso18571(t20, pulse(t20), pulse(t20), t_start_s=0.005, t_end_s=0.02)
    assert windowed.overall == 1.0
    grid, values = resample(t20, pulse(t20), 0.005, 0.02, FS_HZ)
    assert grid.size == 151 and grid[0] == 0.005
    assert values == pytest.approx(pulse(grid), abs=0.05)


def brute_force_dtw_cost(x: np.ndarray, y: np.ndarray, band: int) -> float:
    """Minimum over every monotone path (steps (1,0), (0,1), (1,1)) inside the band."""
    n = x.size
    best = math.inf
    for steps in itertools.product(((1, 0), (0, 1), (1, 1)), repeat=2 * n - 2):
        i = j = 0
        cost = (x[0] - y[0]) ** 2
        for di, dj in steps:
            if i == n - 1 and j == n - 1:
                break
            i, j = i + di, j + dj
            if i >= n or j >= n or abs(i - j) > band:
                cost = math.inf
                break
            cost += (x[i] - y[j]) ** 2
        if i == n - 1 and j == n - 1:
            best = min(best, cost)
    return best


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_dtw_kernel_finds_the_minimum_cost_path(seed: int) -> None:
    rng = np.random.default_rng(seed)
    x, y = rng.normal(size=5), rng.normal(size=5)
    for band in (0, 1, 4):
        cost = np.empty((5, 5))
        path = np.empty((9, 2), dtype=np.int64)
        k = _dtw_path(x, y, band, cost, path)
        steps = path[:k][::-1]
        assert tuple(steps[0]) == (0, 0) and tuple(steps[-1]) == (4, 4)
        assert np.all(np.diff(steps, axis=0) >= 0) and np.all(
            np.abs(steps[:, 0] - steps[:, 1]) <= band
        )
        path_cost = float(np.sum((x[steps[:, 0]] - y[steps[:, 1]]) ** 2))
        assert path_cost == pytest.approx(brute_force_dtw_cost(x, y, band), rel=1e-12)


def cross_check_cases() -> list[np.ndarray]:
    rng = np.random.default_rng(3)
    return [
        0.9 * pulse(T, start_s=0.0088),
        pulse(T, start_s=0.0075, width_s=0.0095, peak=85.0) + 4.0 * np.sin(2500.0 * T),
        pulse(T) + rng.normal(0.0, 2.0, T.size),
    ]


# (corridor, phase, magnitude, slope, overall) from objective-rating-metrics 1.3 (the openVT
# reference implementation of ISO/TS 18571, VSI TU Graz) for cross_check_cases().
OPENVT_SCORES = [
    (
        0.8677965271170555,
        0.8666666666666667,
        0.9334061965432924,
        0.9500000000000001,
        0.8971331834888142,
    ),
    (0.9428664441285783, 0.95, 0.7154713039503169, 0.53541992276899, 0.8173248229952926),
    (0.9996328023286556, 1.0, 0.8131837319456828, 0.8228661004831916, 0.9270630874172372),
]


def test_matches_recorded_openvt_reference_scores() -> None:
    for c, expected in zip(cross_check_cases(), OPENVT_SCORES, strict=True):
        r = iso18571(T, pulse(T), c)
        mine = (r.corridor, r.phase, r.magnitude, r.slope, r.overall)
        assert mine == pytest.approx(expected, abs=1e-12)


def test_matches_objective_rating_metrics_when_installed() -> None:
    orm = pytest.importorskip("objective_rating_metrics.rating")
    ref = pulse(T)
    for c in cross_check_cases():
        theirs = orm.ISO18571(np.column_stack([T, ref]), np.column_stack([T, c]), dt=1.0 / FS_HZ)
        mine = iso18571(T, ref, c)
        assert mine.corridor == pytest.approx(theirs.corridor_rating(-1), abs=1e-12)
        assert mine.phase == pytest.approx(theirs.phase_rating(-1), abs=1e-12)
        assert mine.magnitude == pytest.approx(theirs.magnitude_rating(-1), abs=1e-12)
        assert mine.slope == pytest.approx(theirs.slope_rating(-1), abs=1e-12)
        assert mine.overall == pytest.approx(theirs.overall_rating(-1), abs=1e-12)


def test_seed_table5_percent_errors() -> None:
    # Seed Table 5 quotes (drop - model) / drop; these helpers return model minus measured.
    table5 = [
        (234, 255, 8.2, 913, 875, -4.3),
        (279, 301, 7.3, 1372, 1258, -9.1),
        (399, 405, 1.5, 3099, 2595, -19.4),
        (419, 428, 2.1, 3467, 3160, -9.7),
    ]
    for model_peak, drop_peak, peak_pct, model_hic, drop_hic, hic_pct in table5:
        assert -peak_error_pct(model_peak, drop_peak) == pytest.approx(peak_pct, abs=0.05)
        assert -hic_error_pct(model_hic, drop_hic) == pytest.approx(hic_pct, abs=0.05)


def test_percent_error_rejects_bad_values() -> None:
    assert peak_error_pct(110.0, 100.0) == pytest.approx(10.0)
    with pytest.raises(InvalidParameterError, match="measured_peak_g"):
        peak_error_pct(1.0, 0.0)
    with pytest.raises(InvalidParameterError, match="model_hic"):
        hic_error_pct(math.nan, 1.0)


def test_nrmse_of_a_scaled_sine() -> None:
    t = np.arange(2000) / FS_HZ  # 0.2 s = 10 periods of 50 Hz
    ref = np.sin(2 * np.pi * 50.0 * t)
    assert nrmse(t, ref, 1.1 * ref) == pytest.approx(0.1 / math.sqrt(2.0), rel=1e-3)
    assert nrmse(t, ref, ref + 0.25) == pytest.approx(0.25, rel=1e-12)
    step = np.where(t < 0.1, ref, ref + 1.0)
    assert nrmse(t, ref, step, t_end_s=0.0999) == 0.0
    with pytest.raises(ValueError, match="identically zero"):
        nrmse(t, np.zeros_like(t), ref)


def test_bad_inputs_name_the_parameter() -> None:
    with pytest.raises(InvalidParameterError, match="comparison"):
        iso18571(T, pulse(T), pulse(T)[:-1])
    with pytest.raises(InvalidParameterError, match="t_start_s/t_end_s"):
        iso18571(T, pulse(T), pulse(T), t_start_s=0.02, t_end_s=0.01)
    with pytest.raises(InvalidParameterError, match="w_z/w_p/w_m/w_s"):
        iso18571(T, pulse(T), pulse(T), params=Iso18571Params(w_z=0.5))
    with pytest.raises(ValueError, match="identically zero"):
        iso18571(T, np.zeros_like(T), pulse(T))
