"""How the skin's speed dependence comes out: flow exponent of the viscoelastic branch, and mesh.

A study of model version 1: it runs on that model's numerics (``MODEL_V1_NUMERICS``: the seed's
mesh and the penalty contact at one skin-layer stiffness, whose compliance the calibration then
absorbed); its findings are about that model, not about the default one.

``python examples/flow_exponent_study.py [OUT_DIR]`` (about 8 minutes on two cores) writes
``study.json``, ``study.md`` and ``errors.png`` to ``OUT_DIR`` (default ``docs/flow_exponent``,
``make plots`` regenerates it):

1. For each series (stress exponent m of the branch's power-law dashpot, ``skin_flow_exponent``,
   1 being the linear Prony branch of the default model; mesh level; bulk modulus) the two
   constants of the branch (G1, tau0) are fitted on the 376 mm adult laboratory drop alone,
   as ``python -m headform_lab.calibration`` does for the default, and the 500, 880 and 950 mm drops
   are predicted and compared with the seed's Table 5. Series on the seed's mesh also report
   its error at 376 mm against the 4800-element mesh with the same constants.
2. The default model's peak at six drop heights on mesh levels 1 (the seed's 600 elements) and
   2 (4800), which shows how large and how height-dependent the discretisation error of the
   seed's mesh is.
"""

from __future__ import annotations

import math
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from headform.params import MODEL_V1_NUMERICS, DropConditions, preset
from headform.solver import simulate_drop
from headform_lab.calibration import calibrated_validation
from headform_tools.studies import write_study

DEFAULT_OUT = Path(__file__).resolve().parent.parent / "docs" / "flow_exponent"
MESH_HEIGHTS_M = (0.2, 0.3, 0.376, 0.5, 0.7, 0.95)
SERIES = tuple((m, level, 1.5e8) for level in (1, 2) for m in (1.0, 4.0, 6.0, 8.0)) + (
    (1.0, 1, 5.0e7),
    (6.0, 1, 5.0e7),
)
"""(flow exponent, mesh level, bulk modulus Pa) of every calibrated series."""
STARTS = ((3.0e6, 5.0e-4), (3.0e7, 3.0e-4), (8.0e7, 1.5e-4))
"""(G1 Pa, tau0 s) starting points of the fit; the best of the three is kept (the residual
surface has more than one valley: for m = 1 on the seed's mesh the second start alone ends at
-4.4 % peak against -0.9 % from the first)."""


def calibrated_series(
    flow_exponent: float, mesh_level: int, bulk_modulus_pa: float = 1.5e8
) -> dict[str, object]:
    """Calibrate (G1, tau0) on the 376 mm drop at this exponent, mesh and bulk modulus, predict
    Table 5."""
    fixed = {
        "skin_flow_exponent": flow_exponent,
        **MODEL_V1_NUMERICS,  # the seed's mesh family (level 1 = 600, 2 = 4800) and penalty
        "mesh_level": mesh_level,
        "skin_bulk_modulus_pa": bulk_modulus_pa,
    }
    series = calibrated_validation(STARTS, **fixed)
    rows = series["drops"]
    params = preset(
        "adult",
        skin_relaxation_modulus_pa=series["g1_pa"],
        skin_relaxation_time_s=series["tau0_s"],
        **fixed,
    )
    mesh_error = None
    if mesh_level == 1:
        fine = simulate_drop(params.with_(mesh_level=2), DropConditions(drop_height_m=0.376))
        mesh_error = 100.0 * (rows[0]["peak_g"] / fine.peak_g - 1.0)
    low, high = rows[0], rows[-1]
    speed_ratio = math.sqrt(high["drop_height_m"] / low["drop_height_m"])
    return {
        "flow_exponent": flow_exponent,
        "mesh_level": mesh_level,
        "bulk_modulus_pa": bulk_modulus_pa,
        **series,
        "seed_mesh_error_376_pct": mesh_error,
        "peak_speed_exponent": math.log(high["peak_g"] / low["peak_g"]) / math.log(speed_ratio),
        "hic36_speed_exponent": math.log(high["hic36"] / low["hic36"]) / math.log(speed_ratio),
    }


def mesh_error_by_height(heights_m: tuple[float, ...] = MESH_HEIGHTS_M) -> list[dict[str, float]]:
    """Peak of the default model on mesh levels 1 and 2 at each drop height."""
    rows = []
    for h in heights_m:
        coarse, fine = (
            simulate_drop(
                preset("adult", mesh_level=level, **MODEL_V1_NUMERICS),
                DropConditions(drop_height_m=h),
            )
            for level in (1, 2)
        )
        rows.append(
            {
                "drop_height_m": h,
                "peak_level1_g": coarse.peak_g,
                "peak_level2_g": fine.peak_g,
                "level1_error_pct": 100.0 * (coarse.peak_g / fine.peak_g - 1.0),
            }
        )
    return rows


def _series(args: tuple[float, int, float]) -> dict[str, object]:
    return calibrated_series(*args)


def markdown(study: dict[str, object]) -> str:
    """The study as markdown tables."""
    lines = [
        "Calibrated on the 376 mm adult drop only (G1, tau0), the other drops predicted; errors",
        "are model minus laboratory (seed Table 5), in %; 'speed exp.' is d ln(peak) / d ln(v)",
        "between 376 and 950 mm (laboratory 1.12, the seed's MADYMO 1.26).",
        "",
        "'seed mesh error' is the 376 mm peak on the 600-element mesh against the 4800-element",
        "mesh with the same constants.",
        "",
        "| mesh | m | K (MPa) | G1 (MPa) | tau0 (ms) | 376 peak / HIC | 500 | 880 | 950 "
        "| speed exp. | seed mesh error | issue criterion |",
        "|---:|---:|---:|---:|---:|---|---|---|---|---:|---:|---|",
    ]
    for s in study["series"]:
        cells = [f"{d['peak_error_pct']:+.1f} / {d['hic36_error_pct']:+.1f}" for d in s["drops"]]
        err = s["seed_mesh_error_376_pct"]
        lines.append(
            f"| {s['mesh_level']} | {s['flow_exponent']:g} | {s['bulk_modulus_pa'] / 1e6:g} "
            f"| {s['g1_pa'] / 1e6:.1f} | {s['tau0_s'] * 1e3:.3f} | {' | '.join(cells)} "
            f"| {s['peak_speed_exponent']:.2f} | {'' if err is None else f'{err:+.1f} %'} "
            f"| {'met' if s['meets_issue_criterion'] else 'not met'} |"
        )
    if study["mesh"]:
        lines += [
            "",
            "Default model (m = 1), peak on the seed's 600-element mesh (level 1) against the",
            "converged 4800-element mesh (level 2; level 3 is within 1 % of it):",
            "",
            "| drop (mm) | level 1 (g) | level 2 (g) | level 1 error |",
            "|---:|---:|---:|---:|",
        ]
        for r in study["mesh"]:
            lines.append(
                f"| {1000 * r['drop_height_m']:.0f} | {r['peak_level1_g']:.1f} "
                f"| {r['peak_level2_g']:.1f} | {r['level1_error_pct']:+.1f} % |"
            )
    return "\n".join(lines) + "\n"


def plot(study: dict[str, object], path: Path) -> None:
    """Peak error against drop height for the series at the default bulk modulus (level 1 solid,
    level 2 dashed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 4), constrained_layout=True)
    exponents = sorted({s["flow_exponent"] for s in study["series"]})
    for s in study["series"]:
        if s["bulk_modulus_pa"] != 1.5e8:
            continue
        heights = [1000 * d["drop_height_m"] for d in s["drops"]]
        style = {
            "linestyle": "-" if s["mesh_level"] == 1 else "--",
            "color": f"C{exponents.index(s['flow_exponent'])}",
            "marker": "o",
            "label": f"m = {s['flow_exponent']:g}, mesh {s['mesh_level']}",
        }
        axes[0].plot(heights, [d["peak_error_pct"] for d in s["drops"]], **style)
        axes[1].plot(heights, [d["hic36_error_pct"] for d in s["drops"]], **style)
    for ax, name, limit in ((axes[0], "peak", 8.2), (axes[1], "HIC36", 10.0)):
        ax.axhspan(-limit, limit, color="0.9", zorder=0)
        ax.axhline(0.0, color="k", lw=0.8)
        ax.set_xlabel("drop height (mm)")
        ax.set_ylabel(f"{name} error vs laboratory (%)")
    axes[0].legend(fontsize=7)
    fig.suptitle("Calibrated at 376 mm, predicted above (grey: the issue's bounds)")
    fig.savefig(path, dpi=110)
    plt.close(fig)


def flow_exponent_study(
    out_dir: Path | str = DEFAULT_OUT,
    series: tuple[tuple[float, int, float], ...] = SERIES,
    mesh_heights_m: tuple[float, ...] = MESH_HEIGHTS_M,
    *,
    workers: int = 2,
    show_plot: bool = False,
) -> dict[str, object]:
    """Run the study, write study.json, study.md and errors.png to ``out_dir``, return it."""
    with ProcessPoolExecutor(max_workers=workers) as pool:
        results = list(pool.map(_series, series))
    study = {"series": results, "mesh": mesh_error_by_height(mesh_heights_m)}
    write_study(Path(out_dir), study, markdown, plot, show_plot)
    return study


if __name__ == "__main__":
    flow_exponent_study(Path(sys.argv[1]) if len(sys.argv) > 1 else DEFAULT_OUT)
