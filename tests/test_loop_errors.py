"""The loop's error measures: the velocity change over the pulse (the momentum check)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from headform.params import G_UNIT_M_PER_S2
from headform_lab.independent import independent_dataset
from headform_lab.loop.config import LoopConfig
from headform_lab.loop.dataset import set_up
from headform_lab.loop.errors import (
    delta_v_m_per_s,
    peak_note,
    series_errors,
    velocity_change_note,
)
from headform_lab.synthetic import SyntheticTest

ONE = (SyntheticTest("adult_0500", "adult", 0.5),)


def _case(hidden: str | None):
    (test,) = independent_dataset(hidden, tests=ONE, noise_g=0.0, seed=1)
    return set_up([test], LoopConfig()).cases[0]


def test_velocity_change_of_a_half_sine_pulse_is_its_integral() -> None:
    """A 3 ms half-sine of 200 g on z (and nothing on x, y): dv = 2 A T / pi."""
    case = _case(None)
    t = case.time_s
    amplitude_g, duration_s, start_s = 200.0, 3.0e-3, case.window_s[0] + 1.0e-4
    inside = (t >= start_s) & (t <= start_s + duration_s)
    pulse = np.zeros((t.size, 3))
    pulse[inside, 2] = amplitude_g * np.sin(math.pi * (t[inside] - start_s) / duration_s)
    expected = 2.0 * amplitude_g * G_UNIT_M_PER_S2 * duration_s / math.pi
    assert delta_v_m_per_s(case, pulse) == pytest.approx(expected, rel=2e-3)


def test_velocity_change_tells_a_damping_change_from_a_stiffness_change_or_a_gain() -> None:
    """The independent sphere: a damping change (x 1.6) lowers the rebound and the velocity
    change by about 8 %; a stiffness change (x 0.8) leaves it (Hunt-Crossley's restitution does
    not depend on k); a gain of 0.95 scales it. The reference record as the model of each."""
    reference = _case(None)
    for hidden, lo, hi in (("skin_viscoelasticity", 6.0, 12.0),
                           ("skin_stiffness_shift", -0.3, 0.3)):  # fmt: skip
        data = _case(hidden)
        error = series_errors(data, _on_grid(reference, data))["delta_v_pct"]
        assert lo < error < hi, hidden
    gained = replace(reference, measured_g=0.95 * reference.measured_g)
    error = series_errors(gained, reference.measured_g)["delta_v_pct"]
    assert error == pytest.approx(100.0 * (1.0 / 0.95 - 1.0), rel=1e-9)


def _on_grid(source, target) -> np.ndarray:
    """``source``'s record on ``target``'s time grid, both aligned on their contact onset."""
    t = target.time_s - target.onset_s + source.onset_s
    return np.stack([np.interp(t, source.time_s, source.measured_g[:, k]) for k in range(3)],
                    axis=1)  # fmt: skip


def test_the_report_says_when_the_velocity_change_is_left_unexplained() -> None:
    explained = velocity_change_note({"delta_v_pct": 9.1}, {"delta_v_pct": 0.4})
    assert explained == ""
    left = velocity_change_note({"delta_v_pct": 9.1}, {"delta_v_pct": 8.7})
    assert "8.7 %" in left and "9.1 % before" in left and "dissipation" in left
    assert velocity_change_note({"delta_v_pct": None}, {"delta_v_pct": None}) == ""  # scalars
    # the sphere's stiffness x 0.8 read as a viscoelastic change (the independent study)
    brought = velocity_change_note({"delta_v_pct": 0.25}, {"delta_v_pct": 2.79})
    assert "2.8 %" in brought and "0.2 %" in brought and "data do not show" in brought


def test_the_report_says_when_the_decision_gives_up_the_peak() -> None:
    """The sphere's misalignment (the independent study): named, its fit trades the resultant's
    peak (0.14 -> 1.13 %) for the lateral channel; the other law's (0.20 -> 0.25 %) is noise."""
    given_up = peak_note({"peak_pct": 0.14}, {"peak_pct": 1.13})
    assert "1.13 %" in given_up and "0.14 %" in given_up and "trades the peak" in given_up
    assert peak_note({"peak_pct": 0.20}, {"peak_pct": 0.25}) == ""
    assert peak_note({"peak_pct": 8.4}, {"peak_pct": 2.3}) == ""
    assert peak_note({"peak_pct": None}, {"peak_pct": 1.0}) == ""
