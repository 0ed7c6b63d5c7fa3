"""A drop test in memory, shared by the readers and writers of every data format
(:mod:`headform_lab.measured`, :mod:`headform_lab.iso_mme`): the declared conditions, the
accelerometer record, the error a malformed file raises and the sample-rate check."""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from headform.params import DropConditions, HeadformParams, InvalidParameterError, preset

AXES = "xyz"
HEADFORMS = ("adult", "child")
FILTERS = ("none", "CFC60", "CFC180", "CFC600", "CFC1000")
"""Allowed ``filter`` values: the SAE J211 / ISO 6487 channel frequency classes, or none."""
NOMINAL_DIAMETER_M = 0.165
SAMPLE_STEP_TOLERANCE = 0.05
"""Largest relative deviation of one time step from 1 / sample_rate_hz."""
SAMPLE_RATE_TOLERANCE = 1e-3
"""Largest relative deviation of the mean time step from 1 / sample_rate_hz."""


class DataFormatError(ValueError):
    """A measured-data file is malformed; the message names the file and, where known, the line."""

    def __init__(self, path: Path | str, line: int | None, message: str) -> None:
        self.path = Path(path)
        self.line = line
        self.reason = message
        where = f"{self.path}:{line}" if line is not None else f"{self.path}"
        super().__init__(f"{where}: {message}")


@dataclass(frozen=True)
class TestConditions:
    """Declared conditions of one drop test (SI units). ``setup`` names the test set-up (the
    rig, the support, the release: e.g. ``string_rig``); the tests that do not declare one
    (``""``) share one set-up."""

    headform: str
    drop_height_m: float
    sample_rate_hz: float
    filter: str
    impact_angle_deg: float = 0.0
    mass_kg: float | None = None
    diameter_m: float = NOMINAL_DIAMETER_M
    setup: str = ""

    __test__ = False  # not a pytest test class despite the name

    def __post_init__(self) -> None:
        if self.headform not in HEADFORMS:
            raise InvalidParameterError("headform", self.headform, f"one of {list(HEADFORMS)}")
        if self.filter not in FILTERS:
            raise InvalidParameterError("filter", self.filter, f"one of {list(FILTERS)}")
        if not isinstance(self.setup, str) or self.setup != self.setup.strip():
            raise InvalidParameterError("setup", self.setup, "a string without outer spaces")
        if self.mass_kg is None:
            object.__setattr__(self, "mass_kg", float(preset(self.headform).mass_kg))
        if not (is_number(self.drop_height_m) and self.drop_height_m > 0.0):
            raise InvalidParameterError("drop_height_m", self.drop_height_m, "a height > 0 m")
        if not (is_number(self.sample_rate_hz) and 0.0 < self.sample_rate_hz < 1e8):
            raise InvalidParameterError("sample_rate_hz", self.sample_rate_hz, "(0, 1e8) Hz")
        self.headform_params()
        self.drop_conditions()

    def headform_params(self) -> HeadformParams:
        """The validated headform preset with the declared mass and diameter."""
        return preset(self.headform, mass_kg=self.mass_kg, diameter_m=self.diameter_m)

    def drop_conditions(self, **overrides: object) -> DropConditions:
        """The validated solver drop conditions (free fall from ``drop_height_m``)."""
        values: dict[str, object] = {
            "drop_height_m": self.drop_height_m,
            "impact_angle_deg": self.impact_angle_deg,
        }
        values.update(overrides)
        return DropConditions(**values).validate()

    @property
    def cfc(self) -> int | None:
        """The channel frequency class as an integer (1000 for ``CFC1000``), None if unfiltered."""
        return None if self.filter == "none" else int(self.filter[3:])

    def to_dict(self) -> dict[str, object]:
        """The conditions by field name (``setup`` only when one is declared)."""
        out: dict[str, object] = {
            "headform": self.headform,
            "drop_height_m": self.drop_height_m,
            "impact_angle_deg": self.impact_angle_deg,
            "sample_rate_hz": self.sample_rate_hz,
            "filter": self.filter,
            "mass_kg": self.mass_kg,
            "diameter_m": self.diameter_m,
        }
        if self.setup:
            out["setup"] = self.setup
        return out


@dataclass(frozen=True, eq=False)
class MeasuredTest:
    """One measured (or simulated) drop test: declared conditions and the accelerometer record.

    ``time_s`` is (n,) strictly increasing with the declared sample rate; ``accel_g`` is (n, 3),
    body-frame x, y, z in g. ``source`` is the file the test was read from (empty if built).
    ``axes`` names the recorded axes (``"xyz"``, or a subset holding z such as ``"z"`` or
    ``"xz"``); the columns of the axes not recorded are zero. ``filter_source`` says whether
    ``conditions.filter`` was ``"declared"`` or ``"detected"`` (:func:`detect_filter`);
    ``notes`` are what the reader noticed and did not refuse (unused sidecar keys, an unused
    resultant column, a detected filter), for the loop's report.
    """

    name: str
    conditions: TestConditions
    time_s: np.ndarray
    accel_g: np.ndarray
    source: str = field(default="")
    axes: str = AXES
    filter_source: str = "declared"
    notes: tuple[str, ...] = ()

    __test__ = False

    def __post_init__(self) -> None:
        if not re.fullmatch(r"[A-Za-z0-9][A-Za-z0-9_.\-]*", self.name):
            raise InvalidParameterError(
                "name", self.name, "letters, digits, '_', '-', '.' (starting with a letter/digit)"
            )
        time_s = np.array(self.time_s, dtype=np.float64)
        accel_g = np.array(self.accel_g, dtype=np.float64)
        if time_s.ndim != 1 or time_s.size < 2:
            raise InvalidParameterError("time_s", time_s.shape, "a 1-D array of >= 2 samples")
        if accel_g.shape != (time_s.size, 3):
            raise InvalidParameterError("accel_g", accel_g.shape, f"shape ({time_s.size}, 3)")
        if not (np.all(np.isfinite(time_s)) and np.all(np.isfinite(accel_g))):
            raise InvalidParameterError("time_s/accel_g", "non-finite values", "finite numbers")
        step = np.diff(time_s)
        if np.any(step <= 0.0):
            raise InvalidParameterError("time_s", "not strictly increasing", "increasing times")
        bad = sample_rate_problem(step, self.conditions.sample_rate_hz)
        if bad is not None:
            raise InvalidParameterError("time_s", bad[1], "steps of 1 / sample_rate_hz")
        if self.axes not in ("xyz", "xz", "yz", "z"):
            raise InvalidParameterError("axes", self.axes, "'xyz', 'xz', 'yz' or 'z'")
        missing = [k for k, a in enumerate(AXES) if a not in self.axes]
        if missing and np.any(accel_g[:, missing] != 0.0):
            raise InvalidParameterError("accel_g", "non-zero unrecorded axis", "zero columns")
        if self.filter_source not in ("declared", "detected"):
            raise InvalidParameterError(
                "filter_source", self.filter_source, "'declared' or 'detected'"
            )
        object.__setattr__(self, "notes", tuple(str(n) for n in self.notes))
        time_s.setflags(write=False)
        accel_g.setflags(write=False)
        object.__setattr__(self, "time_s", time_s)
        object.__setattr__(self, "accel_g", accel_g)

    @property
    def resultant_g(self) -> np.ndarray:
        """Resultant acceleration (n,) in g, derived from the three axes."""
        return np.sqrt(np.sum(self.accel_g**2, axis=1))

    @property
    def n_samples(self) -> int:
        return int(self.time_s.size)

    @property
    def axis_mask(self) -> np.ndarray:
        """(3,) booleans: which of x, y, z are recorded."""
        return np.array([a in self.axes for a in AXES])


def sample_rate_problem(
    step_s: np.ndarray, sample_rate_hz: float
) -> tuple[int | None, str] | None:
    """(index of the first bad step or None for the mean, message), or None when consistent."""
    expected = 1.0 / sample_rate_hz
    deviation = np.abs(step_s - expected) / expected
    bad = np.flatnonzero(deviation > SAMPLE_STEP_TOLERANCE)
    if bad.size:
        i = int(bad[0])
        return i, (
            f"time step {step_s[i]:.6g} s inconsistent with the declared sample rate "
            f"{sample_rate_hz:g} Hz (step {expected:.6g} s)"
        )
    mean_rate = 1.0 / float(np.mean(step_s))
    if abs(mean_rate - sample_rate_hz) > SAMPLE_RATE_TOLERANCE * sample_rate_hz:
        return None, (
            f"mean sample rate of the time column {mean_rate:.6g} Hz inconsistent with the "
            f"declared {sample_rate_hz:g} Hz"
        )
    return None


def is_number(value: object) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)
