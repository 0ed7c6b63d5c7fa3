"""Shared helpers of the solver tests: memoised drops and exact rigid-body bookkeeping."""

from __future__ import annotations

import functools

import numpy as np

from headform.element import reference_quantities
from headform.params import DropConditions, HeadformParams
from headform.solver import DropResult, Simulation, simulate_drop

POWER_LAW_SKIN = {
    "skin_relaxation_modulus_pa": 6.567e7, "skin_relaxation_time_s": 2.481e-4,
    "skin_flow_exponent": 6.0,
}  # fmt: skip
"""The power-law dashpot (m = 6) at the constants examples/flow_exponent_study.py calibrates."""


@functools.lru_cache(maxsize=64)
def cached_drop(
    params: HeadformParams, conditions: DropConditions | None = None, time_step_scale: float = 1.0
) -> DropResult:
    """``simulate_drop`` memoised over the test session (the inputs are frozen dataclasses).

    Callers must not modify the result's arrays.
    """
    return simulate_drop(params, conditions or DropConditions(), time_step_scale)


def rotation_matrix(q: np.ndarray) -> np.ndarray:
    """Body -> world rotation of the unit quaternion (w, x, y, z), written out independently of
    the solver's own conversion."""
    w, x, y, z = q
    return np.array(
        [
            [w * w + x * x - y * y - z * z, 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), w * w - x * x + y * y - z * z, 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), w * w - x * x - y * y + z * z],
        ]
    )


def free_node_masses(sim: Simulation) -> tuple[np.ndarray, np.ndarray]:
    """(masses, node indices) of the skin nodes that are not bonded to the core: the lumped
    mass rho V0 / 8 per element corner, as the solver's mass matrix is defined."""
    mesh = sim.mesh
    _, vol0, _ = reference_quantities(mesh.nodes_m, mesh.hexes)
    mass = np.zeros(mesh.n_nodes)
    np.add.at(mass, mesh.hexes.ravel(), np.repeat(sim.params.skin_density_kg_per_m3 * vol0 / 8, 8))
    free = np.arange(mesh.n_surface_nodes, mesh.n_nodes)
    return mass[free], free


def total_momenta(
    sim: Simulation, node_mass: np.ndarray, free: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(linear momentum, angular momentum about the world origin, total mass x CG position) of
    the current state: rigid core (its CG, momentum and spin) plus the free skin nodes."""
    state = sim.get_state()
    m_core = sim.core.mass_kg
    x = state["x"][free]
    v = state["v"][free]
    momentum = m_core * state["rb_vel"] + node_mass @ v
    angular = state["rb_mom"] + m_core * np.cross(state["rb_pos"], state["rb_vel"])
    angular = angular + np.einsum("n,ni->i", node_mass, np.cross(x, v))
    first_moment = m_core * state["rb_pos"] + node_mass @ x
    return momentum, angular, first_moment
