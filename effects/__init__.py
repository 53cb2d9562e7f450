"""Effect presets: one module per preset, each a pure function params -> scene description.

The presets (fireworks, confetti, rain, dust, hair) arrive with issue #5; until then none is
registered.
"""

import fx  # noqa: F401  (keeps Taichi's import banner off, as everywhere in fx)

_PRESETS: dict = {}


def names() -> list[str]:
    """Registered preset names, sorted."""
    return sorted(_PRESETS)
