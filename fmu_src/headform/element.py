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
hourglass coefficient Q (default 0.05) and the initial shear modulus mu (hourglass modes are
isochoric bending modes; scaling with the bulk modulus would lock them).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from headform.material import FLOW_REFERENCE_STRESS_PA, mooney_rivlin_kirchhoff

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


@nb.njit(cache=True, inline="always")
def mean_gradient(
    field: np.ndarray, conn: np.ndarray, bbar: np.ndarray, e: int
) -> tuple[float, float, float, float, float, float, float, float, float]:
    """Element mean of grad(field): sum_a field_a (x) Bbar_a, row-major 3x3 (the deformation
    gradient F when ``field`` holds the node positions)."""
    r00 = r01 = r02 = r10 = r11 = r12 = r20 = r21 = r22 = 0.0
    for a in range(8):
        n = conn[e, a]
        u0 = field[n, 0]
        u1 = field[n, 1]
        u2 = field[n, 2]
        g0 = bbar[e, a, 0]
        g1 = bbar[e, a, 1]
        g2 = bbar[e, a, 2]
        r00 += u0 * g0
        r01 += u0 * g1
        r02 += u0 * g2
        r10 += u1 * g0
        r11 += u1 * g1
        r12 += u1 * g2
        r20 += u2 * g0
        r21 += u2 * g1
        r22 += u2 * g2
    return r00, r01, r02, r10, r11, r12, r20, r21, r22


@nb.njit(cache=True, fastmath=FAST)
def element_forces(
    x: np.ndarray,
    conn: np.ndarray,
    bbar: np.ndarray,
    gamma: np.ndarray,
    vol0: np.ndarray,
    k_hg: np.ndarray,
    c10: float,
    c01: float,
    bulk: float,
    g_relax: float,
    decay: float,
    half_decay: float,
    flow_exponent: float,
    dt_over_tau: float,
    overstress: np.ndarray,
    cbar_prev: np.ndarray,
    pv_prev: np.ndarray,
    f_prev: np.ndarray,
    f: np.ndarray,
) -> tuple[float, float, float, float]:
    """Add the internal forces of every element to ``f`` (which the caller zeroes).

    The viscoelastic branch (shear modulus ``g_relax``, ``decay = exp(-dt/tau)``, ``half_decay =
    exp(-dt/2tau)``) updates its per-element overstress ``overstress`` (ne, 6: 00 11 22 01 12 02)
    from the change of the isochoric right Cauchy-Green tensor since ``cbar_prev`` (ne, 6). With
    ``flow_exponent`` m != 1 the relaxation time depends on the overstress (power-law flow, see
    :mod:`headform.material`): ``decay`` and ``half_decay`` are then recomputed per element from
    ``dt_over_tau = dt / tau0`` and the overstress of the previous step.
    ``pv_prev`` and ``f_prev`` (ne, 9) keep the branch's first Piola-Kirchhoff stress and the
    deformation gradient of the previous step, so that the branch's work over the step that just
    ended is exact to second order. Returns (strain energy J, hourglass energy J, that work J,
    smallest element J). A non-positive smallest J means an inverted element; the caller stops
    the run.
    """
    w_total = 0.0
    e_hg = 0.0
    w_visc = 0.0
    j_min = 1e30
    for e in range(conn.shape[0]):
        f00, f01, f02, f10, f11, f12, f20, f21, f22 = mean_gradient(x, conn, bbar, e)
        t00, t11, t22, t01, t12, t02, w, jac = mooney_rivlin_kirchhoff(
            f00, f01, f02, f10, f11, f12, f20, f21, f22, c10, c01, bulk
        )
        if jac < j_min:
            j_min = jac
        if jac <= 0.0:
            continue
        # inverse of F via cofactors
        inv_j = 1.0 / jac
        i00 = (f11 * f22 - f12 * f21) * inv_j
        i01 = (f02 * f21 - f01 * f22) * inv_j
        i02 = (f01 * f12 - f02 * f11) * inv_j
        i10 = (f12 * f20 - f10 * f22) * inv_j
        i11 = (f00 * f22 - f02 * f20) * inv_j
        i12 = (f02 * f10 - f00 * f12) * inv_j
        i20 = (f10 * f21 - f11 * f20) * inv_j
        i21 = (f01 * f20 - f00 * f21) * inv_j
        i22 = (f00 * f11 - f01 * f10) * inv_j
        if g_relax > 0.0:
            # isochoric right Cauchy-Green tensor Cbar = J^-2/3 F^T F
            j23 = math.pow(jac, -2.0 / 3.0)
            c00 = j23 * (f00 * f00 + f10 * f10 + f20 * f20)
            c11 = j23 * (f01 * f01 + f11 * f11 + f21 * f21)
            c22 = j23 * (f02 * f02 + f12 * f12 + f22 * f22)
            c01_ = j23 * (f00 * f01 + f10 * f11 + f20 * f21)
            c12_ = j23 * (f01 * f02 + f11 * f12 + f21 * f22)
            c02_ = j23 * (f00 * f02 + f10 * f12 + f20 * f22)
            # Simo's recursive convolution: h <- exp(-dt/tau) h + exp(-dt/2tau) G1 (Cbar - Cbar_old)
            e_decay = decay
            e_half = half_decay
            if flow_exponent != 1.0:
                # power-law flow: dt / tau(|h|) = (dt / tau0) (|h| / S_ref)^(m - 1)
                s2 = (
                    overstress[e, 0] ** 2 + overstress[e, 1] ** 2 + overstress[e, 2] ** 2
                    + 2.0 * (overstress[e, 3] ** 2 + overstress[e, 4] ** 2
                             + overstress[e, 5] ** 2)
                )  # fmt: skip
                e_decay = 1.0
                if s2 > 0.0:
                    ratio2 = s2 * (1.0 / (FLOW_REFERENCE_STRESS_PA * FLOW_REFERENCE_STRESS_PA))
                    rate = dt_over_tau * math.exp(0.5 * (flow_exponent - 1.0) * math.log(ratio2))
                    e_decay = math.exp(-rate)
                e_half = math.sqrt(e_decay)
            hg = e_half * g_relax
            h00 = e_decay * overstress[e, 0] + hg * (c00 - cbar_prev[e, 0])
            h11 = e_decay * overstress[e, 1] + hg * (c11 - cbar_prev[e, 1])
            h22 = e_decay * overstress[e, 2] + hg * (c22 - cbar_prev[e, 2])
            h01 = e_decay * overstress[e, 3] + hg * (c01_ - cbar_prev[e, 3])
            h12 = e_decay * overstress[e, 4] + hg * (c12_ - cbar_prev[e, 4])
            h02 = e_decay * overstress[e, 5] + hg * (c02_ - cbar_prev[e, 5])
            overstress[e, 0] = h00
            overstress[e, 1] = h11
            overstress[e, 2] = h22
            overstress[e, 3] = h01
            overstress[e, 4] = h12
            overstress[e, 5] = h02
            cbar_prev[e, 0] = c00
            cbar_prev[e, 1] = c11
            cbar_prev[e, 2] = c22
            cbar_prev[e, 3] = c01_
            cbar_prev[e, 4] = c12_
            cbar_prev[e, 5] = c02_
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
            n00 = v00 * i00 + v01 * i01 + v02 * i02
            n01 = v00 * i10 + v01 * i11 + v02 * i12
            n02 = v00 * i20 + v01 * i21 + v02 * i22
            n10 = v01 * i00 + v11 * i01 + v12 * i02
            n11 = v01 * i10 + v11 * i11 + v12 * i12
            n12 = v01 * i20 + v11 * i21 + v12 * i22
            n20 = v02 * i00 + v12 * i01 + v22 * i02
            n21 = v02 * i10 + v12 * i11 + v22 * i12
            n22 = v02 * i20 + v12 * i21 + v22 * i22
            w_visc += (
                0.5 * vol0[e] * (
                    (pv_prev[e, 0] + n00) * (f00 - f_prev[e, 0])
                    + (pv_prev[e, 1] + n01) * (f01 - f_prev[e, 1])
                    + (pv_prev[e, 2] + n02) * (f02 - f_prev[e, 2])
                    + (pv_prev[e, 3] + n10) * (f10 - f_prev[e, 3])
                    + (pv_prev[e, 4] + n11) * (f11 - f_prev[e, 4])
                    + (pv_prev[e, 5] + n12) * (f12 - f_prev[e, 5])
                    + (pv_prev[e, 6] + n20) * (f20 - f_prev[e, 6])
                    + (pv_prev[e, 7] + n21) * (f21 - f_prev[e, 7])
                    + (pv_prev[e, 8] + n22) * (f22 - f_prev[e, 8])
                )
            )  # fmt: skip
            pv_prev[e, 0] = n00
            pv_prev[e, 1] = n01
            pv_prev[e, 2] = n02
            pv_prev[e, 3] = n10
            pv_prev[e, 4] = n11
            pv_prev[e, 5] = n12
            pv_prev[e, 6] = n20
            pv_prev[e, 7] = n21
            pv_prev[e, 8] = n22
            f_prev[e, 0] = f00
            f_prev[e, 1] = f01
            f_prev[e, 2] = f02
            f_prev[e, 3] = f10
            f_prev[e, 4] = f11
            f_prev[e, 5] = f12
            f_prev[e, 6] = f20
            f_prev[e, 7] = f21
            f_prev[e, 8] = f22
        # first Piola-Kirchhoff P = tau F^-T
        p00 = t00 * i00 + t01 * i01 + t02 * i02
        p01 = t00 * i10 + t01 * i11 + t02 * i12
        p02 = t00 * i20 + t01 * i21 + t02 * i22
        p10 = t01 * i00 + t11 * i01 + t12 * i02
        p11 = t01 * i10 + t11 * i11 + t12 * i12
        p12 = t01 * i20 + t11 * i21 + t12 * i22
        p20 = t02 * i00 + t12 * i01 + t22 * i02
        p21 = t02 * i10 + t12 * i11 + t22 * i12
        p22 = t02 * i20 + t12 * i21 + t22 * i22
        v0 = vol0[e]
        w_total += v0 * w
        # hourglass "displacements" q_k = sum_a gamma_k,a x_a
        kh = k_hg[e]
        q00 = 0.0
        q01 = 0.0
        q02 = 0.0
        q10 = 0.0
        q11 = 0.0
        q12 = 0.0
        q20 = 0.0
        q21 = 0.0
        q22 = 0.0
        q30 = 0.0
        q31 = 0.0
        q32 = 0.0
        for a in range(8):
            n = conn[e, a]
            x0 = x[n, 0]
            x1 = x[n, 1]
            x2 = x[n, 2]
            h0 = gamma[e, 0, a]
            h1 = gamma[e, 1, a]
            h2 = gamma[e, 2, a]
            h3 = gamma[e, 3, a]
            q00 += h0 * x0
            q01 += h0 * x1
            q02 += h0 * x2
            q10 += h1 * x0
            q11 += h1 * x1
            q12 += h1 * x2
            q20 += h2 * x0
            q21 += h2 * x1
            q22 += h2 * x2
            q30 += h3 * x0
            q31 += h3 * x1
            q32 += h3 * x2
        e_hg += 0.5 * kh * (
            q00 * q00 + q01 * q01 + q02 * q02 + q10 * q10 + q11 * q11 + q12 * q12
            + q20 * q20 + q21 * q21 + q22 * q22 + q30 * q30 + q31 * q31 + q32 * q32
        )  # fmt: skip
        for a in range(8):
            n = conn[e, a]
            g0 = bbar[e, a, 0] * v0
            g1 = bbar[e, a, 1] * v0
            g2 = bbar[e, a, 2] * v0
            h0 = gamma[e, 0, a] * kh
            h1 = gamma[e, 1, a] * kh
            h2 = gamma[e, 2, a] * kh
            h3 = gamma[e, 3, a] * kh
            f[n, 0] -= p00 * g0 + p01 * g1 + p02 * g2 + h0 * q00 + h1 * q10 + h2 * q20 + h3 * q30
            f[n, 1] -= p10 * g0 + p11 * g1 + p12 * g2 + h0 * q01 + h1 * q11 + h2 * q21 + h3 * q31
            f[n, 2] -= p20 * g0 + p21 * g1 + p22 * g2 + h0 * q02 + h1 * q12 + h2 * q22 + h3 * q32
    return w_total, e_hg, w_visc, j_min


def hourglass_stiffness(
    bbar: np.ndarray, vol0: np.ndarray, shear_modulus_pa: float, coefficient: float
) -> np.ndarray:
    """Per-element hourglass stiffness ``k = Q mu V0 sum_a |Bbar_a|^2`` (N/m)."""
    return coefficient * shear_modulus_pa * vol0 * np.einsum("eai,eai->e", bbar, bbar)
