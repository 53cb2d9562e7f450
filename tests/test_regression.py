"""Regression tests on every preset: state snapshots at a few frames, and a golden frame each.

References live in tests/test_regression/; after an intended change of the physics or the look,
`pytest tests/test_regression.py --force-regen` rewrites them all in one run (look at what changed
first). The cases and their tolerances (and why they are what they are) are in regression_cases.py.
"""

import io

import pytest
from PIL import Image

import effects
import render
from regression_cases import CASES, SEED, tolerances

GOLDEN_SIZE = (128, 96)


@pytest.mark.parametrize("name", sorted(CASES))
def test_preset_snapshots_match_their_references(name, fx_regression, image_regression):
    params, frames = CASES[name]
    scene = effects.build(name, params, seed=SEED)
    pools = list(scene.pools())
    failures = []  # every reference is checked (and with --force-regen rewritten) before failing

    def check(compare, *args, **kwargs):
        try:
            compare(*args, **kwargs)
        except (AssertionError, pytest.fail.Exception) as failure:
            failures.append(failure)

    for frame in range(1, max(frames) + 1):
        scene.advance()
        if frame in frames:
            check(fx_regression.check, scene, basename=f"{name}_frame{frame}", tolerances=tolerances(name, pools))
    image = render.Renderer(*GOLDEN_SIZE).render(scene)
    buffer = io.BytesIO()
    Image.fromarray(image).save(buffer, format="PNG")
    # float atomics in the rasterizer sum in thread order: a little difference is allowed
    check(image_regression.check, buffer.getvalue(), basename=f"{name}_frame{max(frames)}", diff_threshold=0.5)
    if failures:
        raise failures[0]
