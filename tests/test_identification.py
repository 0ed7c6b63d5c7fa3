"""The identification protocol of the skin law (headform_lab.identification)."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import pytest

from headform.params import InvalidParameterError, preset
from headform_lab import identification as ident
from headform_lab.calibration import stored_calibration
from headform_lab.seed_data import lab_drops

SEED_MESH = {"mesh_divisions": 0}
G1_NAME, TAU_NAME = "skin_relaxation_modulus_pa", "skin_relaxation_time_s"
STUDY_PATH = Path(__file__).resolve().parent.parent / "docs" / "identification" / "study.json"
"""The seed's 600-element mesh: half the cost of the default one, enough to test the fits."""


def _drop(height_m: float) -> object:
    return next(d for d in lab_drops() if abs(d.drop_height_m - height_m) < 1e-9)


def test_the_set_up_effect_applies_to_the_drops_of_its_set_up_only() -> None:
    skin = ident.LAWS["mooney_rivlin_prony"]
    values = {"skin_relaxation_modulus_pa": 1.5e7, "skin_relaxation_time_s": 4e-4,
              "support_stiffness_n_per_m": 1e7, "support_damping_ratio": 0.2}  # fmt: skip
    rig, hand = _drop(0.5), _drop(0.95)
    assert (rig.setup, hand.setup) == (ident.STRING_RIG, ident.HAND_RELEASE)
    on_rig = ident.predict(skin, values, rig, ident.GROUND_PLATE, **SEED_MESH)
    rigid = ident.predict(skin, values, rig, None, **SEED_MESH)
    assert (on_rig.peak_g, on_rig.hic36) == (rigid.peak_g, rigid.hic36)
    supported = ident.predict(skin, values, hand, ident.GROUND_PLATE, **SEED_MESH)
    hard = ident.predict(skin, values, hand, None, **SEED_MESH)
    assert supported.peak_g < 0.95 * hard.peak_g  # a plate on a 1e7 N/m spring gives way


def test_ground_plate_damping_ratio_is_that_of_the_plate_on_its_spring() -> None:
    values = {"support_stiffness_n_per_m": 4e7, "support_damping_ratio": 0.3}
    p = ident.GROUND_PLATE.to_params(values)
    c_critical = 2.0 * math.sqrt(p["support_stiffness_n_per_m"] * p["support_mass_kg"])
    assert p["support_damping_n_s_per_m"] == pytest.approx(0.3 * c_critical, rel=1e-12)
    assert p["support_mass_kg"] == ident.GROUND_PLATE_MASS_KG


def test_mullins_and_unbonded_laws_set_their_parameters() -> None:
    """The softening law sets d and m on a virgin skin; the unbonded laws unbond the skin with
    the fitted friction on the core, with a linear or a power-law branch; all refit G1 and tau
    on 376 mm."""
    branch = {"skin_relaxation_modulus_pa": 2e7, "skin_relaxation_time_s": 4e-4}
    mullins = ident.LAWS["mooney_rivlin_prony_mullins"].params(
        {**branch, "skin_mullins_damage": 0.2, "skin_mullins_energy_pa": 3e4}
    )
    assert mullins["skin_mullins_damage"] == 0.2 and mullins["skin_mullins_energy_pa"] == 3e4
    assert mullins["skin_mullins_preconditioning_pa"] == 0.0 and mullins["skin_flow_exponent"] == 1
    for name, flow in (("mooney_rivlin_prony_unbonded", 1.0),
                       ("mooney_rivlin_power_law_unbonded", 1.7)):  # fmt: skip
        law = ident.LAWS[name]
        values = {**branch, "skin_core_friction_coefficient": 0.25, "skin_flow_exponent": flow}
        p = law.params({k: v for k, v in values.items() if k in {c.name for c in law.constants}})
        assert p["skin_bonded"] == 0 and p["skin_core_friction_coefficient"] == 0.25
        assert p["skin_flow_exponent"] == flow
        assert law.certification_constants == (G1_NAME, TAU_NAME)
    assert preset("adult", **p).validate().skin_bonded == 0


def test_compressible_law_has_the_poisson_ratio_it_is_given() -> None:
    values = {"shear_scale": 3.0, "instantaneous_poisson_ratio": 0.25,
              "skin_relaxation_modulus_pa": 2e7, "skin_relaxation_time_s": 3e-4}  # fmt: skip
    p = ident.LAWS["compressible_mooney_rivlin_prony"].params(values)
    g = 2.0 * (p["skin_c10_pa"] + p["skin_c01_pa"]) + p["skin_relaxation_modulus_pa"]
    k = p["skin_bulk_modulus_pa"]
    assert (3 * k - 2 * g) / (2 * (3 * k + g)) == pytest.approx(0.25, rel=1e-12)
    assert p["skin_c01_pa"] / p["skin_c10_pa"] == pytest.approx(5e5 / 6e4)


def test_surface_layer_laws_set_the_layer_and_refit_their_rate_constants_on_376_mm() -> None:
    """The layer on the elastic skin (the seed's MADYMO form) has no relaxation branch and its
    376-only calibration refits the layer's two constants; with a Prony branch it refits the
    branch's, the layer held at the fold's values. A layer that damps lowers the 376 mm peak."""
    layer = {"surface_layer_stiffness_pa_per_m": 2e10, "surface_layer_damping_pa_s_per_m": 3e6}
    elastic = ident.LAWS["mooney_rivlin_surface_layer"]
    p = elastic.params(layer)
    assert p["skin_relaxation_modulus_pa"] == 0.0 and {**p, **layer} == p
    assert set(elastic.certification_constants) == set(layer)
    branch = {"skin_relaxation_modulus_pa": 2e7, "skin_relaxation_time_s": 4e-4}
    both = ident.LAWS["mooney_rivlin_prony_surface_layer"]
    p = both.params({**layer, **branch})
    assert {**p, **layer, **branch} == p
    assert set(both.certification_constants) == set(branch)
    cert = _drop(0.376)
    damped = ident.predict(both, {**layer, **branch}, cert, **SEED_MESH)
    less = {**layer, "surface_layer_damping_pa_s_per_m": 3e5}
    assert damped.peak_g < ident.predict(both, {**less, **branch}, cert, **SEED_MESH).peak_g


def test_jackknife_standard_error_of_four_folds() -> None:
    folds = [{"fitted": {"a": v, "b": 2.0}} for v in (1.0, 2.0, 3.0, 4.0)]
    se = ident.jackknife_standard_errors(folds)
    # mean 2.5, sum of squared deviations 5: sqrt(3/4 x 5)
    assert se["a"] == pytest.approx(math.sqrt(0.75 * 5.0), rel=1e-12)
    assert se["b"] == 0.0


def test_fit_recovers_the_constants_of_drops_made_with_them() -> None:
    """Four drops made by the power-law law with known constants: the fit from the law's
    declared start (G1 2e7 Pa, tau0 0.4 ms, m 1.5) finds those constants. (With the ground plate
    as well, five constants, it gets there too but needs about 400 runs: not in the suite.)"""
    skin = ident.LAWS["mooney_rivlin_power_law_flow"]
    truth = {"skin_relaxation_modulus_pa": 2.8e7, "skin_relaxation_time_s": 3.0e-4,
             "skin_flow_exponent": 1.8}  # fmt: skip
    made = []
    for d in lab_drops():
        r = ident.predict(skin, truth, d, **SEED_MESH)
        made.append(dataclasses.replace(d, lab_peak_g=r.peak_g, lab_hic=r.hic36))
    f = ident.fit(skin, made, **SEED_MESH)
    assert max(abs(r) for r in f.residuals) < 1e-4
    for name, value in truth.items():
        assert f.values[name] == pytest.approx(value, rel=0.01)
    assert not f.at_bound


def test_refused_constants_make_the_fit_step_back_not_fail() -> None:
    broken = ident.SkinLaw(
        "broken", "density out of range", (ident.G1,), lambda v: {"skin_density_kg_per_m3": -1.0}
    )
    f = ident.fit(broken, [_drop(0.376)], None, **SEED_MESH)
    assert f.residuals == [ident.REFUSED_RESIDUAL] * 2


def test_an_unknown_law_is_refused() -> None:
    with pytest.raises(InvalidParameterError, match="law"):
        ident.cross_validate("hyperfoam")


def test_leave_one_height_out_fits_three_drops_and_predicts_the_fourth(monkeypatch) -> None:
    """On the seed's mesh with the seed's law: one fold per drop, each fitted without it, each
    prediction the left-out drop of the fold's own constants (short fits, one least squares of
    the coarse step: the bookkeeping is tested here, the fit's convergence above)."""
    monkeypatch.setattr(ident, "MAX_EVALUATIONS", 4)
    monkeypatch.setattr(ident, "DIFF_STEPS", (0.03,))
    result = ident.cross_validate("mooney_rivlin_prony", None, **SEED_MESH)
    folds = result["folds"]
    assert result["law"] == "mooney_rivlin_prony" and result["setup_effect"] is None
    assert [f["left_out_height_m"] for f in folds] == [d.drop_height_m for d in lab_drops()]
    assert len({f["fitted"]["skin_relaxation_modulus_pa"] for f in folds}) == 4
    fold = folds[1]
    r = ident.predict(ident.LAWS["mooney_rivlin_prony"], fold["fitted"], _drop(0.5), **SEED_MESH)
    assert (fold["peak_g"], fold["hic36"]) == (r.peak_g, r.hic36)
    assert fold["peak_error_pct"] == pytest.approx(100 * (r.peak_g / 301.0 - 1), rel=1e-12)


def test_stored_protocol_reproduces_and_meets_the_bounds() -> None:
    """The default law's stored folds: each left-out drop, re-run from the fold's constants,
    gives the stored figures, and every fold is within 5 % peak and 10 % HIC36; so is the
    376-only calibration's prediction of the 500 mm drop on the rigid plate."""
    cal = stored_calibration()
    skin = ident.LAWS[cal["law"]]
    for fold in cal["folds"]:
        drop = _drop(fold["left_out_height_m"])
        r = ident.predict(skin, fold["fitted"], drop, ident.GROUND_PLATE)
        assert r.peak_g == pytest.approx(fold["peak_g"], rel=1e-6)
        assert r.hic36 == pytest.approx(fold["hic36"], rel=1e-6)
        assert abs(fold["peak_error_pct"]) <= 5.0 and abs(fold["hic36_error_pct"]) <= 10.0
    only = cal["certification_only"]
    row_500 = next(d for d in only["drops"] if d["drop_height_m"] == 0.5)
    r = ident.predict(skin, only["fitted"], _drop(0.5))
    assert r.peak_g == pytest.approx(row_500["peak_g"], rel=1e-6)
    assert abs(row_500["peak_error_pct"]) <= 5.0 and abs(row_500["hic36_error_pct"]) <= 10.0


def test_cross_validate_command_writes_the_folds(tmp_path, monkeypatch) -> None:
    from headform_tools.cli import main

    monkeypatch.setattr(ident, "MAX_EVALUATIONS", 1)  # the command's plumbing, not the fit
    monkeypatch.setattr(ident, "DIFF_STEPS", (0.03,))
    out = tmp_path / "cv.json"
    args = ["validate", "--cross-validate", "--law", "mooney_rivlin_prony", "--no-setup"]
    assert main([*args, "--json", str(out)]) == 0
    result = json.loads(out.read_text())
    assert result["law"] == "mooney_rivlin_prony" and len(result["folds"]) == 4
    assert set(result["folds"][0]) >= {"left_out_height_m", "peak_g", "hic36", "lab_peak_g",
                                       "lab_hic36", "fitted"}  # fmt: skip


def test_meets_bounds_reads_every_fold_and_the_376_only_500_mm_prediction() -> None:
    cal = stored_calibration()  # a protocol result of the default law
    assert ident.meets_bounds(cal)
    worse = json.loads(json.dumps(cal))
    worse["folds"][0]["hic36_error_pct"] = -10.5
    assert not ident.meets_bounds(worse)
    worse = json.loads(json.dumps(cal))
    next(d for d in worse["certification_only"]["drops"] if d["drop_height_m"] == 0.5)[
        "peak_error_pct"
    ] = 5.1
    assert not ident.meets_bounds(worse)
    assert ident.label(cal) == "mooney_rivlin_power_law_flow + ground_plate_support"



def test_the_identification_study_on_file_is_the_study_of_its_candidates() -> None:
    """docs/identification/study.json holds one result per candidate of the study script, in
    its order, each with its mesh; the page renders them (an unbonded skin's on the graded
    mesh, labelled so) and says which meet the bounds."""
    from example_helpers import import_example

    study_script = import_example("identification_study")
    study = json.loads(STUDY_PATH.read_text())
    keys = [(r["law"], r["setup_effect"] is not None, r["mesh"]) for r in study["candidates"]]
    assert keys == list(study_script.CANDIDATES)
    page = study_script.markdown(study)
    assert "| mooney_rivlin_power_law_unbonded + ground_plate_support (graded mesh) | 6 |" in page
    meets = [ident.label(r) for r in study["candidates"] if ident.meets_bounds(r)]
    assert meets == [
        "mooney_rivlin_power_law_flow + ground_plate_support",
        "mooney_rivlin_power_law_unbonded + ground_plate_support (graded mesh)",
    ]
