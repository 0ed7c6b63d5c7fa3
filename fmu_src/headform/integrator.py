"""Explicit central-difference (leapfrog) integrator of skin + rigid core + contact.

One call advances ``n_steps`` fixed steps. Step k evaluates all forces at the positions of time
``t_k`` (velocities at ``t_k - dt/2`` for friction), records sample k, then kicks the
velocities to ``t_k + dt/2`` and drifts the positions to ``t_{k+1}``. The very first step kicks by
``dt/2`` only (velocities start at ``t_0``). Inner skin nodes are slaved to the rigid core: their
positions follow the core, their forces become the core's force and torque (an unbonded skin's
only at the rim; its other inner nodes are free and rest on the core through
:func:`headform.contact.core_contact`, whose reaction the core takes). The
core's attitude is a unit quaternion advanced with the mid-step angular velocity
``omega = R I^-1 R^T L`` of the world angular momentum ``L`` (|L| exactly conserved without
torque).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba as nb
import numpy as np

from headform.contact import core_contact, layer_dampers, plane_contact, rigid_wall
from headform.element import SkinConstants, element_forces
from headform.params import G_UNIT_M_PER_S2
from headform.rigid import quat_rotate_by, quat_to_matrix, rotate, rotate_back, world_omega

# columns of the history array
H_TIME, H_AX, H_AY, H_AZ, H_FN, H_FX, H_FY, H_RESID = 0, 1, 2, 3, 4, 5, 6, 7
H_PX, H_PY, H_PZ, H_VX, H_VY, H_VZ = 8, 9, 10, 11, 12, 13
H_KIN, H_INT, H_HG, H_CONT, H_VISC, H_FRIC, H_EXT = 14, 15, 16, 17, 18, 19, 20
H_WX, H_WY, H_WZ = 21, 22, 23
H_SUPPORT_Z = 24
N_HIST = 25

# slots of the accumulator array
A_VISC, A_FRIC, A_PLATE, A_FIRST, A_E0, A_JMIN, A_STATUS = 0, 1, 2, 3, 4, 5, 6
A_SUP_U, A_SUP_V, A_SUP_DISS = 7, 8, 9
A_FN_PREV, A_ZP_PREV = 10, 11
A_CONTACT_DISS, A_WALL_P_PREV = 12, 13  # energy lost at the wall's landings or in a layer
A_CORE_P_PREV = 14  # an unbonded skin's loss on the core at the previous step (W)
N_ACC = 15

# slots of the rigid-body parameter array
R_MASS, R_GRAV, R_DT, R_SUP_K, R_SUP_C, R_SUP_M = 0, 1, 2, 3, 4, 5
R_CORE_RADIUS, R_CORE_MU = 6, 7  # the core's sphere, an unbonded skin's friction on it


class NodeArrays(NamedTuple):
    """The skin's nodes: positions, velocities and forces (n, 3; the forces are the kernel's
    work array), lumped masses (n,), the free nodes' ids, the slaved inner nodes' ids and their
    offsets from the core's CG in the body frame (n_slaved, 3)."""

    x: np.ndarray
    v: np.ndarray
    f: np.ndarray
    mass: np.ndarray
    free: np.ndarray
    slaved: np.ndarray
    slaved_r: np.ndarray


class SkinArrays(NamedTuple):
    """The skin's elements: the hexes' node ids (ne, 8), the element array
    (:func:`headform.element.element_array`, with the laws' state), the Prony series' array
    (empty without one) and the law's constants (:class:`headform.element.SkinConstants`)."""

    conn: np.ndarray
    elem: np.ndarray
    series_state: np.ndarray
    constants: SkinConstants


class ContactArrays(NamedTuple):
    """The contact with the plate (:mod:`headform.contact`): the outer faces' points of a
    penalty or surface layer (nodes, weights, outward offsets, stiffnesses N/m, tangential
    springs N), the kinematic wall's nodes, and a damped layer's per-node damping and force (one
    of the points and the wall is empty; ``node_layer`` is empty without a damped layer); the
    Coulomb friction coefficient of skin on plate and a surface layer's damping time c_s / k_s
    (s; 0 without damping)."""

    pt_nodes: np.ndarray
    pt_weights: np.ndarray
    pt_offset: np.ndarray
    k_contact: np.ndarray
    f_tan: np.ndarray
    wall_nodes: np.ndarray
    node_layer: np.ndarray
    friction_coefficient: float
    layer_damping_time_s: float


class CoreArrays(NamedTuple):
    """The rigid core: position of the CG, velocity, attitude quaternion, world angular
    momentum, the body inertia's inverse, ``param`` (mass, g, dt, support k, c, mass, the
    core's radius, an unbonded skin's friction coefficient on it), the accelerometer's and the
    sphere centre's offsets from the CG (body frame), and an unbonded skin's inner nodes that
    rest on the core (:func:`headform.contact.core_contact`; empty for a bonded skin)."""

    pos: np.ndarray
    vel: np.ndarray
    q: np.ndarray
    mom: np.ndarray
    inv_inertia: np.ndarray
    param: np.ndarray
    accel_r: np.ndarray
    centre_r: np.ndarray
    skin_nodes: np.ndarray


class Scratch(NamedTuple):
    """Work arrays of one step: a rotation matrix, a vector, a quaternion, and the core
    contact's (the sphere's predicted centre, its velocity, the core's angular velocity, 3
    each; the reaction's force and torque)."""

    rot: np.ndarray
    vec: np.ndarray
    q: np.ndarray
    core: np.ndarray
    reaction: np.ndarray


@nb.njit(cache=True)
def run_steps(
    n_steps: int,
    k0: int,
    plate_z_ref: float,
    plate_vz: float,
    t_ref: float,
    nodes: NodeArrays,
    skin: SkinArrays,
    contact: ContactArrays,
    core: CoreArrays,
    acc: np.ndarray,
    hist: np.ndarray,
    scratch: Scratch,
) -> int:
    """Advance ``n_steps``; write samples ``k0 .. k0 + n_steps - 1`` of ``hist``.

    ``nodes`` are the skin's nodes (:class:`NodeArrays`), ``skin`` its elements, their state
    and the law's constants (:class:`SkinArrays`).
    ``contact`` is the penalty or surface layer of its points or the kinematic rigid wall of its
    nodes (:class:`ContactArrays`), ``core`` the rigid core (:class:`CoreArrays`).
    Returns the
    number of steps done (fewer if an element inverted or a value became non-finite, with
    ``acc[A_STATUS]`` set to 1 or 2).
    """
    x, v, f, mass, free, slaved, slaved_r = nodes
    conn, elem, series_state, constants = skin
    pt_nodes, pt_weights, pt_offset, k_contact, f_tan, wall_nodes, node_layer, mu, layer_tau = (
        contact
    )
    rb_pos, rb_vel, rb_q, rb_mom, rb_inv_inertia, rb_param, accel_r, centre_r, skin_nodes = core
    scratch_rot, scratch_vec, scratch_q, scratch_core, reaction = scratch
    unbonded = skin_nodes.shape[0] > 0
    core_radius = rb_param[R_CORE_RADIUS]
    core_mu = rb_param[R_CORE_MU]
    m_rb = rb_param[R_MASS]
    g0 = rb_param[R_GRAV]
    dt = rb_param[R_DT]
    sup_k = rb_param[R_SUP_K]
    sup_c = rb_param[R_SUP_C]
    sup_m = rb_param[R_SUP_M]
    rot = scratch_rot
    omega = scratch_vec
    for step in range(n_steps):
        k = k0 + step
        t = k * dt
        # plate top: the prescribed motion plus, on a compliant support, its deflection
        z_presc = plate_z_ref + plate_vz * (t - t_ref)
        plate_z = z_presc + acc[A_SUP_U]
        first = acc[A_FIRST] > 0.5
        quat_to_matrix(rb_q, rot)
        # slaved inner nodes follow the core (their velocities are the core's, never needed)
        for i in range(slaved.shape[0]):
            n = slaved[i]
            r0, r1, r2 = rotate(rot, slaved_r[i, 0], slaved_r[i, 1], slaved_r[i, 2])
            x[n, 0] = rb_pos[0] + r0
            x[n, 1] = rb_pos[1] + r1
            x[n, 2] = rb_pos[2] + r2
        f[:, :] = 0.0
        w_el, e_hg, w_visc, j_min = element_forces(x, conn, elem, constants, series_state, f)
        if j_min < acc[A_JMIN]:
            acc[A_JMIN] = j_min
        if not j_min > 0.0:
            acc[A_STATUS] = 1.0
            return step
        fn, fx, fy, e_cont, d_fric = plane_contact(
            x, v, pt_nodes, pt_weights, pt_offset, k_contact, mu, plate_z, dt, f_tan, f,
            layer_tau, node_layer,
        )
        half = 0.0 if first else 0.5 * dt
        kick = 0.5 * dt if first else dt
        p_normal = p_tan = p_slip = 0.0
        if node_layer.shape[0] > 0:
            f_damp, p_damp = layer_dampers(
                v, f, mass, node_layer, plate_vz + acc[A_SUP_V], g0, kick, half
            )
            fn += f_damp
            acc[A_CONTACT_DISS] += p_damp * dt
        if wall_nodes.shape[0] > 0:
            # the plane at t_{k+1} without the contact force (a supported plate then recoils)
            z_free = plate_z_ref + plate_vz * (t + dt - t_ref)
            plate_mass = np.inf
            if sup_k > 0.0:
                a_free = (-sup_k * acc[A_SUP_U] - sup_c * acc[A_SUP_V]) / sup_m
                z_free += acc[A_SUP_U] + dt * (acc[A_SUP_V] + kick * a_free)
                plate_mass = sup_m
            fn, fx, fy, _, p_normal, p_tan, p_slip = rigid_wall(
                x, v, f, mass, wall_nodes, mu, g0, dt, kick, half, z_free, plate_mass
            )
            d_fric = p_slip * dt
        p_core_nodes = 0.0
        if unbonded:
            # the core's sphere at t + dt without the reaction (velocities at t - dt/2)
            centre_pred = scratch_core[0:3]
            v_centre = scratch_core[3:6]
            w_half = scratch_core[6:9]
            world_omega(rot, rb_inv_inertia, rb_mom, w_half)
            rc0, rc1, rc2 = rotate(rot, centre_r[0], centre_r[1], centre_r[2])
            v_centre[0] = rb_vel[0] + w_half[1] * rc2 - w_half[2] * rc1
            v_centre[1] = rb_vel[1] + w_half[2] * rc0 - w_half[0] * rc2
            v_centre[2] = rb_vel[2] + w_half[0] * rc1 - w_half[1] * rc0
            centre_pred[0] = rb_pos[0] + rc0 + dt * v_centre[0]
            centre_pred[1] = rb_pos[1] + rc1 + dt * v_centre[1]
            centre_pred[2] = rb_pos[2] + rc2 + dt * v_centre[2]
            p_core_nodes = core_contact(
                x, v, f, mass, skin_nodes, centre_pred, v_centre, w_half, rb_pos,
                core_radius, core_mu, g0, dt, kick, half, reaction,
            )  # fmt: skip
        # compliant support: plate mass on a spring-damper, pushed down by the contact force;
        # its acceleration and velocity at t
        sup_a = 0.0
        sup_v = 0.0
        if sup_k > 0.0:
            sup_a = (-sup_k * acc[A_SUP_U] - sup_c * acc[A_SUP_V] - fn) / sup_m
            sup_v = acc[A_SUP_V] + half * sup_a
        if wall_nodes.shape[0] > 0:
            # energy lost by the landing nodes: minus the work of the wall force on them, less
            # the work the moving plate does (its prescribed motion's, counted in A_PLATE, and
            # a supported plate's recoil at t, which the support's energy holds) and the slip's,
            # trapezoidal
            p_loss = fn * (plate_vz + sup_v) - p_normal - p_tan - p_slip
            if first:
                acc[A_WALL_P_PREV] = p_loss
            acc[A_CONTACT_DISS] += 0.5 * (acc[A_WALL_P_PREV] + p_loss) * dt
            acc[A_WALL_P_PREV] = p_loss
        # rigid body: force and torque of the slaved nodes, plus gravity
        fr0 = 0.0
        fr1 = 0.0
        fr2 = -m_rb * g0
        tq0 = 0.0
        tq1 = 0.0
        tq2 = 0.0
        for i in range(slaved.shape[0]):
            n = slaved[i]
            r0 = x[n, 0] - rb_pos[0]
            r1 = x[n, 1] - rb_pos[1]
            r2 = x[n, 2] - rb_pos[2]
            fr0 += f[n, 0]
            fr1 += f[n, 1]
            fr2 += f[n, 2]
            tq0 += r1 * f[n, 2] - r2 * f[n, 1]
            tq1 += r2 * f[n, 0] - r0 * f[n, 2]
            tq2 += r0 * f[n, 1] - r1 * f[n, 0]
        if unbonded:
            fr0 += reaction[0]
            fr1 += reaction[1]
            fr2 += reaction[2]
            tq0 += reaction[3]
            tq1 += reaction[4]
            tq2 += reaction[5]
        # state at t_k: velocities and angular momentum
        a0 = fr0 / m_rb
        a1 = fr1 / m_rb
        a2 = fr2 / m_rb
        vc0 = rb_vel[0] + half * a0
        vc1 = rb_vel[1] + half * a1
        vc2 = rb_vel[2] + half * a2
        lk0 = rb_mom[0] + half * tq0
        lk1 = rb_mom[1] + half * tq1
        lk2 = rb_mom[2] + half * tq2
        scratch_q[0] = lk0
        scratch_q[1] = lk1
        scratch_q[2] = lk2
        world_omega(rot, rb_inv_inertia, scratch_q[:3], omega)
        w0 = omega[0]
        w1 = omega[1]
        w2 = omega[2]
        # angular acceleration alpha = I_w^-1 (tau - omega x L)
        c0 = tq0 - (w1 * lk2 - w2 * lk1)
        c1 = tq1 - (w2 * lk0 - w0 * lk2)
        c2 = tq2 - (w0 * lk1 - w1 * lk0)
        scratch_q[0] = c0
        scratch_q[1] = c1
        scratch_q[2] = c2
        world_omega(rot, rb_inv_inertia, scratch_q[:3], omega)
        al0 = omega[0]
        al1 = omega[1]
        al2 = omega[2]
        if unbonded:
            # energy the core contact dissipates: minus the power of its forces on the nodes
            # and of its reaction on the core at t, trapezoidal
            p_loss = -(p_core_nodes + reaction[0] * vc0 + reaction[1] * vc1 + reaction[2] * vc2
                       + reaction[3] * w0 + reaction[4] * w1 + reaction[5] * w2)  # fmt: skip
            if first:
                acc[A_CORE_P_PREV] = p_loss
            acc[A_CONTACT_DISS] += 0.5 * (acc[A_CORE_P_PREV] + p_loss) * dt
            acc[A_CORE_P_PREV] = p_loss
        # accelerometer: specific force a_P - g at the body point accel_r (from the core CG)
        ra0, ra1, ra2 = rotate(rot, accel_r[0], accel_r[1], accel_r[2])
        u0 = w1 * ra2 - w2 * ra1
        u1 = w2 * ra0 - w0 * ra2
        u2 = w0 * ra1 - w1 * ra0
        ap0 = a0 + (al1 * ra2 - al2 * ra1) + (w1 * u2 - w2 * u1)
        ap1 = a1 + (al2 * ra0 - al0 * ra2) + (w2 * u0 - w0 * u2)
        ap2 = a2 + (al0 * ra1 - al1 * ra0) + (w0 * u1 - w1 * u0) + g0
        inv_g = 1.0 / G_UNIT_M_PER_S2
        hist[k, H_TIME] = t
        b0, b1, b2 = rotate_back(rot, ap0, ap1, ap2)
        hist[k, H_AX] = b0 * inv_g
        hist[k, H_AY] = b1 * inv_g
        hist[k, H_AZ] = b2 * inv_g
        hist[k, H_FN] = fn
        hist[k, H_FX] = fx
        hist[k, H_FY] = fy
        # sphere centre position and velocity
        rc0, rc1, rc2 = rotate(rot, centre_r[0], centre_r[1], centre_r[2])
        hist[k, H_PX] = rb_pos[0] + rc0
        hist[k, H_PY] = rb_pos[1] + rc1
        hist[k, H_PZ] = rb_pos[2] + rc2
        hist[k, H_VX] = vc0 + w1 * rc2 - w2 * rc1
        hist[k, H_VY] = vc1 + w2 * rc0 - w0 * rc2
        hist[k, H_VZ] = vc2 + w0 * rc1 - w1 * rc0
        hist[k, H_WX] = w0
        hist[k, H_WY] = w1
        hist[k, H_WZ] = w2
        # energies at t_k
        kin = 0.5 * m_rb * (vc0 * vc0 + vc1 * vc1 + vc2 * vc2) + 0.5 * (
            w0 * lk0 + w1 * lk1 + w2 * lk2
        )
        pot = m_rb * g0 * rb_pos[2]
        # kick free nodes to t_k + dt/2 and drift to t_{k+1}
        for i in range(free.shape[0]):
            n = free[i]
            m = mass[n]
            inv_m = 1.0 / m  # one division per node, not six
            a_0 = f[n, 0] * inv_m
            a_1 = f[n, 1] * inv_m
            a_2 = (f[n, 2] - m * g0) * inv_m
            vk0 = v[n, 0] + half * a_0
            vk1 = v[n, 1] + half * a_1
            vk2 = v[n, 2] + half * a_2
            kin += 0.5 * m * (vk0 * vk0 + vk1 * vk1 + vk2 * vk2)
            pot += m * g0 * x[n, 2]
            v[n, 0] += kick * a_0
            v[n, 1] += kick * a_1
            v[n, 2] += kick * a_2
            x[n, 0] += dt * v[n, 0]
            x[n, 1] += dt * v[n, 1]
            x[n, 2] += dt * v[n, 2]
        acc[A_VISC] += w_visc
        acc[A_FRIC] += d_fric
        # work of the contact force on the prescribed plate motion: trapezoidal rule
        if first:
            acc[A_FN_PREV] = fn
            acc[A_ZP_PREV] = z_presc
        acc[A_PLATE] += 0.5 * (acc[A_FN_PREV] + fn) * (z_presc - acc[A_ZP_PREV])
        acc[A_FN_PREV] = fn
        acc[A_ZP_PREV] = z_presc
        ext = acc[A_PLATE] - pot
        # the support's energy at t and its damper's dissipation
        e_sup = 0.0
        if sup_k > 0.0:
            e_sup = 0.5 * sup_k * acc[A_SUP_U] ** 2 + 0.5 * sup_m * sup_v * sup_v
            if not first:
                acc[A_SUP_DISS] += sup_c * acc[A_SUP_V] ** 2 * dt
        total = (
            kin + w_el + e_hg + e_cont + e_sup + acc[A_VISC] + acc[A_FRIC] + acc[A_SUP_DISS]
            + acc[A_CONTACT_DISS] - ext
        )  # fmt: skip
        if first:
            acc[A_E0] = total
        hist[k, H_KIN] = kin
        hist[k, H_INT] = w_el
        hist[k, H_HG] = e_hg
        hist[k, H_CONT] = e_cont + acc[A_CONTACT_DISS]
        hist[k, H_VISC] = acc[A_VISC]
        hist[k, H_FRIC] = acc[A_FRIC]
        hist[k, H_EXT] = ext
        hist[k, H_SUPPORT_Z] = acc[A_SUP_U]
        hist[k, H_RESID] = total - acc[A_E0]
        if sup_k > 0.0:
            acc[A_SUP_V] += kick * sup_a
            acc[A_SUP_U] += dt * acc[A_SUP_V]
        # rigid body kick, drift and rotation
        rb_vel[0] += kick * a0
        rb_vel[1] += kick * a1
        rb_vel[2] += kick * a2
        rb_pos[0] += dt * rb_vel[0]
        rb_pos[1] += dt * rb_vel[1]
        rb_pos[2] += dt * rb_vel[2]
        rb_mom[0] += kick * tq0
        rb_mom[1] += kick * tq1
        rb_mom[2] += kick * tq2
        # mid-step attitude predictor, then the full rotation with the mid-step omega
        world_omega(rot, rb_inv_inertia, rb_mom, omega)
        quat_rotate_by(rb_q, omega[0], omega[1], omega[2], 0.5 * dt, scratch_q)
        quat_to_matrix(scratch_q, rot)
        world_omega(rot, rb_inv_inertia, rb_mom, omega)
        quat_rotate_by(rb_q, omega[0], omega[1], omega[2], dt, scratch_q)
        for i in range(4):
            rb_q[i] = scratch_q[i]
        acc[A_FIRST] = 0.0
        if not (math.isfinite(hist[k, H_AZ]) and math.isfinite(total)):
            acc[A_STATUS] = 2.0
            return step + 1
    return n_steps
