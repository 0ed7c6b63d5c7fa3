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

import numba as nb
import numpy as np
from llvmlite import ir
from numba import types
from numba.core.extending import intrinsic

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


LANES = 64
"""Elements per block of the element array: the force kernel's vector loops run over the lanes
of a block, where every quantity is a contiguous row of LANES values."""

ROW_STRIDE = LANES + 8
"""Distance of two rows of a block (doubles). Not a power of two: rows 512 bytes apart fall into
the same 8 of the 64 sets of the L1 cache (with 512-byte rows the one-loop kernel's lane loop
took 10-25 % longer, measured on a loaded machine)."""

# Rows of a block of the element array. The mesh's reference quantities (read-only), the
# branch's state between steps and the kernel's per-pass scratch share one array, so that every
# access of the vector loops is a constant offset from one base (LLVM then needs no run-time
# alias checks, which it will not emit for this many rows).
ROW_BBAR = 0  # 24 rows: Bbar_a,i at 3 a + i
ROW_HX = 24  # 12 rows: hx_k,i at 3 k + i
ROW_VOL0 = 36
ROW_KHG = 37  # hourglass stiffness
ROW_OVERSTRESS = 38  # 6 rows: h 00 11 22 01 12 02
ROW_CBAR = 44  # 6 rows: Cbar of the previous step, same order
ROW_PV = 50  # 9 rows: the branch's P of the previous step, row-major
ROW_FPREV = 59  # 9 rows: F of the previous step, row-major
# scratch of one pass
ROW_X = 68  # 24 rows: node positions x_a,i at 3 a + i
ROW_GRAD = 92  # 9 rows: F, row-major
ROW_TAU = 101  # 6 rows: Kirchhoff stress 00 11 22 01 12 02 (elastic, then plus the branch's)
ROW_JAC = 107
ROW_ENERGY = 108
ROW_HOURGLASS = 109
ROW_VISCOUS = 110
ROW_DECAY = 111  # exp(-dt/tau) of the power-law branch, per element
ROW_HALF_DECAY = 112  # exp(-dt/2tau)
ROW_CUBE_ROOT = 113  # J^-1/3
ROW_FORCE = 114  # 24 rows: element nodal forces at 3 a + i
ROW_MULLINS_MAX = 138  # the largest isochoric energy density so far (stress softening)
ROW_SOFTENING = 139  # the stress softening's factor eta of this pass (1 without softening)
N_ROWS = 140
BLOCK = N_ROWS * ROW_STRIDE
"""Doubles per block."""


def element_array(
    bbar: np.ndarray, hx: np.ndarray, vol0: np.ndarray, k_hg: np.ndarray
) -> np.ndarray:
    """The force kernel's element array at rest: Bbar (ne, 8, 3), hx (ne, 4, 3), V0 and the
    hourglass stiffness per element, no overstress, Cbar = F = identity, a virgin skin (no
    softening: W_max 0, eta 1); flat, in blocks of LANES elements (padding lanes have V0 = k = 0
    and get no force)."""
    ne = vol0.shape[0]
    n_blocks = -(-ne // LANES)
    rows = np.zeros((n_blocks * LANES, N_ROWS))
    rows[:ne, ROW_BBAR : ROW_BBAR + 24] = bbar.reshape(ne, 24)
    rows[:ne, ROW_HX : ROW_HX + 12] = hx.reshape(ne, 12)
    rows[:ne, ROW_VOL0] = vol0
    rows[:ne, ROW_KHG] = k_hg
    rows[:, [ROW_CBAR, ROW_CBAR + 1, ROW_CBAR + 2]] = 1.0
    rows[:, [ROW_FPREV, ROW_FPREV + 4, ROW_FPREV + 8]] = 1.0
    rows[:, ROW_SOFTENING] = 1.0
    blocks = np.zeros((n_blocks, N_ROWS, ROW_STRIDE))
    blocks[:, :, :LANES] = rows.reshape(n_blocks, LANES, N_ROWS).transpose(0, 2, 1)
    return blocks.ravel()


# Rows of a block of the Prony series' array (its second and third branches, linear; the first
# branch's state stays in the element array): their overstresses and first Piola-Kirchhoff
# stress between steps, and their work of the pass. A second array in a lane loop costs the
# loop its vectorisation (LLVM will not check this many rows for aliasing), so only the
# series' own pass reads it: the default skin's passes are those of one array.
SERIES_ROW_H2 = 0  # 6 rows: h of the second branch, 00 11 22 01 12 02
SERIES_ROW_H3 = 6  # 6 rows: h of the third branch
SERIES_ROW_PV = 12  # 9 rows: the two branches' P of the previous step, row-major
SERIES_ROW_WORK = 21  # V0 times their work over the step that just ended (scratch)
SERIES_ROWS = 22
SERIES_BLOCK = SERIES_ROWS * ROW_STRIDE


def series_array(n_elements: int, active: bool) -> np.ndarray:
    """The Prony series' state at rest (no overstress): blocks of LANES elements like the
    element array's, or an empty array when the skin has no second or third branch."""
    n_blocks = -(-n_elements // LANES) if active else 0
    return np.zeros(n_blocks * SERIES_BLOCK)


def with_hourglass_stiffness(
    elem: np.ndarray, k_hg: np.ndarray, preconditioning_pa: float = 0.0
) -> np.ndarray:
    """A copy of the element array ``elem`` with the hourglass stiffness ``k_hg`` (ne,) and the
    stress softening's largest isochoric energy density so far ``preconditioning_pa``."""
    out = elem.copy()
    blocks = out.reshape(-1, N_ROWS, ROW_STRIDE)
    khg = np.zeros(blocks.shape[0] * LANES)
    khg[: k_hg.shape[0]] = k_hg
    blocks[:, ROW_KHG, :LANES] = khg.reshape(-1, LANES)
    blocks[:, ROW_MULLINS_MAX, :LANES] = preconditioning_pa
    return out


@nb.njit(cache=True, inline="always")
def _row3(b: np.ndarray, i: int, first: int) -> tuple[float, float, float]:
    """Lane i of rows first, first + 1, first + 2 of a block (a node's x or Bbar)."""
    s = ROW_STRIDE
    return b[first * s + i], b[(first + 1) * s + i], b[(first + 2) * s + i]


@nb.njit(cache=True, inline="always")
def _row9(b: np.ndarray, i: int, first: int) -> tuple:
    """Lane i of the nine rows from first on (a 3x3 tensor, row-major)."""
    s = ROW_STRIDE
    r = first * s + i
    return (
        b[r], b[r + s], b[r + 2 * s], b[r + 3 * s], b[r + 4 * s], b[r + 5 * s],
        b[r + 6 * s], b[r + 7 * s], b[r + 8 * s],
    )  # fmt: skip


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
    b0, b1, b2 = _row3(b, i, ROW_BBAR + 3 * a)
    row = (ROW_FORCE + 3 * a) * s + i
    b[row] = p[0] * b0 + p[1] * b1 + p[2] * b2 + (h0 * q[0] + h1 * q[3] + h2 * q[6] + h3 * q[9])
    b[row + s] = (
        p[3] * b0 + p[4] * b1 + p[5] * b2 + (h0 * q[1] + h1 * q[4] + h2 * q[7] + h3 * q[10])
    )
    b[row + 2 * s] = (
        p[6] * b0 + p[7] * b1 + p[8] * b2 + (h0 * q[2] + h1 * q[5] + h2 * q[8] + h3 * q[11])
    )


@nb.njit(cache=True, inline="always")
def _inverse(g: tuple, js: float) -> tuple:
    """F^-1 (row-major) by cofactors, with js = J (1 for an inverted element)."""
    f00, f01, f02, f10, f11, f12, f20, f21, f22 = g
    inv_j = 1.0 / js
    return (
        (f11 * f22 - f12 * f21) * inv_j,
        (f02 * f21 - f01 * f22) * inv_j,
        (f01 * f12 - f02 * f11) * inv_j,
        (f12 * f20 - f10 * f22) * inv_j,
        (f00 * f22 - f02 * f20) * inv_j,
        (f02 * f10 - f00 * f12) * inv_j,
        (f10 * f21 - f11 * f20) * inv_j,
        (f01 * f20 - f00 * f21) * inv_j,
        (f00 * f11 - f01 * f10) * inv_j,
    )


@nb.njit(cache=True, inline="always")
def _branch_work(b: np.ndarray, i: int, k: int, pv: float, grad: float) -> float:
    """Component k of (P_v(t_n-1) + P_v(t_n)) : (F(t_n) - F(t_n-1)); stores P_v and F of t_n."""
    kp = (ROW_PV + k) * ROW_STRIDE + i
    kf = (ROW_FPREV + k) * ROW_STRIDE + i
    work = (b[kp] + pv) * (grad - b[kf])
    b[kp] = pv
    b[kf] = grad
    return work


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


@intrinsic
def _float_bits(typingctx, x):  # noqa: ANN001, ANN202 (numba's intrinsic protocol)
    """The IEEE bits of a float64 as an int64 (an LLVM bitcast, which vectorises)."""
    if x != types.float64:
        return None

    def codegen(context, builder, signature, args):  # noqa: ANN001, ANN202
        return builder.bitcast(args[0], ir.IntType(64))

    return types.int64(types.float64), codegen


@intrinsic
def _bits_float(typingctx, n):  # noqa: ANN001, ANN202
    """The float64 of the IEEE bits n (int64)."""
    if n != types.int64:
        return None

    def codegen(context, builder, signature, args):  # noqa: ANN001, ANN202
        return builder.bitcast(args[0], ir.DoubleType())

    return types.float64(types.int64), codegen


LN2_HI = 6.93147180369123816490e-01
"""ln 2 to 32 bits (Cody-Waite split: k LN2_HI is exact for |k| < 2^20)."""
LN2_LO = 1.90821492927058770002e-10
"""ln 2 - LN2_HI."""
MANTISSA_MASK = (1 << 52) - 1
EXPONENT_ONE = 1023 << 52


@nb.njit(cache=True, inline="always")
def vector_log(y: float) -> float:
    """ln y for a normal y > 0, with no library call, so that a lane loop calling it vectorises:
    y = 2^e m with m in [sqrt(1/2), sqrt(2)), ln m = 2 atanh(s), s = (m - 1) / (m + 1), by its
    series to s^23 (|s| <= 0.172: truncation below 1e-17). Within 2 ulp of ``math.log``."""
    bits = _float_bits(y)
    m = _bits_float((bits & MANTISSA_MASK) | EXPONENT_ONE)
    e = float((bits >> 52) - 1023)
    big = m > 1.4142135623730951
    m = 0.5 * m if big else m
    e = e + 1.0 if big else e
    s = (m - 1.0) / (m + 1.0)
    z = s * s
    series = 1.0 / 21.0 + z * (1.0 / 23.0)
    series = 1.0 / 19.0 + z * series
    series = 1.0 / 17.0 + z * series
    series = 1.0 / 15.0 + z * series
    series = 1.0 / 13.0 + z * series
    series = 1.0 / 11.0 + z * series
    series = 1.0 / 9.0 + z * series
    series = 1.0 / 7.0 + z * series
    series = 1.0 / 5.0 + z * series
    series = 1.0 / 3.0 + z * series
    return e * LN2_HI + (e * LN2_LO + 2.0 * s * (1.0 + z * series))


@nb.njit(cache=True, inline="always")
def vector_exp(x: float) -> float:
    """e^x for |x| <= 700 (clamped there), with no library call: x = k ln 2 + r with |r| <=
    ln 2 / 2, e^r by its Taylor series to r^13 (truncation below 2e-16), times 2^k built from
    its bits. Within 2 ulp of ``math.exp``."""
    x = min(max(x, -700.0), 700.0)
    k = math.floor(x * 1.4426950408889634 + 0.5)
    kf = float(k)
    r = (x - kf * LN2_HI) - kf * LN2_LO
    p = 1.0 / 479001600.0 + r * (1.0 / 6227020800.0)
    p = 1.0 / 39916800.0 + r * p
    p = 1.0 / 3628800.0 + r * p
    p = 1.0 / 362880.0 + r * p
    p = 1.0 / 40320.0 + r * p
    p = 1.0 / 5040.0 + r * p
    p = 1.0 / 720.0 + r * p
    p = 1.0 / 120.0 + r * p
    p = 1.0 / 24.0 + r * p
    p = 1.0 / 6.0 + r * p
    p = 0.5 + r * p
    p = 1.0 + r * (1.0 + r * p)
    return p * _bits_float((k + 1023) << 52)


@nb.njit(cache=True, inline="always")
def _power_law_decay(b: np.ndarray, flow_exponent: float, dt_over_tau: float) -> None:
    """exp(-dt/tau) and exp(-dt/2tau) of every lane, with the power-law relaxation time of the
    previous step's overstress: dt / tau(|h|) = (dt / tau0) (|h| / S_ref)^(m - 1). (A loop of
    its own: it is long, with long dependency chains; with math.exp and math.log it took 40 us
    of a 250 us pass.)"""
    s = ROW_STRIDE
    scale2 = 1.0 / (FLOW_REFERENCE_STRESS_PA * FLOW_REFERENCE_STRESS_PA)
    half_m1 = 0.5 * (flow_exponent - 1.0)
    for i in range(LANES):
        s2 = 0.0
        for k in range(6):
            h = b[(ROW_OVERSTRESS + k) * s + i]
            s2 += h * h if k < 3 else 2.0 * h * h
        loaded = s2 > 0.0
        rate = dt_over_tau * vector_exp(half_m1 * vector_log(s2 * scale2 if loaded else 1.0))
        e_decay = vector_exp(-rate) if loaded else 1.0
        b[ROW_DECAY * s + i] = e_decay
        b[ROW_HALF_DECAY * s + i] = math.sqrt(e_decay)


ERF_P = 0.3275911
ERF_A = (0.254829592, -0.284496736, 1.421413741, -1.453152027, 1.061405429)
"""Abramowitz and Stegun 7.1.26: erf x = 1 - t (a1 + t (a2 + ... + t a5)) exp(-x^2),
t = 1 / (1 + p x), for x >= 0 with an error below 1.5e-7."""

INV_SQRT_PI = 0.5641895835477563


@nb.njit(cache=True, inline="always")
def erf_and_gauss(x: float) -> tuple[float, float]:
    """(erf x, exp(-x^2)) for x >= 0 with no library call (the lane loop vectorises); erf to
    1.5e-7 (Abramowitz and Stegun 7.1.26) and exactly 0 at x = 0, exp(-x^2) to 2 ulp
    (:func:`vector_exp`)."""
    gauss = vector_exp(-x * x)
    t = 1.0 / (1.0 + ERF_P * x)
    a1, a2, a3, a4, a5 = ERF_A
    poly = t * (a1 + t * (a2 + t * (a3 + t * (a4 + t * a5))))
    return (1.0 - poly * gauss if x > 0.0 else 0.0), gauss


@nb.njit(cache=True, inline="always")
def _mullins_pass(b: np.ndarray, bulk: float, damage: float, energy_pa: float) -> None:
    """Ogden-Roxburgh stress softening of every lane, before the branches add their stress:
    eta = 1 - d erf((W_max - W0) / m), with W0 the elastic network's isochoric energy density
    and W_max the largest so far (ROW_MULLINS_MAX, updated here), into ROW_SOFTENING (the
    branches' passes scale their stress by it); the elastic isochoric Kirchhoff stress times
    eta; ROW_ENERGY becomes V0 times the pseudo-energy W0 + d m (z erf z - (1 - exp(-z^2)) /
    sqrt(pi)) + the volumetric energy, z = (W_max - W0) / m, whose gradient at fixed W_max is
    the softened stress (the softening's dissipation is the part that never comes back)."""
    s = ROW_STRIDE
    inv_m = 1.0 / energy_pa
    dm = damage * energy_pa
    for i in range(LANES):
        v0 = b[ROW_VOL0 * s + i]
        jac = b[ROW_JAC * s + i]
        okf = 1.0 if jac > 0.0 and v0 > 0.0 else 0.0
        total = b[ROW_ENERGY * s + i]
        w_iso = okf * (total / (v0 if v0 > 0.0 else 1.0) - 0.5 * bulk * (jac - 1.0) ** 2)
        w_max = max(b[ROW_MULLINS_MAX * s + i], w_iso)
        b[ROW_MULLINS_MAX * s + i] = w_max
        z = (w_max - w_iso) * inv_m
        erf_z, gauss = erf_and_gauss(z)
        soft = damage * erf_z  # 1 - eta: exactly 0 on the primary curve (z = 0)
        b[ROW_SOFTENING * s + i] = 1.0 - soft
        t = ROW_TAU * s + i
        mean = (b[t] + b[t + s] + b[t + 2 * s]) * (1.0 / 3.0)
        b[t] -= soft * (b[t] - mean)
        b[t + s] -= soft * (b[t + s] - mean)
        b[t + 2 * s] -= soft * (b[t + 2 * s] - mean)
        b[t + 3 * s] -= soft * b[t + 3 * s]
        b[t + 4 * s] -= soft * b[t + 4 * s]
        b[t + 5 * s] -= soft * b[t + 5 * s]
        b[ROW_ENERGY * s + i] = total + okf * v0 * dm * (
            z * erf_z - (1.0 - gauss) * INV_SQRT_PI
        )


@nb.njit(cache=True, inline="always")
def _isochoric_cauchy_green(g: tuple, j23: float) -> tuple:
    """Cbar = J^-2/3 F^T F of F (row-major) and j23 = J^-2/3: 00 11 22 01 12 02."""
    f00, f01, f02, f10, f11, f12, f20, f21, f22 = g
    return (
        j23 * (f00 * f00 + f10 * f10 + f20 * f20),
        j23 * (f01 * f01 + f11 * f11 + f21 * f21),
        j23 * (f02 * f02 + f12 * f12 + f22 * f22),
        j23 * (f00 * f01 + f10 * f11 + f20 * f21),
        j23 * (f01 * f02 + f11 * f12 + f21 * f22),
        j23 * (f00 * f02 + f10 * f12 + f20 * f22),
    )


@nb.njit(cache=True, inline="always")
def _add_pushed_forward(
    b: np.ndarray, i: int, g: tuple, h00: float, h11: float, h22: float, h01: float, h12: float,
    h02: float,
) -> tuple:
    """A branch's Kirchhoff stress eta dev(F h F^T) of its overstress h, with the stress
    softening's factor eta (ROW_SOFTENING, 1 without softening), added to lane i's ROW_TAU;
    returns it (00 11 22 01 12 02)."""
    s = ROW_STRIDE
    f00, f01, f02, f10, f11, f12, f20, f21, f22 = g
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
    eta = b[ROW_SOFTENING * s + i]
    tr = (v00 + v11 + v22) / 3.0
    v00 = eta * (v00 - tr)
    v11 = eta * (v11 - tr)
    v22 = eta * (v22 - tr)
    v01 *= eta
    v12 *= eta
    v02 *= eta
    t = ROW_TAU * s + i
    b[t] += v00
    b[t + s] += v11
    b[t + 2 * s] += v22
    b[t + 3 * s] += v01
    b[t + 4 * s] += v12
    b[t + 5 * s] += v02
    return v00, v11, v22, v01, v12, v02


@nb.njit(cache=True, inline="always")
def _first_piola(
    v00: float, v11: float, v22: float, v01: float, v12: float, v02: float, inv: tuple
) -> tuple:
    """P = tau F^-T (row-major) of a symmetric Kirchhoff stress tau and F^-1 (row-major)."""
    i00, i01, i02, i10, i11, i12, i20, i21, i22 = inv
    return (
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


@nb.njit(cache=True, inline="always")
def _series_update(
    b: np.ndarray, p: np.ndarray, i: int, k: int, c_k: float, g2: float, e2: float, eh2: float,
    g3: float, e3: float, eh3: float,
) -> float:
    """Component k of the second and third branches' overstress updated from Cbar's change
    (``c_k`` now, ROW_CBAR before); returns their sum."""
    s = ROW_STRIDE
    dc = c_k - b[(ROW_CBAR + k) * s + i]
    r2 = (SERIES_ROW_H2 + k) * s + i
    r3 = (SERIES_ROW_H3 + k) * s + i
    h2 = e2 * p[r2] + eh2 * g2 * dc
    h3 = e3 * p[r3] + eh3 * g3 * dc
    p[r2] = h2
    p[r3] = h3
    return h2 + h3


@nb.njit(cache=True, inline="always")
def _series_work(b: np.ndarray, p: np.ndarray, i: int, k: int, pv: float, grad: float) -> float:
    """Component k of (P(t_n-1) + P(t_n)) : (F(t_n) - F(t_n-1)) of the two branches; stores
    their P of t_n (the first branch's pass stores F)."""
    kp = (SERIES_ROW_PV + k) * ROW_STRIDE + i
    work = (p[kp] + pv) * (grad - b[(ROW_FPREV + k) * ROW_STRIDE + i])
    p[kp] = pv
    return work


@nb.njit(cache=True, inline="always")
def _series_pass(
    b: np.ndarray, p: np.ndarray, g2: float, e2: float, eh2: float, g3: float, e3: float,
    eh3: float,
) -> None:
    """The Prony series' second and third branches of every lane (block ``p`` of the series'
    array): Simo's recursive update of each from the change of Cbar since the last step, their
    Kirchhoff stress dev(F (h2 + h3) F^T) added to ROW_TAU, and V0 times their work over the
    step that just ended (as the first branch's, trapezoidal in the stress) in SERIES_ROW_WORK.
    It runs before the first branch's pass, which then overwrites ROW_CBAR and ROW_FPREV with
    this step's values (it runs also when G1 is 0)."""
    s = ROW_STRIDE
    for i in range(LANES):
        g = _row9(b, i, ROW_GRAD)
        f00, f01, f02, f10, f11, f12, f20, f21, f22 = g
        jac = b[ROW_JAC * s + i]
        ok = jac > 0.0
        inv = _inverse(g, jac if ok else 1.0)
        v0 = b[ROW_VOL0 * s + i] * (1.0 if ok else 0.0)
        y = b[ROW_CUBE_ROOT * s + i]
        j23 = y * y
        c = _isochoric_cauchy_green(g, j23)
        h00 = _series_update(b, p, i, 0, c[0], g2, e2, eh2, g3, e3, eh3)
        h11 = _series_update(b, p, i, 1, c[1], g2, e2, eh2, g3, e3, eh3)
        h22 = _series_update(b, p, i, 2, c[2], g2, e2, eh2, g3, e3, eh3)
        h01 = _series_update(b, p, i, 3, c[3], g2, e2, eh2, g3, e3, eh3)
        h12 = _series_update(b, p, i, 4, c[4], g2, e2, eh2, g3, e3, eh3)
        h02 = _series_update(b, p, i, 5, c[5], g2, e2, eh2, g3, e3, eh3)
        v00, v11, v22, v01, v12, v02 = _add_pushed_forward(b, i, g, h00, h11, h22, h01, h12, h02)
        # P = tau F^-T and its work against the change of F since the last step
        pv = _first_piola(v00, v11, v22, v01, v12, v02, inv)
        work = (
            _series_work(b, p, i, 0, pv[0], f00) + _series_work(b, p, i, 1, pv[1], f01)
            + _series_work(b, p, i, 2, pv[2], f02) + _series_work(b, p, i, 3, pv[3], f10)
            + _series_work(b, p, i, 4, pv[4], f11) + _series_work(b, p, i, 5, pv[5], f12)
            + _series_work(b, p, i, 6, pv[6], f20) + _series_work(b, p, i, 7, pv[7], f21)
            + _series_work(b, p, i, 8, pv[8], f22)
        )  # fmt: skip
        p[SERIES_ROW_WORK * s + i] = 0.5 * v0 * work


@nb.njit(cache=True, inline="always")
def _viscous_pass(
    b: np.ndarray, g_relax: float, decay: float, half_decay: float, power_law: bool
) -> None:
    """The viscoelastic branch of every lane: update its overstress, add its Kirchhoff stress
    to ROW_TAU and store V0 times its work over the step that just ended in ROW_VISCOUS."""
    s = ROW_STRIDE
    for i in range(LANES):
        g = _row9(b, i, ROW_GRAD)
        f00, f01, f02, f10, f11, f12, f20, f21, f22 = g
        jac = b[ROW_JAC * s + i]
        ok = jac > 0.0
        js = jac if ok else 1.0
        okf = 1.0 if ok else 0.0
        inv = _inverse(g, js)
        v0 = b[ROW_VOL0 * s + i] * okf
        # isochoric right Cauchy-Green tensor Cbar = J^-2/3 F^T F
        y = b[ROW_CUBE_ROOT * s + i]
        j23 = y * y
        c00, c11, c22, c01_, c12_, c02_ = _isochoric_cauchy_green(g, j23)
        # Simo's recursive convolution: h <- exp(-dt/tau) h + exp(-dt/2tau) G1 dCbar
        e_decay = b[ROW_DECAY * s + i] if power_law else decay
        e_half = b[ROW_HALF_DECAY * s + i] if power_law else half_decay
        hg = e_half * g_relax
        o = ROW_OVERSTRESS * s + i
        cb = ROW_CBAR * s + i
        h00 = e_decay * b[o] + hg * (c00 - b[cb])
        h11 = e_decay * b[o + s] + hg * (c11 - b[cb + s])
        h22 = e_decay * b[o + 2 * s] + hg * (c22 - b[cb + 2 * s])
        h01 = e_decay * b[o + 3 * s] + hg * (c01_ - b[cb + 3 * s])
        h12 = e_decay * b[o + 4 * s] + hg * (c12_ - b[cb + 4 * s])
        h02 = e_decay * b[o + 5 * s] + hg * (c02_ - b[cb + 5 * s])
        b[o] = h00
        b[o + s] = h11
        b[o + 2 * s] = h22
        b[o + 3 * s] = h01
        b[o + 4 * s] = h12
        b[o + 5 * s] = h02
        b[cb] = c00
        b[cb + s] = c11
        b[cb + 2 * s] = c22
        b[cb + 3 * s] = c01_
        b[cb + 4 * s] = c12_
        b[cb + 5 * s] = c02_
        # push forward: tau_v = dev(F h F^T)
        v00, v11, v22, v01, v12, v02 = _add_pushed_forward(b, i, g, h00, h11, h22, h01, h12, h02)
        # work of the branch over the step that just ended, trapezoidal in the stress:
        # V0 (P_v(t_n-1) + P_v(t_n)) / 2 : (F(t_n) - F(t_n-1)), with P_v = tau_v F^-T
        pv = _first_piola(v00, v11, v22, v01, v12, v02, inv)
        viscous = (
            _branch_work(b, i, 0, pv[0], f00) + _branch_work(b, i, 1, pv[1], f01)
            + _branch_work(b, i, 2, pv[2], f02) + _branch_work(b, i, 3, pv[3], f10)
            + _branch_work(b, i, 4, pv[4], f11) + _branch_work(b, i, 5, pv[5], f12)
            + _branch_work(b, i, 6, pv[6], f20) + _branch_work(b, i, 7, pv[7], f21)
            + _branch_work(b, i, 8, pv[8], f22)
        )  # fmt: skip
        b[ROW_VISCOUS * s + i] = 0.5 * v0 * viscous


@nb.njit(cache=True, inline="always")
def _force_pass(b: np.ndarray) -> None:
    """The nodal forces of every lane from its stress and hourglass displacements, and the
    hourglass energy."""
    s = ROW_STRIDE
    for i in range(LANES):
        g = _row9(b, i, ROW_GRAD)
        jac = b[ROW_JAC * s + i]
        ok = jac > 0.0
        js = jac if ok else 1.0
        okf = 1.0 if ok else 0.0
        i00, i01, i02, i10, i11, i12, i20, i21, i22 = _inverse(g, js)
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
    series_state: np.ndarray,
    g2: float,
    dt_over_tau2: float,
    g3: float,
    dt_over_tau3: float,
    mullins_damage: float,
    mullins_energy_pa: float,
    f: np.ndarray,
) -> tuple[float, float, float, float]:
    """Add the internal forces of every element to ``f`` (which the caller zeroes).

    ``elem`` is the elements' array (:func:`element_array`, kept between steps: it carries the
    branch's state). Per block of LANES elements: gather the node positions into ``elem``
    (scalar); loops over the lanes with no data-dependent control flow, which LLVM vectorises:
    the deformation gradient and the elastic stress, the power-law decay (its own ln and exp,
    :func:`vector_log`, :func:`vector_exp`), the viscoelastic branch, the nodal forces (the
    hourglass part from the base vectors and hx, never gamma); scatter the element forces
    (scalar).
    Separate loops rather than one: the long body of one loop left the core idle on its
    dependency chains, and its many rows missed the L1 cache (measured 10-12 % slower). The
    energies are summed in element order.

    The viscoelastic branch (shear modulus ``g_relax``, ``decay = exp(-dt/tau)``, ``half_decay =
    exp(-dt/2tau)``) updates its overstress (second Piola-Kirchhoff, ROW_OVERSTRESS) from the
    change of the isochoric right Cauchy-Green tensor since the last step (ROW_CBAR). With
    ``flow_exponent`` m != 1 the relaxation time depends on the overstress (power-law flow, see
    :mod:`headform.material`): the decay is then computed per element from ``dt_over_tau = dt /
    tau0`` and the overstress of the previous step. ROW_PV and ROW_FPREV keep the branch's
    first Piola-Kirchhoff stress and the deformation gradient of the previous step, so that the
    branch's work over the step that just ended is exact to second order. ``series_state``
    (:func:`series_array`) carries a Prony series' second and third branches (linear, shear
    moduli ``g2``, ``g3``, ``dt_over_tau2 = dt / tau2``, ``dt_over_tau3``), in parallel with the
    first: empty when the skin has none. ``mullins_damage`` d > 0 softens the isochoric stress,
    the elastic network's and the branches' (Ogden-Roxburgh, energy scale ``mullins_energy_pa``
    m, :func:`_mullins_pass`; 0 = none).
    Returns (strain
    energy J, hourglass energy J, that work J, smallest element J). A non-positive smallest J
    means an inverted element (its forces are left out); the caller stops the run.
    """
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
            _mullins_pass(b, bulk, mullins_damage, mullins_energy_pa)
        if visc:
            if power_law:
                _power_law_decay(b, flow_exponent, dt_over_tau)
            if series:
                p = series_state[blk * SERIES_BLOCK : (blk + 1) * SERIES_BLOCK]
                _series_pass(b, p, g2, e2, eh2, g3, e3, eh3)
            _viscous_pass(b, g_relax, decay, half_decay, power_law)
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
