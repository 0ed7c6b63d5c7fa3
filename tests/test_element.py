"""Tests of the uniform-strain hex8 element (headform.element) with its hourglass control.

The single-element tests use a unit cube (X in [0, 1]^3): there ``V0 = 1`` and each face's four
``Bbar_a`` sum to the face normal times its area, so the four internal nodal forces of a face sum
to minus the first Piola-Kirchhoff traction ``P N A``; the applied load balancing them is the
nominal stress times the reference area.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq
from scipy.spatial.transform import Rotation

from headform import lanes, law_branch, law_softening
from headform.element import (
    HOURGLASS_BASE,
    NATURAL_COORDS,
    SkinConstants,
    element_array,
    element_forces,
    hourglass_stiffness,
    hourglass_vectors,
    reference_quantities,
)
from headform.law_branch import BranchConstants
from headform.law_series import SeriesConstants, series_array
from headform.law_softening import SofteningConstants
from headform.material import (
    FLOW_REFERENCE_STRESS_PA,
    ElasticConstants,
    uniaxial_nominal_stress_incompressible,
)
from headform.mesh import build_skin_mesh
from headform.vector_math import erf_and_gauss, vector_exp, vector_log

C10 = 6.0e4
C01 = 5.0e5
MU = 2.0 * (C10 + C01)
BULK = 3.0e7

UNIT_CUBE = 0.5 * (NATURAL_COORDS + 1.0)
# nodes on the faces X1 = 1, X2 = 1 and X3 = 1 of the standard hex8 ordering
FACE_X1 = [1, 2, 5, 6]
FACE_X2 = [2, 3, 6, 7]
FACE_X3 = [4, 5, 6, 7]


class Elements:
    """Reference quantities of a hex set, its per-element state, and calls of the force kernel."""

    def __init__(self, nodes_m: np.ndarray, hexes: np.ndarray, hourglass_q: float = 0.0) -> None:
        self.nodes_m = nodes_m
        self.hexes = np.ascontiguousarray(hexes, dtype=np.int64)
        self.bbar, self.vol0, self.hx = reference_quantities(nodes_m, self.hexes)
        self.gamma = hourglass_vectors(self.bbar, self.hx)
        self.k_hg = hourglass_stiffness(self.bbar, self.vol0, MU, hourglass_q)
        self.elem = element_array(self.bbar, self.hx, self.vol0, self.k_hg)

    def forces(
        self,
        x: np.ndarray,
        c10: float = C10,
        c01: float = C01,
        bulk: float = BULK,
        g_relax: float = 0.0,
        decay: float = 1.0,
        half_decay: float = 1.0,
        flow_exponent: float = 1.0,
        dt_over_tau: float = 0.0,
        series: tuple[np.ndarray, float, float, float, float] | None = None,
        mullins: tuple[float, float] = (0.0, 1.0),
    ) -> tuple[np.ndarray, float, float, float, float]:
        """(nodal internal forces, strain energy, hourglass energy, viscous work term, min J).
        The branch's ``decay`` and ``half_decay`` are given as such (a linear branch's
        exp(-dt/tau), exp(-dt/2tau)); ``series``: (its state array, G2, dt / tau2, G3, dt / tau3)
        of a Prony series; ``mullins``: the stress softening's (damage d, energy scale m)."""
        f = np.zeros_like(x)
        state, g2, r2, g3, r3 = series if series is not None else (np.zeros(0), 0, 0, 0, 0)
        skin = SkinConstants(
            ElasticConstants(c10, c01, bulk),
            BranchConstants(g_relax, dt_over_tau, flow_exponent, decay, half_decay),
            SeriesConstants(float(g2), float(r2), float(g3), float(r3)),
            SofteningConstants(float(mullins[0]), float(mullins[1])),
        )
        w, e_hg, w_visc, j_min = element_forces(x, self.hexes, self.elem, skin, state, f)
        return f, w, e_hg, w_visc, j_min


def unit_cube() -> Elements:
    return Elements(UNIT_CUBE, np.arange(8)[None, :])


def test_the_shared_rows_and_the_laws_rows_tile_the_block() -> None:
    """Every row of a block belongs to exactly one owner: the shared rows of headform.lanes,
    the relaxation branch's state and pass rows, the stress softening's rows."""
    owners = {**lanes.SHARED_ROWS}
    owners["branch state"] = law_branch.STATE_ROWS
    owners["branch pass"] = law_branch.PASS_ROWS
    owners["softening"] = law_softening.STATE_ROWS
    rows = sorted(r for block in owners.values() for r in block)
    assert rows == list(range(lanes.N_ROWS))
    named = (
        law_branch.ROW_OVERSTRESS, law_branch.ROW_CBAR + 5, law_branch.ROW_PV + 8,
        law_branch.ROW_FPREV + 8,
    )  # fmt: skip
    assert all(r in law_branch.STATE_ROWS for r in named)
    assert law_branch.ROW_HALF_DECAY in law_branch.PASS_ROWS
    assert law_softening.ROW_SOFTENING in law_softening.STATE_ROWS


def test_unit_cube_reference_quantities() -> None:
    cube = unit_cube()
    assert cube.vol0[0] == pytest.approx(1.0, rel=1e-14)
    np.testing.assert_allclose(cube.bbar[0], 0.25 * NATURAL_COORDS, atol=1e-15)
    # for a parallelepiped the hourglass vectors are the base vectors themselves
    np.testing.assert_allclose(cube.gamma[0], HOURGLASS_BASE, atol=1e-14)
    for nodes, axis in ((FACE_X1, 0), (FACE_X2, 1), (FACE_X3, 2)):
        normal = cube.bbar[0, nodes].sum(axis=0)
        np.testing.assert_allclose(normal, np.eye(3)[axis], atol=1e-15)


def test_hourglass_forces_of_a_distorted_hex_are_the_gamma_form() -> None:
    """The kernel forms the hourglass forces from h_k and hx_k (12 values per element), never
    from gamma: on a hex with no parallel faces, moved by a rotation, a stretch and an
    hourglass-rich displacement, its forces and energy equal the Flanagan-Belytschko form
    f = -k sum_k gamma_k (gamma_k . x), E = k/2 sum_k |gamma_k . x|^2 (no material stiffness)."""
    rng = np.random.default_rng(7)
    nodes = UNIT_CUBE + 0.15 * rng.uniform(-1.0, 1.0, UNIT_CUBE.shape)
    el = Elements(nodes, np.arange(8)[None, :], hourglass_q=0.1)
    gamma = el.gamma[0]
    # gamma is orthogonal to every linear field, which a plain base vector h_k is not here
    np.testing.assert_allclose(gamma @ np.c_[np.ones(8), nodes], 0.0, atol=1e-14)
    assert np.abs(HOURGLASS_BASE @ nodes).max() > 0.1
    rotation = Rotation.from_rotvec([0.3, -0.5, 0.8]).as_matrix()
    x = nodes @ (rotation @ np.diag([1.1, 0.9, 1.05])).T + 0.02 * rng.normal(size=nodes.shape)
    f, w, e_hg, _, _ = el.forces(x, c10=0.0, c01=0.0, bulk=0.0)
    assert w == 0.0
    q = gamma @ x  # (4, 3)
    k = el.k_hg[0]
    assert e_hg == pytest.approx(0.5 * k * float((q * q).sum()), rel=1e-12)
    np.testing.assert_allclose(f, -k * gamma.T @ q, rtol=1e-12, atol=1e-14 * np.abs(f).max())


@pytest.mark.parametrize("stretch", [0.6, 0.85, 1.3, 2.0])
def test_uniaxial_stretch_incompressible_limit(stretch: float) -> None:
    """Nodal forces of a unit cube with zero lateral traction vs 2 (l - l^-2)(C10 + C01 / l)."""
    cube = unit_cube()
    bulk = 1e4 * MU

    def lateral_force(l2: float) -> float:
        f = cube.forces(UNIT_CUBE @ np.diag([stretch, l2, l2]), bulk=bulk)[0]
        return float(f[FACE_X2, 1].sum())

    l2 = brentq(lateral_force, 0.3, 2.5, xtol=1e-15, rtol=1e-15)
    f, w, e_hg, _, j_min = cube.forces(UNIT_CUBE @ np.diag([stretch, l2, l2]), bulk=bulk)
    nominal = -f[FACE_X1, 0].sum()  # applied load on the X1 = 1 face over its area 1
    exact = uniaxial_nominal_stress_incompressible(stretch, C10, C01)
    # compressibility error ~0.9 mu / K (measured): 1e-4 at K = 1e4 mu; bound 3e-4
    assert nominal == pytest.approx(exact, rel=3e-4)
    assert j_min == pytest.approx(1.0, abs=2e-4)
    assert e_hg == 0.0  # zero hourglass stiffness
    # every node of a homogeneous deformation carries one quarter of its face load
    np.testing.assert_allclose(-f[FACE_X1, 0], 0.25 * nominal, rtol=1e-10)
    # the element is in equilibrium (internal forces sum to zero)
    np.testing.assert_allclose(f.sum(axis=0), 0.0, atol=1e-9 * abs(nominal))
    # energy of incompressible uniaxial deformation
    w_exact = C10 * (stretch**2 + 2.0 / stretch - 3.0) + C01 * (2.0 * stretch + stretch**-2 - 3.0)
    assert w == pytest.approx(w_exact, rel=1e-3)


@pytest.mark.parametrize("gamma", [0.1, 0.5, 1.0])
def test_simple_shear_nodal_forces(gamma: float) -> None:
    """Shear traction 2 (C10 + C01) g on the X2 = 1 face; normal tractions from N1 and N2.

    With F = I + g e1 (x) e2, P = tau F^-T has P12 = tau12 (the shear face load) and
    P11 = tau11, P33 = tau33, P22 = tau22 - g tau12 (the loads on the X1, X3 and X2 faces). J = 1,
    so tau = sigma, and tau11 - tau22 = 2 (C10 + C01) g^2, tau22 - tau33 = -2 C01 g^2.
    """
    cube = unit_cube()
    f_grad = np.eye(3)
    f_grad[0, 1] = gamma
    f, w, _, _, j_min = cube.forces(UNIT_CUBE @ f_grad.T)
    tol = 1e-9 * MU
    shear = -f[FACE_X2, 0].sum()
    s11 = -f[FACE_X1, 0].sum() + gamma * shear
    s22 = -f[FACE_X2, 1].sum()
    s33 = -f[FACE_X3, 2].sum()
    assert j_min == pytest.approx(1.0, abs=1e-14)
    assert shear == pytest.approx(2.0 * (C10 + C01) * gamma, abs=tol)
    assert s11 - s22 == pytest.approx(2.0 * (C10 + C01) * gamma**2, abs=tol)
    assert s22 - s33 == pytest.approx(-2.0 * C01 * gamma**2, abs=tol)
    assert w == pytest.approx((C10 + C01) * gamma**2, rel=1e-10)


def distorted_hex(seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return 0.01 * (UNIT_CUBE + 0.12 * rng.uniform(-1.0, 1.0, (8, 3)))


@pytest.mark.parametrize(
    ("label", "c10", "c01", "bulk", "hourglass_q"),
    [
        ("material", C10, C01, BULK, 0.0),
        ("hourglass", 0.0, 0.0, 0.0, 0.3),
        ("both", C10, C01, BULK, 0.3),
    ],
)
def test_force_is_the_exact_energy_gradient(
    label: str, c10: float, c01: float, bulk: float, hourglass_q: float
) -> None:
    """f = -d(V0 W + E_hg)/dx by central differences on a distorted, randomly deformed hex."""
    nodes = distorted_hex(1)
    el = Elements(nodes, np.arange(8)[None, :], hourglass_q)
    rng = np.random.default_rng(2)
    f_grad = np.eye(3) + 0.2 * rng.uniform(-1.0, 1.0, (3, 3))
    x = nodes @ f_grad.T + 5e-4 * rng.standard_normal((8, 3))  # includes hourglass modes
    f, w, e_hg, _, _ = el.forces(x, c10=c10, c01=c01, bulk=bulk)
    if label != "hourglass":
        assert w > 0.0
    if hourglass_q > 0.0:
        assert e_hg > 0.0
    h = 1e-7  # 1e-5 of the element size: truncation and rounding both ~1e-10 relative
    grad = np.zeros_like(x)
    for a in range(8):
        for i in range(3):
            xp = x.copy()
            xm = x.copy()
            xp[a, i] += h
            xm[a, i] -= h
            _, wp, ep, _, _ = el.forces(xp, c10=c10, c01=c01, bulk=bulk)
            _, wm, em, _, _ = el.forces(xm, c10=c10, c01=c01, bulk=bulk)
            grad[a, i] = ((wp + ep) - (wm + em)) / (2.0 * h)
    np.testing.assert_allclose(-grad, f, rtol=0.0, atol=1e-7 * np.abs(f).max())


def test_hourglass_mode_is_resisted_only_by_hourglass_control() -> None:
    """An hourglass displacement a h leaves the mean F at I: zero strain energy, only the
    hourglass energy k |q|^2 / 2 with q = sum_a gamma_a x_a = a |h|^2 (|h|^2 = 8)."""
    el = Elements(UNIT_CUBE, np.arange(8)[None, :], hourglass_q=0.1)
    amplitude = 1e-3
    for mode in range(4):
        x = UNIT_CUBE.copy()
        x[:, 2] += amplitude * HOURGLASS_BASE[mode]
        f, w, e_hg, _, _ = el.forces(x)
        assert abs(w) < 1e-18 * MU
        q = amplitude * float(HOURGLASS_BASE[mode] @ HOURGLASS_BASE[mode])
        assert e_hg == pytest.approx(0.5 * el.k_hg[0] * q * q, rel=1e-10)
        # the restoring force points against the mode
        np.testing.assert_allclose(f[:, 2], -el.k_hg[0] * q * HOURGLASS_BASE[mode], rtol=1e-10)
    without = Elements(UNIT_CUBE, np.arange(8)[None, :], hourglass_q=0.0)
    x = UNIT_CUBE.copy()
    x[:, 2] += amplitude * HOURGLASS_BASE[3]
    f, w, e_hg, _, _ = without.forces(x)
    assert np.abs(f).max() < 1e-12 * MU  # one-point integration alone: a zero-energy mode


def grid_block(
    n: int, spacing_m: float, distortion: float, seed: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(nodes, hexes, interior node indices) of n^3 hexes on a (n+1)^3 node grid, every node
    moved randomly by up to ``distortion`` times the spacing."""
    idx = np.arange((n + 1) ** 3).reshape(n + 1, n + 1, n + 1)
    i, j, k = np.meshgrid(np.arange(n + 1), np.arange(n + 1), np.arange(n + 1), indexing="ij")
    nodes = spacing_m * np.stack([i, j, k], axis=-1).reshape(-1, 3).astype(float)
    rng = np.random.default_rng(seed)
    nodes += distortion * spacing_m * rng.uniform(-1.0, 1.0, nodes.shape)
    hexes = []
    for a in range(n):
        for b in range(n):
            for c in range(n):
                hexes.append(
                    [idx[a + da, b + db, c + dc] for da, db, dc in
                     ((0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0),
                      (0, 0, 1), (1, 0, 1), (1, 1, 1), (0, 1, 1))]
                )  # fmt: skip
    interior = idx[1:n, 1:n, 1:n].ravel()
    return nodes, np.array(hexes), interior


def test_patch_test_distorted_block() -> None:
    """A linear field x = F X + c on a distorted block: uniform F, no hourglass forces, and zero
    net force on every interior node (the uniform-strain Bbar sums to a boundary integral)."""
    nodes, hexes, interior = grid_block(3, 0.01, 0.25, seed=4)
    block = Elements(nodes, hexes, hourglass_q=0.1)
    rng = np.random.default_rng(9)
    f_grad = np.eye(3) + 0.25 * rng.uniform(-1.0, 1.0, (3, 3))
    x = nodes @ f_grad.T + np.array([0.1, -0.2, 0.3])
    f_el = np.einsum("eai,eaj->eij", x[hexes], block.bbar)
    np.testing.assert_allclose(f_el, np.broadcast_to(f_grad, f_el.shape), atol=1e-12)
    f, w, e_hg, _, j_min = block.forces(x)
    assert j_min == pytest.approx(np.linalg.det(f_grad), rel=1e-12)
    single = unit_cube().forces(UNIT_CUBE @ f_grad.T)
    assert w == pytest.approx(single[1] * block.vol0.sum(), rel=1e-10)  # energy = W(F) V
    assert e_hg < 1e-20 * w
    scale = np.abs(f).max()
    assert scale > 0.0
    # rounding: the Bbar sums cancel to ~1e-14 of the boundary node forces
    assert np.abs(f[interior]).max() < 1e-10 * scale
    np.testing.assert_allclose(f.sum(axis=0), 0.0, atol=1e-10 * scale)
    # a non-linear field does load the interior nodes (the check above can fail)
    bent = x.copy()
    bent[:, 0] += 0.3 * nodes[:, 1] ** 2 / 0.03
    assert np.abs(block.forces(bent)[0][interior]).max() > 1e-3 * scale


def test_skin_mesh_rigid_motion_gives_no_force() -> None:
    """Random rotations + translations of the default skin mesh: zero force and energies."""
    mesh = build_skin_mesh(0.0685, 0.0825, 1)
    skin = Elements(mesh.nodes_m, mesh.hexes, hourglass_q=0.05)
    stretched = skin.forces(mesh.nodes_m * np.array([1.01, 1.0, 1.0]))
    reference_force = np.abs(stretched[0]).max()  # about 50 N for a 1 % stretch
    rng = np.random.default_rng(12)
    for rot in Rotation.random(6, random_state=13).as_matrix():
        x = mesh.nodes_m @ rot.T + rng.uniform(-2.0, 2.0, 3)
        f, w, e_hg, _, j_min = skin.forces(x)
        # rounding of positions ~2 m over 7 mm elements: strain ~1e-13, force ~1e-11 of 1 %
        assert np.abs(f).max() < 1e-8 * reference_force
        assert abs(w) < 1e-10 * stretched[1]
        assert e_hg < 1e-20
        assert j_min == pytest.approx(1.0, abs=1e-12)


def test_maxwell_branch_under_constant_shear_rate() -> None:
    """Viscoelastic branch alone (C10 = C01 = K = 0) in simple shear at rate g' from rest:
    small-strain Maxwell solution tau12 = G1 T g' (1 - exp(-t/T)); slow loading is a dashpot of
    viscosity eta = G1 T."""
    cube = unit_cube()
    g1 = 2.0e6
    relax = 1e-3
    rate = 1.0  # 1/s: the shear stays <= 5e-3, so finite-strain terms are negligible
    dt = relax / 200.0
    decay = math.exp(-dt / relax)
    half = math.exp(-0.5 * dt / relax)
    t = dt * np.arange(1, 1001)
    shear_stress = []
    for time_s in t:
        f_grad = np.eye(3)
        f_grad[0, 1] = rate * time_s
        x = UNIT_CUBE @ f_grad.T
        f = cube.forces(x, c10=0.0, c01=0.0, bulk=0.0, g_relax=g1, decay=decay, half_decay=half)
        shear_stress.append(-f[0][FACE_X2, 0].sum())
    exact = g1 * relax * rate * (1.0 - np.exp(-t / relax))
    # midpoint rule of the recursion: error ~(dt/T)^2/24 = 1e-6; with the finite strain
    # (g <= 5e-3) the measured error is 4e-5; bound 5e-4
    np.testing.assert_allclose(shear_stress, exact, rtol=5e-4)
    assert shear_stress[-1] == pytest.approx(g1 * relax * rate, rel=1e-2)  # dashpot limit


def test_maxwell_branch_dissipation_per_cycle() -> None:
    """Harmonic shear g0 sin(w t) of the Maxwell branch: the work of the nodal forces over one
    steady cycle is pi G'' g0^2 V with the loss modulus G'' = G1 w T / (1 + (w T)^2).

    The work is summed from the nodal forces and displacements (trapezoidal rule, 2000 steps a
    cycle: quadrature error ~1e-6), after 8 cycles (= 8 x 2 pi relaxation times at w T = 1) so
    that the start-up transient has decayed to exp(-50).
    """
    cube = unit_cube()
    g1, relax, amplitude = 2.0e6, 1e-3, 1e-3
    omega = 1.0 / relax
    period = 2.0 * math.pi / omega
    n_cycle = 2000
    dt = period / n_cycle
    decay = math.exp(-dt / relax)
    half = math.exp(-0.5 * dt / relax)
    work = 0.0
    x_prev = f_prev = None
    for step in range(9 * n_cycle + 1):
        time_s = step * dt
        f_grad = np.eye(3)
        f_grad[0, 1] = amplitude * math.sin(omega * time_s)
        x = UNIT_CUBE @ f_grad.T
        f = cube.forces(x, c10=0.0, c01=0.0, bulk=0.0, g_relax=g1, decay=decay, half_decay=half)
        applied = -f[0]
        if step > 8 * n_cycle:
            work += 0.5 * float(np.sum((applied + f_prev) * (x - x_prev)))
        x_prev, f_prev = x, applied
    loss_modulus = g1 * omega * relax / (1.0 + (omega * relax) ** 2)
    # measured error 3e-6 (quadrature and the (dt/T)^2 recursion error); bound 1e-4
    assert work == pytest.approx(math.pi * loss_modulus * amplitude**2, rel=1e-4)


def test_maxwell_branch_relaxes_at_held_strain() -> None:
    """After a step shear the overstress decays by exp(-dt/T) per step."""
    cube = unit_cube()
    g1, relax, dt = 1.0e6, 1e-3, 1e-5
    decay = math.exp(-dt / relax)
    f_grad = np.eye(3)
    f_grad[0, 1] = 0.01
    x = UNIT_CUBE @ f_grad.T
    loads = []
    for _ in range(50):
        f, _, _, _, _ = cube.forces(
            x, c10=0.0, c01=0.0, bulk=0.0, g_relax=g1, decay=decay,
            half_decay=math.exp(-0.5 * dt / relax),
        )  # fmt: skip
        loads.append(-f[FACE_X2, 0].sum())
    loads = np.array(loads)
    assert loads[0] == pytest.approx(g1 * 0.01 * math.exp(-0.5 * dt / relax), rel=1e-3)
    np.testing.assert_allclose(loads[1:] / loads[:-1], decay, rtol=1e-12)


SERIES_G_PA = (1.0e6, 4.0e5, 2.0e5)
SERIES_TAU_S = (1.0e-4, 1.0e-3, 1.0e-2)


def _series_forces(cube: Elements, state: np.ndarray, x: np.ndarray, dt: float) -> np.ndarray:
    """Forces of the three-branch Prony series of SERIES_G_PA / SERIES_TAU_S alone."""
    (g1, g2, g3), (t1, t2, t3) = SERIES_G_PA, SERIES_TAU_S
    f, _, _, _, _ = cube.forces(
        x, c10=0.0, c01=0.0, bulk=0.0, g_relax=g1, decay=math.exp(-dt / t1),
        half_decay=math.exp(-0.5 * dt / t1), series=(state, g2, dt / t2, g3, dt / t3),
    )  # fmt: skip
    return f


def test_prony_series_relaxes_branch_by_branch_at_held_strain() -> None:
    """A step shear g held: the load is g sum_k G_k exp(-dt/2tau_k) exp(-n dt/tau_k) at step n
    (the three branches relax each with its own time; 0.1, 1 and 10 ms)."""
    cube, dt, shear = unit_cube(), 1.0e-5, 0.01
    state = series_array(1, True)
    f_grad = np.eye(3)
    f_grad[0, 1] = shear
    x = UNIT_CUBE @ f_grad.T
    loads = np.array([-_series_forces(cube, state, x, dt)[FACE_X2, 0].sum() for _ in range(300)])
    n = np.arange(300)
    exact = shear * sum(g * math.exp(-0.5 * dt / tau) * np.exp(-n * dt / tau)
                        for g, tau in zip(SERIES_G_PA, SERIES_TAU_S, strict=True))  # fmt: skip
    # finite strain (g = 0.01) changes the shear load by O(g^2); bound 1e-3
    np.testing.assert_allclose(loads, exact, rtol=1e-3)
    assert loads[-1] / loads[0] == pytest.approx(exact[-1] / exact[0], rel=1e-9)


def test_prony_series_dissipation_per_cycle_is_the_sum_of_the_branches() -> None:
    """Harmonic shear g0 sin(w t), w = 1 / 1 ms: the work of one steady cycle is
    pi g0^2 V sum_k G_k w tau_k / (1 + (w tau_k)^2) (the three branches' loss moduli), after 12
    cycles (the slowest branch's start-up transient then exp(-7.5))."""
    cube = unit_cube()
    state = series_array(1, True)
    amplitude, omega = 1.0e-3, 1.0e3
    n_cycle = 2000
    dt = 2.0 * math.pi / omega / n_cycle
    work = 0.0
    x_prev = f_prev = None
    for step in range(13 * n_cycle + 1):
        f_grad = np.eye(3)
        f_grad[0, 1] = amplitude * math.sin(omega * step * dt)
        x = UNIT_CUBE @ f_grad.T
        applied = -_series_forces(cube, state, x, dt)
        if step > 12 * n_cycle:
            work += 0.5 * float(np.sum((applied + f_prev) * (x - x_prev)))
        x_prev, f_prev = x, applied
    loss = sum(g * omega * tau / (1.0 + (omega * tau) ** 2)
               for g, tau in zip(SERIES_G_PA, SERIES_TAU_S, strict=True))  # fmt: skip
    # the 10 ms branch's transient: its relative share of the work about exp(-7.5) ~ 6e-4
    assert work == pytest.approx(math.pi * loss * amplitude**2, rel=2e-3)


def test_power_law_branch_relaxation_rate_follows_the_overstress() -> None:
    """Held step shear with flow exponent m: each step multiplies the overstress by
    exp(-dt/tau0 (|h|/S_ref)^(m-1)), |h| the overstress of the step before (Frobenius norm)."""
    cube = unit_cube()
    g1, tau0, dt, m, gamma = 5.0e8, 1e-3, 1e-5, 4.0, 0.004
    f_grad = np.eye(3)
    f_grad[0, 1] = gamma
    x = UNIT_CUBE @ f_grad.T
    half = math.exp(-0.5 * dt / tau0)  # the first step's increment uses the inputs (|h| = 0)
    loads = []
    for _ in range(4):
        f = cube.forces(
            x, c10=0.0, c01=0.0, bulk=0.0, g_relax=g1, decay=1.0, half_decay=half,
            flow_exponent=m, dt_over_tau=dt / tau0,
        )[0]  # fmt: skip
        loads.append(-f[FACE_X2, 0].sum())
    # overstress after step 1: h = G1 (Cbar - I) (no decay at |h| = 0: e_half = 1) with
    # Cbar_01 = g, Cbar_11 - 1 = g^2
    h_norm = g1 * math.sqrt(2.0 * gamma**2 + gamma**4)
    assert h_norm / FLOW_REFERENCE_STRESS_PA == pytest.approx(2.83, rel=1e-2)
    assert loads[0] == pytest.approx(g1 * gamma, rel=1e-3)
    expected = math.exp(-dt / tau0 * (h_norm / FLOW_REFERENCE_STRESS_PA) ** (m - 1.0))
    assert loads[1] / loads[0] == pytest.approx(expected, rel=1e-9)
    # the rate falls with the overstress: the next ratio is closer to 1
    assert loads[1] / loads[0] < loads[2] / loads[1] < loads[3] / loads[2] < 1.0


@pytest.mark.parametrize("m", [1.0, 4.0])
def test_power_law_branch_steady_overstress_grows_as_rate_to_the_one_over_m(m: float) -> None:
    """Steady shear flow of the branch alone: G1 g' = h / tau(|h|), so the steady shear stress
    h01 = (G1 g' tau0 S^(m-1) / 2^((m-1)/2))^(1/m) (|h| = sqrt(2) h01 at small strain) grows as
    rate^(1/m): ten times the rate gives 10^(1/m) times the stress (10 for the linear branch)."""
    g1, tau0 = 1.0e8, 1.0e-5
    stresses = []
    for rate in (10.0, 100.0):
        cube = unit_cube()
        steady = (g1 * rate * tau0 * FLOW_REFERENCE_STRESS_PA ** (m - 1.0)
                  / 2.0 ** (0.5 * (m - 1.0))) ** (1.0 / m)  # fmt: skip
        strain_scale = steady / g1  # shear at which the overstress saturates (<= 5e-3)
        dt = strain_scale / rate / 400.0
        decay = math.exp(-dt / tau0)
        n = 4000  # 10 saturation strains
        for k in range(1, n + 1):
            f_grad = np.eye(3)
            f_grad[0, 1] = rate * k * dt
            f = cube.forces(
                UNIT_CUBE @ f_grad.T, c10=0.0, c01=0.0, bulk=0.0, g_relax=g1, decay=decay,
                half_decay=math.sqrt(decay), flow_exponent=m, dt_over_tau=dt / tau0,
            )[0]  # fmt: skip
        stress = -f[FACE_X2, 0].sum()
        # finite shear (<= 0.05) and the explicit rate: measured within 0.25 %; bound 1 %
        assert stress == pytest.approx(steady, rel=1e-2)
        stresses.append(stress)
    # measured within 0.2 %
    assert stresses[1] / stresses[0] == pytest.approx(10.0 ** (1.0 / m), rel=5e-3)


def test_vector_log_and_exp_match_the_library() -> None:
    """The power-law decay's own ln and exp (no library calls, so that its lane loop vectorises)
    agree with math.log and math.exp to 3 ulp: over the whole range of a normal overstress
    ratio, and near 1, where the log is small and its ulp tiny."""
    rng = np.random.default_rng(3)
    for y in np.concatenate(
        [np.exp(rng.uniform(-700.0, 700.0, 2000)), rng.uniform(0.5, 2.0, 2000)]
    ):
        exact = math.log(y)
        assert abs(vector_log(y) - exact) <= 3.0 * math.ulp(exact)
    for x in np.concatenate([rng.uniform(-700.0, 700.0, 2000), rng.uniform(-1.0, 1.0, 2000)]):
        exact = math.exp(x)
        assert abs(vector_exp(x) - exact) <= 3.0 * math.ulp(exact)
    assert vector_log(1.0) == 0.0 and vector_exp(0.0) == 1.0


MULLINS_D = 0.4
MULLINS_M_PA = 1.0e5
STRETCH_PATH = np.concatenate(
    [
        np.linspace(1.0, 1.6, 301),  # virgin loading
        np.linspace(1.6, 1.2, 201)[1:],  # unloading
        np.linspace(1.2, 1.6, 201)[1:],  # reloading up to the largest stretch so far
        np.linspace(1.6, 1.8, 101)[1:],  # past it, on the virgin curve again
        np.linspace(1.8, 1.0, 401)[1:],  # unloaded
    ]
)


def _isochoric_energy(stretch: float) -> float:
    """C10 (I1 - 3) + C01 (I2 - 3) of the isochoric uniaxial stretch."""
    return C10 * (stretch**2 + 2.0 / stretch - 3.0) + C01 * (2.0 * stretch + stretch**-2 - 3.0)


def _isochoric_uniaxial_cycle(
    mullins: tuple[float, float], g_relax: float = 0.0
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A unit cube along STRETCH_PATH in F = diag(l, l^-1/2, l^-1/2) (J = 1): the Kirchhoff
    stress difference tau11 - tau22 from the nodal forces, the strain energy, and the work
    of the nominal stresses, trapezoidal along the path (decay 1: an elastic branch)."""
    cube = unit_cube()
    diff, energy, work = [], [], [0.0]
    previous = None
    for lam in STRETCH_PATH:
        lat = lam**-0.5
        f, w, _, _, _ = cube.forces(
            UNIT_CUBE @ np.diag([lam, lat, lat]), g_relax=g_relax, mullins=mullins
        )
        p11, p22 = -f[FACE_X1, 0].sum(), -f[FACE_X2, 1].sum()
        diff.append(lam * p11 - p22 * lat)
        energy.append(w)
        if previous is not None:
            q11, q22, lam0 = previous
            work.append(work[-1] + 0.5 * (p11 + q11) * (lam - lam0)
                        + (p22 + q22) * (lat - lam0**-0.5))  # fmt: skip
        previous = (p11, p22, lam)
    return np.array(diff), np.array(energy), np.array(work)


def test_erf_matches_the_library() -> None:
    """The softening's erf (no library call, so that its lane loop vectorises) is within the
    1.5e-7 of Abramowitz and Stegun 7.1.26, exactly 0 at 0; its exp(-x^2) to 3 ulp."""
    for x in np.concatenate([np.linspace(0.0, 6.0, 3001), [1e-9, 30.0]]):
        erf_x, gauss = erf_and_gauss(x)
        assert abs(erf_x - math.erf(x)) <= 1.5e-7
        assert abs(gauss - math.exp(-x * x)) <= 3.0 * math.ulp(math.exp(-x * x)) + 1e-300
    assert erf_and_gauss(0.0) == (0.0, 1.0)


def test_mullins_softening_follows_ogden_roxburgh_along_a_load_cycle() -> None:
    """Isochoric uniaxial stretch of one element, loaded to 1.6, unloaded to 1.2, reloaded
    past 1.6 to 1.8, unloaded: the stress difference is eta l N(l), with N the incompressible
    Mooney-Rivlin nominal stress and eta = 1 - d erf((W_max - W0) / m) of the largest isochoric
    energy so far (Ogden and Roxburgh 1999): the virgin curve bit for bit wherever the stretch
    is the largest so far, softer below it, the same curve on unloading and reloading."""
    d, m = MULLINS_D, MULLINS_M_PA
    soft, _, _ = _isochoric_uniaxial_cycle((d, m))
    virgin, _, _ = _isochoric_uniaxial_cycle((0.0, 1.0))
    w0 = np.array([_isochoric_energy(lam) for lam in STRETCH_PATH])
    w_max = np.maximum.accumulate(w0)
    eta = np.array([1.0 - d * math.erf(z) for z in (w_max - w0) / m])
    exact = eta * np.array([lam * uniaxial_nominal_stress_incompressible(lam, C10, C01)
                            for lam in STRETCH_PATH])  # fmt: skip
    scale = np.abs(exact).max()
    # erf to 1.5e-7 times d; J = 1 to rounding
    np.testing.assert_allclose(soft, exact, rtol=0.0, atol=1e-7 * scale)
    primary = w0 >= w_max
    # the virgin loading (301 points), 1.6 again at the end of the reloading, past 1.6 (100)
    assert primary.sum() == 301 + 1 + 100
    np.testing.assert_array_equal(soft[primary], virgin[primary])
    assert np.all(soft[~primary] < virgin[~primary])
    # at 1.4 on unloading and on reloading: one curve (pseudo-elastic below W_max); on the
    # last unloading, from 1.8, a softer one
    loading, unload, reload, last = np.flatnonzero(np.isclose(STRETCH_PATH, 1.4))
    assert soft[loading] == virgin[loading]
    assert soft[unload] == pytest.approx(soft[reload], rel=1e-12)
    assert soft[unload] / virgin[unload] == pytest.approx(eta[unload], rel=1e-6)
    assert soft[last] < soft[unload]


def test_mullins_pseudo_energy_is_the_work_and_keeps_the_dissipation() -> None:
    """The element's energy is Ogden-Roxburgh's pseudo-energy, an exact potential of the
    softened stress along the path: it equals the nominal stresses' work (trapezoidal,
    second order in the step) at every point of the cycle, and after the full unloading it
    holds the energy the softening dissipated, d m (z erf z - (1 - exp(-z^2)) / sqrt(pi)) at
    z = W_max / m, the area between the loading and unloading curves."""
    d, m = MULLINS_D, MULLINS_M_PA
    _, energy, work = _isochoric_uniaxial_cycle((d, m))
    w_top = _isochoric_energy(1.8)
    np.testing.assert_allclose(energy, work, rtol=0.0, atol=2e-5 * w_top)
    z = w_top / m
    dissipated = d * m * (z * math.erf(z) - (1.0 - math.exp(-z * z)) / math.sqrt(math.pi))
    assert energy[-1] == pytest.approx(dissipated, rel=1e-5)
    assert 0.2 * w_top < dissipated < d * w_top  # a large loop, below d W_max
    _, virgin, _ = _isochoric_uniaxial_cycle((0.0, 1.0))
    assert abs(virgin[-1]) < 1e-9 * w_top  # without softening the cycle stores nothing


def test_mullins_softening_scales_the_branch_stress_too() -> None:
    """The viscoelastic branch's stress is softened with the elastic network's: with an
    elastic branch (no relaxation), the branch's share of the stress difference at every point
    of the cycle is eta times its share without softening."""
    d, m, g = MULLINS_D, MULLINS_M_PA, 2.0e6
    with_branch, _, _ = _isochoric_uniaxial_cycle((d, m), g_relax=g)
    without, _, _ = _isochoric_uniaxial_cycle((d, m))
    virgin_branch, _, _ = _isochoric_uniaxial_cycle((0.0, 1.0), g_relax=g)
    virgin, _, _ = _isochoric_uniaxial_cycle((0.0, 1.0))
    eta = without / np.where(virgin == 0.0, 1.0, virgin)
    branch, branch_virgin = with_branch - without, virgin_branch - virgin
    loaded = np.abs(branch_virgin) > 1e-3 * np.abs(branch_virgin).max()
    np.testing.assert_allclose(branch[loaded], (eta * branch_virgin)[loaded], rtol=1e-9)
    assert eta.min() < 0.7
