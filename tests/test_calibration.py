"""The one-time calibration on the 376 mm adult drop is recorded and is what the defaults use."""

from __future__ import annotations

import pytest

from headform.params import MODEL_VERSION, HeadformParams, preset
from headform_lab.calibration import certification_targets, stored_calibration
from headform_lab.protocols import certification


def test_defaults_are_the_stored_calibration():
    cal = stored_calibration()
    p = HeadformParams()
    assert cal["law"] == "mooney_rivlin_power_law_flow" and cal["model_version"] == MODEL_VERSION
    for name, value in cal["skin"].items():
        assert getattr(p, name) == pytest.approx(value, rel=1e-4), name
    assert p.support_stiffness_n_per_m == 0.0  # the ground plate is the laboratory's, not ours
    setup = cal["setup_effects"]["hand_release_ground_plate"]
    assert setup["support_mass_kg"] == 20.0 and setup["support_stiffness_n_per_m"] > 0.0
    assert set(cal["jackknife_standard_error"]) >= set(cal["skin"])


def test_calibrated_model_is_within_the_bounds_at_the_calibration_drop():
    """The 376 mm drop is one of the four the constants were fitted on: within the protocol's
    5 % / 10 %, and it is the stored full fit's figure."""
    _, peak, hic = certification_targets()
    row = certification("adult", params=preset("adult"))
    stored = stored_calibration()["full_fit"]["drops"][0]
    assert stored["drop_height_m"] == 0.376
    assert row.result.peak_g == pytest.approx(stored["peak_g"], rel=1e-4)
    assert abs(row.result.peak_g / peak - 1.0) < 0.05
    assert abs(row.result.hic36 / hic - 1.0) < 0.10


def test_child_certifies_above_the_adult_and_peak_falls_with_mass_and_diameter():
    """Constraints on the default of issue 10: both headforms inside their corridors, the
    child's peak above the adult's, and the peak falling with mass and with diameter as in
    seed Tables 6 and 7."""
    adult, child = certification("adult"), certification("child")
    assert adult.passed and child.passed
    assert child.result.peak_g > adult.result.peak_g
    heavier = certification("adult", params=preset("adult", mass_kg=4.6)).result.peak_g
    larger = certification("adult", params=preset("adult", diameter_m=0.170)).result.peak_g
    assert heavier < adult.result.peak_g and larger < adult.result.peak_g


def test_without_the_prony_branch_the_drop_is_underdamped():
    """The seed's finding: hyperelasticity alone rebounds near-elastically, over-predicts HIC."""
    elastic = certification("adult", params=preset("adult", skin_relaxation_modulus_pa=0.0))
    damped = certification("adult")
    assert elastic.result.rebound_m_per_s > 0.9 * 2.716
    assert damped.result.rebound_m_per_s < 0.7 * elastic.result.rebound_m_per_s
    assert elastic.result.hic36 > 1.2 * damped.result.hic36
