"""The reference series (headform_lab.reference, headform_lab.loop.pairing) on data of the
independent generator (a rigid sphere on a Hunt-Crossley contact, not the FE solver): the base
model recalibrated on an effect-free reference series of the same generator, then the loop on a
data set with one hidden effect, and on an effect-free control, each test predicted as its
paired reference record plus the model's change.

Without the pairing (the model's own prediction against the data) the other model form's pulse
shape swamped the effect: the gain was ambiguous with a drop height, the drop height was not
claimed, and the viscoelastic effect was claimed on the control (its peak error 3.3 -> 10.9 %).
The whole library on eleven sets of two generators: examples/loop_independent_study.py."""

from __future__ import annotations

import json
import math
from dataclasses import replace

import pytest

from headform.params import InvalidParameterError, preset
from headform_lab.independent import independent_dataset, write_independent_dataset
from headform_lab.loop.config import LoopConfig
from headform_lab.loop.driver import run_loop
from headform_lab.reference import (
    CALIBRATED,
    FLOW_EXPONENT_BOUNDS,
    RELATIVE_BOUNDS,
    calibrate_base,
    run_with_reference,
    scalar_summary,
)
from headform_lab.synthetic import SyntheticTest
from headform_tools.cli import main

SERIES = (
    SyntheticTest("adult_0376", "adult", 0.376),
    SyntheticTest("adult_0500", "adult", 0.500),
    SyntheticTest("adult_0880", "adult", 0.880),
    SyntheticTest("child_0376", "child", 0.376),
)
EFFECTS = ("sensor_gain_error", "drop_height_error", "support_compliance")
"""Three effects with clear signatures (proportional, delta-v, pulse length), to keep the cost
low; the viscoelastic effect is tried on its own below."""
CONFIG = LoopConfig(effects=EFFECTS, joint=False)


@pytest.fixture(scope="module")
def calibrated() -> tuple[dict[str, float], dict]:
    return calibrate_base(_reference(0.005), CONFIG)


def _reference(pre_s: float):
    return independent_dataset(None, tests=SERIES, seed=11, pre_trigger_s=pre_s)


def _run(hidden: str | None, calibrated, config: LoopConfig = CONFIG, pre_s: float = 0.005):
    data = independent_dataset(hidden, tests=SERIES, seed=3, pre_trigger_s=pre_s)
    values, _ = calibrated
    return run_loop(data, replace(config, base_params=tuple(values.items())),
                    _reference(pre_s)).report  # fmt: skip


def test_calibration_moves_the_base_within_bounds_and_reduces_the_reference_error(
    calibrated,
) -> None:
    values, report = calibrated
    adult = preset("adult")
    assert report["before"] == {n: getattr(adult, n) for n in CALIBRATED}
    assert set(values) == set(CALIBRATED) and report["after"] == values
    for name in CALIBRATED[:2]:
        lo, hi = report["bounds"][name]
        assert lo <= values[name] <= hi
        assert RELATIVE_BOUNDS[0] * 0.999 <= lo / getattr(adult, name)
        assert hi / getattr(adult, name) <= RELATIVE_BOUNDS[1] * 1.001
    assert FLOW_EXPONENT_BOUNDS[0] <= values["skin_flow_exponent"] <= FLOW_EXPONENT_BOUNDS[1]
    # from model version 2's base chi2 and the peak error were halved (peak 8.6 -> 3.3 %); version
    # 3's base is closer to start with: chi2 300 -> 227, peak 4.3 -> 3.3 %, HIC36 9.9 -> 10.2 %
    assert report["chi2_after"] < 0.9 * report["chi2_before"]
    before, after = report["error_before"], report["error_after"]
    assert after["peak_pct"] < before["peak_pct"]
    assert after["hic36_pct"] < before["hic36_pct"] + 1.0
    assert [t["name"] for t in report["per_test"]] == [s.name for s in SERIES]
    for t in report["per_test"]:
        assert set(t["before"]) == set(t["after"]) >= {"peak_pct", "hic36_pct", "nrmse"}


@pytest.mark.parametrize("pre_s", [0.005, 0.001])
def test_control_with_a_reference_claims_nothing_and_its_noise_is_the_floor(
    calibrated, pre_s
) -> None:
    r = _run(None, calibrated, pre_s=pre_s)
    assert r["decision"] == "none" and r["effect"] is None and r["claimed_effects"] == []
    assert r["config"]["base_params"] == calibrated[0]
    # the paired prediction leaves only the two records' noise: chi2 per degree of freedom 1
    assert r["statistics"]["dispersion"] < 1.2
    assert [p["test"] for p in r["pairing"]["pairs"]] == [s.name for s in SERIES]
    assert all(t["noise_floor"]["source"] for t in r["per_test"])


@pytest.mark.parametrize("pre_s", [0.005, 0.001])
def test_support_compliance_is_named_and_halves_the_peak_error(calibrated, pre_s) -> None:
    r = _run("support_compliance", calibrated, pre_s=pre_s)
    assert r["effect"] == "support_compliance" and not r["effect_at_bound"]
    assert r["error_after"]["peak_pct"] <= 0.5 * r["error_before"]["peak_pct"]
    assert r["error_after"]["nrmse"] <= 0.75 * r["error_before"]["nrmse"]
    fitted = r["effects_ranked"][0]["parameters"]["support_compliance_m_per_n"]
    assert fitted == pytest.approx(1.4e-8, rel=0.5)  # the hidden 1.4e-8 m/N


def test_sensor_gain_error_is_named_with_its_size(calibrated) -> None:
    # a measurement effect acts on the paired reference record itself: exact for a gain
    r = _run("sensor_gain_error", calibrated)
    assert r["effect"] == "sensor_gain_error" and r["claimed_effects"] == ["sensor_gain_error"]
    assert r["effects_ranked"][0]["parameters"]["gain"] == pytest.approx(0.95, abs=0.003)
    assert r["error_after"]["peak_pct"] <= 0.2 * r["error_before"]["peak_pct"]
    assert r["statistics"]["dispersion"] < 1.2


def test_drop_height_error_is_named(calibrated) -> None:
    r = _run("drop_height_error", calibrated)
    assert r["effect"] == "drop_height_error"
    assert r["error_after"]["peak_pct"] <= 0.5 * r["error_before"]["peak_pct"]
    # the model's peak grows faster with speed than the sphere's: it needs a smaller offset
    fitted = r["effects_ranked"][0]["parameters"]["drop_height_offset_m"]
    assert -0.035 < fitted < -0.008  # the hidden -25 mm


def test_control_claims_nothing_with_the_viscoelastic_effect_in_the_library(calibrated) -> None:
    r = _run(None, calibrated, LoopConfig(effects=("skin_viscoelasticity",)))
    assert r["decision"] == "none"


def test_a_momentum_change_keeps_a_mount_resonance_from_rivalling_the_skin(calibrated) -> None:
    """The sphere's damping x 1.6 lowers its velocity change by about 9 %; a mount resonance,
    which only reshapes the pulse, fitted the pulse's shape about as well as the viscoelastic
    change and left the decision ambiguous. A filter of unit static gain cannot change the
    momentum: it is no rival there, and the viscoelastic change is named (G1 x ~1.5 for the
    hidden 1.6). On the resonance's own set the velocity change is the reference's: the rule is
    off and the resonance is named."""
    config = LoopConfig(effects=("skin_viscoelasticity", "sensor_mount_resonance"), joint=False)
    r = _run("skin_viscoelasticity", calibrated, config)
    assert r["error_before"]["delta_v_pct"] > 5.0
    assert r["velocity_change_excluded"] == ["sensor_mount_resonance"]
    assert r["effect"] == "skin_viscoelasticity" and r["decision"] == "effect"
    fitted = r["effects_ranked"][0]["parameters"]["relaxation_modulus_factor"]
    assert 1.2 < fitted < 2.0
    r = _run("sensor_mount_resonance", calibrated, config)
    assert r["error_before"]["delta_v_pct"] < 1.0 and r["velocity_change_excluded"] == []
    assert r["effect"] == "sensor_mount_resonance"


def test_an_effect_that_adds_a_velocity_change_the_data_lack_is_not_claimed(calibrated) -> None:
    """The sphere's contact stiffness x 0.8 lowers the peak by 10 % and leaves the velocity
    change (0.3 %); the FE's viscoelastic change fits the pulse (G1 x 1.6, tau x 0.4) but moves
    the velocity change by about 3 %: it changes a dissipation the data do not show, so it is
    not claimed (before the rule it was named, wrongly)."""
    config = LoopConfig(effects=("skin_viscoelasticity",), joint=False)
    r = _run("skin_stiffness_shift", calibrated, config)
    assert r["error_before"]["delta_v_pct"] < 1.0
    assert r["velocity_change_excluded"] == ["skin_viscoelasticity"]
    visco = r["effects_ranked"][0]
    assert visco["delta_bic"] < -100.0 and r["effect"] is None and r["claimed_effects"] == []


def test_scalar_summary_filters_an_unfiltered_record_at_cfc_1000() -> None:
    one = (SyntheticTest("adult_0500", "adult", 0.5),)
    (raw,) = independent_dataset(None, tests=one, noise_g=0.0, declared_filter="none", seed=4)
    (cfc,) = independent_dataset(None, tests=one, noise_g=0.0, declared_filter="CFC1000", seed=4)
    a, b = scalar_summary([raw]).tests[0], scalar_summary([cfc]).tests[0]
    assert a.peak_g == pytest.approx(b.peak_g, rel=0.01)
    assert a.hic36 == pytest.approx(b.hic36, rel=0.01)
    assert (a.hic15, a.conditions.filter) == (None, "none")


def test_reference_errors_are_named() -> None:
    with pytest.raises(InvalidParameterError, match="reference"):
        calibrate_base([], CONFIG)
    with pytest.raises(InvalidParameterError, match="base_params"):
        calibrate_base([], replace(CONFIG, base_params=(("skin_flow_exponent", 2.0),)))
    with pytest.raises(InvalidParameterError, match="base_params"):
        LoopConfig(base_params=(("humidity", 1.0),)).validate()


def test_cli_loop_with_reference_writes_the_calibration(tmp_path, capsys) -> None:
    one = (SyntheticTest("adult_0500", "adult", 0.5),)
    write_independent_dataset(tmp_path / "ref", None, tests=one, seed=5)
    write_independent_dataset(tmp_path / "data", "sensor_gain_error", tests=one, seed=6)
    out = tmp_path / "out"
    assert main(["loop", str(tmp_path / "data"), "--reference", str(tmp_path / "ref"),
                 "--out", str(out), "--effects", "sensor_gain_error"]) == 0  # fmt: skip
    report = json.loads((out / "report.json").read_text())
    cal = report["reference_calibration"]
    assert cal["tests"] == ["adult_0500"] and cal["folder"] == str(tmp_path / "ref")
    assert report["config"]["base_params"] == cal["after"]
    assert math.isfinite(cal["error_after"]["peak_pct"])
    assert "reference" in capsys.readouterr().out
    assert main(["loop", str(tmp_path / "data"), "--reference", str(tmp_path / "nothing"),
                 "--out", str(out)]) == 2  # fmt: skip


def test_run_with_reference_adds_the_calibration_to_the_report() -> None:
    one = (SyntheticTest("adult_0500", "adult", 0.5),)
    ref = independent_dataset(None, tests=one, seed=5)
    data = independent_dataset("sensor_gain_error", tests=one, seed=6)
    r = run_with_reference(data, ref, LoopConfig(effects=("sensor_gain_error",))).report
    assert r["reference_calibration"]["after"] == r["config"]["base_params"]
    assert r["pairing"]["pairs"] == [{"test": "adult_0500", "references": ["adult_0500"]}]
    # one test leaves nothing to leave out: the gain is significant but cannot be claimed
    gain = r["effects_ranked"][0]
    assert gain["delta_bic"] < -100.0 and gain["delta_loo"] is None and r["effect"] is None
