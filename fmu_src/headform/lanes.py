"""The element array's layout and the lane accessors its passes share.

The element kernel (:mod:`headform.element`) keeps every per-element quantity as a contiguous
row of a block of LANES elements, all blocks in one flat array: the mesh's reference quantities
(read-only), each skin law's state between steps and the kernel's per-pass scratch. Every access
of a vector loop is then a constant offset from one base, so LLVM needs no run-time alias
checks (which it will not emit for this many rows) and vectorises the loops over the lanes.

This module owns the rows every pass shares (geometry, positions, F, J, the Kirchhoff stress,
the energies, the nodal forces) and places each law's rows (the relaxation branch's in
:mod:`headform.law_branch`, the stress softening's in :mod:`headform.law_softening`), which
name them; a law with state of its own adds its block here. The Prony series' second and third
branches live in an array of their own (:mod:`headform.law_series`).
"""

from __future__ import annotations

import numba as nb
import numpy as np

LANES = 64
"""Elements per block of the element array: the force kernel's vector loops run over the lanes
of a block, where every quantity is a contiguous row of LANES values."""

ROW_STRIDE = LANES + 8
"""Distance of two rows of a block (doubles). Not a power of two: rows 512 bytes apart fall into
the same 8 of the 64 sets of the L1 cache (with 512-byte rows the one-loop kernel's lane loop
took 10-25 % longer, measured on a loaded machine)."""

# the shared rows; a law's block is named by its module
ROW_BBAR = 0  # 24 rows: Bbar_a,i at 3 a + i
ROW_HX = 24  # 12 rows: hx_k,i at 3 k + i
ROW_VOL0 = 36
ROW_KHG = 37  # hourglass stiffness
BRANCH_STATE_ROWS = 38  # 30 rows: the relaxation branch's state between steps
ROW_X = 68  # 24 rows: node positions x_a,i at 3 a + i (scratch of one pass from here on)
ROW_GRAD = 92  # 9 rows: F, row-major
ROW_TAU = 101  # 6 rows: Kirchhoff stress 00 11 22 01 12 02 (elastic, then plus the branches')
ROW_JAC = 107
ROW_ENERGY = 108  # V0 times the strain energy density
ROW_HOURGLASS = 109
BRANCH_PASS_ROWS = 110  # 3 rows: the relaxation branch's values of one pass
ROW_CUBE_ROOT = 113  # J^-1/3
ROW_FORCE = 114  # 24 rows: element nodal forces at 3 a + i
SOFTENING_ROWS = 138  # 2 rows: the stress softening's state and factor
N_ROWS = 140
BLOCK = N_ROWS * ROW_STRIDE
"""Doubles per block."""

SHARED_ROWS = {
    "bbar": range(ROW_BBAR, ROW_BBAR + 24),
    "hx": range(ROW_HX, ROW_HX + 12),
    "vol0": range(ROW_VOL0, ROW_VOL0 + 1),
    "khg": range(ROW_KHG, ROW_KHG + 1),
    "x": range(ROW_X, ROW_X + 24),
    "grad": range(ROW_GRAD, ROW_GRAD + 9),
    "tau": range(ROW_TAU, ROW_TAU + 6),
    "jac": range(ROW_JAC, ROW_JAC + 1),
    "energy": range(ROW_ENERGY, ROW_ENERGY + 1),
    "hourglass": range(ROW_HOURGLASS, ROW_HOURGLASS + 1),
    "cube_root": range(ROW_CUBE_ROOT, ROW_CUBE_ROOT + 1),
    "force": range(ROW_FORCE, ROW_FORCE + 24),
}
"""The shared rows by name (the layout's test checks that they and the laws' rows tile the
block)."""


def rows_view(elem: np.ndarray) -> np.ndarray:
    """The element array ``elem`` as (blocks, N_ROWS, ROW_STRIDE), a view."""
    return elem.reshape(-1, N_ROWS, ROW_STRIDE)


@nb.njit(cache=True, inline="always")
def row3(b: np.ndarray, i: int, first: int) -> tuple[float, float, float]:
    """Lane i of rows first, first + 1, first + 2 of a block (a node's x or Bbar)."""
    s = ROW_STRIDE
    return b[first * s + i], b[(first + 1) * s + i], b[(first + 2) * s + i]


@nb.njit(cache=True, inline="always")
def row9(b: np.ndarray, i: int, first: int) -> tuple:
    """Lane i of the nine rows from first on (a 3x3 tensor, row-major)."""
    s = ROW_STRIDE
    r = first * s + i
    return (
        b[r], b[r + s], b[r + 2 * s], b[r + 3 * s], b[r + 4 * s], b[r + 5 * s],
        b[r + 6 * s], b[r + 7 * s], b[r + 8 * s],
    )  # fmt: skip


@nb.njit(cache=True, inline="always")
def inverse(g: tuple, js: float) -> tuple:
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
def isochoric_cauchy_green(g: tuple, j23: float) -> tuple:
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
def first_piola(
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
