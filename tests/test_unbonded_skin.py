"""A skin not bonded to the core (``skin_bonded=0``, headform.contact.core_contact): its inner
nodes rest on the core's sphere, slide on it with Coulomb friction and may lift off it, the rim
held. Checked by what must hold whatever the friction: no force in free flight, no node inside
the core, lift-off where the skin bulges, momentum and angular momentum kept, the energy balance,
time-step convergence, and the order of the friction's effect."""

from __future__ import annotations

import numpy as np
import pytest

from headform import integrator as itg
from headform.params import GRAVITY_M_PER_S2, DropConditions, InvalidParameterError, preset
from headform.solver import Simulation, simulate_drop
from solver_helpers import rotation_matrix

CERT = DropConditions(drop_height_m=0.376)


def unbonded(mu: float = 0.3, **extra: object) -> object:
    return preset("adult", skin_bonded=0, skin_core_friction_coefficient=mu, **extra)


def _radii(sim: Simulation) -> np.ndarray:
    """Distances of the resting inner nodes from the core's sphere centre, minus its radius."""
    state = sim.get_state()
    centre = state["rb_pos"] + rotation_matrix(state["rb_q"]) @ sim._const["centre_r"]
    nodes = sim._const["skin_nodes"]
    return np.linalg.norm(state["x"][nodes] - centre, axis=1) - 0.5 * sim.params.core_diameter_m


def _momentum_z(sim: Simulation) -> float:
    """The headform's vertical momentum: core and every free skin node (velocities of the
    state, at t - dt/2)."""
    state, mass, free = sim.get_state(), sim._const["mass"], sim._const["free"]
    return float(sim.core.mass_kg * state["rb_vel"][2] + mass[free] @ state["v"][free, 2])


def _angular_momentum(sim: Simulation) -> np.ndarray:
    """The headform's angular momentum about the world origin: the core's spin and orbit and the
    free skin nodes'."""
    state, mass, free = sim.get_state(), sim._const["mass"], sim._const["free"]
    x, v = state["x"][free], state["v"][free]
    core = state["rb_mom"] + sim.core.mass_kg * np.cross(state["rb_pos"], state["rb_vel"])
    return core + np.einsum("n,ni->i", mass[free], np.cross(x, v))


def test_only_the_rim_of_an_unbonded_skin_is_held() -> None:
    bonded = Simulation(preset("adult"), CERT)
    sim = Simulation(unbonded(), CERT)
    inner = bonded.mesh.inner_nodes
    rim = inner[np.abs(bonded.mesh.nodes_m[inner, 2]) < 1e-9]
    assert len(rim) == 4 * 14  # the rim ring of the 14 x 2 mesh
    np.testing.assert_array_equal(sim._const["slaved"], rim)
    assert set(sim._const["skin_nodes"]) == set(inner) - set(rim)
    assert len(bonded._const["skin_nodes"]) == 0
    # the resting inner nodes' mass moves from the core to the skin: the total stays
    assert sim.core.mass_kg + sim._const["mass"][sim._const["free"]].sum() == pytest.approx(4.5)
    assert sim.core.mass_kg < bonded.core.mass_kg


def test_in_free_flight_the_skin_neither_presses_on_nor_leaves_the_core() -> None:
    """Skin and core fall together: the accelerometer reads 0 g until the skin touches the
    plate (measured 2e-11 g) and the inner nodes stay on the sphere."""
    sim = Simulation(unbonded(), DropConditions(drop_height_m=0.376, gap_m=0.01))
    sim.advance_to(0.003)  # contact at 3.6 ms
    h = sim.history
    assert h[:, itg.H_FN].max() == 0.0
    assert np.abs(h[:, itg.H_AX : itg.H_AZ + 1]).max() < 1e-8
    assert np.abs(_radii(sim)).max() < 1e-9


def test_the_inner_nodes_never_enter_the_core_and_lift_off_beside_the_contact() -> None:
    """The constraint holds to the core's recoil in one step (measured -7e-9 m); the skin bulges
    off the core beside the contact patch (measured 1.0 mm at 376 mm), which a bonded skin
    cannot."""
    sim = Simulation(unbonded(), DropConditions(drop_height_m=0.376, duration_s=0.008))
    deepest, highest = 0.0, 0.0
    while sim.time_s < 0.0075:
        sim.step(25)
        r = _radii(sim)
        deepest, highest = min(deepest, r.min()), max(highest, r.max())
    assert deepest > -1e-7
    assert highest > 3e-4


def test_an_unbonded_drop_keeps_momentum_and_energy() -> None:
    """Plate impulse minus gravity's equals the whole headform's momentum change (core and every
    free skin node), and the energy balance closes (the core contact's landing and slip losses
    are in it), at both ends of the friction range and tilted."""
    for mu, angle in ((0.0, 0.0), (0.3, 0.0), (2.0, 0.0), (0.3, 25.0)):
        conditions = DropConditions(drop_height_m=0.376, impact_angle_deg=angle, duration_s=0.012)
        sim = Simulation(unbonded(mu), conditions)
        p0 = _momentum_z(sim)
        sim.advance_to(conditions.duration_s)
        n = sim.n_samples
        impulse = sim.dt_s * sim.history[:, itg.H_FN].sum() - (n - 0.5) * sim.dt_s * 4.5 * (
            GRAVITY_M_PER_S2
        )
        assert _momentum_z(sim) - p0 == pytest.approx(impulse, rel=1e-6, abs=1e-9), (mu, angle)
        assert sim.energy_error < 2e-3, (mu, angle)


def test_a_free_spin_of_an_unbonded_headform_keeps_its_angular_momentum() -> None:
    """Spinning in free flight, the skin presses on or lifts off the core (centrifugal loads);
    the contact's forces act on node and core at the same point, so the total angular momentum
    changes only by gravity's moment (as for the bonded skin, tests/test_rigid.py)."""
    conditions = DropConditions(
        impact_speed_m_per_s=0.0, gap_m=0.9, angular_velocity_rad_per_s=(20.0, 5.0, 10.0),
        duration_s=0.03,
    )  # fmt: skip
    sim = Simulation(unbonded(0.3, skin_relaxation_modulus_pa=0.0), conditions)
    l0 = _angular_momentum(sim)
    sim.step(2000)
    change = _angular_momentum(sim) - l0
    # gravity's moment only has x and y components: z is kept to rounding
    assert abs(change[2]) < 1e-10 * np.linalg.norm(l0)
    assert sim.energy_error < 1e-4


def test_unbonded_results_converge_in_the_time_step() -> None:
    """The kinematic constraint needs no tuning: halving the step moves peak and HIC36 by at
    most 0.15 % (measured -0.04 / -0.07 % frictionless, -0.11 / -0.15 % at mu 0.3, 950 mm)."""
    for mu in (0.0, 0.3):
        conditions = DropConditions(drop_height_m=0.95)
        a = simulate_drop(unbonded(mu), conditions)
        b = simulate_drop(unbonded(mu), conditions, time_step_scale=0.5)
        assert a.peak_g == pytest.approx(b.peak_g, rel=3e-3)
        assert a.hic36 == pytest.approx(b.hic36, rel=3e-3)


def test_an_unbonded_skin_needs_the_graded_mesh() -> None:
    """The sliding skin's discretisation error is larger than the bonded one's: at 950 mm (the
    power-law branch of the unbonded candidate, mu 0.3) the default 14 x 2 mesh is -6.5 % peak
    and -10.4 % HIC36 from 28 x 4 (measured; bonded: +0.2 / -0.2 % against 40 x 4), the graded
    mesh within 0.4 % (measured +0.1 / -0.3 %)."""
    skin = {"skin_relaxation_modulus_pa": 5.15e7, "skin_relaxation_time_s": 1.13e-3,
            "skin_flow_exponent": 1.83}  # fmt: skip
    drop = DropConditions(drop_height_m=0.95)
    results = {mesh: simulate_drop(preset("adult", mesh=mesh, skin_bonded=0, **skin), drop)
               for mesh in ("default", "graded", "converged")}  # fmt: skip
    ref = results["converged"]
    assert results["graded"].peak_g == pytest.approx(ref.peak_g, rel=0.01)
    assert results["graded"].hic36 == pytest.approx(ref.hic36, rel=0.01)
    assert results["default"].hic36 < 0.93 * ref.hic36


def test_friction_on_the_core_stiffens_the_skin_toward_the_bonded_one() -> None:
    """A skin that slides on the core is less confined, so softer: at 376 mm the default skin
    gives 162 g frictionless, 185 g at mu 0.3, 228 g at mu 2 and 248 g bonded (its lift-off
    keeps even the stuck skin below the bonded one)."""
    peaks = [simulate_drop(unbonded(mu), CERT).peak_g for mu in (0.0, 0.3, 2.0)]
    bonded = simulate_drop(preset("adult"), CERT).peak_g
    assert peaks[0] < peaks[1] < peaks[2] < bonded
    assert peaks[0] < 0.75 * bonded


@pytest.mark.parametrize(
    ("overrides", "name"),
    [
        ({"skin_bonded": 2}, "skin_bonded"),
        ({"skin_bonded": 0.5}, "skin_bonded"),
        ({"skin_core_friction_coefficient": -0.1}, "skin_core_friction_coefficient"),
    ],
)
def test_bad_unbonded_skin_parameters_are_refused_by_name(overrides: dict, name: str) -> None:
    with pytest.raises(InvalidParameterError, match=name):
        preset("adult", **overrides).validate()
