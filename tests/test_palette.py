"""The GIF palette (render.palette): every pixel gets its nearest palette colour, the median cut
follows the pixel counts, few colours are kept exactly, and the same frames give the same result."""

import numpy as np

from render import median_cut, palette


def brute_force_nearest(frames, colors):
    """The index of the nearest palette colour of every pixel, the lower index on ties."""
    d = ((frames.reshape(-1, 1, 3).astype(int) - colors.astype(int)[None]) ** 2).sum(axis=2)
    return d.argmin(axis=1)  # the first of equal minima


def test_every_pixel_gets_its_nearest_palette_colour():
    # 4000 random colours: most are not in the histogram's sample, so the map pass finds them itself
    frames = np.random.default_rng(0).integers(0, 256, (2, 40, 50, 3), dtype=np.uint8)
    indices, palettes = palette.quantize(frames)
    colors = palettes[0]
    assert indices.shape == (2, 40, 50) and len(colors) == palette.COLORS and palettes[1] is colors
    np.testing.assert_array_equal(indices.reshape(-1), brute_force_nearest(frames, colors))


def test_a_frame_of_at_most_256_colours_keeps_them_exactly():
    # 3 frames of 200 colours each, 600 in all: each is its own palette; a fourth of 1200 shares one
    rng = np.random.default_rng(1)
    simple = [rng.integers(0, 256, (200, 3), dtype=np.uint8)[rng.integers(0, 200, (30, 40))] for _ in range(3)]
    busy = rng.integers(0, 256, (30, 40, 3), dtype=np.uint8)
    frames = np.stack([*simple, busy])
    indices, palettes = palette.quantize(frames)
    np.testing.assert_array_equal(palette.rgb(indices[:3], palettes[:3]), frames[:3])
    assert [len(p) for p in palettes[:3]] == [len(np.unique(f.reshape(-1, 3), axis=0)) for f in simple]
    assert len(palettes[3]) == palette.COLORS and palette.psnr(frames[3], palettes[3][indices[3]]) > 25


def test_the_median_cut_splits_between_clusters_and_follows_the_counts():
    rng = np.random.default_rng(2)
    dark = rng.integers(0, 4, (50, 3)) + [10, 10, 20]
    bright = rng.integers(0, 4, (30, 3)) + [200, 60, 40]
    colors = np.concatenate([dark, bright])
    weights = rng.integers(1, 100, len(colors))
    boxes = median_cut.palette(colors, weights, 2)
    means = [np.average(c, axis=0, weights=w) for c, w in ((dark, weights[:50]), (bright, weights[50:]))]
    np.testing.assert_array_equal(np.sort(boxes, axis=0), np.sort(np.round(means).astype(np.uint8), axis=0))


def test_the_same_frames_give_the_same_palette_and_indices():
    frames = np.random.default_rng(3).normal(40, 30, (4, 48, 64, 3)).clip(0, 255).astype(np.uint8)
    first, again = palette.quantize(frames), palette.quantize(frames.copy())
    np.testing.assert_array_equal(first[0], again[0])
    np.testing.assert_array_equal(np.stack(first[1]), np.stack(again[1]))


def test_psnr_of_known_differences():
    a = np.zeros((4, 4, 3), np.uint8)
    b = a.copy()
    b[0, 0, 0] = 48  # MSE = 48^2 / 48 = 48
    assert palette.psnr(a, b) == 10 * np.log10(255**2 / 48)
    assert palette.psnr(a, a) == float("inf")
