"""CSV + JSON sidecar data sets, contact onset and the pre-trigger noise floor."""

from __future__ import annotations

import json
import math
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from headform.params import DropConditions, InvalidParameterError, preset
from headform_lab.iso_mme import write_iso_mme
from headform_lab.measured import (
    contact_onset_s,
    from_model,
    noise_floor_g,
    read_conditions,
    read_dataset,
    read_test,
    write_test,
)
from headform_lab.records import DataFormatError, MeasuredTest, TestConditions

DATA = Path(__file__).parent / "data"
FS_HZ = 20_000.0


def make_test(name: str = "drop", headform: str = "adult", n: int = 300) -> MeasuredTest:
    t = -0.002 + np.arange(n) / FS_HZ
    accel = np.zeros((n, 3))
    inside = (t > 0.0) & (t < 0.006)
    accel[inside, 2] = 150.0 * np.sin(np.pi * t[inside] / 0.006)
    accel[:, 0] = 1e-3 * np.sin(np.arange(n) * 0.37)
    conditions = TestConditions(
        headform=headform, drop_height_m=0.376, sample_rate_hz=FS_HZ, filter="CFC1000"
    )
    return MeasuredTest(name=name, conditions=conditions, time_s=t, accel_g=accel)


@pytest.fixture
def dataset(tmp_path: Path) -> Path:
    folder = tmp_path / "set"
    shutil.copytree(DATA / "csv_dataset", folder)
    return folder


def rewrite_line(path: Path, line_no: int, text: str) -> None:
    lines = path.read_text().splitlines()
    lines[line_no - 1] = text
    path.write_text("\n".join(lines) + "\n")


def expect_error(folder: Path, path: Path, line: int | None, fragment: str) -> None:
    with pytest.raises(DataFormatError) as info:
        read_dataset(folder)
    err = info.value
    assert err.path == path
    assert err.line == line
    assert fragment in str(err)
    prefix = f"{path}:{line}:" if line is not None else f"{path}:"
    assert str(err).startswith(prefix)


def test_fixture_files_match_their_generator(tmp_path: Path) -> None:
    subprocess.run([sys.executable, str(DATA / "make_fixtures.py"), str(tmp_path)], check=True)
    generated = sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*") if p.is_file())
    committed = sorted(
        p.relative_to(DATA)
        for p in DATA.rglob("*")
        if p.is_file() and p.name != "make_fixtures.py" and "__pycache__" not in p.parts
    )
    assert generated == committed
    for rel in generated:
        assert (tmp_path / rel).read_bytes() == (DATA / rel).read_bytes(), rel


def test_read_fixture_dataset_applies_defaults() -> None:
    tests = read_dataset(DATA / "csv_dataset")
    assert [t.name for t in tests] == ["adult_376", "child_376"]
    adult, child = tests
    assert adult.conditions.mass_kg == 4.52
    assert child.conditions.mass_kg == 3.5
    assert child.conditions.diameter_m == 0.165
    assert child.conditions.impact_angle_deg == 0.0
    assert child.conditions.filter == "CFC1000"  # "cfc1000" in the file, canonical here
    assert adult.n_samples == 200 and adult.accel_g.shape == (200, 3)
    assert adult.time_s[0] == -0.002
    # the pulse peak 150 g sits on z at t = 3 ms; x carries 2 % of it plus a 0.015 g ripple
    k = int(np.argmax(adult.resultant_g))
    assert adult.time_s[k] == pytest.approx(0.003, abs=1e-12)
    assert adult.accel_g[k, 2] == pytest.approx(150.0, abs=1e-6)
    assert adult.resultant_g[k] == pytest.approx(math.hypot(150.0, 3.0), abs=0.02)
    assert adult.conditions.drop_conditions().speed_m_per_s == pytest.approx(2.7161, abs=1e-4)
    assert child.conditions.headform_params().mass_kg == 3.5


def test_write_read_round_trip_is_exact(tmp_path: Path) -> None:
    original = make_test(headform="child")
    csv_path = write_test(tmp_path, original)
    back = read_test(csv_path)
    assert back.name == original.name
    assert back.conditions == original.conditions
    assert np.array_equal(back.time_s, original.time_s)
    assert np.array_equal(back.accel_g, original.accel_g)
    assert np.array_equal(back.resultant_g, np.linalg.norm(original.accel_g, axis=1))
    with pytest.raises(FileExistsError):
        write_test(tmp_path, original)
    write_test(tmp_path, original, overwrite=True)


def test_dataset_reads_iso_mme_subfolders(dataset: Path) -> None:
    write_iso_mme(dataset / "model_run", make_test("model_run"))
    names = [t.name for t in read_dataset(dataset)]
    assert names == ["adult_376", "child_376", "model_run"]


def test_header_names_the_columns_in_any_order(dataset: Path) -> None:
    reference = read_test(dataset / "adult_376.csv")
    path = dataset / "adult_376.csv"
    lines = path.read_text().splitlines()
    swapped = [",".join(row.split(",")[i] for i in (0, 1, 3, 2)) for row in lines]
    path.write_text("\n".join(swapped) + "\n")
    assert swapped[0] == "time_s,ax_g,az_g,ay_g"
    assert np.array_equal(read_test(path).accel_g, reference.accel_g)


@pytest.mark.parametrize(
    ("header", "fragment"),
    [
        ("time_s,ax_g,ay_g,accel_z", "unknown column 'accel_z'"),
        ("time_s,ax_g,ay_g,ax_g", "column 'ax_g' repeated"),
        ("ax_g,time_s,ay_g,az_g", "the first column must be time_s"),
        ("time_s,ax_g,ay_g,ar_g", "no az_g column"),
    ],
)
def test_header_mismatch(dataset: Path, header: str, fragment: str) -> None:
    path = dataset / "adult_376.csv"
    rewrite_line(path, 1, header)
    expect_error(dataset, path, 1, f"header mismatch: {fragment}")


def test_non_numeric_cell(dataset: Path) -> None:
    path = dataset / "adult_376.csv"
    rewrite_line(path, 7, "-0.001750,0.1,abc,0.0")
    expect_error(dataset, path, 7, "non-numeric cell 'abc' in column ay_g")


def test_empty_cell_is_non_numeric(dataset: Path) -> None:
    path = dataset / "adult_376.csv"
    rewrite_line(path, 7, "-0.001750,0.1,,0.0")
    expect_error(dataset, path, 7, "non-numeric cell '' in column ay_g")


def test_wrong_column_count(dataset: Path) -> None:
    path = dataset / "adult_376.csv"
    rewrite_line(path, 12, "-0.001500,0.1,0.0")
    expect_error(dataset, path, 12, "wrong column count: expected 4, got 3")


def test_non_monotonic_time(dataset: Path) -> None:
    path = dataset / "adult_376.csv"
    rewrite_line(path, 20, "-0.001200,0.0,0.0,0.0")  # line 19 holds -0.001150
    expect_error(dataset, path, 20, "time not strictly increasing")


@pytest.mark.parametrize("cell", ["nan", "NaN", "inf", "-inf"])
def test_nan_and_inf(dataset: Path, cell: str) -> None:
    path = dataset / "adult_376.csv"
    rewrite_line(path, 30, f"-0.000600,0.0,{cell},0.0")
    expect_error(dataset, path, 30, f"non-finite value '{cell}' in column ay_g")


def test_sample_rate_inconsistent_with_one_step(dataset: Path) -> None:
    path = dataset / "adult_376.csv"
    rewrite_line(path, 40, "-0.000090,0.0,0.0,0.0")  # -0.000100 expected: 20 % early
    expect_error(dataset, path, 40, "inconsistent with the declared sample rate 20000 Hz")


def test_sample_rate_inconsistent_with_time_column(dataset: Path) -> None:
    sidecar = dataset / "adult_376.json"
    data = json.loads(sidecar.read_text())
    data["sample_rate_hz"] = 20100.0  # every step 0.5 % off: only the mean rate shows it
    sidecar.write_text(json.dumps(data))
    expect_error(dataset, dataset / "adult_376.csv", None, "mean sample rate of the time column")


def test_unknown_headform(dataset: Path) -> None:
    sidecar = dataset / "child_376.json"
    sidecar.write_text(sidecar.read_text().replace('"child"', '"toddler"'))
    expect_error(dataset, sidecar, 2, "unknown headform 'toddler'")


def test_unknown_filter(dataset: Path) -> None:
    sidecar = dataset / "child_376.json"
    sidecar.write_text(sidecar.read_text().replace('"cfc1000"', '"CFC2000"'))
    expect_error(dataset, sidecar, 5, "unknown filter 'CFC2000'")


def test_csv_without_json(dataset: Path) -> None:
    (dataset / "child_376.json").unlink()
    expect_error(dataset, dataset / "child_376.csv", None, "CSV without its JSON sidecar")


def test_json_without_csv(dataset: Path) -> None:
    (dataset / "child_376.csv").unlink()
    expect_error(dataset, dataset / "child_376.json", None, "JSON sidecar without its CSV")


def test_missing_json_when_reading_one_test(dataset: Path) -> None:
    (dataset / "adult_376.json").unlink()
    with pytest.raises(DataFormatError, match="adult_376.csv: CSV without its JSON sidecar"):
        read_test(dataset / "adult_376.csv")


def test_invalid_json_names_line(dataset: Path) -> None:
    sidecar = dataset / "adult_376.json"
    sidecar.write_text(sidecar.read_text().replace('"filter": "CFC1000",', '"filter": CFC1000,'))
    expect_error(dataset, sidecar, 6, "invalid JSON")


def test_missing_required_key(dataset: Path) -> None:
    sidecar = dataset / "child_376.json"
    data = json.loads(sidecar.read_text())
    del data["sample_rate_hz"]
    sidecar.write_text(json.dumps(data, indent=2))
    expect_error(dataset, sidecar, None, "missing required key 'sample_rate_hz'")


def test_unknown_key_catches_typos(dataset: Path) -> None:
    sidecar = dataset / "child_376.json"
    sidecar.write_text(sidecar.read_text().replace('"drop_height_m"', '"drop_heigth_m"'))
    expect_error(dataset, sidecar, 3, "unknown key 'drop_heigth_m'")


def test_non_number_value(dataset: Path) -> None:
    sidecar = dataset / "adult_376.json"
    sidecar.write_text(sidecar.read_text().replace("4.52", '"4.52"'))
    expect_error(dataset, sidecar, 7, "'mass_kg' must be a finite number")


def test_out_of_range_value_names_key_line(dataset: Path) -> None:
    sidecar = dataset / "adult_376.json"
    sidecar.write_text(sidecar.read_text().replace("4.52", "45.2"))
    expect_error(dataset, sidecar, 7, "parameter 'mass_kg' = 45.2 is invalid")


def test_non_positive_drop_height(dataset: Path) -> None:
    sidecar = dataset / "adult_376.json"
    sidecar.write_text(sidecar.read_text().replace("0.376", "0"))
    expect_error(dataset, sidecar, 3, "drop_height_m")


def test_unrecognised_file_is_not_skipped(dataset: Path) -> None:
    stray = dataset / "notes.xlsx"
    stray.write_bytes(b"PK")
    expect_error(dataset, stray, None, "unrecognised file")


def test_subfolder_without_mme(dataset: Path) -> None:
    (dataset / "raw").mkdir()
    (dataset / "raw" / "x.dat").write_text("1")
    expect_error(dataset, dataset / "raw", None, "sub-folder without an ISO-MME .mme file")


def test_duplicate_test_names(dataset: Path) -> None:
    write_iso_mme(dataset / "adult_376", make_test("adult_376"))
    with pytest.raises(DataFormatError, match="test name 'adult_376' already used"):
        read_dataset(dataset)


def test_empty_dataset(tmp_path: Path) -> None:
    (tmp_path / "README.md").write_text("nothing yet")
    with pytest.raises(DataFormatError, match="holds no test"):
        read_dataset(tmp_path)


def test_single_sample_record(dataset: Path) -> None:
    path = dataset / "adult_376.csv"
    path.write_text("\n".join(path.read_text().splitlines()[:2]) + "\n")
    expect_error(dataset, path, None, "needs at least 2 samples, has 1")


def test_read_conditions_rejects_non_object(tmp_path: Path) -> None:
    sidecar = tmp_path / "x.json"
    sidecar.write_text("[1, 2]")
    with pytest.raises(DataFormatError, match="x.json:1: the sidecar must be a JSON object"):
        read_conditions(sidecar)


def test_measured_test_validates_arrays() -> None:
    good = make_test()
    with pytest.raises(InvalidParameterError, match="accel_g"):
        MeasuredTest("x", good.conditions, good.time_s, good.accel_g[:, :2])
    with pytest.raises(InvalidParameterError, match="time_s"):
        MeasuredTest("x", good.conditions, good.time_s * 2.0, good.accel_g)
    with pytest.raises(InvalidParameterError, match="name"):
        MeasuredTest("a b", good.conditions, good.time_s, good.accel_g)
    with pytest.raises(ValueError):
        good.accel_g[0, 0] = 1.0  # read-only


def test_contact_onset_of_a_ramp_is_exact() -> None:
    t = np.arange(400) / FS_HZ
    t_contact = 0.004321
    a = np.where(t > t_contact, 1e5 * (t - t_contact), 0.0)  # 100 g per ms
    assert contact_onset_s(t, a, 10.0) == pytest.approx(t_contact + 1e-4, abs=1e-12)
    three = np.column_stack([0.6 * a, np.zeros_like(a), 0.8 * a])
    assert contact_onset_s(t, three, 10.0) == pytest.approx(t_contact + 1e-4, abs=1e-12)


def test_contact_onset_rejects_a_noise_spike() -> None:
    t = np.arange(400) / FS_HZ
    a = np.where(t > 0.01, 1e5 * (t - 0.01), 0.0)
    a[50] = 25.0  # one-sample spike at 2.5 ms
    assert contact_onset_s(t, a, 10.0) == pytest.approx(0.0025 - 0.6 / FS_HZ, abs=1e-12)
    assert contact_onset_s(t, a, 10.0, min_duration_s=2e-4) == pytest.approx(0.0101, abs=1e-12)


def test_contact_onset_errors() -> None:
    t = np.arange(100) / FS_HZ
    with pytest.raises(ValueError, match="no pre-trigger"):
        contact_onset_s(t, np.full(100, 20.0), 10.0)
    with pytest.raises(ValueError, match="never stays"):
        contact_onset_s(t, np.zeros(100), 10.0)
    with pytest.raises(InvalidParameterError, match="threshold_g"):
        contact_onset_s(t, np.zeros(100), -1.0)
    with pytest.raises(InvalidParameterError, match="accel_g"):
        contact_onset_s(t, np.zeros((100, 2)), 1.0)


def test_noise_floor_recovers_offset_and_noise() -> None:
    rng = np.random.default_rng(7)
    n_pre, sigma = 4000, 0.05
    base = make_test(n=n_pre + 300)
    t = base.time_s - base.time_s[0]
    accel = np.zeros_like(base.accel_g)
    since_contact_s = t - n_pre / FS_HZ
    contact = (since_contact_s > 0.0) & (since_contact_s < 0.006)
    accel[contact, 2] = 150.0 * np.sin(np.pi * since_contact_s[contact] / 0.006)
    accel += rng.normal(0.0, sigma, accel.shape)
    accel[:, 2] += 0.2  # sensor zero offset
    test = MeasuredTest("noisy", base.conditions, t, accel)
    floor = noise_floor_g(test, pre_trigger_s=0.19)
    assert floor.n_samples == 3800
    tol = 4.0 * sigma / math.sqrt(floor.n_samples)
    assert floor.axis_mean_g[0] == pytest.approx(0.0, abs=tol)
    assert floor.axis_mean_g[2] == pytest.approx(0.2, abs=tol)
    assert all(s == pytest.approx(sigma, rel=0.05) for s in floor.axis_std_g)
    # E|a|^2 = 3 sigma^2 + offset^2
    assert floor.rms_g == pytest.approx(math.sqrt(3 * sigma**2 + 0.04), rel=0.03)
    assert floor.std_g < floor.rms_g
    with pytest.raises(ValueError, match="reaches past contact onset"):
        noise_floor_g(test, pre_trigger_s=0.21)
    with pytest.raises(InvalidParameterError, match="pre_trigger_s"):
        noise_floor_g(test, pre_trigger_s=2e-4)


def test_model_result_as_measured_test_round_trips_through_iso_mme(tmp_path: Path) -> None:
    from headform.solver import simulate_drop

    params = preset("child", mass_kg=3.45)
    conditions = DropConditions(drop_height_m=0.376)
    result = simulate_drop(params, conditions)
    native = from_model("model_child", result.time_s, result.accel_filtered_g, params, conditions)
    assert native.conditions.sample_rate_hz == pytest.approx(1.0 / result.dt_s, rel=1e-9)
    assert native.conditions.drop_height_m == pytest.approx(0.376, rel=1e-12)
    assert (native.conditions.headform, native.conditions.mass_kg) == ("child", 3.45)
    assert float(np.max(native.resultant_g)) == pytest.approx(result.peak_g, rel=1e-12)
    at_20k = from_model(
        "model_child", result.time_s, result.accel_filtered_g, params, conditions,
        sample_rate_hz=FS_HZ,
    )  # fmt: skip
    assert at_20k.conditions.sample_rate_hz == FS_HZ
    # a CFC 1000 pulse sampled at 20 kHz keeps its peak within a fraction of a percent
    assert float(np.max(at_20k.resultant_g)) == pytest.approx(result.peak_g, rel=5e-3)
    write_iso_mme(tmp_path / "model_child", at_20k)
    back = read_dataset(tmp_path)[0]
    assert back.conditions == at_20k.conditions
    assert np.array_equal(back.accel_g, at_20k.accel_g)
    with pytest.raises(InvalidParameterError, match="time_s/accel_g"):
        from_model("x", result.time_s, result.accel_filtered_g[:, :2], params, conditions)
