"""What a claim of the measured-data loop must beat (the project's own synthetic data):

- without a reference series, a recalibration of the base model's own skin constants
  (:data:`headform_lab.effects.RECALIBRATION`): a set whose only difference from the base is a
  skin-constant change (the relaxation branch's G1 at 0.35 x, beyond the viscoelastic effect's
  0.5 x bound) claims no other effect, where the loop without that rule claims a compliant
  support; a sensor gain still beats the recalibration;
- each of its effects alone: a declared pair (:data:`headform_lab.effects.JOINT_EFFECTS`) is
  named when the data carry both (a 5 % gain and a -25 mm drop height), and a single effect is
  not turned into a pair;
- the same effect on every test: a support compliance carried by the tests of one declared
  set-up is named on that set-up (``support_compliance@hand_release_ground_plate``).

Configuration ``verify_top=2, refine_rounds=2`` as in tests/test_loop.py, with the pairs fitted
(``joint=True``, the default) except in the set-up test, which is not about pairs.
"""

from __future__ import annotations

import json
from dataclasses import replace

import pytest

from headform_lab.effects import EFFECT_NAMES, JOINT_NAMES, RECALIBRATION, effect
from headform_lab.iso_mme import write_iso_mme
from headform_lab.loop.config import LoopConfig
from headform_lab.loop.dataset import read_scalar_dataset
from headform_lab.loop.driver import run_loop
from headform_lab.measured import read_dataset, write_test
from headform_lab.records import DataFormatError, MeasuredTest
from headform_lab.synthetic import SyntheticTest, synthetic_dataset
from headform_tools.loop_report import markdown

CONFIG = LoopConfig(effects=EFFECT_NAMES, verify_top=2, refine_rounds=2)
SKIN_CHANGE = {"relaxation_modulus_factor": 0.35, "relaxation_time_factor": 1.0}
"""A skin-constant change the viscoelastic effect cannot reach (its G1 range is 0.5x..2x) and
the recalibration can (0.2x..2.5x)."""


def test_a_skin_constant_change_claims_no_other_effect_than_a_recalibration() -> None:
    data = synthetic_dataset("skin_viscoelasticity", SKIN_CHANGE, seed=11)
    r = run_loop(data, CONFIG).report
    rec = r["recalibration"]
    assert rec["name"] == RECALIBRATION.name and rec["verified"] and not rec["at_bound"]
    for key, value in SKIN_CHANGE.items():
        assert rec["parameters"][key] == pytest.approx(value, rel=0.05), key
    assert rec["delta_bic"] < -1000.0 and "none is claimed over it" in rec["finding"]
    # no claim of another effect: only the recalibration's own constants may be named
    assert set(r["claimed_effects"]) <= {"skin_viscoelasticity"}
    assert r["effect"] in (None, "skin_viscoelasticity")
    for e in r["effects_ranked"]:
        if not effect(e["name"]).recalibrates_base:
            assert not e["claimable"] and not e["beats_recalibration"], e["name"]
            assert e["delta_bic_vs_recalibration"] > 10.0
    # without the rule the loop reads the skin change as a compliant support (inside its range,
    # so ranked first, above the viscoelastic effect at its bound) and stays ambiguous between
    # the two: the failure the rule removes
    old = run_loop(data, replace(CONFIG, recalibrate=False, joint=False)).report
    assert old["recalibration"] is None and old["joint_effects_ranked"] == []
    assert old["decision"] == "ambiguous" and old["claimed_effects"] == []
    assert old["ambiguous_between"][0] == "support_compliance"
    support = next(e for e in old["effects_ranked"] if e["name"] == "support_compliance")
    assert support["claimable"] and not support["at_bound"]
    assert "Recalibration of the base model" in markdown(_result(r))


def _result(report: dict) -> object:
    from headform_lab.loop.report import LoopResult

    return LoopResult(report=report, curves=[], scalar=False)


def test_a_sensor_gain_still_beats_the_recalibration() -> None:
    r = run_loop(synthetic_dataset("sensor_gain_error", seed=11), CONFIG).report
    assert (r["effect"], r["claimed_effects"]) == ("sensor_gain_error", ["sensor_gain_error"])
    best = r["effects_ranked"][0]
    # the recalibration explains much of a 5 % gain, the gain explains more by far
    assert r["recalibration"]["delta_bic"] < -1000.0
    assert best["beats_recalibration"] and best["delta_bic_vs_recalibration"] < -100.0
    assert r["config"]["recalibrate"] is True
    # a single effect is not turned into a pair: every pair holding the gain gains nothing
    pairs = {e["name"]: e for e in r["joint_effects_ranked"]}
    assert set(pairs) == {n for n in JOINT_NAMES if set(n.split("+")) <= set(EFFECT_NAMES)}
    for name in ("sensor_gain_error+drop_height_error", "sensor_gain_error+support_compliance"):
        assert pairs[name]["delta_bic_vs_components"] > -10.0, name


def test_two_effects_are_named_together() -> None:
    values = {"gain": 0.95, "drop_height_offset_m": -0.025}
    data = synthetic_dataset("sensor_gain_error+drop_height_error", values, seed=11)
    r = run_loop(data, CONFIG).report
    assert r["decision"] == "effect"
    assert r["claimed_effects"] == ["sensor_gain_error", "drop_height_error"]
    assert r["effect"] in r["claimed_effects"]
    pair = next(e for e in r["joint_effects_ranked"] if e["name"] == "sensor_gain_error+"
                "drop_height_error")  # fmt: skip
    assert pair["verified"] and pair["claimable"] is False  # claimable lists single effects
    assert pair["delta_bic_vs_components"] < -10.0 and pair["delta_loo"] < -10.0
    assert pair["parameters"]["gain"] == pytest.approx(0.95, rel=0.005)
    assert pair["parameters"]["drop_height_offset_m"] == pytest.approx(-0.025, rel=0.1)
    assert r["error_after"] == pair["error_after"]
    assert r["error_after"]["nrmse"] < 0.5 * r["error_before"]["nrmse"]
    assert r["statistics"]["dispersion"] < 2.5
    md = markdown(_result(r))
    assert "Effects found together: `sensor_gain_error` and `drop_height_error`" in md


SETUP_A, SETUP_B = "string_rig", "hand_release_ground_plate"


def _with_setup(tests: list[MeasuredTest], setup: str) -> list[MeasuredTest]:
    return [MeasuredTest(t.name, replace(t.conditions, setup=setup), t.time_s, t.accel_g)
            for t in tests]  # fmt: skip


def test_a_support_compliance_of_one_set_up_is_named_on_that_set_up() -> None:
    low = (SyntheticTest("adult_0376", "adult", 0.376), SyntheticTest("adult_0500", "adult", 0.5))
    high = (SyntheticTest("adult_0880", "adult", 0.88), SyntheticTest("adult_0950", "adult", 0.95))
    data = _with_setup(synthetic_dataset(None, tests=low, seed=5), SETUP_A) + _with_setup(
        synthetic_dataset("support_compliance", tests=high, seed=6), SETUP_B
    )
    effects = ("support_compliance", "drop_height_error", "sensor_gain_error",
               "skin_stiffness_shift")  # fmt: skip
    config = replace(CONFIG, effects=effects, joint=False)
    r = run_loop(data, config).report
    name = f"support_compliance@{SETUP_B}"
    assert (r["effect"], r["claimed_effects"], r["decision"]) == (name, [name], "effect")
    names = {e["name"] for e in r["effects_ranked"]}
    assert {f"{n}@{s}" for n in ("support_compliance", "drop_height_error")
            for s in (SETUP_A, SETUP_B)} <= names  # fmt: skip
    assert not any(n.startswith("sensor_gain_error@") for n in names)  # not a set-up effect
    best = r["effects_ranked"][0]
    assert best["setup"] == SETUP_B
    assert best["parameters"]["support_compliance_m_per_n"] == pytest.approx(1.4e-8, rel=0.1)
    everywhere = next(e for e in r["effects_ranked"] if e["name"] == "support_compliance")
    assert everywhere["delta_bic"] - best["delta_bic"] > 10.0
    assert [t["conditions"]["setup"] for t in r["per_test"]] == [SETUP_A] * 2 + [SETUP_B] * 2
    assert r["error_after"]["nrmse"] < 0.5 * r["error_before"]["nrmse"]


def test_setup_is_read_from_sidecar_scalar_column_and_unknown_keys_are_noted(tmp_path) -> None:
    test = _with_setup(synthetic_dataset(None, tests=(SyntheticTest("a", "adult", 0.376),)),
                       SETUP_A)[0]  # fmt: skip
    write_test(tmp_path / "set", test)
    sidecar = tmp_path / "set" / "a.json"
    values = json.loads(sidecar.read_text())
    assert values["setup"] == SETUP_A
    values["operator"] = "J. Doe"
    sidecar.write_text(json.dumps(values, indent=2))
    (read,) = read_dataset(tmp_path / "set")
    assert read.conditions.setup == SETUP_A
    assert any("unknown sidecar key 'operator'" in n for n in read.notes)
    values["setup"] = 3
    sidecar.write_text(json.dumps(values, indent=2))
    with pytest.raises(DataFormatError, match="'setup' must be a non-empty string"):
        read_dataset(tmp_path / "set")
    folder = tmp_path / "scalar"
    folder.mkdir()
    header = ("name,headform,drop_height_m,impact_angle_deg,sample_rate_hz,filter,peak_g,hic15,"
              "hic36,peak_uncertainty_pct,hic_uncertainty_pct")  # fmt: skip
    (folder / "scalar_results.csv").write_text(
        f"# source: x\n{header},setup\nl1,adult,0.376,0,20000,CFC1000,255,,875,2,5,{SETUP_A}\n"
        "l2,adult,0.88,0,20000,CFC1000,416,,2200,2,5,\n"
    )
    data = read_scalar_dataset(folder)
    assert [t.conditions.setup for t in data.tests] == [SETUP_A, ""]
    assert effect("support_compliance@no_setup").setup == ""
    write_iso_mme(tmp_path / "mme" / "b", replace(test, name="b"))
    write_iso_mme(tmp_path / "mme" / "c", _with_setup([replace(test, name="c")], "")[0])
    assert [t.conditions.setup for t in read_dataset(tmp_path / "mme")] == [SETUP_A, ""]


def test_a_skin_law_is_not_fitted_against_a_reference_series() -> None:
    """A reference series calibrates the base model, whose skin law the data share (one
    headform): with paired tests a law (or a pair holding one) could never be claimed, so it
    is not fitted; without a reference (seed Table 5 from the seed's law) it is."""
    from types import SimpleNamespace

    from headform_lab.loop.selection import fixed_by_reference

    paired = SimpleNamespace(cases=[SimpleNamespace(anchor=None), SimpleNamespace(anchor=len)])
    alone = SimpleNamespace(cases=[SimpleNamespace(anchor=None)])
    for name, law in (("mooney_rivlin_prony", True), ("support_compliance+mooney_rivlin_prony",
                      True), ("mooney_rivlin_surface_layer", True),
                      ("skin_viscoelasticity", False)):  # fmt: skip
        assert fixed_by_reference(paired, name) is law
        assert not fixed_by_reference(alone, name)
