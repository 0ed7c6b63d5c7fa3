"""Stress softening of the skin (the Mullins effect): Ogden and Roxburgh's pseudo-elastic law.

The physics is in :mod:`headform.material`: with W0 the elastic network's isochoric energy
density and W_max its largest value so far, the isochoric stress (the elastic network's and the
branches') is multiplied by eta = 1 - d erf((W_max - W0) / m) (``skin_mullins_damage`` d,
``skin_mullins_energy_pa`` m); the energy density is the pseudo-energy, an exact potential of
the softened stress at fixed W_max.

This module owns its two rows of the element array (:mod:`headform.lanes`): W_max, part of the
state, and eta of the pass, which the branches' passes read (exactly 1 without softening).
"""

from __future__ import annotations

from typing import NamedTuple

import numba as nb
import numpy as np

from headform.lanes import (
    LANES,
    ROW_ENERGY,
    ROW_JAC,
    ROW_STRIDE,
    ROW_TAU,
    ROW_VOL0,
    SOFTENING_ROWS,
    rows_view,
)
from headform.params import HeadformParams
from headform.vector_math import erf_and_gauss

ROW_MULLINS_MAX = SOFTENING_ROWS  # the largest isochoric energy density so far
ROW_SOFTENING = SOFTENING_ROWS + 1  # the factor eta of this pass (1 without softening)
STATE_ROWS = range(SOFTENING_ROWS, SOFTENING_ROWS + 2)
INV_SQRT_PI = 0.5641895835477563


class SofteningConstants(NamedTuple):
    """The softening's constants as the kernel takes them: damage d (0 = none) and energy
    scale m (J/m^3)."""

    damage: float
    energy_pa: float


def constants_of(p: HeadformParams) -> SofteningConstants:
    """The softening's kernel constants of the headform ``p``."""
    return SofteningConstants(p.skin_mullins_damage, p.skin_mullins_energy_pa)


def set_rest_state(rows: np.ndarray) -> None:
    """A virgin skin in ``rows`` (elements, N_ROWS): W_max 0, eta 1."""
    rows[:, ROW_MULLINS_MAX] = 0.0
    rows[:, ROW_SOFTENING] = 1.0


def precondition(elem: np.ndarray, preconditioning_pa: float) -> None:
    """A uniformly conditioned skin: W_max = ``preconditioning_pa`` in every lane of the
    element array ``elem`` (in place)."""
    rows_view(elem)[:, ROW_MULLINS_MAX, :LANES] = preconditioning_pa


@nb.njit(cache=True, inline="always")
def softening_pass(b: np.ndarray, bulk: float, damage: float, energy_pa: float) -> None:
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
