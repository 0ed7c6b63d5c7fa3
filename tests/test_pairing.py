"""Reference-anchored predictions (headform_lab.loop.pairing) and the chain change applied to a
processed record (headform_lab.effects.record_chain_change)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from scipy import signal as sp_signal

from headform.filters import cfc_filter
from headform.params import MESHES, MODEL_V2_SKIN, DropConditions, preset
from headform_lab.effects import (
    ChainSettings,
    effect,
    fast_cfc_filter,
    frame_turn,
    mount_transmissibility,
    record_chain_change,
    reference_noise_whitening,
    sampled_trace,
)
from headform_lab.independent import independent_dataset
from headform_lab.loop.config import LoopConfig
from headform_lab.loop.dataset import set_up
from headform_lab.loop.fitting import model_inputs, model_spline, null_candidate
from headform_lab.loop.pairing import matches, pair
from headform_lab.loop.simulation import simulate_trace
from headform_lab.other_law import OTHER_SKIN, other_law_params
from headform_lab.synthetic import SyntheticTest

FS = 20_000.0
CONFIG = LoopConfig(effects=("sensor_gain_error",))


def _pulse(t: np.ndarray, duration_s: float = 3e-3, peak_g: float = 250.0) -> np.ndarray:
    """Haversine pulse starting at t = 0 on the z axis (n, 3)."""
    inside = (t >= 0.0) & (t <= duration_s)
    z = np.where(inside, peak_g * np.sin(np.pi * t / duration_s) ** 2, 0.0)
    return np.column_stack([0.1 * z, np.zeros_like(z), z])


def test_gain_and_offset_are_applied_exactly() -> None:
    t = np.arange(-0.002, 0.01, 1 / FS)
    x = _pulse(t)
    settings = ChainSettings(gain=0.95, offset_g=(1.0, -0.5, 2.0))
    y = record_chain_change(x, FS, "CFC1000", settings)
    assert np.array_equal(y, 0.95 * x + np.array([1.0, -0.5, 2.0]))
    assert record_chain_change(x, FS, "CFC1000", ChainSettings()) is x


def test_mount_resonance_on_a_record_matches_the_mount_on_the_true_signal() -> None:
    """The exact transmissibility on the 20 kHz record against the mount's digital filter on a
    1 MHz signal then sampled: the same response within 0.5 % of the peak."""
    fine = 1.0e6
    tf = np.arange(-0.002, 0.012, 1 / fine)
    b, a = mount_transmissibility(2800.0, 0.08, fine)
    mounted_fine = sp_signal.lfilter(b, a, _pulse(tf, 1.5e-3), axis=0)
    step = int(fine / FS)
    record = _pulse(tf[::step], 1.5e-3)
    y = record_chain_change(record, FS, "none", ChainSettings(resonance_hz=2800.0,
                                                              resonance_damping_ratio=0.08))
    error = np.max(np.abs(y - mounted_fine[::step]))
    assert error < 0.005 * 250.0
    # and the resonance is not a no-op: it rings after the pulse
    assert np.max(np.abs(y - record)) > 20 * error


def test_a_lower_filter_class_is_applied_a_higher_one_cannot_be_undone() -> None:
    t = np.arange(-0.002, 0.01, 1 / FS)
    x = fast_cfc_filter(_pulse(t, 1e-3), FS, 1000)
    lower = record_chain_change(x, FS, "CFC1000", ChainSettings(lab_filter="CFC180"))
    assert np.allclose(lower, fast_cfc_filter(x, FS, 180))
    assert lower[:, 2].max() < 0.8 * x[:, 2].max()
    for lab in ("CFC1000", "none"):
        assert np.array_equal(record_chain_change(x, FS, "CFC600", ChainSettings(lab_filter=lab)),
                              x)  # fmt: skip


def _problem(tests: tuple[SyntheticTest, ...], seed: int):
    return set_up(independent_dataset(None, tests=tests, seed=seed), CONFIG)


def test_pairing_rules() -> None:
    tests = (SyntheticTest("a", "adult", 0.5), SyntheticTest("b", "adult", 0.504),
             SyntheticTest("c", "adult", 0.52), SyntheticTest("d", "child", 0.5))  # fmt: skip
    cases = _problem(tests, 1).cases
    assert matches(cases[0], cases[1])  # 0.8 % apart
    assert not matches(cases[0], cases[2])  # 4 % apart
    assert not matches(cases[0], cases[3])  # another headform
    other = set_up(independent_dataset(None, tests=tests[:1], seed=1, sample_rate_hz=10_000.0),
                   CONFIG).cases[0]  # fmt: skip
    assert not matches(cases[0], other)


def test_a_data_set_equal_to_its_reference_is_predicted_exactly() -> None:
    """The anchored base model reproduces the paired reference record: with the reference's own
    records as the data, the residual vanishes (the model's own prediction leaves the other
    model form's mismatch), and the noise floor is that of a difference of two records."""
    tests = (SyntheticTest("adult_0376", "adult", 0.376), SyntheticTest("child_0376", "child",
                                                                        0.376))  # fmt: skip
    reference = independent_dataset(None, tests=tests, seed=2)
    plain = set_up(reference, CONFIG)
    chi2_plain = null_candidate(plain, CONFIG).fit.chi2
    problem = set_up(reference, CONFIG)
    entry = pair(problem, reference, CONFIG)
    assert [p["references"] for p in entry["pairs"]] == [["adult_0376"], ["child_0376"]]
    assert entry["unpaired"] == []
    assert np.allclose(problem.sigma_axis_g, math.sqrt(2.0) * plain.sigma_axis_g)
    null = null_candidate(problem, CONFIG)
    for i, shift in enumerate(entry["reference_shifts_s"]):
        r = problem.residual(i, null.predict_fixed(i, shift))
        assert np.max(np.abs(r)) < 1e-9
    assert null.fit.chi2 < 1e-4 * chi2_plain  # the fitted shift lands there


def test_a_tilted_data_set_is_predicted_as_its_reference_in_turned_axes() -> None:
    """Data that are the reference record seen from axes tilted by 3 deg (a sphere with its
    centre of gravity at its centre, tilted without spin) are predicted exactly by the
    misalignment at its true tilt: the effect turns the skin mesh with the tilt (the model's
    change is then the axes' turn alone) and the reference's mismatch with it (M(t) - Q D =
    Q R). With the mesh turned but not the mismatch it misses by 3.9 g (the mismatch's share
    of the lateral channel), with neither by 21 g against the tilt's 16 g lateral signal (the
    default mesh's orientation error)."""
    tests = (SyntheticTest("adult_0500", "adult", 0.5),)
    reference = independent_dataset(None, tests=tests, seed=2)
    tilt = 3.0
    q = frame_turn(tilt)
    data = [replace(r, accel_g=r.accel_g @ q.T) for r in reference]
    problem = set_up(data, CONFIG)
    shift = pair(problem, reference, CONFIG)["reference_shifts_s"][0]
    fx = effect("impact_misalignment")
    u = fx.unit({"tilt_deg": tilt, "spin_rad_per_s": 0.0})
    case = problem.cases[0]
    assert fx.tilt_deg(case.conditions, u) == pytest.approx(tilt)
    assert model_inputs(problem, 0, fx, u)[0].mesh_turn_deg == pytest.approx(tilt)
    y = problem.output(0, [model_spline(problem, 0, fx, u)], np.ones(1), shift, tilt_deg=tilt)
    lateral = np.abs(case.measured_g[:, 0]).max()
    assert lateral > 10.0  # g: the tilt's signal on x
    assert np.abs(y - case.measured_g).max() < 1e-6 * lateral
    turned_mesh_only = problem.output(0, [model_spline(problem, 0, fx, u)], np.ones(1), shift)
    assert np.abs(turned_mesh_only - case.measured_g).max() > 0.1 * lateral
    params, drop = fx.apply_to_test(case.conditions, case.params, case.drop, fx.values(u))
    trace = simulate_trace(replace(params, mesh_turn_deg=0.0), drop)
    spline = sampled_trace(trace.time_s, trace.accel_g, *case.domain_s,
                           case.conditions.sample_rate_hz)  # fmt: skip
    plain = problem.output(0, [spline], np.ones(1), shift)
    assert np.abs(plain - case.measured_g).max() > 0.5 * lateral


def test_a_test_without_a_matching_reference_keeps_the_model_prediction() -> None:
    tests = (SyntheticTest("adult_0376", "adult", 0.376), SyntheticTest("adult_0700", "adult",
                                                                        0.7))  # fmt: skip
    reference = independent_dataset(None, tests=tests[:1], seed=2)
    problem = set_up(independent_dataset(None, tests=tests, seed=3), CONFIG)
    entry = pair(problem, reference, CONFIG)
    assert entry["unpaired"] == ["adult_0700"]
    assert problem.cases[0].anchor is not None and problem.cases[1].anchor is None


def test_other_law_generator_carries_an_effect_onto_its_law_and_mesh() -> None:
    nominal = preset("adult")
    p = other_law_params(nominal, nominal)
    assert {k: getattr(p, k) for k in OTHER_SKIN} == pytest.approx(OTHER_SKIN)
    assert {k: getattr(p, k) for k in MESHES["converged"]} == MESHES["converged"]
    visco = effect("skin_viscoelasticity")
    changed, _ = visco.apply_model(nominal, DropConditions(), {"relaxation_modulus_factor": 1.5,
                                                   "relaxation_time_factor": 0.7})  # fmt: skip
    q = other_law_params(changed, nominal)
    assert q.skin_relaxation_modulus_pa == pytest.approx(1.5 * MODEL_V2_SKIN[
        "skin_relaxation_modulus_pa"])  # fmt: skip
    assert q.skin_relaxation_time_s == pytest.approx(0.7 * MODEL_V2_SKIN["skin_relaxation_time_s"])
    slippery = other_law_params(replace(nominal, friction_coefficient=0.25), nominal)
    assert slippery.friction_coefficient == 0.25


@pytest.mark.parametrize(
    "settings",
    [ChainSettings(resonance_hz=2800.0, resonance_damping_ratio=0.08),
     ChainSettings(lab_filter="CFC180"), ChainSettings(gain=0.8)],
)  # fmt: skip
def test_the_whitened_difference_has_the_noise_power_the_loop_assumes(settings) -> None:
    """Data = change(truth) + data noise, reference = truth + its noise: the prediction
    change(reference) misses the data by data noise - change(reference noise), whose power the
    change alters (a resonance x2.2, CFC 180 x0.25 of the reference's share); whitened, the
    difference's variance is again the sum the loop's weights assume, within 5 %."""
    rng = np.random.default_rng(4)
    fs, n = 20000.0, 20000
    truth = np.zeros((n, 3))
    sd, sr = np.array([1.0, 0.7, 1.3]), np.array([1.0, 1.0, 0.6])
    data = record_chain_change(truth, fs, "CFC1000", settings) + cfc_filter(
        rng.normal(size=(n, 3)) * sd, fs, 1000)  # fmt: skip
    ref = truth + cfc_filter(rng.normal(size=(n, 3)) * sr, fs, 1000)
    diff = record_chain_change(ref, fs, "CFC1000", settings) - data
    total = np.var(cfc_filter(rng.normal(size=(n, 3)), fs, 1000), axis=0) * (sd**2 + sr**2)
    ref_var = total * sr**2 / (sd**2 + sr**2)
    white = reference_noise_whitening(diff, fs, "CFC1000", settings, total, ref_var)
    np.testing.assert_allclose(np.var(white, axis=0) / total, 1.0, atol=0.05)
    if settings.gain == 1.0:
        assert np.max(np.abs(np.var(diff, axis=0) / total - 1.0)) > 0.1
