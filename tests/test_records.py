"""Laboratory-like records: any sample rate of 10-100 kHz, with or without a pre-trigger,
unfiltered or already CFC-filtered (declared or detected), two, three or four columns of axes.

The records come from the synthetic generator (the model's drop through the laboratory chain,
white noise of 1 g per axis at the sampler). After the declared filter, or the loop's CFC 1000
when the record is unfiltered, the noise per axis is ``1 g x sqrt(rho)`` with ``rho`` the
white-noise bandwidth fraction of the filter
(:func:`headform_lab.effects.noise_bandwidth_fraction`).
A standard deviation estimated from N independent Gaussian samples has a relative standard error
of 1 / sqrt(2 N); the noise floor of a record (three axes, ``n_effective`` independent samples
each) must match the injected noise within four of those standard errors.
"""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from headform_lab.effects import EFFECT_NAMES, fast_cfc_filter, noise_bandwidth_fraction
from headform_lab.iso_mme import read_iso_mme, write_iso_mme
from headform_lab.loop.config import LoopConfig
from headform_lab.loop.driver import run_folder, run_loop
from headform_lab.measured import (
    contact_onset_s,
    detect_filter,
    read_dataset,
    read_test,
    write_test,
)
from headform_lab.records import DataFormatError, MeasuredTest
from headform_lab.synthetic import SyntheticTest, synthetic_dataset

NOISE_G = 1.0
TWO = (SyntheticTest("adult_0376", "adult", 0.376), SyntheticTest("adult_0950", "adult", 0.95))
CHEAP = LoopConfig(effects=("sensor_gain_error",), recalibrate=False)
"""One measurement effect and no recalibration candidate: the tests here are about reading
records, the error before and the report of a claim (the recalibration rule is tested in
tests/test_loop_claims.py and in the ranking test below)."""


def _expected_noise_g(declared_filter: str, sample_rate_hz: float) -> float:
    analysis = "CFC1000" if declared_filter == "none" else declared_filter
    return NOISE_G * math.sqrt(noise_bandwidth_fraction(analysis, sample_rate_hz))


def _check_floor(floor: dict, expected_g: float) -> None:
    n_eff = floor["n_effective"]
    assert n_eff >= 8.0
    measured = math.sqrt(np.mean(np.square(floor["axis_std_g"])))
    assert measured == pytest.approx(expected_g, rel=4.0 / math.sqrt(2.0 * 3.0 * n_eff))


@pytest.mark.parametrize("sample_rate_hz", [10_000.0, 20_000.0, 100_000.0])
@pytest.mark.parametrize("declared_filter", ["none", "CFC1000"])
def test_any_pre_trigger_gives_a_noise_floor_at_the_injected_level(
    tmp_path: Path, sample_rate_hz: float, declared_filter: str
) -> None:
    expected_g = _expected_noise_g(declared_filter, sample_rate_hz)
    for pre_trigger_s, source in ((0.0, "free_flight"), (1e-3, "free_flight"),
                                  (5e-3, "pre_trigger")):  # fmt: skip
        folder = tmp_path / f"pre{pre_trigger_s * 1e3:g}ms"
        for test in synthetic_dataset(None, tests=TWO, noise_g=NOISE_G, seed=5,
                                      sample_rate_hz=sample_rate_hz, pre_trigger_s=pre_trigger_s,
                                      declared_filter=declared_filter):  # fmt: skip
            write_test(folder, test)
        r = run_folder(folder, CHEAP).report
        assert r["data"]["noise_floor_sources"] == {source: [t.name for t in TWO]}
        for entry in r["per_test"]:
            floor = entry["noise_floor"]
            assert floor["source"] == source
            # record start to the onset (5 % of the peak): model zero is 0.5 mm above the plate
            assert pre_trigger_s < floor["pre_trigger_s"] < pre_trigger_s + 1e-3
            assert floor["duration_s"] == pytest.approx(floor["n_samples"] / sample_rate_hz,
                                                        rel=0.05)  # fmt: skip
            _check_floor(floor, expected_g)
        # an effect-free set: the model reproduces it to the noise
        assert r["decision"] == "none" and r["error_before"]["peak_pct"] < 1.0


def test_a_record_ending_soon_after_the_pulse_takes_its_noise_from_the_tail(tmp_path) -> None:
    for test in synthetic_dataset(None, tests=TWO, seed=5, pre_trigger_s=1e-3, record_s=6e-3):
        write_test(tmp_path, test)
    r = run_folder(tmp_path, CHEAP).report
    assert r["data"]["noise_floor_sources"] == {"tail": [t.name for t in TWO]}
    for entry in r["per_test"]:
        floor = entry["noise_floor"]
        assert floor["n_samples"] >= 8
        assert any("noise floor: pre-trigger" in n for n in entry["reading_notes"])
        # the later half of the 1.5 ms after the pulse: the filter's smear has decayed
        measured = math.sqrt(np.mean(np.square(floor["axis_std_g"])))
        assert measured == pytest.approx(_expected_noise_g("CFC1000", 20_000.0), rel=0.6)


def _crop(test: MeasuredTest, pre_trigger_s: float, lab_filter: str) -> MeasuredTest:
    """The unfiltered record cut ``pre_trigger_s`` before its contact onset, then filtered by
    the laboratory: the export of a laboratory that triggers later."""
    ar = test.resultant_g
    onset = contact_onset_s(test.time_s, ar, 0.05 * float(ar.max()))
    k = max(int(np.searchsorted(test.time_s, onset - pre_trigger_s)) - 1, 0)
    accel = test.accel_g[k:]
    if lab_filter != "none":
        accel = fast_cfc_filter(accel, test.conditions.sample_rate_hz, int(lab_filter[3:]))
    conditions = replace(test.conditions, filter=lab_filter)
    return MeasuredTest(test.name, conditions, test.time_s[k:], accel)


@pytest.mark.parametrize("lab_filter", ["none", "CFC1000"])
def test_error_before_does_not_depend_on_the_pre_trigger_length(lab_filter: str) -> None:
    """The same samples of an effect-free set, exported 5, 1 and 0 ms before contact.

    What the pre-trigger length may change: the noise floor (pre-trigger or free flight, so the
    weights of the time-shift fit) and, at 0 ms, the 0.5 ms of the pulse window before the
    onset. The error before of an effect-free set is the footprint of the noise; from one noise
    realisation to the next it scatters by 15-45 % of its value (seeds 11, 12, 13: peak
    0.09-0.14 %, HIC 0.12-0.21 %). A dependence below 15 % of the value is at most the
    smallest of that scatter (measured: within 5 % with model version 2's skin, 12 % with
    version 3's shorter pulse); a loop that mis-weighted or mis-aligned a record without a
    pre-trigger would change the errors by their own order.
    """
    base = synthetic_dataset(None, seed=11, declared_filter="none", record_s=0.025)
    reports = {pre: run_loop([_crop(t, pre, lab_filter) for t in base], CHEAP).report
               for pre in (5e-3, 1e-3, 0.0)}  # fmt: skip
    assert set(reports[5e-3]["data"]["noise_floor_sources"]) == {"pre_trigger"}
    assert set(reports[0.0]["data"]["noise_floor_sources"]) == {"free_flight"}
    reference = reports[5e-3]["error_before"]
    for pre in (1e-3, 0.0):
        before = reports[pre]["error_before"]
        for key in ("peak_pct", "hic15_pct", "hic36_pct", "nrmse"):
            assert before[key] == pytest.approx(reference[key], rel=0.15), (pre, key)
        assert 1.0 - before["iso18571"] == pytest.approx(1.0 - reference["iso18571"], rel=0.15)
        assert reports[pre]["decision"] == "none"


def _record(axes: str = "xyz", **kwargs: object) -> MeasuredTest:
    (test,) = synthetic_dataset(None, tests=TWO[:1], seed=5, **kwargs)
    mask = np.array([a in axes for a in "xyz"])
    return replace(test, accel_g=test.accel_g * mask, axes=axes)


def test_two_axis_and_single_axis_records_are_read_and_compared_on_their_axes(tmp_path) -> None:
    for axes in ("xz", "z"):
        folder = tmp_path / axes
        path = write_test(folder, _record(axes, pre_trigger_s=1e-3))
        header = path.read_text().splitlines()[0]
        assert header == "time_s," + ",".join(f"a{a}_g" for a in axes)
        back = read_test(path)
        assert back.axes == axes and np.all(back.accel_g[:, ~back.axis_mask] == 0.0)
        assert any("not recorded" in n for n in back.notes)
        r = run_folder(folder, CHEAP).report
        (entry,) = r["per_test"]
        assert entry["recorded_axes"] == axes and r["decision"] == "none"
        assert entry["noise_floor"]["source"] == "free_flight"
        # the weights count the recorded axes only: chi2 / n_eff stays near 1 on noise alone
        assert 0.6 < r["statistics"]["chi2_none"] / r["statistics"]["n_effective"] < 1.5
        assert r["error_before"]["peak_pct"] < 1.0
        iso = read_iso_mme(write_iso_mme(tmp_path / f"iso_{axes}" / back.name, back).parent)
        assert iso.axes == axes and np.allclose(iso.accel_g, back.accel_g, rtol=0, atol=1e-9)


def test_a_resultant_column_is_checked_against_three_axes_and_else_noted(tmp_path) -> None:
    test = _record()
    path = write_test(tmp_path, test)
    lines = path.read_text().splitlines()
    ar = test.resultant_g.tolist()
    four = [lines[0] + ",ar_g"] + [f"{row},{v!r}" for row, v in zip(lines[1:], ar, strict=True)]
    path.write_text("\n".join(four) + "\n")
    back = read_test(path)
    assert np.array_equal(back.accel_g, test.accel_g) and back.axes == "xyz"
    assert any("checked against the axes" in n for n in back.notes)
    k = int(np.argmax(ar))
    four[k + 1] = f"{lines[k + 1]},{1.05 * ar[k]!r}"
    path.write_text("\n".join(four) + "\n")
    with pytest.raises(DataFormatError) as info:
        read_test(path)
    assert info.value.path == path and info.value.line == k + 2
    assert "resultant column ar_g differs" in str(info.value)
    # z and the resultant: read, the resultant noted as unused
    z_only = [f"{r.split(',')[0]},{r.split(',')[3]},{r.split(',')[4]}" for r in four]
    path.write_text("\n".join(z_only) + "\n")
    back = read_test(path)
    assert back.axes == "z" and any("ar_g not used" in n for n in back.notes)


def test_unknown_sidecar_keys_are_reported_not_refused(tmp_path: Path) -> None:
    path = write_test(tmp_path, _record(pre_trigger_s=1e-3))
    sidecar = path.with_suffix(".json")
    data = json.loads(sidecar.read_text())
    data.update({"operator": "lab A", "mass_kgs": 4.6})
    sidecar.write_text(json.dumps(data, indent=2))
    r = run_folder(tmp_path, CHEAP).report
    notes = r["per_test"][0]["reading_notes"]
    assert any("unknown sidecar key 'operator'" in n for n in notes)
    assert any("'mass_kgs'" in n and "did you mean 'mass_kg'" in n for n in notes)
    assert notes[0] in " ".join(r["data"]["reading_notes"])


@pytest.mark.parametrize(
    ("lab_filter", "sample_rate_hz"),
    [("none", 10_000.0), ("none", 20_000.0), ("none", 100_000.0), ("CFC1000", 10_000.0),
     ("CFC1000", 20_000.0), ("CFC1000", 100_000.0), ("CFC600", 20_000.0),
     ("CFC180", 20_000.0)],
)  # fmt: skip
def test_an_undeclared_filter_is_detected_from_the_noise_and_not_applied_twice(
    tmp_path: Path, lab_filter: str, sample_rate_hz: float
) -> None:
    path = write_test(tmp_path, _record(pre_trigger_s=1e-3, sample_rate_hz=sample_rate_hz,
                                        declared_filter=lab_filter))  # fmt: skip
    sidecar = path.with_suffix(".json")
    data = json.loads(sidecar.read_text())
    del data["filter"]
    sidecar.write_text(json.dumps(data))
    back = read_test(path)
    assert back.conditions.filter == lab_filter and back.filter_source == "detected"
    assert any(f"detected {lab_filter}" in n for n in back.notes)
    if lab_filter in ("none", "CFC1000"):
        r = run_folder(tmp_path, CHEAP).report
        assert r["per_test"][0]["filter_source"] == "detected"
        # filtered once on each side: the model reproduces the record to the noise
        assert r["decision"] == "none" and r["error_before"]["peak_pct"] < 1.0


def test_detection_without_noise_assumes_cfc1000_and_says_so() -> None:
    test = _record(noise_g=0.0)
    found, reason = detect_filter(test.time_s, test.accel_g, 20_000.0)
    assert found == "CFC1000" and "assumed CFC1000" in reason


def test_a_record_exported_from_inside_the_rise_is_aligned_on_half_its_peak(tmp_path) -> None:
    test = _record(pre_trigger_s=0.0)
    ar = test.resultant_g
    k = int(np.flatnonzero(ar > 0.1 * ar.max())[0])
    write_test(tmp_path, replace(test, time_s=test.time_s[k:], accel_g=test.accel_g[k:]))
    r = run_folder(tmp_path, CHEAP).report
    (entry,) = r["per_test"]
    assert any("aligned on the rise through 50%" in n for n in entry["reading_notes"])
    assert r["decision"] == "none" and r["error_before"]["peak_pct"] < 1.0


def test_a_record_without_the_impact_axis_is_refused_naming_the_file(tmp_path) -> None:
    path = write_test(tmp_path, _record("xz"))
    lines = path.read_text().splitlines()
    path.write_text("\n".join(",".join(r.split(",")[:2]) for r in lines) + "\n")
    with pytest.raises(DataFormatError) as info:
        read_dataset(tmp_path)
    assert info.value.path == path and "no az_g column" in str(info.value)


def _gain_set(gain: float, offset_z_g: float = 0.0) -> list[MeasuredTest]:
    tests = synthetic_dataset("sensor_gain_error", {"gain": gain}, seed=12)
    return [replace(t, accel_g=t.accel_g + np.array([0.0, 0.0, offset_z_g])) for t in tests]


def test_a_claim_at_the_bound_of_its_range_is_reported_as_not_clean() -> None:
    inside = run_loop(_gain_set(0.8), CHEAP).report
    assert inside["effect"] == "sensor_gain_error" and inside["effect_at_bound"] == []
    beyond = run_loop(_gain_set(0.6), CHEAP).report  # the gain's range is 0.7..1.3
    assert beyond["effect"] == "sensor_gain_error" and beyond["effect_at_bound"] == ["gain"]
    assert beyond["effects_ranked"][0]["parameters"]["gain"] == pytest.approx(0.7)


def test_claims_inside_their_range_rank_above_claims_at_a_bound() -> None:
    """A gain beyond its range and a zero offset inside it: both claimable on their own; the
    offset ranks first though the gain explains far more, and the result is ambiguous (the
    better-scoring gain rivals it) rather than a claim of the saturated gain. The ranking
    without the recalibration rule; with it (the default without a reference) the offset,
    fitted at -6.8 g for the hidden +2 g as it absorbs the gain, explains less than a
    recalibration of the skin and is not claimable, and the gain is claimed, not clean."""
    config = LoopConfig(effects=("sensor_gain_error", "sensor_offset"))
    data = _gain_set(0.6, offset_z_g=2.0)
    default = run_loop(data, config).report
    offset = next(e for e in default["effects_ranked"] if e["name"] == "sensor_offset")
    assert not offset["claimable"] and offset["delta_bic_vs_recalibration"] > 10.0
    assert (default["effect"], default["effect_at_bound"]) == ("sensor_gain_error", ["gain"])
    r = run_loop(data, replace(config, recalibrate=False)).report
    first, second = r["effects_ranked"][:2]
    assert first["claimable"] and second["claimable"]
    assert (first["name"], first["at_bound"]) == ("sensor_offset", [])
    assert (second["name"], second["at_bound"]) == ("sensor_gain_error", ["gain"])
    assert second["delta_bic"] < first["delta_bic"] - 10.0
    assert r["decision"] == "ambiguous" and r["effect"] is None
    assert r["ambiguous_between"] == ["sensor_offset", "sensor_gain_error"]


def test_a_set_of_mixed_sample_rates_weighs_each_test_with_its_own_chain_noise() -> None:
    """Noise of 1 g at the sampler is 0.59 g after CFC 1000 at 10 kHz and 0.19 g at 100 kHz:
    one pool for the set would weigh the 10 kHz residuals 1.8 times and the 100 kHz ones 0.18
    times their noise. Pooled per chain, chi2 / n_eff of every test is near 1."""
    tests = [replace(t, name=f"{t.name}_{round(fs / 1000)}k")
             for fs in (10_000.0, 100_000.0)
             for t in synthetic_dataset(None, tests=TWO, seed=9, sample_rate_hz=fs)]  # fmt: skip
    r = run_loop(tests, CHEAP).report
    groups = r["statistics"]["noise_floor_groups"]
    assert [(g["sample_rate_hz"], len(g["tests"])) for g in groups] == [(1e4, 2), (1e5, 2)]
    for g in groups:
        level = math.sqrt(np.mean(np.square(g["axis_g"])))
        assert level == pytest.approx(_expected_noise_g("CFC1000", g["sample_rate_hz"]), rel=0.2)
    rho = r["statistics"]["noise_bandwidth_fraction"]
    for entry, test, fraction in zip(r["per_test"], tests, rho, strict=True):
        assert 0.6 < entry["chi2_before"] / (fraction * 3 * test.n_samples) < 1.6, entry["name"]
    assert r["decision"] == "none"


def test_an_offset_is_found_in_records_that_start_1_ms_before_contact() -> None:
    """The offset's fit starts from the noise floor's zero level: here the free flight's (the
    series effects of the library, as in tests/test_loop.py; no pairs of effects)."""
    r = run_loop(synthetic_dataset("sensor_offset", seed=11, pre_trigger_s=1e-3),
                 LoopConfig(effects=EFFECT_NAMES, verify_top=2, refine_rounds=2,
                            joint=False)).report  # fmt: skip
    assert set(r["data"]["noise_floor_sources"]) == {"free_flight"}
    assert (r["effect"], r["effect_at_bound"]) == ("sensor_offset", [])
    fitted = r["effects_ranked"][0]["parameters"]
    for key, value in {"offset_x_g": 1.0, "offset_y_g": -0.6, "offset_z_g": 1.5}.items():
        assert fitted[key] == pytest.approx(value, abs=0.15), key
    assert r["error_after"]["nrmse"] < 0.5 * r["error_before"]["nrmse"]
