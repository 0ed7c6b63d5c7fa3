"""An independent generator of laboratory-like drop-test records: a rigid sphere on a nonlinear
damped contact, with its own 3-D rigid-body kinematics. It does not use the FE solver.

The loop's synthetic data (:mod:`headform_lab.synthetic`) come from the project's own solver, so
the loop never saw a truth of another model form. Here the headform is a rigid sphere (the
declared mass, diameter, principal inertia, CG and accelerometer offsets of the headform
preset) falling onto a plate:

- normal force of Hunt and Crossley, F_n = k d^n (1 + 3/2 alpha d'), d the sphere's overlap
  with the plate and d' its rate (never pulling: F_n >= 0);
- the skin layer in shear at the contact: the patch of the sphere cut by the plate, area
  A = pi (2 R d - d^2), sheared over the skin's thickness h by the tangential displacement s of
  the sphere's material point, a Kelvin-Voigt layer k_t = G A / h, c_t = eta A / h (G the skin's
  shear modulus, eta the viscoelastic branch's G1 tau), in series with Coulomb friction mu F_n
  (Dahl's smooth law: the layer's end slides at the rate |v_t| F_t / (mu F_n), so F_t tends to
  mu F_n in sliding and never exceeds it); the layer's energy 1/2 k_t |s|^2 gives the normal
  force its share 1/2 k_t' |s|^2, so the layer stores energy and never creates it;
- gravity; translation and rotation of the sphere (Euler's equations in the body frame, a unit
  quaternion for the attitude), integrated by ``scipy.integrate.solve_ivp`` (DOP853);
- optionally a plate of mass m_p on a spring of compliance c in series (support compliance).

The accelerometer reads the specific force at its seismic mass in the body frame (zero in free
fall), like the solver's raw accelerometer, on a uniform grid; the laboratory chain, noise and
the CSV + JSON writing are those of :mod:`headform_lab.synthetic` (:func:`headform_lab.synthetic.
lab_record`). Time zero is the instant the sphere's lowest point is ``gap_m`` (0.5 mm) above the
plate, as in the solver.

Each library effect acts "the same physical way": the effect is applied to the headform
parameters and drop conditions exactly as the loop applies it to the solver
(:meth:`headform_lab.effects.Effect.apply_model`), and the change of the headform parameters is
translated into the sphere's constants by :func:`sphere_from_params`: the skin's shear modulus
scales k and is the layer's G, the viscoelastic branch's viscosity G1 tau scales alpha and is
the layer's eta (the branch's dashpot limit: its relaxation time is well below the pulse), the
skin's thickness is the layer's h, the friction coefficient is mu, the support
spring and plate mass are the series plate. Measurement effects change the chain only.

How it differs from the FE model (what the loop meets as model-form mismatch): at 376 mm the
two agree in peak and HIC36 (adult 246 / 885 here, the FE's calibrated 255 / 875 in version 2),
but the sphere's pulse lasts about 4 ms against the FE's 3.2 ms (the seed reports laboratory
pulses longer than its model's) and its peak grows more slowly with speed (880 mm: 416 g here,
509 g for the FE, 405 g in the laboratory). A spin at impact shears the skin layer: at 500 mm
and 6 rad/s a lateral pulse of 6.0 g raw (11.4 g at 12 rad/s), the FE's skin 12.2 g (18.8 g);
the sphere leaves the plate rolling (spin 1.8 rad/s). Until 2026-12-24 the sphere had no
layer, a rigid ball's Coulomb friction at one point that slipped until it rolled: 68 g raw at 6
rad/s, which no parameter of the loop's misalignment could reach (docs/loop.md).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

from headform.params import (
    G_UNIT_M_PER_S2,
    GRAVITY_M_PER_S2,
    DropConditions,
    HeadformParams,
    InvalidParameterError,
)
from headform_lab.measured import write_test
from headform_lab.records import MeasuredTest
from headform_lab.synthetic import HIDDEN_EFFECTS, SyntheticTest, recorded_dataset

CONTACT_STIFFNESS_N_PER_M_N = 1.06e7
"""k of the contact law (N / m^n, the adult's and the child's). With :data:`CONTACT_EXPONENT`
and :data:`CONTACT_DAMPING_S_PER_M`, fitted once by least squares on the log of the seed
laboratory's adult peaks 255 / 301 / 405 / 428 g at 376 / 500 / 880 / 950 mm and of its 376 mm
HIC36 875; the generator gives 246 / 292 / 416 / 437 g and HIC36 885 (CFC 1000). With n free the
fit goes to n = 1 (the laboratory's peak grows like v^1.1, a Hertz contact's like v^1.2), so n
is held at 1.2, the low end of the range of damped polymer contacts."""
CONTACT_EXPONENT = 1.2
CONTACT_DAMPING_S_PER_M = 0.33
FRICTION_SLIP_M_PER_S = 0.01
"""Slip speed v_r that smooths the friction law's |v_t| at stick (sqrt(|v_t|^2 + v_r^2))."""
FRICTION_FORCE_FLOOR_N = 1.0
"""Added to the Coulomb limit mu F_n in the friction law's denominator (F_n is 0 at first touch)."""
OUTPUT_STEP_S = 5.0e-6
STOP_AFTER_SEPARATION_S = 0.5e-3
"""Grid of the generator's raw accelerometer (200 kHz, far above any record's rate)."""

INDEPENDENT_EFFECTS: dict[str, dict[str, float | str]] = {
    **HIDDEN_EFFECTS,
    "skin_viscoelasticity": {"relaxation_modulus_factor": 1.6, "relaxation_time_factor": 1.0},
}
"""Hidden effect sizes of the independent data sets: those of the synthetic sets, except the
viscoelastic branch, whose modulus x time the sphere feels as damping (the synthetic 1.5 x 0.7
would change the damping by 5 % only)."""

STANDARD_TESTS: tuple[SyntheticTest, ...] = (
    SyntheticTest("adult_0376", "adult", 0.376),
    SyntheticTest("adult_0500", "adult", 0.500),
    SyntheticTest("adult_0880", "adult", 0.880),
    SyntheticTest("adult_0950", "adult", 0.950),
    SyntheticTest("child_0376", "child", 0.376),
)
"""The laboratory series of issue 11: the seed's four adult heights and the child at 376 mm."""


_ADULT = HeadformParams()
"""The adult preset, whose skin the layer's defaults are (:func:`sphere_from_params` sets them
from any headform's parameters)."""


@dataclass(frozen=True)
class SphereModel:
    """The generator's constants (SI). Offsets are body-frame, from the sphere centre."""

    mass_kg: float
    radius_m: float
    inertia_kg_m2: tuple[float, float, float]
    cg_offset_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    accel_offset_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    stiffness_n_per_m_n: float = CONTACT_STIFFNESS_N_PER_M_N
    exponent: float = CONTACT_EXPONENT
    damping_s_per_m: float = CONTACT_DAMPING_S_PER_M
    friction_coefficient: float = _ADULT.friction_coefficient
    skin_shear_modulus_pa: float = _ADULT.skin_shear_modulus_pa
    """G of the skin layer, its tangential stiffness (:meth:`shear_layer`)."""
    skin_viscosity_pa_s: float = _ADULT.skin_relaxation_modulus_pa * _ADULT.skin_relaxation_time_s
    """eta of the skin layer in shear, its tangential damping: the viscoelastic branch's G1 tau
    (its dashpot limit, as for the normal damping)."""
    skin_thickness_m: float = 0.5 * (_ADULT.diameter_m - _ADULT.core_diameter_m)
    support_compliance_m_per_n: float = 0.0
    """0 = a rigid plate."""
    support_mass_kg: float = 5.0

    def validate(self) -> SphereModel:
        for f in fields(self):
            value = getattr(self, f.name)
            values = value if isinstance(value, tuple) else (value,)
            if not all(math.isfinite(v) for v in values):
                raise InvalidParameterError(f.name, value, "finite numbers")
        for name in ("mass_kg", "radius_m", "stiffness_n_per_m_n", "support_mass_kg",
                     "skin_shear_modulus_pa", "skin_thickness_m"):
            if not getattr(self, name) > 0.0:
                raise InvalidParameterError(name, getattr(self, name), "> 0")
        if not 1.0 <= self.exponent <= 3.0:
            raise InvalidParameterError("exponent", self.exponent, "[1, 3]")
        for name in ("damping_s_per_m", "friction_coefficient", "support_compliance_m_per_n",
                     "skin_viscosity_pa_s"):
            if not getattr(self, name) >= 0.0:
                raise InvalidParameterError(name, getattr(self, name), ">= 0")
        if len(self.inertia_kg_m2) != 3 or min(self.inertia_kg_m2) <= 0.0:
            raise InvalidParameterError("inertia_kg_m2", self.inertia_kg_m2, "three moments > 0")
        for name in ("cg_offset_m", "accel_offset_m"):
            vec = getattr(self, name)
            if len(vec) != 3 or math.hypot(*vec) >= self.radius_m:
                raise InvalidParameterError(name, vec, f"three components, |.| < {self.radius_m}")
        if not self.skin_thickness_m < self.radius_m:
            raise InvalidParameterError("skin_thickness_m", self.skin_thickness_m,
                                        f"< radius_m {self.radius_m}")  # fmt: skip
        return self

    def shear_layer(self, overlap_m: float) -> tuple[float, float, float]:
        """(k_t (N/m), dk_t / dd (N/m^2), c_t (N s/m)) of the skin layer sheared over the
        contact patch at overlap d: the patch of a sphere cut by the plate, area
        A = pi (2 R d - d^2), over the skin's thickness h, k_t = G A / h and its dashpot
        c_t = eta A / h."""
        per_area = math.pi / self.skin_thickness_m
        r, d = self.radius_m, overlap_m
        area, d_area = 2.0 * r * d - d * d, 2.0 * r - 2.0 * d
        g, eta = self.skin_shear_modulus_pa, self.skin_viscosity_pa_s
        return g * per_area * area, g * per_area * d_area, eta * per_area * area


_TRANSLATED = {
    "skin_c10_pa", "skin_c01_pa", "skin_relaxation_modulus_pa", "skin_relaxation_time_s",
    "friction_coefficient", "support_stiffness_n_per_m", "support_mass_kg",
    "mass_kg", "diameter_m", "core_diameter_m", "inertia_kg_m2", "cg_offset_m", "accel_offset_m",
    "headform", "mesh_turn_deg",
}  # fmt: skip
"""HeadformParams fields that :func:`sphere_from_params` translates (any other change is refused:
a new effect needs its own translation); the FE mesh's turn (a misalignment's) has nothing to
translate: the sphere has no mesh."""


def sphere_from_params(params: HeadformParams, nominal: HeadformParams) -> SphereModel:
    """The sphere of headform ``params``; ``nominal`` is the preset the contact law's constants
    belong to (the skin's changes from it scale k and alpha)."""
    changed = [
        f.name for f in fields(HeadformParams)
        if getattr(params, f.name) != getattr(nominal, f.name) and f.name not in _TRANSLATED
    ]  # fmt: skip
    if changed:
        raise InvalidParameterError(
            "params", changed, f"only changes of {sorted(_TRANSLATED)} (the generator's)"
        )
    stiffness = params.skin_shear_modulus_pa / nominal.skin_shear_modulus_pa
    viscosity = (params.skin_relaxation_modulus_pa * params.skin_relaxation_time_s) / (
        nominal.skin_relaxation_modulus_pa * nominal.skin_relaxation_time_s
    )
    k_support = params.support_stiffness_n_per_m
    return SphereModel(
        mass_kg=params.mass_kg,
        radius_m=0.5 * params.diameter_m,
        inertia_kg_m2=tuple(params.inertia_kg_m2),
        cg_offset_m=tuple(params.cg_offset_m),
        accel_offset_m=tuple(params.accel_offset_m),
        stiffness_n_per_m_n=CONTACT_STIFFNESS_N_PER_M_N * stiffness,
        damping_s_per_m=CONTACT_DAMPING_S_PER_M * viscosity,
        friction_coefficient=params.friction_coefficient,
        skin_shear_modulus_pa=params.skin_shear_modulus_pa,
        skin_viscosity_pa_s=params.skin_relaxation_modulus_pa * params.skin_relaxation_time_s,
        skin_thickness_m=0.5 * (params.diameter_m - params.core_diameter_m),
        support_compliance_m_per_n=1.0 / k_support if k_support > 0.0 else 0.0,
        support_mass_kg=params.support_mass_kg,
    ).validate()


@dataclass(frozen=True)
class SphereDrop:
    """One generated drop on the uniform grid ``time_s``: the raw accelerometer (body frame,
    g), the CG's world velocity, the body's world angular velocity, the contact force (world,
    N) and the mechanical energy (J: kinetic, potential, elastic in the contact and the support)."""

    time_s: np.ndarray
    accel_g: np.ndarray
    position_m: np.ndarray
    velocity_m_per_s: np.ndarray
    angular_velocity_rad_per_s: np.ndarray
    contact_force_n: np.ndarray
    energy_j: np.ndarray


def _quat_matrix(q: np.ndarray) -> np.ndarray:
    return np.array(_rotation(q)).reshape(3, 3)


def _rotation(q: np.ndarray) -> tuple[float, ...]:
    """Body -> world rotation of quaternion q (w, x, y, z), normalised, row-major."""
    w, x, y, z = (float(c) for c in q)
    s = 1.0 / math.sqrt(w * w + x * x + y * y + z * z)
    w, x, y, z = w * s, x * s, y * s, z * s
    return (
        1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
        2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
        2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y),
    )  # fmt: skip


def _mul(r: tuple[float, ...], v: tuple[float, float, float]) -> tuple[float, float, float]:
    return (
        r[0] * v[0] + r[1] * v[1] + r[2] * v[2],
        r[3] * v[0] + r[4] * v[1] + r[5] * v[2],
        r[6] * v[0] + r[7] * v[1] + r[8] * v[2],
    )


def _mul_t(r: tuple[float, ...], v: tuple[float, float, float]) -> tuple[float, float, float]:
    return (
        r[0] * v[0] + r[3] * v[1] + r[6] * v[2],
        r[1] * v[0] + r[4] * v[1] + r[7] * v[2],
        r[2] * v[0] + r[5] * v[1] + r[8] * v[2],
    )


def _cross(a: tuple[float, ...], b: tuple[float, ...]) -> tuple[float, float, float]:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


_ZERO = (0.0, 0.0, 0.0)


class _Dynamics:
    """State y = [x_cg (3), v_cg (3), q (4), omega_body (3), z_plate, v_plate, s (2)] (world
    frame but omega, which is in the body frame; s the skin's tangential displacement). Scalar
    arithmetic: the vectors are three floats."""

    def __init__(self, model: SphereModel) -> None:
        self.m = model
        self.inertia = tuple(float(v) for v in model.inertia_kg_m2)
        self.centre_b = tuple(-float(c) for c in model.cg_offset_m)
        offsets = zip(model.accel_offset_m, model.cg_offset_m, strict=True)
        self.accel_b = tuple(float(a) - float(c) for a, c in offsets)

    def contact(self, y: np.ndarray) -> tuple[tuple, tuple, tuple, float, tuple]:
        """(contact force on the sphere (world), its torque about the CG (body), rotation,
        overlap d >= 0, rate of the skin's tangential displacement s (world x, y))."""
        m = self.m
        rot = _rotation(y[6:10])
        x = (float(y[0]), float(y[1]), float(y[2]))
        c_rel = _mul(rot, self.centre_b)
        z_p = float(y[13])
        d = m.radius_m - (x[2] + c_rel[2] - z_p)
        if d <= 0.0:
            return _ZERO, _ZERO, rot, 0.0, (0.0, 0.0)
        w = _mul(rot, (float(y[10]), float(y[11]), float(y[12])))
        arm = (c_rel[0], c_rel[1], z_p - x[2])
        turn = _cross(w, arm)
        slip_x, slip_y = float(y[3]) + turn[0], float(y[4]) + turn[1]
        rate = -(float(y[5]) + _cross(w, c_rel)[2] - float(y[14]))
        fn = m.stiffness_n_per_m_n * d**m.exponent * (1.0 + 1.5 * m.damping_s_per_m * rate)
        fn = max(fn, 0.0)
        if m.friction_coefficient == 0.0:
            force = (0.0, 0.0, fn)
            return force, _mul_t(rot, _cross(arm, force)), rot, d, (0.0, 0.0)
        s_x, s_y = float(y[15]), float(y[16])
        k_t, dk_t, c_t = m.shear_layer(d)
        creep = math.sqrt(slip_x * slip_x + slip_y * slip_y + FRICTION_SLIP_M_PER_S**2) / (
            m.friction_coefficient * fn + FRICTION_FORCE_FLOOR_N
        )
        share = 1.0 / (1.0 + c_t * creep)
        f_x, f_y = share * (k_t * s_x + c_t * slip_x), share * (k_t * s_y + c_t * slip_y)
        force = (-f_x, -f_y, fn + 0.5 * dk_t * (s_x * s_x + s_y * s_y))
        s_rate = (slip_x - creep * f_x, slip_y - creep * f_y)
        return force, _mul_t(rot, _cross(arm, force)), rot, d, s_rate

    def _angular_acceleration(self, y: np.ndarray, torque_b: tuple) -> tuple[float, float, float]:
        i = self.inertia
        w = (float(y[10]), float(y[11]), float(y[12]))
        gyro = _cross(w, (i[0] * w[0], i[1] * w[1], i[2] * w[2]))
        return tuple((torque_b[k] - gyro[k]) / i[k] for k in range(3))

    def rhs(self, t: float, y: np.ndarray) -> np.ndarray:
        m = self.m
        force, torque_b, _, _, s_rate = self.contact(y)
        q0, q1, q2, q3 = (float(c) for c in y[6:10])
        ox, oy, oz = float(y[10]), float(y[11]), float(y[12])
        plate = m.support_compliance_m_per_n > 0.0
        return np.array([
            y[3], y[4], y[5],
            force[0] / m.mass_kg, force[1] / m.mass_kg, force[2] / m.mass_kg - GRAVITY_M_PER_S2,
            0.5 * (-q1 * ox - q2 * oy - q3 * oz),
            0.5 * (q0 * ox + q2 * oz - q3 * oy),
            0.5 * (q0 * oy + q3 * ox - q1 * oz),
            0.5 * (q0 * oz + q1 * oy - q2 * ox),
            *self._angular_acceleration(y, torque_b),
            y[14] if plate else 0.0,
            (-force[2] - y[13] / m.support_compliance_m_per_n) / m.support_mass_kg
            if plate else 0.0,
            *s_rate,
        ])  # fmt: skip

    def outputs(self, y: np.ndarray) -> tuple[tuple, tuple, float]:
        """(accelerometer: specific force at its seismic mass in the body frame (g), contact
        force (world, N), mechanical energy (J))."""
        m = self.m
        force, torque_b, rot, d, _ = self.contact(y)
        w = (float(y[10]), float(y[11]), float(y[12]))
        alpha = self._angular_acceleration(y, torque_b)
        r = self.accel_b
        f_b = _mul_t(rot, force)
        tangential, centripetal = _cross(alpha, r), _cross(w, _cross(w, r))
        specific = tuple(
            (f_b[k] / m.mass_kg + tangential[k] + centripetal[k]) / G_UNIT_M_PER_S2
            for k in range(3)
        )
        i = self.inertia
        energy = (
            0.5 * m.mass_kg * float(y[3] ** 2 + y[4] ** 2 + y[5] ** 2)
            + 0.5 * (i[0] * w[0] ** 2 + i[1] * w[1] ** 2 + i[2] * w[2] ** 2)
            + m.mass_kg * GRAVITY_M_PER_S2 * float(y[2])
            + m.stiffness_n_per_m_n * d ** (m.exponent + 1.0) / (m.exponent + 1.0)
            + 0.5 * m.shear_layer(d)[0] * float(y[15] ** 2 + y[16] ** 2)
        )
        if m.support_compliance_m_per_n > 0.0:
            energy += 0.5 * m.support_mass_kg * float(y[14]) ** 2
            energy += 0.5 * float(y[13]) ** 2 / m.support_compliance_m_per_n
        return specific, force, energy


def _axis_angle_quat(axis: np.ndarray, angle_rad: float) -> np.ndarray:
    axis = axis / np.linalg.norm(axis)
    return np.concatenate([[math.cos(0.5 * angle_rad)], math.sin(0.5 * angle_rad) * axis])


def simulate_sphere(model: SphereModel, conditions: DropConditions) -> SphereDrop:
    """One drop of the sphere from ``gap_m`` above the plate with the conditions' impact speed,
    attitude (``impact_angle_deg`` about world y) and world angular velocity, on the grid
    :data:`OUTPUT_STEP_S`, until :data:`STOP_AFTER_SEPARATION_S` after the sphere has left the
    plate (as the solver's drop; free flight after it) or ``duration_s``."""
    model = model.validate()
    conditions = conditions.validate()
    dyn = _Dynamics(model)
    q0 = _axis_angle_quat(np.array([0.0, 1.0, 0.0]), math.radians(conditions.impact_angle_deg))
    rot0 = _quat_matrix(q0)
    x0 = np.array([0.0, 0.0, conditions.gap_m + model.radius_m]) - rot0 @ np.array(dyn.centre_b)
    w0 = np.asarray(conditions.angular_velocity_rad_per_s, dtype=float)
    y0 = np.concatenate(
        [x0, [0.0, 0.0, -conditions.speed_m_per_s], q0, rot0.T @ w0, [0.0, 0.0, 0.0, 0.0]]
    )

    def separation(t: float, y: np.ndarray) -> float:
        c_z = y[2] + _mul(_rotation(y[6:10]), dyn.centre_b)[2]
        return model.radius_m - (c_z - y[13])

    separation.terminal = True
    separation.direction = -1.0
    options = {"method": "DOP853", "rtol": 1e-9, "atol": 1e-12, "max_step": 5e-5}
    first = solve_ivp(dyn.rhs, (0.0, conditions.duration_s), y0, dense_output=True,
                      events=separation, **options)  # fmt: skip
    pieces = [first]
    t_end = conditions.duration_s
    if first.status == 1:
        t_sep = float(first.t_events[0][0])
        t_end = min(t_sep + STOP_AFTER_SEPARATION_S, conditions.duration_s)
        pieces.append(solve_ivp(dyn.rhs, (t_sep, max(t_end, t_sep + OUTPUT_STEP_S)),
                                first.y_events[0][0], dense_output=True, **options))  # fmt: skip
    for sol in pieces:
        if not sol.success:
            raise RuntimeError(f"independent generator: integration failed: {sol.message}")
    grid = np.arange(int(math.floor(t_end / OUTPUT_STEP_S)) + 1) * OUTPUT_STEP_S
    states = np.empty((grid.size, y0.size))
    inside = grid <= first.t[-1]
    states[inside] = first.sol(grid[inside]).T
    if len(pieces) > 1:
        states[~inside] = pieces[1].sol(grid[~inside]).T
    accel, force, energy = zip(*(dyn.outputs(y) for y in states), strict=True)
    omega = np.array([_quat_matrix(y[6:10]) @ y[10:13] for y in states])
    return SphereDrop(
        time_s=grid,
        accel_g=np.array(accel),
        position_m=states[:, 0:3].copy(),
        velocity_m_per_s=states[:, 3:6].copy(),
        angular_velocity_rad_per_s=omega,
        contact_force_n=np.array(force),
        energy_j=np.array(energy),
    )


def independent_dataset(
    hidden: str | None,
    values: dict[str, float | str] | None = None,
    *,
    tests: tuple[SyntheticTest, ...] = STANDARD_TESTS,
    **options: object,
) -> list[MeasuredTest]:
    """The tests of one independent data set with the effect ``hidden`` (None: noise only);
    ``values`` default to :data:`INDEPENDENT_EFFECTS` [hidden]; the ``options`` and the record
    layout are those of :func:`headform_lab.synthetic.recorded_dataset`."""

    def drop(
        params: HeadformParams, nominal: HeadformParams, conditions: DropConditions
    ) -> tuple[np.ndarray, np.ndarray]:
        result = simulate_sphere(sphere_from_params(params, nominal), conditions)
        return result.time_s, result.accel_g

    return recorded_dataset(hidden, values, INDEPENDENT_EFFECTS, drop, tests=tests, **options)


def write_independent_dataset(
    folder: Path | str,
    hidden: str | None,
    values: dict[str, float | str] | None = None,
    **kwargs: object,
) -> list[MeasuredTest]:
    """Write :func:`independent_dataset` to ``folder`` (CSV + JSON per test, and a README.md
    naming the generator and the hidden effect for the reader; the loop does not read it)."""
    tests = independent_dataset(hidden, values, **kwargs)
    folder = Path(folder)
    for test in tests:
        write_test(folder, test, overwrite=True)
    shown = values if values is not None else INDEPENDENT_EFFECTS.get(hidden or "", {})
    (folder / "README.md").write_text(
        "Independent data set (headform_lab.independent: a rigid sphere on a Hunt-Crossley "
        "contact with a sheared skin layer, not the FE solver), not a measurement.\n\n"
        f"Hidden effect: {hidden or 'none (noise only)'} {json.dumps(shown)}\n"
        f"Generator settings: {json.dumps(dict(kwargs), default=str)}\n",
        encoding="utf-8",
    )
    return tests
