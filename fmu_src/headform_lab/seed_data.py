"""Typed access to the seed paper's numbers shipped in ``headform_lab/data/``.

The seed paper is "MADYMO Modeling of the IHRA Head-form Impactor"; every CSV file in the data
folder starts with ``# source:`` comment lines naming the table and any correction, then one
header row whose column names carry the units (SI: kg, m, s, Pa, g for acceleration in units of
standard gravity). ``data/README.md`` lists the transcription notes and the values the paper
does not give.

The generic parser :func:`read_table` takes a path so that it can be tested on broken files; a
malformed file (missing or wrong header, wrong column count, non-numeric value) raises
:class:`DataFileError`, a ``ValueError`` whose message names the file and the line number.
"""

from __future__ import annotations

import csv
import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from headform.params import InvalidParameterError

HEADFORMS = ("adult", "child")
SENSITIVITY_TABLES = (6, 7, 8, 9)

_FILES = {
    1: "table1_requirements.csv",
    3: "table3_adult_matrix.csv",
    4: "table4_child_matrix.csv",
    5: "table5_lab_drops.csv",
    6: "table6_mass.csv",
    7: "table7_diameter.csv",
    8: "table8_cg.csv",
    9: "table9_accelerometer.csv",
    10: "table10_summary.csv",
}
CONSTANTS_FILE = "seed_constants.csv"

ColumnKinds = Mapping[str, type]
"""Ordered column name -> ``float``, ``int`` or ``str``."""


class DataFileError(ValueError):
    """A data file is malformed; the message starts with ``file:line:``."""

    def __init__(self, path: str | Path, line: int, problem: str) -> None:
        self.path = str(path)
        self.line = line
        super().__init__(f"{path}:{line}: {problem}")


@dataclass(frozen=True)
class Table:
    """Typed rows of one CSV data file, with the file line of each row."""

    path: str
    columns: tuple[str, ...]
    rows: tuple[dict[str, float | int | str], ...]
    lines: tuple[int, ...]
    source: tuple[str, ...]

    def column(self, name: str) -> np.ndarray:
        """One numeric column as a float array."""
        if name not in self.columns:
            raise KeyError(f"{self.path}: no column {name!r}; columns are {self.columns}")
        return np.array([float(row[name]) for row in self.rows])


def read_table(path: str | Path, kinds: ColumnKinds) -> Table:
    """Parse a commented CSV file whose header must equal ``kinds``' keys, in order.

    Lines starting with ``#`` are comments (``# source: ...`` lines are collected), blank lines
    are skipped. Empty ``str`` fields are allowed, empty numeric fields are not.
    """
    path = Path(path)
    return parse_table(str(path), path.read_text(encoding="utf-8"), kinds)


def parse_table(label: str, text: str, kinds: ColumnKinds) -> Table:
    """Parse CSV ``text``; ``label`` (the file name) prefixes every error message."""
    expected = tuple(kinds)
    source: list[str] = []
    header_seen = False
    rows: list[dict[str, float | int | str]] = []
    lines: list[int] = []
    text_lines = text.splitlines()
    for lineno, raw in enumerate(text_lines, start=1):
        stripped = raw.strip()
        if not stripped:
            continue
        if stripped.startswith("#"):
            comment = stripped[1:].strip()
            if comment.startswith("source:"):
                source.append(comment[len("source:") :].strip())
            continue
        fields = [f.strip() for f in next(csv.reader([raw]))]
        if not header_seen:
            if tuple(fields) != expected:
                raise DataFileError(
                    label,
                    lineno,
                    f"missing or wrong header: expected {','.join(expected)!r}, found {raw!r}",
                )
            header_seen = True
            continue
        if len(fields) != len(expected):
            raise DataFileError(
                label, lineno, f"expected {len(expected)} columns, found {len(fields)}: {raw!r}"
            )
        row: dict[str, float | int | str] = {}
        for name, value in zip(expected, fields, strict=True):
            row[name] = _convert(label, lineno, name, value, kinds[name])
        rows.append(row)
        lines.append(lineno)
    if not header_seen:
        raise DataFileError(label, len(text_lines), "no header row (empty or comments only)")
    if not rows:
        raise DataFileError(label, len(text_lines), "header but no data rows")
    return Table(label, expected, tuple(rows), tuple(lines), tuple(source))


def _convert(label: str, lineno: int, name: str, value: str, kind: type) -> float | int | str:
    if kind is str:
        return value
    try:
        number = int(value) if kind is int else float(value)
    except ValueError:
        raise DataFileError(
            label, lineno, f"column {name!r}: {value!r} is not a valid {kind.__name__}"
        ) from None
    if isinstance(number, float) and not math.isfinite(number):
        raise DataFileError(label, lineno, f"column {name!r}: {value!r} is not finite")
    return number


def shipped_table(filename: str, kinds: ColumnKinds) -> Table:
    """Parse a CSV file shipped in ``headform_lab/data`` (read through importlib.resources)."""
    resource = resources.files("headform_lab").joinpath("data", filename)
    return parse_table(f"headform_lab/data/{filename}", resource.read_text(encoding="utf-8"), kinds)


def _table(number: int, kinds: ColumnKinds) -> Table:
    return shipped_table(_FILES[number], kinds)


def _check_headform(headform: str) -> None:
    if headform not in HEADFORMS:
        raise InvalidParameterError("headform", headform, f"one of {list(HEADFORMS)}")


Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class Requirements:
    """Table 1: IHRA headform characteristics (SI)."""

    headform: str
    mass_kg: float
    mass_tolerance_kg: float
    diameter_m: float
    diameter_tolerance_m: float
    cg_offset_max_m: float
    accel_offset_max_m: float
    cert_peak_min_g: float
    cert_peak_max_g: float


_REQUIREMENT_KINDS: dict[str, type] = {"headform": str} | {
    name: float for name in list(Requirements.__dataclass_fields__)[1:]
}


def requirements(headform: str) -> Requirements:
    """Table 1 requirements of the ``"adult"`` or ``"child"`` headform."""
    _check_headform(headform)
    table = _table(1, _REQUIREMENT_KINDS)
    for row in table.rows:
        if row["headform"] == headform:
            return Requirements(**row)
    raise DataFileError(table.path, table.lines[-1], f"no row for headform {headform!r}")


@dataclass(frozen=True)
class MatrixRun:
    """One run of the sensitivity test matrix (Tables 3 and 4)."""

    test_no: int
    mass_kg: float
    diameter_m: float
    cg_offset_m: Vec3
    accel_offset_m: Vec3


_MATRIX_KINDS: dict[str, type] = {
    "test_no": int,
    "mass_kg": float,
    "diameter_m": float,
    "cg_x_m": float,
    "cg_y_m": float,
    "cg_z_m": float,
    "accel_x_m": float,
    "accel_y_m": float,
    "accel_z_m": float,
}


def sensitivity_matrix(headform: str) -> list[MatrixRun]:
    """Tables 3 (adult) and 4 (child): the 34 MADYMO runs of the sensitivity study."""
    _check_headform(headform)
    table = _table(3 if headform == "adult" else 4, _MATRIX_KINDS)
    return [
        MatrixRun(
            test_no=int(r["test_no"]),
            mass_kg=float(r["mass_kg"]),
            diameter_m=float(r["diameter_m"]),
            cg_offset_m=(float(r["cg_x_m"]), float(r["cg_y_m"]), float(r["cg_z_m"])),
            accel_offset_m=(float(r["accel_x_m"]), float(r["accel_y_m"]), float(r["accel_z_m"])),
        )
        for r in table.rows
    ]


@dataclass(frozen=True)
class LabDrop:
    """Table 5: adult MADYMO model against a laboratory drop, % errors as printed."""

    drop_height_m: float
    madymo_peak_g: float
    lab_peak_g: float
    peak_error_pct: float
    madymo_hic: float
    lab_hic: float
    hic_error_pct: float
    setup: str
    """How the drop was made: ``string_rig`` (376, 500 mm) or ``hand_release_ground_plate`` (880,
    950 mm, released by hand onto a steel plate on the ground)."""

    @property
    def peak_error_recomputed_pct(self) -> float:
        """100 (lab - MADYMO) / lab: the paper's sign convention."""
        return 100.0 * (self.lab_peak_g - self.madymo_peak_g) / self.lab_peak_g

    @property
    def hic_error_recomputed_pct(self) -> float:
        return 100.0 * (self.lab_hic - self.madymo_hic) / self.lab_hic


_LAB_DROP_KINDS: dict[str, type] = {name: float for name in LabDrop.__dataclass_fields__} | {
    "setup": str
}


def lab_drops() -> list[LabDrop]:
    """Table 5: the four adult drops (376, 500, 880, 950 mm)."""
    return [LabDrop(**row) for row in _table(5, _LAB_DROP_KINDS).rows]


@dataclass(frozen=True)
class MadymoResult:
    """One row of Tables 6-9 with the full parameter set of that MADYMO run.

    Parameters the table does not vary are filled in as the paper states: nominal mass and
    165 mm diameter, centre of gravity and accelerometer at the sphere centre, except in Table 9
    where the centre of gravity is the actual one of runs 23-34. ``matrix_test_nos`` lists the
    runs of Tables 3/4 with exactly these parameters (empty for Table 9, S.No. 1).
    """

    table: int
    headform: str
    s_no: int
    mass_kg: float
    diameter_m: float
    cg_offset_m: Vec3
    accel_offset_m: Vec3
    peak_accel_g: float
    hic: float
    matrix_test_nos: tuple[int, ...]


_RESULT_KINDS: dict[int, dict[str, type]] = {
    6: {"headform": str, "s_no": int, "mass_kg": float, "peak_accel_g": float, "hic": float},
    7: {"headform": str, "s_no": int, "diameter_m": float, "peak_accel_g": float, "hic": float},
    8: {
        "headform": str,
        "s_no": int,
        "cg_x_m": float,
        "cg_y_m": float,
        "cg_z_m": float,
        "peak_accel_g": float,
        "hic": float,
    },
    9: {
        "headform": str,
        "s_no": int,
        "accel_x_m": float,
        "accel_y_m": float,
        "accel_z_m": float,
        "peak_accel_g": float,
        "hic": float,
    },
}


def madymo_results(table: int, headform: str) -> list[MadymoResult]:
    """Tables 6 (mass), 7 (diameter), 8 (centre of gravity), 9 (accelerometer) for a headform."""
    if table not in SENSITIVITY_TABLES:
        raise InvalidParameterError("table", table, f"one of {list(SENSITIVITY_TABLES)}")
    _check_headform(headform)
    nominal = requirements(headform)
    matrix = sensitivity_matrix(headform)
    actual_cg = matrix[22].cg_offset_m
    zero: Vec3 = (0.0, 0.0, 0.0)
    data = _table(table, _RESULT_KINDS[table])
    results = []
    for row in data.rows:
        if row["headform"] != headform:
            continue
        mass = float(row.get("mass_kg", nominal.mass_kg))
        diameter = float(row.get("diameter_m", nominal.diameter_m))
        cg = _vec(row, "cg") if table == 8 else (actual_cg if table == 9 else zero)
        accel = _vec(row, "accel") if table == 9 else zero
        runs = tuple(
            run.test_no
            for run in matrix
            if (run.mass_kg, run.diameter_m, run.cg_offset_m, run.accel_offset_m)
            == (mass, diameter, cg, accel)
        )
        results.append(
            MadymoResult(
                table=table,
                headform=headform,
                s_no=int(row["s_no"]),
                mass_kg=mass,
                diameter_m=diameter,
                cg_offset_m=cg,
                accel_offset_m=accel,
                peak_accel_g=float(row["peak_accel_g"]),
                hic=float(row["hic"]),
                matrix_test_nos=runs,
            )
        )
    if not results:
        raise DataFileError(data.path, data.lines[-1], f"no rows for headform {headform!r}")
    return results


def _vec(row: Mapping[str, float | int | str], prefix: str) -> Vec3:
    return (float(row[f"{prefix}_x_m"]), float(row[f"{prefix}_y_m"]), float(row[f"{prefix}_z_m"]))


@dataclass(frozen=True)
class SummaryBound:
    """Table 10: a stated bound on the % change of a result for one parameter step.

    ``relation`` is ``"<"`` (change below ``bound_pct``) or ``"="`` (printed as an exact value,
    only ``0%`` occurs: the result did not change at the paper's precision).
    """

    parameter: str
    axis: str
    variation_as_printed: str
    headform: str
    quantity: str
    bound_text: str
    relation: str
    bound_pct: float


_BOUND = re.compile(r"^(<?)(\d+(?:\.\d+)?)%$")
_SUMMARY_KINDS: dict[str, type] = {
    "parameter": str,
    "axis": str,
    "variation_as_printed": str,
    "headform": str,
    "quantity": str,
    "bound": str,
}


def parse_bound(text: str) -> tuple[str, float]:
    """``'<1%'`` -> ``('<', 1.0)``, ``'0%'`` -> ``('=', 0.0)``; ValueError otherwise."""
    match = _BOUND.match(text.replace(" ", ""))
    if match is None:
        raise ValueError(f"bound {text!r} is not of the form '<N%' or 'N%'")
    return ("<" if match.group(1) else "="), float(match.group(2))


def summary_bounds(path: str | Path | None = None) -> list[SummaryBound]:
    """Table 10 as typed bounds (``path`` overrides the shipped file, for tests)."""
    table = read_table(path, _SUMMARY_KINDS) if path is not None else _table(10, _SUMMARY_KINDS)
    bounds = []
    for row, lineno in zip(table.rows, table.lines, strict=True):
        try:
            relation, value = parse_bound(str(row["bound"]))
        except ValueError as exc:
            raise DataFileError(table.path, lineno, str(exc)) from None
        bounds.append(
            SummaryBound(
                parameter=str(row["parameter"]),
                axis=str(row["axis"]),
                variation_as_printed=str(row["variation_as_printed"]),
                headform=str(row["headform"]),
                quantity=str(row["quantity"]),
                bound_text=str(row["bound"]),
                relation=relation,
                bound_pct=value,
            )
        )
    return bounds


@dataclass(frozen=True)
class SeedConstant:
    """A scalar quoted in the seed paper's text."""

    name: str
    value: float
    unit: str
    section: str
    note: str


_CONSTANT_KINDS: dict[str, type] = {
    "name": str,
    "value": float,
    "unit": str,
    "section": str,
    "note": str,
}


def seed_constants(path: str | Path | None = None) -> dict[str, SeedConstant]:
    """All constants of ``seed_constants.csv`` by name (``path`` overrides, for tests)."""
    table = (
        read_table(path, _CONSTANT_KINDS)
        if path is not None
        else shipped_table(CONSTANTS_FILE, _CONSTANT_KINDS)
    )
    constants: dict[str, SeedConstant] = {}
    for row, lineno in zip(table.rows, table.lines, strict=True):
        name = str(row["name"])
        if name in constants:
            raise DataFileError(table.path, lineno, f"duplicate constant {name!r}")
        constants[name] = SeedConstant(**row)
    return constants


def seed_constant(name: str) -> float:
    """The value of one seed constant; KeyError naming the known names otherwise."""
    constants = seed_constants()
    if name not in constants:
        raise KeyError(f"no seed constant {name!r}; known: {sorted(constants)}")
    return constants[name].value


def data_files() -> Sequence[str]:
    """Names of every CSV file this module reads."""
    return (*_FILES.values(), CONSTANTS_FILE)
