"""Rigid-body kinematics: unit quaternions (w, x, y, z), body -> world rotation."""

from __future__ import annotations

import math

import numba as nb
import numpy as np


@nb.njit(cache=True, inline="always")
def quat_to_matrix(q: np.ndarray, out: np.ndarray) -> None:
    """Write the rotation matrix of unit quaternion ``q`` into ``out`` (3, 3)."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    out[0, 0] = 1.0 - 2.0 * (y * y + z * z)
    out[0, 1] = 2.0 * (x * y - w * z)
    out[0, 2] = 2.0 * (x * z + w * y)
    out[1, 0] = 2.0 * (x * y + w * z)
    out[1, 1] = 1.0 - 2.0 * (x * x + z * z)
    out[1, 2] = 2.0 * (y * z - w * x)
    out[2, 0] = 2.0 * (x * z - w * y)
    out[2, 1] = 2.0 * (y * z + w * x)
    out[2, 2] = 1.0 - 2.0 * (x * x + y * y)


@nb.njit(cache=True, inline="always")
def quat_rotate_by(
    q: np.ndarray, wx: float, wy: float, wz: float, h: float, out: np.ndarray
) -> None:
    """``out`` = q rotated by ``omega * h`` (world-frame angular velocity omega), renormalised."""
    ang = math.sqrt(wx * wx + wy * wy + wz * wz) * h
    if ang < 1e-300:
        for i in range(4):
            out[i] = q[i]
        return
    s = math.sin(0.5 * ang) / (ang / h)
    c = math.cos(0.5 * ang)
    dw, dx, dy, dz = c, s * wx, s * wy, s * wz
    w, x, y, z = q[0], q[1], q[2], q[3]
    r0 = dw * w - dx * x - dy * y - dz * z
    r1 = dw * x + dx * w + dy * z - dz * y
    r2 = dw * y - dx * z + dy * w + dz * x
    r3 = dw * z + dx * y - dy * x + dz * w
    norm = math.sqrt(r0 * r0 + r1 * r1 + r2 * r2 + r3 * r3)
    out[0] = r0 / norm
    out[1] = r1 / norm
    out[2] = r2 / norm
    out[3] = r3 / norm


@nb.njit(cache=True, inline="always")
def world_omega(
    rot: np.ndarray, inv_inertia_body: np.ndarray, ang_mom: np.ndarray, out: np.ndarray
) -> None:
    """omega = R I_body^-1 R^T L (world frame)."""
    b0 = rot[0, 0] * ang_mom[0] + rot[1, 0] * ang_mom[1] + rot[2, 0] * ang_mom[2]
    b1 = rot[0, 1] * ang_mom[0] + rot[1, 1] * ang_mom[1] + rot[2, 1] * ang_mom[2]
    b2 = rot[0, 2] * ang_mom[0] + rot[1, 2] * ang_mom[1] + rot[2, 2] * ang_mom[2]
    c0 = inv_inertia_body[0, 0] * b0 + inv_inertia_body[0, 1] * b1 + inv_inertia_body[0, 2] * b2
    c1 = inv_inertia_body[1, 0] * b0 + inv_inertia_body[1, 1] * b1 + inv_inertia_body[1, 2] * b2
    c2 = inv_inertia_body[2, 0] * b0 + inv_inertia_body[2, 1] * b1 + inv_inertia_body[2, 2] * b2
    out[0] = rot[0, 0] * c0 + rot[0, 1] * c1 + rot[0, 2] * c2
    out[1] = rot[1, 0] * c0 + rot[1, 1] * c1 + rot[1, 2] * c2
    out[2] = rot[2, 0] * c0 + rot[2, 1] * c1 + rot[2, 2] * c2


def axis_angle_quaternion(axis: np.ndarray, angle_rad: float) -> np.ndarray:
    """Unit quaternion of a rotation by ``angle_rad`` about ``axis``."""
    a = np.asarray(axis, dtype=float)
    a = a / np.linalg.norm(a)
    return np.concatenate([[math.cos(0.5 * angle_rad)], math.sin(0.5 * angle_rad) * a])


def y_rotation(angle_rad: float) -> np.ndarray:
    """R_y, the rotation by ``angle_rad`` about the y axis (z towards x): the body -> world
    rotation of the headform turned by that impact angle (``axis_angle_quaternion(e_y, a)``)."""
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def shift_tensor(d: np.ndarray) -> np.ndarray:
    """Parallel-axis tensor |d|^2 I - d d^T (per unit mass)."""
    d = np.asarray(d, dtype=float)
    return float(d @ d) * np.eye(3) - np.outer(d, d)


@nb.njit(cache=True, inline="always")
def rotate(rot: np.ndarray, a0: float, a1: float, a2: float) -> tuple[float, float, float]:
    """``R a`` (body -> world) as three scalars."""
    return (
        rot[0, 0] * a0 + rot[0, 1] * a1 + rot[0, 2] * a2,
        rot[1, 0] * a0 + rot[1, 1] * a1 + rot[1, 2] * a2,
        rot[2, 0] * a0 + rot[2, 1] * a1 + rot[2, 2] * a2,
    )


@nb.njit(cache=True, inline="always")
def rotate_back(rot: np.ndarray, a0: float, a1: float, a2: float) -> tuple[float, float, float]:
    """``R^T a`` (world -> body) as three scalars."""
    return (
        rot[0, 0] * a0 + rot[1, 0] * a1 + rot[2, 0] * a2,
        rot[0, 1] * a0 + rot[1, 1] * a1 + rot[2, 1] * a2,
        rot[0, 2] * a0 + rot[1, 2] * a1 + rot[2, 2] * a2,
    )
