"""Monte Carlo study of the IHRA tolerances, sampled jointly, through HeadformImpactor.fmu.

The seed varied one parameter at a time (Tables 3/4). Here every tolerance of the seed's
Table 1 varies at once, each uniformly within its band: mass +-0.1 kg, diameter +-1 mm, and the
centre of gravity and the accelerometer each anywhere inside the 10 mm ball around the sphere
centre (uniform in the ball's volume). A ball is not a box, so the eight sampled variables are
independent uniforms that map onto it exactly: for each point, u in [0, 1] (radius
R u^(1/3)), the cosine of the polar angle in [-1, 1] and the azimuth in [0, 2 pi).

Two designs, both run with the batch engine (resumable, one CSV):

- ``random``: ``n`` independent samples (numpy's PCG64 with the given seed): the distribution of
  peak and HIC and the probability of leaving the certification corridor, with its exact
  (Clopper-Pearson) 95 % interval;
- ``sobol<N>``: Saltelli's extension of the Sobol' sequence (SALib), N base samples, N (2D + 2)
  runs, D = 4 groups (mass, diameter, CG, accelerometer; the CG's three variables form one
  group) or D = 8 variables; first-order and total Sobol' indices of peak and HIC36 with
  SALib's bootstrap confidence intervals.

Plus the ``nominal`` run (no deviation) for reference. Outputs in the folder:
``montecarlo_<headform>.csv``, ``.json`` (summary), ``.md``, ``_hist.png`` and ``_sobol.png``.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from headform_lab.seed_data import HEADFORMS, requirements
from headform_tools.batch import BatchReport, RunSpec, read_results, run_batch
from headform_tools.sweep import INPUT_COLUMNS, fmu_parameters

MC_COLUMNS = ("design", "index", "headform", *INPUT_COLUMNS, "peak_g", "hic36", "hic15", "wall_s")
MC_KEY = ("design", "index")

VARIABLES = (
    "mass_kg", "diameter_m",
    "cg_radius_u", "cg_cos_polar", "cg_azimuth_rad",
    "accel_radius_u", "accel_cos_polar", "accel_azimuth_rad",
)  # fmt: skip
"""The independent uniform variables of the study (see the module docstring)."""
GROUPS = ("mass", "diameter", "cg", "cg", "cg", "accelerometer", "accelerometer", "accelerometer")
SOBOL_BY = ("group", "variable")
QUANTITIES = ("peak_g", "hic36")


def bounds(headform: str) -> list[tuple[float, float]]:
    """Lower and upper bound of each of :data:`VARIABLES` for a headform (seed Table 1)."""
    req = requirements(headform)
    return [
        (req.mass_kg - req.mass_tolerance_kg, req.mass_kg + req.mass_tolerance_kg),
        (req.diameter_m - req.diameter_tolerance_m, req.diameter_m + req.diameter_tolerance_m),
        (0.0, 1.0), (-1.0, 1.0), (0.0, 2.0 * math.pi),
        (0.0, 1.0), (-1.0, 1.0), (0.0, 2.0 * math.pi),
    ]  # fmt: skip


def salib_problem(headform: str, by: str = "group") -> dict:
    """The SALib problem of a headform; ``by`` = "group" (D = 4) or "variable" (D = 8)."""
    if by not in SOBOL_BY:
        raise ValueError(f"sobol_by {by!r} is invalid: allowed {list(SOBOL_BY)}")
    problem = {"num_vars": len(VARIABLES), "names": list(VARIABLES), "bounds": bounds(headform)}
    if by == "group":
        problem["groups"] = list(GROUPS)
    return problem


def ball_points(u: np.ndarray, cos_polar: np.ndarray, azimuth: np.ndarray, radius: float):
    """Points of the ball of ``radius`` from (u, cos polar, azimuth): uniform in its volume
    when the three are uniform on [0, 1], [-1, 1], [0, 2 pi). Shape (n, 3)."""
    r = radius * np.cbrt(u)
    sin_polar = np.sqrt(np.clip(1.0 - cos_polar**2, 0.0, 1.0))
    return np.column_stack(
        [r * sin_polar * np.cos(azimuth), r * sin_polar * np.sin(azimuth), r * cos_polar]
    )


def to_parameters(headform: str, x: np.ndarray) -> list[dict[str, object]]:
    """Rows of :data:`VARIABLES` values -> mass, diameter, CG and accelerometer offsets."""
    x = np.atleast_2d(np.asarray(x, dtype=float))
    if x.shape[1] != len(VARIABLES):
        raise ValueError(f"samples have {x.shape[1]} columns, expected {len(VARIABLES)}")
    req = requirements(headform)
    cg = ball_points(x[:, 2], x[:, 3], x[:, 4], req.cg_offset_max_m)
    acc = ball_points(x[:, 5], x[:, 6], x[:, 7], req.accel_offset_max_m)
    return [
        {"mass_kg": float(x[i, 0]), "diameter_m": float(x[i, 1]),
         "cg_offset_m": tuple(float(v) for v in cg[i]),
         "accel_offset_m": tuple(float(v) for v in acc[i])}
        for i in range(x.shape[0])
    ]  # fmt: skip


def random_design(headform: str, n: int, seed: int) -> np.ndarray:
    """``n`` independent samples of :data:`VARIABLES` (numpy default_rng(seed)); the first
    rows do not depend on ``n``, so a larger rerun extends a smaller one."""
    if n < 0:
        raise ValueError(f"n = {n} is invalid: allowed an integer >= 0")
    lo, hi = np.array(bounds(headform)).T
    return lo + (hi - lo) * np.random.default_rng(seed).random((n, len(VARIABLES)))


def sobol_design(headform: str, base: int, seed: int, by: str = "group") -> np.ndarray:
    """Saltelli's sample with ``base`` base samples: base (2D + 2) rows (D groups/variables)."""
    from SALib.sample import sobol

    if base < 2 or base & (base - 1):
        raise ValueError(f"sobol base = {base} is invalid: allowed a power of 2, >= 2")
    return sobol.sample(salib_problem(headform, by), base, calc_second_order=True, seed=seed)


def sobol_indices(problem: dict, y: np.ndarray, seed: int = 0) -> dict[str, list]:
    """First-order and total indices (with 95 % confidence half-widths) of one output."""
    from SALib.analyze import sobol

    res = sobol.analyze(problem, np.asarray(y, dtype=float), calc_second_order=True,
                        print_to_console=False, seed=seed)  # fmt: skip
    names = sorted(set(problem["groups"]), key=problem["groups"].index) if problem.get(
        "groups") else list(problem["names"])  # fmt: skip
    return {
        "names": names,
        **{k: [float(v) for v in res[k]] for k in ("S1", "S1_conf", "ST", "ST_conf")},
    }


def run_spec(design: str, index: int, headform: str, p: dict) -> RunSpec:
    cg, acc = p["cg_offset_m"], p["accel_offset_m"]
    row = {"design": design, "index": index, "headform": headform,
           "mass_kg": p["mass_kg"], "diameter_m": p["diameter_m"],
           **{f"cg_{a}_m": v for a, v in zip("xyz", cg, strict=True)},
           **{f"accel_{a}_m": v for a, v in zip("xyz", acc, strict=True)}}  # fmt: skip
    return RunSpec(row, fmu_parameters(headform, p["mass_kg"], p["diameter_m"], cg, acc))


@dataclass
class MonteCarloSummary:
    """The study's numbers (also written as JSON)."""

    headform: str
    n: int
    seed: int
    sobol_base: int
    sobol_by: str
    nominal: dict[str, float]
    stats: dict[str, dict[str, float]]
    corridor_g: tuple[float, float]
    n_outside: int
    p_outside: float
    p_outside_ci95: tuple[float, float]
    sobol: dict[str, dict[str, list]] | None
    n_runs: int
    wall_s: float
    runs_per_s: float


def _stats(values: np.ndarray) -> dict[str, float]:
    q = np.percentile(values, [5, 50, 95])
    return {"mean": float(values.mean()), "std": float(values.std(ddof=1)) if values.size > 1
            else 0.0, "min": float(values.min()), "p05": float(q[0]), "median": float(q[1]),
            "p95": float(q[2]), "max": float(values.max())}  # fmt: skip


def run_montecarlo(
    headform: str,
    out_dir: str | Path,
    fmu_path: str | Path,
    n: int = 1000,
    sobol_base: int = 128,
    sobol_by: str = "group",
    seed: int = 1,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: bool = True,
    plots: bool = True,
) -> MonteCarloSummary:
    """Run (or complete) the study into ``out_dir`` and write its summary, tables and plots.

    ``sobol_base`` = 0 skips the Sobol' design."""
    from scipy.stats import binomtest

    if headform not in HEADFORMS:
        raise ValueError(f"headform {headform!r} is invalid: allowed {list(HEADFORMS)}")
    if n < 1:
        raise ValueError(f"n = {n} is invalid: allowed an integer >= 1")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    req = requirements(headform)
    nominal = {"mass_kg": req.mass_kg, "diameter_m": req.diameter_m,
               "cg_offset_m": (0.0, 0.0, 0.0), "accel_offset_m": (0.0, 0.0, 0.0)}  # fmt: skip
    specs = [run_spec("nominal", 0, headform, nominal)]
    specs += [
        run_spec("random", i, headform, p)
        for i, p in enumerate(to_parameters(headform, random_design(headform, n, seed)))
    ]
    design = f"sobol{sobol_base}{'v' if sobol_by == 'variable' else ''}"
    if sobol_base:
        x_sobol = sobol_design(headform, sobol_base, seed, sobol_by)
        specs += [run_spec(design, i, headform, p)
                  for i, p in enumerate(to_parameters(headform, x_sobol))]  # fmt: skip
    csv_path = out / f"montecarlo_{headform}.csv"
    report: BatchReport = run_batch(specs, fmu_path, csv_path, MC_COLUMNS, MC_KEY,
                                    workers=workers, scheduler=scheduler, progress=progress,
                                    label=f"Monte Carlo {headform}")  # fmt: skip
    if report.failures:
        raise RuntimeError(
            f"{len(report.failures)} run(s) failed, e.g. {report.failures[0]}; rerun to retry"
        )
    rows = read_results(csv_path, MC_COLUMNS, MC_KEY)

    def values(design_name: str, count: int, quantity: str) -> np.ndarray:
        return np.array([float(rows[(design_name, str(i))][quantity]) for i in range(count)])

    stats = {q: _stats(values("random", n, q)) for q in ("peak_g", "hic36", "hic15")}
    peaks = values("random", n, "peak_g")
    lo, hi = req.cert_peak_min_g, req.cert_peak_max_g
    n_out = int(np.count_nonzero((peaks < lo) | (peaks > hi)))
    ci = binomtest(n_out, n).proportion_ci(confidence_level=0.95, method="exact")
    sobol = None
    if sobol_base:
        problem = salib_problem(headform, sobol_by)
        count = len(x_sobol)
        sobol = {q: sobol_indices(problem, values(design, count, q), seed) for q in QUANTITIES}
    nominal_row = rows[("nominal", "0")]
    summary = MonteCarloSummary(
        headform=headform, n=n, seed=seed, sobol_base=sobol_base, sobol_by=sobol_by,
        nominal={q: float(nominal_row[q]) for q in ("peak_g", "hic36", "hic15")},
        stats=stats, corridor_g=(lo, hi), n_outside=n_out, p_outside=n_out / n,
        p_outside_ci95=(float(ci.low), float(ci.high)), sobol=sobol,
        n_runs=report.n_done, wall_s=report.wall_s, runs_per_s=report.runs_per_s,
    )  # fmt: skip
    stem = out / f"montecarlo_{headform}"
    stem.with_suffix(".json").write_text(json.dumps(asdict(summary), indent=2) + "\n")
    stem.with_suffix(".md").write_text(summary_markdown(summary), encoding="utf-8")
    if plots:
        plot_histogram(summary, peaks, values("random", n, "hic36"), f"{stem}_hist.png")
        if sobol:
            plot_indices(summary, f"{stem}_sobol.png")
    return summary


def summary_markdown(s: MonteCarloSummary) -> str:
    """The summary as a short markdown report."""
    lines = [
        f"# Monte Carlo tolerance study, {s.headform} headform",
        "",
        f"{s.n} drops (376 mm) with mass, diameter, CG and accelerometer location sampled "
        "jointly within the IHRA tolerances (seed Table 1), CFC 1000 metrics. "
        f"Nominal headform: peak {s.nominal['peak_g']:.1f} g, HIC36 {s.nominal['hic36']:.0f}.",
        "",
        "| quantity | mean | std | min | 5 % | median | 95 % | max |",
        "|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for q, label in (("peak_g", "peak (g)"), ("hic36", "HIC36"), ("hic15", "HIC15")):
        st = s.stats[q]
        lines.append(f"| {label} | " + " | ".join(f"{st[k]:.1f}" for k in (
            "mean", "std", "min", "p05", "median", "p95", "max")) + " |")  # fmt: skip
    lo, hi = s.corridor_g
    ci_lo, ci_hi = s.p_outside_ci95
    lines += [
        "",
        f"Outside the certification corridor {lo:.0f}-{hi:.0f} g: {s.n_outside} of {s.n} "
        f"(p = {100 * s.p_outside:.2f} %, exact 95 % interval {100 * ci_lo:.2f}-"
        f"{100 * ci_hi:.2f} %). The nearest corridor edge is "
        f"{min(s.stats['peak_g']['mean'] - lo, hi - s.stats['peak_g']['mean']):.1f} g from the "
        f"mean peak, {_margin_sd(s):.1f} standard deviations.",
    ]
    if s.sobol:
        lines += [
            "",
            f"Sobol' indices (Saltelli design, {s.sobol_base} base samples, by {s.sobol_by}; "
            "+- SALib's 95 % bootstrap half-width):",
            "",
            "| input | S1 peak | ST peak | S1 HIC36 | ST HIC36 |",
            "|---|---:|---:|---:|---:|",
        ]
        peak, hic36 = s.sobol["peak_g"], s.sobol["hic36"]
        for i, name in enumerate(peak["names"]):
            cells = [f"{d[k][i]:.3f} +- {d[k + '_conf'][i]:.3f}"
                     for d in (peak, hic36) for k in ("S1", "ST")]  # fmt: skip
            lines.append(f"| {name} | " + " | ".join(cells) + " |")
        if s.sobol_by == "group":
            gap = {name: peak["ST"][i] - peak["S1"][i] for i, name in enumerate(peak["names"])}
            lines += [
                "",
                f"ST - S1 of the peak (the share in interactions): CG {gap['cg']:.2f}, "
                f"accelerometer {gap['accelerometer']:.2f}, diameter {gap['diameter']:.2f}, "
                f"mass {gap['mass']:.2f}. On a rigid core the accelerometer offset r_a changes "
                "the reading through alpha x r_a, and the pitch alpha comes from the CG offset "
                "r_cg: a term in r_cg . r_a whose mean over either offset is zero, so it shows "
                "in the total indices of both and in neither first-order index. The seed's "
                "one-at-a-time study (Table 9 with one fixed CG) cannot show this.",
            ]
    lines += ["", f"{s.n_runs} new runs in {s.wall_s:.1f} s ({s.runs_per_s:.2f} runs/s)."]
    return "\n".join(lines) + "\n"


def _margin_sd(s: MonteCarloSummary) -> float:
    st = s.stats["peak_g"]
    lo, hi = s.corridor_g
    return min(st["mean"] - lo, hi - st["mean"]) / st["std"] if st["std"] > 0 else math.inf


def plot_histogram(
    s: MonteCarloSummary, peaks: np.ndarray, hics: np.ndarray, path: str | Path
) -> Path:
    """Histograms of peak (with the corridor) and HIC36."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4), dpi=110)
    bins = max(5, min(50, int(math.sqrt(peaks.size)) * 2))
    axes[0].hist(peaks, bins=bins, color="C0", alpha=0.8)
    for edge in s.corridor_g:
        axes[0].axvline(edge, color="C3", ls="--", lw=1)
    axes[0].axvline(s.nominal["peak_g"], color="k", lw=1, label="nominal")
    axes[0].set_xlabel("peak resultant acceleration, CFC 1000 (g)")
    axes[0].set_title(f"peak; corridor {s.corridor_g[0]:.0f}-{s.corridor_g[1]:.0f} g (dashed)")
    axes[1].hist(hics, bins=bins, color="C1", alpha=0.8)
    axes[1].axvline(s.nominal["hic36"], color="k", lw=1, label="nominal")
    axes[1].set_xlabel("HIC36")
    axes[1].set_title("HIC36")
    for ax in axes:
        ax.set_ylabel("runs")
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3)
    fig.suptitle(f"{s.headform} headform: {s.n} drops, IHRA tolerances sampled jointly")
    fig.tight_layout()
    out = Path(path)
    fig.savefig(out)
    plt.close(fig)
    return out


def plot_indices(s: MonteCarloSummary, path: str | Path) -> Path:
    """Bars of the first-order and total Sobol' indices of peak and HIC36."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4), dpi=110, sharey=True)
    for ax, q, label in zip(axes, QUANTITIES, ("peak", "HIC36"), strict=True):
        d = s.sobol[q]
        x = np.arange(len(d["names"]))
        ax.bar(x - 0.2, d["S1"], 0.4, yerr=d["S1_conf"], label="first order S1", color="C0",
               capsize=3)  # fmt: skip
        ax.bar(x + 0.2, d["ST"], 0.4, yerr=d["ST_conf"], label="total ST", color="C1",
               capsize=3)  # fmt: skip
        ax.set_xticks(x, d["names"], rotation=30, ha="right")
        ax.set_title(f"{label}")
        ax.axhline(0.0, color="k", lw=0.6)
        ax.grid(axis="y", alpha=0.3)
    axes[0].set_ylabel("Sobol' index")
    axes[0].legend(fontsize=8)
    fig.suptitle(f"{s.headform} headform: Sobol' indices ({s.sobol_base} base samples, "
                 f"by {s.sobol_by})")  # fmt: skip
    fig.tight_layout()
    out = Path(path)
    fig.savefig(out)
    plt.close(fig)
    return out


def design_sizes(n: int, sobol_base: int, by: str = "group") -> dict[str, int]:
    """Number of runs of each design (nominal, random, Sobol')."""
    d = len(set(GROUPS)) if by == "group" else len(VARIABLES)
    return {"nominal": 1, "random": n, "sobol": sobol_base * (2 * d + 2) if sobol_base else 0}
