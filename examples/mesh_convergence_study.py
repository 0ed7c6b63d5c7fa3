"""Mesh convergence of the current default skin (model version 3) against a converged mesh.

``python examples/mesh_convergence_study.py [OUT_DIR]`` (about 8 minutes on two cores) writes
``study.json``, ``study.md`` and ``errors.png`` to ``OUT_DIR`` (default ``docs/mesh_convergence``,
``make plots`` regenerates it).

Three questions, each a table of the study:

1. **Which mesh is converged?** The adult drop at 376, 500 and 950 mm on skins of four element
   layers and 14 to 40 divisions along the pole face's edge. The peak does not converge
   monotonically: it swings by several per cent from one division count to the next until the
   contact patch spans about eight rings of nodes (28 divisions and more), so the reference is
   the 40 x 4 mesh (19,200 elements).
2. **How far is each mesh from it?** The default (14 x 2) and candidate meshes at every height
   from 200 to 950 mm, at the GTR 9 angles and for the child, peak and HIC36 error against the
   reference, with each mesh's time step and wall time; the graded mesh (``MESHES["graded"]``:
   22 divisions, 9 side rows, polar grading 0.22, 3 layers) among them, and the largest error
   of each against 20 x 4 (mesh level 2, the issue's yardstick).
3. **How much does the result depend on where the nodes fall?** The 500 mm drop at impact
   angles of 0, 2, 5 and 10 degrees (a tilt moves the contact patch over the nodes; the physics
   barely changes): the spread over the angles is the mesh's alignment scatter, which a
   converged mesh does not have.
"""

from __future__ import annotations

import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from headform.params import MESHES, DropConditions, preset
from headform.solver import simulate_drop
from headform_tools.studies import write_study

DEFAULT_OUT = Path(__file__).resolve().parent.parent / "docs" / "mesh_convergence"
REFERENCE = (40, 4)
FAMILY_DIVISIONS = (14, 16, 18, 20, 24, 28, 32)
"""In-plane divisions of the four-layer family (question 1)."""
FAMILY_HEIGHTS_M = (0.376, 0.5, 0.95)
GRADED = (
    MESHES["graded"]["mesh_divisions"],
    MESHES["graded"]["mesh_layers"],
    MESHES["graded"]["mesh_side_rows"],
    MESHES["graded"]["mesh_pole_grading"],
)
CANDIDATES = ((14, 2), (18, 2), (20, 3), (24, 3), (20, 4), (28, 4), GRADED)
"""(divisions, layers) or (divisions, layers, side rows, polar grading): the default, meshes of
up to twice its cost, mesh level 2, 28 x 4, the graded mesh."""
CASES = (
    ("adult", 0.2, 0.0),
    ("adult", 0.3, 0.0),
    ("adult", 0.376, 0.0),
    ("adult", 0.5, 0.0),
    ("adult", 0.7, 0.0),
    ("adult", 0.88, 0.0),
    ("adult", 0.95, 0.0),
    ("adult", 0.376, 25.0),
    ("child", 0.376, 0.0),
    ("child", 0.376, 40.0),
)
"""(headform, drop height m, impact angle deg) of question 2."""
ALIGNMENT_MESHES = ((14, 2), (20, 4), (28, 4), (40, 4), GRADED)
ALIGNMENT_ANGLES_DEG = (0.0, 2.0, 5.0, 10.0)
ALIGNMENT_HEIGHT_M = 0.5

Mesh = tuple[int, int] | tuple[int, int, int, float]
Case = tuple[str, float, float]
LEVEL_2 = (20, 4)


def _graded(mesh: Mesh) -> tuple[int, float]:
    """(side rows, polar grading) of a mesh; a (divisions, layers) mesh is uniform."""
    return (mesh[2], mesh[3]) if len(mesh) == 4 else (mesh[0] // 2, 0.0)


def drop(mesh: Mesh, case: Case) -> tuple[float, float, float, float]:
    """(peak g, HIC36, wall time s, time step s) of one drop with the default skin on a mesh;
    ``case`` is (headform, drop height m, impact angle deg)."""
    name, height_m, angle_deg = case
    side_rows, grading = _graded(mesh)
    params = preset(
        name,
        mesh_divisions=mesh[0],
        mesh_layers=mesh[1],
        mesh_side_rows=side_rows,
        mesh_pole_grading=grading,
    )
    r = simulate_drop(params, DropConditions(drop_height_m=height_m, impact_angle_deg=angle_deg))
    return r.peak_g, r.hic36, r.wall_s, r.dt_s


def _drop(job: tuple[Mesh, Case]) -> tuple[float, float, float, float]:
    return drop(*job)


def elements(mesh: Mesh) -> int:
    """Hexahedra of a lower-hemisphere cube-sphere skin: n^2 + 4 n (side rows) quads per layer,
    3 n^2 for the uniform mesh."""
    return (mesh[0] ** 2 + 4 * mesh[0] * _graded(mesh)[0]) * mesh[1]


def mesh_label(row: dict[str, object]) -> str:
    """``n x layers``, with the side rows and polar grading of a graded mesh."""
    label = f"{row['divisions']} x {row['layers']}"
    if row["pole_grading"] or row["side_rows"] != row["divisions"] // 2:
        label += f" graded ({row['side_rows']} side rows, {row['pole_grading']:g})"
    return label


def _error_pct(value: float, reference: float) -> float:
    return 100.0 * (value / reference - 1.0)


def mesh_convergence_study(
    out_dir: Path = DEFAULT_OUT,
    reference: Mesh = REFERENCE,
    family_divisions: tuple[int, ...] = FAMILY_DIVISIONS,
    family_heights_m: tuple[float, ...] = FAMILY_HEIGHTS_M,
    candidates: tuple[Mesh, ...] = CANDIDATES,
    cases: tuple[Case, ...] = CASES,
    alignment_meshes: tuple[Mesh, ...] = ALIGNMENT_MESHES,
    alignment_angles_deg: tuple[float, ...] = ALIGNMENT_ANGLES_DEG,
    workers: int = 2,
    show_plot: bool = False,
) -> dict[str, object]:
    """Run the three parts of the study, write ``study.json``, ``study.md`` and ``errors.png``
    to ``out_dir`` and return the study."""
    layers = reference[1]
    family_cases = [("adult", h, 0.0) for h in family_heights_m]
    family_meshes = [(n, layers) for n in family_divisions]
    align_cases = [("adult", ALIGNMENT_HEIGHT_M, a) for a in alignment_angles_deg]
    jobs = {(reference, c) for c in [*cases, *family_cases]}
    jobs |= {(m, c) for m in candidates for c in cases}
    jobs |= {(m, c) for m in family_meshes for c in family_cases}
    jobs |= {(m, c) for m in alignment_meshes for c in align_cases}
    ordered = sorted(jobs, key=lambda j: -elements(j[0]))
    with ProcessPoolExecutor(max_workers=workers) as pool:
        results = dict(zip(ordered, pool.map(_drop, ordered), strict=True))

    def errors(mesh: Mesh, case_list: list[Case]) -> dict[str, list[float]]:
        ref = [results[(reference, c)] for c in case_list]
        got = [results[(mesh, c)] for c in case_list]
        return {
            "peak_error_pct": [_error_pct(g[0], r[0]) for g, r in zip(got, ref, strict=True)],
            "hic36_error_pct": [_error_pct(g[1], r[1]) for g, r in zip(got, ref, strict=True)],
        }

    def mesh_row(mesh: Mesh) -> dict[str, object]:
        side_rows, grading = _graded(mesh)
        return {
            "divisions": mesh[0],
            "layers": mesh[1],
            "side_rows": side_rows,
            "pole_grading": grading,
            "elements": elements(mesh),
        }

    case_list = list(cases)
    study = {
        "model": "default skin (model version 3), kinematic rigid wall, CFC 1000",
        "reference": {
            **mesh_row(reference),
            "cases": [
                {"peak_g": results[(reference, c)][0], "hic36": results[(reference, c)][1]}
                for c in case_list
            ],
        },
        "family": {
            "layers": layers,
            "heights_m": list(family_heights_m),
            "meshes": [
                {**mesh_row(m), **errors(m, family_cases)} for m in family_meshes if m != reference
            ],
        },
        "cases": [
            {"headform": c[0], "drop_height_m": c[1], "impact_angle_deg": c[2]} for c in cases
        ],
        "candidates": [
            {
                **mesh_row(m),
                **errors(m, case_list),
                "wall_s_median": sorted(results[(m, c)][2] for c in case_list)[len(case_list) // 2],
                "dt_s": results[(m, case_list[0])][3],
            }
            for m in candidates
        ],
        "alignment": {
            "drop_height_m": ALIGNMENT_HEIGHT_M,
            "angles_deg": list(alignment_angles_deg),
            "meshes": [
                {
                    **mesh_row(m),
                    "peak_g": [results[(m, c)][0] for c in align_cases],
                    "hic36": [results[(m, c)][1] for c in align_cases],
                }
                for m in alignment_meshes
            ],
        },
    }
    level_2 = [results[(LEVEL_2, c)] for c in case_list] if LEVEL_2 in candidates else None
    for m, row in zip(candidates, study["candidates"], strict=True):
        row["max_abs_error_pct"] = max(
            abs(e) for e in [*row["peak_error_pct"], *row["hic36_error_pct"]]
        )
        if level_2 is not None:
            row["max_abs_error_vs_level_2_pct"] = max(
                abs(_error_pct(results[(m, c)][k], r[k]))
                for c, r in zip(case_list, level_2, strict=True)
                for k in (0, 1)
            )
    for row in study["alignment"]["meshes"]:
        row["peak_spread_pct"] = 100.0 * (max(row["peak_g"]) / min(row["peak_g"]) - 1.0)
    write_study(out_dir, study, markdown, plot, show_plot)
    return study


def _case_label(case: dict[str, object]) -> str:
    label = f"{1000 * case['drop_height_m']:.0f} mm"
    if case["impact_angle_deg"]:
        label += f" {case['impact_angle_deg']:.0f} deg"
    return label if case["headform"] == "adult" else f"child {label}"


def markdown(study: dict[str, object]) -> str:
    ref = study["reference"]
    ref_name = f"{ref['divisions']} x {ref['layers']} ({ref['elements']} elements)"
    fam = study["family"]
    heights = " | ".join(f"{1000 * h:.0f} mm" for h in fam["heights_m"])
    lines = [
        f"Reference: {ref_name}. Errors are peak / HIC36 %, {study['model']}.",
        "",
        f"**1. The {fam['layers']}-layer family against the reference** (adult, vertical drop):",
        "",
        f"| divisions | elements | {heights} |",
        "|---:|---:|" + "---:|" * len(fam["heights_m"]),
    ]
    for row in fam["meshes"]:
        cells = " | ".join(
            f"{p:+.1f} / {h:+.1f}"
            for p, h in zip(row["peak_error_pct"], row["hic36_error_pct"], strict=True)
        )
        lines.append(f"| {row['divisions']} | {row['elements']} | {cells} |")
    labels = [_case_label(c) for c in study["cases"]]
    lines += [
        "",
        "**2. Meshes against the reference at every height** (dt: the explicit step; wall time: "
        "median of the row's drops on this machine, loaded; max abs vs 20 x 4: the largest "
        "error against mesh level 2 instead):",
        "",
        "| mesh | elements | "
        + " | ".join(labels)
        + " | max abs | max abs vs 20 x 4 | dt us | wall s |",
        "|---|---:|" + "---:|" * (len(labels) + 4),
    ]
    for row in study["candidates"]:
        cells = " | ".join(
            f"{p:+.1f} / {h:+.1f}"
            for p, h in zip(row["peak_error_pct"], row["hic36_error_pct"], strict=True)
        )
        versus = row.get("max_abs_error_vs_level_2_pct")
        lines.append(
            f"| {mesh_label(row)} | {row['elements']} | {cells} "
            f"| {row['max_abs_error_pct']:.1f} | {'-' if versus is None else f'{versus:.1f}'} "
            f"| {1e6 * row['dt_s']:.2f} | {row['wall_s_median']:.2f} |"
        )
    al = study["alignment"]
    angles = " | ".join(f"{a:.0f} deg" for a in al["angles_deg"])
    lines += [
        "",
        f"**3. Alignment scatter**: adult {1000 * al['drop_height_m']:.0f} mm, peak g by impact "
        "angle:",
        "",
        f"| mesh | {angles} | spread % |",
        "|---|" + "---:|" * (len(al["angles_deg"]) + 1),
    ]
    for row in al["meshes"]:
        cells = " | ".join(f"{p:.1f}" for p in row["peak_g"])
        lines.append(f"| {mesh_label(row)} | {cells} | {row['peak_spread_pct']:.1f} |")
    return "\n".join(lines) + "\n"


def plot(study: dict[str, object], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (left, right) = plt.subplots(1, 2, figsize=(11, 4.5))
    fam = study["family"]
    divisions = [row["divisions"] for row in fam["meshes"]]
    for k, height in enumerate(fam["heights_m"]):
        left.plot(
            divisions,
            [row["peak_error_pct"][k] for row in fam["meshes"]],
            marker="o",
            label=f"{1000 * height:.0f} mm",
        )
    ref = study["reference"]
    left.axhspan(-2.0, 2.0, color="0.9", label="within 2 %")
    left.axhline(0.0, color="0.5", linewidth=0.8)
    left.set_xlabel(f"divisions along the pole face's edge ({fam['layers']} layers)")
    left.set_ylabel(f"peak error vs {ref['divisions']} x {ref['layers']} (%)")
    left.set_title("In-plane convergence is not monotone")
    left.legend(fontsize=8)
    labels = [_case_label(c) for c in study["cases"]]
    x = range(len(labels))
    for row in study["candidates"]:
        right.plot(
            x,
            row["peak_error_pct"],
            marker="o",
            linewidth=2.5 if (row["divisions"], row["layers"]) == (14, 2) else 1.0,
            label=f"{mesh_label(row)} ({row['elements']} el.)",
        )
    right.axhspan(-2.0, 2.0, color="0.9")
    right.axhline(0.0, color="0.5", linewidth=0.8)
    right.set_xticks(list(x), labels, rotation=45, ha="right", fontsize=7)
    right.set_ylabel("peak error (%)")
    right.set_title("Meshes at every drop (default: thick line)")
    right.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    result = mesh_convergence_study(Path(sys.argv[1]) if len(sys.argv) > 1 else DEFAULT_OUT)
    print(markdown(result))
