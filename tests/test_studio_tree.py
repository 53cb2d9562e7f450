"""The studio's controls come from the parameter model, and the command line and TOML it shows
reproduce the values exactly: read back by the CLI's own parser and the TOML loader, for random valid
values of every preset."""

import math
import shlex

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import effects
from fx import cli, params
from fx.studio import tree


def leaf_values(leaf):
    """A strategy of valid values of one leaf."""
    if leaf.choices:
        if leaf.is_list:
            return st.lists(st.sampled_from(leaf.choices), min_size=max(1, leaf.min_length or 0), max_size=5)
        return st.sampled_from(leaf.choices)
    if leaf.kind is int:
        return st.integers(int(leaf.low), int(leaf.high))
    # no subnormals: once Taichi's CPU runtime is up, the process flushes them to zero (float("5e-324") == 0.0)
    return st.floats(
        leaf.low,
        leaf.high,
        exclude_min=leaf.low_open,
        exclude_max=leaf.high_open,
        allow_nan=False,
        allow_subnormal=False,
    )


@st.composite
def valid_values(draw, preset):
    leaves = params.leaves(preset.params)
    chosen = draw(st.lists(st.sampled_from(leaves), max_size=6, unique_by=lambda leaf: leaf.name))
    return {leaf.name: draw(leaf_values(leaf)) for leaf in chosen}


@pytest.mark.parametrize("name", effects.names())
@settings(max_examples=40, deadline=None)
@given(data=st.data())
def test_the_command_line_and_toml_read_back_as_the_same_values(name, data, tmp_path_factory):
    preset = effects.get(name)
    model = preset.parameters(data.draw(valid_values(preset)))
    values = params.as_flat_dict(model)
    seed, frames = data.draw(st.integers(0, 2**32 - 1)), data.draw(st.integers(1, 500))
    line = tree.command(name, preset.params, values, seed, frames, preset.frames, 30.0)
    words = shlex.split(line)
    assert words[:3] == ["fx", "render", name]
    args = cli.parser().parse_args(words[1:])
    assert params.as_flat_dict(preset.parameters(sets=args.sets)) == values and args.seed == seed
    assert (args.frames or preset.frames) == frames
    path = tmp_path_factory.mktemp("toml") / "values.toml"
    path.write_text(tree.toml(values))
    assert params.as_flat_dict(preset.parameters(toml=params.load_toml(path))) == values


def test_controls_follow_the_model():
    sections = tree.sections(effects.get("confetti").params)
    controls = {c["name"]: c for section in sections for c in section["controls"]}
    count = controls["cannon.count"]  # [1, 20000]: four decades, a logarithmic slider
    assert (count["kind"], count["min"], count["max"], count["step"], count["log"]) == ("int", 1, 20000, 1, True)
    interval = controls["cannon.interval"]  # (0.05, 10.0]: the open end is one step in
    assert interval["kind"] == "float" and interval["log"] and interval["min"] == 0.05
    spread = controls["cannon.spread"]  # [0, 90] deg: linear, 1000 steps
    assert (spread["min"], spread["max"], spread["step"], spread["log"], spread["unit"]) == (
        0.0,
        90.0,
        0.09,
        False,
        "deg",
    )
    assert math.isclose(spread["default"], 14.0) and spread["help"] == "muzzle cone half-angle"
    assert count["layout"] and not spread["layout"]


def test_a_wide_range_from_zero_is_logarithmic_above_a_floor():
    controls = {c["name"]: c for s in tree.sections(effects.get("hair").params) for c in s["controls"]}
    bend = controls["strands.bend"]  # [0, 1e5] N/m, default 2: a linear slider could not reach 2
    assert (bend["log"], bend["zero"], bend["min"], bend["max"]) == (True, True, 0.02, 1e5)
    assert "zero" not in controls["head.sway"]  # [0, 2] m: linear


def test_an_error_key_names_its_leaf():
    model = effects.get("fireworks").params
    assert tree.leaf_of(model, "burst.patterns.0") == "burst.patterns"
    assert tree.leaf_of(model, "burst.count") == "burst.count"
    assert tree.leaf_of(model, "burst.countx") is None and tree.leaf_of(model, None) is None


@pytest.mark.parametrize("name", effects.names())
def test_a_parameter_that_applies_only_under_another_names_a_real_choice_of_it(name):
    leaves = {leaf.name: leaf for leaf in params.leaves(effects.get(name).params)}
    for leaf in leaves.values():
        if leaf.applies_when is not None:
            other, value = leaf.applies_when
            assert other in leaves and value in leaves[other].choices, (leaf.name, leaf.applies_when)


def test_each_strand_solver_s_own_parameters_say_so():
    controls = {c["name"]: c for s in tree.sections(effects.get("hair").params) for c in s["controls"]}
    for name in ("strands.stiffness", "strands.bend", "strands.damping"):
        assert controls[name]["applies_when"] == ["strands.solver", "springs"]
    for name in ("strands.rigidity", "strands.velocity_correction"):
        assert controls[name]["applies_when"] == ["strands.solver", "ftl"]
    assert controls["strands.length"]["applies_when"] is None  # both read it
