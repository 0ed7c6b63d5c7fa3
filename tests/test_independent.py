"""The independent generator (a rigid sphere on a Hunt-Crossley contact, not the FE solver):
its own physics (momentum, angular momentum, free flight, energy), its calibration against the
seed laboratory, the library effects applied to it, its records, and what the loop does on its
data without a reference series (with one: tests/test_reference.py)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from headform.metrics import impact_metrics
from headform.params import G_UNIT_M_PER_S2, GRAVITY_M_PER_S2, DropConditions, InvalidParameterError
from headform_lab.effects import EFFECTS, effect
from headform_lab.independent import (
    FRICTION_FORCE_FLOOR_N,
    INDEPENDENT_EFFECTS,
    OUTPUT_STEP_S,
    SphereModel,
    independent_dataset,
    simulate_sphere,
    sphere_from_params,
    write_independent_dataset,
)
from headform_lab.loop.config import LoopConfig
from headform_lab.loop.driver import run_loop
from headform_lab.measured import read_dataset
from headform_lab.records import TestConditions
from headform_lab.synthetic import SyntheticTest

ADULT = TestConditions("adult", 0.376, 20_000.0, "CFC1000")
SERIES = (
    SyntheticTest("adult_0376", "adult", 0.376),
    SyntheticTest("adult_0500", "adult", 0.500),
    SyntheticTest("adult_0880", "adult", 0.880),
    SyntheticTest("child_0376", "child", 0.376),
)
"""The loop tests' small series: three adult heights and the child."""
LOOP_EFFECTS = LoopConfig(
    effects=("sensor_gain_error", "drop_height_error", "support_compliance"), joint=False
)
"""Three effects with clear signatures and not their pairs, to keep the loop's cost low (the
recalibration rule stays on, as without a reference series)."""


def _sphere(**changes: object) -> SphereModel:
    p = ADULT.headform_params()
    return replace(sphere_from_params(p, p), **changes)


def _contact(drop) -> np.ndarray:
    return np.flatnonzero(drop.contact_force_n[:, 2] > 0.0)


def test_momentum_the_contact_impulse_is_the_velocity_change_plus_gravity() -> None:
    drop = simulate_sphere(_sphere(), ADULT.drop_conditions())
    t, m = drop.time_s, 4.5
    impulse = np.trapezoid(drop.contact_force_n, t, axis=0) / m
    dv = drop.velocity_m_per_s[-1] - drop.velocity_m_per_s[0]
    np.testing.assert_allclose(impulse, dv + np.array([0.0, 0.0, GRAVITY_M_PER_S2 * t[-1]]),
                               atol=2e-4)  # fmt: skip
    # the accelerometer at the centre of a vertical drop reads the same specific force
    dv_accel = G_UNIT_M_PER_S2 * np.trapezoid(drop.accel_g[:, 2], t)
    assert dv_accel == pytest.approx(impulse[2], rel=1e-6)
    speed = math.sqrt(2.0 * GRAVITY_M_PER_S2 * 0.376)
    assert drop.velocity_m_per_s[0, 2] == pytest.approx(-speed)
    assert 0.3 < drop.velocity_m_per_s[-1, 2] / speed < 0.7  # a damped rebound


def test_free_flight_before_and_after_contact_reads_zero_and_falls_at_g() -> None:
    drop = simulate_sphere(_sphere(), ADULT.drop_conditions())
    contact = _contact(drop)
    before = slice(0, contact[0])
    after = slice(contact[-1] + 2, None)
    assert contact[0] > 0 and drop.time_s.size - contact[-1] > 50  # 0.5 ms of flight after
    assert np.abs(drop.accel_g[before]).max() == 0.0
    assert np.abs(drop.accel_g[after]).max() == 0.0
    t, v = drop.time_s[after], drop.velocity_m_per_s[after, 2]
    np.testing.assert_allclose(np.diff(v) / np.diff(t), -GRAVITY_M_PER_S2, rtol=1e-6)
    # the gap of 0.5 mm is crossed at the impact speed (and g)
    speed = math.sqrt(2.0 * GRAVITY_M_PER_S2 * 0.376)
    assert drop.time_s[contact[0]] == pytest.approx(0.0005 / speed, abs=OUTPUT_STEP_S * 1.01)


def test_energy_is_dissipated_never_created_and_conserved_without_damping() -> None:
    for model in (_sphere(), _sphere(support_compliance_m_per_n=1.4e-8)):
        oblique = DropConditions(drop_height_m=0.5, impact_angle_deg=20.0,
                                 angular_velocity_rad_per_s=(0.0, 8.0, 0.0))  # fmt: skip
        e = simulate_sphere(model, oblique).energy_j
        assert np.diff(e).max() < 1e-6 * e[0]
        assert e[-1] < 0.8 * e[0]
    elastic = simulate_sphere(
        _sphere(damping_s_per_m=0.0, friction_coefficient=0.0), ADULT.drop_conditions()
    )
    assert np.ptp(elastic.energy_j) < 1e-6 * elastic.energy_j[0]
    # restitution 1: back at its release height the sphere rises at the impact speed
    rise = elastic.position_m[-1, 2] - elastic.position_m[0, 2]
    v_end = elastic.velocity_m_per_s[-1, 2]
    speed = math.sqrt(2.0 * GRAVITY_M_PER_S2 * 0.376)
    assert math.sqrt(v_end**2 + 2.0 * GRAVITY_M_PER_S2 * rise) == pytest.approx(speed, rel=1e-6)


def test_rotation_the_angular_impulse_of_friction_is_the_spin_change() -> None:
    spin = DropConditions(drop_height_m=0.5, angular_velocity_rad_per_s=(0.0, 20.0, 0.0))
    model = _sphere(friction_coefficient=0.4)
    drop = simulate_sphere(model, spin)
    # the contact force acts on the plate (z = 0) under the centre (= the CG)
    arm = np.zeros_like(drop.position_m)
    arm[:, 2] = -drop.position_m[:, 2]
    torque = np.cross(arm, drop.contact_force_n)
    omega = drop.angular_velocity_rad_per_s
    d_l = model.inertia_kg_m2[1] * (omega[-1] - omega[0])
    np.testing.assert_allclose(np.trapezoid(torque, drop.time_s, axis=0), d_l, atol=1e-4)
    assert abs(d_l[1]) > 0.01  # a change of 1 rad/s at least
    assert drop.angular_velocity_rad_per_s[-1, 1] < 15.0  # friction slowed the spin
    assert abs(drop.velocity_m_per_s[-1, 0]) > 0.05  # and pushed the sphere sideways
    # a frictionless tilted sphere is not turned: its body x reads sin(tilt) of the force
    tilted = simulate_sphere(_sphere(friction_coefficient=0.0),
                             DropConditions(drop_height_m=0.5, impact_angle_deg=10.0))  # fmt: skip
    k = int(np.argmax(tilted.accel_g[:, 2]))
    assert tilted.accel_g[k, 0] / tilted.accel_g[k, 2] == pytest.approx(
        -math.tan(math.radians(10.0)), rel=1e-6)  # fmt: skip


def test_the_skin_layer_shears_below_the_coulomb_limit_and_slides_at_it() -> None:
    """A spin meets the plate through the skin layer's shear (k_t = G A / h with its dashpot
    eta A / h) in series with Coulomb friction: below the limit the lateral pulse grows with the
    spin as a linear layer's does; a fast spin on a slippery plate slides at mu F_n, never
    beyond it."""
    lateral = []
    for spin in (3.0, 6.0, 12.0):
        drop = simulate_sphere(_sphere(), DropConditions(
            drop_height_m=0.5, angular_velocity_rad_per_s=(0.0, spin, 0.0)))  # fmt: skip
        lateral.append(np.abs(drop.accel_g[:, 0]).max())
    assert lateral[1] / lateral[0] == pytest.approx(2.0, rel=0.05)
    assert lateral[2] / lateral[1] == pytest.approx(2.0, rel=0.1)
    assert 4.0 < lateral[1] < 12.0  # the FE skin's 12 g raw at 6 rad/s; a rigid ball slips, 68 g
    for mu, spin, least in ((0.41, 6.0, 0.0), (0.1, 40.0, 0.9)):
        drop = simulate_sphere(_sphere(friction_coefficient=mu), DropConditions(
            drop_height_m=0.5, angular_velocity_rad_per_s=(0.0, spin, 0.0)))  # fmt: skip
        f = drop.contact_force_n[_contact(drop)]
        ratio = np.hypot(f[:, 0], f[:, 1]) / (mu * f[:, 2] + FRICTION_FORCE_FLOOR_N)
        assert least <= ratio.max() <= 1.0
        if least == 0.0:
            assert ratio.max() < 0.2  # it sticks


def test_calibrated_against_the_seed_laboratory_peaks_and_376_mm_hic() -> None:
    lab = {0.376: 255.0, 0.5: 301.0, 0.88: 405.0, 0.95: 428.0}
    peaks = []
    for height, measured in lab.items():
        c = TestConditions("adult", height, 20_000.0, "CFC1000")
        drop = simulate_sphere(_sphere(), c.drop_conditions())
        scored = impact_metrics(drop.time_s, drop.accel_g)
        assert scored.peak_g == pytest.approx(measured, rel=0.05), height
        if height == 0.376:
            assert scored.hic36 == pytest.approx(875.0, rel=0.05)
        peaks.append(scored.peak_g)
    assert np.all(np.diff(peaks) > 0.0)
    speeds = np.sqrt(2.0 * GRAVITY_M_PER_S2 * np.array(list(lab)))
    exponent = np.polyfit(np.log(speeds), np.log(peaks), 1)[0]
    assert 1.0 < exponent < 1.25  # the laboratory's 1.1 (the FE model's trend is steeper)


def test_every_library_model_effect_acts_on_the_sphere_the_solver_way() -> None:
    p = ADULT.headform_params()
    base = sphere_from_params(p, p)
    c = ADULT.drop_conditions()
    seen = {}
    for name, fx in EFFECTS.items():
        if not fx.is_model:
            continue
        p2, c2 = fx.apply_model(p, c, INDEPENDENT_EFFECTS[name])
        seen[name] = (sphere_from_params(p2, p), c2)
    assert seen["skin_stiffness_shift"][0].stiffness_n_per_m_n == pytest.approx(
        0.8 * base.stiffness_n_per_m_n)  # fmt: skip
    assert seen["skin_viscoelasticity"][0].damping_s_per_m == pytest.approx(
        1.6 * base.damping_s_per_m)  # fmt: skip
    assert seen["support_compliance"][0].support_compliance_m_per_n == pytest.approx(1.4e-8)
    assert seen["friction"][0].friction_coefficient == 0.25
    assert seen["drop_height_error"][1].drop_height_m == pytest.approx(0.351)
    assert seen["impact_misalignment"][1].impact_angle_deg == 3.0
    with pytest.raises(InvalidParameterError, match="params"):
        sphere_from_params(replace(p, skin_flow_exponent=2.0), p)  # no translation for it


def test_records_effects_show_and_read_back(tmp_path) -> None:
    one = (SyntheticTest("adult_0500", "adult", 0.5),)
    (base,) = independent_dataset(None, tests=one, noise_g=0.0, seed=1)
    (gain,) = independent_dataset("sensor_gain_error", tests=one, noise_g=0.0, seed=1)
    np.testing.assert_allclose(gain.accel_g, 0.95 * base.accel_g, atol=1e-9)
    (soft,) = independent_dataset("support_compliance", tests=one, noise_g=0.0, seed=1)
    (low,) = independent_dataset("drop_height_error", tests=one, noise_g=0.0, seed=1)
    (tilt,) = independent_dataset("impact_misalignment", tests=one, noise_g=0.0, seed=1)
    assert soft.resultant_g.max() < 0.99 * base.resultant_g.max()
    ratio = np.trapezoid(low.resultant_g, low.time_s) / np.trapezoid(base.resultant_g, base.time_s)
    assert ratio == pytest.approx(math.sqrt(0.475 / 0.5), abs=0.01)
    # the lateral channel: the tilt's 15 g less the spin's 6 g, which pulls the other way
    assert np.abs(tilt.accel_g[:, 0]).max() > 0.025 * tilt.resultant_g.max()
    assert np.abs(base.accel_g[:, :2]).max() < 1e-9
    for pre in (0.001, 0.005):
        tests = write_independent_dataset(tmp_path / f"pre{pre}", None, tests=one,
                                          pre_trigger_s=pre, seed=2)  # fmt: skip
        (back,) = read_dataset(tmp_path / f"pre{pre}")
        np.testing.assert_array_equal(back.accel_g, tests[0].accel_g)
        onset = np.flatnonzero(back.resultant_g > 0.05 * back.resultant_g.max())[0]
        assert back.time_s[onset] - back.time_s[0] == pytest.approx(pre, abs=2e-4)
    assert "Hunt-Crossley" in (tmp_path / "pre0.001" / "README.md").read_text()


def test_bad_generator_input_is_named() -> None:
    with pytest.raises(InvalidParameterError, match="exponent"):
        simulate_sphere(_sphere(exponent=0.5), ADULT.drop_conditions())
    with pytest.raises(InvalidParameterError, match="damping_s_per_m"):
        simulate_sphere(_sphere(damping_s_per_m=-1.0), ADULT.drop_conditions())
    with pytest.raises(InvalidParameterError, match="effect"):
        independent_dataset("humidity")
    assert effect("sensor_gain_error").kind == "measurement"


# ---------------------------------------------------------------------- the loop, no reference
def test_loop_names_a_compliant_support_of_the_other_model_form() -> None:
    data = independent_dataset("support_compliance", tests=SERIES, seed=3)
    r = run_loop(data, LOOP_EFFECTS).report
    assert r["effect"] == "support_compliance" and not r["effect_at_bound"]
    assert r["error_after"]["peak_pct"] <= 0.5 * r["error_before"]["peak_pct"]
    assert r["error_after"]["nrmse"] <= 0.75 * r["error_before"]["nrmse"]


# Measured: with model version 2's skin (the linear Prony branch, FE peaks +4 % to +22 % above
# the generator's from 376 to 880 mm) the loop claimed support_compliance at its bound on this
# control (dBIC -512); with version 3's it claims nothing.
def test_loop_without_reference_claims_nothing_on_an_effect_free_control() -> None:
    data = independent_dataset(None, tests=SERIES, seed=3)
    assert run_loop(data, LOOP_EFFECTS).report["decision"] == "none"
