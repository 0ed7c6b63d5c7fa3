"""Hex8 element: uniform-strain (mean-dilatation) one-point integration with hourglass control.

Why this element: the vinyl is a nearly incompressible rubber. Fully integrated trilinear hexes
lock volumetrically (eight pressure constraints per element); one-point integration carries one
volumetric constraint per element and does not lock, and is the cheapest element for explicit
dynamics. We use the Flanagan-Belytschko uniform-strain form in a total-Lagrangian setting: the
deformation gradient is the element mean ``F = sum_a x_a (x) Bbar_a`` with
``Bbar_a = (1/V0) int dN_a/dX dV0`` computed once in the reference configuration, so linear
displacement fields are represented exactly on any hex shape (patch test) and the internal force
``f_a = V0 P(F) Bbar_a`` is the exact gradient of the element energy ``V0 W(F)``.

One-point integration leaves four hourglass modes per direction with zero energy. They are
stabilised by Flanagan-Belytschko stiffness control in total-Lagrangian form: the hourglass
"displacements" ``q_alpha = sum_a gamma_a,alpha x_a`` (``gamma`` orthogonal to every linear field)
carry an energy ``E_hg = 1/2 k sum_alpha |q_alpha|^2``, which is invariant under rigid motion and
conservative, so it enters the energy balance exactly. ``k = Q mu V0 sum_a |Bbar_a|^2`` with the
hourglass coefficient Q (default 0.015) and the initial shear modulus mu (hourglass modes are
isochoric bending modes; scaling with the bulk modulus would lock them). The kernel never forms
``gamma_alpha = h_alpha - Bbar hx_alpha`` (``h`` the +-1 base vectors, ``hx_alpha = sum_a
h_alpha,a X_a``): it takes ``q_alpha = sum_a h_alpha,a x_a - F hx_alpha`` and adds the part of the
hourglass force that is linear in ``Bbar`` to ``V0 P``, 12 values per element instead of 32.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba as nb
import numpy as np

from headform import law_branch, law_series, law_softening, material
from headform.lanes import (
    BLOCK,
    LANES,
    N_ROWS,
    ROW_BBAR,
    ROW_CUBE_ROOT,
    ROW_ENERGY,
    ROW_FORCE,
    ROW_GRAD,
    ROW_HOURGLASS,
    ROW_HX,
    ROW_JAC,
    ROW_KHG,
    ROW_STRIDE,
    ROW_TAU,
    ROW_VOL0,
    ROW_X,
    inverse,
    row3,
    row9,
    rows_view,
)
from headform.law_branch import ROW_VISCOUS, BranchConstants, branch_pass, power_law_decay
from headform.law_series import SERIES_BLOCK, SERIES_ROW_WORK, SeriesConstants, series_pass
from headform.law_softening import SofteningConstants, softening_pass
from headform.material import ElasticConstants, inverse_cube_root, mooney_rivlin_kirchhoff
from headform.params import HeadformParams

FAST = {"nsz", "arcp", "contract", "afn", "reassoc"}
"""fastmath flags without 'nnan'/'ninf', so NaN checks survive optimisation."""

NATURAL_COORDS = np.array(
    [
        [-1, -1, -1],
        [1, -1, -1],
        [1, 1, -1],
        [-1, 1, -1],
        [-1, -1, 1],
        [1, -1, 1],
        [1, 1, 1],
        [-1, 1, 1],
    ],
    dtype=np.float64,
)
"""Natural coordinates of the hex8 nodes (standard ordering)."""

HOURGLASS_BASE = np.stack(
    [
        NATURAL_COORDS[:, 0] * NATURAL_COORDS[:, 1],
        NATURAL_COORDS[:, 1] * NATURAL_COORDS[:, 2],
        NATURAL_COORDS[:, 0] * NATURAL_COORDS[:, 2],
        NATURAL_COORDS[:, 0] * NATURAL_COORDS[:, 1] * NATURAL_COORDS[:, 2],
    ]
)
"""(4, 8) hourglass base vectors: the bilinear/trilinear modes a one-point rule cannot see."""


def shape_gradients_natural(xi: float, eta: float, zeta: float) -> np.ndarray:
    """(8, 3) derivatives of the trilinear shape functions with respect to (xi, eta, zeta)."""
    c = NATURAL_COORDS
    g = np.empty((8, 3))
    g[:, 0] = 0.125 * c[:, 0] * (1 + c[:, 1] * eta) * (1 + c[:, 2] * zeta)
    g[:, 1] = 0.125 * c[:, 1] * (1 + c[:, 0] * xi) * (1 + c[:, 2] * zeta)
    g[:, 2] = 0.125 * c[:, 2] * (1 + c[:, 0] * xi) * (1 + c[:, 1] * eta)
    return g


def reference_quantities(
    nodes_m: np.ndarray, hexes: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mean gradients ``Bbar`` (ne, 8, 3), volumes ``V0`` (ne,) and the hourglass base's moments
    ``hx_k = sum_a h_k,a X_a`` of the reference coordinates (ne, 4, 3).

    ``Bbar`` and ``V0`` are integrated with the 2x2x2 Gauss rule, exact for trilinear geometry.
    Raises ValueError if an element has a non-positive Jacobian at a Gauss point.
    """
    ne = hexes.shape[0]
    x = nodes_m[hexes]
    bbar = np.zeros((ne, 8, 3))
    vol = np.zeros(ne)
    g = 1.0 / np.sqrt(3.0)
    for xi in (-g, g):
        for eta in (-g, g):
            for zeta in (-g, g):
                dn = shape_gradients_natural(xi, eta, zeta)
                jac = np.einsum("eai,aj->eij", x, dn)
                det = np.linalg.det(jac)
                if np.any(det <= 0.0):
                    bad = int(np.argmin(det))
                    raise ValueError(f"element {bad} has a non-positive Jacobian {det[bad]:.3e}")
                dndx = np.einsum("aj,eji->eai", dn, np.linalg.inv(jac))
                bbar += dndx * det[:, None, None]
                vol += det
    bbar /= vol[:, None, None]
    hx = np.einsum("ka,eai->eki", HOURGLASS_BASE, x)
    return bbar, vol, hx


def hourglass_vectors(bbar: np.ndarray, hx: np.ndarray) -> np.ndarray:
    """Flanagan-Belytschko hourglass vectors ``gamma_k = h_k - Bbar hx_k`` (ne, 4, 8): the base
    vectors made orthogonal to every linear field (the force kernel never forms them)."""
    return HOURGLASS_BASE[None, :, :] - np.einsum("eki,ebi->ekb", hx, bbar)


def element_array(
    bbar: np.ndarray, hx: np.ndarray, vol0: np.ndarray, k_hg: np.ndarray
) -> np.ndarray:
    """The force kernel's element array at rest: Bbar (ne, 8, 3), hx (ne, 4, 3), V0 and the
    hourglass stiffness per element, and each law's rest state (the branch without overstress,
    Cbar = F = identity; a virgin skin: no softening); flat, in blocks of LANES elements
    (padding lanes have V0 = k = 0 and get no force)."""
    ne = vol0.shape[0]
    n_blocks = -(-ne // LANES)
    rows = np.zeros((n_blocks * LANES, N_ROWS))
    rows[:ne, ROW_BBAR : ROW_BBAR + 24] = bbar.reshape(ne, 24)
    rows[:ne, ROW_HX : ROW_HX + 12] = hx.reshape(ne, 12)
    rows[:ne, ROW_VOL0] = vol0
    rows[:ne, ROW_KHG] = k_hg
    law_branch.set_rest_state(rows)
    law_softening.set_rest_state(rows)
    blocks = np.zeros((n_blocks, N_ROWS, ROW_STRIDE))
    blocks[:, :, :LANES] = rows.reshape(n_blocks, LANES, N_ROWS).transpose(0, 2, 1)
    return blocks.ravel()


def with_hourglass_stiffness(
    elem: np.ndarray, k_hg: np.ndarray, preconditioning_pa: float = 0.0
) -> np.ndarray:
    """A copy of the element array ``elem`` with the hourglass stiffness ``k_hg`` (ne,) and the
    stress softening's largest isochoric energy density so far ``preconditioning_pa``."""
    out = elem.copy()
    blocks = rows_view(out)
    khg = np.zeros(blocks.shape[0] * LANES)
    khg[: k_hg.shape[0]] = k_hg
    blocks[:, ROW_KHG, :LANES] = khg.reshape(-1, LANES)
    law_softening.precondition(out, preconditioning_pa)
    return out


@nb.njit(cache=True, inline="always")
def _gradient_node(b: np.ndarray, i: int, a: int, g: tuple) -> tuple:
    """Add node a's x_a (x) Bbar_a to the element mean gradient (row-major 3x3)."""
    u0, u1, u2 = row3(b, i, ROW_X + 3 * a)
    b0, b1, b2 = row3(b, i, ROW_BBAR + 3 * a)
    return (
        g[0] + u0 * b0, g[1] + u0 * b1, g[2] + u0 * b2,
        g[3] + u1 * b0, g[4] + u1 * b1, g[5] + u1 * b2,
        g[6] + u2 * b0, g[7] + u2 * b1, g[8] + u2 * b2,
    )  # fmt: skip


@nb.njit(cache=True, inline="always")
def _hourglass_sums(b: np.ndarray, i: int, k: int) -> tuple[float, float, float, float]:
    """Component k of the four base sums sum_a h_m,a x_a (m = 0..3: the modes xi eta, eta zeta,
    xi zeta, xi eta zeta of HOURGLASS_BASE), from node-pair differences shared by the modes."""
    s = ROW_STRIDE
    r = (ROW_X + k) * s + i
    x0, x1, x2, x3 = b[r], b[r + 3 * s], b[r + 6 * s], b[r + 9 * s]
    x4, x5, x6, x7 = b[r + 12 * s], b[r + 15 * s], b[r + 18 * s], b[r + 21 * s]
    d01 = x0 - x1
    d32 = x3 - x2
    d45 = x4 - x5
    d76 = x7 - x6
    return (
        (d01 - d32) + (d45 - d76),
        (x0 + x1) - (x2 + x3) - (x4 + x5) + (x6 + x7),
        (d01 + d32) - (d45 + d76),
        (d45 - d76) - (d01 - d32),
    )


@nb.njit(cache=True, inline="always")
def _force_node(
    b: np.ndarray, i: int, a: int, p: tuple, q: tuple, h0: float, h1: float, h2: float, h3: float
) -> None:
    """Node a's internal force (P' Bbar_a)_j + sum_k h_k,a kq_k,j, with p = V0 P - kq hx^T
    (row-major) and q the scaled hourglass displacements kq (k-major, 3 each); h_k,a = +-1."""
    s = ROW_STRIDE
    b0, b1, b2 = row3(b, i, ROW_BBAR + 3 * a)
    row = (ROW_FORCE + 3 * a) * s + i
    b[row] = p[0] * b0 + p[1] * b1 + p[2] * b2 + (h0 * q[0] + h1 * q[3] + h2 * q[6] + h3 * q[9])
    b[row + s] = (
        p[3] * b0 + p[4] * b1 + p[5] * b2 + (h0 * q[1] + h1 * q[4] + h2 * q[7] + h3 * q[10])
    )
    b[row + 2 * s] = (
        p[6] * b0 + p[7] * b1 + p[8] * b2 + (h0 * q[2] + h1 * q[5] + h2 * q[8] + h3 * q[11])
    )


@nb.njit(cache=True, inline="always")
def _elastic_pass(b: np.ndarray, c10: float, c01: float, bulk: float) -> None:
    """F, J, J^-1/3, the elastic Kirchhoff stress and V0 W of every lane of a block."""
    s = ROW_STRIDE
    zero9 = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    for i in range(LANES):
        # the eight nodes are written out: a loop over them would be the innermost loop,
        # and LLVM vectorises only innermost loops (here: the one over the lanes)
        g = _gradient_node(b, i, 0, zero9)
        g = _gradient_node(b, i, 1, g)
        g = _gradient_node(b, i, 2, g)
        g = _gradient_node(b, i, 3, g)
        g = _gradient_node(b, i, 4, g)
        g = _gradient_node(b, i, 5, g)
        g = _gradient_node(b, i, 6, g)
        g = _gradient_node(b, i, 7, g)
        f00, f01, f02, f10, f11, f12, f20, f21, f22 = g
        r = ROW_GRAD * s + i
        b[r] = f00
        b[r + s] = f01
        b[r + 2 * s] = f02
        b[r + 3 * s] = f10
        b[r + 4 * s] = f11
        b[r + 5 * s] = f12
        b[r + 6 * s] = f20
        b[r + 7 * s] = f21
        b[r + 8 * s] = f22
        # J and J^-1/3 as the material law computes them, so that LLVM computes them once
        jac = (
            f00 * (f11 * f22 - f12 * f21)
            - f01 * (f10 * f22 - f12 * f20)
            + f02 * (f10 * f21 - f11 * f20)
        )
        b[ROW_JAC * s + i] = jac
        b[ROW_CUBE_ROOT * s + i] = inverse_cube_root(jac if jac > 0.0 else 1.0)
        okf = 1.0 if jac > 0.0 else 0.0  # inverted (or padding) lanes: no force
        t00, t11, t22, t01, t12, t02, wd, _ = mooney_rivlin_kirchhoff(
            f00, f01, f02, f10, f11, f12, f20, f21, f22, c10, c01, bulk
        )
        t = ROW_TAU * s + i
        b[t] = t00
        b[t + s] = t11
        b[t + 2 * s] = t22
        b[t + 3 * s] = t01
        b[t + 4 * s] = t12
        b[t + 5 * s] = t02
        b[ROW_ENERGY * s + i] = b[ROW_VOL0 * s + i] * okf * wd




@nb.njit(cache=True, inline="always")
def _force_pass(b: np.ndarray) -> None:
    """The nodal forces of every lane from its stress and hourglass displacements, and the
    hourglass energy."""
    s = ROW_STRIDE
    for i in range(LANES):
        g = row9(b, i, ROW_GRAD)
        jac = b[ROW_JAC * s + i]
        ok = jac > 0.0
        js = jac if ok else 1.0
        okf = 1.0 if ok else 0.0
        i00, i01, i02, i10, i11, i12, i20, i21, i22 = inverse(g, js)
        v0 = b[ROW_VOL0 * s + i] * okf
        t = ROW_TAU * s + i
        t00 = b[t]
        t11 = b[t + s]
        t22 = b[t + 2 * s]
        t01 = b[t + 3 * s]
        t12 = b[t + 4 * s]
        t02 = b[t + 5 * s]
        # first Piola-Kirchhoff P = tau F^-T, times V0
        p = (
            (t00 * i00 + t01 * i01 + t02 * i02) * v0,
            (t00 * i10 + t01 * i11 + t02 * i12) * v0,
            (t00 * i20 + t01 * i21 + t02 * i22) * v0,
            (t01 * i00 + t11 * i01 + t12 * i02) * v0,
            (t01 * i10 + t11 * i11 + t12 * i12) * v0,
            (t01 * i20 + t11 * i21 + t12 * i22) * v0,
            (t02 * i00 + t12 * i01 + t22 * i02) * v0,
            (t02 * i10 + t12 * i11 + t22 * i12) * v0,
            (t02 * i20 + t12 * i21 + t22 * i22) * v0,
        )
        # hourglass "displacements" q_k = sum_a gamma_k,a x_a = sum_a h_k,a x_a - F hx_k
        ha0, hb0, hc0, hd0 = _hourglass_sums(b, i, 0)
        ha1, hb1, hc1, hd1 = _hourglass_sums(b, i, 1)
        ha2, hb2, hc2, hd2 = _hourglass_sums(b, i, 2)
        f00, f01, f02, f10, f11, f12, f20, f21, f22 = g
        h = ROW_HX * s + i
        x00, x01, x02 = b[h], b[h + s], b[h + 2 * s]
        x10, x11, x12 = b[h + 3 * s], b[h + 4 * s], b[h + 5 * s]
        x20, x21, x22 = b[h + 6 * s], b[h + 7 * s], b[h + 8 * s]
        x30, x31, x32 = b[h + 9 * s], b[h + 10 * s], b[h + 11 * s]
        q = (
            ha0 - (f00 * x00 + f01 * x01 + f02 * x02),
            ha1 - (f10 * x00 + f11 * x01 + f12 * x02),
            ha2 - (f20 * x00 + f21 * x01 + f22 * x02),
            hb0 - (f00 * x10 + f01 * x11 + f02 * x12),
            hb1 - (f10 * x10 + f11 * x11 + f12 * x12),
            hb2 - (f20 * x10 + f21 * x11 + f22 * x12),
            hc0 - (f00 * x20 + f01 * x21 + f02 * x22),
            hc1 - (f10 * x20 + f11 * x21 + f12 * x22),
            hc2 - (f20 * x20 + f21 * x21 + f22 * x22),
            hd0 - (f00 * x30 + f01 * x31 + f02 * x32),
            hd1 - (f10 * x30 + f11 * x31 + f12 * x32),
            hd2 - (f20 * x30 + f21 * x31 + f22 * x32),
        )
        kh = b[ROW_KHG * s + i] * okf
        q2 = (
            q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3] + q[4] * q[4] + q[5] * q[5]
            + q[6] * q[6] + q[7] * q[7] + q[8] * q[8] + q[9] * q[9] + q[10] * q[10]
            + q[11] * q[11]
        )  # fmt: skip
        b[ROW_HOURGLASS * s + i] = 0.5 * kh * q2
        kq = (
            kh * q[0], kh * q[1], kh * q[2], kh * q[3], kh * q[4], kh * q[5],
            kh * q[6], kh * q[7], kh * q[8], kh * q[9], kh * q[10], kh * q[11],
        )  # fmt: skip
        # sum_k gamma_k,a kq_k = sum_k h_k,a kq_k - (sum_k kq_k hx_k^T) Bbar_a: the second part
        # joins V0 P, so each node costs one 3x3 product and sums of +-kq
        pg = (
            p[0] - (kq[0] * x00 + kq[3] * x10 + kq[6] * x20 + kq[9] * x30),
            p[1] - (kq[0] * x01 + kq[3] * x11 + kq[6] * x21 + kq[9] * x31),
            p[2] - (kq[0] * x02 + kq[3] * x12 + kq[6] * x22 + kq[9] * x32),
            p[3] - (kq[1] * x00 + kq[4] * x10 + kq[7] * x20 + kq[10] * x30),
            p[4] - (kq[1] * x01 + kq[4] * x11 + kq[7] * x21 + kq[10] * x31),
            p[5] - (kq[1] * x02 + kq[4] * x12 + kq[7] * x22 + kq[10] * x32),
            p[6] - (kq[2] * x00 + kq[5] * x10 + kq[8] * x20 + kq[11] * x30),
            p[7] - (kq[2] * x01 + kq[5] * x11 + kq[8] * x21 + kq[11] * x31),
            p[8] - (kq[2] * x02 + kq[5] * x12 + kq[8] * x22 + kq[11] * x32),
        )
        # h_k,a of HOURGLASS_BASE, node by node
        _force_node(b, i, 0, pg, kq, 1.0, 1.0, 1.0, -1.0)
        _force_node(b, i, 1, pg, kq, -1.0, 1.0, -1.0, 1.0)
        _force_node(b, i, 2, pg, kq, 1.0, -1.0, -1.0, -1.0)
        _force_node(b, i, 3, pg, kq, -1.0, -1.0, 1.0, 1.0)
        _force_node(b, i, 4, pg, kq, 1.0, -1.0, -1.0, 1.0)
        _force_node(b, i, 5, pg, kq, -1.0, -1.0, 1.0, -1.0)
        _force_node(b, i, 6, pg, kq, 1.0, 1.0, 1.0, 1.0)
        _force_node(b, i, 7, pg, kq, -1.0, 1.0, -1.0, -1.0)


class SkinConstants(NamedTuple):
    """The skin law's constants as the element kernel takes them, one part per law module: the
    elastic network (:mod:`headform.material`), the relaxation branch
    (:mod:`headform.law_branch`), a Prony series' second and third branches
    (:mod:`headform.law_series`) and the stress softening (:mod:`headform.law_softening`)."""

    elastic: ElasticConstants
    branch: BranchConstants
    series: SeriesConstants
    softening: SofteningConstants


def skin_constants(p: HeadformParams, dt_s: float) -> SkinConstants:
    """The kernel's constants of the headform ``p``'s skin at the solver's step ``dt_s``."""
    return SkinConstants(
        material.constants_of(p),
        law_branch.constants_of(p, dt_s),
        law_series.constants_of(p, dt_s),
        law_softening.constants_of(p),
    )


@nb.njit(cache=True, fastmath=FAST, error_model="numpy")
def element_forces(
    x: np.ndarray,
    conn: np.ndarray,
    elem: np.ndarray,
    skin: SkinConstants,
    series_state: np.ndarray,
    f: np.ndarray,
) -> tuple[float, float, float, float]:
    """Add the internal forces of every element to ``f`` (which the caller zeroes).

    ``elem`` is the elements' array (:func:`element_array`, kept between steps: it carries the
    laws' state). Per block of LANES elements: gather the node positions into ``elem``
    (scalar); loops over the lanes with no data-dependent control flow, which LLVM vectorises:
    the deformation gradient and the elastic stress, the stress softening, the power-law decay,
    a Prony series' second and third branches, the relaxation branch, the nodal forces (the
    hourglass part from the base vectors and hx, never gamma); scatter the element forces
    (scalar). Each law's pass is its module's (``skin``: :class:`SkinConstants`); a law whose
    constants switch it off is not called, so the default skin runs only its own passes.
    Separate loops rather than one: the long body of one loop left the core idle on its
    dependency chains, and its many rows missed the L1 cache (measured 10-12 % slower). The
    energies are summed in element order.

    ``series_state`` (:func:`headform.law_series.series_array`) carries a Prony series' second
    and third branches: empty when the skin has none. Returns (strain energy J, hourglass energy
    J, the branches' work over the step that just ended J, smallest element J). A non-positive
    smallest J means an inverted element (its forces are left out); the caller stops the run.
    """
    c10, c01, bulk = skin.elastic
    g_relax, dt_over_tau, flow_exponent, decay, half_decay = skin.branch
    g2, dt_over_tau2, g3, dt_over_tau3 = skin.series
    mullins_damage, mullins_energy_pa = skin.softening
    ne = conn.shape[0]
    series = series_state.shape[0] > 0
    visc = g_relax > 0.0 or series
    power_law = flow_exponent != 1.0
    mullins = mullins_damage > 0.0
    e2 = math.exp(-dt_over_tau2)
    eh2 = math.exp(-0.5 * dt_over_tau2)
    e3 = math.exp(-dt_over_tau3)
    eh3 = math.exp(-0.5 * dt_over_tau3)
    s = ROW_STRIDE
    w_total = 0.0
    e_hg = 0.0
    w_visc = 0.0
    j_min = 1e30
    for blk in range((ne + LANES - 1) // LANES):
        b = elem[blk * BLOCK : (blk + 1) * BLOCK]
        first = blk * LANES
        for e in range(first, min(first + LANES, ne)):
            for a in range(8):
                n = conn[e, a]
                for k in range(3):
                    b[(ROW_X + 3 * a + k) * s + e - first] = x[n, k]
        _elastic_pass(b, c10, c01, bulk)
        if mullins:
            softening_pass(b, bulk, mullins_damage, mullins_energy_pa)
        if visc:
            if power_law:
                power_law_decay(b, flow_exponent, dt_over_tau)
            if series:
                p = series_state[blk * SERIES_BLOCK : (blk + 1) * SERIES_BLOCK]
                series_pass(b, p, g2, e2, eh2, g3, e3, eh3)
            branch_pass(b, g_relax, decay, half_decay, power_law)
        _force_pass(b)
        for e in range(first, min(first + LANES, ne)):
            i = e - first
            jac = b[ROW_JAC * s + i]
            if jac < j_min:
                j_min = jac
            w_total += b[ROW_ENERGY * s + i]
            e_hg += b[ROW_HOURGLASS * s + i]
            if visc:
                w_visc += b[ROW_VISCOUS * s + i]
            if series:
                w_visc += series_state[blk * SERIES_BLOCK + SERIES_ROW_WORK * s + i]
            for a in range(8):
                n = conn[e, a]
                for k in range(3):
                    f[n, k] -= b[(ROW_FORCE + 3 * a + k) * s + i]
    return w_total, e_hg, w_visc, j_min


def hourglass_stiffness(
    bbar: np.ndarray, vol0: np.ndarray, shear_modulus_pa: float, coefficient: float
) -> np.ndarray:
    """Per-element hourglass stiffness ``k = Q mu V0 sum_a |Bbar_a|^2`` (N/m)."""
    return coefficient * shear_modulus_pa * vol0 * np.einsum("eai,eai->e", bbar, bbar)
