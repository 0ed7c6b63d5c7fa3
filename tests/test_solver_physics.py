"""Whole-drop physics of the solver: energy balance, momentum, friction, hourglass energy, the
certification corridors and the rejection of bad input.

Tests that need particular material behaviour pass explicit parameters, so they hold whatever
the calibrated defaults are; the corridor and hourglass tests use the package defaults on
purpose (they are the acceptance criteria).
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from scipy.integrate import trapezoid

from headform import integrator as itg
from headform.params import (
    G_UNIT_M_PER_S2,
    GRAVITY_M_PER_S2,
    DropConditions,
    HeadformParams,
    InvalidParameterError,
    preset,
)
from headform.solver import Simulation
from solver_helpers import POWER_LAW_SKIN, cached_drop

VERTICAL = DropConditions()
OBLIQUE = DropConditions(impact_angle_deg=30.0)
UNDAMPED = {"skin_relaxation_modulus_pa": 0.0}
# an explicit viscoelastic branch of the calibrated magnitude (ten times the elastic shear
# modulus, relaxing in 0.5 ms), independent of the calibration itself
DAMPED = {"skin_relaxation_modulus_pa": 1.0e7, "skin_relaxation_time_s": 5.0e-4}
ENERGY_COLUMNS = (itg.H_KIN, itg.H_INT, itg.H_HG, itg.H_CONT, itg.H_VISC, itg.H_FRIC)


def balance_from_columns(h: np.ndarray) -> np.ndarray:
    """Kinetic + strain + hourglass + contact + dissipated - external work, minus its start."""
    total = h[:, list(ENERGY_COLUMNS)].sum(axis=1) - h[:, itg.H_EXT]
    return total - total[0]


@pytest.mark.parametrize("conditions", [VERTICAL, OBLIQUE], ids=["vertical", "oblique"])
def test_energy_balance_undamped_frictionless(conditions: DropConditions) -> None:
    """Nothing dissipates: the balance residual stays below 1 % of the impact energy (measured
    6e-4) and the headform rebounds with nearly all its speed (the rest rings in the skin)."""
    r = cached_drop(preset("adult", friction_coefficient=0.0, **UNDAMPED), conditions)
    h = r.history
    assert r.energy_error < 0.01
    np.testing.assert_allclose(balance_from_columns(h), h[:, itg.H_RESID], atol=1e-9)
    assert np.all(h[:, itg.H_VISC] == 0.0) and np.all(h[:, itg.H_FRIC] == 0.0)
    assert np.abs(h[:, itg.H_FX]).max() == 0.0
    assert r.rebound_m_per_s > 0.95 * conditions.speed_m_per_s  # measured 0.985
    assert h[:, itg.H_INT].max() > 0.3 * h[0, itg.H_KIN]  # the skin does store the impact


@pytest.mark.parametrize("angle_deg", [0.0, 30.0])
def test_default_step_is_stable_without_damping(angle_deg: float) -> None:
    """The hardest case for the explicit step: 950 mm, no viscous branch, no friction (both
    damp the highest modes). The contact nodes carry the element stiffness plus a penalty of
    the same size, so their frequency exceeds the element estimate L / c; the step's safety
    factor must cover that. (Measured: stable at safety 0.6; at 0.675 an element inverts.)"""
    conditions = DropConditions(drop_height_m=0.95, impact_angle_deg=angle_deg)
    r = cached_drop(preset("adult", friction_coefficient=0.0, **UNDAMPED), conditions)
    assert r.energy_error < 0.01
    assert r.rebound_m_per_s > 0.9 * conditions.speed_m_per_s


@pytest.mark.parametrize("conditions", [VERTICAL, OBLIQUE], ids=["vertical", "oblique"])
def test_friction_dissipates_and_the_balance_holds(conditions: DropConditions) -> None:
    r = cached_drop(preset("adult", friction_coefficient=0.41, **UNDAMPED), conditions)
    h = r.history
    assert r.energy_error < 0.01
    friction = h[:, itg.H_FRIC]
    assert np.all(np.diff(friction) >= 0.0)  # dissipation never runs backwards
    assert friction[-1] > 1e-3 * h[0, itg.H_KIN]  # the contact patch slides (measured 6 %)
    frictionless = cached_drop(preset("adult", friction_coefficient=0.0, **UNDAMPED), conditions)
    assert r.rebound_m_per_s < frictionless.rebound_m_per_s


@pytest.mark.parametrize("friction", [0.0, 0.41])
def test_energy_balance_with_the_viscoelastic_branch(friction: float) -> None:
    """With damping the balance must still close within 1 %: the branch's work must be
    integrated consistently with the leapfrog (second order in dt)."""
    r = cached_drop(preset("adult", friction_coefficient=friction, **DAMPED), VERTICAL)
    h = r.history
    assert h[-1, itg.H_VISC] > 0.3 * h[0, itg.H_KIN]  # a strongly damped drop
    assert r.rebound_m_per_s < 0.6 * VERTICAL.speed_m_per_s
    assert r.energy_error < 0.01


@pytest.mark.parametrize("friction", [0.0, 0.41])
def test_energy_balance_with_the_power_law_branch(friction: float) -> None:
    """The power-law dashpot changes only the decay of the overstress, not how its work is
    integrated: the balance closes as tightly (measured 6.6e-4 at mu = 0.41)."""
    r = cached_drop(preset("adult", friction_coefficient=friction, **POWER_LAW_SKIN), VERTICAL)
    assert r.history[-1, itg.H_VISC] > 0.3 * r.history[0, itg.H_KIN]
    assert r.energy_error < 2e-3


def test_damping_does_not_spoil_the_energy_balance() -> None:
    """The branch's work is exactly computable from its stress and strain history, so with
    damping the residual must stay small, of the order of the leapfrog's own O(dt^2) residual
    (measured 2.5e-4 damped, 7e-5 undamped, with the surface-point contact). A work estimate
    that pairs the stress at t_k with the rate at t_k - dt/2 is first order and gave 4.4e-2,
    so the bound 1e-3 separates the two by a factor of 40."""
    damped = cached_drop(preset("adult", friction_coefficient=0.0, **DAMPED), VERTICAL)
    undamped = cached_drop(preset("adult", friction_coefficient=0.0, **UNDAMPED), VERTICAL)
    assert undamped.energy_error < 1e-3
    assert damped.energy_error < 1e-3


@pytest.mark.parametrize("name", ["adult", "child"])
def test_momentum_contact_impulse_equals_velocity_change(name: str) -> None:
    """int F_n dt / M - g T equals the change of the sphere-centre velocity (-v_in -> rebound).

    The impulse changes the whole headform's momentum; the sphere centre moves with the core,
    and the skin's vibration after the impact carries ~0.1 % of the momentum: 1 % bound.
    """
    params = preset(name)
    r = cached_drop(params, VERTICAL)
    h = r.history
    t = h[:, itg.H_TIME]
    duration = t[-1] - t[0]
    dv = h[-1, itg.H_VZ] - h[0, itg.H_VZ]
    assert h[0, itg.H_VZ] == pytest.approx(-VERTICAL.speed_m_per_s, rel=1e-12)
    assert h[-1, itg.H_VZ] > 0.0 and h[-1, itg.H_FN] == 0.0  # rebounding, off the plate
    impulse = trapezoid(h[:, itg.H_FN], t)
    assert impulse / params.mass_kg - GRAVITY_M_PER_S2 * duration == pytest.approx(dv, rel=0.01)


@pytest.mark.parametrize("name", ["adult", "child"])
def test_momentum_accelerometer_integral_equals_velocity_change(name: str) -> None:
    """With the CG and accelerometer at the sphere centre, int a_z g_n dt - g T = dv_centre.

    The accelerometer measures the core, whose leapfrog velocity at the sample times is exactly
    the trapezoidal integral of its acceleration: rounding-level agreement.
    """
    params = preset(name, cg_offset_m=(0.0, 0.0, 0.0), accel_offset_m=(0.0, 0.0, 0.0))
    r = cached_drop(params, VERTICAL)
    h = r.history
    t = h[:, itg.H_TIME]
    dv = h[-1, itg.H_VZ] - h[0, itg.H_VZ]
    integral = trapezoid(h[:, itg.H_AZ] * G_UNIT_M_PER_S2, t) - GRAVITY_M_PER_S2 * (t[-1] - t[0])
    assert integral == pytest.approx(dv, rel=1e-9)
    assert dv > VERTICAL.speed_m_per_s  # in + rebound


@pytest.mark.parametrize(
    ("name", "low_g", "high_g"), [("adult", 225.0, 275.0), ("child", 245.0, 300.0)]
)
def test_certification_corridor(name: str, low_g: float, high_g: float) -> None:
    """376 mm drop with the package defaults: the seed's Table 1 corridors."""
    r = cached_drop(preset(name), DropConditions(drop_height_m=0.376))
    assert low_g <= r.peak_g <= high_g


@pytest.mark.parametrize("name", ["adult", "child"])
@pytest.mark.parametrize("height_m", [0.376, 0.95])
def test_hourglass_energy_is_small(name: str, height_m: float) -> None:
    """Hourglass energy stays under 10 % of the strain energy (issue's acceptance bound)."""
    r = cached_drop(preset(name), DropConditions(drop_height_m=height_m))
    assert 0.0 < r.hourglass_ratio < 0.10


def test_summary_fields() -> None:
    r = cached_drop(preset("adult"), VERTICAL)
    summary = r.summary()
    assert summary["n_elements"] == 1176 and summary["n_nodes"] == 1851  # 14 x 2, 3 x 617
    assert summary["dt_s"] > 0.0 and summary["pulse_ms"] > 0.0
    assert summary["hic15"] <= summary["hic36"] * (1.0 + 1e-12)
    assert all(math.isfinite(float(v)) for v in summary.values())


@pytest.mark.parametrize(
    ("overrides", "name"),
    [
        ({"mass_kg": -4.5}, "mass_kg"),
        ({"diameter_m": 0.130}, "diameter_m"),
        ({"skin_c10_pa": math.nan}, "skin_c10_pa"),
        ({"cg_offset_m": (0.0, math.nan, 0.0)}, "cg_offset_m"),
        ({"skin_bulk_modulus_pa": math.inf}, "skin_bulk_modulus_pa"),
        ({"skin_c10_pa": -1.1e6, "skin_c01_pa": 1.1e6}, "skin_c10_pa"),
        ({"friction_coefficient": -0.1}, "friction_coefficient"),
        ({"skin_flow_exponent": 0.5}, "skin_flow_exponent"),
        ({"mesh_level": 0}, "mesh_level"),
        ({"mesh_divisions": 11}, "mesh_divisions"),
        ({"mesh_divisions": 2}, "mesh_divisions"),
        ({"mesh_layers": -1}, "mesh_layers"),
        ({"headform": "robot"}, "headform"),
    ],
)
def test_bad_parameters_are_rejected_by_name(overrides: dict[str, object], name: str) -> None:
    with pytest.raises(InvalidParameterError) as info:
        preset("adult", **overrides)
    assert name in info.value.name
    assert name in str(info.value)
    # also when the dataclass is built directly and handed to the solver
    fields = {"headform": "adult", **overrides}
    with pytest.raises(InvalidParameterError) as info:
        Simulation(HeadformParams(**fields))
    assert name in str(info.value)


def test_bad_mass_properties_are_rejected() -> None:
    # a free skin (~1.1 kg at 3000 kg/m^3) heavier than 90 % of the headform: no core mass left
    with pytest.raises(InvalidParameterError, match="mass_kg"):
        Simulation(preset("adult", mass_kg=1.0, skin_density_kg_per_m3=3000.0))
    # moments of inertia smaller than the skin's own
    with pytest.raises(InvalidParameterError, match="inertia_kg_m2"):
        Simulation(preset("adult", inertia_kg_m2=(0.002, 0.002, 0.002)))


@pytest.mark.parametrize(
    ("conditions", "name"),
    [
        (DropConditions(drop_height_m=math.nan), "drop_height_m"),
        (DropConditions(drop_height_m=-0.1), "drop_height_m"),
        (DropConditions(impact_angle_deg=120.0), "impact_angle_deg"),
        (DropConditions(angular_velocity_rad_per_s=(0.0, math.inf, 0.0)), "angular_velocity"),
    ],
)
def test_bad_conditions_are_rejected_by_name(conditions: DropConditions, name: str) -> None:
    with pytest.raises(InvalidParameterError, match=name):
        Simulation(preset("adult"), conditions)


def test_bad_solver_arguments_are_rejected() -> None:
    with pytest.raises(InvalidParameterError, match="time_step_scale"):
        Simulation(preset("adult"), time_step_scale=2.0)
    sim = Simulation(preset("adult"))
    with pytest.raises(InvalidParameterError, match="plate_z_m"):
        sim.step(10, plate_z_m=math.nan)


@pytest.mark.parametrize("angle_deg", [4.0, 25.0])
def test_a_mesh_turned_with_the_impact_angle_gives_the_vertical_drop_in_turned_axes(
    angle_deg: float,
) -> None:
    """A sphere whose centre of gravity and accelerometer sit at its centre and whose mesh
    turns with it meets the plate exactly as in the vertical drop: the accelerometer reads the
    vertical drop's specific force in axes turned by the angle (a_x = -sin a a_z, a_z = cos a
    a_z, to round-off), whereas the unturned mesh meets the plate elsewhere on its cells."""
    p = preset("adult", mesh="seed")
    assert p.cg_offset_m == (0.0, 0.0, 0.0) and p.accel_offset_m == (0.0, 0.0, 0.0)
    tilted = DropConditions(drop_height_m=0.5, impact_angle_deg=angle_deg)
    turned = replace(p, mesh_turn_deg=angle_deg)
    vertical, turned, plain = (
        _accel_history(q, c) for q, c in ((p, DropConditions(drop_height_m=0.5)),
                                          (turned, tilted), (p, tilted))
    )  # fmt: skip
    a = math.radians(angle_deg)
    expected = vertical[:, 2:3] * np.array([[-math.sin(a), 0.0, math.cos(a)]])
    peak = vertical[:, 2].max()
    assert peak > 100.0
    assert np.abs(turned - expected).max() < 1e-9 * peak
    assert np.abs(plain - expected).max() > 1e-3 * peak


def _accel_history(params: HeadformParams, conditions: DropConditions) -> np.ndarray:
    sim = Simulation(params, conditions)
    sim.advance_to(2e-3)
    return sim.history[:, itg.H_AX : itg.H_AZ + 1]
