"""The default model's calibration, and the 376-mm-only fit the studies use.

The stored calibration (``python -m headform_lab.calibration`` repeats it; the result is
``headform/data/calibration.json``, copied into the defaults of :class:`HeadformParams`):

1. Everything the seed gives stays as given: mass 4.5 kg, 165 mm, Mooney-Rivlin A = C10 = 6e4 Pa
   and B = C01 = 5e5 Pa, friction 0.41 (middle of the measured 0.38-0.44).
2. Constants the seed does not give are fixed a priori, not fitted: bulk modulus 1.5e8 Pa
   (Poisson ratio 0.496, nearly incompressible rubber; the response saturates above ~1e8 Pa),
   density 1250 kg/m^3 (flexible PVC), hourglass coefficient 0.015.
3. The skin law is the candidate the identification protocol found best
   (:mod:`headform_lab.identification`, ``examples/identification_study.py``): one viscoelastic
   branch with a power-law dashpot. Its three constants (relaxation modulus G1, relaxation time
   tau0 at 1 MPa overstress, stress exponent m) are fitted on all four laboratory drops of seed
   Table 5, with the hand-release drops' ground-plate support (two constants) as a set-up effect
   of those two drops only; the leave-one-height-out folds and the jackknife standard errors of the
   constants are stored beside them.
4. The numerics are converged first and never fitted: the kinematic rigid-wall contact (no
   penalty to tune), the 14 x 2 mesh, the stable step (tests/test_convergence.py).

:func:`calibrate` is the older protocol (G1, tau fitted on the 376 mm drop alone, every other
constant fixed), which the version-1 studies repeat at other exponents and meshes.
"""

from __future__ import annotations

import json
import math
from importlib import resources
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares

import headform
from headform.params import (
    MODEL_DESCRIPTION,
    MODEL_VERSION,
    DropConditions,
    preset,
)
from headform.solver import simulate_drop
from headform_lab.protocols import meets_validation_bounds, validation
from headform_lab.seed_data import lab_drops

CALIBRATION_FILE = "calibration.json"


def certification_targets() -> tuple[float, float, float]:
    """(drop height m, lab peak g, lab HIC) of the 376 mm laboratory drop (seed Table 5)."""
    for drop in lab_drops():
        if abs(drop.drop_height_m - 0.376) < 1e-9:
            return drop.drop_height_m, drop.lab_peak_g, drop.lab_hic
    raise LookupError("seed Table 5 has no 376 mm drop")


def calibrate(
    start: tuple[float, float] = (1.2e7, 4.4e-4),
    g1_bounds_pa: tuple[float, float] = (1e5, 3e7),
    **overrides: object,
) -> dict[str, object]:
    """Fit (G1, tau) to the 376 mm drop; return the fitted values, residuals and evaluations.

    ``overrides`` are other adult parameters held fixed during the fit (e.g.
    ``skin_flow_exponent``, ``mesh_level`` for the studies of ``examples/flow_exponent_study.py``);
    none for the stored calibration.
    """
    height, peak_target, hic_target = certification_targets()
    evaluations: list[dict[str, float]] = []

    def residual(z: np.ndarray) -> np.ndarray:
        g1, tau = math.exp(z[0]), math.exp(z[1])
        params = preset(
            "adult", skin_relaxation_modulus_pa=g1, skin_relaxation_time_s=tau, **overrides
        )
        r = simulate_drop(params, DropConditions(drop_height_m=height))
        evaluations.append({"g1_pa": g1, "tau_s": tau, "peak_g": r.peak_g, "hic36": r.hic36})
        return np.array([r.peak_g / peak_target - 1.0, r.hic36 / hic_target - 1.0])

    z0 = np.log(np.asarray(start, dtype=float))
    fit = least_squares(
        residual,
        z0,
        bounds=(np.log([g1_bounds_pa[0], 2e-5]), np.log([g1_bounds_pa[1], 2e-2])),
        diff_step=0.02,
        x_scale=1.0,
        max_nfev=40,
    )
    g1, tau = (float(v) for v in np.exp(fit.x))
    return {
        "drop_height_m": height,
        "target_peak_g": peak_target,
        "target_hic36": hic_target,
        "skin_relaxation_modulus_pa": g1,
        "skin_relaxation_time_s": tau,
        "skin_flow_exponent": preset("adult", **overrides).skin_flow_exponent,
        "equivalent_viscosity_pa_s": g1 * tau,
        "residual_peak": float(fit.fun[0]),
        "residual_hic36": float(fit.fun[1]),
        "n_evaluations": len(evaluations),
        "evaluations": evaluations,
    }


def calibrated_validation(
    starts: tuple[tuple[float, float], ...],
    g1_bounds_pa: tuple[float, float] = (1e5, 1e8),
    **overrides: object,
) -> dict[str, object]:
    """:func:`calibrate` from each start with ``overrides`` held fixed, keep the best fit (the
    residual surface can have several valleys), and predict the four laboratory drops with it.

    Returns the fitted (G1, tau0), the 376 mm residuals (%), the drops (peak, HIC36 and their %
    errors against the laboratory) and whether they meet the validation bounds.
    """
    fits = [calibrate(start=s, g1_bounds_pa=g1_bounds_pa, **overrides) for s in starts]
    fit = min(fits, key=lambda f: f["residual_peak"] ** 2 + f["residual_hic36"] ** 2)
    params = preset(
        "adult",
        skin_relaxation_modulus_pa=fit["skin_relaxation_modulus_pa"],
        skin_relaxation_time_s=fit["skin_relaxation_time_s"],
        **overrides,
    )
    rows = validation(params)
    return {
        "g1_pa": fit["skin_relaxation_modulus_pa"],
        "tau0_s": fit["skin_relaxation_time_s"],
        "residual_peak_pct": 100.0 * fit["residual_peak"],
        "residual_hic36_pct": 100.0 * fit["residual_hic36"],
        "drops": [
            {
                "drop_height_m": row.drop_height_m,
                "peak_g": row.result.peak_g,
                "hic36": row.result.hic36,
                "peak_error_pct": row.peak_error_pct,
                "hic36_error_pct": row.hic_error_pct,
            }
            for row in rows
        ],
        "meets_issue_criterion": meets_validation_bounds(rows),
    }


def stored_calibration() -> dict[str, object]:
    """The calibration recorded in the package data."""
    text = resources.files("headform.data").joinpath(CALIBRATION_FILE).read_text()
    return json.loads(text)


def main() -> None:
    """Run the identification protocol on the default law and store its full fit."""
    from headform_lab.identification import DEFAULT_LAW, GROUND_PLATE, LAWS, protocol

    result = protocol(DEFAULT_LAW, GROUND_PLATE)
    full = result["full_fit"]["fitted"]
    skin = {c.name: full[c.name] for c in LAWS[DEFAULT_LAW].constants}
    stored = {
        "model_version": MODEL_VERSION,
        "model": MODEL_DESCRIPTION,
        "law": DEFAULT_LAW,
        "method": (
            "headform_lab.identification.protocol: the law's constants and the ground-plate set-up "
            "effect (hand-release drops only) fitted by least squares on the relative peak and "
            "HIC36 errors of the four drops of seed Table 5 (adult); standard errors by the "
            "jackknife over the leave-one-height-out folds"
        ),
        "skin": skin,
        "setup_effects": {GROUND_PLATE.setup: GROUND_PLATE.to_params(full)},
        **{k: v for k, v in result.items() if k not in ("law", "model_version")},
    }
    out = Path(headform.__file__).with_name("data") / CALIBRATION_FILE
    out.write_text(json.dumps(stored, indent=2) + "\n")
    for row in result["full_fit"]["drops"]:
        print(
            f"{row['drop_height_m'] * 1e3:4.0f} mm: peak {row['peak_error_pct']:+.1f} %, "
            f"HIC36 {row['hic36_error_pct']:+.1f} %"
        )
    print(", ".join(f"{k} = {v:.5g}" for k, v in full.items()), "->", out)


if __name__ == "__main__":
    main()
