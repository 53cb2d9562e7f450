"""Quaternions q = (w, x, y, z), unit for rotations (body to world): the kernel helpers and their NumPy twins.

Kernel side (@ti.func, one quaternion or vector at a time): multiply, exp, rotate.
Host side (NumPy, rows of quaternions or vectors): multiply_np, exp_np. The twins agree with the
kernel versions to rounding, not bit for bit: exp_np switches to its limit below 1e-9 rad where
exp uses a series below 1e-4 rad.
"""

import numpy as np
import taichi as ti

from fx import vec3


@ti.func
def multiply(a, b):
    """Hamilton product a b of quaternions (w, x, y, z): the rotation b, then a."""
    return ti.Vector(
        [
            a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
            a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
            a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
            a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0],
        ]
    )


@ti.func
def exp(r):
    """exp of the pure quaternion (0, r / 2): the rotation by |r| radians about r / |r| (r in rad)."""
    angle = vec3.norm(r)
    half = 0.5 * angle
    # sin(half) / angle, with its series near 0 (no division by a vanishing angle)
    s = 0.5 - angle * angle / 48.0
    if angle > 1e-4:
        s = ti.sin(half) / angle
    return ti.Vector([ti.cos(half), s * r[0], s * r[1], s * r[2]])


@ti.func
def rotate(q, v):
    """v rotated by the unit quaternion q (body to world)."""
    u = ti.Vector([q[1], q[2], q[3]])
    t = 2.0 * vec3.cross(u, v)
    return v + q[0] * t + vec3.cross(u, t)


def multiply_np(a, b):
    """Hamilton products of rows of quaternions (w, x, y, z): (n, 4) and (n, 4) -> (n, 4)."""
    aw, ax, ay, az = a.T
    bw, bx, by, bz = b.T
    return np.stack(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ],
        axis=1,
    )


def exp_np(r):
    """Rows of rotations by |r| radians about r / |r|, as unit quaternions: (n, 3) rad -> (n, 4)."""
    angle = np.linalg.norm(r, axis=1, keepdims=True)
    scale = np.where(angle > 1e-9, np.sin(0.5 * angle) / np.maximum(angle, 1e-300), 0.5)
    return np.concatenate([np.cos(0.5 * angle), scale * r], axis=1)
