"""Identification protocol of the skin law on the laboratory drops of seed Table 5.

Every candidate skin law is a set of free constants with physical bounds (:class:`SkinLaw`); a
declared set-up effect (:class:`SetupEffect`) may add constants that apply to the drops of one
set-up only. The seed's 376 and 500 mm drops came from a string rig onto a rigid plate; its 880
and 950 mm drops were released by hand onto a steel plate placed on the ground
(``LabDrop.setup``), whose support on the ground is the set-up effect :data:`GROUND_PLATE`: a
plate of a declared 20 kg on a spring and dashpot, the same for both hand-released drops (a
constant fitted per drop would be a fudge). The skin is the same for all four drops.

For each candidate (``python -m headform_lab.identification`` or ``headform validate
--cross-validate --law all``):

1. the full fit: all free constants by least squares on the relative peak and HIC36 errors of
   the four drops (equal weights);
2. leave-one-height-out cross-validation: the same fit on three drops, the fourth predicted
   (set-up constants from the training drops of that set-up);
3. the jackknife standard error of every constant from the four folds;
4. the 376-mm-only calibration: the law's two rate constants (``SkinLaw.certification_constants``:
   G1 and tau; a surface layer's stiffness and damping on an elastic skin) fitted on the
   certification drop alone, the law's other constants fixed at the fold that left the 500 mm
   drop out, so that the 500 mm drop (the other string-rig drop, rigid plate) is a true
   prediction.

Every fit starts from the law's declared start values, never from another fit's result.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares

from headform.params import MODEL_VERSION, DropConditions, InvalidParameterError, preset
from headform.solver import DropResult, SimulationError, simulate_drop
from headform_lab.seed_data import LabDrop, lab_drops

STRING_RIG = "string_rig"
HAND_RELEASE = "hand_release_ground_plate"
SEED_C10_PA = 6.0e4
SEED_C01_PA = 5.0e5
GROUND_PLATE_MASS_KG = 20.0
"""Declared mass of the hand-release drops' ground plate (a 500 x 500 x 10 mm steel plate is
19.6 kg); not fitted: with its support stiffness and damping it would not be identifiable from
two drops."""
MAX_EVALUATIONS = 80
REFUSED_RESIDUAL = 1.0
"""Relative residual of every target when a trial's constants are refused or its run fails."""
DIFF_STEPS = (0.03, 0.01)
"""Relative steps of the finite-difference Jacobian in the log of each constant, one least
squares each, the second from the first's result: the coarse one finds the valley, the fine one
its floor (with the coarse one alone the fits stop early: on the power-law law's fold without
376 mm the training residual's sum of squares was 0.0067 after it, 0.0029 after both)."""


@dataclass(frozen=True)
class Constant:
    """A free constant: its name, unit, start value and physical bounds (fitted in log space)."""

    name: str
    unit: str
    start: float
    lower: float
    upper: float


@dataclass(frozen=True)
class SkinLaw:
    """A candidate skin law: its free constants and how they set the headform's parameters."""

    name: str
    description: str
    constants: tuple[Constant, ...]
    to_params: Callable[[dict[str, float]], dict[str, float]]
    certification_constants: tuple[str, ...] = (
        "skin_relaxation_modulus_pa",
        "skin_relaxation_time_s",
    )
    """The rate constants the 376-mm-only calibration refits (two, as the drop gives two
    targets); the law's others are held at the fold without 500 mm."""

    def params(self, values: dict[str, float], **overrides: object) -> dict[str, object]:
        """The HeadformParams overrides of ``values`` (a value per constant) and ``overrides``."""
        return {**overrides, **self.to_params(values)}


@dataclass(frozen=True)
class SetupEffect:
    """A set-up effect: constants that apply to the drops of one set-up only."""

    name: str
    setup: str
    description: str
    constants: tuple[Constant, ...]
    to_params: Callable[[dict[str, float]], dict[str, float]]


G1 = Constant("skin_relaxation_modulus_pa", "Pa", 2.0e7, 1.0e5, 1.0e8)
TAU = Constant("skin_relaxation_time_s", "s", 4.0e-4, 2.0e-6, 2.0e-2)
FLOW = Constant("skin_flow_exponent", "-", 1.5, 1.0, 8.0)
SHEAR_SCALE = Constant("shear_scale", "-", 2.0, 0.3, 30.0)
POISSON = Constant("instantaneous_poisson_ratio", "-", 0.3, 0.02, 0.49)


def _prony(values: dict[str, float]) -> dict[str, float]:
    return {
        "skin_relaxation_modulus_pa": values["skin_relaxation_modulus_pa"],
        "skin_relaxation_time_s": values["skin_relaxation_time_s"],
        "skin_flow_exponent": values.get("skin_flow_exponent", 1.0),
    }


SERIES_TIMES_S = (5.0e-5, 7.0e-4, 1.0e-2)
"""Relaxation times of the Prony series candidate, one per 1.15 decades over 0.05..10 ms (the
pulse lasts about 3 ms): the moduli are fitted, the times fixed, as a Prony series is fitted to
a relaxation spectrum."""
G2 = Constant("skin_relaxation_modulus_2_pa", "Pa", 5.0e6, 1.0e4, 1.0e8)
G3 = Constant("skin_relaxation_modulus_3_pa", "Pa", 1.0e6, 1.0e4, 1.0e8)


def _series(values: dict[str, float]) -> dict[str, float]:
    """Three linear branches at :data:`SERIES_TIMES_S` with the moduli of ``values``."""
    t1, t2, t3 = SERIES_TIMES_S
    return {
        "skin_relaxation_modulus_pa": values["skin_relaxation_modulus_pa"],
        "skin_relaxation_time_s": t1,
        "skin_flow_exponent": 1.0,
        "skin_relaxation_modulus_2_pa": values["skin_relaxation_modulus_2_pa"],
        "skin_relaxation_time_2_s": t2,
        "skin_relaxation_modulus_3_pa": values["skin_relaxation_modulus_3_pa"],
        "skin_relaxation_time_3_s": t3,
    }


K_LAYER = Constant("surface_layer_stiffness_pa_per_m", "Pa/m", 3.0e10, 1.0e9, 1.0e12)
C_LAYER = Constant("surface_layer_damping_pa_s_per_m", "Pa.s/m", 3.0e6, 1.0e4, 1.0e8)
"""The surface layer's stiffness (1e12 Pa/m is within 1.5 % of the rigid wall) and damping per
area (the seed's MADYMO contact damping of 30,000 N s/m over a 376 mm contact of about 3e-3 m^2
is 1e7 Pa s/m)."""


def _layer(values: dict[str, float]) -> dict[str, float]:
    """The surface layer of ``values`` with an elastic skin (no relaxation branch)."""
    return {
        "skin_relaxation_modulus_pa": 0.0,
        "surface_layer_stiffness_pa_per_m": values["surface_layer_stiffness_pa_per_m"],
        "surface_layer_damping_pa_s_per_m": values["surface_layer_damping_pa_s_per_m"],
    }


def _prony_layer(values: dict[str, float]) -> dict[str, float]:
    return {**_layer(values), **_prony(values)}


D_MULLINS = Constant("skin_mullins_damage", "-", 0.3, 0.02, 0.9)
M_MULLINS = Constant("skin_mullins_energy_pa", "Pa", 2.0e4, 1.0e3, 1.0e6)
"""Ogden-Roxburgh's damage d = 1/r (up to 0.9: r >= 1.1) and energy scale m (J/m^3; the
isochoric energy density of the seed's skin reaches 1.3e5 at 376 mm, 2.8e5 at 950 mm)."""


def _prony_mullins(values: dict[str, float]) -> dict[str, float]:
    """One linear Prony branch and the stress softening of a virgin skin (recovered between
    drops)."""
    return {
        **_prony(values),
        "skin_mullins_damage": values["skin_mullins_damage"],
        "skin_mullins_energy_pa": values["skin_mullins_energy_pa"],
        "skin_mullins_preconditioning_pa": 0.0,
    }


MU_CORE = Constant("skin_core_friction_coefficient", "-", 0.3, 0.02, 2.0)
"""Coulomb friction of an unbonded skin on the aluminium core (vinyl on metal, dry: 0.3-0.6;
lubricated or talced far less)."""


def _unbonded(values: dict[str, float]) -> dict[str, float]:
    """A relaxation branch (linear, or a power law with a flow exponent) in a skin resting on
    the core, its rim held."""
    return {
        **_prony(values),
        "skin_bonded": 0,
        "skin_core_friction_coefficient": values["skin_core_friction_coefficient"],
    }


def _compressible(values: dict[str, float]) -> dict[str, float]:
    """Mooney-Rivlin with the seed's C01/C10 ratio scaled by ``shear_scale`` and the bulk modulus
    from the Poisson ratio of the instantaneous shear modulus 2 (C10 + C01) + G1."""
    s = values["shear_scale"]
    nu = values["instantaneous_poisson_ratio"]
    c10, c01 = SEED_C10_PA * s, SEED_C01_PA * s
    g_inst = 2.0 * (c10 + c01) + values["skin_relaxation_modulus_pa"]
    bulk = g_inst * 2.0 * (1.0 + nu) / (3.0 * (1.0 - 2.0 * nu))
    return {"skin_c10_pa": c10, "skin_c01_pa": c01, "skin_bulk_modulus_pa": bulk, **_prony(values)}


LAWS: dict[str, SkinLaw] = {
    law.name: law
    for law in (
        SkinLaw(
            "mooney_rivlin_prony",
            "the seed's Mooney-Rivlin (A, B, bulk 1.5e8 Pa) + one linear Prony branch (G1, tau)",
            (G1, TAU),
            _prony,
        ),
        SkinLaw(
            "mooney_rivlin_power_law_flow",
            "the seed's Mooney-Rivlin + one branch with a power-law dashpot (G1, tau0 at 1 MPa, "
            "stress exponent m; Bergstrom-Boyce's viscous network without its stretch factor)",
            (G1, TAU, FLOW),
            _prony,
        ),
        SkinLaw(
            "compressible_mooney_rivlin_prony",
            "a compressible Mooney-Rivlin (the seed's C01/C10 ratio, shear constants x s free, "
            "bulk modulus from the instantaneous Poisson ratio) + one linear Prony branch",
            (SHEAR_SCALE, POISSON, G1, TAU),
            _compressible,
        ),
        SkinLaw(
            "mooney_rivlin_prony_series",
            "the seed's Mooney-Rivlin + a Prony series of three linear branches at fixed "
            "relaxation times 0.05 / 0.7 / 10 ms, their three shear moduli fitted",
            (G1, G2, G3),
            _series,
        ),
        SkinLaw(
            "mooney_rivlin_prony_mullins",
            "the seed's Mooney-Rivlin + one linear Prony branch (G1, tau), the whole isochoric "
            "stress softened below the largest strain energy seen (Ogden-Roxburgh's Mullins "
            "law: damage d, energy scale m), a virgin skin at every drop",
            (G1, TAU, D_MULLINS, M_MULLINS),
            _prony_mullins,
        ),
        SkinLaw(
            "mooney_rivlin_prony_unbonded",
            "the seed's Mooney-Rivlin + one linear Prony branch (G1, tau) in a skin not bonded "
            "to the core: resting on it, sliding with Coulomb friction (mu_core), rim held",
            (G1, TAU, MU_CORE),
            _unbonded,
        ),
        SkinLaw(
            "mooney_rivlin_power_law_unbonded",
            "the seed's Mooney-Rivlin + the power-law branch (G1, tau0, m) in a skin not bonded "
            "to the core (mu_core), rim held",
            (G1, TAU, FLOW, MU_CORE),
            _unbonded,
        ),
        SkinLaw(
            "mooney_rivlin_surface_layer",
            "the seed's hyperelastic Mooney-Rivlin skin (no relaxation branch) on a surface "
            "layer with its own stiffness and damping (k_s, c_s; the seed's MADYMO model: the "
            "hyperelastic skin and one damping coefficient)",
            (K_LAYER, C_LAYER),
            _layer,
            (K_LAYER.name, C_LAYER.name),
        ),
        SkinLaw(
            "mooney_rivlin_prony_surface_layer",
            "the seed's Mooney-Rivlin + one linear Prony branch (G1, tau) on a surface layer "
            "(k_s, c_s)",
            (G1, TAU, K_LAYER, C_LAYER),
            _prony_layer,
        ),
    )
}
"""The candidate skin laws, by name."""
DEFAULT_LAW = "mooney_rivlin_power_law_flow"


def _ground_plate(values: dict[str, float]) -> dict[str, float]:
    k = values["support_stiffness_n_per_m"]
    zeta = values["support_damping_ratio"]
    return {
        "support_mass_kg": GROUND_PLATE_MASS_KG,
        "support_stiffness_n_per_m": k,
        "support_damping_n_s_per_m": 2.0 * zeta * math.sqrt(k * GROUND_PLATE_MASS_KG),
    }


GROUND_PLATE = SetupEffect(
    "ground_plate_support",
    HAND_RELEASE,
    f"the hand-release drops' steel plate ({GROUND_PLATE_MASS_KG:g} kg, declared) on the ground, "
    "a spring (k) and a dashpot (damping ratio zeta of the plate on that spring)",
    (
        Constant("support_stiffness_n_per_m", "N/m", 1.0e7, 1.0e5, 1.0e9),
        Constant("support_damping_ratio", "-", 0.2, 0.02, 1.0),
    ),
    _ground_plate,
)


def law(name: str) -> SkinLaw:
    """The candidate skin law ``name``; InvalidParameterError naming 'law' otherwise."""
    if name not in LAWS:
        raise InvalidParameterError("law", name, f"one of {list(LAWS)}")
    return LAWS[name]


@dataclass
class Fit:
    """The constants fitted on some drops, the residuals (relative, peak and HIC36 per drop)."""

    values: dict[str, float]
    residuals: list[float]
    n_evaluations: int
    at_bound: list[str] = field(default_factory=list)


def predict(
    skin: SkinLaw,
    values: dict[str, float],
    drop: LabDrop,
    setup: SetupEffect | None = None,
    **overrides: object,
) -> DropResult:
    """The drop of ``skin`` with ``values``; ``setup`` applies if the drop has its set-up."""
    p = skin.params(values, **overrides)
    if setup is not None and drop.setup == setup.setup:
        p.update(setup.to_params(values))
    return simulate_drop(preset("adult", **p), DropConditions(drop_height_m=drop.drop_height_m))


def fit(
    skin: SkinLaw,
    drops: list[LabDrop],
    setup: SetupEffect | None = None,
    fixed: dict[str, float] | None = None,
    **overrides: object,
) -> Fit:
    """Least squares of the free constants of ``skin`` (and of ``setup``, if a drop has its
    set-up) on the relative peak and HIC36 errors of ``drops``; constants named in ``fixed`` are
    held at their value."""
    fixed = dict(fixed or {})
    free = [c for c in skin.constants if c.name not in fixed]
    if setup is not None and any(d.setup == setup.setup for d in drops):
        free += [c for c in setup.constants if c.name not in fixed]
    n = 0

    def values_of(z: np.ndarray) -> dict[str, float]:
        return {**fixed, **{c.name: float(math.exp(v)) for c, v in zip(free, z, strict=True)}}

    def residual(z: np.ndarray) -> np.ndarray:
        nonlocal n
        n += 1
        out = []
        for drop in drops:
            try:
                r = predict(skin, values_of(z), drop, setup, **overrides)
            except (InvalidParameterError, SimulationError):
                # constants the parameters refuse, or a run that inverts an element: the worst
                # residual the least squares can see, so that it steps back
                return np.full(2 * len(drops), REFUSED_RESIDUAL)
            out += [r.peak_g / drop.lab_peak_g - 1.0, r.hic36 / drop.lab_hic - 1.0]
        return np.array(out)

    lower = np.log([c.lower for c in free])
    upper = np.log([c.upper for c in free])
    z = np.log([c.start for c in free])
    for step in DIFF_STEPS:
        result = least_squares(
            residual, z, bounds=(lower, upper), diff_step=step, max_nfev=MAX_EVALUATIONS
        )
        z = result.x
    at_bound = [
        c.name
        for c, v, lo, hi in zip(free, result.x, lower, upper, strict=True)
        if min(v - lo, hi - v) < 1e-3
    ]
    return Fit(values_of(result.x), [float(v) for v in result.fun], n, at_bound)


def _errors(result: DropResult, drop: LabDrop) -> dict[str, float]:
    return {
        "peak_g": result.peak_g,
        "hic36": result.hic36,
        "lab_peak_g": drop.lab_peak_g,
        "lab_hic36": drop.lab_hic,
        "peak_error_pct": 100.0 * (result.peak_g / drop.lab_peak_g - 1.0),
        "hic36_error_pct": 100.0 * (result.hic36 / drop.lab_hic - 1.0),
    }


def cross_validate(
    name: str = DEFAULT_LAW, setup: SetupEffect | None = GROUND_PLATE, **overrides: object
) -> dict[str, object]:
    """Leave-one-height-out cross-validation on the four drops of seed Table 5: for each drop the
    law (and set-up) fitted on the other three, the left-out drop predicted. Returns ``{"law",
    "setup_effect", "model_version", "folds": [{"left_out_height_m", "peak_g", "hic36",
    "lab_peak_g", "lab_hic36", "peak_error_pct", "hic36_error_pct", "fitted": {constant:
    value}, "at_bound": [...]}, ...]}``."""
    skin = law(name)
    drops = lab_drops()
    folds = []
    for left in drops:
        f = fit(skin, [d for d in drops if d is not left], setup, **overrides)
        r = predict(skin, f.values, left, setup, **overrides)
        folds.append(
            {
                "left_out_height_m": left.drop_height_m,
                **_errors(r, left),
                "fitted": f.values,
                "at_bound": f.at_bound,
            }
        )
    return {
        "law": name,
        "setup_effect": setup.name if setup else None,
        "model_version": MODEL_VERSION,
        "folds": folds,
    }


def jackknife_standard_errors(folds: list[dict[str, object]]) -> dict[str, float]:
    """Jackknife standard error of every constant fitted in all folds:
    sqrt((n - 1) / n sum (theta_i - mean)^2) over the n leave-one-out fits."""
    names = set.intersection(*(set(f["fitted"]) for f in folds))
    n = len(folds)
    out = {}
    for name in sorted(names):
        v = np.array([f["fitted"][name] for f in folds])
        out[name] = float(math.sqrt((n - 1) / n * np.sum((v - v.mean()) ** 2)))
    return out


def certification_only(
    name: str, fixed: dict[str, float], **overrides: object
) -> dict[str, object]:
    """The law's certification constants (G1, tau for most) fitted on the 376 mm drop alone
    with its other constants in ``fixed``; the other drops predicted on the rigid plate."""
    skin = law(name)
    drops = lab_drops()
    others = {c.name for c in skin.constants} - set(skin.certification_constants)
    keep = {k: v for k, v in fixed.items() if k in others}
    cert = [d for d in drops if abs(d.drop_height_m - 0.376) < 1e-9]
    f = fit(skin, cert, None, keep, **overrides)
    rows = [
        {"drop_height_m": d.drop_height_m, **_errors(predict(skin, f.values, d, **overrides), d)}
        for d in drops
    ]
    return {"fitted": f.values, "at_bound": f.at_bound, "drops": rows}


def protocol(
    name: str, setup: SetupEffect | None = GROUND_PLATE, **overrides: object
) -> dict[str, object]:
    """Steps 1-4 of the module's protocol for one candidate (law and set-up effect)."""
    skin = law(name)
    drops = lab_drops()
    full = fit(skin, drops, setup, **overrides)
    cv = cross_validate(name, setup, **overrides)
    fold_500 = next(f for f in cv["folds"] if abs(f["left_out_height_m"] - 0.5) < 1e-9)
    return {
        **cv,
        "n_constants": len(skin.constants) + (len(setup.constants) if setup else 0),
        "description": skin.description,
        "full_fit": {
            "fitted": full.values,
            "at_bound": full.at_bound,
            "drops": [
                {
                    "drop_height_m": d.drop_height_m,
                    **_errors(predict(skin, full.values, d, setup, **overrides), d),
                }
                for d in drops
            ],  # fmt: skip
        },
        "jackknife_standard_error": jackknife_standard_errors(cv["folds"]),
        "certification_only": certification_only(name, fold_500["fitted"], **overrides),
    }


PEAK_BOUND_PCT = 5.0
HIC_BOUND_PCT = 10.0
"""Issue 10's bounds on every cross-validated fold and on the 376-only prediction of 500 mm."""


def meets_bounds(result: dict[str, object]) -> bool:
    """Whether a :func:`protocol` result has every fold, and the 376-only calibration's 500 mm
    prediction, within PEAK_BOUND_PCT and HIC_BOUND_PCT."""
    rows = list(result["folds"]) + [
        d for d in result["certification_only"]["drops"] if abs(d["drop_height_m"] - 0.5) < 1e-9
    ]
    return all(
        abs(r["peak_error_pct"]) <= PEAK_BOUND_PCT and abs(r["hic36_error_pct"]) <= HIC_BOUND_PCT
        for r in rows
    )


def label(result: dict[str, object]) -> str:
    """A candidate's name: law + set-up effect, and its mesh unless the default."""
    mesh = result.get("mesh", "default")
    return (
        result["law"]
        + (f" + {result['setup_effect']}" if result["setup_effect"] else "")
        + ("" if mesh == "default" else f" ({mesh} mesh)")
    )

