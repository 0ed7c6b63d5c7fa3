"""Plane contact (headform.contact): the kinematic rigid wall (the default) and the penalty with
elastic-slip Coulomb friction, and the moving plate of the Simulation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from headform import integrator as itg
from headform.contact import layer_dampers, plane_contact, rigid_wall, surface_points
from headform.mesh import build_skin_mesh
from headform.params import DropConditions, preset
from headform.solver import Simulation, simulate_drop

K_NODE = 2.0e5  # N/m
LAYER_TAU = 2e-3  # s: a damper of 400 N s/m per point


def contact(
    z: list[float], vel: np.ndarray | None = None, mu: float = 0.4, plate_z: float = 0.0,
    dt: float = 1e-5, f_tan: np.ndarray | None = None, node_layer: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, tuple[float, float, float, float, float]]:  # fmt: skip
    """Nodes at heights ``z`` (x = y = 0), each a point of stiffness K_NODE: (forces,
    tangential springs, kernel return); ``node_layer`` receives the nodes' force shares."""
    n = len(z)
    x = np.zeros((n, 3))
    x[:, 2] = z
    v = np.zeros((n, 3)) if vel is None else vel
    springs = np.zeros((n, 2)) if f_tan is None else f_tan
    f = np.zeros((n, 3))
    # node-to-plane points: one node each, weight 1, no offset
    nodes = np.repeat(np.arange(n, dtype=np.int64)[:, None], 4, axis=1)
    weights = np.zeros((n, 4))
    weights[:, 0] = 1.0
    layer = np.zeros((0, 2)) if node_layer is None else node_layer
    out = plane_contact(
        x, v, nodes, weights, np.zeros(n), np.full(n, K_NODE), mu, plate_z, dt, springs, f,
        LAYER_TAU, layer,
    )
    return f, springs, out


def test_normal_penalty_force_and_energy() -> None:
    f, _, (fn, fx, fy, stored, dissipated) = contact([-1e-4, 2e-4, -3e-4], plate_z=0.0)
    np.testing.assert_allclose(f[:, 2], [K_NODE * 1e-4, 0.0, K_NODE * 3e-4], rtol=1e-14)
    assert fn == pytest.approx(K_NODE * 4e-4, rel=1e-14)
    assert stored == pytest.approx(0.5 * K_NODE * (1e-4**2 + 3e-4**2), rel=1e-14)
    assert fx == fy == dissipated == 0.0
    # the plate height moves the contact: a plate at z = 0.5 mm pushes the node at 0.2 mm too
    f, _, _ = contact([2e-4], plate_z=5e-4)
    assert f[0, 2] == pytest.approx(K_NODE * 3e-4, rel=1e-12)


def test_sticking_node_loads_the_tangential_spring() -> None:
    """Small tangential motion: an elastic spring k * slip, below mu f_n, nothing dissipated."""
    dt = 1e-5
    vel = np.array([[0.3, -0.4, 0.0]])
    springs = np.zeros((1, 2))
    for step in range(1, 4):
        f, springs, (_, fx, fy, stored, dissipated) = contact(
            [-1e-3], vel, mu=0.5, dt=dt, f_tan=springs
        )
        slip = step * dt * vel[0, :2]
        np.testing.assert_allclose(f[0, :2], -K_NODE * slip, rtol=1e-12)
        assert (fx, fy) == pytest.approx(tuple(-K_NODE * slip), rel=1e-12)
        assert dissipated == 0.0
        assert stored == pytest.approx(
            0.5 * K_NODE * 1e-3**2 + 0.5 * K_NODE * float(slip @ slip), rel=1e-12
        )


def test_sliding_node_obeys_coulomb_and_dissipates_mu_fn_v_dt() -> None:
    """Sliding at speed v: force mu f_n against the motion; once sliding, each step dissipates
    exactly mu f_n |v| dt (the return mapping removes the spring's excess)."""
    mu, dt, gap = 0.41, 1e-5, 1e-3
    vel = np.array([[0.6, 0.8, 0.0]])  # |v| = 1 m/s: 10 um per step
    springs = np.zeros((1, 2))
    limit = mu * K_NODE * gap  # 82 N, reached after limit / (k |v| dt) = 41 steps
    total = 0.0
    per_step = []
    for _ in range(100):
        f, springs, (_, _, _, _, dissipated) = contact(
            [-gap], vel, mu=mu, dt=dt, f_tan=springs
        )  # fmt: skip
        total += dissipated
        per_step.append(dissipated)
        assert math.hypot(*f[0, :2]) <= limit * (1.0 + 1e-12)
    np.testing.assert_allclose(f[0, :2], -limit * vel[0, :2], rtol=1e-12)
    stick = int(limit / (K_NODE * dt))  # steps before the spring reaches the Coulomb limit
    assert per_step[: stick - 1] == [0.0] * (stick - 1)
    np.testing.assert_allclose(per_step[stick + 1 :], limit * dt, rtol=1e-9)
    assert total == pytest.approx(limit * dt * (100 - stick), rel=0.02)


def test_separation_releases_the_spring_as_dissipation() -> None:
    springs = np.array([[3.0, -4.0]])
    f, springs, (fn, _, _, stored, dissipated) = contact([1e-4], f_tan=springs)
    assert fn == 0.0 and stored == 0.0
    assert np.all(f == 0.0)
    np.testing.assert_array_equal(springs, 0.0)
    assert dissipated == pytest.approx(25.0 / (2.0 * K_NODE), rel=1e-14)


def test_frictionless_contact_has_no_tangential_force() -> None:
    f, springs, (_, fx, fy, _, dissipated) = contact([-1e-3], np.array([[2.0, 1.0, 0.0]]), mu=0.0)
    assert fx == fy == dissipated == 0.0
    assert np.all(f[0, :2] == 0.0)
    np.testing.assert_array_equal(springs, 0.0)


def test_layer_dampers_are_implicit_and_never_pull() -> None:
    """A surface layer's nodal damper: the pressed points' dampers and normal forces land in
    ``node_layer``; a pressed node gets d = c (u - v') with v' its velocity after the kick
    including d (backward Euler, so a damper of any size leaves it at most at rest relative to
    the plate), a node
    pulled away is held back by at most its elastic share, and a node not pressed gets none."""
    c, m, kick = LAYER_TAU * K_NODE, 1e-3, 1e-5
    layer = np.zeros((3, 2))
    vel = np.array([[0.0, 0.0, -2.0], [0.0, 0.0, 3.0], [0.0, 0.0, -2.0]])
    f, _, (fn, *_) = contact([-1e-4, -1e-4, 1e-4], vel, node_layer=layer)
    np.testing.assert_allclose(layer, [[c, K_NODE * 1e-4], [c, K_NODE * 1e-4], [0, 0]], rtol=1e-14)
    mass = np.full(3, m)
    total, power = layer_dampers(vel, f, mass, layer, 0.0, G0, kick, 0.5 * kick)
    v_pred = -2.0 + kick * (K_NODE * 1e-4 / m - G0)
    d0 = -c * v_pred / (1.0 + kick * c / m)
    assert f[0, 2] == pytest.approx(K_NODE * 1e-4 + d0, rel=1e-14)
    v_after = v_pred + kick * d0 / m
    assert d0 == pytest.approx(-c * v_after, rel=1e-12)  # the damper sees the end velocity
    assert f[1, 2] == 0.0  # pulled up at 3 m/s: c v = 1200 N against a 20 N share: no force
    assert f[2, 2] == 0.0  # above the plate, no share, no damper
    assert total == pytest.approx(d0 - K_NODE * 1e-4, rel=1e-12)
    v_t0 = -2.0 + 0.5 * kick * (f[0, 2] / m - G0)
    v_t1 = 3.0 + 0.5 * kick * (0.0 / m - G0)
    assert power == pytest.approx(-d0 * v_t0 + K_NODE * 1e-4 * v_t1, rel=1e-12)
    assert power > 0.0 and np.all(layer == 0.0)  # dissipates; the node arrays are reset
    # an enormous damper only stops the node, it never throws it back
    layer[0] = (1e12, 1.0)
    f = np.zeros((3, 3))
    layer_dampers(vel, f, mass, layer, 0.0, 0.0, kick, 0.5 * kick)
    assert -2.0 + kick * f[0, 2] / m == pytest.approx(0.0, abs=1e-8)


DT = 1e-5
G0 = 9.81


def wall(
    z: list[float], vel: np.ndarray, force: np.ndarray, mass: np.ndarray, mu: float = 0.4,
    plate_z: float = 0.0, plate_mass_kg: float = np.inf, kick: float = DT,
) -> tuple[np.ndarray, tuple[float, ...]]:  # fmt: skip
    """Nodes at heights ``z`` with velocities, forces and masses: (forces after, kernel return)."""
    x = np.zeros((len(z), 3))
    x[:, 2] = z
    f = force.copy()
    out = rigid_wall(
        x, vel, f, mass, np.arange(len(z), dtype=np.int64), mu, G0, DT, kick, 0.5 * kick,
        plate_z, plate_mass_kg,
    )  # fmt: skip
    return f, out


def landed(z: list[float], vel: np.ndarray, f: np.ndarray, mass: np.ndarray) -> np.ndarray:
    """Positions after the integrator's kick and drift with the forces ``f``."""
    v = vel + DT * (f / mass[:, None] - [0.0, 0.0, G0])
    return np.asarray(z) + DT * v[:, 2], v


def test_rigid_wall_lands_the_passing_nodes_on_the_plane() -> None:
    """A node that would pass the plane is put exactly on it; its force is m (plate - z') / dt^2;
    a node that stays above, or is pulled away, gets nothing (the wall only pushes)."""
    mass = np.array([2e-3, 2e-3, 1e-3])
    vel = np.array([[0.0, 0.0, -3.0], [0.0, 0.0, -3.0], [0.0, 0.0, -3.0]])
    force = np.array([[0.0, 0.0, 5.0], [0.0, 0.0, 0.0], [0.0, 0.0, 900.0]])
    z = [1e-5, 1e-4, 1e-5]  # passes; stays above; pulled up by its elements
    f, (fn, fx, fy, plate, p_normal, p_tan, p_slip) = wall(z, vel, force, mass, plate_z=-2e-6)
    z_new, v_new = landed(z, vel, f, mass)
    assert z_new[0] == pytest.approx(-2e-6, abs=1e-18)
    z_free = 1e-5 + DT * (-3.0 + DT * (5.0 / 2e-3 - G0))
    assert fn == pytest.approx(2e-3 * (-2e-6 - z_free) / DT**2, rel=1e-12)
    np.testing.assert_array_equal(f[1:], force[1:])
    assert z_new[1] > -2e-6 and z_new[2] > -2e-6
    assert plate == -2e-6 and fx == fy == p_tan == p_slip == 0.0
    # the power at the node's velocity at t (v + dt/2 f/m) is negative: the landing loses energy
    assert p_normal == pytest.approx(fn * (-3.0 + 0.5 * DT * (f[0, 2] / 2e-3 - G0)), rel=1e-12)
    assert p_normal < 0.0


def test_rigid_wall_sticks_below_and_slides_at_the_coulomb_limit() -> None:
    mass = np.array([1e-3])
    down = np.array([[0.0, 0.0, -1.0]])
    # slow tangential motion: the node is stopped (stick), nothing slides
    slow = down + [[1e-3, 0.0, 0.0]]
    f, (fn, fx, _, _, _, p_tan, p_slip) = wall([0.0], slow, np.zeros((1, 3)), mass)
    _, v_new = landed([0.0], slow, f, mass)
    assert v_new[0, :2] == pytest.approx([0.0, 0.0], abs=1e-15)
    assert abs(fx) < 0.4 * fn and p_slip == 0.0 and p_tan < 0.0
    # fast: it slides against its motion with the force mu f_n and dissipates mu f_n |v_end|
    fast = down + [[3.0, 4.0, 0.0]]
    f, (fn, fx, fy, _, _, _, p_slip) = wall([0.0], fast, np.zeros((1, 3)), mass)
    _, v_new = landed([0.0], fast, f, mass)
    assert math.hypot(fx, fy) == pytest.approx(0.4 * fn, rel=1e-12)
    assert fy / fx == pytest.approx(4.0 / 3.0, rel=1e-12) and fx < 0.0
    assert v_new[0, 1] / v_new[0, 0] == pytest.approx(4.0 / 3.0, rel=1e-12)
    assert p_slip == pytest.approx(0.4 * fn * math.hypot(*v_new[0, :2]), rel=1e-9)


def test_rigid_wall_on_a_plate_of_finite_mass_exchanges_momentum() -> None:
    """On a movable plate the nodes land on the plate where it recoils to: the plate's recoil
    dt^2 F / M and the nodes' landing positions agree, and the active set is the nodes below
    the recoiled plane (a node that would only have touched the free plate stays free)."""
    mass = np.array([0.5, 0.5, 1e-3])
    vel = np.array([[0.0, 0.0, -2.0], [0.0, 0.0, -2.0], [0.0, 0.0, -1e-3]])
    z = [0.0, 0.0, -1e-6]  # the third passes the free plane by 1 um, not the recoiled one (7 um)
    f, (fn, _, _, plate, _, _, _) = wall(z, vel, np.zeros((3, 3)), mass, plate_mass_kg=2.0)
    z_new, _ = landed(z, vel, f, mass)
    assert plate == pytest.approx(-DT * DT * fn / 2.0, rel=1e-12)
    np.testing.assert_allclose(z_new[:2], plate, rtol=1e-9)
    assert f[2, 2] == 0.0 and z_new[2] > plate
    # momentum: the plate's velocity change equals the nodes' (down) impulse over its mass
    assert fn == pytest.approx(2.0 * 0.5 * (2.0 + DT * G0) / DT / (1.0 + 1.0 / 2.0), rel=1e-9)


def test_the_default_contact_needs_no_tuning_and_the_penalty_converges_to_it() -> None:
    """The kinematic wall is the limit of the penalty: at 8 and 16 times the layer stiffness
    the penalty's peak lies within 1.5 % of the wall's (the penalty samples the faces at their
    Gauss points, the wall at the nodes), and the stable step accounts for the penalty: 10 and
    100 times run without an inverted element, undamped (the step shrinks as 1 / sqrt(k))."""
    conditions = DropConditions(drop_height_m=0.5)
    base = preset("adult", skin_relaxation_modulus_pa=0.0, friction_coefficient=0.0)
    wall_run = simulate_drop(base, conditions)
    for factor in (8.0, 16.0):
        penalty = simulate_drop(base.with_(contact_stiffness_factor=factor), conditions)
        assert penalty.peak_g == pytest.approx(wall_run.peak_g, rel=0.015)
    steps = []
    for factor in (10.0, 100.0):
        run = simulate_drop(base.with_(contact_stiffness_factor=factor), conditions)
        assert run.energy_error < 0.01 and run.rebound_m_per_s > 0.9 * conditions.speed_m_per_s
        steps.append(run.dt_s)
    assert steps[1] < steps[0] < wall_run.dt_s
    assert steps[0] / steps[1] == pytest.approx(math.sqrt(10.0), rel=0.15)


def test_surface_points_of_a_flat_grid_and_of_the_skin() -> None:
    # a flat 1 x 0.5 quad: four Gauss points of a quarter area each, weights summing to one,
    # reproducing the Gauss points' positions, no offset from a plane (infinite radius)
    points = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 0.5, 0.0], [0.0, 0.5, 0.0]])
    nodes, weights, offset, area = surface_points(points, np.array([[0, 1, 2, 3]]),
                                                  np.arange(4), 1e12)  # fmt: skip
    assert nodes.shape == (4, 4) and np.all(nodes == [0, 1, 2, 3])
    np.testing.assert_allclose(area, 0.125)
    np.testing.assert_allclose(weights.sum(axis=1), 1.0)
    g = 0.5 * (1.0 - 1.0 / math.sqrt(3.0))
    np.testing.assert_allclose(weights @ points, [[g, 0.5 * g, 0], [1 - g, 0.5 * g, 0],
                                                  [1 - g, 0.5 * (1 - g), 0], [g, 0.5 * (1 - g), 0]],
                               atol=1e-12)  # fmt: skip
    # the skin's outer surface: the facets approximate the hemisphere area 2 pi R^2 to O(h^2),
    # and each point's offset puts it back on the sphere (a sagitta of ~0.1-0.3 mm)
    r = 0.0825
    mesh = build_skin_mesh(0.0685, r, 1)
    outer = mesh.outer_nodes
    nodes, weights, offset, area = surface_points(mesh.nodes_m[outer], mesh.quads, outer, r)
    assert nodes.shape[0] == 4 * mesh.quads.shape[0] == 1200
    assert area.sum() == pytest.approx(2.0 * math.pi * r * r, rel=0.015)
    assert area.sum() < 2.0 * math.pi * r * r  # chords lie inside the sphere
    on_face = np.einsum("pa,pai->pi", weights, mesh.nodes_m[nodes])
    np.testing.assert_allclose(np.linalg.norm(on_face, axis=1) + offset, r, rtol=1e-12)
    assert 0.0 < offset.min() and offset.max() < 0.5e-3


def test_the_peak_is_insensitive_to_where_the_nodes_are() -> None:
    """Tilting the headform moves the first contact from a node to between nodes. On the default
    mesh (8.6 mm faces) the 500 mm peak varies over 0, 2, 4, 6, 8 deg by 2.8 % with the rigid
    wall (measured 306, 314, 314, 308, 315 g before the recalibration; 2.3 % with an 8x
    penalty at the faces' Gauss points). On the seed's 12 mm faces it varies by 9.7 % (wall)
    and 8.7 % (8x penalty): a stiff contact needs the finer mesh, whichever way it samples."""
    peaks = [
        simulate_drop(preset("adult"), DropConditions(drop_height_m=0.5, impact_angle_deg=a)).peak_g
        for a in (0.0, 2.0, 4.0, 6.0, 8.0)
    ]
    assert (max(peaks) - min(peaks)) / max(peaks) < 0.04


def test_moving_plate_is_galilean_invariant() -> None:
    """A plate rising at u against a headform falling at v gives the same pulse as a fixed plate
    hit at v + u (the gap, the tangential law and the element rates depend only on relative
    motion), and the plate's work closes the energy balance."""
    params = preset("adult", skin_relaxation_modulus_pa=0.0)
    v, u = 1.8, 0.9
    moving = Simulation(params, DropConditions(impact_speed_m_per_s=v))
    fixed = Simulation(params, DropConditions(impact_speed_m_per_s=v + u))
    n = int(0.006 / moving.dt_s)
    moving.step(n, plate_z_m=0.0, plate_vz_m_per_s=u, t_ref_s=0.0)
    fixed.step(n)
    a_moving = moving.history[:, itg.H_AZ]
    a_fixed = fixed.history[:, itg.H_AZ]
    assert a_fixed.max() > 100.0
    # rounding of the absolute positions differs, nothing else: 1e-6 of the peak
    np.testing.assert_allclose(a_moving, a_fixed, rtol=0.0, atol=1e-6 * a_fixed.max())
    fn_fixed = fixed.history[:, itg.H_FN]
    np.testing.assert_allclose(moving.history[:, itg.H_FN], fn_fixed, atol=1e-6 * fn_fixed.max())
    work = moving.energy()["external_work_j"]
    assert work > 0.1  # the plate pushes the headform: positive work on it
    assert moving.energy_error < 0.01
    # Same relative motion, same discretisation error: the balance residual (J) of the moving
    # plate run must equal the fixed one's; only the plate-work quadrature can differ. A
    # rectangle rule (force at t_k times the plate's next displacement) lags by u dt F_n / 2
    # during contact, first order: 3.5x the fixed-plate residual here.
    residual_moving = np.abs(moving.history[:, itg.H_RESID]).max()
    residual_fixed = np.abs(fixed.history[:, itg.H_RESID]).max()
    assert residual_moving <= 1.2 * residual_fixed + 1e-6


@pytest.mark.parametrize("damping_n_s_per_m", [0.0, 2.0e3])
def test_a_plate_on_a_compliant_support_closes_the_energy_balance(
    damping_n_s_per_m: float,
) -> None:
    """The wall's landing loss is the nodes' lost energy less the work the plate does on them,
    and a supported plate recoils: that work (at the plate's velocity at t) is in the support's
    energy, not a loss. Counted as a loss (until 2026-12-17) it left a residual of 45 % of the
    impact energy at 950 mm on a 1e7 N/m spring; now 0.04 %."""
    params = preset("adult", support_stiffness_n_per_m=1e7,
                    support_damping_n_s_per_m=damping_n_s_per_m)  # fmt: skip
    sim = Simulation(params, DropConditions(drop_height_m=0.95, duration_s=0.015))
    sim.step(int(0.015 / sim.dt_s))
    assert np.abs(sim.history[:, itg.H_SUPPORT_Z]).max() > 1e-4  # the plate gives way
    assert sim.energy_error < 2e-3
