"""Property-based tests over every preset's parameters (hypothesis): any valid value builds and
simulates a few frames without NaN or a crash, and renders; any invalid one raises ParameterError.

The strategies come from the parameter models themselves (fx.params.leaves: type, range,
choices), so a new parameter is covered as soon as it is declared. Examples are drawn
deterministically (derandomize), so CI sees the same ones on every run; boundary values are
among them, because hypothesis favours them.
"""

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

import effects
import render
from fx.errors import ParameterError
from fx.params import leaves

FRAMES = 3
EXAMPLES = 2  # each builds a scene: Taichi compiles its kernels per instance, about a second each
# (they found that a coupling of 5e-324 1/s, valid, made the stability bound divide by zero)


def valid(leaf):
    if leaf.choices and leaf.is_list:
        return st.lists(st.sampled_from(leaf.choices), min_size=max(1, leaf.min_length or 0), max_size=4)
    if leaf.choices:
        return st.sampled_from(leaf.choices)
    if leaf.kind is int:
        low = leaf.low + (1 if leaf.low_open else 0)
        return st.integers(low, leaf.high - (1 if leaf.high_open else 0))
    return st.floats(leaf.low, leaf.high, exclude_min=leaf.low_open, exclude_max=leaf.high_open, allow_nan=False)


def invalid(leaf):
    """Values of the right shape that the model must refuse."""
    wrong = [st.just("abc"), st.just(None)]
    if leaf.choices:
        return st.one_of(*wrong, st.just(["nope"] if leaf.is_list else "nope"), st.just([] if leaf.is_list else 3))
    outside = [st.just(math.nan), st.just(math.inf), st.just(-math.inf)] if leaf.kind is float else [st.just(1.5)]
    if leaf.high is not None:
        edge = leaf.high if leaf.high_open else leaf.high + (1 if leaf.kind is int else abs(leaf.high) * 1e-6 + 1e-9)
        outside.append(st.just(leaf.kind(edge)))
        outside.append(st.integers(int(math.ceil(leaf.high)) + 1, 10**9).map(leaf.kind))
    if leaf.low is not None:
        edge = leaf.low if leaf.low_open else leaf.low - (1 if leaf.kind is int else abs(leaf.low) * 1e-6 + 1e-9)
        outside.append(st.just(leaf.kind(edge)))
    return st.one_of(*wrong, *outside)


def every_valid_tree(name):
    return st.fixed_dictionaries({leaf.name: valid(leaf) for leaf in leaves(effects.get(name).params)})


@pytest.mark.parametrize("name", effects.names())
def test_any_valid_parameters_simulate_and_render_without_nan(name):
    # no shrinking: every try builds a scene, and a scene that fails before its first kernel leaves
    # its fields in Taichi's open field tree, so a long shrink of one failure would overflow it
    @settings(
        max_examples=EXAMPLES,
        deadline=None,
        derandomize=True,
        database=None,
        phases=(Phase.explicit, Phase.generate),
        suppress_health_check=[HealthCheck.too_slow],
    )
    @given(every_valid_tree(name))
    def simulate(overrides):
        effect = effects.build(name, overrides, seed=1)
        for _ in range(FRAMES):
            effect.scene.advance()  # raises NumericalError on NaN, StabilityError on an unstable step
        for sim in effect.scene.simulations:
            state = sim.state()
            assert np.all(np.isfinite(state["pos"])) and np.all(np.isfinite(state["vel"]))
        image = render.Renderer(32, 24).render(effect.scene, effect.view)
        assert image.shape == (24, 32, 3)

    simulate()


def top_of_every_range(name):
    """Every leaf at the top of its range (the longest list of choices, the last choice)."""
    tree = {}
    for leaf in leaves(effects.get(name).params):
        if leaf.choices:
            tree[leaf.name] = list(leaf.choices) if leaf.is_list else leaf.choices[-1]
        else:
            tree[leaf.name] = leaf.kind(leaf.high - (1e-3 if leaf.high_open else 0))
    return tree


# hair at the top (20,000 strands of 128 nodes, 2.56 million particles with springs) works too, but
# its pre-roll takes about 2 minutes here (measured 123 s), too long for the suite
@pytest.mark.parametrize("name", [n for n in effects.names() if n != "hair"])
def test_the_top_of_every_range_at_once_simulates(name):
    scene = effects.build(name, top_of_every_range(name), seed=2).scene
    for _ in range(FRAMES):
        scene.advance()
    assert sum(sim.particles.count for sim in scene.simulations) > 0


@pytest.mark.parametrize("name", effects.names())
def test_any_invalid_value_raises_the_parameter_error(name):
    model_leaves = leaves(effects.get(name).params)

    @settings(max_examples=60, deadline=None, derandomize=True, database=None)
    @given(st.sampled_from(model_leaves).flatmap(lambda leaf: st.tuples(st.just(leaf.name), invalid(leaf))))
    def refuse(case):
        key, value = case
        with pytest.raises(ParameterError, match=key.replace(".", r"\.")):
            effects.parameters(name, {key: value})

    refuse()
