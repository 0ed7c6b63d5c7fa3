"""Measured drop tests: the project's CSV + JSON sidecar data set format.

A data set is a folder. Each test ``NAME`` in it is a pair of files:

``NAME.csv``
    Header line naming the columns, then one sample per line. The first column is ``time_s``
    (seconds); then the body-frame accelerometer axes in g as the solver defines them (z is the
    headform axis that points up at release, so the impact deceleration is positive z):
    ``ax_g``, ``ay_g``, ``az_g`` in any order. ``az_g`` (the impact axis) is required; ``ax_g``
    and ``ay_g`` may be absent (a single-axis vertical drop record is common; the loop then
    compares the recorded axes only and the resultant is that of the recorded axes). An extra
    resultant column ``ar_g`` is allowed: with all three axes it must match the derived
    resultant within 1 % of its peak, otherwise it is read but not used (noted). Any other
    column is an error. Time zero is arbitrary; the record may start with a pre-trigger segment
    before contact or at contact (the loop's noise floor then comes from the free flight after
    the rebound, or the tail, see :func:`record_noise_floor`); any sample rate (10-100 kHz
    tested).
``NAME.json``
    The declared conditions, e.g. ``{"headform": "adult", "drop_height_m": 0.376,
    "impact_angle_deg": 0, "sample_rate_hz": 20000, "filter": "CFC1000", "mass_kg": 4.5,
    "diameter_m": 0.165}``. ``impact_angle_deg`` (default 0), ``mass_kg`` and ``diameter_m``
    (default: the headform's nominal 4.5 kg adult / 3.5 kg child, 0.165 m) are optional, and so
    is ``setup``, a string naming the test set-up (e.g. ``"string_rig"``; the tests without one
    share one set-up), which lets the loop try a set-up effect on the tests of one set-up.
    ``filter`` declares whether the channels are already CFC-filtered (``CFC60`` ...
    ``CFC1000``) or not (``none``); when it is absent, the class is detected from the noise
    spectrum of the record's quiet segments (:func:`detect_filter`) and the detection is noted.
    Other keys (e.g. a laboratory's own ``operator`` or ``comment``) are not refused: they are
    noted as unused (with the closest known key when one looks like a typo), and the loop's
    report lists them.

A data set folder may also hold ISO-MME tests (one sub-folder per test with its ``.mme`` file,
see :mod:`headform_lab.iso_mme`) and documentation files (``.md``, ``.txt``). Anything else is an
error: nothing is silently skipped. Every problem raises :class:`DataFormatError` (a
``ValueError``) whose message starts with ``file:line:`` (the line is given whenever the
problem sits on one line). The test in memory (:class:`MeasuredTest`, :class:`TestConditions`)
and the error live in :mod:`headform_lab.records`, shared with the ISO-MME reader.
"""

from __future__ import annotations

import difflib
import json
import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from headform.params import (
    GRAVITY_M_PER_S2,
    DropConditions,
    HeadformParams,
    InvalidParameterError,
)
from headform_lab.iso_mme import read_iso_mme
from headform_lab.records import (
    AXES,
    FILTERS,
    HEADFORMS,
    DataFormatError,
    MeasuredTest,
    TestConditions,
    is_number,
    sample_rate_problem,
)

CSV_HEADER = ("time_s", "ax_g", "ay_g", "az_g")
"""The header of a full three-axis record (the writer's; the reader accepts the subsets and the
extra resultant column of :data:`CSV_AXIS_COLUMNS`)."""
CSV_AXIS_COLUMNS = {"ax_g": "x", "ay_g": "y", "az_g": "z"}
CSV_RESULTANT_COLUMN = "ar_g"
RESULTANT_TOLERANCE = 0.01
"""A resultant column must match the resultant of three recorded axes within this fraction of
its peak."""
DOC_SUFFIXES = (".md", ".txt")

_REQUIRED_KEYS = ("headform", "drop_height_m", "sample_rate_hz", "filter")
_OPTIONAL_KEYS = ("impact_angle_deg", "mass_kg", "diameter_m", "setup")
_KNOWN_KEYS = _REQUIRED_KEYS + _OPTIONAL_KEYS


def from_model(
    name: str,
    time_s: np.ndarray,
    accel_g: np.ndarray,
    params: HeadformParams,
    conditions: DropConditions,
    *,
    filter: str = "CFC1000",
    sample_rate_hz: float | None = None,
) -> MeasuredTest:
    """A model result (e.g. ``DropResult.time_s`` and ``accel_filtered_g``) as a MeasuredTest.

    ``time_s`` must be uniformly sampled; ``sample_rate_hz`` (default: the model's own rate)
    resamples by linear interpolation over the record, e.g. to a measurement's rate. The
    declared drop height is the free-fall height of the model's impact speed.
    """
    time_s = np.asarray(time_s, dtype=np.float64)
    accel_g = np.asarray(accel_g, dtype=np.float64)
    if time_s.ndim != 1 or time_s.size < 2 or accel_g.shape != (time_s.size, 3):
        raise InvalidParameterError(
            "time_s/accel_g", (time_s.shape, accel_g.shape), "(n,) and (n, 3) with n >= 2"
        )
    native_hz = (time_s.size - 1) / float(time_s[-1] - time_s[0])
    rate = native_hz if sample_rate_hz is None else float(sample_rate_hz)
    if not (math.isfinite(rate) and rate > 0.0):
        raise InvalidParameterError("sample_rate_hz", sample_rate_hz, "a rate > 0 Hz")
    if sample_rate_hz is not None:
        n = int(math.floor((time_s[-1] - time_s[0]) * rate * (1.0 + 1e-12))) + 1
        grid = time_s[0] + np.arange(n) / rate
        accel_g = np.column_stack([np.interp(grid, time_s, accel_g[:, k]) for k in range(3)])
        time_s = grid
    speed = conditions.speed_m_per_s
    test_conditions = TestConditions(
        headform=params.headform,
        drop_height_m=speed * speed / (2.0 * GRAVITY_M_PER_S2),
        impact_angle_deg=conditions.impact_angle_deg,
        sample_rate_hz=rate,
        filter=filter,
        mass_kg=params.mass_kg,
        diameter_m=params.diameter_m,
    )
    return MeasuredTest(name=name, conditions=test_conditions, time_s=time_s, accel_g=accel_g)


def read_dataset(folder: Path | str) -> list[MeasuredTest]:
    """Read every test of a data set folder, sorted by name.

    CSV + JSON pairs and ISO-MME sub-folders are read; ``.md``/``.txt`` files are documentation.
    Raises :class:`DataFormatError` for the first malformed file, an unpaired CSV or JSON, an
    unrecognised file, two tests of the same name, or an empty folder.
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise DataFormatError(folder, None, "data set folder does not exist")
    csvs: dict[str, Path] = {}
    jsons: dict[str, Path] = {}
    iso_folders: list[Path] = []
    for path in sorted(folder.iterdir()):
        if path.name.startswith("."):
            continue
        if path.is_dir():
            if any(p.suffix.lower() == ".mme" for p in path.iterdir()):
                iso_folders.append(path)
            else:
                raise DataFormatError(path, None, "sub-folder without an ISO-MME .mme file")
        elif path.suffix == ".csv":
            csvs[path.stem] = path
        elif path.suffix == ".json":
            jsons[path.stem] = path
        elif path.suffix.lower() not in DOC_SUFFIXES:
            raise DataFormatError(
                path,
                None,
                "unrecognised file in data set folder (expected NAME.csv + NAME.json pairs, "
                f"ISO-MME sub-folders, or documentation {', '.join(DOC_SUFFIXES)})",
            )
    for stem, path in csvs.items():
        if stem not in jsons:
            raise DataFormatError(path, None, f"CSV without its JSON sidecar {stem}.json")
    for stem, path in jsons.items():
        if stem not in csvs:
            raise DataFormatError(path, None, f"JSON sidecar without its CSV {stem}.csv")
    tests = [read_test(csvs[stem]) for stem in sorted(csvs)]
    if iso_folders:
        tests.extend(read_iso_mme(p) for p in iso_folders)
    if not tests:
        raise DataFormatError(folder, None, "data set folder holds no test")
    seen: dict[str, str] = {}
    for test in tests:
        if test.name in seen:
            raise DataFormatError(
                test.source, None, f"test name {test.name!r} already used by {seen[test.name]}"
            )
        seen[test.name] = test.source
    return sorted(tests, key=lambda t: t.name)


def read_test(csv_path: Path | str) -> MeasuredTest:
    """Read one test from ``NAME.csv`` and its sidecar ``NAME.json``."""
    csv_path = Path(csv_path)
    json_path = csv_path.with_suffix(".json")
    if not csv_path.is_file():
        raise DataFormatError(csv_path, None, "CSV file does not exist")
    if not json_path.is_file():
        raise DataFormatError(csv_path, None, f"CSV without its JSON sidecar {json_path.name}")
    values, notes, text = _read_sidecar(json_path)
    if "sample_rate_hz" not in values:
        raise DataFormatError(json_path, None, "missing required key 'sample_rate_hz'")
    time_s, accel_g, axes, csv_notes = _read_csv(csv_path, float(values["sample_rate_hz"]))
    notes.extend(csv_notes)
    filter_source = "declared"
    if "filter" not in values:
        mask = [a in axes for a in AXES]
        found, reason = detect_filter(time_s, accel_g[:, mask], float(values["sample_rate_hz"]))
        values["filter"] = found
        filter_source = "detected"
        notes.append(f"no 'filter' in the sidecar: {reason}")
    conditions = _conditions(json_path, text, values)
    try:
        return MeasuredTest(
            name=csv_path.stem,
            conditions=conditions,
            time_s=time_s,
            accel_g=accel_g,
            source=str(csv_path),
            axes=axes,
            filter_source=filter_source,
            notes=tuple(notes),
        )
    except InvalidParameterError as exc:
        raise DataFormatError(csv_path, None, str(exc)) from None


def read_conditions(json_path: Path | str) -> TestConditions:
    """Parse and validate a JSON sidecar (one that declares its ``filter``; :func:`read_test`
    detects an undeclared filter from the record)."""
    json_path = Path(json_path)
    values, _, text = _read_sidecar(json_path)
    if "filter" not in values:
        raise DataFormatError(json_path, None, "missing required key 'filter'")
    return _conditions(json_path, text, values)


def _read_sidecar(json_path: Path) -> tuple[dict[str, object], list[str], str]:
    """(values of the known keys, notes on the unknown ones, the text); ``filter`` may be
    absent, every other required key must be there."""
    text = _read_text(json_path)
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise DataFormatError(json_path, exc.lineno, f"invalid JSON: {exc.msg}") from None
    if not isinstance(data, dict):
        raise DataFormatError(json_path, 1, "the sidecar must be a JSON object")
    unknown = [key for key in data if key not in _KNOWN_KEYS]
    for key in _REQUIRED_KEYS:
        if key not in data and key != "filter":
            near = [u for u in unknown if difflib.get_close_matches(u, [key], n=1, cutoff=0.75)]
            if near:
                raise DataFormatError(
                    json_path,
                    _key_line(text, near[0]),
                    f"missing required key {key!r}; unknown key {near[0]!r} looks like a typo",
                )
            raise DataFormatError(json_path, None, f"missing required key {key!r}")
    notes = []
    for key in unknown:
        close = difflib.get_close_matches(key, _KNOWN_KEYS, n=1, cutoff=0.75)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        notes.append(
            f"{json_path.name}:{_key_line(text, key)}: unknown sidecar key {key!r} = "
            f"{json.dumps(data[key])[:60]} not used{hint}"
        )
    values: dict[str, object] = {}
    for key in ("drop_height_m", "sample_rate_hz", "impact_angle_deg", "mass_kg", "diameter_m"):
        if key in data:
            value = data[key]
            if not is_number(value):
                raise DataFormatError(
                    json_path,
                    _key_line(text, key),
                    f"{key!r} must be a finite number, not {value!r}",
                )
            values[key] = float(value)
    headform = data["headform"]
    if headform not in HEADFORMS:
        raise DataFormatError(
            json_path,
            _key_line(text, "headform"),
            f"unknown headform {headform!r} (allowed: {', '.join(HEADFORMS)})",
        )
    values["headform"] = headform
    if "setup" in data:
        setup = data["setup"]
        if not isinstance(setup, str) or not setup.strip():
            raise DataFormatError(
                json_path, _key_line(text, "setup"), f"'setup' must be a non-empty string, not "
                f"{json.dumps(setup)}",
            )  # fmt: skip
        values["setup"] = setup.strip()
    if "filter" in data:
        filt = data["filter"]
        canonical = {f.lower(): f for f in FILTERS}
        if not isinstance(filt, str) or filt.lower() not in canonical:
            raise DataFormatError(
                json_path,
                _key_line(text, "filter"),
                f"unknown filter {filt!r} (allowed: {', '.join(FILTERS)})",
            )
        values["filter"] = canonical[filt.lower()]
    return values, notes, text


def _conditions(json_path: Path, text: str, values: dict[str, object]) -> TestConditions:
    try:
        return TestConditions(**values)
    except InvalidParameterError as exc:
        key = exc.name if exc.name in values else None
        line = _key_line(text, key) if key is not None else None
        raise DataFormatError(json_path, line, str(exc)) from None


def write_test(folder: Path | str, test: MeasuredTest, *, overwrite: bool = False) -> Path:
    """Write ``folder/NAME.csv`` and ``folder/NAME.json``; return the CSV path.

    The CSV holds the recorded axes (``test.axes``). Numbers are written with Python's shortest
    round-trip representation, so reading the files back gives bit-identical arrays. Refuses to
    replace existing files unless ``overwrite``.
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    csv_path = folder / f"{test.name}.csv"
    json_path = folder / f"{test.name}.json"
    if not overwrite:
        for path in (csv_path, json_path):
            if path.exists():
                raise FileExistsError(f"{path} exists (pass overwrite=True to replace it)")
    columns = [k for k, a in enumerate(AXES) if a in test.axes]
    header = ["time_s"] + [CSV_HEADER[1 + k] for k in columns]
    lines = [",".join(header)]
    for t, row in zip(test.time_s.tolist(), test.accel_g[:, columns].tolist(), strict=True):
        lines.append(",".join(repr(v) for v in [t, *row]))
    csv_path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    json_path.write_text(json.dumps(test.conditions.to_dict(), indent=2) + "\n", encoding="utf-8")
    return csv_path


def _read_csv(path: Path, sample_rate_hz: float) -> tuple[np.ndarray, np.ndarray, str, list[str]]:
    """(time, (n, 3) acceleration with zero unrecorded axes, recorded axes, notes)."""
    lines = _read_text(path).splitlines()
    if not lines:
        raise DataFormatError(path, 1, "empty CSV file")
    header = [cell.strip() for cell in lines[0].split(",")]
    allowed = ("time_s", *CSV_AXIS_COLUMNS, CSV_RESULTANT_COLUMN)
    if header[0] != "time_s":
        raise DataFormatError(
            path, 1, f"header mismatch: the first column must be time_s, got {lines[0]!r}"
        )
    for k, name in enumerate(header):
        if name not in allowed:
            raise DataFormatError(
                path, 1, f"header mismatch: unknown column {name!r} (allowed: {', '.join(allowed)})"
            )
        if name in header[:k]:
            raise DataFormatError(path, 1, f"header mismatch: column {name!r} repeated")
    if "az_g" not in header:
        raise DataFormatError(
            path,
            1,
            "header mismatch: no az_g column (the impact axis z is required; ax_g and ay_g may "
            "be absent; a resultant alone cannot be compared axis by axis)",
        )
    while len(lines) > 1 and not lines[-1].strip():
        lines.pop()
    rows: list[list[float]] = []
    for line_no, line in enumerate(lines[1:], start=2):
        cells = line.split(",")
        if len(cells) != len(header):
            raise DataFormatError(
                path,
                line_no,
                f"wrong column count: expected {len(header)}, got {len(cells)}",
            )
        row = []
        for column, cell in zip(header, cells, strict=True):
            try:
                value = float(cell)
            except ValueError:
                raise DataFormatError(
                    path, line_no, f"non-numeric cell {cell.strip()!r} in column {column}"
                ) from None
            if not math.isfinite(value):
                raise DataFormatError(
                    path, line_no, f"non-finite value {cell.strip()!r} in column {column}"
                )
            row.append(value)
        if rows and row[0] <= rows[-1][0]:
            raise DataFormatError(
                path,
                line_no,
                f"time not strictly increasing: {row[0]!r} s after {rows[-1][0]!r} s",
            )
        rows.append(row)
    if len(rows) < 2:
        raise DataFormatError(path, None, f"needs at least 2 samples, has {len(rows)}")
    data = np.array(rows, dtype=np.float64)
    problem = sample_rate_problem(np.diff(data[:, 0]), sample_rate_hz)
    if problem is not None:
        index, message = problem
        line = None if index is None else index + 3  # step i ends on data row i + 1 (line i + 3)
        raise DataFormatError(path, line, f"{message} (sample_rate_hz in the JSON sidecar)")
    accel = np.zeros((data.shape[0], 3))
    axes = ""
    for k, (column, axis) in enumerate(CSV_AXIS_COLUMNS.items()):
        if column in header:
            accel[:, k] = data[:, header.index(column)]
            axes += axis
    notes = []
    if len(axes) < 3:
        notes.append(
            f"{path.name}: axes {', '.join(sorted(set(AXES) - set(axes)))} not recorded: the "
            f"comparison uses the recorded axes {', '.join(axes)} only"
        )
    if CSV_RESULTANT_COLUMN in header:
        resultant = data[:, header.index(CSV_RESULTANT_COLUMN)]
        derived = np.sqrt(np.sum(accel**2, axis=1))
        if axes == AXES:
            scale = max(float(np.max(np.abs(derived))), 1e-12)
            error = np.abs(resultant - derived)
            k = int(np.argmax(error))
            if error[k] > RESULTANT_TOLERANCE * scale:
                raise DataFormatError(
                    path,
                    k + 2,
                    f"resultant column ar_g differs from sqrt(ax^2 + ay^2 + az^2) by "
                    f"{error[k]:.4g} g (tolerance {RESULTANT_TOLERANCE:.0%} of the "
                    f"{scale:.4g} g peak)",
                )
            notes.append(f"{path.name}: resultant column ar_g checked against the axes")
        else:
            notes.append(
                f"{path.name}: resultant column ar_g not used (peak {float(resultant.max()):.4g} g"
                f" against {float(derived.max()):.4g} g of the recorded axes): every comparison "
                "uses the recorded axes"
            )
    return data[:, 0], accel, axes, notes


def _read_text(path: Path) -> str:
    try:
        return path.read_text(encoding="utf-8-sig")
    except UnicodeDecodeError as exc:
        line = path.read_bytes()[: exc.start].count(b"\n") + 1
        raise DataFormatError(path, line, "not UTF-8 text") from None
    except OSError as exc:
        raise DataFormatError(path, None, f"cannot read: {exc.strerror}") from None


def _key_line(text: str, key: str) -> int | None:
    match = re.search(r'"' + re.escape(key) + r'"\s*:', text)
    return None if match is None else text.count("\n", 0, match.start()) + 1


@dataclass(frozen=True)
class NoiseFloor:
    """Noise statistics of the segment ``[t_start_s, t_end_s]`` of a record.

    ``rms_g`` and ``std_g`` are the RMS and standard deviation of the resultant; ``axis_mean_g``
    and ``axis_std_g`` the per-axis zero level (a sensor offset shows here) and scatter.
    ``source`` is where the segment lies (:data:`NOISE_SOURCES`); ``n_effective`` the number of
    independent samples per axis it holds (``n_samples`` times the white-noise bandwidth
    fraction of the record's filter); ``note`` a caveat, empty when there is none.
    """

    rms_g: float
    std_g: float
    mean_g: float
    axis_mean_g: tuple[float, float, float]
    axis_std_g: tuple[float, float, float]
    n_samples: int
    t_start_s: float
    t_end_s: float
    source: str = "pre_trigger"
    n_effective: float | None = None
    note: str = ""


NOISE_SOURCES = ("pre_trigger", "free_flight", "tail")
"""Where :func:`record_noise_floor` takes the noise floor from, in order of preference."""
MIN_NOISE_EFFECTIVE_SAMPLES = 8.0
"""A pre-trigger or free-flight segment is used when it holds at least this many independent
samples per axis (the relative standard error of a standard deviation from n independent
Gaussian samples is about 1 / sqrt(2 n): 25 % per axis and test at 8, less once pooled)."""
NOISE_GAP_S = 1.0e-3
"""A noise segment ends this long before the contact onset and starts this long after the pulse
end (the zero-phase CFC 1000 filter smears the pulse by a fraction of a millisecond)."""
ONSET_FRACTION_OF_PEAK = 0.05
"""Contact onset threshold used to check that a pre-trigger segment precedes contact."""
MIN_NOISE_SAMPLES = 8


def contact_onset_s(
    time_s: np.ndarray,
    accel_g: np.ndarray,
    threshold_g: float,
    *,
    min_duration_s: float = 0.0,
) -> float:
    """Time at which the resultant first rises through ``threshold_g`` and stays above it.

    ``accel_g`` is (n,) (already a resultant or one axis, taken as absolute value) or (n, 3).
    The crossing is linearly interpolated between the last sample below and the first sample at
    or above the threshold. ``min_duration_s`` rejects noise spikes: the resultant must stay at
    or above the threshold for that long after the crossing. Raises ValueError when the record
    starts above the threshold (no pre-trigger) or never crosses it.
    """
    time_s = np.asarray(time_s, dtype=np.float64)
    accel_g = np.asarray(accel_g, dtype=np.float64)
    if time_s.ndim != 1 or time_s.size < 2:
        raise InvalidParameterError("time_s", time_s.shape, "a 1-D array of >= 2 samples")
    if accel_g.shape == (time_s.size, 3):
        level = np.sqrt(np.sum(accel_g**2, axis=1))
    elif accel_g.shape == time_s.shape:
        level = np.abs(accel_g)
    else:
        raise InvalidParameterError(
            "accel_g", accel_g.shape, f"({time_s.size},) or ({time_s.size}, 3)"
        )
    if not (np.all(np.isfinite(time_s)) and np.all(np.isfinite(level))):
        raise InvalidParameterError("time_s/accel_g", "non-finite values", "finite numbers")
    if np.any(np.diff(time_s) <= 0.0):
        raise InvalidParameterError("time_s", "not strictly increasing", "increasing times")
    if not (is_number(threshold_g) and threshold_g > 0.0):
        raise InvalidParameterError("threshold_g", threshold_g, "a level > 0 g")
    if not (is_number(min_duration_s) and min_duration_s >= 0.0):
        raise InvalidParameterError("min_duration_s", min_duration_s, ">= 0 s")
    if level[0] >= threshold_g:
        raise ValueError(
            f"record starts at {level[0]:.4g} g, above threshold_g = {threshold_g:g}: "
            "no pre-trigger"
        )
    above = level >= threshold_g
    rises = np.flatnonzero(above[1:] & ~above[:-1]) + 1
    falls = np.flatnonzero(~above[1:] & above[:-1]) + 1
    for k in rises:
        later_falls = falls[falls > k]
        stays_until_s = time_s[later_falls[0]] if later_falls.size else time_s[-1]
        if stays_until_s - time_s[k] >= min_duration_s:
            a0, a1 = level[k - 1], level[k]
            step_s = time_s[k] - time_s[k - 1]
            return float(time_s[k - 1] + (threshold_g - a0) / (a1 - a0) * step_s)
    raise ValueError(
        f"the resultant never stays >= threshold_g = {threshold_g:g} for {min_duration_s:g} s "
        f"(maximum {float(np.max(level)):.4g} g)"
    )


def noise_floor_g(test: MeasuredTest, pre_trigger_s: float) -> NoiseFloor:
    """Noise floor from the first ``pre_trigger_s`` seconds of the record.

    The segment ``[t0, t0 + pre_trigger_s)`` (t0 = first sample) must end before contact onset,
    here taken as the first rise of the resultant through 5 % of its peak; raises ValueError
    when it does not or when the segment has fewer than 8 samples. The loop uses
    :func:`record_noise_floor`, which never refuses.
    """
    if not (is_number(pre_trigger_s) and pre_trigger_s > 0.0):
        raise InvalidParameterError("pre_trigger_s", pre_trigger_s, "a duration > 0 s")
    t0 = float(test.time_s[0])
    t_end = t0 + pre_trigger_s
    mask = test.time_s < t_end
    n = int(np.count_nonzero(mask))
    if n < MIN_NOISE_SAMPLES:
        raise InvalidParameterError(
            "pre_trigger_s", pre_trigger_s, f"a segment of >= {MIN_NOISE_SAMPLES} samples"
        )
    resultant = test.resultant_g
    threshold = ONSET_FRACTION_OF_PEAK * float(np.max(resultant))
    onset = contact_onset_s(test.time_s, resultant, threshold) if threshold > 0.0 else math.inf
    if t_end > onset:
        raise ValueError(
            f"{test.name}: pre-trigger segment [{t0:.6g}, {t_end:.6g}) s reaches past contact "
            f"onset at {onset:.6g} s (resultant {threshold:.4g} g = 5 % of peak)"
        )
    return _segment_floor(test, mask, "pre_trigger", t0, t_end)


def record_noise_floor(
    test: MeasuredTest,
    onset_s: float,
    pulse_end_s: float,
    *,
    bandwidth_fraction: float = 1.0,
    gap_s: float = NOISE_GAP_S,
) -> NoiseFloor:
    """Noise floor from what the record has; never refuses.

    In order (:data:`NOISE_SOURCES`): the pre-trigger ``[t0, onset_s - gap_s)`` if it holds
    :data:`MIN_NOISE_EFFECTIVE_SAMPLES` independent samples per axis; else the free flight after
    the rebound ``(pulse_end_s + gap_s, t_end]`` under the same condition; else the tail, the
    later half of what follows the pulse end (at least the last 8 samples of the record, which
    may then reach into the pulse: an upper bound of the noise, said in ``note``), where the
    filter's smear of the pulse end has mostly decayed. ``bandwidth_fraction``
    is the white-noise bandwidth fraction of the record's filter (n_eff / n, 1 if unfiltered).
    """
    if not (is_number(bandwidth_fraction) and 0.0 < bandwidth_fraction <= 1.0):
        raise InvalidParameterError("bandwidth_fraction", bandwidth_fraction, "(0, 1]")
    t = test.time_s
    t0, t1 = float(t[0]), float(t[-1])
    pre = t < onset_s - gap_s
    if np.count_nonzero(pre) * bandwidth_fraction >= MIN_NOISE_EFFECTIVE_SAMPLES:
        return _segment_floor(test, pre, "pre_trigger", t0, onset_s - gap_s, bandwidth_fraction)
    post = t > pulse_end_s + gap_s
    if np.count_nonzero(post) * bandwidth_fraction >= MIN_NOISE_EFFECTIVE_SAMPLES:
        return _segment_floor(test, post, "free_flight", pulse_end_s + gap_s, t1,
                              bandwidth_fraction)  # fmt: skip
    n_tail = min(t.size, max(MIN_NOISE_SAMPLES, int(np.count_nonzero(t > pulse_end_s)) // 2))
    tail = np.zeros(t.size, dtype=bool)
    tail[t.size - n_tail :] = True
    start = float(t[t.size - n_tail])
    note = (
        f"pre-trigger ({max(onset_s - t0, 0.0) * 1e3:.2f} ms) and free flight after the pulse "
        f"({max(t1 - pulse_end_s, 0.0) * 1e3:.2f} ms) both shorter than "
        f"{MIN_NOISE_EFFECTIVE_SAMPLES:g} independent samples beyond the {gap_s * 1e3:g} ms gap: "
        f"the last {n_tail} samples of the record are used"
    )
    if start <= pulse_end_s:
        note += ", reaching into the pulse (the noise floor is an upper bound)"
    return _segment_floor(test, tail, "tail", start, t1, bandwidth_fraction, note)


def _segment_floor(
    test: MeasuredTest,
    mask: np.ndarray,
    source: str,
    t_start_s: float,
    t_end_s: float,
    bandwidth_fraction: float | None = None,
    note: str = "",
) -> NoiseFloor:
    segment = test.resultant_g[mask]
    axes = test.accel_g[mask]
    n = int(np.count_nonzero(mask))
    return NoiseFloor(
        rms_g=float(np.sqrt(np.mean(segment**2))),
        std_g=float(np.std(segment)),
        mean_g=float(np.mean(segment)),
        axis_mean_g=tuple(float(v) for v in np.mean(axes, axis=0)),
        axis_std_g=tuple(float(v) for v in np.std(axes, axis=0)),
        n_samples=n,
        t_start_s=float(t_start_s),
        t_end_s=float(t_end_s),
        source=source,
        n_effective=None if bandwidth_fraction is None else n * bandwidth_fraction,
        note=note,
    )


DETECT_MIN_SAMPLES = 32
"""Fewest samples of quiet record (outside the pulse and its gaps) for :func:`detect_filter`."""
DETECT_RESOLUTION_HZ = 250.0
"""Welch segments resolve at least this frequency step where the record is long enough (the
CFC 60 and CFC 180 corners are 100 and 300 Hz)."""
DETECT_FLOOR = 1e-5
"""Spectra are compared in decades above this fraction of their maximum (window leakage)."""
DETECT_CLEAR_RATIO = 2.0
"""A detection is called uncertain when the runner-up's misfit is below this multiple of the
best's (e.g. when the model's own free-flight ringing rivals the noise at 100 kHz)."""
DETECT_MIN_NOISE_FRACTION = 1e-4
"""Quiet segments whose RMS is below this fraction of the peak hold no measurable noise (a model
record: what is left there is the model's own free-flight ringing, not white noise)."""
UNDETECTED_FILTER = "CFC1000"
"""Assumed when the record has no measurable noise: the class the IHRA headform tests use."""


def detect_filter(
    time_s: np.ndarray, accel_g: np.ndarray, sample_rate_hz: float
) -> tuple[str, str]:
    """(filter class, explanation) of a record whose sidecar does not declare it.

    The noise of the quiet parts of the record (before the contact onset and after the pulse,
    each 1 ms away from it; onset and end at 5 % of the resultant's peak) is assumed white at
    the sampler, so its spectrum has the shape |H(f)|^4 of the forward-backward CFC filter it
    went through (flat when unfiltered). The Welch spectrum, summed over axes, is compared in
    decades with every class of :data:`FILTERS` over (0, 0.8 x Nyquist] (above that the
    laboratory's anti-alias filter acts); the class with the smallest RMS misfit wins. Without
    a quiet segment of 32 samples or without measurable noise (RMS below 1e-4 of the peak),
    :data:`UNDETECTED_FILTER` is assumed.
    """
    from scipy import signal as sp_signal

    from headform.filters import cfc_sos

    time_s = np.asarray(time_s, dtype=np.float64)
    accel_g = np.asarray(accel_g, dtype=np.float64).reshape(time_s.size, -1)
    level = np.sqrt(np.sum(accel_g**2, axis=1))
    above = np.flatnonzero(level >= ONSET_FRACTION_OF_PEAK * float(level.max()))
    assumed = f"assumed {UNDETECTED_FILTER}"
    if above.size == 0:
        return UNDETECTED_FILTER, f"{assumed} (the record is zero)"
    segments = [
        accel_g[time_s < time_s[above[0]] - NOISE_GAP_S],
        accel_g[time_s > time_s[above[-1]] + NOISE_GAP_S],
    ]
    segments = [x for x in segments if x.shape[0] >= DETECT_MIN_SAMPLES]
    if not segments:
        return UNDETECTED_FILTER, (
            f"{assumed} (no quiet segment of >= {DETECT_MIN_SAMPLES} samples to detect it from)"
        )
    resolve = 2 ** math.ceil(math.log2(sample_rate_hz / DETECT_RESOLUTION_HZ))
    nperseg = min(max(64, resolve), min(x.shape[0] for x in segments))
    power = None
    for x in segments:
        f, p = sp_signal.welch(x, fs=sample_rate_hz, nperseg=nperseg, detrend="linear", axis=0)
        p = p.sum(axis=1) * x.shape[0]
        power = p if power is None else power + p
    band = (f > 0.0) & (f <= 0.4 * sample_rate_hz)
    quiet_rms_g = math.sqrt(sum(float(np.sum(x**2)) for x in segments)
                            / sum(x.size for x in segments))  # fmt: skip
    if not quiet_rms_g > DETECT_MIN_NOISE_FRACTION * float(level.max()):
        return UNDETECTED_FILTER, (
            f"{assumed} (quiet segments at {quiet_rms_g:.3g} g RMS, below "
            f"{DETECT_MIN_NOISE_FRACTION:g} of the peak: no measurable noise to detect it from)"
        )
    measured = np.log10(np.maximum(power[band] / np.max(power[band]), DETECT_FLOOR))
    misfit = {}
    for name in FILTERS:
        if name == "none":
            shape = np.ones(int(band.sum()))
        else:
            try:
                sos = cfc_sos(sample_rate_hz, int(name[3:]))
            except (InvalidParameterError, ValueError):
                continue  # the class needs a higher sample rate
            _, h = sp_signal.sosfreqz(sos, worN=f[band], fs=sample_rate_hz)
            shape = np.abs(h) ** 4
        model = np.log10(np.maximum(shape / np.max(shape), DETECT_FLOOR))
        offset = np.mean(measured - model)
        misfit[name] = float(np.sqrt(np.mean((measured - model - offset) ** 2)))
    order = sorted(misfit, key=misfit.get)
    best = order[0]
    ranked = ", ".join(f"{k} {misfit[k]:.2f}" for k in order)
    doubt = ""
    if len(order) > 1 and misfit[order[1]] < DETECT_CLEAR_RATIO * misfit[best]:
        doubt = f"; uncertain: {order[1]} fits nearly as well"
    return best, (
        f"detected {best} from the noise spectrum of the quiet segments "
        f"({sum(x.shape[0] for x in segments)} samples; RMS misfit in decades: {ranked}{doubt})"
    )
