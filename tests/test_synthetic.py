"""The synthetic measured-data generator: declared conditions, sampling, arbitrary time zero,
pre-trigger noise at the expected level, and each kind of hidden effect where it must show."""

from __future__ import annotations

import math

import numpy as np
import pytest

from headform.params import G_UNIT_M_PER_S2, GRAVITY_M_PER_S2, InvalidParameterError
from headform_lab.effects import EFFECTS, effect, noise_bandwidth_fraction
from headform_lab.measured import contact_onset_s, noise_floor_g, read_dataset
from headform_lab.synthetic import (
    HIDDEN_EFFECTS,
    STANDARD_TESTS,
    SyntheticTest,
    synthetic_dataset,
    write_synthetic_dataset,
)

ONE = (SyntheticTest("adult_0500", "adult", 0.5),)


def test_every_effect_has_a_hidden_size_inside_its_fitted_range() -> None:
    assert set(HIDDEN_EFFECTS) == set(EFFECTS)
    for name, values in HIDDEN_EFFECTS.items():
        fx = effect(name)
        u = fx.unit(values)
        for ui, (lo, hi) in zip(u, fx.bounds_u, strict=True):
            assert lo < ui < hi or fx.parameters[0].choices, (name, ui)


def test_control_set_declares_nominal_conditions_with_noise_and_arbitrary_time_zero() -> None:
    tests = synthetic_dataset(None, seed=7)
    assert [t.name for t in tests] == [s.name for s in STANDARD_TESTS]
    rho = noise_bandwidth_fraction("CFC1000", 20_000.0)
    firsts = []
    for t, spec in zip(tests, STANDARD_TESTS, strict=True):
        c = t.conditions
        assert (c.headform, c.drop_height_m, c.impact_angle_deg) == (
            spec.headform, spec.drop_height_m, spec.impact_angle_deg)  # fmt: skip
        assert c.sample_rate_hz == 20_000.0 and c.filter == "CFC1000"
        assert t.n_samples == 400
        onset = contact_onset_s(t.time_s, t.resultant_g, 0.05 * t.resultant_g.max())
        assert onset - t.time_s[0] > 0.005  # the pre-trigger lasts 5 ms before model zero
        noise = noise_floor_g(t, 0.004)
        for std, mean in zip(noise.axis_std_g, noise.axis_mean_g, strict=True):
            assert std == pytest.approx(1.0 * math.sqrt(rho), rel=0.35)
            assert abs(mean) < 0.5
        firsts.append(t.time_s[0])
    assert len({round(f, 6) for f in firsts}) == len(firsts)  # no common time zero


def test_noise_free_test_conserves_momentum_through_the_chain() -> None:
    (t,) = synthetic_dataset(None, tests=ONE, noise_g=0.0)
    v = math.sqrt(2 * GRAVITY_M_PER_S2 * 0.5)
    delta_v = G_UNIT_M_PER_S2 * np.trapezoid(t.accel_g[:, 2], t.time_s)
    # specific force: impulse / m = v_in + v_out + g * contact time; restitution 0.2..0.7
    # (the default skin's is 0.26 at 500 mm)
    assert 1.2 * v < delta_v < 1.7 * v
    assert np.abs(t.accel_g[:40]).max() < 1e-6  # free fall reads zero before contact
    assert 270.0 < t.resultant_g.max() < 340.0


def test_hidden_measurement_effects_show_where_they_should() -> None:
    (base,) = synthetic_dataset(None, tests=ONE, noise_g=0.0, seed=1)
    (gain,) = synthetic_dataset("sensor_gain_error", tests=ONE, noise_g=0.0, seed=1)
    np.testing.assert_allclose(gain.accel_g, 0.95 * base.accel_g, atol=1e-9)
    np.testing.assert_array_equal(gain.time_s, base.time_s)
    (offset,) = synthetic_dataset("sensor_offset", tests=ONE, noise_g=0.0, seed=1)
    np.testing.assert_allclose(offset.accel_g[:40], np.tile([1.0, -0.6, 1.5], (40, 1)), atol=1e-9)
    (cfc600,) = synthetic_dataset("filter_mismatch", tests=ONE, noise_g=0.0, seed=1)
    assert cfc600.conditions.filter == "CFC1000"  # declared, but filtered at CFC 600
    assert cfc600.resultant_g.max() < base.resultant_g.max()
    (ring,) = synthetic_dataset("sensor_mount_resonance", tests=ONE, noise_g=0.0, seed=1)
    end = np.flatnonzero(base.resultant_g > 0.05 * base.resultant_g.max())[-1]
    after = slice(end + 4, end + 24)  # 0.2 to 1.2 ms after the pulse
    assert np.abs(ring.accel_g[after, 2] - base.accel_g[after, 2]).max() > 1.0  # it rings
    assert np.trapezoid(ring.accel_g[:, 2], ring.time_s) == pytest.approx(
        np.trapezoid(base.accel_g[:, 2], base.time_s), rel=1e-3)  # fmt: skip


def test_hidden_drop_height_error_keeps_the_declared_height_and_changes_delta_v() -> None:
    (base,) = synthetic_dataset(None, tests=ONE, noise_g=0.0)
    (low,) = synthetic_dataset("drop_height_error", tests=ONE, noise_g=0.0)
    assert low.conditions.drop_height_m == 0.5
    ratio = np.trapezoid(low.resultant_g, low.time_s) / np.trapezoid(base.resultant_g, base.time_s)
    assert ratio == pytest.approx(math.sqrt(0.475 / 0.5), abs=0.01)


def test_written_data_set_reads_back_identically(tmp_path) -> None:
    tests = write_synthetic_dataset(tmp_path / "set", "sensor_offset", tests=ONE, seed=2)
    back = read_dataset(tmp_path / "set")
    assert [t.name for t in back] == ["adult_0500"]
    np.testing.assert_array_equal(back[0].accel_g, tests[0].accel_g)
    np.testing.assert_array_equal(back[0].time_s, tests[0].time_s)
    assert "sensor_offset" in (tmp_path / "set" / "README.md").read_text()


def test_bad_generator_input_is_named() -> None:
    with pytest.raises(InvalidParameterError, match="effect"):
        synthetic_dataset("humidity", tests=ONE)
    with pytest.raises(InvalidParameterError, match="values"):
        synthetic_dataset(None, {"gain": 1.1}, tests=ONE)
    with pytest.raises(InvalidParameterError, match="noise_g"):
        synthetic_dataset(None, tests=ONE, noise_g=-1.0)
    with pytest.raises(InvalidParameterError, match="gain"):
        synthetic_dataset("sensor_gain_error", {"gain": -2.0}, tests=ONE)
