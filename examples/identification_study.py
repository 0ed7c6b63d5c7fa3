"""Which skin law the laboratory drops ask for: the identification protocol on every candidate.

``python examples/identification_study.py [OUT_DIR]`` (about 2.5 hours of CPU, two of them the
unbonded skin's on the graded mesh; on two processes) runs
:func:`headform_lab.identification.protocol` on every candidate (skin law, set-up effect, mesh)
of :data:`CANDIDATES` and writes ``study.json``, ``study.md`` (a table beside the seed's
laboratory and MADYMO columns) and ``errors.png`` to ``OUT_DIR`` (default
``docs/identification``; ``make plots`` regenerates it). The default model's constants
(``headform/data/calibration.json``) are the full fit of the best candidate, written by
``python -m headform_lab.calibration``.
"""

from __future__ import annotations

import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from headform.params import MESHES
from headform_lab.identification import (
    DEFAULT_LAW,
    GROUND_PLATE,
    HIC_BOUND_PCT,
    PEAK_BOUND_PCT,
    label,
    meets_bounds,
    protocol,
)
from headform_lab.seed_data import lab_drops
from headform_tools.studies import write_study

DEFAULT_OUT = Path(__file__).resolve().parent.parent / "docs" / "identification"
CANDIDATES: tuple[tuple[str, bool, str], ...] = (
    ("mooney_rivlin_prony", False, "default"),
    ("mooney_rivlin_prony", True, "default"),
    ("mooney_rivlin_power_law_flow", False, "default"),
    ("mooney_rivlin_power_law_flow", True, "default"),
    ("compressible_mooney_rivlin_prony", True, "default"),
    ("mooney_rivlin_prony_series", True, "default"),
    ("mooney_rivlin_prony_mullins", True, "default"),
    ("mooney_rivlin_power_law_unbonded", False, "graded"),
    ("mooney_rivlin_power_law_unbonded", True, "graded"),
    ("mooney_rivlin_surface_layer", True, "default"),
    ("mooney_rivlin_prony_surface_layer", True, "default"),
)
"""(skin law, with the ground-plate set-up effect on the hand-release drops, mesh of
:data:`headform.params.MESHES`) of every candidate. The unbonded skin is identified on the graded
mesh: on the default mesh its discretisation error reaches 6.5 % / 10 % (docs/verification.md),
which a fit would absorb; the bonded laws' is at most 2.5 % at the laboratory heights."""


def _run(candidate: tuple[str, bool, str], overrides: dict[str, object]) -> dict[str, object]:
    name, with_setup, mesh = candidate
    mesh_fields = {} if mesh == "default" else dict(MESHES[mesh])
    result = protocol(name, GROUND_PLATE if with_setup else None, **mesh_fields, **overrides)
    return {**result, "mesh": mesh}


def markdown(study: dict[str, object]) -> str:
    drops = lab_drops()
    heights = " | ".join(f"{d.drop_height_m * 1e3:.0f} mm" for d in drops)
    lines = [
        "# Identification of the skin law on seed Table 5 (adult)",
        "",
        "% error of peak / HIC36 against the laboratory. *Cross-validated*: each drop predicted "
        "by the candidate fitted on the other three. *376 only*: the law's two rate constants "
        "(G1, tau; the layer's k_s, c_s on the elastic skin) fitted on the 376 mm drop alone, "
        "the law's other constants from the fold without 500 mm; the other drops predicted on "
        "the rigid plate. Bounds: every fold and the 376-only 500 mm prediction "
        f"within {PEAK_BOUND_PCT:g} % peak and {HIC_BOUND_PCT:g} % HIC36.",
        "",
        f"| candidate | constants | protocol | {heights} | meets |",
        "|---|---|---|" + "---|" * len(drops) + "---|",
        "| seed, laboratory | | g / HIC36 | "
        + " | ".join(f"{d.lab_peak_g:.0f} / {d.lab_hic:.0f}" for d in drops)
        + " | |",
        "| seed, MADYMO | 1 (damping) | in-sample | "
        + " | ".join(f"{-d.peak_error_pct:+.1f} / {-d.hic_error_pct:+.1f}" for d in drops)
        + " | |",
    ]
    for r in study["candidates"]:
        for title, rows in (
            ("cross-validated", r["folds"]),
            ("all four (in-sample)", r["full_fit"]["drops"]),
            ("376 only", r["certification_only"]["drops"]),
        ):
            cells = " | ".join(
                f"{x['peak_error_pct']:+.1f} / {x['hic36_error_pct']:+.1f}" for x in rows
            )
            yes = ("yes" if meets_bounds(r) else "no") if title == "cross-validated" else ""
            lines.append(f"| {label(r)} | {r['n_constants']} | {title} | {cells} | {yes} |")
    lines += ["", "Constants of the full fit (jackknife standard error over the four folds):", ""]
    for r in study["candidates"]:
        se = r["jackknife_standard_error"]
        parts = [
            f"{k} = {v:.4g}" + (f" +- {se[k]:.2g}" if k in se else "")
            for k, v in r["full_fit"]["fitted"].items()
        ]
        bound = r["full_fit"]["at_bound"]
        lines.append(
            f"- {label(r)}: "
            + ", ".join(parts)
            + (f" (at a bound: {', '.join(bound)})" if bound else "")
        )
    return "\n".join(lines) + "\n"


def plot(study: dict[str, object], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    drops = lab_drops()
    h = [d.drop_height_m * 1e3 for d in drops]
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), sharex=True)
    for ax, key, bound, title in (
        (axes[0], "peak_error_pct", PEAK_BOUND_PCT, "peak"),
        (axes[1], "hic36_error_pct", HIC_BOUND_PCT, "HIC36"),
    ):
        madymo = [
            -(d.peak_error_pct if key == "peak_error_pct" else d.hic_error_pct) for d in drops
        ]
        ax.plot(h, madymo, "k--", marker="s", label="seed MADYMO (in-sample)")
        for r in study["candidates"]:
            ax.plot(h, [f[key] for f in r["folds"]], marker="o", label=label(r))
        ax.axhspan(-bound, bound, color="0.9", zorder=0)
        ax.axhline(0.0, color="0.5", lw=0.8)
        ax.set_xlabel("drop height (mm)")
        ax.set_ylabel(f"{title} error, cross-validated (%)")
        ax.set_title(f"{title}: each drop predicted from the other three")
    axes[1].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def identification_study(
    out_dir: Path | str = DEFAULT_OUT,
    candidates: tuple[tuple[str, bool], ...] = CANDIDATES,
    overrides: dict[str, object] | None = None,
    workers: int = 2,
    show_plot: bool = False,
) -> dict[str, object]:
    """Run the protocol on ``candidates`` (``overrides``: fixed HeadformParams, e.g. a coarser
    mesh for a quick look) and write the study."""
    overrides = dict(overrides or {})
    with ProcessPoolExecutor(max_workers=workers) as pool:
        results = list(pool.map(_run, candidates, [overrides] * len(candidates)))
    study = {"default_law": DEFAULT_LAW, "overrides": overrides, "candidates": results}
    write_study(Path(out_dir), study, markdown, plot, show_plot)
    return study


if __name__ == "__main__":
    identification_study(Path(sys.argv[1]) if len(sys.argv) > 1 else DEFAULT_OUT)
