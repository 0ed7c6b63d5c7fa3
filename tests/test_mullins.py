"""Stress softening of the skin (the Mullins effect, Ogden-Roxburgh) in a drop: it dissipates on
unloading only, its pseudo-energy closes the energy balance, a skin conditioned above every
energy of the drop is pseudo-elastic, and bad constants are refused by name. The element-level
law (analytic stress along a load cycle, pseudo-energy, the branch's softening) is tested in
tests/test_element.py."""

from __future__ import annotations

import pytest

from headform.params import DropConditions, InvalidParameterError, preset
from headform.solver import Simulation, simulate_drop

DROP = DropConditions(drop_height_m=0.376, duration_s=0.03)
ELASTIC = {"skin_relaxation_modulus_pa": 0.0, "skin_flow_exponent": 1.0}
"""The seed's hyperelastic skin without a branch: the softening is its only dissipation."""
SOFTENING = {"skin_mullins_damage": 0.5, "skin_mullins_energy_pa": 2.0e4}


def test_a_virgin_skin_softens_on_unloading_only() -> None:
    """On a virgin skin the loading follows the virgin curve, so the peak is that of the skin
    without softening (measured +0.03 %: elements that unload and reload during the pulse); the
    unloading is softer, so the rebound falls (measured 2.64 -> 2.03 m/s) and the pulse's tail
    with it (HIC36 1275 -> 903)."""
    plain = simulate_drop(preset("adult", **ELASTIC), DROP)
    soft = simulate_drop(preset("adult", **ELASTIC, **SOFTENING), DROP)
    assert soft.peak_g == pytest.approx(plain.peak_g, rel=2e-3)
    assert soft.rebound_m_per_s < 0.85 * plain.rebound_m_per_s
    assert soft.hic36 < 0.8 * plain.hic36
    assert soft.energy_error < 2e-3


def test_the_softening_keeps_what_it_dissipated_in_the_pseudo_energy() -> None:
    """The skin's energy is Ogden-Roxburgh's pseudo-energy: after the rebound it holds what the
    softening dissipated (the kinetic energy lost beyond the plain skin's losses), and the
    balance closes as without softening (measured 4.9e-4 both)."""
    sims = {}
    for name, extra in (("plain", {}), ("soft", SOFTENING)):
        sim = Simulation(preset("adult", **ELASTIC, **extra), DROP)
        sim.advance_to(DROP.duration_s)
        sims[name] = sim.energy()
    plain, soft = sims["plain"], sims["soft"]
    lost = (plain["kinetic_j"] - soft["kinetic_j"]) - (plain["external_work_j"]
                                                       - soft["external_work_j"])  # fmt: skip
    assert lost > 4.0  # of 16.6 J at impact
    held = soft["internal_j"] - plain["internal_j"]
    assert held == pytest.approx(lost, rel=0.03)
    assert soft["error"] < 2e-3


def test_a_skin_conditioned_above_the_drop_is_pseudo_elastic() -> None:
    """A skin conditioned to an energy density no element of the drop reaches stays below its
    largest energy everywhere: one softened curve for loading and unloading, so a stiffness
    loss (the peak falls) but no hysteresis (the rebound within 3 % of the plain skin's;
    measured -1.5 %, the bulk modulus carries most of a confined skin's stiffness)."""
    plain = simulate_drop(preset("adult", **ELASTIC), DROP)
    conditioned = simulate_drop(
        preset("adult", **ELASTIC, **SOFTENING, skin_mullins_preconditioning_pa=1.0e6), DROP
    )
    assert conditioned.peak_g < 0.995 * plain.peak_g
    assert conditioned.rebound_m_per_s == pytest.approx(plain.rebound_m_per_s, rel=0.03)


@pytest.mark.parametrize(
    ("overrides", "name"),
    [
        ({"skin_mullins_damage": 0.96}, "skin_mullins_damage"),
        ({"skin_mullins_damage": -0.1}, "skin_mullins_damage"),
        ({"skin_mullins_energy_pa": 0.5}, "skin_mullins_energy_pa"),
        ({"skin_mullins_preconditioning_pa": -1.0}, "skin_mullins_preconditioning_pa"),
        ({"skin_mullins_damage": 0.3, "skin_c10_pa": -1.0e4}, "skin_mullins_damage"),
    ],
)
def test_bad_softening_constants_are_refused_by_name(overrides: dict, name: str) -> None:
    with pytest.raises(InvalidParameterError, match=name):
        preset("adult", **overrides).validate()
