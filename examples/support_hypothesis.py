"""A hypothesis for the laboratory drops: the plate was not rigidly supported.

A study of model version 1: it runs on that model's numerics (``MODEL_V1_NUMERICS``: the seed's
mesh and the penalty contact at one skin-layer stiffness, whose compliance the calibration then
absorbed); its findings are about that model, not about the default one.

``python examples/support_hypothesis.py [OUT_DIR]`` (about two minutes on two cores) writes
``study.json`` and ``study.md`` to ``OUT_DIR`` (default ``docs/support_hypothesis``; ``make plots``
regenerates it).

``examples/lab_response_analysis.py`` shows that the laboratory drops behave like a contact that
stiffens no faster than a Hertzian sphere, with damping that does not grow with the contact; the
FE skin alone stiffens like d^2.5. A linear spring-damper in series (the plate on its support)
softens the stiffening at high force. The seed says the 880 and 950 mm drops were made onto "a
steel plate placed on the ground"; nothing is said about the support of the rig's plate.

For each support (a 5 kg plate on a spring of stiffness k with damping ratio zeta, the solver's
``support_*`` parameters) the skin's two constants (G1, tau0) are fitted on the 376 mm drop
alone, as the default calibration is, and the four drops are predicted. The support constants
themselves are not fitted on 376 mm: they are a grid, and which of its points meet the
validation bounds is read off all four drops. That is a hypothesis to test with a measurement of
the plate's support, not a calibration in the sense of issue 2. The last columns give the
certification drops of both headforms with the fitted skin on a rigid plate (the IHRA set-up).
"""

from __future__ import annotations

import math
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from headform.params import MODEL_V1_NUMERICS, preset
from headform_lab.calibration import calibrated_validation
from headform_lab.protocols import certification
from headform_tools.studies import write_study

DEFAULT_OUT = Path(__file__).resolve().parent.parent / "docs" / "support_hypothesis"
PLATE_MASS_KG = 5.0
SUPPORTS = tuple((k, z) for k in (3.0e6, 1.0e7, 3.0e7) for z in (0.2, 0.5, 1.0))
"""(support stiffness N/m, damping ratio) of every series."""
STARTS = ((3.0e6, 5.0e-4), (3.0e7, 3.0e-4))
"""(G1 Pa, tau0 s) starting points of each fit; the best is kept."""


def support_parameters(stiffness_n_per_m: float, damping_ratio: float) -> dict[str, float]:
    """The solver's support parameters for a plate of PLATE_MASS_KG."""
    critical = 2.0 * math.sqrt(stiffness_n_per_m * PLATE_MASS_KG)
    return {
        "support_stiffness_n_per_m": stiffness_n_per_m,
        "support_mass_kg": PLATE_MASS_KG,
        "support_damping_n_s_per_m": damping_ratio * critical,
    }


def support_series(support: tuple[float, float]) -> dict[str, object]:
    """Fit (G1, tau0) on 376 mm on this support, predict Table 5, certify on a rigid plate."""
    stiffness, ratio = support
    linear = {"skin_flow_exponent": 1.0}  # version 1's linear Prony branch
    fixed = {**MODEL_V1_NUMERICS, **linear, **support_parameters(stiffness, ratio)}
    series = calibrated_validation(STARTS, **fixed)
    skin = {
        "skin_relaxation_modulus_pa": series["g1_pa"],
        "skin_relaxation_time_s": series["tau0_s"],
        **linear,
    }
    rigid = {
        name: certification(name, params=preset(name, **MODEL_V1_NUMERICS, **skin)).result.peak_g
        for name in ("adult", "child")
    }
    return {
        "support_stiffness_n_per_m": stiffness,
        "support_damping_ratio": ratio,
        **series,
        "rigid_plate_certification_peak_g": rigid,
    }


def markdown(study: dict[str, object]) -> str:
    lines = [
        "Each row: skin (G1, tau0) fitted on the 376 mm drop on that support; peak / HIC36 "
        "error % against the laboratory; certification peaks with that skin on a rigid plate.",
        "",
        "| support k (N/m) | zeta | G1 (MPa) | tau0 (ms) | 376 mm | 500 mm | 880 mm | 950 mm "
        "| bounds | rigid adult / child (g) |",
        "|---:|---:|---:|---:|---|---|---|---|---|---|",
    ]
    for s in study["series"]:
        cells = " | ".join(
            f"{d['peak_error_pct']:+.1f} / {d['hic36_error_pct']:+.1f}" for d in s["drops"]
        )
        rigid = s["rigid_plate_certification_peak_g"]
        lines.append(
            f"| {s['support_stiffness_n_per_m']:.0e} | {s['support_damping_ratio']:g} "
            f"| {s['g1_pa'] / 1e6:.1f} | {s['tau0_s'] * 1e3:.2f} | {cells} "
            f"| {'met' if s['meets_issue_criterion'] else 'not met'} "
            f"| {rigid['adult']:.0f} / {rigid['child']:.0f} |"
        )
    return "\n".join(lines) + "\n"


def support_hypothesis(
    out_dir: Path = DEFAULT_OUT,
    supports: tuple[tuple[float, float], ...] = SUPPORTS,
    workers: int = 2,
) -> dict[str, object]:
    """Run every series, write ``study.json`` and ``study.md`` to ``out_dir``."""
    with ProcessPoolExecutor(max_workers=workers) as pool:
        series = list(pool.map(support_series, supports))
    study = {"plate_mass_kg": PLATE_MASS_KG, "series": series}
    write_study(out_dir, study, markdown)
    return study


if __name__ == "__main__":
    result = support_hypothesis(Path(sys.argv[1]) if len(sys.argv) > 1 else DEFAULT_OUT)
    print(markdown(result))
