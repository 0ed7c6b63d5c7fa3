"""The headform drop simulation: set-up, stepping, state, and the drop driver.

Conventions: world z up, plate top at ``z = plate_z_m`` (0 by default), the headform body frame
equals the world frame at release for a zero impact angle (its axis z points up and the skin is the
lower hemisphere of the body frame); a positive ``impact_angle_deg`` turns the headform axis from
+z towards +x (a rotation about world y). The accelerometer reports the specific force
(acceleration minus gravity) in the body frame, in units of standard gravity: zero in free fall,
+1 g on the z axis at rest on the plate, positive z during a vertical impact.
"""

from __future__ import annotations

import functools
import math
import time
from dataclasses import dataclass

import numpy as np

from headform import integrator as itg
from headform import law_series
from headform.contact import surface_points
from headform.element import (
    element_array,
    hourglass_stiffness,
    reference_quantities,
    skin_constants,
    with_hourglass_stiffness,
)
from headform.law_series import series_array
from headform.material import dilatational_wave_speed_m_per_s
from headform.mesh import SkinMesh, build_skin_mesh
from headform.params import (
    GRAVITY_M_PER_S2,
    DropConditions,
    HeadformParams,
    InvalidParameterError,
)
from headform.rigid import axis_angle_quaternion, shift_tensor

TIME_STEP_SAFETY = 0.75
"""Fraction of the element transit time L_e / c used as the step. Measured on the default mesh
with the kinematic wall: the least dissipative case (undamped, frictionless 950 mm drop, upright
and at 25 deg) is stable at 0.8 and inverts an element at 0.9; the damped drops (200 mm,
950 mm, 11.1 m/s) are stable at 1.0. 0.75 keeps a margin of 1.2 to the measured limit. (With
the penalty of earlier versions the limit was 0.675: its springs stiffened the contact nodes.
They are now in the step's estimate.)"""

HEX_FACES = np.array(
    [[0, 1, 2, 3], [4, 5, 6, 7], [0, 1, 5, 4], [1, 2, 6, 5], [2, 3, 7, 6], [3, 0, 4, 7]]
)


class SimulationError(RuntimeError):
    """The run cannot continue (inverted element or non-finite state)."""


def smallest_element_length_m(mesh: SkinMesh, vol0: np.ndarray) -> float:
    """The smallest element's length across its largest face: min over elements of V0 / A."""
    x = mesh.nodes_m[mesh.hexes[:, HEX_FACES]]
    diag = np.cross(x[..., 2, :] - x[..., 0, :], x[..., 3, :] - x[..., 1, :])
    area = 0.5 * np.linalg.norm(diag, axis=-1).max(axis=1)
    return float((vol0 / area).min())


def stable_time_step_s(
    params: HeadformParams,
    length_m: float,
    scale: float = 1.0,
    node_contact_omega2: float = 0.0,
) -> float:
    """Fixed explicit step: safety * 2 / omega_max, where omega_max^2 = (2 c / L_min)^2 (the
    element transit time L_min / c with the instantaneous modulus, ``length_m`` =
    :func:`smallest_element_length_m`) plus the largest k / m of a node's penalty or surface
    layer springs (``node_contact_omega2``, 0 for the kinematic wall; a layer's dampers are
    implicit and need nothing)."""
    c = dilatational_wave_speed_m_per_s(
        params.skin_c10_pa + 0.5 * (params.skin_relaxation_modulus_pa
                                    + params.skin_relaxation_modulus_2_pa
                                    + params.skin_relaxation_modulus_3_pa),
        params.skin_c01_pa,
        params.skin_bulk_modulus_pa, params.skin_density_kg_per_m3,
    )  # fmt: skip
    omega_max = math.sqrt((2.0 * c / length_m) ** 2 + node_contact_omega2)
    return TIME_STEP_SAFETY * 2.0 / omega_max * scale


def skin_discretisation(
    inner_radius_m: float,
    outer_radius_m: float,
    level: int,
    divisions: int | None = None,
    layers: int | None = None,
    side_rows: int | None = None,
    pole_grading: float = 0.0,
    turn_deg: float = 0.0,
) -> tuple[SkinMesh, np.ndarray, np.ndarray, np.ndarray]:
    """The skin mesh and its element reference quantities (Bbar, V0, hourglass moments hx),
    read-only (:func:`mesh_setup` caches them per geometry)."""
    mesh = build_skin_mesh(
        inner_radius_m, outer_radius_m, level, divisions, layers, side_rows, pole_grading,
        turn_deg,
    )
    arrays = (mesh.nodes_m, mesh.hexes, *reference_quantities(mesh.nodes_m, mesh.hexes))
    for a in arrays:
        a.flags.writeable = False
    return (mesh, *arrays[2:])


@dataclass(frozen=True)
class MeshSetup:
    """What a simulation's set-up derives from the skin's geometry alone."""

    mesh: SkinMesh
    bbar: np.ndarray
    vol0: np.ndarray
    length_m: float
    """:func:`smallest_element_length_m`."""
    elem: np.ndarray
    """The element array at rest with no hourglass stiffness (:func:`element_array`)."""
    surface: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]
    """The outer faces' contact points (:func:`headform.contact.surface_points`; writeable,
    as the kernels are compiled for, and never written)."""


@functools.lru_cache(maxsize=16)
def mesh_setup(
    inner_radius_m: float,
    outer_radius_m: float,
    level: int,
    divisions: int | None = None,
    layers: int | None = None,
    side_rows: int | None = None,
    pole_grading: float = 0.0,
    turn_deg: float = 0.0,
) -> MeshSetup:
    """The geometry-only part of a simulation's set-up, cached per geometry (a drop's set-up
    took 7 ms, 4.5 of them for these)."""
    mesh, bbar, vol0, hx = skin_discretisation(
        inner_radius_m, outer_radius_m, level, divisions, layers, side_rows, pole_grading,
        turn_deg,
    )
    outer = mesh.outer_nodes
    surface = surface_points(mesh.nodes_m[outer], mesh.quads, outer, outer_radius_m)
    elem = element_array(bbar, hx, vol0, np.zeros_like(vol0))
    elem.flags.writeable = False
    return MeshSetup(mesh, bbar, vol0, smallest_element_length_m(mesh, vol0), elem, surface)


@dataclass(frozen=True)
class RigidBodyProperties:
    mass_kg: float
    cg_body_m: np.ndarray
    inertia_body_kg_m2: np.ndarray


def core_properties(
    params: HeadformParams, nodes_m: np.ndarray, free_mass_kg: np.ndarray, free: np.ndarray
) -> RigidBodyProperties:
    """Mass, CG and inertia the rigid core (with the bonded inner nodes) must have so that the
    whole headform has the requested total mass, CG offset and principal inertia."""
    m_total = params.mass_kg
    m_free = float(free_mass_kg.sum())
    m_rb = m_total - m_free
    if m_rb <= 0.1 * m_total:
        raise InvalidParameterError(
            "mass_kg", m_total, f"> {m_free / 0.9:.3f} kg (the skin alone weighs {m_free:.3f} kg)"
        )
    cg = np.asarray(params.cg_offset_m, dtype=float)
    xf = nodes_m[free]
    cg_rb = (m_total * cg - free_mass_kg @ xf) / m_rb
    inertia = np.diag(params.inertia_kg_m2).astype(float)
    d = xf - cg
    # sum of m (|d|^2 I - d d^T) over the free skin nodes
    skin = float(free_mass_kg @ np.einsum("ni,ni->n", d, d)) * np.eye(3) - np.einsum(
        "n,ni,nj->ij", free_mass_kg, d, d
    )
    core = inertia - skin - m_rb * shift_tensor(cg_rb - cg)
    if np.linalg.eigvalsh(core).min() <= 0.0:
        raise InvalidParameterError(
            "inertia_kg_m2",
            params.inertia_kg_m2,
            "moments large enough to contain the skin's own inertia "
            f"(skin alone: {np.diag(skin).round(5).tolist()} kg m^2 about the CG)",
        )
    return RigidBodyProperties(m_rb, cg_rb, core)


@dataclass
class DropResult:
    """Time histories (samples on the solver's step) and the drop's metrics."""

    time_s: np.ndarray
    accel_body_g: np.ndarray
    accel_filtered_g: np.ndarray
    ar_g: np.ndarray
    contact_force_n: np.ndarray
    history: np.ndarray
    peak_g: float
    hic15: float
    hic36: float
    pulse_ms: float
    rebound_m_per_s: float
    energy_error: float
    hourglass_ratio: float
    """Peak hourglass energy over peak internal (strain) energy."""
    wall_s: float
    n_elements: int
    n_nodes: int
    dt_s: float

    def summary(self) -> dict[str, float | int]:
        """The scalar metrics as a JSON-ready dict."""
        keys = (
            "peak_g", "hic15", "hic36", "pulse_ms", "rebound_m_per_s", "energy_error",
            "hourglass_ratio", "wall_s", "n_elements", "n_nodes", "dt_s",
        )  # fmt: skip
        return {k: getattr(self, k) for k in keys}


class Simulation:
    """One headform drop: all solver arrays, advanced in fixed explicit steps."""

    def __init__(
        self,
        params: HeadformParams,
        conditions: DropConditions | None = None,
        time_step_scale: float = 1.0,
    ) -> None:
        self.params = params.validate()
        self.conditions = (conditions or DropConditions()).validate()
        if not 0.05 <= time_step_scale <= 1.0:
            raise InvalidParameterError("time_step_scale", time_step_scale, "[0.05, 1]")
        p = self.params
        core_r = 0.5 * p.core_diameter_m
        divisions, layers = p.mesh_divisions or None, p.mesh_layers or None
        geometry = mesh_setup(
            core_r, 0.5 * p.diameter_m, p.mesh_level, divisions, layers,
            p.mesh_side_rows or None, p.mesh_pole_grading, p.mesh_turn_deg,
        )  # fmt: skip
        mesh, bbar, vol0 = geometry.mesh, geometry.bbar, geometry.vol0
        self.mesh = mesh
        mass = np.zeros(mesh.n_nodes)
        np.add.at(mass, mesh.hexes.ravel(), np.repeat(p.skin_density_kg_per_m3 * vol0 / 8.0, 8))

        # contact: the kinematic rigid wall at the outer nodes (factor 0, the default), or at
        # the 2 x 2 points of every outer face a surface layer (its stiffness and damping per
        # area) or a penalty per unit area of a skin column of half the skin thickness (one
        # layer of the seed's mesh), the same at every mesh level
        shear = p.skin_shear_modulus_pa
        outer = mesh.outer_nodes
        k_per_area = p.surface_layer_stiffness_pa_per_m
        if p.contact_stiffness_factor > 0.0:
            layer_h = 0.5 * (0.5 * p.diameter_m - core_r)
            k_per_area = p.contact_stiffness_factor * (
                p.skin_bulk_modulus_pa + 4.0 / 3.0 * shear
            ) / layer_h
        points = k_per_area > 0.0
        pt_nodes, pt_weights, pt_offset, areas = (a if points else a[:0] for a in geometry.surface)
        k_contact = k_per_area * areas
        node_k = np.zeros(mesh.n_nodes)
        np.add.at(node_k, pt_nodes.ravel(), (pt_weights * k_contact[:, None]).ravel())
        self.dt_s = stable_time_step_s(
            p, geometry.length_m, time_step_scale, float((node_k / mass).max())
        )
        damped_layer = p.surface_layer_damping_pa_s_per_m > 0.0
        layer_tau = p.surface_layer_damping_pa_s_per_m / k_per_area if damped_layer else 0.0
        k_max = 0.25 * p.support_mass_kg / self.dt_s**2
        if p.support_stiffness_n_per_m > k_max:
            raise InvalidParameterError(
                "support_stiffness_n_per_m",
                p.support_stiffness_n_per_m,
                f"<= {k_max:.4g} N/m for a {p.support_mass_kg} kg plate at this time step "
                "(support period >= 12 steps)",
            )
        # inner nodes: bonded to the core, or (unbonded) resting on it with the rim held
        inner = mesh.inner_nodes.astype(np.int64)
        rim = inner[mesh.nodes_m[inner] @ -mesh.pole_axis > -1e-9 * core_r]
        slaved = inner if p.skin_bonded else rim
        skin_nodes = inner[:0] if p.skin_bonded else np.setdiff1d(inner, rim)
        free = np.setdiff1d(np.arange(mesh.n_nodes, dtype=np.int64), slaved)
        rb = core_properties(p, mesh.nodes_m, mass[free], free)
        self.skin_mass_kg = float(mass.sum())
        self.core = rb

        # initial attitude, placement and velocities
        cond = self.conditions
        q0 = axis_angle_quaternion(np.array([0.0, 1.0, 0.0]), math.radians(cond.impact_angle_deg))
        rot0 = _quat_matrix(q0)
        rel = (mesh.nodes_m - rb.cg_body_m) @ rot0.T
        lowest = rel[mesh.outer_nodes, 2].min()
        rb_pos = np.array([0.0, 0.0, cond.gap_m - lowest])
        x = rb_pos + rel
        v_lin = np.array([0.0, 0.0, -cond.speed_m_per_s])
        omega0 = np.asarray(cond.angular_velocity_rad_per_s, dtype=float)
        v = v_lin + np.cross(omega0, rel)
        inertia_world = rot0 @ rb.inertia_body_kg_m2 @ rot0.T

        self._a = {
            "x": np.ascontiguousarray(x),
            "v": np.ascontiguousarray(v),
            "f": np.zeros_like(x),
            "f_tan": np.zeros((pt_nodes.shape[0], 2)),
            "node_layer": np.zeros((mesh.n_nodes if damped_layer else 0, 2)),
            "elem": with_hourglass_stiffness(
                geometry.elem,
                hourglass_stiffness(bbar, vol0, shear, p.hourglass_coefficient),
                p.skin_mullins_preconditioning_pa,
            ),
            "series": series_array(mesh.n_elements, law_series.is_active(p)),
            "rb_pos": rb_pos,
            "rb_vel": v_lin.copy(),
            "rb_q": q0,
            "rb_mom": inertia_world @ omega0,
            "acc": np.zeros(itg.N_ACC),
            "hist": np.zeros((0, itg.N_HIST)),
        }
        self._a["acc"][itg.A_FIRST] = 1.0
        self._a["acc"][itg.A_JMIN] = 1.0
        self._const = {
            "mass": mass,
            "free": free,
            "slaved": slaved,
            "slaved_r": np.ascontiguousarray(mesh.nodes_m[slaved] - rb.cg_body_m),
            "pt_nodes": pt_nodes,
            "pt_weights": pt_weights,
            "pt_offset": pt_offset,
            "k_contact": k_contact,
            "wall_nodes": np.asarray(outer[:0] if points else outer, dtype=np.int64),
            "conn": mesh.hexes,
            "rb_inv_inertia": np.linalg.inv(rb.inertia_body_kg_m2),
            "rb_param": np.array(
                [
                    rb.mass_kg,
                    GRAVITY_M_PER_S2,
                    self.dt_s,
                    p.support_stiffness_n_per_m,
                    p.support_damping_n_s_per_m,
                    p.support_mass_kg,
                    core_r,
                    p.skin_core_friction_coefficient,
                ]
            ),  # fmt: skip
            "accel_r": np.asarray(p.accel_offset_m, dtype=float) - rb.cg_body_m,
            "centre_r": -rb.cg_body_m,
            "skin_nodes": skin_nodes,
        }
        # the kernel's named structures: views of the arrays above, updated in place (set_state
        # copies into them), built once
        a, c = self._a, self._const
        self._contact = itg.ContactArrays(
            c["pt_nodes"], c["pt_weights"], c["pt_offset"], c["k_contact"], a["f_tan"],
            c["wall_nodes"], a["node_layer"], float(p.friction_coefficient), float(layer_tau),
        )  # fmt: skip
        self._nodes = itg.NodeArrays(
            a["x"], a["v"], a["f"], c["mass"], c["free"], c["slaved"], c["slaved_r"]
        )
        self._skin = itg.SkinArrays(c["conn"], a["elem"], a["series"], skin_constants(p, self.dt_s))
        self._core = itg.CoreArrays(
            a["rb_pos"], a["rb_vel"], a["rb_q"], a["rb_mom"], c["rb_inv_inertia"],
            c["rb_param"], c["accel_r"], c["centre_r"], c["skin_nodes"],
        )  # fmt: skip
        self._scratch = itg.Scratch(
            np.zeros((3, 3)), np.zeros(3), np.zeros(4), np.zeros(9), np.zeros(6)
        )
        self.n_samples = 0
        self._reserve(int(math.ceil(cond.duration_s / self.dt_s)) + 2)

    # ------------------------------------------------------------------ stepping
    def _reserve(self, n: int) -> None:
        hist = self._a["hist"]
        if hist.shape[0] >= n:
            return
        grown = np.zeros((max(n, 2 * hist.shape[0]), itg.N_HIST))
        grown[: hist.shape[0]] = hist
        self._a["hist"] = grown

    def step(
        self, n: int, plate_z_m: float = 0.0, plate_vz_m_per_s: float = 0.0,
        t_ref_s: float | None = None,
    ) -> int:  # fmt: skip
        """Take ``n`` steps; the plate top moves as ``plate_z_m + plate_vz (t - t_ref)``
        (``t_ref`` defaults to the time of the latest sample). Returns the steps taken."""
        if n <= 0:
            return 0
        if not (math.isfinite(plate_z_m) and math.isfinite(plate_vz_m_per_s)):
            raise InvalidParameterError(
                "plate_z_m/plate_vz_m_per_s", (plate_z_m, plate_vz_m_per_s), "finite numbers"
            )
        t_ref = self.time_s if t_ref_s is None else t_ref_s
        self._reserve(self.n_samples + n)
        a = self._a
        done = itg.run_steps(
            n, self.n_samples, plate_z_m, plate_vz_m_per_s, t_ref,
            self._nodes, self._skin, self._contact, self._core, a["acc"], a["hist"],
            self._scratch,
        )  # fmt: skip
        self.n_samples += done
        status = a["acc"][itg.A_STATUS]
        if status == 1.0:
            raise SimulationError(
                f"an element inverted at t = {self.n_samples * self.dt_s:.6f} s "
                f"(smallest J = {a['acc'][itg.A_JMIN]:.3g}); the skin is too soft for this impact"
            )
        if status == 2.0:
            raise SimulationError(f"non-finite state at t = {self.time_s:.6f} s")
        return done

    def advance_to(self, t_s: float, plate_z_m: float = 0.0, plate_vz_m_per_s: float = 0.0) -> int:
        """Step until the latest sample is the last grid time ``k dt <= t_s``; returns steps.

        The plate inputs hold at the current time and extrapolate linearly with the velocity.
        """
        if not math.isfinite(t_s):
            raise InvalidParameterError("t_s", t_s, "a finite time")
        target = int(math.floor(t_s / self.dt_s + 1e-9)) + 1
        return self.step(target - self.n_samples, plate_z_m, plate_vz_m_per_s)

    # ------------------------------------------------------------------ outputs
    @property
    def time_s(self) -> float:
        """Time of the latest sample (0 before the first step)."""
        return max(self.n_samples - 1, 0) * self.dt_s

    def _last(self, col: int | slice) -> np.ndarray | float:
        if self.n_samples == 0:
            return 0.0 if isinstance(col, int) else np.zeros(col.stop - col.start)
        return self._a["hist"][self.n_samples - 1, col]

    @property
    def history(self) -> np.ndarray:
        """(n_samples, N_HIST) view of the recorded samples (columns: ``integrator.H_*``)."""
        return self._a["hist"][: self.n_samples]

    @property
    def accel_body_g(self) -> np.ndarray:
        return np.array(self._last(slice(itg.H_AX, itg.H_AZ + 1)), dtype=float)

    @property
    def ar_g(self) -> float:
        return float(np.linalg.norm(self.accel_body_g))

    @property
    def contact_force_n(self) -> float:
        return float(self._last(itg.H_FN))

    @property
    def contact_force_vec_n(self) -> np.ndarray:
        """Force on the plate (world): the reaction of the contact force on the headform."""
        return -np.array([self._last(itg.H_FX), self._last(itg.H_FY), self._last(itg.H_FN)])

    @property
    def core_position_m(self) -> np.ndarray:
        return np.array(self._last(slice(itg.H_PX, itg.H_PZ + 1)), dtype=float)

    @property
    def core_velocity_m_per_s(self) -> np.ndarray:
        return np.array(self._last(slice(itg.H_VX, itg.H_VZ + 1)), dtype=float)

    @property
    def support_deflection_m(self) -> float:
        """Downward-positive deflection of a compliant plate support (0 for a rigid one)."""
        return -float(self._last(itg.H_SUPPORT_Z))

    @property
    def n_elements(self) -> int:
        return self.mesh.n_elements

    @property
    def n_nodes(self) -> int:
        return self.mesh.n_nodes

    def energy(self) -> dict[str, float]:
        """Energy terms at the latest sample and the relative balance error so far."""
        h = self.history
        if h.shape[0] == 0:
            return dict.fromkeys(
                ("kinetic_j", "internal_j", "hourglass_j", "contact_j",
                 "damping_dissipated_j", "friction_dissipated_j", "external_work_j", "error"),
                0.0,
            )  # fmt: skip
        last = h[-1]
        return {
            "kinetic_j": float(last[itg.H_KIN]),
            "internal_j": float(last[itg.H_INT]),
            "hourglass_j": float(last[itg.H_HG]),
            "contact_j": float(last[itg.H_CONT]),
            "damping_dissipated_j": float(last[itg.H_VISC]),
            "friction_dissipated_j": float(last[itg.H_FRIC]),
            "external_work_j": float(last[itg.H_EXT] - h[0, itg.H_EXT]),
            "error": self.energy_error,
        }

    @property
    def energy_error(self) -> float:
        """max |balance residual| / initial kinetic energy (or 1 J if at rest)."""
        h = self.history
        if h.shape[0] == 0:
            return 0.0
        ref = max(float(h[0, itg.H_KIN]), 1.0)
        return float(np.abs(h[:, itg.H_RESID]).max() / ref)

    # ------------------------------------------------------------------ state
    def get_state(self) -> dict[str, np.ndarray | float | int]:
        """Deep copy of every mutable array and counter (exact restore with set_state)."""
        state: dict[str, np.ndarray | float | int] = {
            k: v.copy() for k, v in self._a.items() if k != "hist"
        }
        state["hist"] = self.history.copy()
        state["n_samples"] = self.n_samples
        return state

    def set_state(self, state: dict[str, np.ndarray | float | int]) -> None:
        for k, v in self._a.items():
            if k == "hist":
                continue
            if state[k].shape != v.shape:
                raise ValueError(
                    f"state array {k!r} has shape {state[k].shape}, expected {v.shape}"
                )
            v[...] = state[k]
        n = int(state["n_samples"])
        self._reserve(n + 1)
        self._a["hist"][:n] = state["hist"]
        self._a["hist"][n:] = 0.0
        self.n_samples = n


def _quat_matrix(q: np.ndarray) -> np.ndarray:
    w, x, y, z = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def simulate_drop(
    params: HeadformParams,
    conditions: DropConditions | None = None,
    time_step_scale: float = 1.0,
    stop_after_separation_s: float | None = 0.5e-3,
) -> DropResult:
    """Run one drop onto the fixed plate and compute its metrics (CFC 1000 per SAE J211).

    The run stops ``stop_after_separation_s`` after the skin has left the plate (or at
    ``conditions.duration_s``).
    """
    from headform.metrics import impact_metrics

    t0 = time.perf_counter()
    sim = Simulation(params, conditions, time_step_scale)
    cond = sim.conditions
    n_total = int(math.ceil(cond.duration_s / sim.dt_s))
    chunk = max(1, int(round(2e-4 / sim.dt_s)))
    touched = False
    separated_at = None
    while sim.n_samples < n_total:
        sim.step(min(chunk, n_total - sim.n_samples))
        fn = sim.history[-chunk:, itg.H_FN]
        if fn.max() > 0.0:
            touched = True
        rising = sim.core_velocity_m_per_s[2] > 0.0
        if touched and separated_at is None and sim.contact_force_n == 0.0 and rising:
            separated_at = sim.time_s
        if (
            stop_after_separation_s is not None
            and separated_at is not None
            and sim.time_s - separated_at >= stop_after_separation_s
        ):
            break
    wall = time.perf_counter() - t0
    h = sim.history
    t = h[:, itg.H_TIME]
    acc = h[:, itg.H_AX : itg.H_AZ + 1]
    scored = impact_metrics(t, acc)
    fn = h[:, itg.H_FN]
    contact = np.nonzero(fn > 0.0)[0]
    if contact.size:
        pulse_ms = (contact[-1] - contact[0] + 1) * sim.dt_s * 1e3
        after = min(contact[-1] + 1, h.shape[0] - 1)
        rebound = float(h[after, itg.H_VZ])
    else:
        pulse_ms, rebound = 0.0, float(h[-1, itg.H_VZ])
    hg_ratio = float(h[:, itg.H_HG].max() / max(h[:, itg.H_INT].max(), 1e-30))
    return DropResult(
        time_s=t.copy(),
        accel_body_g=acc.copy(),
        accel_filtered_g=scored.accel_filtered_g,
        ar_g=scored.ar_g,
        contact_force_n=fn.copy(),
        history=h.copy(),
        peak_g=scored.peak_g,
        hic15=scored.hic15,
        hic36=scored.hic36,
        pulse_ms=float(pulse_ms),
        rebound_m_per_s=rebound,
        energy_error=sim.energy_error,
        hourglass_ratio=hg_ratio,
        wall_s=wall,
        n_elements=sim.n_elements,
        n_nodes=sim.n_nodes,
        dt_s=sim.dt_s,
    )
