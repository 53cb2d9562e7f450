"""Preset: everything an effect declares about itself, in one object; Effect: one built instance.

A preset module (fx's own in effects/, or your own file) defines

    PRESET = fx.Preset(name=..., summary=..., params=MyParams, scene=build_scene, view=build_view, ...)

and every command, test and benchmark reads it: the CLI builds and renders it, `fx show` prints
its parameter model, the test suite checks it against its regression data, `fx bench` checks its
accuracy contract. build_scene(params, seed, fps, integrator) -> fx.Scene simulates; build_view(
params, scene) -> render.View draws it, and is called only when something draws (simulating a
preset never loads the renderer).
"""

import contextlib
import dataclasses
import time
from collections.abc import Callable

from fx import params as parameter_trees
from fx import scene as scene_module
from fx import validate
from fx.errors import ParameterError
from fx.integrators import INTEGRATORS, Integrator
from fx.simulation import Simulation


@dataclasses.dataclass(frozen=True)
class Accuracy:
    """A preset's accuracy contract (parameters): tolerance_m, the largest position error in m it
    accepts for any particle at a frame time (about a quarter of a pixel at its camera); integrator
    and substeps (a count, or "auto"), the cheapest choice that meets it at 30 fps, which `fx bench`
    searches for and the test suite checks. A count is a floor: automatic substeps still rise to
    the stability bound when the parameters make the scene stiffer."""

    tolerance_m: float
    integrator: str = "symplectic_euler"
    substeps: int | str = "auto"

    def __post_init__(self):
        validate.scalar("tolerance_m", self.tolerance_m, low=0.0, low_open=True)
        validate.choice("integrator", self.integrator, tuple(INTEGRATORS))
        if self.substeps != "auto":
            validate.integer("substeps", self.substeps, low=1)

    def simulation(self, particles, forces, dt: float, integrator: Integrator | None = None, **options) -> Simulation:
        """A Simulation of the preset's choice, or with a fresh copy of the caller's integrator (then
        with automatic substeps and no floor)."""
        if integrator is None:
            floor = 1 if self.substeps == "auto" else self.substeps
            chosen = INTEGRATORS[self.integrator]()
        else:
            if not isinstance(integrator, Integrator):
                raise ParameterError(f"integrator={integrator!r} is not allowed; use fx.Euler(), fx.RK4(), ...")
            floor, chosen = 1, integrator.fresh()  # multi-stage integrators hold per-simulation buffers
        return Simulation(
            particles, forces=forces, dt=dt, integrator=chosen, substeps="auto", min_substeps=floor, **options
        )


@dataclasses.dataclass(frozen=True)
class BenchSample:
    """What `fx bench`'s accuracy search runs of a preset (parameters): overrides, small counts
    (per-particle accuracy does not depend on how many particles there are); warm_frames, frames
    run before the compared stretch; horizon, frames compared; reference_factor, the reference's
    substeps as a multiple of RK4's automatic count."""

    overrides: dict = dataclasses.field(default_factory=dict)
    warm_frames: int = 30
    horizon: int = 30
    reference_factor: int = 8


@dataclasses.dataclass(frozen=True)
class Regression:
    """A preset's regression data (parameters): overrides and seed of a small variant, the frames
    its snapshots are checked at, the tolerances in m and m/s (about 10x the spread one float32
    ulp causes by then), resume_at, a frame to resume a saved snapshot from; fps_pos_atol, m, how
    closely 30 and 60 fps agree at 2 s, or None with fps_exempt saying why it cannot."""

    overrides: dict
    frames: tuple
    pos_atol: float
    vel_atol: float
    resume_at: int
    fps_pos_atol: float | None
    fps_exempt: str = ""
    seed: int = 1

    def __post_init__(self):
        if self.fps_pos_atol is None and not self.fps_exempt:
            raise ParameterError("Regression(fps_pos_atol=None) needs fps_exempt: why the frame rates part")


@dataclasses.dataclass(frozen=True)
class Preset:
    """An effect, declared in one place (parameters; see the module docstring).

    name: identifier. summary: one line. params: its fx.params.Params model. scene: the simulation
    builder. view: the drawing builder. frames: default frame count. accuracy, bench, regression:
    see Accuracy, BenchSample, Regression (fx's own presets declare all three). pools, emitters:
    the names of the pools and emitters its scene has, the handles tests and users reach for.
    looks: {feature: {"off": overrides} for a feature on by default, {"on": overrides} for one
    off by default, or {"with": overrides, "without": overrides} for a part of one on by default}:
    the look features `fx bench looks` prices (a frame with each against one without).
    """

    name: str
    summary: str
    params: type
    scene: Callable
    view: Callable
    frames: int = 90
    accuracy: Accuracy | None = None
    bench: BenchSample | None = None
    regression: Regression | None = None
    pools: tuple = ()
    emitters: tuple = ()
    looks: dict = dataclasses.field(default_factory=dict)
    source: str | None = None  # the file it was loaded from, when it is not one of fx's own

    def __post_init__(self):
        if not isinstance(self.name, str) or not self.name.isidentifier():
            raise ParameterError(f"name={self.name!r} is not allowed; use an identifier such as 'smoke'")
        if not (isinstance(self.params, type) and issubclass(self.params, parameter_trees.Params)):
            raise ParameterError(f"params={self.params!r} is not allowed; use a subclass of fx.params.Params")
        for name in ("scene", "view"):
            if not callable(getattr(self, name)):
                raise ParameterError(f"{name}={getattr(self, name)!r} is not allowed; give a function")
        validate.integer("frames", self.frames, low=1, high=scene_module.MAX_FRAMES)

    def parameters(self, overrides=None, toml=None, sets=()):
        """The validated parameters: defaults <- TOML tree <- overrides <- --set strings."""
        return parameter_trees.build(self.params, overrides, toml, sets)

    def build(self, overrides=None, seed: int = 0, fps: float = 30.0, toml=None, sets=(), integrator=None) -> "Effect":
        """A new Effect of this preset (integrator: replace the preset's choice)."""
        return self.build_from(self.parameters(overrides, toml, sets), seed=seed, fps=fps, integrator=integrator)

    def build_from(self, params, seed: int = 0, fps: float = 30.0, integrator=None, tweaks: bool = False) -> "Effect":
        """A new Effect from validated parameters; its scene records what built it (for snapshots).
        tweaks: it will be re-tuned again and again (the studio): see Effect."""
        effect = Effect(self, params, validate.seed("seed", seed), fps, integrator, tweaks)
        effect.scene = effect.build_scene()
        return effect


@dataclasses.dataclass(frozen=True)
class Retune:
    """What a re-tune did (a record): the parameters that changed, {name: (old, new)}, and those of
    them that set the layout (pool capacities, node counts: the pools are made again); whether the
    seed changed; how many kernels Taichi compiled for it (0 unless the layout outgrew the arenas)
    and the seconds it took, the pre-roll included."""

    changed: dict
    layout: tuple
    seed_changed: bool
    kernels_compiled: int
    seconds: float
    kept_scene: bool = False  # view parameters alone changed: the pre-rolled frame 0 was restored, not simulated
    kept_start: bool = False  # view and after-pre-roll ones: the new scene starts from the pre-rolled frame 0

    def __str__(self) -> str:
        if not self.changed and not self.seed_changed:
            return "nothing changed; restarted at frame 0"
        what = ", ".join([f"{k}={new!r}" for k, (_, new) in self.changed.items()] + ["the seed"] * self.seed_changed)
        layout = f"; {', '.join(self.layout)} set the layout: pools made again" if self.layout else ""
        kept = ""
        if self.kept_scene:
            kept = "; only the view changed: the pre-rolled scene kept"
        elif self.kept_start:
            kept = "; the pre-roll does not read these: its frame 0 kept"
        return f"re-tuned {what}{layout}{kept} ({self.seconds:.2f} s, {self.compiled})"

    @property
    def compiled(self) -> str:
        """ "N kernels compiled", or "nothing compiled"."""
        return f"{self.kernels_compiled} kernels compiled" if self.kernels_compiled else "nothing compiled"


class Effect:
    """A built preset (state): its scene, which simulates, and its view, which draws it (built the
    first time it is asked for). retune() gives it new values and restarts it, in place.

    tweaks: the effect is for tweaking (the studio): a scene that pre-rolls keeps its frame 0 (a
    snapshot, 2-3 ms; its kernels compile with the build), so that a re-tune of view parameters alone
    restores it instead of simulating the pre-roll again. A one-off render does not pay for it."""

    def __init__(self, preset: Preset, params, seed: int, fps: float = 30.0, integrator=None, tweaks: bool = False):
        self.preset, self.params, self.seed, self.fps, self.integrator = preset, params, seed, fps, integrator
        self.scene = None
        self._view = None
        self.tweaks = bool(tweaks)
        self._start = None  # a pre-rolled scene's frame 0, for re-tunes of what the pre-roll does not read

    def build_scene(self, start=None):
        """A fresh scene of the effect's parameters and seed (the preset's scene builder); its frame
        0 kept where the effect is for tweaking and the scene pre-rolls. start: a pre-rolled frame 0
        this scene's pre-roll would give (the parameters that changed are not read before frame 0):
        restored instead of simulating the pre-roll."""
        with scene_module.preroll_skipped() if start is not None else contextlib.nullcontext():
            scene = self.preset.scene(self.params, seed=self.seed, fps=self.fps, integrator=self.integrator)
        scene.meta.update(preset=self.preset.name, parameters=self.params.model_dump(mode="json"), seed=self.seed)
        if start is not None:
            scene.restore(start, checked=True)  # taken after the pre-roll's last checked step
            self._start = start
        else:
            self._start = scene.snapshot() if scene.preroll_frames and self.tweaks else None
        return scene

    def retune(self, changes=None, *, seed: int | None = None, toml=None, sets=()) -> Retune:
        """New parameter values and a new seed, in place, and back to frame 0: the scene is built
        again as a fresh one with these values would be, bit for bit, and compiles nothing (its
        kernels are shared by structure; see fx.program) unless its pools outgrow their arenas.

        changes: a dict of dotted names over the current values (or a whole parameter model);
        toml, sets: a TOML tree and --set strings over those; seed: a new seed (default: the same).
        """
        from fx.runtime import kernels_compiled

        start, compiled = time.perf_counter(), kernels_compiled()
        if isinstance(changes, parameter_trees.Params):
            params = changes
        else:
            current = parameter_trees.as_flat_dict(self.params)
            params = self.preset.parameters({**current, **(changes or {})}, toml, sets)
        new_seed = self.seed if seed is None else validate.seed("seed", seed)
        before, after = parameter_trees.as_flat_dict(self.params), parameter_trees.as_flat_dict(params)
        changed = {k: (before[k], after[k]) for k in after if before.get(k) != after[k]}
        leaves = parameter_trees.leaves(self.preset.params)
        layout = tuple(leaf.name for leaf in leaves if leaf.layout and leaf.name in changed)
        views = {leaf.name for leaf in leaves if leaf.view}
        unread = views | {leaf.name for leaf in leaves if leaf.after_preroll}  # not read before frame 0
        same_start = self._start is not None and new_seed == self.seed and unread >= changed.keys()
        keep = same_start and views >= changed.keys() and self.scene is not None  # None: the last build failed
        old_seed, self.params, self.seed = self.seed, params, new_seed
        if keep:  # the same scene as a fresh build: its frame 0, kept from the build, and the new view
            self._view = None
            self.scene.restore(self._start, checked=True)  # taken after the pre-roll's last checked step
            self.scene.meta["parameters"] = params.model_dump(mode="json")
        else:
            self.scene, self._view = None, None  # the old pools go back to their arenas first
            self.scene = self.build_scene(start=self._start if same_start else None)
        seconds = time.perf_counter() - start
        return Retune(
            changed, layout, new_seed != old_seed, kernels_compiled() - compiled, seconds, keep, same_start and not keep
        )

    def render(self, frames: int | None = None, size=(320, 240)):
        """The next `frames` frames (default: the preset's) as a render.animate.Animation, drawn from
        the state the effect is in, which they advance. In Jupyter the Animation shows inline."""
        from render.animate import Animation, render_frames

        count = self.preset.frames if frames is None else frames
        pair = isinstance(size, tuple | list) and len(size) == 2
        if not (pair and all(type(side) is int and 16 <= side <= 4096 for side in size)):  # as fx render --size
            raise ParameterError(f"size={size!r} is not allowed; use (width, height), each 16 to 4096 pixels")
        images, _ = render_frames(self.scene, self.view, count, tuple(size))
        return Animation(images, self.fps)

    def html(self) -> str:
        """The effect's animation from frame 0 at 320x240 as an <img> (what Jupyter shows); the effect is
        left at the frame it was at."""
        saved = self.scene.snapshot()
        self.retune()  # back to frame 0 with the same values (compiles nothing)
        try:
            return self.render().html()
        finally:
            self.scene.restore(saved)

    _repr_html_ = html

    @property
    def view(self):
        if self._view is None:
            self._view = self.preset.view(self.params, self.scene)
        return self._view

    def pool(self, name: str):
        """The scene's pool called `name`."""
        pools = self.scene.pools()
        if name not in pools:
            raise ParameterError(f"{self.preset.name} has no pool {name!r}; it has: {', '.join(pools)}")
        return pools[name]

    def emitter(self, name: str):
        """The scene's emitter called `name`."""
        return self.scene.emitter(name)

    def __repr__(self) -> str:
        return f"Effect({self.preset.name!r}, seed={self.seed}, frame={self.scene.frame})"
