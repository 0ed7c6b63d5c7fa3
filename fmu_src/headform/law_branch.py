"""The skin's relaxation branch: Simo's finite-strain Maxwell branch, linear or power-law flow.

The physics is in :mod:`headform.material`: shear modulus G1 (``skin_relaxation_modulus_pa``),
relaxation time tau0 (``skin_relaxation_time_s``, at an overstress of S_ref = 1 MPa) and flow
exponent m (``skin_flow_exponent``; 1 = linear, a Prony branch). Its overstress h (second
Piola-Kirchhoff) follows h <- exp(-dt/tau) h + exp(-dt/2tau) G1 dCbar and adds
eta dev(F h F^T) to the Kirchhoff stress (eta: the stress softening's factor, 1 without it).

This module owns the branch's rows of the element array (:mod:`headform.lanes`), its rest state
and its passes over the lanes of a block, which the element kernel calls.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba as nb
import numpy as np

from headform.lanes import (
    BRANCH_PASS_ROWS,
    BRANCH_STATE_ROWS,
    LANES,
    ROW_CUBE_ROOT,
    ROW_GRAD,
    ROW_JAC,
    ROW_STRIDE,
    ROW_TAU,
    ROW_VOL0,
    first_piola,
    inverse,
    isochoric_cauchy_green,
    row9,
)
from headform.law_softening import ROW_SOFTENING
from headform.material import FLOW_REFERENCE_STRESS_PA
from headform.params import HeadformParams
from headform.vector_math import vector_exp, vector_log

# its state between steps
ROW_OVERSTRESS = BRANCH_STATE_ROWS  # 6 rows: h 00 11 22 01 12 02
ROW_CBAR = BRANCH_STATE_ROWS + 6  # 6 rows: Cbar of the previous step, same order
ROW_PV = BRANCH_STATE_ROWS + 12  # 9 rows: the branch's P of the previous step, row-major
ROW_FPREV = BRANCH_STATE_ROWS + 21  # 9 rows: F of the previous step, row-major
STATE_ROWS = range(BRANCH_STATE_ROWS, BRANCH_STATE_ROWS + 30)
# its values of one pass
ROW_VISCOUS = BRANCH_PASS_ROWS  # V0 times its work over the step that just ended
ROW_DECAY = BRANCH_PASS_ROWS + 1  # exp(-dt/tau) of the power-law branch, per element
ROW_HALF_DECAY = BRANCH_PASS_ROWS + 2  # exp(-dt/2tau)
PASS_ROWS = range(BRANCH_PASS_ROWS, BRANCH_PASS_ROWS + 3)


class BranchConstants(NamedTuple):
    """The branch's constants as the kernel takes them: G1 (Pa; 0 = no branch), dt / tau0 of
    the solver's step, the flow exponent m (1 = linear) and a linear branch's decays
    exp(-dt/tau0), exp(-dt/2tau0)."""

    modulus_pa: float
    dt_over_tau: float
    flow_exponent: float
    decay: float
    half_decay: float


def branch_constants(modulus_pa: float, dt_over_tau: float, flow_exponent: float = 1.0) -> (
    BranchConstants
):
    """The kernel constants of a branch of modulus G1, dt / tau0 and exponent m."""
    return BranchConstants(
        modulus_pa, dt_over_tau, flow_exponent,
        math.exp(-dt_over_tau), math.exp(-0.5 * dt_over_tau),
    )  # fmt: skip


def constants_of(p: HeadformParams, dt_s: float) -> BranchConstants:
    """The branch's kernel constants of the headform ``p`` at the step ``dt_s``."""
    return branch_constants(
        p.skin_relaxation_modulus_pa, dt_s / p.skin_relaxation_time_s, p.skin_flow_exponent
    )


def set_rest_state(rows: np.ndarray) -> None:
    """The branch at rest in ``rows`` (elements, N_ROWS): no overstress, Cbar = F = identity."""
    rows[:, ROW_OVERSTRESS : ROW_OVERSTRESS + 6] = 0.0
    rows[:, [ROW_CBAR, ROW_CBAR + 1, ROW_CBAR + 2]] = 1.0
    rows[:, [ROW_FPREV, ROW_FPREV + 4, ROW_FPREV + 8]] = 1.0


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
def power_law_decay(b: np.ndarray, flow_exponent: float, dt_over_tau: float) -> None:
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


@nb.njit(cache=True, inline="always")
def add_pushed_forward(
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
def branch_pass(
    b: np.ndarray, g_relax: float, decay: float, half_decay: float, power_law: bool
) -> None:
    """The viscoelastic branch of every lane: update its overstress, add its Kirchhoff stress
    to ROW_TAU and store V0 times its work over the step that just ended in ROW_VISCOUS."""
    s = ROW_STRIDE
    for i in range(LANES):
        g = row9(b, i, ROW_GRAD)
        f00, f01, f02, f10, f11, f12, f20, f21, f22 = g
        jac = b[ROW_JAC * s + i]
        ok = jac > 0.0
        js = jac if ok else 1.0
        okf = 1.0 if ok else 0.0
        inv = inverse(g, js)
        v0 = b[ROW_VOL0 * s + i] * okf
        # isochoric right Cauchy-Green tensor Cbar = J^-2/3 F^T F
        y = b[ROW_CUBE_ROOT * s + i]
        j23 = y * y
        c00, c11, c22, c01_, c12_, c02_ = isochoric_cauchy_green(g, j23)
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
        v00, v11, v22, v01, v12, v02 = add_pushed_forward(b, i, g, h00, h11, h22, h01, h12, h02)
        # work of the branch over the step that just ended, trapezoidal in the stress:
        # V0 (P_v(t_n-1) + P_v(t_n)) / 2 : (F(t_n) - F(t_n-1)), with P_v = tau_v F^-T
        pv = first_piola(v00, v11, v22, v01, v12, v02, inv)
        viscous = (
            _branch_work(b, i, 0, pv[0], f00) + _branch_work(b, i, 1, pv[1], f01)
            + _branch_work(b, i, 2, pv[2], f02) + _branch_work(b, i, 3, pv[3], f10)
            + _branch_work(b, i, 4, pv[4], f11) + _branch_work(b, i, 5, pv[5], f12)
            + _branch_work(b, i, 6, pv[6], f20) + _branch_work(b, i, 7, pv[7], f21)
            + _branch_work(b, i, 8, pv[8], f22)
        )  # fmt: skip
        b[ROW_VISCOUS * s + i] = 0.5 * v0 * viscous
