"""Tests of the compressible Mooney-Rivlin material (headform.material) against closed forms.

``mooney_rivlin_kirchhoff`` returns the Kirchhoff stress tau = J sigma. The references are the
classical results for W = C10 (I1bar - 3) + C01 (I2bar - 3) + K/2 (J - 1)^2:

* simple shear F = I + gamma e1 (x) e2 (J = 1, so tau = sigma and the volumetric part vanishes).
  Incompressible MR: sigma = -p I + 2 C10 b - 2 C01 b^-1 with b = [[1+g^2, g, 0], [g, 1, 0],
  [0, 0, 1]] and b^-1 = [[1, -g, 0], [-g, 1+g^2, 0], [0, 0, 1]], hence
  sigma12 = 2 (C10 + C01) g, N1 = sigma11 - sigma22 = 2 (C10 + C01) g^2 and
  N2 = sigma22 - sigma33 = -2 C01 g^2. The differences do not depend on p, and the decoupled
  form gives the same deviator (Cayley-Hamilton with J = 1:
  (C10 + C01 I1) b - C01 b^2 = C10 b - C01 b^-1 + C01 I2 I).
* incompressible uniaxial tension (lateral stretch l^-1/2): nominal stress
  2 (l - l^-2)(C10 + C01 / l), the limit of the compressible model as K / mu -> infinity with
  the lateral stress zero.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq
from scipy.spatial.transform import Rotation

from headform.material import (
    dilatational_wave_speed_m_per_s,
    inverse_cube_root,
    mooney_rivlin_kirchhoff,
    uniaxial_nominal_stress_incompressible,
)
from headform.params import InvalidParameterError, check_mooney_rivlin_stable

C10 = 6.0e4
C01 = 5.0e5
MU = 2.0 * (C10 + C01)


def kirchhoff(f: np.ndarray, c10: float = C10, c01: float = C01, bulk: float = 3.0e7):
    """(tau as a symmetric 3x3 matrix, W, J) for deformation gradient ``f``."""
    t00, t11, t22, t01, t12, t02, w, jac = mooney_rivlin_kirchhoff(*f.ravel(), c10, c01, bulk)
    tau = np.array([[t00, t01, t02], [t01, t11, t12], [t02, t12, t22]])
    return tau, w, jac


def test_reference_state_is_stress_and_energy_free() -> None:
    tau, w, jac = kirchhoff(np.eye(3))
    assert jac == 1.0
    assert abs(w) < 1e-12
    assert np.abs(tau).max() < 1e-9 * MU


@pytest.mark.parametrize("gamma", [0.05, 0.3, 1.0, 2.0])
@pytest.mark.parametrize(("c10", "c01"), [(C10, C01), (2.0e5, 0.0), (3.0e5, -5.0e4)])
def test_simple_shear_matches_closed_form(gamma: float, c10: float, c01: float) -> None:
    f = np.eye(3)
    f[0, 1] = gamma
    tau, w, jac = kirchhoff(f, c10, c01)
    # J = 1 exactly, so only float rounding separates the result from the closed form.
    tol = 1e-10 * abs(c10 + c01) * (1.0 + gamma * gamma)
    assert jac == pytest.approx(1.0, abs=1e-15)
    assert tau[0, 1] == pytest.approx(2.0 * (c10 + c01) * gamma, abs=tol)
    assert tau[0, 0] - tau[1, 1] == pytest.approx(2.0 * (c10 + c01) * gamma**2, abs=tol)
    assert tau[1, 1] - tau[2, 2] == pytest.approx(-2.0 * c01 * gamma**2, abs=tol)
    assert tau[0, 2] == pytest.approx(0.0, abs=tol)
    assert tau[1, 2] == pytest.approx(0.0, abs=tol)
    # I1 = I2 = 3 + gamma^2 in simple shear
    assert w == pytest.approx((c10 + c01) * gamma**2, rel=1e-12)


@pytest.mark.parametrize("stretch", [0.5, 0.8, 1.25, 2.0])
def test_uniaxial_incompressible_limit(stretch: float) -> None:
    """Lateral stretch from sigma22 = 0; the error of the compressible model falls like mu/K."""
    errors = []
    ratios = (1e3, 1e4, 1e5)
    for ratio in ratios:
        bulk = ratio * MU

        def lateral(l2: float, bulk: float = bulk) -> float:
            return kirchhoff(np.diag([stretch, l2, l2]), bulk=bulk)[0][1, 1]

        l2 = brentq(lateral, 0.3, 2.5, xtol=1e-15, rtol=1e-15)
        tau, _, jac = kirchhoff(np.diag([stretch, l2, l2]), bulk=bulk)
        assert tau[2, 2] == pytest.approx(0.0, abs=1e-6 * MU)  # symmetry: sigma33 = sigma22
        assert abs(jac - 1.0) < 2.0 / ratio  # J - 1 ~ -sigma_mean / K
        nominal = tau[0, 0] / stretch  # P = tau F^-T, F diagonal
        exact = uniaxial_nominal_stress_incompressible(stretch, C10, C01)
        errors.append(abs(nominal / exact - 1.0))
    # A J-correction of order sigma / K: measured ~0.9 mu / K at stretch 0.5, bound 3 mu / K.
    for ratio, err in zip(ratios, errors, strict=True):
        assert err < 3.0 / ratio
    # and it is a real limit: ten times stiffer bulk, ten times smaller error (within 20 %)
    assert errors[1] / errors[0] == pytest.approx(0.1, rel=0.2)
    assert errors[2] / errors[1] == pytest.approx(0.1, rel=0.2)


def test_uniaxial_formula_helper() -> None:
    lam = 1.7
    assert uniaxial_nominal_stress_incompressible(lam, C10, C01) == pytest.approx(
        2.0 * (lam - lam**-2) * (C10 + C01 / lam), rel=1e-15
    )


def test_kirchhoff_stress_is_the_energy_gradient() -> None:
    """tau = (dW/dF) F^T (hyperelasticity): central finite differences of W on random F."""
    rng = np.random.default_rng(7)
    h = 1e-6
    for _ in range(5):
        f = np.eye(3) + 0.3 * rng.uniform(-1.0, 1.0, (3, 3))
        if np.linalg.det(f) < 0.3:
            continue
        tau, _, _ = kirchhoff(f)
        dwdf = np.zeros((3, 3))
        for i in range(3):
            for j in range(3):
                df = np.zeros((3, 3))
                df[i, j] = h
                dwdf[i, j] = (kirchhoff(f + df)[1] - kirchhoff(f - df)[1]) / (2.0 * h)
        # truncation h^2 W''' ~ 1e-12 K and rounding eps W / h ~ 1e-10 K: 1e-7 relative is loose
        np.testing.assert_allclose(dwdf @ f.T, tau, rtol=0.0, atol=1e-7 * np.abs(tau).max())


def test_objectivity_under_random_rotations() -> None:
    rng = np.random.default_rng(3)
    f = np.eye(3) + 0.4 * rng.uniform(-1.0, 1.0, (3, 3))
    tau, w, jac = kirchhoff(f)
    for rot in Rotation.random(5, random_state=11).as_matrix():
        tau_r, w_r, jac_r = kirchhoff(rot @ f)
        np.testing.assert_allclose(tau_r, rot @ tau @ rot.T, atol=1e-9 * np.abs(tau).max())
        assert w_r == pytest.approx(w, rel=1e-12)
        assert jac_r == pytest.approx(jac, rel=1e-13)


def test_small_strain_limit_is_linear_elastic() -> None:
    """tau -> 2 mu dev(eps) + K tr(eps) I with mu = 2 (C10 + C01) for |eps| -> 0."""
    rng = np.random.default_rng(5)
    bulk = 3.0e7
    grad = rng.uniform(-1.0, 1.0, (3, 3))
    for scale in (1e-4, 1e-5):
        eps_full = scale * grad
        eps = 0.5 * (eps_full + eps_full.T)
        tau, _, _ = kirchhoff(np.eye(3) + eps_full, bulk=bulk)
        dev = eps - np.trace(eps) / 3.0 * np.eye(3)
        linear = 2.0 * MU * dev + bulk * np.trace(eps) * np.eye(3)
        # the nonlinear remainder is O(scale^2): relative error below ~10 scale
        assert np.abs(tau - linear).max() < 10.0 * scale * np.abs(linear).max()


def test_volumetric_response() -> None:
    """Pure dilatation F = s I: bbar = I, so tau = K J (J - 1) I and W = K/2 (J - 1)^2."""
    bulk = 4.0e7
    for s in (0.95, 1.02):
        tau, w, jac = kirchhoff(s * np.eye(3), bulk=bulk)
        assert jac == pytest.approx(s**3, rel=1e-14)
        np.testing.assert_allclose(tau, bulk * jac * (jac - 1.0) * np.eye(3), rtol=1e-9)
        assert w == pytest.approx(0.5 * bulk * (jac - 1.0) ** 2, rel=1e-9)


def test_wave_speed() -> None:
    c = dilatational_wave_speed_m_per_s(C10, C01, 3.0e7, 1250.0)
    assert c == pytest.approx(math.sqrt((3.0e7 + 4.0 / 3.0 * MU) / 1250.0), rel=1e-15)


@pytest.mark.parametrize(
    ("c10", "c01"),
    [(6.0e4, 5.0e5), (2.0e5, 0.0), (1.0e5, 1.0e5)],
)
def test_stable_constants_accepted(c10: float, c01: float) -> None:
    check_mooney_rivlin_stable(c10, c01)


@pytest.mark.parametrize(
    ("c10", "c01"),
    [(-1.1e6, 1.1e6), (0.0, 0.0), (-2.0e5, 1.0e5), (1.0e5, -3.0e5)],
)
def test_unstable_constants_rejected(c10: float, c01: float) -> None:
    """The seed's derived A = -1.1e6, B = 1.1e6 have zero initial shear modulus."""
    with pytest.raises(InvalidParameterError) as info:
        check_mooney_rivlin_stable(c10, c01)
    assert "skin_c10_pa" in str(info.value)


def test_inverse_cube_root_is_exact_over_any_volume_change_a_skin_reaches() -> None:
    """Newton's method from 3 / (j + 2), which lies below j^(-1/3) for every j: the iterates
    rise to the root, and 8 of them are exact to 4e-14 over 0.05 <= j <= 20."""
    j = np.concatenate([np.geomspace(0.05, 1.0, 400), np.geomspace(1.0, 20.0, 400)])
    exact = j ** (-1.0 / 3.0)
    assert np.all(3.0 / (j + 2.0) <= exact * (1.0 + 1e-15))
    got = np.array([inverse_cube_root(v) for v in j])
    np.testing.assert_allclose(got, exact, rtol=5e-14)
