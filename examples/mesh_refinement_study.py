"""Where the seed mesh's discretisation error comes from: refinement in-plane vs through the skin.

``python examples/mesh_refinement_study.py [OUT_DIR]`` (about a minute on two cores) writes
``study.json``, ``study.md`` and ``errors.png`` to ``OUT_DIR`` (default ``docs/mesh_refinement``,
``make plots`` regenerates it).

Model version 2's skin (``MODEL_V2_SKIN``, the linear Prony branch; the study was made with it,
and the docs page holds its results) is dropped from six heights on skin meshes that
refine the seed's (10 divisions along the pole face's edge, 2 element layers) in one direction at
a time (``mesh_divisions``, ``mesh_layers``), and on ``mesh_level=2`` (both). Each peak is
compared with the same drop on ``mesh_level=3`` (16,200 elements, within 0.3 % of level 2 at
376 mm: the converged reference).
"""

from __future__ import annotations

import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from headform.params import MODEL_V2_SKIN, DropConditions, preset
from headform.solver import simulate_drop
from headform_tools.studies import write_study

DEFAULT_OUT = Path(__file__).resolve().parent.parent / "docs" / "mesh_refinement"
HEIGHTS_M = (0.2, 0.3, 0.376, 0.5, 0.7, 0.95)
MESHES = ((10, 2), (10, 3), (10, 4), (10, 6), (14, 2), (16, 2), (20, 2), (30, 2), (20, 4))
"""(in-plane divisions, element layers); (10, 2) is the seed's mesh, (20, 4) mesh level 2."""
REFERENCE_LEVEL = 3


def peak_g(mesh: tuple[int, int] | int, height_m: float) -> float:
    """Peak resultant (g, CFC 1000) of the adult drop with version 2's skin; ``mesh`` is
    (divisions, layers) or a mesh level."""
    if isinstance(mesh, int):
        params = preset("adult", mesh="seed", mesh_level=mesh, **MODEL_V2_SKIN)
    else:
        params = preset("adult", mesh_divisions=mesh[0], mesh_layers=mesh[1], **MODEL_V2_SKIN)
    return simulate_drop(params, DropConditions(drop_height_m=height_m)).peak_g


def _peak(job: tuple[tuple[int, int] | int, float]) -> float:
    return peak_g(*job)


def markdown(study: dict[str, object]) -> str:
    heights = study["heights_m"]
    head = " | ".join(f"{1000 * h:.0f} mm" for h in heights)
    lines = [
        f"Peak error against mesh level {study['reference_level']} "
        f"({study['reference_elements']} elements), %, adult, default constants:",
        "",
        f"| divisions | layers | elements | {head} | max abs |",
        "|---:|---:|---:|" + "---:|" * len(heights) + "---:|",
    ]
    for row in study["meshes"]:
        errors = row["peak_error_pct"]
        cells = " | ".join(f"{e:+.1f}" for e in errors)
        lines.append(
            f"| {row['divisions']} | {row['layers']} | {row['elements']} | {cells} "
            f"| {max(abs(e) for e in errors):.1f} |"
        )
    return "\n".join(lines) + "\n"


def plot(study: dict[str, object], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.5, 4.5))
    heights_mm = [1000 * h for h in study["heights_m"]]
    for row in study["meshes"]:
        seed = (row["divisions"], row["layers"]) == (10, 2)
        layers_only = row["divisions"] == 10 and not seed
        ax.plot(
            heights_mm,
            row["peak_error_pct"],
            marker="o",
            linestyle="--" if layers_only else "-",
            linewidth=2.5 if seed else 1.2,
            color="black" if seed else None,
            label=f"{row['divisions']} div. x {row['layers']} layers ({row['elements']} el.)",
        )
    ax.axhspan(-3.0, 3.0, color="0.9", label="within 3 %")
    ax.axhline(0.0, color="0.5", linewidth=0.8)
    ax.set_xlabel("drop height (mm)")
    ax.set_ylabel(f"peak error vs mesh level {study['reference_level']} (%)")
    ax.set_title("Seed mesh refined in-plane (solid) or through the skin only (dashed)")
    ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def mesh_refinement_study(
    out_dir: Path = DEFAULT_OUT,
    meshes: tuple[tuple[int, int], ...] = MESHES,
    heights_m: tuple[float, ...] = HEIGHTS_M,
    reference_level: int = REFERENCE_LEVEL,
    workers: int = 2,
    show_plot: bool = False,
) -> dict[str, object]:
    """Run the study, write ``study.json``, ``study.md`` and ``errors.png`` to ``out_dir``."""
    jobs = [(reference_level, h) for h in heights_m] + [(m, h) for m in meshes for h in heights_m]
    with ProcessPoolExecutor(max_workers=workers) as pool:
        peaks = list(pool.map(_peak, jobs))
    reference = peaks[: len(heights_m)]
    rows = []
    for i, (divisions, layers) in enumerate(meshes):
        mesh_peaks = peaks[len(heights_m) * (i + 1) : len(heights_m) * (i + 2)]
        rows.append(
            {
                "divisions": divisions,
                "layers": layers,
                "elements": 3 * divisions**2 * layers,
                "peak_g": mesh_peaks,
                "peak_error_pct": [
                    100.0 * (p / r - 1.0) for p, r in zip(mesh_peaks, reference, strict=True)
                ],
            }
        )
    study = {
        "heights_m": list(heights_m),
        "reference_level": reference_level,
        "reference_elements": 600 * reference_level**3,
        "reference_peak_g": reference,
        "meshes": rows,
    }
    write_study(out_dir, study, markdown, plot, show_plot)
    return study


if __name__ == "__main__":
    result = mesh_refinement_study(Path(sys.argv[1]) if len(sys.argv) > 1 else DEFAULT_OUT)
    print(markdown(result))
