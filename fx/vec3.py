"""Three-vector arithmetic in kernels: Taichi's own vector methods' operations in their order (the same
bits), at a fraction of their compile time. Taichi turns each `.dot()` into IR through three nested
functions of its own, about 1 ms of Python-to-IR a use in a fresh process (measured); these are one
short function each. All lengths in whatever unit the vectors carry."""

import taichi as ti


@ti.func
def dot(a, b):
    """a . b = a0 b0 + a1 b1 + a2 b2."""
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@ti.func
def norm_sqr(a):
    """|a|^2."""
    return a[0] * a[0] + a[1] * a[1] + a[2] * a[2]


@ti.func
def norm(a):
    """|a| (as Taichi's a.norm(): sqrt(|a|^2 + 0.0))."""
    return ti.sqrt(norm_sqr(a) + 0.0)


@ti.func
def normalized(a, eps):
    """a / (|a| + eps) (as Taichi's a.normalized(eps))."""
    return (1 / (norm(a) + eps)) * a


@ti.func
def cross(a, b):
    """a x b."""
    return ti.Vector([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])
