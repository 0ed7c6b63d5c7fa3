"""The Prony series' second and third branches of the skin (linear Maxwell branches).

Two branches in parallel with the first (:mod:`headform.law_branch`), each Simo's recursive
update h <- exp(-dt/tau_k) h + exp(-dt/2tau_k) G_k dCbar with its Kirchhoff stress
eta dev(F h F^T) (``skin_relaxation_modulus_2_pa``, ``skin_relaxation_time_2_s``, and the
third's). Their state lives in an array of its own, blocked like the element array, so that the
default skin's passes read one array; their pass runs before the first branch's, which then
stores this step's Cbar and F.
"""

from __future__ import annotations

from typing import NamedTuple

import numba as nb
import numpy as np

from headform.lanes import (
    LANES,
    ROW_CUBE_ROOT,
    ROW_GRAD,
    ROW_JAC,
    ROW_STRIDE,
    ROW_VOL0,
    first_piola,
    inverse,
    isochoric_cauchy_green,
    row9,
)
from headform.law_branch import ROW_CBAR, ROW_FPREV, add_pushed_forward
from headform.params import HeadformParams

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


class SeriesConstants(NamedTuple):
    """The series' constants as the kernel takes them: G2 (Pa), dt / tau2, G3, dt / tau3."""

    modulus_2_pa: float
    dt_over_tau2: float
    modulus_3_pa: float
    dt_over_tau3: float


def constants_of(p: HeadformParams, dt_s: float) -> SeriesConstants:
    """The series' kernel constants of the headform ``p`` at the step ``dt_s``."""
    return SeriesConstants(
        p.skin_relaxation_modulus_2_pa, dt_s / p.skin_relaxation_time_2_s,
        p.skin_relaxation_modulus_3_pa, dt_s / p.skin_relaxation_time_3_s,
    )  # fmt: skip


def is_active(p: HeadformParams) -> bool:
    """Whether the headform ``p`` has a second or third branch."""
    return p.skin_relaxation_modulus_2_pa > 0.0 or p.skin_relaxation_modulus_3_pa > 0.0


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
def series_pass(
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
        g = row9(b, i, ROW_GRAD)
        f00, f01, f02, f10, f11, f12, f20, f21, f22 = g
        jac = b[ROW_JAC * s + i]
        ok = jac > 0.0
        inv = inverse(g, jac if ok else 1.0)
        v0 = b[ROW_VOL0 * s + i] * (1.0 if ok else 0.0)
        y = b[ROW_CUBE_ROOT * s + i]
        j23 = y * y
        c = isochoric_cauchy_green(g, j23)
        h00 = _series_update(b, p, i, 0, c[0], g2, e2, eh2, g3, e3, eh3)
        h11 = _series_update(b, p, i, 1, c[1], g2, e2, eh2, g3, e3, eh3)
        h22 = _series_update(b, p, i, 2, c[2], g2, e2, eh2, g3, e3, eh3)
        h01 = _series_update(b, p, i, 3, c[3], g2, e2, eh2, g3, e3, eh3)
        h12 = _series_update(b, p, i, 4, c[4], g2, e2, eh2, g3, e3, eh3)
        h02 = _series_update(b, p, i, 5, c[5], g2, e2, eh2, g3, e3, eh3)
        v00, v11, v22, v01, v12, v02 = add_pushed_forward(b, i, g, h00, h11, h22, h01, h12, h02)
        # P = tau F^-T and its work against the change of F since the last step
        pv = first_piola(v00, v11, v22, v01, v12, v02, inv)
        work = (
            _series_work(b, p, i, 0, pv[0], f00) + _series_work(b, p, i, 1, pv[1], f01)
            + _series_work(b, p, i, 2, pv[2], f02) + _series_work(b, p, i, 3, pv[3], f10)
            + _series_work(b, p, i, 4, pv[4], f11) + _series_work(b, p, i, 5, pv[5], f12)
            + _series_work(b, p, i, 6, pv[6], f20) + _series_work(b, p, i, 7, pv[7], f21)
            + _series_work(b, p, i, 8, pv[8], f22)
        )  # fmt: skip
        p[SERIES_ROW_WORK * s + i] = 0.5 * v0 * work
