"""Synthetic measured data sets: the current model plus one hidden effect, through a laboratory
measurement chain, with noise, as CSV + JSON sidecar tests.

Each test: the solver's drop at the *actual* conditions (the declared ones with a hidden model
effect applied), its raw accelerometer through the chain of :mod:`headform_lab.effects` (mount
resonance if hidden, anti-alias filter, sampling at ``sample_rate_hz`` with a random sub-sample
phase), white Gaussian noise of ``noise_g`` per axis added at the sampler, the laboratory's CFC
filter (the declared one, or another under a hidden ``filter_mismatch``), gain and zero offset.
The record starts ``pre_trigger_s`` before model time zero (the headform 0.5 mm above the plate)
and its time zero is arbitrary (a random offset). The JSON sidecar declares the nominal
conditions only: the hidden effect is what the loop must find.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from headform.params import DropConditions, HeadformParams, InvalidParameterError
from headform_lab.effects import ChainSettings, Effect, effect, lab_processing, sample_splines
from headform_lab.effects import sampled_trace as _sampled_trace
from headform_lab.loop.simulation import simulate_trace
from headform_lab.measured import write_test
from headform_lab.records import MeasuredTest, TestConditions


@dataclass(frozen=True)
class SyntheticTest:
    """Declared conditions of one synthetic drop."""

    name: str
    headform: str
    drop_height_m: float
    impact_angle_deg: float = 0.0


STANDARD_TESTS: tuple[SyntheticTest, ...] = (
    SyntheticTest("adult_0376", "adult", 0.376),
    SyntheticTest("adult_0500", "adult", 0.500),
    SyntheticTest("adult_0700", "adult", 0.700),
    SyntheticTest("adult_0950", "adult", 0.950),
    SyntheticTest("adult_0500_25deg", "adult", 0.500, 25.0),
)
"""Four vertical drops over the seed's height range and one oblique drop (the GTR 9 tilt)."""

HIDDEN_EFFECTS: dict[str, dict[str, float | str]] = {
    "skin_viscoelasticity": {"relaxation_modulus_factor": 1.5, "relaxation_time_factor": 0.7},
    "skin_stiffness_shift": {"stiffness_factor": 0.8},
    "support_compliance": {"support_compliance_m_per_n": 1.4e-8},
    "friction": {"friction_coefficient": 0.25},
    "drop_height_error": {"drop_height_offset_m": -0.025},
    "impact_misalignment": {"tilt_deg": 3.0, "spin_rad_per_s": 6.0},
    "sensor_gain_error": {"gain": 0.95},
    "sensor_offset": {"offset_x_g": 1.0, "offset_y_g": -0.6, "offset_z_g": 1.5},
    "sensor_mount_resonance": {"frequency_hz": 2800.0, "damping_ratio": 0.08},
    "filter_mismatch": {"lab_filter": "CFC600"},
}
"""One realistic, moderate size of every library effect (the test suite's hidden effects).
Friction is below the declared 0.41: with the kinematic wall the contact patch already sticks at
0.41, so a higher coefficient hardly shows (0.65: +0.2 % peak at 376 mm, +1 % at 950 mm), while
0.25 lets its rim slide (-3.2 % peak at 376 mm, -4.5 % at 950 mm)."""


def synthetic_dataset(
    hidden: str | None,
    values: dict[str, float | str] | None = None,
    *,
    tests: tuple[SyntheticTest, ...] = STANDARD_TESTS,
    **options: object,
) -> list[MeasuredTest]:
    """The tests of one synthetic data set with the effect ``hidden`` (None: noise only).

    ``values`` default to :data:`HIDDEN_EFFECTS` [hidden]; ``options`` (``noise_g``,
    ``sample_rate_hz``, ``declared_filter``, ``pre_trigger_s``, ``record_s``, ``seed``) are
    those of :func:`recorded_dataset`.
    """

    def drop(
        params: HeadformParams, nominal: HeadformParams, conditions: DropConditions
    ) -> tuple[np.ndarray, np.ndarray]:
        trace = simulate_trace(params, conditions)
        return trace.time_s, trace.accel_g

    return recorded_dataset(hidden, values, HIDDEN_EFFECTS, drop, tests=tests, **options)


Drop = Callable[[HeadformParams, HeadformParams, DropConditions], tuple[np.ndarray, np.ndarray]]
"""A generator's drop: (actual params, declared params, actual conditions) -> (time s, body-frame
accelerometer g (n, 3))."""


def recorded_dataset(
    hidden: str | None,
    values: dict[str, float | str] | None,
    sizes: dict[str, dict[str, float | str]],
    drop: Drop,
    *,
    tests: tuple[SyntheticTest, ...] = STANDARD_TESTS,
    noise_g: float = 1.0,
    sample_rate_hz: float = 20_000.0,
    declared_filter: str = "CFC1000",
    pre_trigger_s: float = 0.005,
    record_s: float = 0.020,
    seed: int = 0,
) -> list[MeasuredTest]:
    """The laboratory records of ``tests`` made by a generator's ``drop`` at the conditions with
    the effect ``hidden`` applied (its ``values``, default ``sizes[hidden]``), through the
    measurement chain with noise: the frame both generators share."""
    fx, values, settings = hidden_setup(hidden, values, sizes)
    rng = np.random.default_rng(seed)
    out = []
    for spec in tests:
        declared = TestConditions(
            headform=spec.headform,
            drop_height_m=spec.drop_height_m,
            sample_rate_hz=sample_rate_hz,
            filter=declared_filter,
            impact_angle_deg=spec.impact_angle_deg,
        )
        nominal, conditions = declared.headform_params(), declared.drop_conditions()
        params = nominal
        if fx is not None and fx.is_model:
            params, conditions = fx.apply_model(params, conditions, values)
        time_s, accel_g = drop(params, nominal, conditions)
        out.append(lab_record(
            spec.name, declared, time_s, accel_g, settings, rng,
            noise_g=noise_g, pre_trigger_s=pre_trigger_s, record_s=record_s,
        ))  # fmt: skip
    return out


def hidden_setup(
    hidden: str | None,
    values: dict[str, float | str] | None,
    sizes: dict[str, dict[str, float | str]],
) -> tuple[Effect | None, dict[str, float | str] | None, ChainSettings]:
    """(effect, its values, measurement chain) of a hidden effect; ``values`` default to
    ``sizes[hidden]``; the chain is the declared one unless a measurement effect is hidden (or
    a joint effect with a measurement component, ``A+B`` of
    :data:`headform_lab.effects.JOINT_EFFECTS`)."""
    settings = ChainSettings()
    fx = None
    if hidden is not None:
        fx = effect(hidden)
        values = dict(sizes[hidden] if values is None else values)
        if not fx.is_model:
            settings = fx.chain(values)
        elif fx.components:
            settings = fx.chain_part(fx.unit(values)) or settings
    elif values:
        raise InvalidParameterError("values", values, "None when no effect is hidden")
    return fx, values, settings


def lab_record(
    name: str,
    declared: TestConditions,
    trace_time_s: np.ndarray,
    trace_accel_g: np.ndarray,
    settings: ChainSettings,
    rng: np.random.Generator,
    *,
    noise_g: float,
    pre_trigger_s: float,
    record_s: float,
) -> MeasuredTest:
    """The record a laboratory would make of a drop whose true raw accelerometer (body frame, g,
    model time zero 0.5 mm above the plate, free flight outside the trace) is given on a
    uniform grid: the chain ``settings`` (see the module docstring), a random time zero and
    sub-sample phase, white noise of ``noise_g`` per axis at the sampler, the declared filter."""
    if not (math.isfinite(noise_g) and noise_g >= 0.0):
        raise InvalidParameterError("noise_g", noise_g, ">= 0 g")
    if not (math.isfinite(pre_trigger_s) and 0.0 <= pre_trigger_s < record_s):
        raise InvalidParameterError("pre_trigger_s", pre_trigger_s, f"[0, record_s={record_s})")
    fs = declared.sample_rate_hz
    time_zero_s = float(rng.uniform(-0.02, 0.02))
    n = int(round(record_s * fs))
    first_s = time_zero_s - pre_trigger_s + float(rng.uniform(0.0, 1.0)) / fs
    times = first_s + np.arange(n) / fs
    spline = _sampled_trace(
        trace_time_s, trace_accel_g, times[0] - time_zero_s, times[-1] - time_zero_s, fs, settings
    )
    samples = sample_splines([spline], np.ones(1), times, time_zero_s)
    samples = samples + rng.normal(0.0, noise_g, samples.shape)
    accel = lab_processing(samples, fs, declared.filter, settings)
    return MeasuredTest(name=name, conditions=declared, time_s=times, accel_g=accel)


def write_synthetic_dataset(
    folder: Path | str,
    hidden: str | None,
    values: dict[str, float | str] | None = None,
    **kwargs: object,
) -> list[MeasuredTest]:
    """Write :func:`synthetic_dataset` to ``folder`` (CSV + JSON per test and a README.md that
    names the hidden effect for the reader; the loop does not read it)."""
    tests = synthetic_dataset(hidden, values, **kwargs)
    folder = Path(folder)
    for test in tests:
        write_test(folder, test, overwrite=True)
    shown = values if values is not None else HIDDEN_EFFECTS.get(hidden or "", {})
    (folder / "README.md").write_text(
        "Synthetic data set (headform_lab.synthetic), not a measurement.\n\n"
        f"Hidden effect: {hidden or 'none (noise only)'} {json.dumps(shown)}\n"
        f"Generator settings: {json.dumps({k: v for k, v in kwargs.items()}, default=str)}\n",
        encoding="utf-8",
    )
    return tests

