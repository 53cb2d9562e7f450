"""Re-tuning a live effect: new values and a new seed, in place, compile no kernel, give the same
bits as a fresh build, and cost the same (no field, no arena, no slot more) however often."""

import resource

import numpy as np
import pytest
import regression_cases

import effects
import fx
import render
from fx import arena, runtime
from fx.params import leaves


def another_value(leaf):
    """A valid value of the leaf near its default, as a tweak would give: 10 % more (or less, at
    the top of its range; 0.1 more from 0), the next integer, another choice."""
    if leaf.choices:
        others = [c for c in leaf.choices if c != leaf.default] or list(leaf.choices)
        return others[:1] if leaf.is_list else others[0]
    if leaf.kind is int:
        up = leaf.default + 1
        return up if leaf.high is None or up <= leaf.high else leaf.default - 1
    value = leaf.default * 1.1 if leaf.default else 0.1
    if leaf.high is not None and (value > leaf.high or (leaf.high_open and value >= leaf.high)):
        value = leaf.default * 0.9
    return float(value)


def frames(effect, count=3, size=(48, 32)):
    renderer = render.renderer_for(*size)
    for _ in range(count):
        effect.scene.advance()
    return renderer.render(effect.scene, effect.view)


@pytest.mark.parametrize("name", effects.names())
def test_a_value_retune_compiles_nothing_and_equals_a_fresh_build(name):
    case = regression_cases.case(name)
    effect = regression_cases.build(name)
    frames(effect)
    values = [leaf for leaf in leaves(effect.preset.params) if not leaf.layout]
    changes = {leaf.name: another_value(leaf) for leaf in values[::2]}  # half of them at once
    before = runtime.kernels_compiled()
    report = effect.retune(changes, seed=case.seed + 5)
    frames(effect)
    assert runtime.kernels_compiled() == before, f"{name}: a value re-tune compiled kernels ({report})"
    assert effect.scene.frame == 3 and report.seed_changed and not report.layout
    assert set(report.changed) == {k for k, v in changes.items() if v != effect.preset.parameters().model_dump()}
    fresh = effects.build(name, {**case.overrides, **changes}, seed=case.seed + 5)
    frames(fresh)
    fx.compare(effect.scene.snapshot(), fresh.scene.snapshot()).assert_equal()  # bit for bit


@pytest.mark.parametrize("name", effects.names())
def test_every_value_parameter_retunes_without_compiling(name):
    effect = regression_cases.build(name)
    frames(effect, 1)
    before = runtime.kernels_compiled()
    for leaf in leaves(effect.preset.params):
        if not leaf.layout:
            effect.retune({leaf.name: another_value(leaf)})
            frames(effect, 1)
    assert runtime.kernels_compiled() == before


def test_a_layout_change_says_so_and_still_equals_a_fresh_build():
    effect = effects.build("rain", {"drops.rate": 200.0}, seed=2)
    frames(effect)
    report = effect.retune({"drops.rate": 400.0, "splash.count": 6})
    assert report.layout == ("drops.rate", "splash.count") and "set the layout" in str(report)
    frames(effect)
    fresh = effects.build("rain", {"drops.rate": 400.0, "splash.count": 6}, seed=2)
    frames(fresh)
    fx.compare(effect.scene.snapshot(), fresh.scene.snapshot()).assert_equal()


def test_a_hundred_retunes_cost_the_same_and_keep_memory_flat():
    effect = effects.build("rain", {"drops.rate": 300.0}, seed=1)
    frames(effect, 2)
    effect.retune({"wind.speed": 1.0})
    frames(effect, 2)
    kernels, arenas, slots = runtime.kernels_compiled(), arena.arena_count(), arena.slots_in_use()
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss  # KiB
    for k in range(100):
        effect.retune({"wind.speed": float(k % 7) - 3.0, "wind.gust": 0.1 * (k % 3)}, seed=k)
        frames(effect, 2)
    assert runtime.kernels_compiled() == kernels  # nothing compiled: each re-tune costs its frames
    assert arena.arena_count() == arenas and arena.slots_in_use() == slots  # no field, no slot kept
    grown = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - rss
    assert grown < 20 * 1024, f"the peak memory grew by {grown / 1024:.1f} MiB over 100 re-tunes"


def test_a_retune_refuses_bad_values_and_keeps_the_scene():
    effect = effects.build("fireworks", {"burst.count": 20}, seed=1)
    frames(effect, 2)
    scene = effect.scene
    with pytest.raises(fx.ParameterError, match=r"burst.count=-3"):
        effect.retune({"burst.count": -3})
    with pytest.raises(fx.ParameterError, match=r"unknown parameter 'burst.cont'"):
        effect.retune({"burst.cont": 3})
    assert effect.scene is scene and scene.frame == 2  # untouched


def test_the_kernel_counter_counts_new_compilations_only():
    before = runtime.kernels_compiled()
    pool = fx.Particles(16)
    pool.add(pos=np.zeros((2, 3)))
    sim = fx.Simulation(pool, forces=[fx.Gravity(), fx.Attractor(strength=2.5)], dt=0.1)
    sim.step()
    first = runtime.kernels_compiled()
    other = fx.Particles(16)
    other.add(pos=np.ones((3, 3)))
    fx.Simulation(other, forces=[fx.Gravity((0, -1, 0)), fx.Attractor(strength=-1.0)], dt=0.1).step()
    assert first > before and runtime.kernels_compiled() == first  # the same structure: nothing new


WITH_VIEW = [name for name in effects.names() if any(leaf.view for leaf in leaves(effects.get(name).params))]


@pytest.mark.parametrize("name", WITH_VIEW)
def test_view_parameters_change_nothing_in_the_scene(name):
    """What view=True promises: a scene built with its view parameters changed, each alone and all at
    once, is the same bits as the default's at frame 0 and after frames (so re-tuning them alone may
    keep a pre-rolled scene)."""
    case = regression_cases.case(name)
    views = [leaf for leaf in leaves(effects.get(name).params) if leaf.view]
    base = regression_cases.build(name)
    changes = [{leaf.name: another_value(leaf)} for leaf in views]
    everything = {k: v for one in changes for k, v in one.items()}
    for change in changes + [everything]:
        other = effects.build(name, {**case.overrides, **change}, seed=case.seed)
        fx.compare(base.scene.snapshot(), other.scene.snapshot()).assert_equal()
        frames(other)
        reference = regression_cases.build(name)
        frames(reference)
        fx.compare(reference.scene.snapshot(), other.scene.snapshot()).assert_equal()


AFTER_PREROLL = [
    name for name in effects.names() if any(leaf.after_preroll for leaf in leaves(effects.get(name).params))
]


@pytest.mark.parametrize("name", AFTER_PREROLL)
def test_after_preroll_parameters_change_nothing_before_frame_0(name):
    """What after_preroll=True promises: a scene built with these changed, each alone and all at once,
    is the same bits as the default's at frame 0 (the pre-roll did not read them), and not after a
    few frames (they do act from then on)."""
    case = regression_cases.case(name)
    motions = [leaf for leaf in leaves(effects.get(name).params) if leaf.after_preroll]
    base = regression_cases.build(name)
    assert base.scene.preroll_frames > 0
    start = base.scene.snapshot()
    frames(base)
    changes = [{leaf.name: another_value(leaf)} for leaf in motions]
    everything = {k: v for one in changes for k, v in one.items()}
    for change in changes + [everything]:
        other = effects.build(name, {**case.overrides, **change}, seed=case.seed)
        fx.compare(start, other.scene.snapshot()).assert_equal()
        frames(other)
        assert not fx.compare(base.scene.snapshot(), other.scene.snapshot()).equal, change


def test_a_motion_retune_starts_the_new_scene_from_the_kept_frame_0_and_equals_a_fresh_build():
    overrides = {"strands.count": 8}
    preset = effects.get("hair")
    effect = preset.build_from(preset.parameters(overrides), seed=3, tweaks=True)
    frames(effect)
    before = runtime.kernels_compiled()
    motion = {"head.sway": 0.3, "head.turn_frequency": 0.5, "look.color": "black"}
    report = effect.retune(motion)
    assert runtime.kernels_compiled() == before
    assert report.kept_start and not report.kept_scene and effect.scene.frame == 0
    assert "the pre-roll does not read these: its frame 0 kept" in str(report)
    image = frames(effect, 10)
    fresh = effects.build("hair", {**overrides, **motion}, seed=3)
    fresh_image = frames(fresh, 10)
    fx.compare(effect.scene.snapshot(), fresh.scene.snapshot()).assert_equal()
    assert np.array_equal(image, fresh_image)
    # then a look alone keeps that scene, and a strand's value or a seed simulates the pre-roll again
    assert effect.retune({"look.color": "blond"}).kept_scene
    for change, seed in (({"strands.length": 0.3}, None), ({"head.sway": 0.1}, 5)):
        report = effect.retune(change, seed=seed)
        assert not report.kept_start and not report.kept_scene and "kept" not in str(report)


def test_a_view_retune_keeps_the_prerolled_scene_and_equals_a_fresh_build():
    overrides = {"strands.count": 8}
    preset = effects.get("hair")
    one_off = preset.build(overrides, seed=3)
    assert one_off.scene.preroll_frames > 0
    assert not one_off.retune({"look.color": "black"}).kept_scene  # it kept no frame 0
    effect = preset.build_from(preset.parameters(overrides), seed=3, tweaks=True)
    frames(effect)
    before = runtime.kernels_compiled()
    look = {"look.color": "black", "groom.clump": 0.3, "groom.children": 4}
    report = effect.retune(look)
    assert runtime.kernels_compiled() == before
    assert report.kept_scene and "only the view changed" in str(report) and effect.scene.frame == 0
    assert effect.scene.meta["parameters"]["look"]["color"] == "black"  # what a snapshot records
    image = frames(effect)
    fresh = effects.build("hair", {**overrides, **look}, seed=3)
    fresh_image = frames(fresh)
    fx.compare(effect.scene.snapshot(), fresh.scene.snapshot()).assert_equal()
    assert np.array_equal(image, fresh_image)
    # a scene parameter, or a new seed, simulates the pre-roll again
    for change, seed in (({"head.radius": 0.12}, None), ({"look.color": "blond"}, 4), ({"look.skin": "deep"}, None)):
        report = effect.retune(change, seed=seed)
        assert not report.kept_scene and "only the view" not in str(report)
        assert effect.scene.frame == 0


def test_a_retune_after_a_failed_build_builds_again():
    """A scene builder that raised left no scene: the next re-tune, even to the same values, builds one
    (it does not try to restore a kept frame 0 into nothing), and the skipped pre-roll is not left on."""
    import dataclasses

    preset = effects.get("hair")
    effect = preset.build_from(preset.parameters({"strands.count": 8}), seed=0, tweaks=True)
    working, calls = preset.scene, []

    def fails_once(params, **options):
        calls.append(1)
        if len(calls) == 1:
            raise RuntimeError("the builder failed")
        return working(params, **options)

    effect.preset = dataclasses.replace(preset, scene=fails_once)
    with pytest.raises(RuntimeError, match="the builder failed"):
        effect.retune({"head.sway": 0.3})
    assert effect.scene is None
    effect.retune({"head.sway": 0.3})
    fresh = effects.build("hair", {"strands.count": 8, "head.sway": 0.3}, seed=0)
    assert fresh.scene.frame == 0 and fresh.scene.preroll_frames == 30  # pre-rolled, not skipped
    fx.compare(effect.scene.snapshot(), fresh.scene.snapshot()).assert_equal()
