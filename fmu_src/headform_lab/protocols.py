"""The drops the project reproduces: certification (seed Table 1) and laboratory validation
(seed Table 5)."""

from __future__ import annotations

from dataclasses import dataclass

from headform.params import DropConditions, HeadformParams, preset
from headform.solver import DropResult, simulate_drop
from headform_lab.seed_data import LabDrop, lab_drops, requirements

CERTIFICATION_DROP_HEIGHT_M = 0.376
VALIDATION_PEAK_BOUND_PCT = 8.2
VALIDATION_HIC_BOUND_PCT = 10.0
VALIDATION_HIC_HEIGHTS_M = (0.376, 0.5, 0.95)
"""The validation bounds of issue 2: every peak within 8.2 % of the laboratory (MADYMO's worst
row, seed Table 5) and HIC36 within 10 % at these heights (the hand-released 880 mm drop, whose
HIC MADYMO also missed by 19 %, is left out)."""
GTR9_IMPACT_ANGLE_DEG = {"adult": 25.0, "child": 40.0}
"""Headform axis tilt from the vertical in the GTR 9 form of the drop, if its rear face is held at
65 deg (adult) / 50 deg (child) to the vertical; these angles are not confirmed from the
regulation text here (see data/README.md). The seed's drops are vertical (0 deg)."""


@dataclass(frozen=True)
class CertificationRow:
    headform: str
    impact_angle_deg: float
    corridor_g: tuple[float, float]
    result: DropResult

    @property
    def passed(self) -> bool:
        lo, hi = self.corridor_g
        return lo <= self.result.peak_g <= hi


def certification(
    headform: str, impact_angle_deg: float = 0.0, params: HeadformParams | None = None
) -> CertificationRow:
    """The 376 mm certification drop of one headform against its corridor (seed Table 1)."""
    req = requirements(headform)
    p = params or preset(headform)
    cond = DropConditions(
        drop_height_m=CERTIFICATION_DROP_HEIGHT_M, impact_angle_deg=impact_angle_deg
    )
    corridor = (req.cert_peak_min_g, req.cert_peak_max_g)
    return CertificationRow(headform, impact_angle_deg, corridor, simulate_drop(p, cond))


@dataclass(frozen=True)
class ValidationRow:
    drop_height_m: float
    lab_peak_g: float
    lab_hic: float
    madymo_peak_g: float
    madymo_hic: float
    result: DropResult
    setup: str
    """The drop's set-up (``LabDrop.setup``): string_rig or hand_release_ground_plate."""

    @staticmethod
    def _error_pct(model: float, lab: float) -> float:
        return 100.0 * (model - lab) / lab

    @property
    def peak_error_pct(self) -> float:
        return self._error_pct(self.result.peak_g, self.lab_peak_g)

    @property
    def hic_error_pct(self) -> float:
        return self._error_pct(self.result.hic36, self.lab_hic)

    @property
    def madymo_peak_error_pct(self) -> float:
        return self._error_pct(self.madymo_peak_g, self.lab_peak_g)

    @property
    def madymo_hic_error_pct(self) -> float:
        return self._error_pct(self.madymo_hic, self.lab_hic)


def validation(
    params: HeadformParams | None = None,
    setups: dict[str, dict[str, float]] | None = None,
) -> list[ValidationRow]:
    """The four laboratory drops of the adult headform (seed Table 5), on the rigid plate, or with
    ``setups`` (set-up name -> parameter changes, e.g. the stored calibration's
    ``setup_effects``) applied to the drops of each set-up."""
    p = params or preset("adult")
    rows = [_validation_row(drop, p) for drop in lab_drops()]
    return with_setup_effects(rows, p, setups or {})


def with_setup_effects(
    rows: list[ValidationRow], params: HeadformParams, setups: dict[str, dict[str, float]]
) -> list[ValidationRow]:
    """``rows`` (of :func:`validation` with ``params``) with the drops of each set-up in
    ``setups`` run again with its parameter changes; the other rows as they are."""
    drops = {d.drop_height_m: d for d in lab_drops()}
    return [
        _validation_row(drops[r.drop_height_m], params.with_(**setups[r.setup]))
        if r.setup in setups
        else r
        for r in rows
    ]


def _validation_row(drop: LabDrop, params: HeadformParams) -> ValidationRow:
    result = simulate_drop(params, DropConditions(drop_height_m=drop.drop_height_m))
    return ValidationRow(
        drop.drop_height_m,
        drop.lab_peak_g,
        drop.lab_hic,
        drop.madymo_peak_g,
        drop.madymo_hic,
        result,
        drop.setup,
    )  # fmt: skip


def meets_validation_bounds(rows: list[ValidationRow]) -> bool:
    """Whether the rows of :func:`validation` are within the validation bounds."""
    return all(abs(r.peak_error_pct) <= VALIDATION_PEAK_BOUND_PCT for r in rows) and all(
        abs(r.hic_error_pct) <= VALIDATION_HIC_BOUND_PCT
        for r in rows
        if r.drop_height_m in VALIDATION_HIC_HEIGHTS_M
    )
