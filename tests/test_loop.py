"""The measured-data loop on data with an undeclared effect: for every effect of the library it
names the effect, recovers its size and reduces the error; on noise alone it claims nothing.
Also: scalar data sets (the seed's Table 5), ISO-MME input, the report and the CLI.

Coarse but honest configuration (time): the two best-ranked model effects are verified by
simulation with two surrogate corrections (``verify_top=2, refine_rounds=2``); the others keep
their surrogate score. The declared pairs of effects are not fitted here (``joint=False``: a
single hidden effect, and the pairs are tests/test_loop_claims.py's); the recalibration rule
is on, as by default without a reference series: every claim here beats it too (the
viscoelastic effect, which changes only the recalibrated constants, is exempt).
Simulations are cached across the tests of this module.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from example_helpers import import_example
from headform.metrics import hic
from headform_lab.effects import EFFECT_NAMES
from headform_lab.iso_mme import write_iso_mme
from headform_lab.loop.config import LoopConfig
from headform_lab.loop.dataset import read_scalar_dataset
from headform_lab.loop.driver import run_folder, run_loop
from headform_lab.protocols import validation
from headform_lab.records import DataFormatError
from headform_lab.seed_data import lab_drops
from headform_lab.synthetic import HIDDEN_EFFECTS, SyntheticTest, synthetic_dataset
from headform_tools.cli import main

CONFIG = LoopConfig(effects=EFFECT_NAMES, verify_top=2, refine_rounds=2, joint=False)
ROOT = Path(__file__).resolve().parents[1]
TABLE5 = ROOT / "examples" / "data" / "seed_table5"
SCALAR_HEADER = (
    "name,headform,drop_height_m,impact_angle_deg,sample_rate_hz,filter,peak_g,hic15,hic36,"
    "peak_uncertainty_pct,hic_uncertainty_pct"
)
TOLERANCE = {
    "relaxation_modulus_factor": 0.1, "relaxation_time_factor": 0.1, "stiffness_factor": 0.02,
    "support_compliance_m_per_n": 0.1, "friction_coefficient": 0.1,
    "drop_height_offset_m": 0.1, "tilt_deg": 0.1, "spin_rad_per_s": 0.2, "gain": 0.005,
    "offset_x_g": 0.15, "offset_y_g": 0.25, "offset_z_g": 0.1, "frequency_hz": 0.03,
    "damping_ratio": 0.15,
}  # fmt: skip
"""Relative tolerance on each recovered parameter (noise 1 g at the sampler, 5 tests)."""
ISSUE_KEYS = ("peak_pct", "hic15_pct", "hic36_pct", "nrmse", "iso18571")


@pytest.mark.parametrize("hidden", list(HIDDEN_EFFECTS))
def test_loop_names_the_hidden_effect_and_reduces_the_error(hidden: str) -> None:
    r = run_loop(synthetic_dataset(hidden, seed=11), CONFIG).report
    assert (r["effect"], r["decision"]) == (hidden, "effect"), r["effects_ranked"][:3]
    best, runner_up = r["effects_ranked"][:2]
    assert best["name"] == hidden and best["verified"] and best["claimable"]
    assert best["delta_loo"] < -10.0 and runner_up["delta_bic"] - best["delta_bic"] > 10.0
    for key, value in HIDDEN_EFFECTS[hidden].items():
        fitted = best["parameters"][key]
        if isinstance(value, str):
            assert fitted == value
        else:
            assert fitted == pytest.approx(value, rel=TOLERANCE[key]), key
    before, after = r["error_before"], r["error_after"]
    assert after == best["error_after"]
    assert after["nrmse"] < 0.5 * before["nrmse"]
    assert after["peak_pct"] < before["peak_pct"] and after["hic15_pct"] < before["hic15_pct"]
    assert after["iso18571"] > before["iso18571"]
    assert r["statistics"]["dispersion"] < 2.5  # the effect explains the data to the noise
    chi2 = [(t["chi2_before"], t["chi2_after"]) for t in r["per_test"]]
    assert sum(a for _, a in chi2) < sum(b for b, _ in chi2)


def test_control_set_with_noise_only_claims_nothing() -> None:
    r = run_loop(synthetic_dataset(None, seed=11), CONFIG).report
    assert r["effect"] is None and r["decision"] == "none"
    assert all(e["delta_bic"] > -10.0 for e in r["effects_ranked"])
    assert r["error_after"] == r["error_before"]
    assert r["error_before"]["peak_pct"] < 0.5 and r["error_before"]["iso18571"] > 0.99
    assert 0.8 < r["statistics"]["chi2_none"] / r["statistics"]["n_effective"] < 1.3
    # the report carries at least the issue's keys
    assert {"effect", "effects_ranked", "error_before", "error_after", "per_test"} <= set(r)
    assert set(ISSUE_KEYS) <= set(r["error_before"]) and set(ISSUE_KEYS) <= set(r["error_after"])
    for entry in r["effects_ranked"]:
        assert {"name", "parameters", "score", "error_after"} <= set(entry)
    assert len(r["per_test"]) == 5 and json.loads(json.dumps(r)) == r


def test_loop_reads_iso_mme_tests(tmp_path: Path) -> None:
    for test in synthetic_dataset("sensor_gain_error", seed=12):
        write_iso_mme(tmp_path / "set" / test.name, test)
    config = LoopConfig(effects=("sensor_gain_error", "sensor_offset", "filter_mismatch"))
    r = run_folder(tmp_path / "set", config).report
    assert r["effect"] == "sensor_gain_error"
    assert r["effects_ranked"][0]["parameters"]["gain"] == pytest.approx(0.95, rel=0.005)


def _scalar_set(folder: Path, heights: tuple[float, ...], gain: float) -> Path:
    """Scalar results of the model's own noise-free records (times a gain)."""
    specs = tuple(SyntheticTest(f"t{round(h * 1000)}", "adult", h) for h in heights)
    rows = [SCALAR_HEADER]
    for t in synthetic_dataset(None, tests=specs, noise_g=0.0):
        ar = gain * t.resultant_g
        rows.append(f"{t.name},adult,{t.conditions.drop_height_m},0,20000,CFC1000,"
                    f"{ar.max():.6g},,{hic(t.time_s, ar, 0.036).value:.6g},2,5")  # fmt: skip
    folder.mkdir(parents=True)
    (folder / "scalar_results.csv").write_text("# source: test\n" + "\n".join(rows) + "\n")
    return folder


def test_scalar_control_claims_nothing_and_a_scalar_gain_is_not_separable(tmp_path) -> None:
    heights = (0.376, 0.5, 0.88, 0.95)
    r = run_folder(_scalar_set(tmp_path / "ok", heights, 1.0), CONFIG).report
    assert r["decision"] == "none" and r["error_before"]["peak_pct"] < 0.5
    assert r["error_before"]["nrmse"] is None  # no time history
    assert set(r["not_identifiable_from_data"]) == {
        "impact_misalignment", "sensor_offset", "sensor_mount_resonance"}  # fmt: skip
    r = run_folder(_scalar_set(tmp_path / "gain", heights, 0.9), CONFIG).report
    best = r["effects_ranked"][0]
    assert best["name"] == "sensor_gain_error"
    assert best["parameters"]["gain"] == pytest.approx(0.9, rel=0.005)
    # peak and HIC of four drops barely tell a gain from a softer, more damped skin: with model
    # version 2's skin the loop stayed ambiguous between them, with version 3's it names the gain
    if r["decision"] == "ambiguous":
        assert "sensor_gain_error" in r["ambiguous_between"]
    else:
        assert (r["decision"], r["effect"]) == ("effect", "sensor_gain_error")


def test_table5_data_set_is_the_seed_table() -> None:
    data = read_scalar_dataset(TABLE5)
    assert [s for s in data.sources if "Table 5" in s]
    rows = lab_drops()
    assert len(data.tests) == len(rows)
    for test, row in zip(data.tests, rows, strict=True):
        assert test.conditions.drop_height_m == row.drop_height_m
        assert (test.peak_g, test.hic36, test.hic15) == (row.lab_peak_g, row.lab_hic, None)


def test_loop_on_seed_table5_finds_what_overpredicts_the_high_drops(tmp_path) -> None:
    """The loop's "before" errors are the validation table's (the same model, through the
    20 kHz chain); its best candidate cuts the over-prediction of the high drops but leaves a
    misfit above the stated repeatability (whether it is claimed depends on the model of the
    day: with today's calibration the best, friction, scores dBIC -9.9, just short of -10)."""
    r = run_folder(TABLE5, CONFIG).report
    validation_errors = {
        f"lab_{round(row.drop_height_m * 1000):04d}": (row.peak_error_pct, row.hic_error_pct)
        for row in validation()
    }
    for test in r["per_test"]:
        peak, hic36 = validation_errors[test["name"]]
        assert test["before"]["peak_pct"] == pytest.approx(peak, abs=0.5)
        assert test["before"]["hic36_pct"] == pytest.approx(hic36, abs=1.0)
    best = r["effects_ranked"][0]
    assert best["delta_bic"] < -5.0
    assert best["error_after"]["hic36_pct"] < 0.7 * r["error_before"]["hic36_pct"]
    assert best["error_after"]["peak_pct"] < 0.8 * r["error_before"]["peak_pct"]
    assert r["statistics"]["dispersion"] > 1.0  # what is left exceeds the stated repeatability
    # stated before any claim: on the rigid plate the base model over-predicts the fast
    # (hand-release) drops, a speed dependence no effect common to all four drops removes
    mismatch = r["base_mismatch"]["adult"]
    assert mismatch["n_tests"] == 4 and mismatch["peak_trend_pct_per_m_per_s"] > 5.0
    assert "speed dependence" in mismatch["finding"]


def test_table5_from_the_seed_law_is_traced_to_the_hand_release_support() -> None:
    """Issue 10 item 7: from the seed's law (one linear Prony branch calibrated on the 376 mm
    drop alone, model version 2's skin) the base over-predicts the hand-release drops by
    25-27 % peak; with the default law among the candidates, the loop names a compliant support
    under those two drops (the identification's ground plate, fitted with the law: 6.9e7 N/m;
    here about 5.6e7 N/m on the loop's 5 kg plate), which cuts the peak error by more than
    half and beats a recalibration of the base's own branch. The pairs are fitted (as by
    default): the best pair sets the overdispersion; without them the support, the support on
    every drop and the law are within the ambiguity margin."""
    config = LoopConfig.for_base_law(
        "mooney_rivlin_prony", verify_top=2, refine_rounds=2,
        effects=("support_compliance", "sensor_gain_error", "mooney_rivlin_power_law_flow"),
    )  # fmt: skip
    r = run_folder(TABLE5, config).report
    assert r["config"]["base_law"] == "mooney_rivlin_prony"
    assert r["effect"] == "support_compliance@hand_release_ground_plate"
    assert r["effect_at_bound"] == []
    assert r["error_after"]["peak_pct"] < 0.3 * r["error_before"]["peak_pct"]
    assert 4e7 < r["model_change"]["hand_release_ground_plate.support_stiffness_n_per_m"] < 9e7
    ranked = {c["name"]: c for c in r["effects_ranked"]}
    assert ranked["mooney_rivlin_power_law_flow"]["delta_bic"] < -10.0


def test_scalar_reader_names_file_and_line(tmp_path: Path) -> None:
    folder = tmp_path / "s"
    folder.mkdir()
    path = folder / "scalar_results.csv"
    good = "lab1,adult,0.376,0,20000,CFC1000,255,,875,2,5"
    cases = {
        f"{SCALAR_HEADER}\n{good}\n": (1, "source"),
        f"# source: x\nname,peak\n{good}\n": (2, "header"),
        f"# source: x\n{SCALAR_HEADER}\nlab1,adult,0.376,0,20000,CFC1000,lots,,875,2,5\n": (
            3, "peak_g"),
        f"# source: x\n{SCALAR_HEADER}\nlab1,adult,0.376,0,20000,CFC1000,255,,,2,5\n": (
            3, "hic15 or hic36"),
        f"# source: x\n{SCALAR_HEADER}\n{good}\n{good}\n": (4, "repeated"),
        f"# source: x\n{SCALAR_HEADER}\nlab1,robot,0.376,0,20000,CFC1000,255,,875,2,5\n": (
            3, "headform"),
    }  # fmt: skip
    for text, (line, fragment) in cases.items():
        path.write_text(text)
        with pytest.raises(DataFormatError, match=fragment) as info:
            read_scalar_dataset(folder)
        assert info.value.line == line and info.value.path == path
    path.write_text(f"# source: x\n{SCALAR_HEADER}\n{good}\n")
    (folder / "extra.csv").write_text("x\n")
    with pytest.raises(DataFormatError, match="only scalar_results.csv"):
        run_folder(folder)


def test_cli_loop_writes_the_report(tmp_path: Path, capsys) -> None:
    from headform_lab.synthetic import write_synthetic_dataset

    write_synthetic_dataset(tmp_path / "data", "sensor_offset", seed=13)
    out = tmp_path / "report"
    rc = main(["loop", str(tmp_path / "data"), "--out", str(out), "--effects",
               "sensor_offset,sensor_gain_error,drop_height_error", "--verify-top", "1",
               "--refine-rounds", "0"])  # fmt: skip
    assert rc == 0
    assert "effect sensor_offset" in capsys.readouterr().out
    for name in ("report.json", "report.md", "overlay.png", "residual.png"):
        assert (out / name).stat().st_size > 1000
    report = json.loads((out / "report.json").read_text())
    assert report["effect"] == "sensor_offset"
    md = (out / "report.md").read_text()
    assert "`sensor_offset`" in md and "| before |" in md and "overlay.png" in md
    assert np.isfinite(report["wall_s"])
    (tmp_path / "data" / "adult_0376.csv").write_text("time_s,ax_g,ay_g,az_g\n0,1,2\n")
    assert main(["loop", str(tmp_path / "data"), "--out", str(out)]) == 2
    assert "adult_0376.csv:2" in capsys.readouterr().err


def test_close_the_loop_example(tmp_path: Path) -> None:
    close_the_loop = import_example("close_the_loop").close_the_loop
    report = close_the_loop(tmp_path, hidden="filter_mismatch", show_plot=False,
                            effects=("filter_mismatch", "sensor_mount_resonance"))  # fmt: skip
    assert report["effect"] == "filter_mismatch"
    assert (tmp_path / "report" / "report.md").is_file()
