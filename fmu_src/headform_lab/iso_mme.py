"""ISO-MME (ISO/TS 13499) reader and writer for headform impactor drop tests.

Layout of one test folder ``TEST`` (ISO/TS 13499 and its reference electronic documents, RED A
for the files, RED B for the channel codes; the REDs are not freely available, so the fields
used here were checked against public material: the test fixtures and parser of the MIT-licensed
``pyisomme`` package (github.com/jonaskeller14/pyisomme), other open writers of .mme/.chn/.001
files, and the IAT pedestrian impactor coding named below)::

    TEST/TEST.mme            test description: "Name  :value" lines
    TEST/Channel/TEST.chn    channel index: "Number of channels", "Name of channel 001 :CODE ..."
    TEST/Channel/TEST.001    channel file: "Name :value" header lines, then one sample per line

Every header line is a descriptor name, padding, a colon and the value (the first colon splits;
writers pad the name to 28 columns and keep lines within 80 characters); ``NOVALUE`` marks an
absent value. Descriptors used here:

- ``.mme``: ``Data format`` (``ISO-MME``), ``Version``, ``Test number``, ``Number of test
  objects``, ``Velocity test object n`` (m/s), ``Mass test object n`` (kg) and the optional
  (dot-prefixed, user-defined) descriptors ``.Drop height test object n`` (m),
  ``.Pitch angle of test object n`` (deg; the impactor coding of D. Vetter, IAT, "ISO MME
  Pedestrian Impactor Coding" V1.5, 2005, names this optional descriptor for impact angles) and
  ``.Diameter of test object n`` (m, this project's own), ``.Test setup`` (the test set-up,
  e.g. ``string_rig``, this project's own; tests without one share one set-up).
- ``.chn``: ``Instrumentation standard``, ``Number of channels``, ``Name of channel NNN``
  (the 16-character channel code, optionally followed by `` / description``).
- channel files: ``Channel code``, ``Test object number``, ``Name of the channel``,
  ``Direction``, ``Dimension``, ``Channel frequency class``, ``Unit``, ``Reference channel``
  (``implicit``: time from ``Time of first sample`` and ``Sampling interval``; ``explicit``: the
  time is the channel named by ``Reference channel name``), ``Number of samples``,
  ``Data source``, ``Data status``.

Channel codes (ISO/TS 13499 RED B 1.6.2 code lists, as shipped with the MIT-licensed
``pyisomme`` package's ``channel_codes.xml``; pedestrian impactor coding after Vetter 2005):
position 1 test object (``D`` dummy / dummy impactor), 2 position (``0``), 3-6 main location
(``HEAD`` for all head impactors), 7-8 fine location 1 and 9-10 fine location 2 (``00``),
11-12 fine location 3 (``PA`` adult headform, ``PC`` child headform), 13-14 physical dimension
(``AC`` acceleration), 15 direction (``X``, ``Y``, ``Z``, ``R`` resultant), 16 filter class
(``0`` unfiltered, ``P`` prefiltered above CFC 1000, ``A``/``B``/``C``/``D`` CFC 1000/600/180/60
per ISO 6487 / SAE J211:MAR95, ``E``..``H`` the same classes per the 1987/OCT88 editions).
Example: ``D0HEAD0000PAACZA`` is the adult headform's z acceleration, CFC 1000.

Axes: the writer stores body-frame x, y, z (the solver's frame, z up at release) as the X, Y, Z
channels unchanged; a laboratory file with another sign convention is read with ``axes=``.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from headform.params import GRAVITY_M_PER_S2, InvalidParameterError
from headform_lab.records import (
    DataFormatError,
    MeasuredTest,
    TestConditions,
    sample_rate_problem,
)

STANDARD_GRAVITY_M_PER_S2 = 9.80665
"""Unit conversion m/s^2 -> g (ISO 80000-3 standard gravity, as SAE J211 uses)."""
ISO_MME_VERSION = "1.6"
NOVALUE = "NOVALUE"
HEAD_MAIN_LOCATION = "HEAD"
HEADFORM_FINE_LOCATION_3 = {"PA": "adult", "PC": "child"}
FILTER_CLASS_TO_FILTER = {
    "0": "none",
    "P": "none",
    "A": "CFC1000",
    "B": "CFC600",
    "C": "CFC180",
    "D": "CFC60",
    "E": "CFC1000",
    "F": "CFC600",
    "G": "CFC180",
    "H": "CFC60",
}
FILTER_TO_FILTER_CLASS = {"none": "0", "CFC1000": "A", "CFC600": "B", "CFC180": "C", "CFC60": "D"}
ACCEL_UNITS_TO_G = {
    "g": 1.0,
    "m/(s*s)": 1.0 / STANDARD_GRAVITY_M_PER_S2,
    "m/s^2": 1.0 / STANDARD_GRAVITY_M_PER_S2,
    "m/s**2": 1.0 / STANDARD_GRAVITY_M_PER_S2,
    "m/s2": 1.0 / STANDARD_GRAVITY_M_PER_S2,
    "m/s²": 1.0 / STANDARD_GRAVITY_M_PER_S2,
}
TIME_UNITS_TO_S = {"s": 1.0, "ms": 1e-3}
RESULTANT_TOLERANCE = 0.01
"""A resultant channel must match the derived resultant within this fraction of its peak."""
_NAME_WIDTH = 28


@dataclass(frozen=True)
class ChannelCode:
    """The 16-character ISO-MME channel code split into its fields."""

    code: str

    def __post_init__(self) -> None:
        if not re.fullmatch(r"[0-9A-Z]{16}", self.code):
            raise ValueError(f"channel code {self.code!r} is not 16 characters 0-9/A-Z")

    @property
    def test_object(self) -> str:
        return self.code[0]

    @property
    def position(self) -> str:
        return self.code[1]

    @property
    def main_location(self) -> str:
        return self.code[2:6]

    @property
    def fine_location_1(self) -> str:
        return self.code[6:8]

    @property
    def fine_location_2(self) -> str:
        return self.code[8:10]

    @property
    def fine_location_3(self) -> str:
        return self.code[10:12]

    @property
    def dimension(self) -> str:
        return self.code[12:14]

    @property
    def direction(self) -> str:
        return self.code[14]

    @property
    def filter_class(self) -> str:
        return self.code[15]

    @classmethod
    def headform_accel(cls, headform: str, direction: str, filter_name: str) -> ChannelCode:
        fl3 = {v: k for k, v in HEADFORM_FINE_LOCATION_3.items()}[headform]
        return cls(
            f"D0{HEAD_MAIN_LOCATION}0000{fl3}AC{direction}{FILTER_TO_FILTER_CLASS[filter_name]}"
        )


@dataclass(frozen=True)
class _Header:
    """Descriptors of one header file: normalised name -> (value, line); repeated names listed."""

    path: Path
    values: dict[str, tuple[str, int]]

    def get(self, name: str) -> tuple[str, int] | None:
        entry = self.values.get(_norm(name))
        if entry is None or entry[0].upper() == NOVALUE or entry[0] == "":
            return None
        return entry

    def require(self, name: str) -> tuple[str, int]:
        entry = self.get(name)
        if entry is None:
            raise DataFormatError(self.path, None, f"missing descriptor {name!r}")
        return entry

    def number(self, name: str, units: dict[str, float] | None = None) -> float | None:
        entry = self.get(name)
        if entry is None:
            return None
        return _parse_quantity(self.path, entry, name, units)

    def integer(self, name: str) -> int:
        value, line = self.require(name)
        if not re.fullmatch(r"\s*\d+\s*", value):
            raise DataFormatError(self.path, line, f"{name!r} must be an integer, not {value!r}")
        return int(value)


@dataclass(frozen=True)
class _Channel:
    number: int
    code: ChannelCode
    path: Path
    header: _Header
    values: np.ndarray
    time_s: np.ndarray
    sampling_interval_s: float


def read_iso_mme(
    folder: Path | str,
    *,
    axes: tuple[str, str, str] = ("+X", "+Y", "+Z"),
    filter_class: str | None = None,
) -> MeasuredTest:
    """Read the headform accelerometer channels of one ISO-MME test folder.

    ``axes`` maps the body axes x, y, z to signed channel directions (e.g. ``("+X", "+Y",
    "-Z")`` when the laboratory's z points down). ``filter_class`` (one letter, e.g. ``"A"``)
    selects channels when the test holds the same direction with several filter classes.
    Other channels (not HEAD / PA|PC / AC) are listed in the index but not read.
    """
    folder = Path(folder)
    axis_map = _parse_axes(axes)
    mme_path = _single_file(folder, ".mme")
    stem = mme_path.stem
    mme = _read_header(mme_path)
    data_format, line = mme.require("Data format")
    if data_format.strip().upper() != "ISO-MME":
        raise DataFormatError(mme_path, line, f"'Data format' is {data_format!r}, not ISO-MME")
    channel_dir = _child(folder, "Channel", directory=True)
    chn_path = _child(channel_dir, f"{stem}.chn")
    index = _read_index(chn_path)
    for number in index:
        _child(channel_dir, f"{stem}.{number:03d}")

    head = {n: c for n, c in index.items() if c.main_location == HEAD_MAIN_LOCATION}
    candidates = {
        n: c
        for n, c in head.items()
        if c.fine_location_3 in HEADFORM_FINE_LOCATION_3
        and c.dimension == "AC"
        and c.direction in "XYZR"
    }
    if filter_class is not None:
        candidates = {n: c for n, c in candidates.items() if c.filter_class == filter_class}
    if not candidates:
        found = ", ".join(c.code for c in head.values()) or "none"
        raise DataFormatError(
            chn_path,
            None,
            "no adult (PA) or child (PC) headform acceleration channel (??HEAD????P?AC?"
            + (f"{filter_class}" if filter_class else "?")
            + f"); HEAD channels found: {found}",
        )
    by_direction: dict[str, list[tuple[int, ChannelCode]]] = {}
    for number, code in candidates.items():
        by_direction.setdefault(code.direction, []).append((number, code))
    for direction, entries in by_direction.items():
        if len(entries) > 1:
            codes = ", ".join(c.code for _, c in entries)
            raise DataFormatError(
                chn_path,
                None,
                f"several headform acceleration channels for direction {direction}: {codes}; "
                "choose one with filter_class=",
            )
    missing = [d for d in "XYZ" if d not in by_direction]
    impact_direction = axis_map[2][0]
    if impact_direction in missing:
        raise DataFormatError(
            chn_path,
            None,
            f"headform acceleration channel(s) {', '.join(missing)} missing (the impact axis "
            f"{impact_direction}, body z, is required; the other two may be absent)",
        )
    chosen = {d: by_direction[d][0] for d in by_direction}
    fl3 = {c.fine_location_3 for _, c in chosen.values()}
    classes = {c.filter_class for _, c in chosen.values()}
    if len(fl3) > 1 or len(classes) > 1:
        codes = ", ".join(c.code for _, c in chosen.values())
        raise DataFormatError(
            chn_path, None, f"headform channels mix headforms or filter classes: {codes}"
        )
    filter_letter = classes.pop()
    if filter_letter not in FILTER_CLASS_TO_FILTER:
        raise DataFormatError(
            chn_path,
            None,
            f"unsupported filter class {filter_letter!r} (supported: "
            f"{', '.join(FILTER_CLASS_TO_FILTER)})",
        )
    channels = {
        d: _read_channel(channel_dir, stem, number, code, index)
        for d, (number, code) in chosen.items()
    }
    reference = "X" if "X" in channels else impact_direction
    x = channels[reference]
    for d in channels:
        c = channels[d]
        if c.time_s.shape != x.time_s.shape or not np.allclose(
            c.time_s, x.time_s, rtol=0.0, atol=1e-9 * abs(float(x.time_s[1] - x.time_s[0]))
        ):
            raise DataFormatError(
                c.path, None, f"time base differs from the {reference} channel {x.path.name}"
            )
    zero = np.zeros_like(x.values)
    accel_g = np.column_stack(
        [sign * channels[d].values if d in channels else zero for d, sign in axis_map]
    )
    recorded = "".join(a for a, (d, _) in zip("xyz", axis_map, strict=True) if d in channels)
    notes = []
    if missing:
        notes.append(
            f"{chn_path.name}: channel(s) {', '.join(missing)} absent: the comparison uses the "
            f"recorded body axes {', '.join(recorded)} only"
        )
    if "R" in channels:
        if missing:
            notes.append(f"{chn_path.name}: resultant channel not used (axes missing)")
        else:
            _check_resultant(channels["R"], accel_g)

    time_s = x.time_s
    step = np.diff(time_s)
    if np.any(step <= 0.0) or sample_rate_problem(step, 1.0 / float(np.mean(step))):
        raise DataFormatError(x.path, None, "time base is not uniformly sampled")
    sample_rate_hz = float(f"{1.0 / x.sampling_interval_s:.12g}")
    object_number = _test_object_number(x, mme)
    conditions = _conditions(
        mme,
        object_number,
        headform=HEADFORM_FINE_LOCATION_3[fl3.pop()],
        sample_rate_hz=sample_rate_hz,
        filter_name=FILTER_CLASS_TO_FILTER[filter_letter],
    )
    try:
        return MeasuredTest(
            name=stem,
            conditions=conditions,
            time_s=time_s,
            accel_g=accel_g,
            source=str(mme_path),
            axes=recorded,
            notes=tuple(notes),
        )
    except InvalidParameterError as exc:
        raise DataFormatError(mme_path, None, str(exc)) from None


def write_iso_mme(
    folder: Path | str,
    test: MeasuredTest,
    *,
    laboratory: str = "headform open model",
    data_source: str = "simulation",
    overwrite: bool = False,
) -> Path:
    """Write ``test`` as an ISO-MME test folder ``folder`` (created); return the .mme path.

    Four channels: X, Y, Z (``data_source``) and the derived resultant R (``calculation``; the
    recorded axes only and no resultant when ``test.axes`` is a subset),
    codes ``D0HEAD0000{PA|PC}AC{X|Y|Z|R}{filter class}``, unit g, implicit time reference.
    Values use Python's shortest round-trip float representation.
    """
    if data_source not in ("transducer", "calculation", "camera", "simulation", "parameter"):
        raise InvalidParameterError(
            "data_source", data_source, "transducer, calculation, camera, simulation or parameter"
        )
    folder = Path(folder)
    mme_path = folder / f"{test.name}.mme"
    channel_dir = folder / "Channel"
    if mme_path.exists() and not overwrite:
        raise FileExistsError(f"{mme_path} exists (pass overwrite=True to replace it)")
    channel_dir.mkdir(parents=True, exist_ok=True)
    c = test.conditions
    speed = math.sqrt(2.0 * GRAVITY_M_PER_S2 * c.drop_height_m)
    mme = [
        ("Data format", "ISO-MME"),
        ("Version", ISO_MME_VERSION),
        ("Laboratory name", laboratory),
        ("Test number", test.name),
        ("Title", f"IHRA {c.headform} headform drop test"),
        ("Type of the test", "Headform impactor drop test"),
        ("Number of test objects", "1"),
        ("Name of test object 1", f"IHRA {c.headform} headform impactor"),
        ("Velocity test object 1", repr(speed)),
        ("Mass test object 1", repr(float(c.mass_kg))),
        (".Drop height test object 1", repr(float(c.drop_height_m))),
        (".Pitch angle of test object 1", repr(float(c.impact_angle_deg))),
        (".Diameter of test object 1", repr(float(c.diameter_m))),
        ("Comments", "Velocity from free fall, g = 9.81 m/s^2"),
    ]
    if c.setup:
        mme.append((".Test setup", c.setup))
    _write_lines(mme_path, _format_header(mme))

    channels = [(d, test.accel_g[:, k]) for k, d in enumerate("XYZ") if "xyz"[k] in test.axes]
    if test.axes == "xyz":
        channels.append(("R", test.resultant_g))
    names = {"X": "x", "Y": "y", "Z": "z", "R": "resultant"}
    codes = [ChannelCode.headform_accel(c.headform, d, c.filter).code for d, _ in channels]
    chn = [
        ("Instrumentation standard", "ISO 6487 / SAE J211"),
        ("Number of channels", str(len(channels))),
    ]
    for i, (direction, _) in enumerate(channels, start=1):
        description = f"headform acceleration {names[direction]}"
        chn.append((f"Name of channel {i:03d}", f"{codes[i - 1]} / {description}"))
    _write_lines(channel_dir / f"{test.name}.chn", _format_header(chn))

    cfc = NOVALUE if c.cfc is None else str(c.cfc)
    t0 = float(test.time_s[0])
    dt = 1.0 / c.sample_rate_hz
    for i, (direction, values) in enumerate(channels, start=1):
        k_max = int(np.argmax(values))
        k_min = int(np.argmin(values))
        header = [
            ("Name of the channel", f"IHRA {c.headform} headform acceleration {names[direction]}"),
            ("Laboratory channel code", codes[i - 1]),
            ("Customer channel code", codes[i - 1]),
            ("Channel code", codes[i - 1]),
            ("Test object number", "1"),
            ("Location", codes[i - 1]),
            ("Direction", direction),
            ("Dimension", "AC"),
            ("Channel frequency class", cfc),
            ("Unit", "g"),
            ("Reference system", "local"),
            ("Sampling interval", repr(dt)),
            ("Time of first sample", repr(t0)),
            ("Number of samples", str(values.size)),
            ("Reference channel", "implicit"),
            ("Reference channel name", NOVALUE),
            ("Data source", "calculation" if direction == "R" else data_source),
            ("Data status", "ok"),
            ("First global maximum value", repr(float(values[k_max]))),
            ("Time of maximum value", repr(float(test.time_s[k_max]))),
            ("First global minimum value", repr(float(values[k_min]))),
            ("Time of minimum value", repr(float(test.time_s[k_min]))),
        ]
        lines = _format_header(header) + [repr(v) for v in values.tolist()]
        _write_lines(channel_dir / f"{test.name}.{i:03d}", lines)
    return mme_path


def _conditions(
    mme: _Header, n: int, *, headform: str, sample_rate_hz: float, filter_name: str
) -> TestConditions:
    height = mme.number(f".Drop height test object {n}", {"m": 1.0, "mm": 1e-3})
    if height is None:
        speed = mme.number(f"Velocity test object {n}", {"m/s": 1.0, "km/h": 1.0 / 3.6})
        if speed is None:
            raise DataFormatError(
                mme.path,
                None,
                f"neither '.Drop height test object {n}' nor 'Velocity test object {n}' given",
            )
        height = speed * speed / (2.0 * GRAVITY_M_PER_S2)
    values: dict[str, float | str] = {"drop_height_m": height}
    angle = mme.number(f".Pitch angle of test object {n}", {"deg": 1.0, "°": 1.0})
    if angle is not None:
        values["impact_angle_deg"] = angle
    mass = mme.number(f"Mass test object {n}", {"kg": 1.0})
    if mass is not None:
        values["mass_kg"] = mass
    diameter = mme.number(f".Diameter of test object {n}", {"m": 1.0, "mm": 1e-3})
    if diameter is not None:
        values["diameter_m"] = diameter
    setup = mme.get(".Test setup")
    if setup is not None:
        values["setup"] = setup[0]
    try:
        return TestConditions(
            headform=headform, sample_rate_hz=sample_rate_hz, filter=filter_name, **values
        )
    except InvalidParameterError as exc:
        descriptor = {
            "drop_height_m": f".Drop height test object {n}",
            "impact_angle_deg": f".Pitch angle of test object {n}",
            "mass_kg": f"Mass test object {n}",
            "diameter_m": f".Diameter of test object {n}",
        }.get(exc.name)
        entry = mme.get(descriptor) if descriptor else None
        raise DataFormatError(mme.path, entry[1] if entry else None, str(exc)) from None


def _test_object_number(channel: _Channel, mme: _Header) -> int:
    entry = channel.header.get("Test object number")
    if entry is None:
        return 1
    value, line = entry
    if not re.fullmatch(r"\s*\d+\s*", value):
        raise DataFormatError(channel.path, line, f"'Test object number' {value!r} not an integer")
    number = int(value)
    if mme.get("Number of test objects") is not None:
        count = mme.integer("Number of test objects")
        if not 1 <= number <= count:
            raise DataFormatError(
                channel.path, line, f"test object {number} not in 1..{count} of {mme.path.name}"
            )
    return number


def _check_resultant(channel: _Channel, accel_g: np.ndarray) -> None:
    derived = np.sqrt(np.sum(accel_g**2, axis=1))
    if channel.values.shape != derived.shape:
        raise DataFormatError(channel.path, None, "resultant channel length differs from X/Y/Z")
    scale = max(float(np.max(np.abs(derived))), 1e-12)
    error = np.abs(channel.values - derived)
    k = int(np.argmax(error))
    if error[k] > RESULTANT_TOLERANCE * scale:
        raise DataFormatError(
            channel.path,
            None,
            f"resultant channel differs from sqrt(X^2 + Y^2 + Z^2) by {error[k]:.4g} g at sample "
            f"{k} (tolerance {RESULTANT_TOLERANCE:.0%} of the {scale:.4g} g peak)",
        )


def _read_channel(
    channel_dir: Path, stem: str, number: int, code: ChannelCode, index: dict[int, ChannelCode]
) -> _Channel:
    path = _child(channel_dir, f"{stem}.{number:03d}")
    header, values = _read_channel_file(path)
    declared, line = header.require("Channel code")
    if declared.strip() != code.code:
        raise DataFormatError(
            path, line, f"channel code {declared.strip()!r} differs from the index's {code.code!r}"
        )
    n = header.integer("Number of samples")
    if n != values.size:
        raise DataFormatError(
            path,
            header.require("Number of samples")[1],
            f"declares {n} samples, holds {values.size}",
        )
    unit, line = header.require("Unit")
    factor = ACCEL_UNITS_TO_G.get(unit.strip())
    if factor is None:
        raise DataFormatError(
            path,
            line,
            f"unit {unit.strip()!r} is not an acceleration unit ({', '.join(ACCEL_UNITS_TO_G)})",
        )
    for name, expected in (("Dimension", code.dimension), ("Direction", code.direction)):
        entry = header.get(name)
        if entry is not None and entry[0].strip() != expected:
            raise DataFormatError(
                path,
                entry[1],
                f"{name!r} is {entry[0].strip()!r}, the channel code says {expected!r}",
            )
    entry = header.get("Channel frequency class")
    filt = FILTER_CLASS_TO_FILTER.get(code.filter_class)
    if entry is not None and filt is not None:
        expected_cfc = NOVALUE if filt == "none" else filt[3:]
        if entry[0].strip() != expected_cfc:
            raise DataFormatError(
                path,
                entry[1],
                f"'Channel frequency class' {entry[0].strip()!r} contradicts filter class "
                f"{code.filter_class!r} of {code.code}",
            )
    time_s, dt = _time_base(path, header, values.size, channel_dir, stem, index)
    return _Channel(number, code, path, header, values * factor, time_s, dt)


def _time_base(
    path: Path,
    header: _Header,
    n: int,
    channel_dir: Path,
    stem: str,
    index: dict[int, ChannelCode],
) -> tuple[np.ndarray, float]:
    """Sample times (s) and the sampling interval (s) of one channel."""
    reference = header.get("Reference channel")
    kind = reference[0].strip().lower() if reference else "implicit"
    if kind == "implicit":
        t0 = header.number("Time of first sample", TIME_UNITS_TO_S)
        dt = header.number("Sampling interval", TIME_UNITS_TO_S)
        if t0 is None or dt is None:
            raise DataFormatError(
                path,
                None,
                "implicit time reference needs 'Time of first sample' and 'Sampling interval'",
            )
        if dt <= 0.0:
            raise DataFormatError(
                path, header.require("Sampling interval")[1], "'Sampling interval' must be > 0"
            )
        return t0 + dt * np.arange(n, dtype=np.float64), dt
    if kind != "explicit":
        raise DataFormatError(
            path, reference[1], f"'Reference channel' is {reference[0]!r}, not implicit/explicit"
        )
    name, line = header.require("Reference channel name")
    ref_code = name.split()[0]
    numbers = [k for k, c in index.items() if c.code == ref_code]
    if not numbers:
        raise DataFormatError(path, line, f"reference channel {ref_code!r} not in the index")
    ref_path = _child(channel_dir, f"{stem}.{numbers[0]:03d}")
    ref_header, ref_values = _read_channel_file(ref_path)
    unit, unit_line = ref_header.require("Unit")
    factor = TIME_UNITS_TO_S.get(unit.strip())
    if factor is None:
        raise DataFormatError(ref_path, unit_line, f"time unit {unit.strip()!r} not s or ms")
    if ref_values.size != n:
        raise DataFormatError(
            path, line, f"reference channel holds {ref_values.size} samples, this channel {n}"
        )
    time_s = ref_values * factor
    if n < 2:
        raise DataFormatError(ref_path, None, "an explicit time channel needs >= 2 samples")
    return time_s, float(time_s[-1] - time_s[0]) / (n - 1)


def _read_index(path: Path) -> dict[int, ChannelCode]:
    header = _read_header(path)
    count = header.integer("Number of channels")
    index: dict[int, ChannelCode] = {}
    for name, (value, line) in header.values.items():
        match = re.fullmatch(r"name of channel (\d+)", name)
        if match is None:
            continue
        number = int(match.group(1))
        if not 1 <= number <= count:
            raise DataFormatError(path, line, f"channel {number} outside 1..{count}")
        token = value.split()[0] if value.split() else ""
        try:
            index[number] = ChannelCode(token)
        except ValueError as exc:
            raise DataFormatError(path, line, str(exc)) from None
    missing = [k for k in range(1, count + 1) if k not in index]
    if missing:
        raise DataFormatError(
            path, None, f"'Name of channel {missing[0]:03d}' missing ({count} channels declared)"
        )
    return index


def _read_channel_file(path: Path) -> tuple[_Header, np.ndarray]:
    lines = _decode(path).splitlines()
    values: dict[str, tuple[str, int]] = {}
    k = 0
    while k < len(lines):
        line = lines[k]
        if line.strip() == "":
            k += 1
            continue
        if _is_sample(line):
            break
        _parse_header_line(path, k + 1, line, values)
        k += 1
    while lines and not lines[-1].strip():
        lines.pop()
    samples = []
    for j in range(k, len(lines)):
        text = lines[j].strip()
        if text.upper() == NOVALUE:
            raise DataFormatError(path, j + 1, "NOVALUE sample (missing data) in the channel")
        try:
            value = float(text)
        except ValueError:
            raise DataFormatError(path, j + 1, f"sample {text!r} is not a number") from None
        if not math.isfinite(value):
            raise DataFormatError(path, j + 1, f"non-finite sample {text!r}")
        samples.append(value)
    if not samples:
        raise DataFormatError(path, None, "channel holds no samples")
    return _Header(path, values), np.array(samples, dtype=np.float64)


def _read_header(path: Path) -> _Header:
    values: dict[str, tuple[str, int]] = {}
    for k, line in enumerate(_decode(path).splitlines(), start=1):
        if line.strip() != "":
            _parse_header_line(path, k, line, values)
    return _Header(path, values)


def _parse_header_line(
    path: Path, line_no: int, line: str, values: dict[str, tuple[str, int]]
) -> None:
    name, sep, value = line.partition(":")
    if not sep or not name.strip():
        raise DataFormatError(path, line_no, f"not a 'Name :value' descriptor line: {line!r}")
    key = _norm(name)
    if key == "comments":
        return
    if key in values:
        raise DataFormatError(
            path, line_no, f"descriptor {name.strip()!r} repeated (first on line {values[key][1]})"
        )
    values[key] = (value.strip(), line_no)


def _is_sample(line: str) -> bool:
    text = line.strip()
    if text.upper() == NOVALUE:
        return True
    try:
        float(text)
    except ValueError:
        return False
    return True


def _parse_quantity(
    path: Path, entry: tuple[str, int], name: str, units: dict[str, float] | None
) -> float:
    value, line = entry
    match = re.fullmatch(r"\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*(\S.*?)?\s*", value)
    if match is None:
        raise DataFormatError(path, line, f"{name!r} must be a number, not {value!r}")
    number = float(match.group(1))
    unit = match.group(2)
    if unit is not None:
        allowed = {k.lower(): f for k, f in (units or {}).items()}
        if unit.lower() not in allowed:
            raise DataFormatError(
                path, line, f"{name!r}: unit {unit!r} not one of {', '.join(units or {}) or 'none'}"
            )
        number *= allowed[unit.lower()]
    return number


def _parse_axes(axes: tuple[str, str, str]) -> list[tuple[str, float]]:
    parsed = []
    for spec in axes:
        match = (
            re.fullmatch(r"([+-]?)([XYZ])", spec.strip().upper()) if isinstance(spec, str) else None
        )
        if match is None:
            raise InvalidParameterError("axes", axes, "three of '+X', '-Y', 'Z', ...")
        parsed.append((match.group(2), -1.0 if match.group(1) == "-" else 1.0))
    if sorted(d for d, _ in parsed) != ["X", "Y", "Z"] or len(parsed) != 3:
        raise InvalidParameterError("axes", axes, "a signed permutation of X, Y, Z")
    return parsed


def _single_file(folder: Path, suffix: str) -> Path:
    if not folder.is_dir():
        raise DataFormatError(folder, None, "ISO-MME test folder does not exist")
    found = [p for p in sorted(folder.iterdir()) if p.is_file() and p.suffix.lower() == suffix]
    if len(found) != 1:
        raise DataFormatError(
            folder, None, f"expected exactly one {suffix} file, found {len(found)}"
        )
    return found[0]


def _child(folder: Path, name: str, *, directory: bool = False) -> Path:
    """``folder/name``, matched case-insensitively (archives differ in case)."""
    exact = folder / name
    if exact.exists() and exact.is_dir() == directory:
        return exact
    if folder.is_dir():
        for p in folder.iterdir():
            if p.name.lower() == name.lower() and p.is_dir() == directory:
                return p
    kind = "folder" if directory else "file"
    raise DataFormatError(exact, None, f"ISO-MME {kind} missing")


def _decode(path: Path) -> str:
    data = path.read_bytes()
    for codec in ("utf-8-sig", "cp1252"):
        try:
            return data.decode(codec)
        except UnicodeDecodeError:
            continue
    return data.decode("latin-1")


def _norm(name: str) -> str:
    return " ".join(name.split()).lower()


def _format_header(pairs: list[tuple[str, str]]) -> list[str]:
    return [f"{name:<{_NAME_WIDTH}}:{value}" for name, value in pairs]


def _write_lines(path: Path, lines: list[str]) -> None:
    path.write_bytes(("\r\n".join(lines) + "\r\n").encode("utf-8"))
