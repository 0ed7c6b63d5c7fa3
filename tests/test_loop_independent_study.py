"""examples/loop_independent_study.py on a shortened run: one generator, one pre-trigger, the
control and one hidden effect, a one-effect library (the full study: docs/loop_independent)."""

from __future__ import annotations

import json

import pytest

from example_helpers import import_example
from headform_lab.loop.config import LoopConfig

study = import_example("loop_independent_study")


def test_study_names_the_gain_keeps_the_control_clean_and_writes_its_files(tmp_path) -> None:
    config = LoopConfig(effects=("sensor_gain_error",), joint=False)
    result = study.run_study(tmp_path, generators=("sphere",), pre_triggers_s=(0.001,),
                             hidden_effects=("sensor_gain_error",), config=config)  # fmt: skip
    (series,) = result["series"]
    control, gain = series["sets"]
    assert control["hidden"] is None and control["claimed"] == []
    assert gain["named"] == "sensor_gain_error" and gain["right"]
    assert gain["error_after"]["peak_pct"] <= 0.5 * gain["error_before"]["peak_pct"]
    counts = study.summary(series)
    assert counts == {"single_effect_sets": 1, "without_trace": 0, "named_right": 1,
                      "named_with_trace": 1, "control_clean": True,
                      "error_halved_where_named": 1, "peak_unmoved_where_named": 0,
                      "failed": 0}  # fmt: skip
    assert gain["peak_trace_pct"] == pytest.approx(5.0, rel=1e-6)  # the hidden gain, 0.95
    assert json.loads((tmp_path / "study.json").read_text()) == result
    assert "Named right: **1 of 1**" in (tmp_path / "study.md").read_text()
    assert (tmp_path / "errors.png").stat().st_size > 10_000


def test_a_set_without_a_trace_of_its_effect_is_told_from_one_with() -> None:
    """The sphere does not slip on a vertical drop: its friction set equals the control sample
    for sample (so the right answer there is no claim); a 5 % gain moves the peak by ~12 g."""
    make = study.GENERATORS["sphere"]
    control = make(None, seed=study.DATA_SEED, pre_trigger_s=0.001)
    friction = make("friction", seed=study.DATA_SEED, pre_trigger_s=0.001)
    gain = make("sensor_gain_error", seed=study.DATA_SEED, pre_trigger_s=0.001)
    assert study.trace_g(friction, control) < study.NO_TRACE_G
    assert study.trace_g(gain, control) > 0.04 * max(float(t.resultant_g.max()) for t in control)


def test_an_effect_that_leaves_the_peak_is_judged_on_the_channels() -> None:
    """A tilt without spin turns the sphere's axes: the resultant's peak stays (its change is
    far below the noise's share of a control's peak error) while the lateral channel carries
    the effect, so the error that must halve is the three channels' NRMSE; an error at the
    control's own is as good as the data allow; without a control the peak must halve."""
    make = study.GENERATORS["sphere"]
    control = make(None, seed=study.DATA_SEED, pre_trigger_s=0.001)
    tilted = make("impact_misalignment", seed=study.DATA_SEED, pre_trigger_s=0.001,
                  values={"tilt_deg": 3.0, "spin_rad_per_s": 0.0})  # fmt: skip
    noise = {"peak_pct": 0.09, "nrmse_axes": 0.003}
    assert study.peak_trace_pct(tilted, control) < 0.1 * noise["peak_pct"]
    assert study.trace_g(tilted, control) > 10.0
    entry = {"peak_trace_pct": study.peak_trace_pct(tilted, control),
             "error_before": {"peak_pct": 0.13, "nrmse_axes": 0.016},
             "error_after": {"peak_pct": 0.21, "nrmse_axes": 0.004}}  # fmt: skip
    assert study.halved(entry, noise) and not study.halved(entry)
    entry["error_after"]["nrmse_axes"] = 0.009
    assert not study.halved(entry, noise)
    offset = {"peak_trace_pct": 0.45, "error_before": {"peak_pct": 0.53, "nrmse_axes": 0.006},
              "error_after": {"peak_pct": 0.20, "nrmse_axes": 0.004}}  # fmt: skip
    assert study.halved(offset, {"peak_pct": 0.18, "nrmse_axes": 0.003})  # judged on the peak
    offset["error_after"]["peak_pct"] = 0.3
    assert not study.halved(offset, {"peak_pct": 0.18, "nrmse_axes": 0.003})
    near_noise = {"peak_trace_pct": 0.7, "error_before": {"peak_pct": 0.4, "nrmse_axes": 0.01},
                  "error_after": {"peak_pct": 0.25, "nrmse_axes": 0.01}}  # fmt: skip
    assert study.halved(near_noise, {"peak_pct": 0.3, "nrmse_axes": 0.003})  # at the control's
    assert not study.halved(near_noise, {"peak_pct": 0.2, "nrmse_axes": 0.003})
