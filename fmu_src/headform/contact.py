"""Penalty contact of the skin's outer nodes with a rigid horizontal plane, Coulomb friction.

Normal: a node below the plane top ``z_p`` gets ``f_n = k_i (z_p - z)`` upward, the stored energy
``1/2 k_i g^2``. ``k_i = s (K + 4/3 mu) A_i / h`` is the confined stiffness of a skin column of
tributary area ``A_i`` and height ``h`` = half the skin thickness (one layer of the default
mesh; ``s`` = contact stiffness factor): a penalty per unit area fixed by the skin, the same at
every mesh level and independent of the time step.

Tangential: an elastic-slip (return-mapping) Coulomb law. A tangential spring of the same
stiffness ``k_i`` accumulates the node's tangential motion relative to the plate; once its force
exceeds ``mu f_n`` the node slips and the excess is dissipated (``mu f_n * slip``). The spring force
is kept per node between steps and released (and counted as dissipated) when the node separates.

The penalty is a compliance in series with the skin: its result depends on ``s``, and it does
not converge cleanly (the peak moves by 2 % between s = 8 and 10). The default is therefore
:func:`rigid_wall`, a kinematic constraint with nothing to tune (LS-DYNA's planar rigid wall):
the outer nodes may not pass the plane, and the contact force is what stops them.

Surface layer: the same points may instead carry a physical interface law, a thin layer between
skin and plate with its own compliance and damping (the way MADYMO's contact characteristics
work; the seed's MADYMO model needed a 30,000 Ns/m damping coefficient to reach the laboratory's
HIC). Per unit area it is a Kelvin-Voigt layer: pressure ``p = k_s g + c_s dg/dt`` for a
penetration ``g > 0``, never tensile (``p >= 0``: the layer pushes, it does not stick), with
``k_s`` (Pa/m) its stiffness per area (a coating's constrained modulus over its thickness) and
``c_s`` (Pa s/m) its damping per area. A rigid sphere of radius ``R`` pressed ``d`` into it feels
``F = pi R k_s d^2`` (a Winkler foundation). Its stiffness is a property of the interface, not a
numerical penalty: it is fitted or measured, never tuned for convergence. The elastic part acts at
the faces' Gauss points (:func:`plane_contact`); the dampers of the pressed points (``c_s`` times
their areas) are lumped at their nodes by the points' weights and integrated implicitly
(:func:`layer_dampers`), so that no damping, however large, shortens the stable step. A node's
damper pulls at most as hard as its points push (the node's layer force stays >= 0). Friction
on a layer is the points' elastic-slip law above, its Coulomb limit mu times their elastic
pressure (the dampers' force, nodal, does not raise it).

Unbonded skin: the skin's inner nodes may instead rest on the rigid core without being bonded
to it (:func:`core_contact`, the same kinematic constraint as the wall's on the core's sphere:
a node may not enter it, may leave it freely, and slides on it with Coulomb friction); the rim
stays held.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np


@nb.njit(cache=True, inline="always")
def _release_spring(f_tan: np.ndarray, i: int, k: float) -> float:
    """Zero point ``i``'s tangential spring of stiffness ``k``; return the energy it held."""
    held = (f_tan[i, 0] ** 2 + f_tan[i, 1] ** 2) / (2.0 * k)
    f_tan[i, 0] = 0.0
    f_tan[i, 1] = 0.0
    return held


@nb.njit(cache=True)
def plane_contact(
    x: np.ndarray,
    v: np.ndarray,
    pt_nodes: np.ndarray,
    pt_weights: np.ndarray,
    pt_offset: np.ndarray,
    k_point: np.ndarray,
    mu: float,
    plate_z: float,
    dt: float,
    f_tan: np.ndarray,
    f: np.ndarray,
    layer_tau: float,
    node_layer: np.ndarray,
) -> tuple[float, float, float, float, float]:
    """Add contact forces of the points (``pt_nodes`` (np, 4), ``pt_weights`` (np, 4), outward
    offsets ``pt_offset`` (np,)) to the nodes' ``f``; update the tangential springs ``f_tan``.

    ``k_point`` is each point's normal stiffness (N/m). With a damped surface layer of damping
    time ``layer_tau`` = c_s / k_s (s), each pressed point's damper ``layer_tau k`` (N s/m) and
    its normal force go to its nodes by the point's weights: into ``node_layer`` (n_nodes, 2),
    columns damping and force, for :func:`layer_dampers`; without one it is empty.

    Returns (normal force on the headform N, tangential force x, y on the headform N, stored
    penalty + spring energy J, friction energy dissipated in this step J).
    """
    fn_total = 0.0
    fx_total = 0.0
    fy_total = 0.0
    stored = 0.0
    dissipated = 0.0
    share = node_layer.shape[0] > 0
    for i in range(pt_nodes.shape[0]):
        a = pt_nodes[i, 0]
        b = pt_nodes[i, 1]
        c = pt_nodes[i, 2]
        d = pt_nodes[i, 3]
        wa = pt_weights[i, 0]
        wb = pt_weights[i, 1]
        wc = pt_weights[i, 2]
        wd = pt_weights[i, 3]
        z = wa * x[a, 2] + wb * x[b, 2] + wc * x[c, 2] + wd * x[d, 2]
        off = pt_offset[i]
        # the offset moves the point by at most |off|: far from the plate, skip the normal
        if off != 0.0 and z - off < plate_z:
            # outward face normal (z component) from the diagonals of the face a-b-c-d
            p0 = x[c, 0] - x[a, 0]
            p1 = x[c, 1] - x[a, 1]
            p2 = x[c, 2] - x[a, 2]
            q0 = x[d, 0] - x[b, 0]
            q1 = x[d, 1] - x[b, 1]
            q2 = x[d, 2] - x[b, 2]
            n0 = p1 * q2 - p2 * q1
            n1 = p2 * q0 - p0 * q2
            n2 = p0 * q1 - p1 * q0
            z += off * n2 / np.sqrt(n0 * n0 + n1 * n1 + n2 * n2)
        gap = plate_z - z
        k = k_point[i]
        if gap <= 0.0:
            dissipated += _release_spring(f_tan, i, k)
            continue
        fn = k * gap
        vx = wa * v[a, 0] + wb * v[b, 0] + wc * v[c, 0] + wd * v[d, 0]
        vy = wa * v[a, 1] + wb * v[b, 1] + wc * v[c, 1] + wd * v[d, 1]
        tx = f_tan[i, 0] - k * vx * dt
        ty = f_tan[i, 1] - k * vy * dt
        t_norm = np.sqrt(tx * tx + ty * ty)
        limit = mu * fn
        if t_norm > limit:
            scale = limit / t_norm
            dissipated += limit * (t_norm - limit) / k
            tx *= scale
            ty *= scale
        f_tan[i, 0] = tx
        f_tan[i, 1] = ty
        for j in range(4):
            n = pt_nodes[i, j]
            w = pt_weights[i, j]
            f[n, 0] += w * tx
            f[n, 1] += w * ty
            f[n, 2] += w * fn
            if share:
                node_layer[n, 0] += w * layer_tau * k
                node_layer[n, 1] += w * fn
        fn_total += fn
        fx_total += tx
        fy_total += ty
        stored += 0.5 * k * gap * gap + (tx * tx + ty * ty) / (2.0 * k)
    return fn_total, fx_total, fy_total, stored, dissipated


@nb.njit(cache=True)
def layer_dampers(
    v: np.ndarray,
    f: np.ndarray,
    mass: np.ndarray,
    node_layer: np.ndarray,
    plate_vz: float,
    g0: float,
    kick: float,
    half: float,
) -> tuple[float, float]:
    """Add the surface layer's damping forces to the nodes pressed onto the plate, with the
    damping of their pressed points and at most their share of the points' elastic force
    (``node_layer`` from :func:`plane_contact`, reset here to 0).

    Backward Euler in the damper: node n's force ``d = c (u - v')`` with ``v'`` its velocity
    after the integrator's kick including ``d`` and ``u`` the plate's velocity, so
    ``d = c (u - v_pred) / (1 + kick c / m)``, stable for any ``c``; ``d >= -share`` (the
    layer never pulls). Returns (the dampers' force on the headform N, the power they
    dissipate W, at the nodes' velocities at ``t``: ``v + half f / m``, as the integrator's
    kinetic energy).
    """
    total = 0.0
    power = 0.0
    for n in range(node_layer.shape[0]):
        c = node_layer[n, 0]
        if c <= 0.0:
            continue
        share = node_layer[n, 1]
        node_layer[n, 0] = 0.0
        node_layer[n, 1] = 0.0
        m = mass[n]
        v_pred = v[n, 2] + kick * (f[n, 2] / m - g0)
        d = max(c * (plate_vz - v_pred) / (1.0 + kick * c / m), -share)
        f[n, 2] += d
        total += d
        power -= d * (v[n, 2] + half * (f[n, 2] / m - g0) - plate_vz)
    return total, power


@nb.njit(cache=True, inline="always")
def _predicted_z(
    x: np.ndarray, v: np.ndarray, f: np.ndarray, m: float, n: int, g0: float, dt: float, kick: float
) -> float:
    """Height of node ``n`` after the integrator's kick and drift with the forces so far."""
    return x[n, 2] + dt * (v[n, 2] + kick * (f[n, 2] / m - g0))


@nb.njit(cache=True)
def rigid_wall(
    x: np.ndarray,
    v: np.ndarray,
    f: np.ndarray,
    mass: np.ndarray,
    nodes: np.ndarray,
    mu: float,
    g0: float,
    dt: float,
    kick: float,
    half: float,
    plate_z_free: float,
    plate_mass_kg: float,
) -> tuple[float, float, float, float, float, float, float]:
    """Kinematic contact of ``nodes`` with the plane: add to ``f`` the forces that put every node
    that would pass the plane at ``t + dt`` exactly onto it, with Coulomb friction.

    The central-difference update that follows (``v += kick (f/m - g)``, ``x += dt v``) then lands
    each such node on the plane, with zero tangential velocity where the friction force
    ``m |v_t| / kick`` needed to stop it is at most ``mu`` times its normal force (stick), else
    with the tangential force ``mu f_n`` (slip). ``plate_z_free`` is the plane's height at
    ``t + dt`` without the contact force; on a plate of finite ``plate_mass_kg`` (``inf`` for a
    prescribed plate) the constraint and the plate's recoil are solved together, so momentum is
    exchanged exactly. The active set is the nodes below the recoiled plane, found by fixed-point
    iteration (it shrinks monotonically).

    Returns (normal force on the headform N, tangential force x, y N, plane height at
    ``t + dt`` m, power of the normal and of the tangential force on the nodes W, slip power W).
    The powers are taken at the nodes' velocities at ``t`` (``v + half f/m``, as the
    integrator's kinetic energy): at a rigid, fixed plate their time integral is minus the energy
    dissipated. The slip power ``-f_t . v(t + kick)`` is the part of it that sliding dissipates
    (``mu f_n |v_slip|``, never negative: a sticking node ends the step at rest); the rest is the
    velocity each node loses as it lands.
    """
    c = dt * kick
    inv_plate = 0.0 if plate_mass_kg == np.inf else 1.0 / plate_mass_kg
    plate = plate_z_free
    for _ in range(50 if inv_plate > 0.0 else 0):
        s_m = 0.0
        s_mz = 0.0
        for i in range(nodes.shape[0]):
            n = nodes[i]
            z_pred = _predicted_z(x, v, f, mass[n], n, g0, dt, kick)
            if z_pred < plate:
                s_m += mass[n]
                s_mz += mass[n] * z_pred
        fn = (s_m * plate_z_free - s_mz) / (c * (1.0 + s_m * inv_plate)) if s_m > 0.0 else 0.0
        new_plate = plate_z_free - c * fn * inv_plate
        if new_plate == plate:
            break
        plate = new_plate
    fn = 0.0
    fx = 0.0
    fy = 0.0
    p_n = 0.0
    p_t = 0.0
    d_slip = 0.0
    for i in range(nodes.shape[0]):
        n = nodes[i]
        m = mass[n]
        z_pred = _predicted_z(x, v, f, m, n, g0, dt, kick)
        if not z_pred < plate:
            continue
        fc = m * (plate - z_pred) / c
        tx = -m * (v[n, 0] + kick * f[n, 0] / m) / kick
        ty = -m * (v[n, 1] + kick * f[n, 1] / m) / kick
        t_norm = math.sqrt(tx * tx + ty * ty)
        limit = mu * fc
        if t_norm > limit:
            # the node ends the step sliding at (t_norm - limit) kick / m against mu f_n
            d_slip += limit * (t_norm - limit) * kick / m
            scale = limit / t_norm
            tx *= scale
            ty *= scale
        f[n, 0] += tx
        f[n, 1] += ty
        f[n, 2] += fc
        p_n += fc * (v[n, 2] + half * (f[n, 2] / m - g0))
        p_t += tx * (v[n, 0] + half * f[n, 0] / m) + ty * (v[n, 1] + half * f[n, 1] / m)
        fn += fc
        fx += tx
        fy += ty
    return fn, fx, fy, plate, p_n, p_t, d_slip


def surface_points(
    points_m: np.ndarray, quads: np.ndarray, node_ids: np.ndarray, sphere_radius_m: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The 2 x 2 Gauss points of every outer face: (node ids (np, 4), bilinear weights (np, 4),
    outward offset from the flat face to the sphere (np,) m, tributary area (np,) m^2).

    ``points_m`` are the reference coordinates of one surface layer (centred on the sphere),
    ``quads`` its faces (outward ordered), ``node_ids`` the global ids of that layer's nodes.
    """
    g = 1.0 / np.sqrt(3.0)
    gauss = [(-g, -g), (g, -g), (g, g), (-g, g)]
    nodes = np.repeat(node_ids[quads], 4, axis=0)
    weights = np.empty((quads.shape[0] * 4, 4))
    area = np.empty(quads.shape[0] * 4)
    offset = np.empty(quads.shape[0] * 4)
    corner = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]], dtype=float)
    xq = points_m[quads]
    for k, (xi, eta) in enumerate(gauss):
        w = 0.25 * (1 + corner[:, 0] * xi) * (1 + corner[:, 1] * eta)
        dxi = 0.25 * corner[:, 0] * (1 + corner[:, 1] * eta)
        deta = 0.25 * corner[:, 1] * (1 + corner[:, 0] * xi)
        pos = np.einsum("a,qai->qi", w, xq)
        t1 = np.einsum("a,qai->qi", dxi, xq)
        t2 = np.einsum("a,qai->qi", deta, xq)
        weights[k::4] = w
        area[k::4] = np.linalg.norm(np.cross(t1, t2), axis=1)
        offset[k::4] = sphere_radius_m - np.linalg.norm(pos, axis=1)
    return nodes.astype(np.int64), weights, offset, area


@nb.njit(cache=True)
def core_contact(
    x: np.ndarray,
    v: np.ndarray,
    f: np.ndarray,
    mass: np.ndarray,
    nodes: np.ndarray,
    centre_pred_m: np.ndarray,
    centre_v_m_per_s: np.ndarray,
    omega: np.ndarray,
    cg_m: np.ndarray,
    radius_m: float,
    mu: float,
    g0: float,
    dt: float,
    kick: float,
    half: float,
    out: np.ndarray,
) -> float:
    """Kinematic contact of an unbonded skin's inner ``nodes`` with the rigid core's sphere
    (radius ``radius_m``, centre ``centre_pred_m`` at ``t + dt`` without the contact's
    reaction): add to ``f`` the forces that put every node that would enter the
    sphere at ``t + dt`` onto it (radially), with Coulomb friction against the core's surface
    velocity (``centre_v_m_per_s`` + ``omega`` x the lever from the centre): stick if the force
    that cancels the node's tangential velocity relative to the surface is within ``mu`` times
    its normal force, else slip at ``mu f_n``. A node outside the sphere feels nothing (the skin
    may lift off the core). The core's reaction (minus the sum of the forces, and their moment
    about the core's CG ``cg_m``, applied at the nodes) is written to ``out``
    (force x y z, torque x y z). Returns the power of the forces on the nodes at their velocities
    at t (``v + half f / m``, as the integrator's kinetic energy); with the reaction's power on
    the core it is minus the energy the contact dissipates (landing and slip)."""
    c = dt * kick
    for k in range(6):
        out[k] = 0.0
    power = 0.0
    for i in range(nodes.shape[0]):
        n = nodes[i]
        m = mass[n]
        inv_m = 1.0 / m
        vx = v[n, 0] + kick * f[n, 0] * inv_m
        vy = v[n, 1] + kick * f[n, 1] * inv_m
        vz = v[n, 2] + kick * (f[n, 2] * inv_m - g0)
        rx = x[n, 0] + dt * vx - centre_pred_m[0]
        ry = x[n, 1] + dt * vy - centre_pred_m[1]
        rz = x[n, 2] + dt * vz - centre_pred_m[2]
        d = math.sqrt(rx * rx + ry * ry + rz * rz)
        if not d < radius_m:
            continue
        nx = rx / d
        ny = ry / d
        nz = rz / d
        fc = m * (radius_m - d) / c
        # the node's velocity after the normal force, relative to the core's surface there
        lx = radius_m * nx
        ly = radius_m * ny
        lz = radius_m * nz
        ux = vx + kick * fc * nx * inv_m - (centre_v_m_per_s[0] + omega[1] * lz - omega[2] * ly)
        uy = vy + kick * fc * ny * inv_m - (centre_v_m_per_s[1] + omega[2] * lx - omega[0] * lz)
        uz = vz + kick * fc * nz * inv_m - (centre_v_m_per_s[2] + omega[0] * ly - omega[1] * lx)
        un = ux * nx + uy * ny + uz * nz
        tx = -m * (ux - un * nx) / kick
        ty = -m * (uy - un * ny) / kick
        tz = -m * (uz - un * nz) / kick
        t_norm = math.sqrt(tx * tx + ty * ty + tz * tz)
        limit = mu * fc
        if t_norm > limit:
            scale = limit / t_norm
            tx *= scale
            ty *= scale
            tz *= scale
        gx = fc * nx + tx
        gy = fc * ny + ty
        gz = fc * nz + tz
        f[n, 0] += gx
        f[n, 1] += gy
        f[n, 2] += gz
        power += (
            gx * (v[n, 0] + half * f[n, 0] * inv_m)
            + gy * (v[n, 1] + half * f[n, 1] * inv_m)
            + gz * (v[n, 2] + half * (f[n, 2] * inv_m - g0))
        )
        # the reaction on the core, applied where the node is (so that the pair exerts no net
        # moment and angular momentum is kept exactly), its moment about the CG
        px = x[n, 0] - cg_m[0]
        py = x[n, 1] - cg_m[1]
        pz = x[n, 2] - cg_m[2]
        out[0] -= gx
        out[1] -= gy
        out[2] -= gz
        out[3] -= py * gz - pz * gy
        out[4] -= pz * gx - px * gz
        out[5] -= px * gy - py * gx
    return power
