"""The seed's parameter sensitivity study (Tables 3 and 4) through HeadformImpactor.fmu.

:func:`run_sweep` runs the 68 drops of the seed's test matrices (376 mm certification drop,
34 runs per headform varying mass, diameter, CG and accelerometer location within the IHRA
tolerances) with the batch engine and writes into the output folder:

- ``sensitivity.csv``: one row per run (inputs, CFC 1000 peak_g, hic36, hic15, wall_s);
- ``extra_runs.csv``: runs the comparison needs that are not in the matrices: the base of the
  seed's Table 9 (actual CG, accelerometer at the centre; its S.No. 1) for each headform; the
  adult accelerometer-y series repeated with CG y = -4 mm (data/README.md: the seed's adult
  Table 9 behaves as if its CG y were -4 mm rather than the printed -0.4 mm); and the lateral
  CG and accelerometer steps without skin-plate friction, which isolate the role of friction
  in the rotation of the headform;
- ``sensitivity_tables.md``: Tables 6-9 with the seed's MADYMO values beside this model's, the
  percentage changes, and Table 10's bounds beside this model's changes;
- ``sensitivity_bars.png`` (percentage change per parameter step, both models and headforms)
  and ``sensitivity_runs.png`` (peak and HIC of every run against the corridor).

The seed's numbers come from :mod:`headform_lab.seed_data` (transcribed Tables 3, 4, 6-10).
"""

from __future__ import annotations

from collections.abc import Collection, Sequence
from dataclasses import dataclass
from pathlib import Path

from headform.params import HeadformParams
from headform_fmu.interface import HEADFORM_CODES
from headform_lab.seed_data import (
    HEADFORMS,
    MadymoResult,
    madymo_results,
    requirements,
    sensitivity_matrix,
    summary_bounds,
)
from headform_tools.batch import METRIC_COLUMNS, BatchReport, RunSpec, read_results, run_batch

MATRICES = ("seed",)
"""Test matrices :func:`run_sweep` knows: the seed's Tables 3 and 4."""

INPUT_COLUMNS = (
    "mass_kg", "diameter_m", "cg_x_m", "cg_y_m", "cg_z_m", "accel_x_m", "accel_y_m", "accel_z_m",
)  # fmt: skip
SWEEP_COLUMNS = ("headform", "test_no", *INPUT_COLUMNS, *METRIC_COLUMNS)
SWEEP_KEY = ("headform", "test_no")
EXTRA_COLUMNS = ("label", "headform", *INPUT_COLUMNS, "friction_coefficient", *METRIC_COLUMNS)
EXTRA_KEY = ("label",)

SENSITIVITY_CSV = "sensitivity.csv"
EXTRA_CSV = "extra_runs.csv"
TABLES_MD = "sensitivity_tables.md"
BARS_PNG = "sensitivity_bars.png"
RUNS_PNG = "sensitivity_runs.png"

ADULT_CG_Y_SUSPECTED_M = -0.004
"""The adult CG y that the seed's Table 9 implies (data/README.md), for the extra series."""
FRICTION = HeadformParams().friction_coefficient
"""The model's skin-plate friction coefficient (the FMU's default)."""

_CODE = {name: code for code, name in HEADFORM_CODES.items()}
_TABLE_TITLES = {
    6: "Table 6: mass (runs 1-5)",
    7: "Table 7: diameter (runs 6-10)",
    8: "Table 8: centre of gravity (runs 11-22; S.No. 1 = nominal)",
    9: "Table 9: accelerometer, actual CG (runs 23-34; S.No. 1 = extra run)",
}
_BASE_S_NO = {6: 3, 7: 3, 8: 1, 9: 1}
"""The S.No. each table's percentage changes refer to (the nominal value of its parameter)."""


def fmu_parameters(
    headform: str,
    mass_kg: float,
    diameter_m: float,
    cg_offset_m: Sequence[float],
    accel_offset_m: Sequence[float],
) -> dict[str, float | int]:
    """FMU parameter values of one headform variant (every other parameter at its default)."""
    if headform not in _CODE:
        raise ValueError(f"headform {headform!r} is invalid: allowed {sorted(_CODE)}")
    values: dict[str, float | int] = {"headform": _CODE[headform], "mass_kg": mass_kg,
                                      "diameter_m": diameter_m}  # fmt: skip
    for axis, cg, acc in zip("xyz", cg_offset_m, accel_offset_m, strict=True):
        values[f"cg_{axis}_m"] = float(cg)
        values[f"accel_{axis}_m"] = float(acc)
    return values


def _inputs(mass_kg: float, diameter_m: float, cg: Sequence[float], acc: Sequence[float]) -> dict:
    row = {"mass_kg": float(mass_kg), "diameter_m": float(diameter_m)}
    row.update({f"cg_{a}_m": float(v) for a, v in zip("xyz", cg, strict=True)})
    row.update({f"accel_{a}_m": float(v) for a, v in zip("xyz", acc, strict=True)})
    return row


def seed_specs(
    headforms: Sequence[str] = HEADFORMS, tests: Collection[int] | None = None
) -> list[RunSpec]:
    """The runs of the seed's Tables 3 (adult) and 4 (child), optionally only some test numbers."""
    specs = []
    for headform in headforms:
        for run in sensitivity_matrix(headform):
            if tests is not None and run.test_no not in tests:
                continue
            row = {
                "headform": headform,
                "test_no": run.test_no,
                **_inputs(run.mass_kg, run.diameter_m, run.cg_offset_m, run.accel_offset_m),
            }
            params = fmu_parameters(headform, run.mass_kg, run.diameter_m, run.cg_offset_m,
                                    run.accel_offset_m)  # fmt: skip
            specs.append(RunSpec(row, params))
    return specs


def extra_specs(headforms: Sequence[str] = HEADFORMS) -> list[RunSpec]:
    """Runs beyond Tables 3/4 that the comparison uses (see the module docstring)."""
    specs = []

    def add(label: str, headform: str, cg: Sequence[float], acc: Sequence[float],
            friction: float = FRICTION) -> None:  # fmt: skip
        req = requirements(headform)
        row = {
            "label": label,
            "headform": headform,
            **_inputs(req.mass_kg, req.diameter_m, cg, acc),
            "friction_coefficient": friction,
        }
        params = fmu_parameters(headform, req.mass_kg, req.diameter_m, cg, acc)
        specs.append(RunSpec(row, {**params, "friction_coefficient": friction}))

    zero = (0.0, 0.0, 0.0)
    for headform in headforms:
        base = madymo_results(9, headform)[0]
        add(f"{headform}_table9_base", headform, base.cg_offset_m, base.accel_offset_m)
        add(f"{headform}_no_friction_nominal", headform, zero, zero, 0.0)
        add(f"{headform}_no_friction_cg_x_+10mm", headform, (0.01, 0.0, 0.0), zero, 0.0)
        add(f"{headform}_no_friction_table9_base", headform, base.cg_offset_m, zero, 0.0)
        add(f"{headform}_no_friction_accel_x_+10mm", headform, base.cg_offset_m,
            (0.01, 0.0, 0.0), 0.0)  # fmt: skip
    if "adult" in headforms:
        cg = list(madymo_results(9, "adult")[0].cg_offset_m)
        cg[1] = ADULT_CG_Y_SUSPECTED_M
        for y_mm in (0, 5, 10, -5, -10):
            add(f"adult_cg_y_-4mm_accel_y_{y_mm:+d}mm", "adult", cg, (0.0, y_mm * 1e-3, 0.0))
    return specs


@dataclass
class SweepOutcome:
    """Files written by :func:`run_sweep` and the batch reports."""

    out_dir: Path
    matrix: BatchReport
    extra: BatchReport | None
    csv_path: Path
    tables_path: Path
    plot_paths: list[Path]


def run_sweep(
    out_dir: str | Path,
    fmu_path: str | Path,
    matrix: str = "seed",
    workers: int | None = None,
    scheduler: str | None = None,
    progress: bool = True,
    headforms: Sequence[str] = HEADFORMS,
    tests: Collection[int] | None = None,
    extras: bool = True,
    plots: bool = True,
) -> SweepOutcome:
    """Run (or complete) the sweep into ``out_dir``; write the CSV files, tables and plots.

    ``tests``: only these test numbers of the matrices (then without the extra runs)."""
    if matrix not in MATRICES:
        raise ValueError(f"matrix {matrix!r} is invalid: allowed {list(MATRICES)}")
    for headform in headforms:
        if headform not in HEADFORMS:
            raise ValueError(f"headform {headform!r} is invalid: allowed {list(HEADFORMS)}")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    specs = seed_specs(headforms, tests)
    common = {"workers": workers, "scheduler": scheduler, "progress": progress}
    report = run_batch(specs, fmu_path, out / SENSITIVITY_CSV, SWEEP_COLUMNS, SWEEP_KEY,
                       label="sensitivity matrix", **common)  # fmt: skip
    extra = None
    if extras and tests is None:
        extra = run_batch(extra_specs(headforms), fmu_path, out / EXTRA_CSV, EXTRA_COLUMNS,
                          EXTRA_KEY, label="extra runs", **common)  # fmt: skip
    data = load_sweep(out)
    tables = out / TABLES_MD
    tables.write_text(tables_markdown(data), encoding="utf-8")
    plot_paths = []
    if plots:
        plot_paths = [plot_bars(data, out / BARS_PNG), plot_runs(data, out / RUNS_PNG)]
    return SweepOutcome(out, report, extra, out / SENSITIVITY_CSV, tables, plot_paths)


# ---------------------------------------------------------------------- comparison
@dataclass(frozen=True)
class Result:
    peak_g: float
    hic36: float
    hic15: float


@dataclass
class SweepData:
    """This model's results by (headform, test_no) and by extra-run label."""

    matrix: dict[tuple[str, int], Result]
    extra: dict[str, Result]

    def ours(self, row: MadymoResult) -> Result | None:
        """This model's result for the parameters of one seed result row."""
        if row.table == 9 and row.s_no == 1:
            return self.extra.get(f"{row.headform}_table9_base")
        for test_no in row.matrix_test_nos:
            if (row.headform, test_no) in self.matrix:
                return self.matrix[(row.headform, test_no)]
        return None


def _result(row: dict[str, str]) -> Result:
    return Result(float(row["peak_g"]), float(row["hic36"]), float(row["hic15"]))


def load_sweep(out_dir: str | Path) -> SweepData:
    """Read ``sensitivity.csv`` (and ``extra_runs.csv`` if present) of a sweep folder."""
    out = Path(out_dir)
    matrix = {
        (k[0], int(k[1])): _result(row)
        for k, row in read_results(out / SENSITIVITY_CSV, SWEEP_COLUMNS, SWEEP_KEY).items()
    }
    extra = {}
    if (out / EXTRA_CSV).exists():
        extra = {
            k[0]: _result(row)
            for k, row in read_results(out / EXTRA_CSV, EXTRA_COLUMNS, EXTRA_KEY).items()
        }
    return SweepData(matrix, extra)


def pct(value: float, base: float) -> float:
    """Percentage change of ``value`` from ``base``."""
    return 100.0 * (value - base) / base


@dataclass(frozen=True)
class ComparisonRow:
    """One row of Tables 6-9: the seed's values, this model's, and both changes in %."""

    seed: MadymoResult
    ours: Result | None
    seed_peak_pct: float
    seed_hic_pct: float
    our_peak_pct: float | None
    our_hic_pct: float | None


def comparison(data: SweepData, table: int, headform: str) -> list[ComparisonRow]:
    """Rows of one seed table for one headform with this model's values beside them."""
    seed_rows = madymo_results(table, headform)
    base_seed = next(r for r in seed_rows if r.s_no == _BASE_S_NO[table])
    base_ours = data.ours(base_seed)
    rows = []
    for r in seed_rows:
        ours = data.ours(r)
        have = ours is not None and base_ours is not None
        rows.append(
            ComparisonRow(
                seed=r,
                ours=ours,
                seed_peak_pct=pct(r.peak_accel_g, base_seed.peak_accel_g),
                seed_hic_pct=pct(r.hic, base_seed.hic),
                our_peak_pct=pct(ours.peak_g, base_ours.peak_g) if have else None,
                our_hic_pct=pct(ours.hic36, base_ours.hic36) if have else None,
            )
        )
    return rows


def setting_text(r: MadymoResult) -> str:
    """The varied parameter of a seed result row, as printed in the seed (kg, mm)."""
    if r.table == 6:
        return f"{r.mass_kg:.2f} kg"
    if r.table == 7:
        return f"{r.diameter_m * 1e3:.1f} mm"
    vec = r.cg_offset_m if r.table == 8 else r.accel_offset_m
    return "(" + ", ".join(f"{v * 1e3:g}" for v in vec) + ") mm"


@dataclass(frozen=True)
class Table10Row:
    """One bound of the seed's Table 10 beside the seed's and this model's changes."""

    parameter: str
    axis: str
    headform: str
    quantity: str
    bound_text: str
    relation: str
    bound_pct: float
    seed_changes: tuple[float, ...]
    our_changes: tuple[float, ...] | None
    step_labels: tuple[str, ...]

    @property
    def seed_max_pct(self) -> float:
        return max(abs(c) for c in self.seed_changes)

    @property
    def our_max_pct(self) -> float | None:
        return None if self.our_changes is None else max(abs(c) for c in self.our_changes)

    @property
    def within_bound(self) -> bool | None:
        """This model's largest change obeys the seed's bound ('0%' read as < 0.5 %)."""
        if self.our_max_pct is None:
            return None
        limit = self.bound_pct if self.relation == "<" else 0.5
        return self.our_max_pct < limit

    @property
    def same_direction(self) -> bool | None:
        """This model changes the result the seed's way: for a '0%' bound, below 0.5 %; else
        every step with the seed's sign."""
        if self.our_changes is None:
            return None
        if self.relation == "=":
            return self.our_max_pct < 0.5
        return all(a * b > 0.0 for a, b in zip(self.seed_changes, self.our_changes, strict=True))

    @property
    def ratio(self) -> float | None:
        """This model's largest change over the seed's."""
        if self.our_max_pct is None or self.seed_max_pct == 0.0:
            return None
        return self.our_max_pct / self.seed_max_pct


_STEP_ROWS = {"z": (3, 5), "y": (7, 9), "x": (11, 13)}
"""S.No. of the +10 mm and -10 mm rows of Tables 8/9 for each axis."""


def table10(data: SweepData) -> list[Table10Row]:
    """Table 10's bounds with the changes behind them: per 0.1 kg / 1 mm step (mass, diameter:
    the largest of the three steps between rows two apart, as the seed's text), or at +-10 mm
    (CG, accelerometer), from the seed's Tables 6-9 and from this model."""
    rows = []
    for b in summary_bounds():
        attr, ours_attr = ("peak_accel_g", "peak_g") if b.quantity == "peak_accel" else (
            "hic", "hic36")  # fmt: skip
        if b.parameter in ("mass", "diameter"):
            comp = comparison(data, 6 if b.parameter == "mass" else 7, b.headform)
            pairs = [(comp[i], comp[i + 2]) for i in range(3)]
            seed = tuple(pct(getattr(hi.seed, attr), getattr(lo.seed, attr)) for lo, hi in pairs)
            ours = None
            if all(p.ours is not None for pair in pairs for p in pair):
                ours = tuple(pct(getattr(hi.ours, ours_attr), getattr(lo.ours, ours_attr))
                             for lo, hi in pairs)  # fmt: skip
            unit = "0.1 kg" if b.parameter == "mass" else "1 mm"
            labels = tuple(f"+{unit} from {setting_text(lo.seed)}" for lo, _ in pairs)
        else:
            comp = comparison(data, 8 if b.parameter == "cg" else 9, b.headform)
            by_s_no = {c.seed.s_no: c for c in comp}
            chosen = [by_s_no[s] for s in _STEP_ROWS[b.axis]]
            which = "seed_peak_pct" if attr == "peak_accel_g" else "seed_hic_pct"
            seed = tuple(getattr(c, which) for c in chosen)
            mine = [getattr(c, which.replace("seed", "our")) for c in chosen]
            ours = None if any(m is None for m in mine) else tuple(mine)
            labels = (f"+10 mm {b.axis}", f"-10 mm {b.axis}")
        rows.append(Table10Row(b.parameter, b.axis, b.headform, b.quantity, b.bound_text,
                               b.relation, b.bound_pct, seed, ours, labels))  # fmt: skip
    return rows


# ---------------------------------------------------------------------- markdown
def _f(value: float | None, fmt: str) -> str:
    return "n/a" if value is None else format(value, fmt)


def tables_markdown(data: SweepData) -> str:
    """The comparison report: Tables 6-9 side by side, Table 10, the extra series, notes."""
    lines = [
        "# Sensitivity study: the seed's Tables 6-10 beside this model",
        "",
        "376 mm certification drops onto the rigid plate through HeadformImpactor.fmu "
        "(fmpy). This model: peak resultant acceleration and HIC of the CFC 1000 filtered "
        "accelerometer record (the FMU's raw channels, filtered after the run). MADYMO: the "
        "seed's Tables 6-9 (HIC with a 36 ms window). Changes in % are from each table's "
        "nominal row (Tables 6/7: S.No. 3; Tables 8/9: S.No. 1). The absolute levels differ "
        "(this model's skin is identified on the seed's four laboratory drops, 255 g at "
        "376 mm; the seed's MADYMO model gives 232 g for that drop), so compare the changes.",
        "",
    ]
    for table in (6, 7, 8, 9):
        lines += [f"## {_TABLE_TITLES[table]}", "",
                  "| headform | S.No. | setting | runs | MADYMO peak (g) | ours peak (g) | "
                  "MADYMO peak % | ours peak % | MADYMO HIC | ours HIC36 | MADYMO HIC % | "
                  "ours HIC36 % |",
                  "|---|---:|---|---|---:|---:|---:|---:|---:|---:|---:|---:|"]  # fmt: skip
        for headform in HEADFORMS:
            for c in comparison(data, table, headform):
                r = c.seed
                runs = ",".join(str(n) for n in r.matrix_test_nos) or "extra"
                ours = c.ours
                lines.append(
                    f"| {headform} | {r.s_no} | {setting_text(r)} | {runs} | "
                    f"{r.peak_accel_g:.1f} | {_f(ours and ours.peak_g, '.1f')} | "
                    f"{c.seed_peak_pct:+.2f} | {_f(c.our_peak_pct, '+.2f')} | {r.hic:.1f} | "
                    f"{_f(ours and ours.hic36, '.1f')} | {c.seed_hic_pct:+.2f} | "
                    f"{_f(c.our_hic_pct, '+.2f')} |"
                )
        lines.append("")
    lines += [
        "## Table 10: the seed's bounds beside the changes",
        "",
        "Mass and diameter: the % change of one 0.1 kg / 1 mm step (the three steps between "
        "rows two apart of Tables 6/7); CG and accelerometer: the % change at +10 mm and "
        "-10 mm. 'within': this model's largest change obeys the seed's bound ('0%' read as "
        "below 0.5 %); 'direction': every step changes the result with the seed's sign (for a "
        "'0%' bound: by less than 0.5 %); 'ratio': our largest change over the seed's.",
        "",
        "| parameter | headform | quantity | seed bound | MADYMO changes % | our changes % | "
        "within | direction | ratio |",
        "|---|---|---|---|---|---|---|---|---:|",
    ]
    for t in table10(data):
        name = f"{t.parameter} {t.axis}".strip()
        seed = ", ".join(f"{c:+.2f}" for c in t.seed_changes)
        ours = "n/a" if t.our_changes is None else ", ".join(f"{c:+.2f}" for c in t.our_changes)
        within = {None: "n/a", True: "yes", False: "**no**"}[t.within_bound]
        direction = {None: "n/a", True: "yes", False: "**no**"}[t.same_direction]
        lines.append(f"| {name} | {t.headform} | {t.quantity} | {t.bound_text} | {seed} | "
                     f"{ours} | {within} | {direction} | {_f(t.ratio, '.2f')} |")  # fmt: skip
    lines += ["", *_extra_section(data), "", *_friction_section(data), "", *notes(data)]
    return "\n".join(lines) + "\n"


def _extra_section(data: SweepData) -> list[str]:
    base = data.extra.get("adult_cg_y_-4mm_accel_y_+0mm")
    if base is None:
        return []
    seed = {r.accel_offset_m[1]: r for r in madymo_results(9, "adult") if r.accel_offset_m[0] == 0
            and r.accel_offset_m[2] == 0}  # fmt: skip
    lines = [
        "## Adult Table 9, accelerometer y, with CG y = -4 mm instead of -0.4 mm",
        "",
        "| accel y (mm) | MADYMO peak % | ours, CG y -0.4 mm | ours, CG y -4 mm | "
        "MADYMO HIC % | ours, -0.4 mm | ours, -4 mm |",
        "|---:|---:|---:|---:|---:|---:|---:|",
    ]
    printed = {c.seed.accel_offset_m[1]: c for c in comparison(data, 9, "adult")
               if c.seed.s_no in (1, 6, 7, 8, 9)}  # fmt: skip
    s_base = seed[0.0]
    for y_mm in (5, 10, -5, -10):
        ours = data.extra.get(f"adult_cg_y_-4mm_accel_y_{y_mm:+d}mm")
        s = seed[y_mm * 1e-3]
        p = printed[y_mm * 1e-3]
        lines.append(
            f"| {y_mm:+d} | {pct(s.peak_accel_g, s_base.peak_accel_g):+.2f} | "
            f"{_f(p.our_peak_pct, '+.2f')} | "
            f"{_f(ours and pct(ours.peak_g, base.peak_g), '+.2f')} | "
            f"{pct(s.hic, s_base.hic):+.2f} | {_f(p.our_hic_pct, '+.2f')} | "
            f"{_f(ours and pct(ours.hic36, base.hic36), '+.2f')} |"
        )
    return lines


def _friction_section(data: SweepData) -> list[str]:
    needed = [f"{h}_no_friction_{k}" for h in HEADFORMS
              for k in ("nominal", "cg_x_+10mm", "table9_base", "accel_x_+10mm")]  # fmt: skip
    if not all(k in data.extra for k in needed):
        return []
    lines = [
        f"## The lateral steps with and without skin-plate friction (mu = {FRICTION:g} / 0)",
        "",
        "| headform | step | MADYMO peak % | ours peak % | ours, mu = 0 | MADYMO HIC % | "
        "ours HIC36 % | ours, mu = 0 |",
        "|---|---|---:|---:|---:|---:|---:|---:|",
    ]
    for headform in HEADFORMS:
        e = data.extra
        for table, label, base, step in (
            (8, "CG x +10 mm (Table 8)", "nominal", "cg_x_+10mm"),
            (9, "accelerometer x +10 mm, actual CG (Table 9)", "table9_base", "accel_x_+10mm"),
        ):
            c = next(c for c in comparison(data, table, headform) if c.seed.s_no == 11)
            b0 = e[f"{headform}_no_friction_{base}"]
            s0 = e[f"{headform}_no_friction_{step}"]
            lines.append(
                f"| {headform} | {label} | {c.seed_peak_pct:+.2f} | {_f(c.our_peak_pct, '+.2f')} "
                f"| {pct(s0.peak_g, b0.peak_g):+.2f} | {c.seed_hic_pct:+.2f} | "
                f"{_f(c.our_hic_pct, '+.2f')} | {pct(s0.hic36, b0.hic36):+.2f} |"
            )
    return lines


def _change_text(t: Table10Row) -> str:
    ours = "n/a" if t.our_changes is None else "/".join(f"{c:+.2f}" for c in t.our_changes)
    seed = "/".join(f"{c:+.2f}" for c in t.seed_changes)
    return f"{ours} % (MADYMO {seed} %)"


def _agree(rows: Sequence[Table10Row]) -> str:
    flags = [r.same_direction for r in rows]
    if None in flags:
        return "cannot be compared yet (runs missing)"
    if all(flags):
        return "has the seed's direction"
    if not any(flags):
        return "has the opposite direction or no change where the seed has one"
    return "has the seed's direction only in part"


def notes(data: SweepData) -> list[str]:
    """The discussion: each trend with its numbers and the physical reason."""
    rows = {(t.parameter, t.axis, t.headform, t.quantity): t for t in table10(data)}

    def pick(parameter: str, axis: str) -> list[Table10Row]:
        return [rows[(parameter, axis, h, q)] for h in HEADFORMS for q in ("peak_accel", "hic")]

    def text(parameter: str, axis: str) -> str:
        return "; ".join(f"{t.headform} {'peak' if t.quantity == 'peak_accel' else 'HIC'} "
                         f"{_change_text(t)}" for t in pick(parameter, axis))  # fmt: skip

    return [
        "## Why the trends agree or differ",
        "",
        f"- **Mass** (+0.1 kg steps: {text('mass', '')}). This model {_agree(pick('mass', ''))}. "
        "At a fixed drop height a heavier headform decelerates less: with a contact force "
        "rising as deflection^n the peak goes as m^(-1/(n+1)) (the seed's Table 6 gives about "
        "m^-0.4). Our adult follows with a smaller exponent; our child's peak hardly changes: in "
        "this model the peak of the 376 mm drop is a flat function of mass around 3.5 kg, while "
        "HIC still falls. The rigid-body scaling does not explain that; it comes from the skin "
        "(its own 0.6 kg and the viscoelastic branch calibrated on the adult drop) and is an "
        "open point of the solver, not of the FMU or of this study.",
        f"- **Diameter** (+1 mm steps: {text('diameter', '')}). This model "
        f"{_agree(pick('diameter', ''))}. The core stays 137 mm, so +1 mm of diameter is +0.5 mm "
        "(3.6 %) of skin: a softer, longer contact, lower peak and HIC. It is the largest effect "
        "of the tolerances in both models.",
        f"- **CG along the drop axis z** ({text('cg', 'z')}): the contact force acts along the "
        "axis through the CG, nothing rotates and the accelerometer on the rigid core reads the "
        "CG's acceleration: no change in either model.",
        f"- **CG off the axis, x and y** ({text('cg', 'x')}; y alike). This model "
        f"{_agree(pick('cg', 'x'))}. The normal force through the sphere centre has a lever arm "
        "r about the CG: the headform pitches, its effective mass at the contact falls to "
        "m / (1 + m r^2 / I) (the normal force drops) and the point on the force line, the centre "
        "where the accelerometer is, gains alpha r. Without friction (table above) our adult's "
        "peak and HIC rise as the seed's, and so does our child's HIC; our child's peak follows "
        "its flat dependence on mass (the pitch acts through a lower effective mass). With "
        "friction the gripping contact patch pushes sideways on the skin and its moment opposes "
        "the pitch (the accelerometer-offset effect, proportional to alpha, shrinks by about a "
        "quarter) while the normal force still drops, so the net change is small or negative. "
        "Symmetric in +-x and +-y in both models.",
        f"- **Accelerometer offset x** ({text('accelerometer', 'x')}). This model "
        f"{_agree(pick('accelerometer', 'x'))}. On a rigid core a sensor at r_a reads "
        "a_cg + alpha x r_a + omega x (omega x r_a). With the CG at the centre nothing pitches "
        "in a vertical drop and the offset would change nothing; with the actual, off-centre CG "
        "the core pitches and a sensor moved towards the CG reads less. Our core is a real rigid "
        "6-DOF body with that CG, so it shows the seed's effect for the seed's reason. With "
        "friction our magnitudes are close to the seed's, without friction larger (table "
        "above): the seed's Tables 8 and 9 are not matched by one friction behaviour of this "
        "model, a question for the measured-data loop.",
        f"- **Accelerometer offset z** ({text('accelerometer', 'z')}): alpha x r_a is then "
        "horizontal and adds to the resultant only in second order: no change in either model.",
        f"- **Accelerometer offset y** ({text('accelerometer', 'y')}). The printed adult CG y is "
        "-0.4 mm, a tenth of its x (4.3 mm), so our adult y effect is a tenth of the x effect; "
        "the seed's adult y effect is as large as its x effect, which needs |CG y| near 4 mm. "
        "The series with CG y = -4 mm above reproduces the seed's adult y column, which supports "
        "the misprint reading of data/README.md. The child's printed CG (3.3, 0.5, -2.5) mm "
        "gives the seed's small child y effect as printed.",
    ]


# ---------------------------------------------------------------------- plots
_BAR_STEPS: tuple[tuple[str, int, int], ...] = (
    ("mass -0.1 kg", 6, 1), ("mass +0.1 kg", 6, 5),
    ("diam. -1 mm", 7, 1), ("diam. +1 mm", 7, 5),
    ("CG x +10", 8, 11), ("CG x -10", 8, 13), ("CG y +10", 8, 7), ("CG y -10", 8, 9),
    ("CG z +10", 8, 3), ("CG z -10", 8, 5),
    ("acc. x +10", 9, 11), ("acc. x -10", 9, 13), ("acc. y +10", 9, 7), ("acc. y -10", 9, 9),
    ("acc. z +10", 9, 3), ("acc. z -10", 9, 5),
)  # fmt: skip
"""(label, table, S.No.) of the bars: each tolerance step, % change from the table's base."""


def plot_bars(data: SweepData, path: str | Path) -> Path:
    """Bars of the % change of peak and HIC per parameter step, MADYMO beside this model."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    fig, axes = plt.subplots(2, 2, figsize=(14, 8), dpi=110, sharex=True)
    x = np.arange(len(_BAR_STEPS))
    for col, headform in enumerate(HEADFORMS):
        comps = {t: {c.seed.s_no: c for c in comparison(data, t, headform)} for t in (6, 7, 8, 9)}
        for row, (quantity, seed_attr, our_attr) in enumerate(
            (("peak", "seed_peak_pct", "our_peak_pct"), ("HIC36", "seed_hic_pct", "our_hic_pct"))
        ):
            ax = axes[row, col]
            chosen = [comps[t][s] for _, t, s in _BAR_STEPS]
            seed = [getattr(c, seed_attr) for c in chosen]
            ours = [getattr(c, our_attr) for c in chosen]
            ours = [np.nan if v is None else v for v in ours]
            ax.bar(x - 0.2, seed, 0.4, label="MADYMO (seed)", color="C7")
            ax.bar(x + 0.2, ours, 0.4, label="this model (FMU)", color="C0")
            ax.axhline(0.0, color="k", lw=0.6)
            ax.set_title(f"{headform}: {quantity} change")
            ax.set_ylabel("change from nominal (%)")
            ax.grid(axis="y", alpha=0.3)
            ax.set_xticks(x, [s[0] for s in _BAR_STEPS], rotation=60, ha="right", fontsize=8)
    axes[0, 0].legend(fontsize=8)
    fig.suptitle("IHRA tolerance steps (seed Tables 6-9): % change of peak and HIC")
    fig.tight_layout()
    out = Path(path)
    fig.savefig(out)
    plt.close(fig)
    return out


def plot_runs(data: SweepData, path: str | Path) -> Path:
    """Peak and HIC36 of every matrix run for both models, with the certification corridor."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 2, figsize=(13, 7), dpi=110, sharex=True)
    for col, headform in enumerate(HEADFORMS):
        tests = [run.test_no for run in sensitivity_matrix(headform)]
        seed = {}
        for table in (6, 7, 8, 9):
            for r in madymo_results(table, headform):
                for n in r.matrix_test_nos:
                    seed[n] = r
        ours = [data.matrix.get((headform, n)) for n in tests]
        req = requirements(headform)
        for row, (seed_attr, our_attr, label) in enumerate(
            (("peak_accel_g", "peak_g", "peak (g)"), ("hic", "hic36", "HIC36"))
        ):
            ax = axes[row, col]
            ax.plot(tests, [getattr(seed[n], seed_attr) for n in tests], "s-", color="C7",
                    ms=4, label="MADYMO (seed)")  # fmt: skip
            ax.plot(tests, [float("nan") if o is None else getattr(o, our_attr) for o in ours],
                    "o-", color="C0", ms=4, label="this model (FMU)")  # fmt: skip
            if row == 0:
                ax.axhspan(req.cert_peak_min_g, req.cert_peak_max_g, color="C2", alpha=0.12,
                           label="certification corridor")  # fmt: skip
            for edge in (5.5, 10.5, 22.5):
                ax.axvline(edge, color="k", lw=0.5, ls=":")
            ax.set_ylabel(label)
            ax.set_title(f"{headform} (mass 1-5, diameter 6-10, CG 11-22, accelerometer 23-34)",
                         fontsize=9)  # fmt: skip
            ax.grid(alpha=0.3)
        axes[1, col].set_xlabel("test no. (seed Table 3 / 4)")
    axes[0, 0].legend(fontsize=8)
    fig.tight_layout()
    out = Path(path)
    fig.savefig(out)
    plt.close(fig)
    return out
