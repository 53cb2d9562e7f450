"""The software rasterizer: camera, primitives, HDR post and frame writers (issue #4)."""

import fx  # noqa: F401  (keeps Taichi's import banner off, as everywhere in fx)
