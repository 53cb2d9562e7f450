"""render.Hair: children grown from the guides, depth-correct compositing with the head, self-shadows,
and the same picture at any thread count. Each test asserts a measured fact."""

import subprocess
import sys
import types

import numpy as np
import pytest

import fx
import render
from fx.errors import ParameterError

CENTRE = np.array([0.0, 0.0, 0.0])
RADIUS = 0.1
NODES = 8
SIZE = (96, 96)
FRAME = types.SimpleNamespace(time=0.0, fps=30.0)  # what a renderer reads of a scene
CAMERA = render.Camera(eye=(0.0, 0.0, 0.6), target=(0.0, 0.0, 0.0), fov=40.0)  # looks along -z at the head


def pools(strands):
    """A guide pool of the given strands ((nodes, 3) m each) and a head pool at CENTRE."""
    guides = fx.Particles(len(strands) * NODES, name="guides")
    guides.add(pos=np.concatenate(strands), pinned=np.tile(np.arange(NODES) == 0, len(strands)))
    head = fx.Particles(1, name="head")
    head.add(pos=[CENTRE], pinned=True)
    return guides, head


def straight(start, direction, length=0.15):
    k = np.arange(NODES)[:, None] / (NODES - 1)
    return np.asarray(start) + k * length * np.asarray(direction, float)


def draw(layer, size=SIZE):
    view = render.View([layer], CAMERA, render.Look(dither=False))
    return render.renderer_for(*size).render(FRAME, view).astype(int)


def sphere_pixels(size):
    """(H, W) image rows: whether the pixel's centre ray meets the head sphere."""
    width, height = size
    right, up, forward = CAMERA.basis()
    f = CAMERA.focal(height)
    i, j = np.meshgrid(np.arange(width) + 0.5, np.arange(height)[::-1] + 0.5)  # image row 0 is the top
    rays = forward + ((i - width / 2) / f)[..., None] * right + ((j - height / 2) / f)[..., None] * up
    rays /= np.linalg.norm(rays, axis=-1, keepdims=True)
    oc = CENTRE - np.asarray(CAMERA.eye)
    along = rays @ oc
    return (oc @ oc - along**2) < RADIUS**2


def hair(strands, **options):
    guides, head = pools(strands)
    options.setdefault("groom", render.Groom(children=1, frizz=0.0))
    return render.Hair(guides, NODES, head, RADIUS, **options)


def test_a_strand_behind_the_head_is_hidden_and_one_in_front_is_seen():
    bald = draw(hair([straight((5.0, 5.0, 5.0), (0, 1, 0))], supersample=1, shadows=False))  # the strand out of view
    across = (1, 0, 0)
    # one sample a pixel: the strand covers whole pixels (at 2 x 2 it would cover a quarter of each);
    # no shadows: a strand behind the head may shade the neck, which is right but not this test
    behind = draw(hair([straight((-0.075, 0.0, -0.2), across)], supersample=1, shadows=False))
    in_front = draw(hair([straight((-0.075, 0.0, 0.2), across)], supersample=1, shadows=False))
    changed_behind = np.abs(behind - bald).max(axis=-1) > 8
    changed_front = np.abs(in_front - bald).max(axis=-1) > 8
    head_disc = sphere_pixels(SIZE)
    assert changed_front[head_disc].sum() >= 20  # measured 35: the strand drawn over the face
    assert changed_behind[head_disc].sum() == 0  # not a pixel of it through the head
    assert changed_behind[~head_disc].sum() == 0  # and it does not poke out: it is shorter than the head


def scalp_strands():
    """Three straight strands out of the top of the head, their roots on it."""
    directions = np.array([(0, 1, 0), (0.3, 0.95, 0), (-0.3, 0.95, 0.1)])
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    return [straight(RADIUS * d, d) for d in directions]


def test_every_child_grows_from_its_guides_and_stays_outside_the_head():
    strands = scalp_strands()
    layer = hair(strands, groom=render.Groom(children=6, spread=1.0, clump=0.0, length_variation=0.0, frizz=0.0))
    draw(layer)
    grown = layer.points.reshape(-1, NODES, 3)
    guides = np.stack(strands)
    assert layer.strand_count == 18
    np.testing.assert_allclose(grown[::6], guides, atol=1e-6)  # each guide's first child is the guide
    assert (np.linalg.norm(grown - CENTRE, axis=-1) >= RADIUS * (1 - 1e-5)).all()
    # the others lie in the triangle of the three guides (convex weights), pushed out onto the head at most
    lows, highs = guides.min(axis=0), guides.max(axis=0)
    assert (grown[:, 1:] >= lows[1:] - 1e-5).all() and (grown[:, 1:] <= highs[1:] + 1e-5).all()


def test_length_variation_shortens_children_and_clump_pulls_tips_to_the_guide():
    strands = scalp_strands()
    loose = hair(strands, groom=render.Groom(children=8, spread=1.0, clump=0.0, length_variation=0.5, frizz=0.0))
    tight = hair(strands, groom=render.Groom(children=8, spread=1.0, clump=1.0, length_variation=0.5, frizz=0.0))
    draw(loose), draw(tight)
    lengths = np.linalg.norm(np.diff(loose.points.reshape(-1, NODES, 3), axis=1), axis=-1).sum(-1)
    assert lengths.min() < 0.85 * 0.15 and lengths.max() <= 0.15 + 1e-5  # u in [0, 1): down to half as long
    tips = tight.points.reshape(3, 8, NODES, 3)[:, :, -1]
    parents = tips[:, :1]  # the guides' own children; with full clump every tip lies on its guide's curve
    spread_loose = np.linalg.norm(loose.points.reshape(3, 8, NODES, 3)[:, :, -1] - parents, axis=-1).max()
    spread_tight = np.linalg.norm(tips - parents, axis=-1)
    # a shorter child ends on its guide at its own length, so tips differ only along the guide
    assert spread_tight.max() < spread_loose


def test_self_shadowing_darkens_the_hair_the_light_reaches_through_other_hair():
    rng = np.random.default_rng(2)
    directions = rng.normal(size=(60, 3)) * [1.0, 0.2, 1.0] + [0.0, 1.0, 0.0]
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    strands = [straight(RADIUS * d, d) for d in directions]
    options = dict(groom=render.Groom(children=8, frizz=0.0), light=(0.0, 1.0, 0.0), width=3e-4)
    lit = draw(hair(strands, shadows=False, **options), (128, 128))
    shadowed = draw(hair(strands, shadows=True, **options), (128, 128))
    hair_pixels = np.abs(lit - draw(hair([straight((5, 5, 5), (0, 1, 0))]), (128, 128))).max(axis=-1) > 8
    ratio = shadowed[hair_pixels].mean() / lit[hair_pixels].mean()
    assert ratio < 0.9  # measured 0.86
    assert (shadowed[hair_pixels] <= lit[hair_pixels] + 1).all()  # shadows only take light away


def test_bad_groom_and_hair_values_are_refused_in_one_line():
    guides, head = pools([straight((0, 0.1, 0), (0, 1, 0))])
    with pytest.raises(ParameterError, match="children=0"):
        render.Groom(children=0)
    with pytest.raises(ParameterError, match="clump=1.5"):
        render.Groom(clump=1.5)
    with pytest.raises(ParameterError, match="nodes=3 does not divide"):
        render.Hair(guides, 3, head, RADIUS)
    with pytest.raises(ParameterError, match="supersample=8"):
        render.Hair(guides, NODES, head, RADIUS, supersample=8)
    with pytest.raises(ParameterError, match="groom="):
        render.Hair(guides, NODES, head, RADIUS, groom={"children": 2})
    with pytest.raises(ParameterError, match="use a perspective camera"):
        render.View([render.Hair(guides, NODES, head, RADIUS)], render.Camera(kind="orthographic"))
    with pytest.raises(ParameterError, match="keeps no depth buffer"):
        render.View([render.Floor(), render.Hair(guides, NODES, head, RADIUS)])
    half_full = fx.Particles(2 * NODES, name="half")
    half_full.add(pos=straight((0, 0.1, 0), (0, 1, 0)))
    with pytest.raises(ParameterError, match="holds 8 particles in 16 slots"):
        render.Hair(half_full, NODES, head, RADIUS)


IMAGE_DIGEST = """
import hashlib, sys
import fx
fx.init(threads=int(sys.argv[1]))
import effects, render
effect = effects.build("hair", {"strands.count": 300})
for _ in range(4):
    effect.scene.advance()
image = render.renderer_for(160, 120).render(effect.scene, effect.view)
print(hashlib.sha256(image.tobytes()).hexdigest())
"""


F64_FRAME = """
import fx
fx.init(precision="f64")
import effects, render
effect = effects.build("hair", {"strands.count": 200})
effect.scene.advance()
print(render.renderer_for(96, 72).render(effect.scene, effect.view).mean())
"""


def test_hair_renders_in_double_precision():
    done = subprocess.run([sys.executable, "-c", F64_FRAME], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    assert float(done.stdout.split()[-1]) > 10.0  # a picture, not a black frame (measured 52)


def test_the_hair_frame_is_the_same_bits_at_one_and_two_threads():
    digests = {
        threads: subprocess.run(
            [sys.executable, "-c", IMAGE_DIGEST, str(threads)], capture_output=True, text=True, check=True
        ).stdout.split()[-1]
        for threads in (1, 2)
    }
    assert digests[1] == digests[2]


def test_a_preview_draws_a_lighter_groom_and_leaves_other_layers_alone():
    layer = hair(scalp_strands(), groom=render.Groom(children=8, frizz=0.0))
    other = render.Points(layer.guides)
    view = render.View([layer, other], CAMERA)
    draft = view.preview
    assert draft.layers[1] is other and view.preview is draft  # made once a view
    assert draft.layers[0].strand_count == 3 * 3 and draft.layers[0].supersample == layer.supersample == 2
    assert layer.strand_count == 3 * 8


def test_every_guide_of_a_sparse_groom_casts_a_shadow():
    """The light's map is made of every fourth child, or every child where a guide has fewer than
    four: four guides of one child each cover four times the texels one covers (a fixed stride of
    four would leave three of them shadowless)."""
    from render import hair_raster

    def covered(strands):
        layer = hair(strands, shadows=True)
        renderer = render.renderer_for(*SIZE)
        passes = layer.passes(renderer.raster, CAMERA.at(0.0).packed(*SIZE))
        passes["children"]()
        passes["shadow map"]()
        depth0 = renderer.raster.extras[("hair", layer.supersample)].filled.to_numpy()  # the nearest depths, as read
        return int((depth0 != hair_raster.EMPTY_DEPTH).sum())

    directions = np.array([(1, 0.3, 0), (-1, 0.3, 0), (0, 0.3, 1), (0, 0.3, -1)], float)
    starts = RADIUS * directions / np.linalg.norm(directions, axis=1, keepdims=True)
    one = covered([straight(starts[0], directions[0])])
    assert one > 20
    assert covered([straight(s, d) for s, d in zip(starts, directions)]) == 4 * one  # measured: 72 and 288
