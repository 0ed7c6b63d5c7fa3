"""The variables of ``HeadformImpactor.fmu``: names, types, units, start values (the interface).

This table is the single source of truth for the FMU's interface: the slave registers its
variables from it in this order (the value reference is the index) and ``build_fmu.py`` writes
the units and the model structure of the modelDescription.xml from it (the unit definitions are
those of ``cosim_tools/fmi_xml.py``).
Names are part of the public, stable interface documented in the README.

Start values are those of headform.params (the adult preset and the default drop conditions,
i.e. the adult certification drop: 376 mm onto the plate, 0 deg).
Conventions that are not obvious from the names:

- ``headform`` is an Integer: 1 = adult (4.5 kg), 2 = child (3.5 kg). Integers are handled by
  every host we target (fmpy, libcosim, SSP parameter sets); FMI Enumeration variables are not
  (libcosim has no enumeration type).
- ``mass_kg`` and the three ``inertia_*_kg_m2`` moments depend on the preset; their start value
  0 means "the preset's value", so setting only ``headform = 2`` gives the child headform even in
  a host that writes every start value. Any other value overrides the preset (validated).
- Ranges: every parameter and input declares ``min``/``max``, the outer envelope of the values
  the model accepts. The parameters' bounds are those of ``headform.params.RANGES``, the table the
  solver's own validation checks (per component for the vector fields); the inputs' are
  :data:`INPUT_RANGES`. Convention for the preset-dependent parameters: their ``min`` is 0, the
  start value meaning "the preset's", and any value in (0, lower bound of the table) is rejected.
  The coupled rules (diameter against the core, bulk against shear modulus, offsets within the
  core, the inertia triangle rule, Drucker stability, even mesh_divisions) are checked when the
  model is built, at exitInitializationMode, with an error naming the parameter and what is
  allowed; so is a value outside the declared range.
- ``impact_speed_m_per_s`` > 0 sets the impact speed directly; the start value 0 means
  "free fall from ``drop_height_m``", v = sqrt(2 g H).
- ``plate_z_m`` is the height of the target plane in the world frame (z up); the headform starts
  ``gap_m`` above z = 0, so a coupled target model passes its displacement from rest. With
  ``support_stiffness_n_per_m`` > 0 the model adds its own compliant support under the plate
  (its deflection is the output ``support_deflection_m``); a coupled target keeps it at 0.
- Outputs are calculated (FMI forbids start values for them); they are listed as
  InitialUnknowns and have no direct dependency on the inputs (co-simulation, no feedthrough).
  The calculated parameter ``solver_time_step_s`` is known from initialization on: a master
  that wants every internal sample uses communication steps no longer than it.
"""

from __future__ import annotations

from dataclasses import dataclass

from headform.params import (
    OFFSET_PER_CORE_DIAMETER,
    PRESETS,
    RANGES,
    SKIN_DIAMETER_EXCESS_M,
    DropConditions,
    HeadformParams,
)

REAL = "Real"
INTEGER = "Integer"

PARAMETER = "parameter"
INPUT = "input"
OUTPUT = "output"
CALCULATED_PARAMETER = "calculatedParameter"


@dataclass(frozen=True)
class Variable:
    """One FMI scalar variable of the FMU."""

    name: str
    type: str
    causality: str
    unit: str | None
    description: str
    start: float | int | None = None
    min: float | int | None = None
    max: float | int | None = None

    @property
    def variability(self) -> str:
        if self.causality in (PARAMETER, CALCULATED_PARAMETER):
            return "fixed"
        return "continuous" if self.type == REAL else "discrete"


PRESET_DEPENDENT = ("mass_kg", "inertia_xx_kg_m2", "inertia_yy_kg_m2", "inertia_zz_kg_m2")
"""Parameters whose start value 0 selects the preset's value (see the module docstring)."""

ADULT, CHILD = 1, 2
HEADFORM_CODES: dict[int, str] = {ADULT: "adult", CHILD: "child"}
"""Value of the Integer parameter ``headform`` -> name of the preset in headform.params."""

INPUT_RANGES: dict[str, tuple[float, float]] = {
    "plate_z_m": (-1.0, 1.0),
    "plate_vz_m_per_s": (-50.0, 50.0),
}
"""Accepted range of each input; a value outside it (or NaN/inf) is an error."""

PARAM_FIELD_TO_VARIABLES: dict[str, tuple[str, ...]] = {
    "cg_offset_m": ("cg_x_m", "cg_y_m", "cg_z_m"),
    "accel_offset_m": ("accel_x_m", "accel_y_m", "accel_z_m"),
    "inertia_kg_m2": ("inertia_xx_kg_m2", "inertia_yy_kg_m2", "inertia_zz_kg_m2"),
    "angular_velocity_rad_per_s": (
        "angular_velocity_x_rad_per_s",
        "angular_velocity_y_rad_per_s",
        "angular_velocity_z_rad_per_s",
    ),
}
"""Vector fields of HeadformParams/DropConditions -> the FMU's scalar variables."""

_FIELD_OF_VARIABLE = {v: f for f, names in PARAM_FIELD_TO_VARIABLES.items() for v in names}


def parameter_range(name: str) -> tuple[float, float]:
    """Declared [min, max] of parameter ``name``: its field's bounds in headform.params.RANGES,
    with min 0 for a preset-dependent parameter (0 = the preset's value)."""
    lo, hi = RANGES[_FIELD_OF_VARIABLE.get(name, name)]
    return (0.0 if name in PRESET_DEPENDENT else lo), hi


_HF = HeadformParams(**PRESETS["adult"])
_DROP = DropConditions()
"""Start values: the adult preset and the default (certification) drop of headform.params."""


_OFFSET_RULE = f"length of the offset vector <= {OFFSET_PER_CORE_DIAMETER:g} x core_diameter_m"
_INERTIA_RULE = "each moment <= the sum of the other two"
COUPLED_RULES: dict[str, str] = {
    "diameter_m": "core_diameter_m + {:g} m to core_diameter_m + {:g} m".format(
        *SKIN_DIAMETER_EXCESS_M
    ),
    **{n: _OFFSET_RULE for n in PARAM_FIELD_TO_VARIABLES["cg_offset_m"]},
    **{n: _OFFSET_RULE for n in PARAM_FIELD_TO_VARIABLES["accel_offset_m"]},
    **{n: _INERTIA_RULE for n in PARAM_FIELD_TO_VARIABLES["inertia_kg_m2"]},
    "skin_c10_pa": "Drucker-stable with skin_c01_pa",
    "skin_c01_pa": "Drucker-stable with skin_c10_pa",
    "skin_bulk_modulus_pa": ">= 2 x the shear modulus 2 (C10 + C01)",
}
"""The run-time rules on top of the declared ranges, as the variable descriptions state them."""


def _p(name: str, unit: str, start: float, description: str) -> Variable:
    lo, hi = parameter_range(name)
    if name in PRESET_DEPENDENT:
        table_lo = RANGES[_FIELD_OF_VARIABLE.get(name, name)][0]
        description += f", otherwise {table_lo:g} to {hi:g} {unit}"
    if name in COUPLED_RULES:
        description += f"; {COUPLED_RULES[name]}"
    return Variable(name, REAL, PARAMETER, unit, description, start, float(lo), float(hi))


def _int_p(name: str, description: str, start: int) -> Variable:
    lo, hi = parameter_range(name)
    return Variable(name, INTEGER, PARAMETER, None, description, start, lo, hi)


def _in(name: str, unit: str, description: str) -> Variable:
    lo, hi = INPUT_RANGES[name]
    return Variable(name, REAL, INPUT, unit, description, 0.0, lo, hi)


def _out(name: str, unit: str, description: str) -> Variable:
    return Variable(name, REAL, OUTPUT, unit, description)


VARIABLES: tuple[Variable, ...] = (
    Variable(
        "headform",
        INTEGER,
        PARAMETER,
        None,
        "Headform preset: 1 = adult (4.5 kg), 2 = child (3.5 kg)",
        ADULT,
        ADULT,
        CHILD,
    ),
    _p("mass_kg", "kg", 0.0, "Total mass; 0 = the preset's (adult 4.5 kg, child 3.5 kg)"),
    _p("diameter_m", "m", _HF.diameter_m, "Outer diameter of the headform sphere (skin surface)"),
    _p("core_diameter_m", "m", _HF.core_diameter_m, "Diameter of the rigid aluminium core"),
    _p(
        "cg_x_m", "m", _HF.cg_offset_m[0], "Centre of gravity offset from the sphere centre, body x"
    ),
    _p(
        "cg_y_m", "m", _HF.cg_offset_m[1], "Centre of gravity offset from the sphere centre, body y"
    ),
    _p(
        "cg_z_m",
        "m",
        _HF.cg_offset_m[2],
        "Centre of gravity offset from the sphere centre, body z (axis)",
    ),
    _p(
        "accel_x_m",
        "m",
        _HF.accel_offset_m[0],
        "Accelerometer offset from the sphere centre, body x",
    ),
    _p(
        "accel_y_m",
        "m",
        _HF.accel_offset_m[1],
        "Accelerometer offset from the sphere centre, body y",
    ),
    _p(
        "accel_z_m",
        "m",
        _HF.accel_offset_m[2],
        "Accelerometer offset from the sphere centre, body z (axis)",
    ),
    _p(
        "inertia_xx_kg_m2",
        "kg.m2",
        0.0,
        "Principal moment of inertia about body x at the CG; 0 = the preset's",
    ),
    _p(
        "inertia_yy_kg_m2",
        "kg.m2",
        0.0,
        "Principal moment of inertia about body y at the CG; 0 = the preset's",
    ),
    _p(
        "inertia_zz_kg_m2",
        "kg.m2",
        0.0,
        "Principal moment of inertia about body z at the CG; 0 = the preset's",
    ),
    _p(
        "drop_height_m",
        "m",
        _DROP.drop_height_m,
        "Free-fall drop height giving the impact speed "
        "sqrt(2 g H); used when impact_speed_m_per_s is 0",
    ),
    _p(
        "impact_speed_m_per_s",
        "m/s",
        0.0,
        "Impact speed; > 0 overrides drop_height_m, 0 = use drop_height_m",
    ),
    _p(
        "impact_angle_deg",
        "deg",
        _DROP.impact_angle_deg,
        "Tilt of the headform axis from the vertical about the world y axis",
    ),
    _p(
        "angular_velocity_x_rad_per_s",
        "rad/s",
        _DROP.angular_velocity_rad_per_s[0],
        "Initial angular velocity, x",
    ),
    _p(
        "angular_velocity_y_rad_per_s",
        "rad/s",
        _DROP.angular_velocity_rad_per_s[1],
        "Initial angular velocity, y",
    ),
    _p(
        "angular_velocity_z_rad_per_s",
        "rad/s",
        _DROP.angular_velocity_rad_per_s[2],
        "Initial angular velocity, z",
    ),
    _p("gap_m", "m", _DROP.gap_m, "Initial gap between the skin and the plane z = 0"),
    _p("skin_c10_pa", "Pa", _HF.skin_c10_pa, "Mooney-Rivlin constant C10 (A) of the vinyl skin"),
    _p("skin_c01_pa", "Pa", _HF.skin_c01_pa, "Mooney-Rivlin constant C01 (B) of the vinyl skin"),
    _p("skin_bulk_modulus_pa", "Pa", _HF.skin_bulk_modulus_pa, "Bulk modulus of the vinyl skin"),
    _p("skin_density_kg_per_m3", "kg/m3", _HF.skin_density_kg_per_m3, "Density of the vinyl skin"),
    _p(
        "skin_relaxation_modulus_pa",
        "Pa",
        _HF.skin_relaxation_modulus_pa,
        "Shear modulus of the skin's viscoelastic (Maxwell) branch; 0 = elastic skin",
    ),
    _p(
        "skin_relaxation_time_s",
        "s",
        _HF.skin_relaxation_time_s,
        "Relaxation time of the skin's viscoelastic branch (at 1 MPa overstress if m > 1)",
    ),
    _p(
        "skin_flow_exponent",
        "1",
        _HF.skin_flow_exponent,
        "Stress exponent m of the branch's power-law dashpot; 1 = linear (Prony) branch",
    ),
    _p(
        "friction_coefficient",
        "1",
        _HF.friction_coefficient,
        "Coulomb friction coefficient skin-plate",
    ),
    _int_p(
        "mesh_level",
        "Mesh refinement level of the skin: 2 x level layers, and 10 x level divisions if "
        "mesh_divisions is 0",
        _HF.mesh_level,
    ),
    _p(
        "hourglass_coefficient",
        "1",
        _HF.hourglass_coefficient,
        "Hourglass control coefficient of the hex8 skin",
    ),
    _p(
        "contact_stiffness_factor",
        "1",
        _HF.contact_stiffness_factor,
        "Contact: 0 = kinematic rigid wall (default, no tuning); 0.1-100 = a penalty of this "
        "many skin-layer stiffnesses",
    ),
    _p(
        "support_stiffness_n_per_m",
        "N/m",
        _HF.support_stiffness_n_per_m,
        "Spring under the plate inside the model; 0 = rigid support (plate follows plate_z_m)",
    ),
    _p(
        "support_mass_kg",
        "kg",
        _HF.support_mass_kg,
        "Moving mass of the plate on a compliant support (unused when rigid)",
    ),
    _p(
        "support_damping_n_s_per_m",
        "N.s/m",
        _HF.support_damping_n_s_per_m,
        "Damper under the plate on a compliant support",
    ),
    _in("plate_z_m", "m", "Height of the target plane (world z, up)"),
    _in("plate_vz_m_per_s", "m/s", "Vertical velocity of the target plane"),
    _out("ax_g", "gn", "Accelerometer specific force, body x"),
    _out("ay_g", "gn", "Accelerometer specific force, body y"),
    _out("az_g", "gn", "Accelerometer specific force, body z (headform axis)"),
    _out("ar_g", "gn", "Resultant accelerometer signal"),
    _out("contact_force_n", "N", "Normal force the headform presses onto the target plane"),
    _out("core_x_m", "m", "Sphere centre position, world x"),
    _out("core_y_m", "m", "Sphere centre position, world y"),
    _out("core_z_m", "m", "Sphere centre position, world z"),
    _out("core_vx_m_per_s", "m/s", "Sphere centre velocity, world x"),
    _out("core_vy_m_per_s", "m/s", "Sphere centre velocity, world y"),
    _out("core_vz_m_per_s", "m/s", "Sphere centre velocity, world z"),
    _out(
        "support_deflection_m",
        "m",
        "Downward deflection of the compliant plate support (0 when rigid)",
    ),
    _out(
        "peak_g",
        "gn",
        "Peak of the CFC 1000 (SAE J211) filtered resultant of the history so far, scored like "
        "the direct solver's drops; 0 before the first contact, revised while in contact, final "
        "1 ms after the skin leaves the target (metrics_final = 1)",
    ),
    _out(
        "hic15",
        "1",
        "HIC (15 ms window, g and s) of the CFC 1000 filtered resultant so far; final like peak_g",
    ),
    _out(
        "hic36",
        "1",
        "HIC (36 ms window, g and s) of the CFC 1000 filtered resultant so far; final like peak_g",
    ),
    _out("energy_error", "1", "Relative energy balance error of the solver"),
    _out(
        "solver_time_s",
        "s",
        "Time of the reported solver state (last internal step <= "
        "the communication point), from the experiment start",
    ),
    Variable(
        "solver_time_step_s",
        REAL,
        CALCULATED_PARAMETER,
        "s",
        "The solver's fixed internal time step (stable explicit step of the mesh and material)",
    ),
    # appended last, so that the value references of the variables above stay as they were
    _int_p(
        "mesh_divisions",
        "Quads along an edge of the skin mesh's pole face, even; 0 = 10 x mesh_level (the "
        "seed's 600-element mesh at level 1)",
        _HF.mesh_divisions,
    ),
    _int_p("mesh_layers", "Element layers through the skin (0 = 2 x mesh_level)", _HF.mesh_layers),
    _out("peak_unfiltered_g", "gn", "Running peak of ar_g over every internal step so far"),
    _out("hic15_unfiltered", "1", "Running HIC (15 ms window) of the unfiltered ar_g so far"),
    _out("hic36_unfiltered", "1", "Running HIC (36 ms window) of the unfiltered ar_g so far"),
    Variable(
        "metrics_final",
        INTEGER,
        OUTPUT,
        None,
        "1 when peak_g, hic15 and hic36 are final (1 ms after the last contact), else 0; "
        "a new contact sets it back to 0",
    ),
    _int_p(
        "mesh_side_rows",
        "Node rows of each side face of the skin mesh, graded toward the rim; 0 = the "
        "uniform cube-sphere's mesh_divisions / 2 (the 'graded' mesh: 9)",
        _HF.mesh_side_rows,
    ),
    _p("mesh_pole_grading", "1", _HF.mesh_pole_grading,
       "Polar grading of the skin mesh's nodes along their meridians: spacing x (1 - g) at "
       "the pole, finer near the impact point; 0 = uniform (the 'graded' mesh: 0.22)"),
    _p("mesh_turn_deg", "deg", _HF.mesh_turn_deg,
       "The skin mesh turned about the body y axis, its pole from -z towards +x as "
       "impact_angle_deg turns the headform: equal to the impact angle, the mesh's pole (the "
       "graded mesh's finest region) meets the contact point"),
    _p("skin_relaxation_modulus_2_pa", "Pa", _HF.skin_relaxation_modulus_2_pa,
       "Shear modulus of the skin's second viscoelastic branch (linear Prony, in parallel with "
       "the first); 0 = none"),
    _p("skin_relaxation_time_2_s", "s", _HF.skin_relaxation_time_2_s,
       "Relaxation time of the skin's second viscoelastic branch"),
    _p("skin_relaxation_modulus_3_pa", "Pa", _HF.skin_relaxation_modulus_3_pa,
       "Shear modulus of the skin's third viscoelastic branch (linear Prony); 0 = none"),
    _p("skin_relaxation_time_3_s", "s", _HF.skin_relaxation_time_3_s,
       "Relaxation time of the skin's third viscoelastic branch"),
    _p("surface_layer_stiffness_pa_per_m", "Pa/m", _HF.surface_layer_stiffness_pa_per_m,
       "Surface layer between skin and plate: stiffness per unit area of its Kelvin-Voigt "
       "interface law, in place of the rigid wall; 0 = none (needs contact_stiffness_factor 0)"),
    _p("surface_layer_damping_pa_s_per_m", "Pa.s/m", _HF.surface_layer_damping_pa_s_per_m,
       "Surface layer's damping per unit area (the layer pushes, never pulls); 0 = none"),
    _p("skin_mullins_damage", "1", _HF.skin_mullins_damage,
       "Stress softening of the skin (Mullins effect, Ogden-Roxburgh): the largest fraction "
       "1/r of its isochoric stress removed below the largest strain energy seen; 0 = none"),
    _p("skin_mullins_energy_pa", "Pa", _HF.skin_mullins_energy_pa,
       "Ogden-Roxburgh energy scale m of the skin's stress softening (J/m^3 = Pa)"),
    _p("skin_mullins_preconditioning_pa", "Pa", _HF.skin_mullins_preconditioning_pa,
       "Largest isochoric strain energy density the skin saw before this drop, the same "
       "everywhere (J/m^3 = Pa); 0 = a virgin skin"),
    _int_p(
        "skin_bonded",
        "1: the skin's inner surface is bonded to the core (the default); 0: it rests on the "
        "core, sliding on it with Coulomb friction and free to lift off it, its rim held",
        _HF.skin_bonded,
    ),
    _p("skin_core_friction_coefficient", "1", _HF.skin_core_friction_coefficient,
       "Coulomb friction coefficient of an unbonded skin on the core"),
)
"""Every variable, in value-reference order."""

VALUE_REFERENCE: dict[str, int] = {v.name: i for i, v in enumerate(VARIABLES)}


def by_causality(causality: str) -> tuple[Variable, ...]:
    """The variables of one causality, in value-reference order."""
    return tuple(v for v in VARIABLES if v.causality == causality)
