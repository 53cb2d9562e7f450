"""Regression tests on every preset: state snapshots at a few frames, and a golden frame each.

References live in tests/test_regression/; after an intended change of the physics or the look,
`pytest tests/test_regression.py --force-regen` rewrites them all in one run (look at what changed
first). The cases and their tolerances are each preset's own (PRESET.regression; regression_cases.py
says why they are what they are).
"""

import io

import numpy as np
import pytest
import regression_cases
from PIL import Image

import effects
import render

GOLDEN_SIZE = (128, 96)


@pytest.mark.parametrize("name", effects.names())
def test_preset_snapshots_match_their_references(name, fx_regression, image_regression, ndarrays_regression):
    frames = regression_cases.case(name).frames
    effect = regression_cases.build(name)
    scene = effect.scene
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
            check(
                fx_regression.check,
                scene,
                basename=f"{name}_frame{frame}",
                tolerances=regression_cases.tolerances(name, pools),
            )
    image = render.Renderer(*GOLDEN_SIZE).render(scene, effect.view)
    buffer = io.BytesIO()
    Image.fromarray(image).save(buffer, format="PNG")
    # The PNG is for eyes: image_regression judges only the mean difference, weak on sparse frames (a
    # stale PNG can still pass: delete it and rerun to see the look anew). The frame itself must match
    # every pixel within 3 of 255 levels: float atomics in the rasterizer sum in thread order, so the
    # last bits of a pixel may differ, never more.
    check(image_regression.check, buffer.getvalue(), basename=f"{name}_frame{max(frames)}", diff_threshold=0.5)
    check(
        ndarrays_regression.check,
        {"rgb": image.astype(np.float32)},  # floats: an integer array would be compared exactly
        basename=f"{name}_frame{max(frames)}_rgb",
        default_tolerance={"atol": 3, "rtol": 0},
    )
    if failures:
        raise failures[0]
