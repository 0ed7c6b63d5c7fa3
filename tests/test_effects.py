"""The effect library and the measurement chain: null settings, parameter mappings, the mount
resonance against its closed form, sampling, filtering as a linear operator, noise bandwidth."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from scipy import signal

from headform.filters import cfc_filter
from headform.params import DropConditions, InvalidParameterError, preset
from headform_lab.effects import (
    EFFECT_NAMES,
    EFFECTS,
    ChainSettings,
    anti_aliased,
    chain_output,
    effect,
    fast_cfc_filter,
    lab_processing,
    mount_transmissibility,
    noise_bandwidth_fraction,
    record_chain_change,
    sampled_trace,
    support_stiffness_n_per_m,
)
from headform_lab.records import TestConditions

ISSUE_NAMES = (
    "skin_viscoelasticity", "skin_stiffness_shift", "support_compliance", "friction",
    "drop_height_error", "impact_misalignment", "sensor_gain_error", "sensor_offset",
    "sensor_mount_resonance", "filter_mismatch",
)  # fmt: skip


def test_the_library_has_exactly_the_issues_effects() -> None:
    assert EFFECT_NAMES == ISSUE_NAMES
    kinds = {n: EFFECTS[n].kind for n in ISSUE_NAMES}
    assert {n for n, k in kinds.items() if k == "model"} == set(ISSUE_NAMES[:6])
    with pytest.raises(InvalidParameterError, match="effect"):
        effect("temperature")


@pytest.mark.parametrize("name", ISSUE_NAMES)
def test_null_setting_and_unit_round_trip(name: str) -> None:
    fx = effect(name)
    assert len(fx.bounds_u) == fx.n_parameters
    for lo, hi in fx.bounds_u:
        assert lo < hi
    if fx.is_model:
        assert len(fx.design) >= 1 + fx.n_parameters
        for point in fx.design:
            for ui, (lo, hi) in zip(point, fx.bounds_u, strict=True):
                assert lo <= ui <= hi
    if fx.has_null:
        null = fx.values(np.zeros(fx.n_parameters))
        if fx.is_model:
            params, cond = preset("adult"), DropConditions(drop_height_m=0.5)
            assert fx.apply_model(params, cond, null) == (params, cond)
        else:
            assert fx.chain(null) == ChainSettings()
    u = np.array([0.3 * (lo + hi) + 0.2 * hi for lo, hi in fx.bounds_u])
    if fx.parameters[0].choices:
        u = np.array([2.0])
    np.testing.assert_allclose(fx.unit(fx.values(u)), u, atol=1e-12)
    with pytest.raises(InvalidParameterError, match=name):
        fx.unit({"wrong": 1.0})


def test_model_effects_change_the_named_solver_inputs() -> None:
    p, c = preset("adult"), DropConditions(drop_height_m=0.5, impact_angle_deg=25.0)
    q, _ = effect("skin_stiffness_shift").apply_model(p, c, {"stiffness_factor": 0.8})
    assert q.skin_c10_pa == pytest.approx(0.8 * p.skin_c10_pa)
    assert q.skin_c01_pa == pytest.approx(0.8 * p.skin_c01_pa)
    assert q.skin_relaxation_modulus_pa == p.skin_relaxation_modulus_pa
    q, _ = effect("skin_viscoelasticity").apply_model(
        p, c, {"relaxation_modulus_factor": 1.5, "relaxation_time_factor": 0.7}
    )
    assert q.skin_relaxation_modulus_pa == pytest.approx(1.5 * p.skin_relaxation_modulus_pa)
    assert q.skin_relaxation_time_s == pytest.approx(0.7 * p.skin_relaxation_time_s)
    assert q.skin_c10_pa == p.skin_c10_pa
    q, _ = effect("support_compliance").apply_model(p, c, {"support_compliance_m_per_n": 2e-8})
    assert q.support_stiffness_n_per_m == pytest.approx(5e7)
    assert support_stiffness_n_per_m(0.0) == 0.0  # the solver's "rigid"
    assert support_stiffness_n_per_m(1e-10) == 0.0  # stiffer than the solver's 1e9 N/m limit
    q, _ = effect("friction").apply_model(p, c, {"friction_coefficient": 0.65})
    assert q.friction_coefficient == 0.65
    _, d = effect("drop_height_error").apply_model(p, c, {"drop_height_offset_m": -0.025})
    assert d.drop_height_m == pytest.approx(0.475)
    _, d = effect("impact_misalignment").apply_model(p, c, {"tilt_deg": 3.0, "spin_rad_per_s": 6})
    assert d.impact_angle_deg == 28.0 and d.angular_velocity_rad_per_s == (0.0, 6.0, 0.0)
    with pytest.raises(TypeError, match="model effect"):
        effect("friction").chain({"friction_coefficient": 0.5})
    with pytest.raises(TypeError, match="measurement effect"):
        effect("sensor_gain_error").apply_model(p, c, {"gain": 1.0})


def test_mount_transmissibility_matches_its_closed_form() -> None:
    fs, f0, zeta = 96_000.0, 2800.0, 0.08
    b, a = mount_transmissibility(f0, zeta, fs)
    w0 = 2 * math.pi * f0
    _, h = signal.freqz(b, a, worN=[1.0, f0], fs=fs)
    assert abs(h[0]) == pytest.approx(1.0, abs=1e-6)  # passes the rigid-body acceleration
    peak = math.sqrt(1 + (2 * zeta) ** 2) / (2 * zeta)
    assert abs(h[1]) == pytest.approx(peak, rel=1e-9)  # pre-warped: exact at f0
    for f in (200.0, 1000.0, 2000.0):
        s = 2j * math.pi * f
        analytic = (2 * zeta * w0 * s + w0**2) / (s * s + 2 * zeta * w0 * s + w0**2)
        _, hd = signal.freqz(b, a, worN=[f], fs=fs)
        # bilinear frequency warping away from f0: 0.3 % at 2 kHz, less below
        assert abs(hd[0]) == pytest.approx(abs(analytic), rel=4e-3)
    with pytest.raises(InvalidParameterError, match="frequency_hz"):
        mount_transmissibility(50_000.0, 0.1, fs)


def test_sampling_reproduces_a_band_limited_pulse_and_is_zero_in_free_flight() -> None:
    dt = 1.0e-5
    t = np.arange(600) * dt
    pulse = 300.0 * np.exp(-(((t - 3e-3) / 6e-4) ** 2))
    accel = np.column_stack([0.1 * pulse, 0.0 * pulse, pulse])
    spline = sampled_trace(t, accel, -4e-3, 1e-2, 20_000.0)
    tk = np.linspace(1e-3, 5e-3, 77)
    exact = 300.0 * np.exp(-(((tk - 3e-3) / 6e-4) ** 2))
    np.testing.assert_allclose(spline(tk)[:, 2], exact, atol=1e-3 * 300.0)
    outside = spline(np.array([-3e-3, 9e-3]))
    np.testing.assert_allclose(outside, 0.0, atol=1e-9)


def test_anti_alias_filter_removes_content_above_the_sampling_band() -> None:
    dt = 1.0 / 96_000.0
    t = np.arange(4000) * dt
    tone = np.column_stack([np.sin(2 * math.pi * 15_000.0 * t)] * 3)
    grid, x = anti_aliased(t, tone, t[0] + 0.01, t[-1] - 0.01, 20_000.0)
    middle = (grid > 0.01) & (grid < 0.03)
    assert np.abs(x[middle]).max() < 0.01  # |H|^2 = 1 / (1 + (15/8)^8) = 0.0065
    slow = np.column_stack([np.sin(2 * math.pi * 500.0 * t)] * 3)
    _, y = anti_aliased(t, slow, t[0] + 0.01, t[-1] - 0.01, 20_000.0)
    assert np.abs(y[middle] - slow[np.isin(t, grid[middle])]).max() < 1e-4


def test_fast_cfc_filter_equals_the_j211_filter() -> None:
    rng = np.random.default_rng(3)
    x = rng.normal(size=(400, 3)) + 50.0
    for cfc in (180, 600, 1000):
        np.testing.assert_allclose(fast_cfc_filter(x, 20_000.0, cfc),
                                   cfc_filter(x, 20_000.0, cfc), atol=1e-9)  # fmt: skip
    long = rng.normal(size=(3000, 3))
    np.testing.assert_allclose(fast_cfc_filter(long, 20_000.0, 1000),
                               cfc_filter(long, 20_000.0, 1000), atol=1e-12)  # fmt: skip


def test_lab_processing_applies_filter_gain_and_offset() -> None:
    rng = np.random.default_rng(4)
    x = rng.normal(size=(400, 3))
    settings = ChainSettings(gain=0.95, offset_g=(1.0, -0.5, 2.0), lab_filter="CFC600")
    y = lab_processing(x, 20_000.0, "CFC1000", settings)
    np.testing.assert_allclose(y, 0.95 * cfc_filter(x, 20_000.0, 600) + [1.0, -0.5, 2.0],
                               atol=1e-9)  # fmt: skip
    np.testing.assert_allclose(lab_processing(x, 20_000.0, "none"), x)
    with pytest.raises(InvalidParameterError, match="lab_filter"):
        ChainSettings(lab_filter="CFC100").validate()
    with pytest.raises(InvalidParameterError, match="gain"):
        ChainSettings(gain=-1.0).validate()
    with pytest.raises(InvalidParameterError, match="resonance_damping_ratio"):
        ChainSettings(resonance_hz=3000.0, resonance_damping_ratio=0.0).validate()


def test_chain_output_is_linear_in_the_combined_splines() -> None:
    dt = 1.0e-5
    t = np.arange(500) * dt
    a1 = np.column_stack([np.sin(t * 900.0), np.zeros_like(t), 100 * np.sin(t * 700.0) ** 2])
    a2 = np.column_stack([np.zeros_like(t), np.cos(t * 500.0), 50 * np.sin(t * 300.0) ** 2])
    s1, s2 = (sampled_trace(t, a, -2e-3, 8e-3, 20_000.0) for a in (a1, a2))
    tk = -1e-3 + np.arange(180) / 20_000.0
    both = chain_output([s1, s2], np.array([0.3, -1.2]), tk, 2e-5, 20_000.0, "CFC1000")
    single = (0.3 * chain_output([s1], np.ones(1), tk, 2e-5, 20_000.0, "CFC1000")
              - 1.2 * chain_output([s2], np.ones(1), tk, 2e-5, 20_000.0, "CFC1000"))  # fmt: skip
    np.testing.assert_allclose(both, single, atol=1e-9)


def test_noise_bandwidth_fraction_matches_filtered_white_noise() -> None:
    rng = np.random.default_rng(5)
    white = rng.normal(size=(200_000, 1))
    for cfc in (600, 1000):
        measured = float(np.var(cfc_filter(white, 20_000.0, cfc)))
        assert noise_bandwidth_fraction(f"CFC{cfc}", 20_000.0) == pytest.approx(measured, rel=0.03)
    assert noise_bandwidth_fraction("none", 20_000.0) == 1.0


def test_effect_values_are_validated_by_the_solver() -> None:
    fx = effect("skin_stiffness_shift")
    fx2 = replace(fx, bounds_u=((-50.0, 50.0),))
    with pytest.raises(InvalidParameterError):
        fx2.apply_model(preset("adult"), DropConditions(), fx2.values(np.array([50.0])))


def test_what_the_loop_asks_an_effect_for_its_fit() -> None:
    """Start points, the choices tried and the parameters at a bound come from the effect."""
    offset = effect("sensor_offset")
    assert offset.starts(None) == ((0.0, 0.0, 0.0),)
    # from the quiet segments' mean level, clipped to the -50..50 g range
    assert offset.starts(np.array([1.5, -80.0, 0.25])) == ((1.5, -50.0, 0.25),)
    gain = effect("sensor_gain_error")
    assert gain.starts(np.array([3.0, 3.0, 3.0])) == ((0.0,),)
    assert gain.at_bound(np.array([0.0])) == [] and gain.at_bound(np.array([3.0])) == ["gain"]
    assert gain.values(np.array([3.0]))["gain"] == pytest.approx(1.3)
    filt = effect("filter_mismatch")
    choices = filt.parameters[0].choices
    same = [TestConditions("adult", 0.376, 20_000.0, "CFC1000")] * 2
    mixed = same[:1] + [TestConditions("adult", 0.5, 20_000.0, "CFC600")]
    # the filter every test declares is the current model, not a mismatch
    assert [choices[i] for i in filt.choices_to_try(same)] == ["CFC60", "CFC180", "CFC600", "none"]
    assert filt.choices_to_try(mixed) == list(range(len(choices)))
    assert filt.at_bound(np.array([float(len(choices) - 1)])) == []  # discrete: no bound


def test_each_skin_law_is_an_effect_that_sets_its_constants() -> None:
    """The identification's laws in the library: from the default base (model version 3's
    power-law branch), the seed's law is m = 1 with the branch scaled; the compressible law's
    bulk modulus follows its instantaneous Poisson ratio; the branch stays inside the solver's
    parameter table when the base is near its bound."""
    from headform_lab.effects import LAW_EFFECTS, LIBRARY_NAMES
    from headform_lab.identification import LAWS, SERIES_TIMES_S

    assert set(LAW_EFFECTS) == set(LAWS) and LIBRARY_NAMES == EFFECT_NAMES + tuple(LAWS)
    base, cond = preset("adult"), DropConditions()
    prony = effect("mooney_rivlin_prony")
    q, _ = prony.apply_model(base, cond, prony.values(np.array([0.5, -0.5])))
    assert q.skin_flow_exponent == 1.0
    assert q.skin_relaxation_modulus_pa == pytest.approx(base.skin_relaxation_modulus_pa * 2.0)
    assert q.skin_relaxation_time_s == pytest.approx(base.skin_relaxation_time_s / 2.0)
    comp = effect("compressible_mooney_rivlin_prony")
    v = comp.values(np.zeros(4))
    q, _ = comp.apply_model(base, cond, v)
    g_inst = 2.0 * (q.skin_c10_pa + q.skin_c01_pa) + q.skin_relaxation_modulus_pa
    nu = v["instantaneous_poisson_ratio"]
    assert q.skin_bulk_modulus_pa == pytest.approx(g_inst * 2 * (1 + nu) / (3 * (1 - 2 * nu)))
    stiff = replace(base, skin_relaxation_modulus_pa=9.0e7)
    q, _ = prony.apply_model(stiff, cond, prony.values(np.array([1.0, 0.0])))
    assert q.skin_relaxation_modulus_pa == 1.0e8
    power = effect("mooney_rivlin_power_law_flow")
    assert power.values(np.array([-1.0, 0.0, 0.0]))["skin_flow_exponent"] == 1.0
    series = effect("mooney_rivlin_prony_series")  # its times are the law's: no time factor
    assert "relaxation_time_factor" not in [q.name for q in series.parameters]
    q, _ = series.apply_model(base, cond, series.values(np.zeros(3)))
    assert (q.skin_flow_exponent, q.skin_relaxation_time_3_s) == (1.0, SERIES_TIMES_S[2])
    assert q.skin_relaxation_modulus_pa == base.skin_relaxation_modulus_pa
    assert q.skin_relaxation_modulus_2_pa == pytest.approx(5.0e6)
    for fx in LAW_EFFECTS.values():
        for point in fx.design:
            fx.apply_model(base, cond, fx.values(np.array(point)))  # every design point valid


def test_a_pair_component_restricted_to_a_setup_acts_on_that_setup_only() -> None:
    fx = effect("support_compliance@hand_release_ground_plate+mooney_rivlin_power_law_flow")
    values = fx.values(np.array([1.0, 0.0, 0.0, 0.0]))
    base, cond = preset("adult"), DropConditions()
    for setup, rigid in (("string_rig", True), ("hand_release_ground_plate", False)):
        test = TestConditions("adult", 0.5, 20000.0, "CFC1000", setup=setup)
        q, _ = fx.apply_to_test(test, base, cond, values)
        assert q.skin_flow_exponent == 2.0
        assert (q.support_stiffness_n_per_m == base.support_stiffness_n_per_m) == rigid
    with pytest.raises(InvalidParameterError, match="effect"):
        effect("support_compliance@string_rig+friction")


def test_the_effects_that_keep_the_velocity_change_are_filters_of_unit_static_gain() -> None:
    """The momentum rule of the loop's selection excludes the flagged effects when the data's
    velocity change moved: a mount resonance (even at the bottom of its range, strongly damped)
    keeps a pulse's integral within 0.3 % inside its pulse window, as the lower filter classes
    do on the whole record (their long response leaves a short window: not flagged); a gain
    scales it."""
    keeps = {name for name, fx in EFFECTS.items() if fx.keeps_velocity_change}
    assert keeps == {"sensor_mount_resonance"}
    rate = 20_000.0
    t = np.arange(int(0.08 * rate)) / rate  # the pulse far from the ends (zero-phase filters)
    pulse = np.zeros((t.size, 3))
    on = (t >= 0.03) & (t <= 0.034)
    pulse[on, 2] = 250.0 * np.sin(math.pi * (t[on] - 0.03) / 0.004)
    area = np.trapezoid(pulse[:, 2], t)
    for settings in (ChainSettings(resonance_hz=1000.0, resonance_damping_ratio=0.46),
                     ChainSettings(resonance_hz=9000.0, resonance_damping_ratio=0.04),
                     *(ChainSettings(lab_filter=f"CFC{c}") for c in (60, 180, 600))):  # fmt: skip
        changed = record_chain_change(pulse, rate, "CFC1000", settings)
        assert np.trapezoid(changed[:, 2], t) == pytest.approx(area, rel=1e-3), settings
        assert not np.allclose(changed, pulse, atol=1.0)  # it did reshape the pulse
        if settings.resonance_hz is not None:  # the loop's window: 0.5 ms around the pulse
            window = (t >= 0.0295) & (t <= 0.0345)
            assert np.trapezoid(changed[window, 2], t[window]) == pytest.approx(area, rel=3e-3)
    gained = record_chain_change(pulse, rate, "CFC1000", ChainSettings(gain=0.95))
    assert np.trapezoid(gained[:, 2], t) == pytest.approx(0.95 * area, rel=1e-9)
