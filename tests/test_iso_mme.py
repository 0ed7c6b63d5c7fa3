"""ISO-MME (ISO/TS 13499) reader and writer."""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import numpy as np
import pytest

from headform.params import InvalidParameterError
from headform_lab.iso_mme import ChannelCode, read_iso_mme, write_iso_mme
from headform_lab.records import DataFormatError, MeasuredTest, TestConditions

LAB = Path(__file__).parent / "data" / "iso_mme" / "LAB0376"
FS_HZ = 20_000.0


def make_test(name: str = "sim1", headform: str = "adult", filt: str = "CFC1000") -> MeasuredTest:
    n = 240
    t = -0.0015 + np.arange(n) / FS_HZ
    accel = np.zeros((n, 3))
    inside = (t > 0.0) & (t < 0.006)
    accel[inside, 2] = 170.0 * np.sin(np.pi * t[inside] / 0.006) ** 1.5
    accel[:, 0] = 0.3 * np.sin(np.arange(n) * 0.11)
    accel[:, 1] = -0.2 * np.cos(np.arange(n) * 0.05)
    conditions = TestConditions(
        headform=headform,
        drop_height_m=0.5,
        impact_angle_deg=12.5,
        sample_rate_hz=FS_HZ,
        filter=filt,
        mass_kg=3.55 if headform == "child" else 4.48,
        diameter_m=0.1652,
    )
    return MeasuredTest(name=name, conditions=conditions, time_s=t, accel_g=accel)


@pytest.fixture
def lab(tmp_path: Path) -> Path:
    folder = tmp_path / "LAB0376"
    shutil.copytree(LAB, folder)
    return folder


def edit(path: Path, old: str, new: str, count: int = 1) -> None:
    text = path.read_bytes().decode("cp1252")
    assert text.count(old) >= count, old
    path.write_bytes(text.replace(old, new, count).encode("cp1252"))


def line_of(path: Path, fragment: str) -> int:
    lines = path.read_bytes().decode("cp1252").splitlines()
    return next(i for i, line in enumerate(lines, start=1) if fragment in line)


def expect_error(folder: Path, path: Path, line: int | None, fragment: str, **kwargs) -> None:
    with pytest.raises(DataFormatError) as info:
        read_iso_mme(folder, **kwargs)
    assert info.value.path == path
    assert info.value.line == line
    assert fragment in str(info.value)


def test_channel_code_fields() -> None:
    code = ChannelCode("D0HEAD0000PAACZA")
    assert (code.test_object, code.position, code.main_location) == ("D", "0", "HEAD")
    assert (code.fine_location_1, code.fine_location_2, code.fine_location_3) == ("00", "00", "PA")
    assert (code.dimension, code.direction, code.filter_class) == ("AC", "Z", "A")
    assert ChannelCode.headform_accel("child", "R", "CFC180").code == "D0HEAD0000PCACRC"
    assert ChannelCode.headform_accel("adult", "X", "none").code == "D0HEAD0000PAACX0"
    with pytest.raises(ValueError, match="16 characters"):
        ChannelCode("D0HEAD0000PAACZ")


@pytest.mark.parametrize(
    ("headform", "filt", "fl3", "letter"),
    [("adult", "CFC1000", "PA", "A"), ("child", "CFC180", "PC", "C"), ("child", "none", "PC", "0")],
)
def test_write_read_round_trip(
    tmp_path: Path, headform: str, filt: str, fl3: str, letter: str
) -> None:
    original = make_test(headform=headform, filt=filt)
    mme = write_iso_mme(tmp_path / "sim1", original)
    assert mme == tmp_path / "sim1" / "sim1.mme"
    chn = (tmp_path / "sim1" / "Channel" / "sim1.chn").read_text()
    assert f"Name of channel 003         :D0HEAD0000{fl3}ACZ{letter} /" in chn
    for raw in (tmp_path / "sim1").rglob("*"):
        if raw.is_file():
            assert all(len(line) <= 80 for line in raw.read_text().splitlines()), raw
    back = read_iso_mme(tmp_path / "sim1")
    assert back.name == "sim1"
    assert back.conditions.headform == headform
    assert back.conditions.filter == filt
    assert back.conditions.sample_rate_hz == FS_HZ
    assert back.conditions.drop_height_m == 0.5
    assert back.conditions.impact_angle_deg == 12.5
    assert back.conditions.mass_kg == original.conditions.mass_kg
    assert back.conditions.diameter_m == 0.1652
    assert np.array_equal(back.accel_g, original.accel_g)
    assert np.allclose(back.time_s, original.time_s, rtol=0.0, atol=1e-15)
    with pytest.raises(FileExistsError):
        write_iso_mme(tmp_path / "sim1", original)


def test_written_velocity_is_the_free_fall_speed(tmp_path: Path) -> None:
    write_iso_mme(tmp_path / "sim1", make_test())
    text = (tmp_path / "sim1" / "sim1.mme").read_text()
    speed = float(text.split("Velocity test object 1      :")[1].split()[0])
    assert speed == pytest.approx(math.sqrt(2.0 * 9.81 * 0.5), rel=1e-15)
    channel = (tmp_path / "sim1" / "Channel" / "sim1.004").read_text()
    assert "Data source                 :calculation" in channel  # R is derived
    assert "Channel frequency class     :1000" in channel


def test_read_laboratory_style_file() -> None:
    test = read_iso_mme(LAB)
    assert test.name == "LAB0376"
    c = test.conditions
    assert (c.headform, c.filter, c.sample_rate_hz, c.mass_kg) == ("adult", "CFC1000", FS_HZ, 4.52)
    # no drop height descriptor: the height follows from the impact speed 2.716 m/s
    assert c.drop_height_m == pytest.approx(2.716**2 / (2.0 * 9.81), rel=1e-12)
    assert test.n_samples == 200
    assert test.time_s[0] == pytest.approx(-0.002, abs=1e-15)
    # m/(s*s) converted to g; the laboratory's z points down, so the pulse is negative
    assert test.accel_g[:, 2].min() == pytest.approx(-150.0, abs=1e-6)
    flipped = read_iso_mme(LAB, axes=("+X", "+Y", "-Z"))
    assert flipped.accel_g[:, 2].max() == pytest.approx(150.0, abs=1e-6)
    assert np.array_equal(flipped.accel_g[:, :2], test.accel_g[:, :2])
    swapped = read_iso_mme(LAB, axes=("Y", "X", "-Z"))
    assert np.array_equal(swapped.accel_g[:, 0], test.accel_g[:, 1])


def test_axes_must_be_a_signed_permutation() -> None:
    with pytest.raises(InvalidParameterError, match="axes"):
        read_iso_mme(LAB, axes=("+X", "+X", "+Z"))
    with pytest.raises(InvalidParameterError, match="axes"):
        read_iso_mme(LAB, axes=("+X", "+Y", "+W"))


def test_descriptor_line_without_colon(lab: Path) -> None:
    mme = lab / "LAB0376.mme"
    edit(mme, "Title                       :", "Title                       ")
    expect_error(lab, mme, 6, "not a 'Name :value' descriptor line")


def test_data_format_must_be_iso_mme(lab: Path) -> None:
    mme = lab / "LAB0376.mme"
    edit(mme, ":ISO-MME", ":ASCII")
    expect_error(lab, mme, 1, "not ISO-MME")


def test_repeated_descriptor(lab: Path) -> None:
    mme = lab / "LAB0376.mme"
    edit(mme, "Title  ", "Version")
    with pytest.raises(DataFormatError, match="repeated"):
        read_iso_mme(lab)


def test_sample_count_mismatch(lab: Path) -> None:
    path = lab / "Channel" / "LAB0376.003"
    edit(path, "Number of samples           :200", "Number of samples           :201")
    expect_error(lab, path, line_of(path, "Number of samples"), "declares 201 samples, holds 200")


def test_novalue_sample(lab: Path) -> None:
    path = lab / "Channel" / "LAB0376.004"
    lines = path.read_bytes().decode("cp1252").split("\r\n")
    lines[50] = "NOVALUE"
    path.write_bytes("\r\n".join(lines).encode("cp1252"))
    expect_error(lab, path, 51, "NOVALUE sample")


def test_non_numeric_sample(lab: Path) -> None:
    path = lab / "Channel" / "LAB0376.002"
    lines = path.read_bytes().decode("cp1252").split("\r\n")
    lines[99] = "1.0E+0x"
    path.write_bytes("\r\n".join(lines).encode("cp1252"))
    expect_error(lab, path, 100, "sample '1.0E+0x' is not a number")


def test_channel_code_differs_from_index(lab: Path) -> None:
    path = lab / "Channel" / "LAB0376.003"
    edit(path, ":D0HEAD0000PAACYA", ":D0HEAD0000PAACXA")
    expect_error(lab, path, line_of(path, "Channel code"), "differs from the index's")


def test_unknown_unit(lab: Path) -> None:
    path = lab / "Channel" / "LAB0376.004"
    edit(path, ":m/(s*s)", ":ft/s^2")
    expect_error(lab, path, line_of(path, "Unit"), "unit 'ft/s^2' is not an acceleration unit")


def test_frequency_class_contradicts_code(lab: Path) -> None:
    path = lab / "Channel" / "LAB0376.002"
    edit(path, "Channel frequency class     :1000", "Channel frequency class     :180")
    expect_error(lab, path, line_of(path, "Channel frequency class"), "contradicts filter class")


def test_direction_contradicts_code(lab: Path) -> None:
    path = lab / "Channel" / "LAB0376.002"
    edit(path, "Direction                   :X", "Direction                   :Y")
    expect_error(lab, path, line_of(path, "Direction"), "the channel code says 'X'")


def test_missing_channel_file(lab: Path) -> None:
    (lab / "Channel" / "LAB0376.006").unlink()
    expect_error(lab, lab / "Channel" / "LAB0376.006", None, "ISO-MME file missing")


def test_missing_index(lab: Path) -> None:
    (lab / "Channel" / "LAB0376.chn").unlink()
    expect_error(lab, lab / "Channel" / "LAB0376.chn", None, "ISO-MME file missing")


def test_missing_index_entry(lab: Path) -> None:
    chn = lab / "Channel" / "LAB0376.chn"
    edit(chn, "Name of channel 004", "Name of channel 009")
    expect_error(lab, chn, line_of(chn, "channel 009"), "channel 9 outside 1..6")


def test_no_mme_file(lab: Path) -> None:
    (lab / "LAB0376.mme").unlink()
    expect_error(lab, lab, None, "expected exactly one .mme file, found 0")


def test_missing_lateral_direction_is_read_on_the_recorded_axes(lab: Path) -> None:
    chn = lab / "Channel" / "LAB0376.chn"
    edit(chn, ":D0HEAD0000PAACYA", ":D0HEAD0000PAVEYA")
    test = read_iso_mme(lab)
    assert test.axes == "xz" and np.all(test.accel_g[:, 1] == 0.0)
    assert any("channel(s) Y absent" in n for n in test.notes)


def test_missing_impact_direction(lab: Path) -> None:
    chn = lab / "Channel" / "LAB0376.chn"
    edit(chn, ":D0HEAD0000PAACZA", ":D0HEAD0000PAVEZA")
    expect_error(lab, chn, None, "channel(s) Z missing (the impact axis Z, body z, is required")


def test_several_filter_classes_need_a_choice(lab: Path) -> None:
    chn = lab / "Channel" / "LAB0376.chn"
    edit(chn, "Number of channels          :6", "Number of channels          :7")
    text = chn.read_bytes().decode("cp1252") + "Name of channel 007         :D0HEAD0000PAACZ0\r\n"
    chn.write_bytes(text.encode("cp1252"))
    raw = lab / "Channel" / "LAB0376.007"
    shutil.copy(lab / "Channel" / "LAB0376.004", raw)
    edit(raw, ":D0HEAD0000PAACZA", ":D0HEAD0000PAACZ0")
    edit(raw, "Channel frequency class     :1000", "Channel frequency class     :NOVALUE")
    expect_error(lab, chn, None, "several headform acceleration channels for direction Z")
    assert read_iso_mme(lab, filter_class="A").conditions.filter == "CFC1000"
    z_only = read_iso_mme(lab, filter_class="0")
    assert z_only.axes == "z" and z_only.conditions.filter == "none"


def test_inconsistent_resultant(lab: Path) -> None:
    path = lab / "Channel" / "LAB0376.004"
    lines = path.read_bytes().decode("cp1252").split("\r\n")
    first = next(i for i, line in enumerate(lines) if line.startswith("-1.47"))
    lines[first] = "-1.0E+3"  # z sample changed, the resultant channel not
    path.write_bytes("\r\n".join(lines).encode("cp1252"))
    expect_error(lab, lab / "Channel" / "LAB0376.005", None, "resultant channel differs")


def test_no_headform_channels(lab: Path) -> None:
    chn = lab / "Channel" / "LAB0376.chn"
    for d in "XYZR":
        edit(chn, f":D0HEAD0000PAAC{d}A", f":11HEAD0000H3AC{d}A")
    expect_error(lab, chn, None, "no adult (PA) or child (PC) headform acceleration channel")


def test_unsupported_filter_class(lab: Path) -> None:
    chn = lab / "Channel" / "LAB0376.chn"
    for number, d in enumerate("XYZR", start=2):
        edit(chn, f":D0HEAD0000PAAC{d}A", f":D0HEAD0000PAAC{d}S")
        edit(lab / "Channel" / f"LAB0376.{number:03d}", f"PAAC{d}A", f"PAAC{d}S")
    expect_error(lab, chn, None, "unsupported filter class 'S'")


def test_bad_quantity_unit(lab: Path) -> None:
    mme = lab / "LAB0376.mme"
    edit(mme, "2.716 m/s", "2.716 mph")
    expect_error(lab, mme, line_of(mme, "Velocity"), "unit 'mph' not one of m/s, km/h")


def test_missing_speed_and_height(lab: Path) -> None:
    mme = lab / "LAB0376.mme"
    edit(mme, "2.716 m/s", "NOVALUE")
    expect_error(lab, mme, None, "neither '.Drop height test object 1' nor 'Velocity")


def test_out_of_range_mass_names_its_line(lab: Path) -> None:
    mme = lab / "LAB0376.mme"
    edit(mme, "4.52 kg", "45.2 kg")
    expect_error(lab, mme, line_of(mme, "Mass test object 1"), "'mass_kg' = 45.2")


def test_explicit_time_channel_must_be_uniform(lab: Path) -> None:
    path = lab / "Channel" / "LAB0376.001"
    lines = path.read_bytes().decode("cp1252").split("\r\n")
    first = next(i for i, line in enumerate(lines) if line.startswith("-2.0"))
    lines[first + 100] = f"{float(lines[first + 100]) + 2e-5:.9E}"
    path.write_bytes("\r\n".join(lines).encode("cp1252"))
    expect_error(lab, lab / "Channel" / "LAB0376.002", None, "not uniformly sampled")
