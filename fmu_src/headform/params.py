"""Headform and drop parameters, presets and validation.

All quantities are SI. Presets follow the seed paper's Table 1 (IHRA requirements) for mass and
diameter; the skin material constants are the seed's adjusted Mooney-Rivlin values; the constants
the seed does not give (bulk modulus, density, viscoelastic branch, inertia) are documented in
``headform/data/README.md`` together with their source or calibration.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, fields, replace

GRAVITY_M_PER_S2 = 9.81
"""Gravity of the drop (the seed's value); also used for v = sqrt(2 g H)."""
G_UNIT_M_PER_S2 = 9.80665
"""Standard gravity: the unit 'g' of every acceleration output (SAE J211)."""
MODEL_VERSION = "3"
"""Version of the model's defaults (numerics and calibrated constants), recorded with every
calibration and report so that results made with an older default stay traceable: 1 = the
seed's 600-element mesh with a penalty contact (until 2026-12-16), 2 = the kinematic rigid wall
on the 14 x 2 mesh, the linear Prony branch calibrated on 376 mm, 3 = the same numerics with the
power-law branch identified on the four laboratory drops (headform_lab.identification)."""
MODEL_DESCRIPTION = (
    "kinematic rigid-wall contact, 14 x 2 skin mesh (1176 hexes), step safety 0.75; skin: "
    "Mooney-Rivlin + a power-law viscoelastic branch identified on seed Table 5"
)
MODEL_V2_SKIN: dict[str, float] = {
    "skin_relaxation_modulus_pa": 1.8908e7,
    "skin_relaxation_time_s": 3.657e-4,
    "skin_flow_exponent": 1.0,
}
"""The skin of model version 2 (the seed's law: one linear Prony branch fitted on the 376 mm
drop alone), the base the version-1 and version-2 studies were made with."""
MODEL_V1_NUMERICS: dict[str, float] = {"mesh_divisions": 0, "contact_stiffness_factor": 1.0}
"""The numerics of model version 1 (the seed's mesh, the penalty at one skin-layer stiffness),
on which the studies of examples/flow_exponent_study.py and examples/support_hypothesis.py were
made; they still run on them (the step's safety factor was 0.6, it is 0.75 now, and the penalty's
node springs are now in the stable step, so their figures move by a few tenths of a %)."""
CORE_DIAMETER_M = 0.137
"""Rigid core diameter: 165 mm nominal sphere minus the 14 mm vinyl skin on each side."""

CORE_DIAMETER_RANGE_M = (0.05, 0.3)
SKIN_DIAMETER_EXCESS_M = (0.004, 0.06)
"""diameter_m - core_diameter_m (twice the skin thickness) must lie in this range."""
OFFSET_PER_CORE_DIAMETER = 0.25
"""|cg_offset_m| and |accel_offset_m| at most half the core radius."""

PENALTY_FACTOR_MIN = 0.1
"""Smallest penalty factor (contact_stiffness_factor > 0); 0 selects the kinematic rigid wall."""
SURFACE_LAYER_STIFFNESS_MIN_PA_PER_M = 1e8
"""Softest surface layer (surface_layer_stiffness_pa_per_m > 0): a 1 mm coating of 0.1 MPa
constrained modulus; softer layers would carry the impact instead of the skin."""
RANGES: dict[str, tuple[float, float]] = {
    # HeadformParams
    "mass_kg": (1.0, 20.0),
    "diameter_m": (
        CORE_DIAMETER_RANGE_M[0] + SKIN_DIAMETER_EXCESS_M[0],
        CORE_DIAMETER_RANGE_M[1] + SKIN_DIAMETER_EXCESS_M[1],
    ),
    "core_diameter_m": CORE_DIAMETER_RANGE_M,
    "cg_offset_m": (
        -OFFSET_PER_CORE_DIAMETER * CORE_DIAMETER_RANGE_M[1],
        OFFSET_PER_CORE_DIAMETER * CORE_DIAMETER_RANGE_M[1],
    ),
    "accel_offset_m": (
        -OFFSET_PER_CORE_DIAMETER * CORE_DIAMETER_RANGE_M[1],
        OFFSET_PER_CORE_DIAMETER * CORE_DIAMETER_RANGE_M[1],
    ),
    "inertia_kg_m2": (1e-4, 1.0),
    "skin_c10_pa": (-1e8, 1e8),
    "skin_c01_pa": (-1e8, 1e8),
    "skin_bulk_modulus_pa": (0.0, 1e10),
    "skin_density_kg_per_m3": (100.0, 5000.0),
    "skin_relaxation_modulus_pa": (0.0, 1e8),
    "skin_relaxation_time_s": (1e-6, 10.0),
    "skin_flow_exponent": (1.0, 20.0),
    "skin_relaxation_modulus_2_pa": (0.0, 1e8),
    "skin_relaxation_time_2_s": (1e-6, 10.0),
    "skin_relaxation_modulus_3_pa": (0.0, 1e8),
    "skin_relaxation_time_3_s": (1e-6, 10.0),
    "skin_mullins_damage": (0.0, 0.95),
    "skin_mullins_energy_pa": (1.0, 1e8),
    "skin_mullins_preconditioning_pa": (0.0, 1e8),
    "friction_coefficient": (0.0, 2.0),
    "skin_bonded": (0, 1),
    "skin_core_friction_coefficient": (0.0, 2.0),
    "mesh_level": (1, 4),
    "mesh_divisions": (0, 60),
    "mesh_layers": (0, 16),
    "mesh_side_rows": (0, 30),
    "mesh_pole_grading": (0.0, 0.5),
    "mesh_turn_deg": (-60.0, 60.0),
    "hourglass_coefficient": (0.0, 0.5),
    "contact_stiffness_factor": (0.0, 100.0),
    "surface_layer_stiffness_pa_per_m": (0.0, 1e13),
    "surface_layer_damping_pa_s_per_m": (0.0, 1e9),
    "support_stiffness_n_per_m": (0.0, 1e9),
    "support_mass_kg": (0.01, 1e4),
    "support_damping_n_s_per_m": (0.0, 1e6),
    # DropConditions
    "drop_height_m": (0.0, 20.0),
    "impact_speed_m_per_s": (0.0, 20.0),
    "impact_angle_deg": (-90.0, 90.0),
    "angular_velocity_rad_per_s": (-500.0, 500.0),
    "gap_m": (0.0, 1.0),
    "duration_s": (1e-4, 1.0),
}
"""The outer envelope [min, max] of every numeric field of HeadformParams and DropConditions
(each component of a vector field), the one table of bounds: ``validate`` checks it and the FMU
declares it as min/max. The coupled rules are checked on top of it by ``validate`` only:
diameter_m - core_diameter_m in SKIN_DIAMETER_EXCESS_M, |offsets| <= OFFSET_PER_CORE_DIAMETER x
core_diameter_m, the inertia triangle rule, skin_bulk_modulus_pa >= 2 x shear modulus, Drucker
stability of (skin_c10_pa, skin_c01_pa), mesh_divisions 0 or an even 4..60, mesh_side_rows
at most half the divisions,
skin_mullins_damage 0 unless skin_c10_pa and skin_c01_pa are >= 0,
contact_stiffness_factor 0 or at least PENALTY_FACTOR_MIN, surface_layer_stiffness_pa_per_m 0
or at least SURFACE_LAYER_STIFFNESS_MIN_PA_PER_M, and a surface layer (or its damping) only with
contact_stiffness_factor 0."""


class InvalidParameterError(ValueError):
    """A parameter is out of its allowed range; the message names it and the range."""

    def __init__(self, name: str, value: object, allowed: str) -> None:
        self.name = name
        self.value = value
        self.allowed = allowed
        super().__init__(f"parameter {name!r} = {value!r} is invalid: allowed {allowed}")


@dataclass(frozen=True)
class HeadformParams:
    """Physical description of one headform impactor.

    ``cg_offset_m`` and ``accel_offset_m`` are body-frame offsets of the centre of gravity and of
    the accelerometer's seismic mass from the sphere centre (z is the headform axis, pointing up at
    release for a zero impact angle). ``inertia_kg_m2`` holds the principal moments of inertia of
    the whole headform about its centre of gravity, body axes.
    """

    headform: str = "adult"
    mass_kg: float = 4.5
    diameter_m: float = 0.165
    core_diameter_m: float = CORE_DIAMETER_M
    cg_offset_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    accel_offset_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    inertia_kg_m2: tuple[float, float, float] = (0.0115, 0.0115, 0.0115)
    skin_c10_pa: float = 6.0e4
    skin_c01_pa: float = 5.0e5
    skin_bulk_modulus_pa: float = 1.5e8
    skin_density_kg_per_m3: float = 1250.0
    skin_relaxation_modulus_pa: float = 3.867218e7
    """Identified on the four adult laboratory drops (headform_lab.identification,
    data/calibration.json, with its jackknife standard error)."""
    skin_relaxation_time_s: float = 3.074682e-4
    """Identified with skin_relaxation_modulus_pa; with skin_flow_exponent > 1 the relaxation time
    at an overstress of 1 MPa (headform.material)."""
    skin_flow_exponent: float = 1.689323
    """Stress exponent m of the branch's power-law dashpot (1 = linear Prony branch)."""
    skin_relaxation_modulus_2_pa: float = 0.0
    """Shear modulus of a second viscoelastic branch, a linear Prony branch in parallel with
    the first (0 = none, the default): with the third, a Prony series of up to three terms."""
    skin_relaxation_time_2_s: float = 1.0e-3
    skin_relaxation_modulus_3_pa: float = 0.0
    """Shear modulus of a third, linear Prony branch (0 = none)."""
    skin_relaxation_time_3_s: float = 1.0e-2
    skin_mullins_damage: float = 0.0
    """Stress softening (the Mullins effect, Ogden-Roxburgh's pseudo-elastic law): the largest
    fraction d = 1/r of the isochoric stress (the elastic network's and the branches') removed
    once the skin unloads below the largest strain energy it has seen (headform.material);
    0 = none, the default."""
    skin_mullins_energy_pa: float = 1.0e4
    """Ogden-Roxburgh's energy scale m (J/m^3): the softening is full once the isochoric energy
    density falls this far below its largest value; used only with skin_mullins_damage > 0."""
    skin_mullins_preconditioning_pa: float = 0.0
    """The largest isochoric energy density (J/m^3) the skin has seen before this drop, the same
    everywhere (0 = a virgin skin): a skin conditioned by earlier impacts starts softened."""
    friction_coefficient: float = 0.41
    skin_bonded: int = 1
    """1: the skin's inner surface is bonded to the core (the default); 0: it rests on the core,
    free to slide on it with Coulomb friction (skin_core_friction_coefficient) and to lift off
    it, its rim held (headform.contact.core_contact)."""
    skin_core_friction_coefficient: float = 0.3
    """Coulomb friction of an unbonded skin on the core (vinyl on aluminium); unused when
    bonded."""
    mesh_level: int = 1
    mesh_divisions: int = 14
    """Quads along an edge of the mesh's pole face, even; 0 = 10 x mesh_level (the seed's mesh
    family: level 1 is its 600 elements). 14 (1176 elements with 2 layers, 8.6 mm faces) is the
    default: see MESHES."""
    mesh_layers: int = 0
    """Element layers through the skin (0 = 2 x mesh_level, the seed's 2)."""
    mesh_side_rows: int = 0
    """Node rows on each side face between the pole face and the rim, spaced geometrically from
    the pole face's step (headform.mesh.side_row_angles); 0 = half the divisions (the uniform
    spacing). See MESHES["graded"]."""
    mesh_pole_grading: float = 0.0
    """Grading a of the nodes' polar angles: spacing (1 - a) x the uniform mesh's at the pole,
    finer within 44 deg of the pole at a = 0.22, (1 + 2 a) x at the rim
    (headform.mesh.polar_grading); 0 = uniform."""
    mesh_turn_deg: float = 0.0
    """The skin mesh (its hemisphere and its rim) turned about the body y axis, its pole from
    the body's -z axis towards +x, as impact_angle_deg turns the headform: equal to the impact
    angle, the mesh's pole (the graded mesh's finest region) meets the contact point, and a
    change of the angle by the same turn meets the mesh where it met it before."""
    hourglass_coefficient: float = 0.015
    contact_stiffness_factor: float = 0.0
    """0 = the kinematic rigid wall (the default, nothing to tune); > 0 = a penalty contact of
    this many times a skin layer's confined column stiffness (headform.contact)."""
    surface_layer_stiffness_pa_per_m: float = 0.0
    """Stiffness per unit area of a surface layer between skin and plate (Pa/m: a coating's
    constrained modulus over its thickness), an interface law with its own damping in place of
    the rigid wall (headform.contact); 0 = no layer (the default)."""
    surface_layer_damping_pa_s_per_m: float = 0.0
    """The surface layer's damping per unit area (Pa s/m); needs a layer stiffness."""
    support_stiffness_n_per_m: float = 0.0
    """Spring under the plate (N/m); 0 means a rigid support (the default, the seed's set-up)."""
    support_mass_kg: float = 5.0
    """Moving mass of the plate on a compliant support (kg); unused when the support is rigid."""
    support_damping_n_s_per_m: float = 0.0

    def validate(self) -> HeadformParams:
        """Raise :class:`InvalidParameterError` naming the first bad parameter; return self."""
        for f in fields(self):
            value = getattr(self, f.name)
            values = value if isinstance(value, tuple) else (value,)
            for v in values:
                if isinstance(v, float | int) and not isinstance(v, bool) and not math.isfinite(v):
                    raise InvalidParameterError(f.name, value, "a finite number")
        if self.headform not in PRESETS:
            raise InvalidParameterError("headform", self.headform, f"one of {sorted(PRESETS)}")
        _check_table("mass_kg", self.mass_kg)
        _check_table("core_diameter_m", self.core_diameter_m)
        _check_range(
            "diameter_m",
            self.diameter_m,
            self.core_diameter_m + SKIN_DIAMETER_EXCESS_M[0],
            self.core_diameter_m + SKIN_DIAMETER_EXCESS_M[1],
        )
        max_offset = OFFSET_PER_CORE_DIAMETER * self.core_diameter_m
        for name in ("cg_offset_m", "accel_offset_m"):
            vec = getattr(self, name)
            if len(vec) != 3:
                raise InvalidParameterError(name, vec, "three components (x, y, z)")
            if math.sqrt(sum(c * c for c in vec)) > max_offset:
                raise InvalidParameterError(name, vec, f"|offset| <= {max_offset:.4f} m")
        if len(self.inertia_kg_m2) != 3:
            raise InvalidParameterError("inertia_kg_m2", self.inertia_kg_m2, "three moments")
        for i, inertia in enumerate(self.inertia_kg_m2):
            _check_table("inertia_kg_m2", inertia, i)
        a, b, c = self.inertia_kg_m2
        if a + b < c or b + c < a or a + c < b:
            raise InvalidParameterError(
                "inertia_kg_m2", self.inertia_kg_m2, "moments obeying the triangle inequality"
            )
        _check_table("skin_c10_pa", self.skin_c10_pa)
        _check_table("skin_c01_pa", self.skin_c01_pa)
        check_mooney_rivlin_stable(self.skin_c10_pa, self.skin_c01_pa)
        shear = 2.0 * (self.skin_c10_pa + self.skin_c01_pa)
        bulk_max = RANGES["skin_bulk_modulus_pa"][1]
        _check_range("skin_bulk_modulus_pa", self.skin_bulk_modulus_pa, 2.0 * shear, bulk_max)
        for name in (
            "skin_density_kg_per_m3",
            "skin_relaxation_modulus_pa",
            "skin_relaxation_time_s",
            "skin_flow_exponent",
            "skin_relaxation_modulus_2_pa",
            "skin_relaxation_time_2_s",
            "skin_relaxation_modulus_3_pa",
            "skin_relaxation_time_3_s",
            "skin_mullins_damage",
            "skin_mullins_energy_pa",
            "skin_mullins_preconditioning_pa",
            "friction_coefficient",
            "skin_core_friction_coefficient",
        ):
            _check_table(name, getattr(self, name))
        _check_integer("skin_bonded", self.skin_bonded)
        if self.skin_mullins_damage > 0.0 and min(self.skin_c10_pa, self.skin_c01_pa) < 0.0:
            raise InvalidParameterError(
                "skin_mullins_damage",
                self.skin_mullins_damage,
                "0 unless skin_c10_pa and skin_c01_pa are both >= 0 (the softening needs an "
                "isochoric energy that is never negative)",
            )
        _check_integer("mesh_level", self.mesh_level)
        divisions = self.mesh_divisions
        _check_integer("mesh_divisions", divisions)
        if not (divisions == 0 or divisions >= 4):
            raise InvalidParameterError("mesh_divisions", divisions, "0 or an integer 4..60")
        if divisions % 2:
            raise InvalidParameterError("mesh_divisions", divisions, "an even integer")
        _check_integer("mesh_layers", self.mesh_layers)
        _check_integer("mesh_side_rows", self.mesh_side_rows)
        _check_table("mesh_pole_grading", self.mesh_pole_grading)
        _check_table("mesh_turn_deg", self.mesh_turn_deg)
        n = divisions or 10 * self.mesh_level
        if self.mesh_side_rows > n // 2:
            raise InvalidParameterError(
                "mesh_side_rows",
                self.mesh_side_rows,
                f"0 or an integer 1..{n // 2} (half of the {n} divisions)",
            )
        for name in (
            "hourglass_coefficient",
            "contact_stiffness_factor",
            "support_stiffness_n_per_m",
            "support_mass_kg",
            "support_damping_n_s_per_m",
        ):
            _check_table(name, getattr(self, name))
        if 0.0 < self.contact_stiffness_factor < PENALTY_FACTOR_MIN:
            raise InvalidParameterError(
                "contact_stiffness_factor",
                self.contact_stiffness_factor,
                f"0 (rigid wall) or a penalty factor in [{PENALTY_FACTOR_MIN:g}, "
                f"{RANGES['contact_stiffness_factor'][1]:g}]",
            )
        self._validate_surface_layer()
        return self

    def _validate_surface_layer(self) -> None:
        k_s = self.surface_layer_stiffness_pa_per_m
        _check_table("surface_layer_stiffness_pa_per_m", k_s)
        _check_table("surface_layer_damping_pa_s_per_m", self.surface_layer_damping_pa_s_per_m)
        if 0.0 < k_s < SURFACE_LAYER_STIFFNESS_MIN_PA_PER_M:
            raise InvalidParameterError(
                "surface_layer_stiffness_pa_per_m",
                k_s,
                f"0 (no layer) or [{SURFACE_LAYER_STIFFNESS_MIN_PA_PER_M:g}, "
                f"{RANGES['surface_layer_stiffness_pa_per_m'][1]:g}]",
            )
        if k_s == 0.0 and self.surface_layer_damping_pa_s_per_m > 0.0:
            raise InvalidParameterError(
                "surface_layer_damping_pa_s_per_m",
                self.surface_layer_damping_pa_s_per_m,
                "0 without a surface layer (surface_layer_stiffness_pa_per_m > 0)",
            )
        if k_s > 0.0 and self.contact_stiffness_factor > 0.0:
            raise InvalidParameterError(
                "contact_stiffness_factor",
                self.contact_stiffness_factor,
                "0 with a surface layer (the layer is the contact)",
            )

    @property
    def skin_shear_modulus_pa(self) -> float:
        """Initial shear modulus of the Mooney-Rivlin skin, 2 (C10 + C01)."""
        return 2.0 * (self.skin_c10_pa + self.skin_c01_pa)

    def with_(self, **changes: object) -> HeadformParams:
        """A validated copy with some fields changed."""
        return replace(self, **changes).validate()

    def to_dict(self) -> dict[str, object]:
        """Plain dict (tuples become lists) for JSON."""
        return {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(self).items()}


def check_mooney_rivlin_stable(c10_pa: float, c01_pa: float) -> None:
    """Reject Mooney-Rivlin constants that are not Drucker-stable over the stretches of a drop.

    Like the stability check of commercial codes, the nominal stress of incompressible uniaxial,
    equibiaxial and planar (pure shear) deformation must rise monotonically with stretch for
    stretches 0.4..2.5 (compression and tension), which also needs a positive initial shear
    modulus 2 (C10 + C01). The seed's derived A = -1.1e6, B = 1.1e6 fail: their shear modulus is
    zero and their uniaxial stress falls in tension.
    """
    allowed = (
        "constants with 2(C10 + C01) > 0 whose uniaxial, equibiaxial and planar nominal stress "
        "rises monotonically for stretches 0.4..2.5"
    )
    if c10_pa + c01_pa <= 0.0:
        raise InvalidParameterError("skin_c10_pa/skin_c01_pa", (c10_pa, c01_pa), allowed)
    n = 200
    previous = [-math.inf, -math.inf, -math.inf]
    for i in range(n + 1):
        lam = 0.4 + 2.1 * i / n
        stresses = (
            2.0 * (1.0 - lam**-3) * (lam * c10_pa + c01_pa),
            2.0 * (lam - lam**-5) * (c10_pa + lam * lam * c01_pa),
            2.0 * (lam - lam**-3) * (c10_pa + c01_pa),
        )
        for k in range(3):
            if stresses[k] <= previous[k]:
                raise InvalidParameterError("skin_c10_pa/skin_c01_pa", (c10_pa, c01_pa), allowed)
        previous = list(stresses)


def _check_range(name: str, value: float, lo: float, hi: float) -> None:
    if not (isinstance(value, float | int) and lo <= value <= hi):
        raise InvalidParameterError(name, value, f"[{lo:g}, {hi:g}]")


def _check_table(name: str, value: float, component: int | None = None) -> None:
    """Check ``value`` (component ``component`` of a vector field) against RANGES[name]."""
    lo, hi = RANGES[name]
    _check_range(name if component is None else f"{name}[{component}]", value, lo, hi)


def _check_integer(name: str, value: int) -> None:
    lo, hi = RANGES[name]
    if not (isinstance(value, int) and not isinstance(value, bool) and lo <= value <= hi):
        raise InvalidParameterError(name, value, f"an integer {lo}..{hi}")


PRESETS: dict[str, dict[str, object]] = {
    "adult": {"headform": "adult", "mass_kg": 4.5, "inertia_kg_m2": (0.0115, 0.0115, 0.0115)},
    "child": {"headform": "child", "mass_kg": 3.5, "inertia_kg_m2": (0.0100, 0.0100, 0.0100)},
}
"""Mass from the seed's Table 1; inertia: middle of the UN GTR 9 ranges (see data/README.md)."""


MESHES: dict[str, dict[str, int | float]] = {
    "default": {"mesh_level": 1, "mesh_divisions": 14, "mesh_layers": 0},
    "seed": {"mesh_level": 1, "mesh_divisions": 0, "mesh_layers": 0},
    "fine": {"mesh_level": 2, "mesh_divisions": 0, "mesh_layers": 0},
    "converged": {"mesh_level": 1, "mesh_divisions": 28, "mesh_layers": 4},
    "graded": {
        "mesh_level": 1,
        "mesh_divisions": 22,
        "mesh_layers": 3,
        "mesh_side_rows": 9,
        "mesh_pole_grading": 0.22,
    },
}
"""Named skin meshes: the default (14 x 2, 1176 elements), the seed paper's 600 elements (10
divisions x 2 layers, 12 mm faces: for reproducing the paper; its contact is resolved by two or
three rings of nodes), mesh level 2 (20 x 4, 4800 elements: the older studies' reference, itself
up to 4.7 % from a converged mesh at 500 mm) and the converged mesh (28 x 4, 9408 elements: within
2.1 % of 40 x 4 at every drop of ``examples/mesh_convergence_study.py``, about 15 times the
default's cost). The graded mesh (3828 elements: 22 divisions, nine side rows growing to the
rim, three layers, polar angles graded 0.22: 3.2 deg steps at the pole) is within 1.4 % of
40 x 4 in peak and HIC36 at every drop of the study and its tilts and within 1.8 % at eleven
more (docs/mesh_convergence/graded.md), with 0.41 times the converged mesh's elements and 1.1
times its step, about 6 times the default's cost."""


def preset(name: str, mesh: str = "default", **overrides: object) -> HeadformParams:
    """The adult or child headform on a named mesh (:data:`MESHES`) with optional field
    overrides, validated."""
    if name not in PRESETS:
        raise InvalidParameterError("headform", name, f"one of {sorted(PRESETS)}")
    if mesh not in MESHES:
        raise InvalidParameterError("mesh", mesh, f"one of {sorted(MESHES)}")
    values = dict(PRESETS[name])
    values.update(MESHES[mesh])
    values.update(overrides)
    return HeadformParams(**values).validate()


@dataclass(frozen=True)
class DropConditions:
    """Initial conditions of a drop onto the plate.

    ``impact_angle_deg`` tilts the headform axis from the vertical about the world y axis.
    The headform starts ``gap_m`` above the plate with the impact speed of a free fall from
    ``drop_height_m`` (v = sqrt(2 g H)) unless ``impact_speed_m_per_s`` is given.
    """

    drop_height_m: float = 0.376
    impact_speed_m_per_s: float | None = None
    impact_angle_deg: float = 0.0
    angular_velocity_rad_per_s: tuple[float, float, float] = (0.0, 0.0, 0.0)
    gap_m: float = 0.0005
    duration_s: float = field(default=0.012)

    @property
    def speed_m_per_s(self) -> float:
        if self.impact_speed_m_per_s is not None:
            return float(self.impact_speed_m_per_s)
        return math.sqrt(2.0 * GRAVITY_M_PER_S2 * self.drop_height_m)

    def validate(self) -> DropConditions:
        for f in fields(self):
            value = getattr(self, f.name)
            values = value if isinstance(value, tuple) else (value,)
            for v in values:
                if isinstance(v, float | int) and not math.isfinite(v):
                    raise InvalidParameterError(f.name, value, "a finite number")
        _check_table("drop_height_m", self.drop_height_m)
        if self.impact_speed_m_per_s is not None:
            _check_table("impact_speed_m_per_s", self.impact_speed_m_per_s)
        _check_table("impact_angle_deg", self.impact_angle_deg)
        for i, w in enumerate(self.angular_velocity_rad_per_s):
            _check_table("angular_velocity_rad_per_s", w, i)
        _check_table("gap_m", self.gap_m)
        _check_table("duration_s", self.duration_s)
        return self
