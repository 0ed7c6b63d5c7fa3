"""The surface layer between skin and plate (headform.contact): a Kelvin-Voigt interface law
with its own stiffness and damping per unit area, checked against the rigid sphere on a damped
Winkler foundation, its energy and momentum, its limits and its parameters' validation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from headform import integrator as itg
from headform.params import (
    G_UNIT_M_PER_S2,
    GRAVITY_M_PER_S2,
    DropConditions,
    InvalidParameterError,
    preset,
)
from headform.solver import Simulation, simulate_drop

DROP = DropConditions(drop_height_m=0.376, duration_s=0.06)


def winkler_force_n(d: float, rate: float, k: float, c: float, radius_m: float) -> float:
    """Force of a rigid sphere pressed ``d`` into a Kelvin-Voigt Winkler layer at the rate
    ``rate``: the integral of max(0, k u + c rate) over the contact, u = d - r^2 / 2R, whose
    area element is 2 pi R du."""
    if d <= 0.0:
        return 0.0
    u0 = max(0.0, -c * rate / k)  # points with u < u0 are being released: no pressure
    if d <= u0:
        return 0.0
    return 2.0 * math.pi * radius_m * (0.5 * k * (d * d - u0 * u0) + c * rate * (d - u0))


def rigid_sphere_drop(
    k: float, c: float, mass_kg: float, radius_m: float, speed: float
) -> tuple[float, float]:
    """(peak force N, rebound speed m/s) of a rigid sphere falling onto the layer, gravity on."""

    def rhs(_t: float, y: np.ndarray) -> list[float]:
        return [y[1], GRAVITY_M_PER_S2 - winkler_force_n(y[0], y[1], k, c, radius_m) / mass_kg]

    def lift_off(t: float, y: np.ndarray) -> float:
        return y[0] + (1e-9 if t < 1e-4 else 0.0)

    lift_off.terminal = True
    lift_off.direction = -1
    sol = solve_ivp(rhs, (0.0, 0.1), [0.0, speed], max_step=1e-6, rtol=1e-9, atol=1e-12,
                    events=lift_off)  # fmt: skip
    force = [winkler_force_n(d, r, k, c, radius_m) for d, r in sol.y.T]
    return max(force), -sol.y[1, -1]


def stiff_skin(factor: float, **layer: float) -> dict[str, float]:
    """An undamped, frictionless skin ``factor`` times stiffer than the seed's, and the layer."""
    return {
        "skin_c10_pa": 6e4 * factor,
        "skin_c01_pa": 5e5 * factor,
        "skin_bulk_modulus_pa": min(1.5e8 * factor, 1e10),
        "skin_relaxation_modulus_pa": 0.0,
        "friction_coefficient": 0.0,
        **layer,
    }


def test_a_stiff_skin_on_the_layer_is_the_rigid_sphere_on_a_damped_winkler_foundation() -> None:
    """As the skin stiffens, the headform on a layer of 1e9 Pa/m and 1e6 Pa s/m (a 1 ms damping
    time) tends to the rigid sphere on the same layer, integrated independently (scipy): skin 10
    times the seed's: peak +3.6 %, rebound +16 % (the damper in series with the skin's
    compliance dissipates less); 60 times: +0.6 % / +0.6 % (measured). Undamped on a softer layer
    the rebound is the impact speed and the peak the sphere's within 2 %."""
    layer = {"surface_layer_stiffness_pa_per_m": 1e9, "surface_layer_damping_pa_s_per_m": 1e6}
    radius = 0.165 / 2.0
    f_ref, rebound_ref = rigid_sphere_drop(1e9, 1e6, 4.5, radius, DROP.speed_m_per_s)
    peak_ref_g = f_ref / 4.5 / G_UNIT_M_PER_S2
    errors = []
    for factor in (10.0, 60.0):
        run = simulate_drop(preset("adult", **stiff_skin(factor, **layer)), DROP)
        errors.append((run.peak_g / peak_ref_g - 1.0, run.rebound_m_per_s / rebound_ref - 1.0))
    assert abs(errors[1][0]) < 0.015 and abs(errors[1][1]) < 0.015
    assert errors[0][1] > 0.1  # the soft skin's rebound is far from the rigid sphere's
    assert abs(errors[1][1]) < 0.2 * abs(errors[0][1])
    elastic = {"surface_layer_stiffness_pa_per_m": 2e8}
    f_ref, rebound_ref = rigid_sphere_drop(2e8, 0.0, 4.5, radius, DROP.speed_m_per_s)
    run = simulate_drop(preset("adult", **stiff_skin(10.0, **elastic)), DROP)
    assert run.contact_force_n.max() == pytest.approx(f_ref, rel=0.02)
    assert run.rebound_m_per_s == pytest.approx(rebound_ref, rel=0.005)
    assert rebound_ref == pytest.approx(DROP.speed_m_per_s, rel=0.002)


def test_the_layer_keeps_the_energy_and_momentum_balance_and_the_step() -> None:
    """On the default skin, a damped layer: the energy balance closes within 0.3 % (0.05-0.13 %
    measured; the layer's
    dissipation counted as contact energy), the contact impulse (elastic and damper forces)
    equals the momentum change, the damping (implicit) leaves the stable step as it is, and
    damping lowers the rebound."""
    soft = {"surface_layer_stiffness_pa_per_m": 1e10}
    runs = {}
    for c in (0.0, 1e6, 1e7):
        params = preset("adult", **soft, surface_layer_damping_pa_s_per_m=c)
        sim = Simulation(params, DropConditions(duration_s=0.014))
        sim.step(int(0.014 / sim.dt_s))
        runs[c] = sim
    steps = {c: sim.dt_s for c, sim in runs.items()}
    assert steps[1e7] == steps[1e6] == steps[0.0]
    rebound = {}
    for c, sim in runs.items():
        h = sim.history
        assert sim.energy_error < 3e-3
        assert h[-1, itg.H_FN] == 0.0  # separated
        mass = sim.params.mass_kg
        impulse = np.sum(h[:, itg.H_FN]) * sim.dt_s - mass * GRAVITY_M_PER_S2 * h[-1, itg.H_TIME]
        rebound[c] = h[-1, itg.H_VZ]
        # the skin rings after lift-off, yet its momentum is the core's: 1e-5 measured
        assert impulse == pytest.approx(mass * (DROP.speed_m_per_s + rebound[c]), rel=1e-3)
    assert rebound[1e7] < rebound[1e6] < rebound[0.0]
    assert runs[1e7].history[-1, itg.H_CONT] > 1.0  # joules dissipated in the layer


def test_a_stiff_undamped_layer_tends_to_the_rigid_wall() -> None:
    """The layer's stiffness is physics, but as it grows the contact tends to the kinematic wall:
    1e12 Pa/m (70 times the skin's confined column) is within 1.5 % of it at 376 mm."""
    wall = simulate_drop(preset("adult"))
    stiff = simulate_drop(preset("adult", surface_layer_stiffness_pa_per_m=1e12))
    assert stiff.peak_g == pytest.approx(wall.peak_g, rel=0.015)
    assert stiff.hic36 == pytest.approx(wall.hic36, rel=0.03)


@pytest.mark.parametrize(
    ("changes", "name"),
    [
        ({"surface_layer_stiffness_pa_per_m": -1.0}, "surface_layer_stiffness_pa_per_m"),
        ({"surface_layer_stiffness_pa_per_m": 1e6}, "surface_layer_stiffness_pa_per_m"),
        ({"surface_layer_damping_pa_s_per_m": 1e5}, "surface_layer_damping_pa_s_per_m"),
        ({"surface_layer_stiffness_pa_per_m": 1e10, "surface_layer_damping_pa_s_per_m": -1.0},
         "surface_layer_damping_pa_s_per_m"),
        ({"surface_layer_stiffness_pa_per_m": 1e10, "contact_stiffness_factor": 4.0},
         "contact_stiffness_factor"),
        ({"surface_layer_stiffness_pa_per_m": math.nan}, "surface_layer_stiffness_pa_per_m"),
    ],
)  # fmt: skip
def test_bad_layer_parameters_are_refused_by_name(changes: dict, name: str) -> None:
    with pytest.raises(InvalidParameterError) as err:
        preset("adult", **changes)
    assert err.value.name == name
