"""Presets: each declares itself in one descriptor, renders, and shows its character on state."""

import numpy as np
import pytest

import effects
import fx
import render
from effects import dust


@pytest.mark.parametrize("name", effects.names())
def test_every_preset_declares_everything_the_suite_and_the_bench_read(name):
    preset = effects.get(name)
    assert preset.name == name and preset.summary and preset.frames >= 1
    assert isinstance(preset.accuracy, fx.Accuracy), f"{name} declares no accuracy contract"
    assert isinstance(preset.bench, fx.BenchSample), f"{name} declares no bench sample"
    assert isinstance(preset.regression, fx.Regression), f"{name} declares no regression data"
    assert max(preset.regression.frames) > preset.regression.resume_at > 0
    effect = preset.build(preset.regression.overrides, seed=1)
    assert tuple(effect.scene.pools()) == preset.pools  # the handles it declares are the ones it has
    assert tuple(e.name for e in effect.scene.emitters) == preset.emitters
    assert effect.scene.meta == {"preset": name, "parameters": effect.params.model_dump(mode="json"), "seed": 1}


@pytest.mark.parametrize("name", effects.names())
def test_every_preset_renders_a_few_small_frames(name):
    effect = effects.build(name, seed=1)
    renderer = render.Renderer(96, 64)
    for _ in range(40):
        effect.scene.advance()
    frame = renderer.render(effect.scene, effect.view)
    for sim in effect.scene.simulations:
        assert np.all(np.isfinite(sim.state()["pos"]))
    assert frame.max() > 60, name  # something bright is on screen


@pytest.mark.parametrize("pattern", ["peony", "ring", "willow", "crossette"])
def test_fireworks_bursts_spawn_the_pattern_count_per_rocket(pattern):
    effect = effects.build("fireworks", {"burst.count": 120, "burst.patterns": [pattern], "launch.salvos": 2}, seed=2)
    for _ in range(110):
        effect.scene.advance()
    rockets = effect.emitter("rockets").spawned
    sparks, willows, stars = (effect.emitter(name).spawned for name in ("sparks", "willows", "stars"))
    assert rockets == 4 and effect.scene.dropped == 0
    if pattern == "crossette":  # count // 24 = 5 stars per rocket, each splitting into 4 sparks
        assert (stars, sparks, willows) == (rockets * 5, rockets * 5 * 4, 0)
    else:
        assert sparks + willows == rockets * 120 and stars == 0


def test_fireworks_sparks_fade_over_their_life():
    effect = effects.build("fireworks", {"burst.patterns": ["peony"], "spark.flicker": 0.0}, seed=3)
    sparks = effect.pool("sparks")
    for _ in range(75):
        effect.scene.advance()
    state = sparks.state()
    young = state["age"] / state["life"] < 0.3
    old = state["age"] / state["life"] > 0.7
    assert young.any() and old.any()
    brightness = state["color"].sum(axis=1) / state["tint"].sum(axis=1)
    assert brightness[old].mean() < 0.5 * brightness[young].mean()


def test_fireworks_are_deterministic_and_seeded():
    def final(seed):
        effect = effects.build("fireworks", seed=seed)
        for _ in range(50):
            effect.scene.advance()
        return effect.pool("sparks").state()["pos"]

    first, again, other = final(4), final(4), final(5)
    assert len(first) > 100
    np.testing.assert_array_equal(first, again)
    assert first.shape != other.shape or not np.array_equal(first, other)


def test_parameters_are_validated_with_clear_messages(tmp_path):
    with pytest.raises(fx.ParameterError, match=r"unknown parameter 'burst.cout'; did you mean 'burst.count'\?"):
        effects.parameters("fireworks", sets=["burst.cout=3"])
    with pytest.raises(fx.ParameterError, match=r"launch.speed=900.0: input should be less than or equal to 80"):
        effects.parameters("fireworks", {"launch.speed": 900.0})
    with pytest.raises(fx.ParameterError, match=r"burst.palette=neon: "):  # as typed
        effects.parameters("fireworks", sets=["burst.palette=neon"])
    bad = tmp_path / "bad.toml"
    bad.write_text("[burst]\ncount = = 3\n")
    with pytest.raises(fx.ParameterError, match=r"is not valid TOML: .*line 2"):
        fx.params.load_toml(bad)
    good = tmp_path / "good.toml"
    good.write_text("[burst]\ncount = 50\n[launch]\nsalvos = 1\n")
    p = effects.parameters("fireworks", toml=fx.params.load_toml(good), sets=["burst.count=60"])
    assert p.burst.count == 60 and p.launch.salvos == 1  # --set wins over the file


@pytest.mark.parametrize("wind", [4.0, -3.0])
def test_rain_leans_with_the_wind_and_splashes_on_the_ground(wind):
    effect = effects.build("rain", {"wind.speed": wind, "wind.gust": 0.0, "drops.rate": 600.0}, seed=1)
    for _ in range(48):  # drops fall 12 m at 9 m/s: the first land after 40 frames
        effect.scene.advance()
    drops = effect.pool("drops").state()
    # at terminal velocity a drop moves with the wind sideways and at fall_speed down
    np.testing.assert_allclose(np.median(drops["vel"][:, 0]), wind, atol=0.05)
    np.testing.assert_allclose(np.median(drops["vel"][:, 1]), -9.0, atol=0.05)
    assert drops["pos"][:, 1].min() > -0.5  # landed drops were retired
    splashes = effect.pool("splashes").state()
    assert len(splashes["id"]) > 50 and np.all(splashes["pos"][:, 1] < 1.0)
    assert effect.scene.dropped == 0


def test_dust_drifts_slowly_and_stays_in_its_volume():
    effect = effects.build("dust", {"motes.count": 300}, seed=2)
    for _ in range(90):
        effect.scene.advance()
    state = effect.pool("motes").state()
    speed = np.linalg.norm(state["vel"], axis=1)
    assert np.median(speed) < 0.3 and speed.max() < 1.0  # slow air: RMS 0.12 m/s
    half = np.array(dust.VOLUME) / 2 + 0.6  # the volume, with a margin for 3 s of drift
    assert np.all(np.abs(state["pos"] - dust.VOLUME_CENTRE) <= half)
    lit = state["color"].sum(axis=1) / state["tint"].sum(axis=1)
    assert lit.max() > 3 * np.median(lit)  # motes in the beam shine brighter than the rest


def test_confetti_flakes_spin_in_flight_and_come_to_rest_on_the_ground():
    effect = effects.build("confetti", {"cannon.count": 120, "cannon.shots": 1}, seed=3)
    for _ in range(20):
        effect.scene.advance()
    flying = effect.pool("flakes").state()
    assert np.median(np.linalg.norm(flying["angvel"], axis=1)) > 3.0  # tumbling
    assert np.median(flying["pos"][:, 1]) > 0.5
    assert np.all(np.abs(np.linalg.norm(flying["orientation"], axis=1) - 1) < 1e-5)
    for _ in range(130):
        effect.scene.advance()
    rest = effect.pool("flakes").state()
    assert np.mean(rest["pos"][:, 1] < 0.02) > 0.95  # on the floor (within the penalty's give)
    assert np.median(np.linalg.norm(rest["vel"], axis=1)) < 0.01
    assert np.median(np.linalg.norm(rest["angvel"], axis=1)) < 0.1


def test_hair_roots_follow_the_head_and_strain_stays_under_two_percent():
    from effects.hair import roots, scalp_directions

    effect = effects.build("hair", {"strands.count": 40}, seed=1)
    strands = effect.params.strands
    rest = strands.length / (strands.nodes - 1)
    worst = 0.0
    for _ in range(45):
        effect.scene.advance()
        pos = effect.pool("hair").state()["pos"].reshape(40, strands.nodes, 3).astype(float)
        strain = np.abs(np.linalg.norm(np.diff(pos, axis=1), axis=2) / rest - 1)
        worst = max(worst, strain.max())
    assert worst < 0.02, worst
    expected_roots = roots(effect.params, scalp_directions(effect.params, seed=1), effect.scene.time)
    np.testing.assert_allclose(pos[:, 0], expected_roots, atol=1e-4)
    assert np.ptp(pos[:, -1, 0]) > 0.05  # the tips hang and swing, not a rigid block


def test_a_bad_key_or_value_in_a_toml_file_names_the_file(tmp_path):
    show = tmp_path / "show.toml"
    show.write_text("[burst]\ncout = 3\n")
    with pytest.raises(
        fx.ParameterError,
        match=r"unknown parameter 'burst.cout' in parameter file '.*show.toml', line 2; "
        r"did you mean 'burst.count'\?",
    ):
        effects.parameters("fireworks", toml=fx.params.load_toml(show))
    show.write_text("[burst]\ncount = -3\n")
    said = r"burst.count=-3 in parameter file '.*show.toml', line 2: input should be"
    with pytest.raises(fx.ParameterError, match=said):
        effects.parameters("fireworks", toml=fx.params.load_toml(show))
    effects.parameters("fireworks", toml=fx.params.load_toml(show), sets=["burst.count=3"])  # --set wins, no error


@pytest.mark.parametrize("text", ["peony,ring", "[peony, ring]", '["peony", "ring"]', " peony , ring ", '"peony,ring"'])
def test_a_list_parameter_is_set_as_words_split_at_commas_or_as_a_toml_list(text):
    assert effects.parameters("fireworks", sets=[f"burst.patterns={text}"]).burst.patterns == ["peony", "ring"]
    assert effects.parameters("fireworks", sets=["burst.patterns=willow"]).burst.patterns == ["willow"]


def test_a_bad_item_of_a_list_names_the_list_its_value_and_how_to_write_it(tmp_path):
    with pytest.raises(
        fx.ParameterError,
        match=r"^burst.patterns=peony,star: item 'star': input should be 'peony', 'ring', 'willow' or "
        r"'crossette' \(allowed: a list from peony, ring, willow, crossette\); e.g. --set burst.patterns=peony,ring$",
    ):
        effects.parameters("fireworks", sets=["burst.patterns=peony,star"])
    show = tmp_path / "show.toml"
    show.write_text('[burst]\npatterns = ["peony", "star"]\n')
    with pytest.raises(
        fx.ParameterError,
        match=r"^burst.patterns=\['peony', 'star'\] in parameter file '.*show.toml', line 2: item 'star': ",
    ) as refused:
        effects.parameters("fireworks", toml=fx.params.load_toml(show))
    assert "--set" not in str(refused.value)  # the file's own syntax is TOML's
