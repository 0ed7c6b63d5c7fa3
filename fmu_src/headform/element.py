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
isochoric bending modes; scaling with the bulk modulus would lock them).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from headform.material import (
    FLOW_REFERENCE_STRESS_PA,
    inverse_cube_root,
    mooney_rivlin_kirchhoff,
)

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
    """Mean gradients ``Bbar`` (ne, 8, 3), volumes ``V0`` (ne,), hourglass vectors (ne, 4, 8).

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
    gamma = HOURGLASS_BASE[None, :, :] - np.einsum("eki,ebi->ekb", hx, bbar)
    return bbar, vol, gamma


LANES = 64
"""Elements per block of the element array: the force kernel's vector loop runs over the lanes
of a block, where every quantity is a contiguous row of LANES values."""

# Rows of a block of the element array. The mesh's reference quantities (read-only), the
# branch's state between steps and the kernel's per-pass scratch share one array, so that every
# access of the vector loop is a constant offset from one base (LLVM then needs no run-time
# alias checks, which it will not emit for this many rows).
ROW_BBAR = 0  # 24 rows: Bbar_a,i at 3 a + i
ROW_GAMMA = 24  # 32 rows: gamma_k,a at 8 k + a
ROW_VOL0 = 56
ROW_KHG = 57  # hourglass stiffness
ROW_X = 58  # 24 rows: node positions x_a,i at 3 a + i, gathered each pass
ROW_OVERSTRESS = 82  # 6 rows: h 00 11 22 01 12 02
ROW_CBAR = 88  # 6 rows: Cbar of the previous step, same order
ROW_PV = 94  # 9 rows: the branch's P of the previous step, row-major
ROW_FPREV = 103  # 9 rows: F of the previous step, row-major
ROW_FORCE = 112  # 24 rows: element nodal forces at 3 a + i
ROW_JAC = 136
ROW_ENERGY = 137
ROW_HOURGLASS = 138
ROW_VISCOUS = 139
ROW_DECAY = 140  # exp(-dt/tau) of the power-law branch, per element
ROW_HALF_DECAY = 141  # exp(-dt/2tau)
N_ROWS = 142


def element_array(
    bbar: np.ndarray, gamma: np.ndarray, vol0: np.ndarray, k_hg: np.ndarray
) -> np.ndarray:
    """The force kernel's element array at rest: Bbar (ne, 8, 3), gamma (ne, 4, 8), V0 and the
    hourglass stiffness per element, no overstress, Cbar = F = identity; flat, in blocks of
    LANES elements (padding lanes have V0 = k = 0 and get no force)."""
    ne = vol0.shape[0]
    rows = np.zeros((-(-ne // LANES) * LANES, N_ROWS))
    rows[:ne, ROW_BBAR : ROW_BBAR + 24] = bbar.reshape(ne, 24)
    rows[:ne, ROW_GAMMA : ROW_GAMMA + 32] = gamma.reshape(ne, 32)
    rows[:ne, ROW_VOL0] = vol0
    rows[:ne, ROW_KHG] = k_hg
    rows[:, [ROW_CBAR, ROW_CBAR + 1, ROW_CBAR + 2]] = 1.0
    rows[:, [ROW_FPREV, ROW_FPREV + 4, ROW_FPREV + 8]] = 1.0
    return np.ascontiguousarray(rows.reshape(-1, LANES, N_ROWS).transpose(0, 2, 1)).ravel()


@nb.njit(cache=True, inline="always")
def _lane_offset(e: int) -> int:
    """Index of element e's entry in row 0 of its block (row r: add r * LANES)."""
    return (e // LANES) * N_ROWS * LANES + e % LANES


@nb.njit(cache=True, inline="always")
def _row3(b: np.ndarray, i: int, first: int) -> tuple[float, float, float]:
    """Lane i of rows first, first + 1, first + 2 of a block (a node's x or Bbar)."""
    return b[first * LANES + i], b[(first + 1) * LANES + i], b[(first + 2) * LANES + i]


@nb.njit(cache=True, inline="always")
def _gamma(b: np.ndarray, i: int, a: int) -> tuple[float, float, float, float]:
    """Lane i of the four hourglass vectors' entries of node a."""
    r = (ROW_GAMMA + a) * LANES + i
    return b[r], b[r + 8 * LANES], b[r + 16 * LANES], b[r + 24 * LANES]


@nb.njit(cache=True, inline="always")
def _gradient_node(b: np.ndarray, i: int, a: int, g: tuple) -> tuple:
    """Add node a's x_a (x) Bbar_a to the element mean gradient (row-major 3x3)."""
    u0, u1, u2 = _row3(b, i, ROW_X + 3 * a)
    b0, b1, b2 = _row3(b, i, ROW_BBAR + 3 * a)
    return (
        g[0] + u0 * b0, g[1] + u0 * b1, g[2] + u0 * b2,
        g[3] + u1 * b0, g[4] + u1 * b1, g[5] + u1 * b2,
        g[6] + u2 * b0, g[7] + u2 * b1, g[8] + u2 * b2,
    )  # fmt: skip


@nb.njit(cache=True, inline="always")
def _hourglass_node(b: np.ndarray, i: int, a: int, q: tuple) -> tuple:
    """Add node a's gamma_k,a x_a to the four hourglass displacements q_k (k-major, 3 each)."""
    u0, u1, u2 = _row3(b, i, ROW_X + 3 * a)
    h0, h1, h2, h3 = _gamma(b, i, a)
    return (
        q[0] + h0 * u0, q[1] + h0 * u1, q[2] + h0 * u2,
        q[3] + h1 * u0, q[4] + h1 * u1, q[5] + h1 * u2,
        q[6] + h2 * u0, q[7] + h2 * u1, q[8] + h2 * u2,
        q[9] + h3 * u0, q[10] + h3 * u1, q[11] + h3 * u2,
    )  # fmt: skip


@nb.njit(cache=True, inline="always")
def _force_node(b: np.ndarray, i: int, a: int, p: tuple, q: tuple) -> None:
    """Node a's internal force V0 P Bbar_a + sum_k k gamma_k,a q_k (p holds V0 P, q holds k q)."""
    b0, b1, b2 = _row3(b, i, ROW_BBAR + 3 * a)
    h0, h1, h2, h3 = _gamma(b, i, a)
    row = (ROW_FORCE + 3 * a) * LANES + i
    b[row] = p[0] * b0 + p[1] * b1 + p[2] * b2 + h0 * q[0] + h1 * q[3] + h2 * q[6] + h3 * q[9]
    b[row + LANES] = (
        p[3] * b0 + p[4] * b1 + p[5] * b2 + h0 * q[1] + h1 * q[4] + h2 * q[7] + h3 * q[10]
    )
    b[row + 2 * LANES] = (
        p[6] * b0 + p[7] * b1 + p[8] * b2 + h0 * q[2] + h1 * q[5] + h2 * q[8] + h3 * q[11]
    )


@nb.njit(cache=True, inline="always")
def _branch_work(b: np.ndarray, i: int, k: int, pv: float, grad: float) -> float:
    """Component k of (P_v(t_n-1) + P_v(t_n)) : (F(t_n) - F(t_n-1)); stores P_v and F of t_n."""
    kp = (ROW_PV + k) * LANES + i
    kf = (ROW_FPREV + k) * LANES + i
    work = (b[kp] + pv) * (grad - b[kf])
    b[kp] = pv
    b[kf] = grad
    return work


@nb.njit(cache=True, fastmath=FAST, error_model="numpy")
def element_forces(
    x: np.ndarray,
    conn: np.ndarray,
    elem: np.ndarray,
    c10: float,
    c01: float,
    bulk: float,
    g_relax: float,
    decay: float,
    half_decay: float,
    flow_exponent: float,
    dt_over_tau: float,
    f: np.ndarray,
) -> tuple[float, float, float, float]:
    """Add the internal forces of every element to ``f`` (which the caller zeroes).

    ``elem`` is the elements' array (:func:`element_array`, kept between steps: it carries the
    branch's state). Three passes: gather the node positions into ``elem`` (scalar), the
    constitutive update of every element (a loop over the LANES of each block with no
    data-dependent control flow, which LLVM vectorises), scatter the element forces and sum the
    energies (scalar).

    The viscoelastic branch (shear modulus ``g_relax``, ``decay = exp(-dt/tau)``, ``half_decay =
    exp(-dt/2tau)``) updates its overstress (second Piola-Kirchhoff, ROW_OVERSTRESS) from the
    change of the isochoric right Cauchy-Green tensor since the last step (ROW_CBAR). With
    ``flow_exponent`` m != 1 the relaxation time depends on the overstress (power-law flow, see
    :mod:`headform.material`): the decay is then computed per element from ``dt_over_tau = dt /
    tau0`` and the overstress of the previous step. ROW_PV and ROW_FPREV keep the branch's
    first Piola-Kirchhoff stress and the deformation gradient of the previous step, so that the
    branch's work over the step that just ended is exact to second order. Returns (strain
    energy J, hourglass energy J, that work J, smallest element J). A non-positive smallest J
    means an inverted element (its forces are left out); the caller stops the run.
    """
    ne = conn.shape[0]
    visc = g_relax > 0.0
    power_law = flow_exponent != 1.0
    for e in range(ne):
        base = _lane_offset(e)
        for a in range(8):
            n = conn[e, a]
            for k in range(3):
                elem[base + (ROW_X + 3 * a + k) * LANES] = x[n, k]
        if visc and power_law:
            # power-law flow: dt / tau(|h|) = (dt / tau0) (|h| / S_ref)^(m - 1)
            s2 = 0.0
            for k in range(6):
                h = elem[base + (ROW_OVERSTRESS + k) * LANES]
                s2 += h * h if k < 3 else 2.0 * h * h
            e_decay = 1.0
            if s2 > 0.0:
                ratio2 = s2 * (1.0 / (FLOW_REFERENCE_STRESS_PA * FLOW_REFERENCE_STRESS_PA))
                rate = dt_over_tau * math.exp(0.5 * (flow_exponent - 1.0) * math.log(ratio2))
                e_decay = math.exp(-rate)
            elem[base + ROW_DECAY * LANES] = e_decay
            elem[base + ROW_HALF_DECAY * LANES] = math.sqrt(e_decay)
    zero9 = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    zero12 = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    for blk in range((ne + LANES - 1) // LANES):
        b = elem[blk * N_ROWS * LANES : (blk + 1) * N_ROWS * LANES]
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
            cof00 = f11 * f22 - f12 * f21
            cof01 = f12 * f20 - f10 * f22
            cof02 = f10 * f21 - f11 * f20
            jac = f00 * cof00 + f01 * cof01 + f02 * cof02
            b[ROW_JAC * LANES + i] = jac
            ok = jac > 0.0
            js = jac if ok else 1.0  # inverted (or padding) lanes: finite values, no force
            okf = 1.0 if ok else 0.0
            t00, t11, t22, t01, t12, t02, wd, _ = mooney_rivlin_kirchhoff(
                f00, f01, f02, f10, f11, f12, f20, f21, f22, c10, c01, bulk
            )
            # inverse of F via cofactors
            inv_j = 1.0 / js
            i00 = cof00 * inv_j
            i01 = (f02 * f21 - f01 * f22) * inv_j
            i02 = (f01 * f12 - f02 * f11) * inv_j
            i10 = cof01 * inv_j
            i11 = (f00 * f22 - f02 * f20) * inv_j
            i12 = (f02 * f10 - f00 * f12) * inv_j
            i20 = cof02 * inv_j
            i21 = (f01 * f20 - f00 * f21) * inv_j
            i22 = (f00 * f11 - f01 * f10) * inv_j
            v0 = b[ROW_VOL0 * LANES + i] * okf
            if visc:
                # isochoric right Cauchy-Green tensor Cbar = J^-2/3 F^T F
                y = inverse_cube_root(js)
                j23 = y * y
                c00 = j23 * (f00 * f00 + f10 * f10 + f20 * f20)
                c11 = j23 * (f01 * f01 + f11 * f11 + f21 * f21)
                c22 = j23 * (f02 * f02 + f12 * f12 + f22 * f22)
                c01_ = j23 * (f00 * f01 + f10 * f11 + f20 * f21)
                c12_ = j23 * (f01 * f02 + f11 * f12 + f21 * f22)
                c02_ = j23 * (f00 * f02 + f10 * f12 + f20 * f22)
                # Simo's recursive convolution: h <- exp(-dt/tau) h + exp(-dt/2tau) G1 dCbar
                e_decay = b[ROW_DECAY * LANES + i] if power_law else decay
                e_half = b[ROW_HALF_DECAY * LANES + i] if power_law else half_decay
                hg = e_half * g_relax
                o = ROW_OVERSTRESS * LANES + i
                cb = ROW_CBAR * LANES + i
                h00 = e_decay * b[o] + hg * (c00 - b[cb])
                h11 = e_decay * b[o + LANES] + hg * (c11 - b[cb + LANES])
                h22 = e_decay * b[o + 2 * LANES] + hg * (c22 - b[cb + 2 * LANES])
                h01 = e_decay * b[o + 3 * LANES] + hg * (c01_ - b[cb + 3 * LANES])
                h12 = e_decay * b[o + 4 * LANES] + hg * (c12_ - b[cb + 4 * LANES])
                h02 = e_decay * b[o + 5 * LANES] + hg * (c02_ - b[cb + 5 * LANES])
                b[o] = h00
                b[o + LANES] = h11
                b[o + 2 * LANES] = h22
                b[o + 3 * LANES] = h01
                b[o + 4 * LANES] = h12
                b[o + 5 * LANES] = h02
                b[cb] = c00
                b[cb + LANES] = c11
                b[cb + 2 * LANES] = c22
                b[cb + 3 * LANES] = c01_
                b[cb + 4 * LANES] = c12_
                b[cb + 5 * LANES] = c02_
                # push forward: tau_v = dev(F h F^T)
                m00 = f00 * h00 + f01 * h01 + f02 * h02
                m01 = f00 * h01 + f01 * h11 + f02 * h12
                m02 = f00 * h02 + f01 * h12 + f02 * h22
                m10 = f10 * h00 + f11 * h01 + f12 * h02
                m11 = f10 * h01 + f11 * h11 + f12 * h12
                m12 = f10 * h02 + f11 * h12 + f12 * h22
                m20 = f20 * h00 + f21 * h01 + f22 * h02
                m21 = f20 * h01 + f21 * h11 + f22 * h12
                m22 = f20 * h02 + f21 * h12 + f22 * h22
                v00 = m00 * f00 + m01 * f01 + m02 * f02
                v11 = m10 * f10 + m11 * f11 + m12 * f12
                v22 = m20 * f20 + m21 * f21 + m22 * f22
                v01 = m00 * f10 + m01 * f11 + m02 * f12
                v12 = m10 * f20 + m11 * f21 + m12 * f22
                v02 = m00 * f20 + m01 * f21 + m02 * f22
                tr = (v00 + v11 + v22) / 3.0
                v00 -= tr
                v11 -= tr
                v22 -= tr
                t00 += v00
                t11 += v11
                t22 += v22
                t01 += v01
                t12 += v12
                t02 += v02
                # work of the branch over the step that just ended, trapezoidal in the stress:
                # V0 (P_v(t_n-1) + P_v(t_n)) / 2 : (F(t_n) - F(t_n-1)), with P_v = tau_v F^-T
                pv = (
                    v00 * i00 + v01 * i01 + v02 * i02,
                    v00 * i10 + v01 * i11 + v02 * i12,
                    v00 * i20 + v01 * i21 + v02 * i22,
                    v01 * i00 + v11 * i01 + v12 * i02,
                    v01 * i10 + v11 * i11 + v12 * i12,
                    v01 * i20 + v11 * i21 + v12 * i22,
                    v02 * i00 + v12 * i01 + v22 * i02,
                    v02 * i10 + v12 * i11 + v22 * i12,
                    v02 * i20 + v12 * i21 + v22 * i22,
                )
                viscous = (
                    _branch_work(b, i, 0, pv[0], f00) + _branch_work(b, i, 1, pv[1], f01)
                    + _branch_work(b, i, 2, pv[2], f02) + _branch_work(b, i, 3, pv[3], f10)
                    + _branch_work(b, i, 4, pv[4], f11) + _branch_work(b, i, 5, pv[5], f12)
                    + _branch_work(b, i, 6, pv[6], f20) + _branch_work(b, i, 7, pv[7], f21)
                    + _branch_work(b, i, 8, pv[8], f22)
                )  # fmt: skip
                b[ROW_VISCOUS * LANES + i] = 0.5 * v0 * viscous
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
            b[ROW_ENERGY * LANES + i] = v0 * wd
            # hourglass "displacements" q_k = sum_a gamma_k,a x_a
            q = _hourglass_node(b, i, 0, zero12)
            q = _hourglass_node(b, i, 1, q)
            q = _hourglass_node(b, i, 2, q)
            q = _hourglass_node(b, i, 3, q)
            q = _hourglass_node(b, i, 4, q)
            q = _hourglass_node(b, i, 5, q)
            q = _hourglass_node(b, i, 6, q)
            q = _hourglass_node(b, i, 7, q)
            kh = b[ROW_KHG * LANES + i] * okf
            q2 = (
                q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3] + q[4] * q[4] + q[5] * q[5]
                + q[6] * q[6] + q[7] * q[7] + q[8] * q[8] + q[9] * q[9] + q[10] * q[10]
                + q[11] * q[11]
            )  # fmt: skip
            b[ROW_HOURGLASS * LANES + i] = 0.5 * kh * q2
            kq = (
                kh * q[0], kh * q[1], kh * q[2], kh * q[3], kh * q[4], kh * q[5],
                kh * q[6], kh * q[7], kh * q[8], kh * q[9], kh * q[10], kh * q[11],
            )  # fmt: skip
            _force_node(b, i, 0, p, kq)
            _force_node(b, i, 1, p, kq)
            _force_node(b, i, 2, p, kq)
            _force_node(b, i, 3, p, kq)
            _force_node(b, i, 4, p, kq)
            _force_node(b, i, 5, p, kq)
            _force_node(b, i, 6, p, kq)
            _force_node(b, i, 7, p, kq)
    w_total = 0.0
    e_hg = 0.0
    w_visc = 0.0
    j_min = 1e30
    for e in range(ne):
        base = _lane_offset(e)
        jac = elem[base + ROW_JAC * LANES]
        if jac < j_min:
            j_min = jac
        w_total += elem[base + ROW_ENERGY * LANES]
        e_hg += elem[base + ROW_HOURGLASS * LANES]
        if visc:
            w_visc += elem[base + ROW_VISCOUS * LANES]
        for a in range(8):
            n = conn[e, a]
            for k in range(3):
                f[n, k] -= elem[base + (ROW_FORCE + 3 * a + k) * LANES]
    return w_total, e_hg, w_visc, j_min


def hourglass_stiffness(
    bbar: np.ndarray, vol0: np.ndarray, shear_modulus_pa: float, coefficient: float
) -> np.ndarray:
    """Per-element hourglass stiffness ``k = Q mu V0 sum_a |Bbar_a|^2`` (N/m)."""
    return coefficient * shear_modulus_pa * vol0 * np.einsum("eai,eai->e", bbar, bbar)
