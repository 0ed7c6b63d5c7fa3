"""Compressible Mooney-Rivlin vinyl with a finite-strain viscoelastic (Prony) branch.

Strain energy per reference volume (decoupled form, as in LS-DYNA *MAT_MOONEY-RIVLIN_RUBBER and
MADYMO's hyperelastic material with A = C10, B = C01)::

    W = C10 (I1bar - 3) + C01 (I2bar - 3) + K/2 (J - 1)^2

with I1bar, I2bar the invariants of the isochoric left Cauchy-Green tensor
``bbar = J^(-2/3) F F^T``. Kirchhoff stress::

    tau = 2 dev[(C10 + C01 I1bar) bbar - C01 bbar^2] + K J (J - 1) I

Damping and rate dependence come from one viscoelastic branch in parallel (a Maxwell branch in
Simo's 1987 finite-strain form): shear modulus ``G1`` (``skin_relaxation_modulus_pa``) relaxing
with time ``tau``. Its overstress ``h`` (second Piola-Kirchhoff) follows the recursive convolution
``h_n+1 = exp(-dt/tau) h_n + exp(-dt/2tau) G1 (Cbar_n+1 - Cbar_n)`` of the isochoric right
Cauchy-Green tensor and adds ``dev(F h F^T)`` to the Kirchhoff stress.

The branch's dashpot is a power law (the viscous network of the Bergstrom-Boyce model of
elastomers, without its stretch factor): the relaxation time falls with the overstress,

    tau(|h|) = tau0 (S_ref / |h|)^(m - 1),   S_ref = 1 MPa (FLOW_REFERENCE_STRESS_PA)

with ``tau0`` (``skin_relaxation_time_s``) the relaxation time at an overstress of 1 MPa and
``m`` (``skin_flow_exponent``) the stress exponent. The flow rate ``|h| / tau`` grows as
``|h|^m``, so under a steady strain rate the overstress grows only as ``rate^(1/m)``: m = 1 is
the linear (Prony) branch, whose stiffening with rate makes the impact response harden with
speed; m > 1 is the rate-thinning flow of filled rubbers and plasticised PVC. ``tau`` is taken
from the overstress of the previous step (explicit, first order in dt; the dt-halving test
bounds its error). For slow impacts at m = 1 the branch is a Kelvin-Voigt dashpot of viscosity
``eta = G1 tau`` (Pa s); for fast ones an extra instantaneous shear stiffness ``G1``. The seed's
MADYMO "general damping coefficient" (30,000 N s/m) has no material meaning;
``headform/data/README.md`` relates the two through the energy each dissipates in the
certification drop.

Stress softening (the Mullins effect, optional) follows Ogden and Roxburgh (1999, Proc. R. Soc.
Lond. A 455): with W0 the isochoric energy density of the elastic network and W_max its largest
value so far, the isochoric stress (the elastic network's and the branch's) is multiplied by

    eta = 1 - d erf((W_max - W0) / m)

(d = 1/r, ``skin_mullins_damage``; m, ``skin_mullins_energy_pa``), and the energy density is the
pseudo-energy ``W0 + d m (z erf z - (1 - exp(-z^2)) / sqrt(pi))``, z = (W_max - W0) / m, whose
gradient at fixed W_max is the softened stress (:mod:`headform.law_softening`).

The element kernel's passes: this module's :func:`mooney_rivlin_kirchhoff` (the elastic network),
:mod:`headform.law_branch` (the first branch), :mod:`headform.law_series` (a Prony series' second
and third branches), :mod:`headform.law_softening`.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba as nb

from headform.params import HeadformParams

FLOW_REFERENCE_STRESS_PA = 1.0e6
"""Overstress at which the viscoelastic branch relaxes with ``skin_relaxation_time_s``."""


class ElasticConstants(NamedTuple):
    """The elastic network's constants as the kernel takes them: C10, C01, K (Pa)."""

    c10_pa: float
    c01_pa: float
    bulk_modulus_pa: float


def constants_of(p: HeadformParams) -> ElasticConstants:
    """The elastic network's kernel constants of the headform ``p``."""
    return ElasticConstants(p.skin_c10_pa, p.skin_c01_pa, p.skin_bulk_modulus_pa)


INVERSE_CUBE_ROOT_ITERATIONS = 8


@nb.njit(cache=True, inline="always")
def inverse_cube_root(j: float) -> float:
    """``j^(-1/3)`` for ``j > 0`` by Newton's method, without a library call so that the element
    loop vectorises. The start ``3 / (j + 2)`` lies below the root for every ``j``, so the
    iterates rise monotonically to it: exact to 4e-14 for 0.05 <= j <= 20 (a nearly
    incompressible skin stays within a few % of j = 1)."""
    y = 3.0 / (j + 2.0)
    for _ in range(INVERSE_CUBE_ROOT_ITERATIONS):
        y = y * (4.0 - j * y * y * y) * (1.0 / 3.0)
    return y


@nb.njit(cache=True, inline="always")
def mooney_rivlin_kirchhoff(
    f00: float, f01: float, f02: float,
    f10: float, f11: float, f12: float,
    f20: float, f21: float, f22: float,
    c10: float, c01: float, bulk: float,
) -> tuple[float, float, float, float, float, float, float, float]:  # fmt: skip
    """Kirchhoff stress (t00, t11, t22, t01, t12, t02), strain energy W and J for a given F."""
    jac = (
        f00 * (f11 * f22 - f12 * f21)
        - f01 * (f10 * f22 - f12 * f20)
        + f02 * (f10 * f21 - f11 * f20)
    )
    b00 = f00 * f00 + f01 * f01 + f02 * f02
    b11 = f10 * f10 + f11 * f11 + f12 * f12
    b22 = f20 * f20 + f21 * f21 + f22 * f22
    b01 = f00 * f10 + f01 * f11 + f02 * f12
    b12 = f10 * f20 + f11 * f21 + f12 * f22
    b02 = f00 * f20 + f01 * f21 + f02 * f22
    # b^2 (symmetric)
    s00 = b00 * b00 + b01 * b01 + b02 * b02
    s11 = b01 * b01 + b11 * b11 + b12 * b12
    s22 = b02 * b02 + b12 * b12 + b22 * b22
    s01 = b00 * b01 + b01 * b11 + b02 * b12
    s12 = b01 * b02 + b11 * b12 + b12 * b22
    s02 = b00 * b02 + b01 * b12 + b02 * b22
    i1 = b00 + b11 + b22
    i2 = 0.5 * (i1 * i1 - (s00 + s11 + s22))
    y = inverse_cube_root(jac if jac > 0.0 else 1.0)  # finite for inverted elements too
    j23 = y * y
    i1b = j23 * i1
    i2b = j23 * j23 * i2
    alpha = 2.0 * (c10 + c01 * i1b) * j23
    beta = -2.0 * c01 * j23 * j23
    a00 = alpha * b00 + beta * s00
    a11 = alpha * b11 + beta * s11
    a22 = alpha * b22 + beta * s22
    mean = (a00 + a11 + a22) / 3.0
    p = bulk * jac * (jac - 1.0)
    w = c10 * (i1b - 3.0) + c01 * (i2b - 3.0) + 0.5 * bulk * (jac - 1.0) ** 2
    return (
        a00 - mean + p,
        a11 - mean + p,
        a22 - mean + p,
        alpha * b01 + beta * s01,
        alpha * b12 + beta * s12,
        alpha * b02 + beta * s02,
        w,
        jac,
    )


def uniaxial_nominal_stress_incompressible(stretch: float, c10: float, c01: float) -> float:
    """Classical incompressible Mooney-Rivlin uniaxial nominal stress 2(l - l^-2)(C10 + C01/l)."""
    return 2.0 * (stretch - stretch**-2) * (c10 + c01 / stretch)


def dilatational_wave_speed_m_per_s(c10: float, c01: float, bulk: float, density: float) -> float:
    """Small-strain P-wave speed sqrt((K + 4/3 mu) / rho) with mu = 2 (C10 + C01)."""
    return math.sqrt((bulk + 4.0 / 3.0 * 2.0 * (c10 + c01)) / density)
