"""The skin's Prony series: a second and a third linear viscoelastic branch in parallel with the
first (the element-level relaxation and dissipation are in tests/test_element.py)."""

from __future__ import annotations

import math

import pytest

from headform.params import DropConditions, InvalidParameterError, preset
from headform.solver import simulate_drop
from headform_lab.identification import LAWS, SERIES_TIMES_S

LINEAR = {"skin_flow_exponent": 1.0, "skin_relaxation_time_s": 3.0e-4}
DROP = DropConditions(drop_height_m=0.376)


def test_a_branch_split_in_three_at_one_time_is_that_branch() -> None:
    """G1 = 20 MPa as one branch, or as 10 + 6 + 4 MPa with the same relaxation time: the same
    drop (the branches' updates are linear in G, and the stable step sees their sum)."""
    one = simulate_drop(preset("adult", **LINEAR, skin_relaxation_modulus_pa=2.0e7), DROP)
    split = simulate_drop(preset(
        "adult", **LINEAR, skin_relaxation_modulus_pa=1.0e7,
        skin_relaxation_modulus_2_pa=6.0e6, skin_relaxation_time_2_s=3.0e-4,
        skin_relaxation_modulus_3_pa=4.0e6, skin_relaxation_time_3_s=3.0e-4,
    ), DROP)  # fmt: skip
    assert split.dt_s == one.dt_s
    assert split.peak_g == pytest.approx(one.peak_g, rel=1e-10)
    assert split.hic36 == pytest.approx(one.hic36, rel=1e-10)


def test_a_drop_with_a_three_branch_series_balances_its_energy() -> None:
    """The series' work is in the energy balance: kinetic + potential + strain + the branches'
    work stay constant to the explicit scheme's error. A slower third branch stiffens the
    skin's response and raises the peak."""
    series = {
        **LINEAR, "skin_relaxation_modulus_pa": 3.0e7, "skin_relaxation_time_s": 5.0e-5,
        "skin_relaxation_modulus_2_pa": 1.0e7, "skin_relaxation_time_2_s": 5.0e-4,
        "skin_relaxation_modulus_3_pa": 3.0e6, "skin_relaxation_time_3_s": 5.0e-3,
    }  # fmt: skip
    r = simulate_drop(preset("adult", **series), DROP)
    assert r.energy_error < 2e-3
    two = simulate_drop(preset("adult", **{**series, "skin_relaxation_modulus_3_pa": 0.0}), DROP)
    assert r.peak_g > two.peak_g


@pytest.mark.parametrize(
    ("name", "value"),
    [
        ("skin_relaxation_modulus_2_pa", -1.0),
        ("skin_relaxation_modulus_3_pa", math.nan),
        ("skin_relaxation_time_2_s", 0.0),
        ("skin_relaxation_time_3_s", 20.0),
    ],
)
def test_bad_series_constants_are_refused_by_name(name: str, value: float) -> None:
    with pytest.raises(InvalidParameterError, match=name):
        preset("adult", **{name: value}).validate()


def test_the_series_candidate_fixes_its_times_and_fits_its_moduli() -> None:
    law = LAWS["mooney_rivlin_prony_series"]
    values = {c.name: c.start for c in law.constants}
    p = preset("adult", **law.params(values))
    times = (p.skin_relaxation_time_s, p.skin_relaxation_time_2_s, p.skin_relaxation_time_3_s)
    assert times == SERIES_TIMES_S and SERIES_TIMES_S[0] <= 1e-4 and SERIES_TIMES_S[-1] >= 1e-2
    assert p.skin_flow_exponent == 1.0
    assert p.skin_relaxation_modulus_2_pa == values["skin_relaxation_modulus_2_pa"]
