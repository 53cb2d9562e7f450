"""The counter-based RNG: the kernel and host twins agree bit for bit, and the numbers look uniform."""

import numpy as np
import taichi as ti

from fx import rng

N = 200_000


@ti.kernel
def _fill(out_bits: ti.types.ndarray(), out_unit: ti.types.ndarray(), seed: ti.u32, stream: ti.u32, base: ti.i64):
    for k in range(out_bits.shape[0]):
        out_bits[k] = rng.hash_u32(seed, base + k, stream)
        out_unit[k] = rng.uniform(seed, base + k, stream)


def kernel_draws(seed, stream, base=0, n=N):
    bits = np.zeros(n, dtype=np.uint32)
    unit = np.zeros(n, dtype=np.float32)
    _fill(bits, unit, seed, stream, base)
    return bits, unit


def test_kernel_and_host_agree_bit_for_bit_including_64_bit_indices():
    for seed, stream, base in [(0, 0, 0), (12345, 7, 0), (2**32 - 1, 3, 2**40 - 10)]:
        bits, unit = kernel_draws(seed, stream, base, n=4096)
        index = base + np.arange(4096, dtype=np.int64)
        np.testing.assert_array_equal(bits, rng.hash_u32_np(seed, index, stream))
        np.testing.assert_array_equal(unit, rng.uniform_np(seed, index, stream).astype(np.float32))


def test_uniform_moments_and_histogram():
    _, u = kernel_draws(seed=1, stream=0)
    u = u.astype(np.float64)
    assert u.min() >= 0.0 and u.max() < 1.0
    for k in (1, 2, 3, 4):
        # E[u^k] = 1/(k+1); standard error < 1/sqrt(N) ~ 0.0022
        assert abs(np.mean(u**k) - 1.0 / (k + 1)) < 0.01 / k
    counts = np.histogram(u, bins=50, range=(0, 1))[0]
    chi2 = np.sum((counts - N / 50) ** 2 / (N / 50))
    assert chi2 < 100  # 49 dof: p(chi2 > 100) < 1e-4


def test_streams_seeds_and_neighbouring_indices_are_uncorrelated():
    _, a = kernel_draws(seed=1, stream=0)
    _, b = kernel_draws(seed=1, stream=1)
    _, c = kernel_draws(seed=2, stream=0)
    for x, y in ((a, b), (a, c), (a[:-1], a[1:])):
        assert abs(np.corrcoef(x, y)[0, 1]) < 0.01  # ~4.5 standard errors


def test_bits_are_balanced():
    bits, _ = kernel_draws(seed=9, stream=2)
    ones = np.unpackbits(bits.view(np.uint8)).reshape(-1, 32).mean(axis=0)
    assert np.all(np.abs(ones - 0.5) < 0.01)
