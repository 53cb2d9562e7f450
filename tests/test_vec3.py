"""fx.vec3 gives the bits of Taichi's own vector methods (it is their arithmetic, compiled in less time)."""

import numpy as np
import taichi as ti

import fx
from fx import vec3


def test_vec3_is_taichi_s_vector_methods_bit_for_bit():
    fx.init()
    rng = np.random.default_rng(5)
    n = 4096
    a_in = (rng.standard_normal((n, 3)) * np.exp(rng.uniform(-30, 8, (n, 1)))).astype(np.float32)
    b_in = (rng.standard_normal((n, 3)) * np.exp(rng.uniform(-30, 8, (n, 1)))).astype(np.float32)
    ours = np.zeros((n, 10), np.float32)
    theirs = np.zeros((n, 10), np.float32)

    @ti.kernel
    def both(a: ti.types.ndarray(), b: ti.types.ndarray(), ours: ti.types.ndarray(), theirs: ti.types.ndarray()):
        for k in range(a.shape[0]):
            x = ti.Vector([a[k, 0], a[k, 1], a[k, 2]])
            y = ti.Vector([b[k, 0], b[k, 1], b[k, 2]])
            c, d = vec3.cross(x, y), x.cross(y)
            u, w = vec3.normalized(x, 1e-12), x.normalized(1e-12)
            mine = ti.Vector([vec3.dot(x, y), vec3.norm_sqr(x), vec3.norm(y), c[0], c[1], c[2], u[0], u[1], u[2], 0.0])
            them = ti.Vector([x.dot(y), x.norm_sqr(), y.norm(), d[0], d[1], d[2], w[0], w[1], w[2], 0.0])
            for j in ti.static(range(10)):
                ours[k, j], theirs[k, j] = mine[j], them[j]

    both(a_in, b_in, ours, theirs)
    assert np.array_equal(ours.view(np.uint32), theirs.view(np.uint32))
    exact = np.einsum("ij,ij->i", a_in.astype(np.float64), b_in.astype(np.float64))
    scale = np.linalg.norm(a_in.astype(np.float64), axis=1) * np.linalg.norm(b_in.astype(np.float64), axis=1)
    assert np.all(np.abs(ours[:, 0] - exact) <= 1e-6 * scale)  # and it is the dot product
