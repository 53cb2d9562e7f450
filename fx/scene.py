"""Scene: the frame loop of an effect, with no drawing in it (state: its simulations, emitters and
frame count advance; how it looks is a render.View of it).

Each frame, advance():

    1. the parents of the emitters' triggers are noted (who is alive), then the before_frame hooks
       run, f(scene) (kinematic drivers: move roots and colliders for the coming frame);
    2. every simulation steps once (dt = 1/fps);
    3. the triggers fire: every death and crossing of the frame, in the order they happened;
    4. every emitter spawns what its rate and bursts give for the frame, in the order given;
       then the trails;
    5. the after_frame hooks run (colour over life, anything that reads the new particles).

A hook may keep no state of its own between frames beyond the pools, the emitters and the frame
count: that is what snapshot() saves, and what makes restore() continue exactly.
"""

import contextlib
import contextvars
import math

from fx import snapshot as snapshots
from fx import validate
from fx.emitters import Emitter
from fx.errors import ParameterError
from fx.simulation import Simulation
from fx.state import Particles
from fx.triggers import FrameEvents

MAX_FPS = 240.0
MAX_FRAMES = 100_000  # frames one run renders or simulates at most
DEFAULT_SIZE = (512, 384)  # pixels, width x height, of a render when no size is given
_PREROLL_SKIPPED = contextvars.ContextVar("fx_preroll_skipped", default=False)


@contextlib.contextmanager
def preroll_skipped():
    """Scenes built inside stay at frame -preroll_frames, their pre-roll not simulated: for a caller
    that restores a pre-rolled frame 0 into them at once (fx.preset.Effect.retune)."""
    token = _PREROLL_SKIPPED.set(True)
    try:
        yield
    finally:
        _PREROLL_SKIPPED.reset(token)


class Scene:
    """Simulations, emitters and frame hooks at a frame rate (state: they advance).

    simulations: fx.Simulation list, stepped in order. emitters: fx.Emitter list (names unique),
    each spawning every frame by itself. before_frame, after_frame: callables f(scene). fps:
    frames per second, 1 to 240 (every simulation steps dt = 1/fps). pools: pools that are part of
    the state but that no simulation steps (a kinematic head). prewarm: s the scene runs before
    frame 0 (frames -N..-1 at scene times below 0, hooks and emitters included), so frame 0 shows
    an effect already under way; a simulation's own clock counts from its build, so it is ahead
    of the scene's by the pre-roll. meta: what built it ({"preset", "parameters", "seed"}),
    recorded in snapshots.
    """

    def __init__(
        self,
        simulations,
        emitters=(),
        *,
        before_frame=(),
        after_frame=(),
        fps: float = 30.0,
        pools=(),
        prewarm: float = 0.0,
        meta=None,
    ):
        self.simulations = _typed_list("simulations", simulations, Simulation, "fx.Simulation")
        self.emitters = _typed_list("emitters", emitters, Emitter, "fx.emitters.Emitter")
        self.extra_pools = _typed_list("pools", pools, Particles, "fx.Particles")
        names = [e.name for e in self.emitters]
        twice = sorted({n for n in names if names.count(n) > 1})
        if twice:
            raise ParameterError(f"emitter name {twice[0]!r} is used twice; give every emitter of a scene its own name")
        self.fps = validate.scalar("fps", fps, low=1.0, high=MAX_FPS)
        for sim in self.simulations:
            if abs(sim.dt * self.fps - 1.0) > 1e-9:
                raise ParameterError(f"a simulation steps dt={sim.dt:g} s; a {self.fps:g} fps scene needs dt = 1/fps")
        self.before_frame = list(before_frame)
        self.after_frame = list(after_frame)
        self.meta = dict(meta or {})
        self._events = FrameEvents(self.emitters)
        prewarm = validate.scalar("prewarm", prewarm, low=0.0, high=600.0)
        self.frame = -int(math.ceil(prewarm * self.fps - 1e-9))
        self.preroll_frames = -self.frame  # simulated before frame 0
        while self.frame < 0 and not _PREROLL_SKIPPED.get():
            self.advance()

    @property
    def time(self) -> float:
        """The scene's time in s: frame / fps."""
        return self.frame / self.fps

    @property
    def dt(self) -> float:
        return 1.0 / self.fps

    def advance(self) -> None:
        """One frame (see the module docstring)."""
        self._events.before()
        for hook in self.before_frame:
            hook(self)
        for sim in self.simulations:
            sim.step()
        self.frame += 1
        self._events.fire(self.dt)
        for emitter in self.emitters:
            emitter.emit(self.time - self.dt, self.dt)
        self._events.fire_trails(self.dt)
        for hook in self.after_frame:
            hook(self)

    def emitter(self, name: str) -> Emitter:
        """The scene's emitter called `name`."""
        for emitter in self.emitters:
            if emitter.name == name:
                return emitter
        raise ParameterError(
            f"no emitter {name!r} in this scene; it has: {', '.join(e.name for e in self.emitters) or 'none'}"
        )

    @property
    def dropped(self) -> int:
        """Particles the scene's emitters could not spawn because a pool was full."""
        return sum(emitter.dropped for emitter in self.emitters)

    def pools(self) -> dict:
        """Every particle pool of the scene by name (the simulations', the emitters', then the extra
        ones); a name used twice gets a suffix, "sparks", "sparks_2", in this fixed order."""
        named, seen = {}, set()
        everything = [sim.particles for sim in self.simulations] + [e.pool for e in self.emitters] + self.extra_pools
        for pool in everything:
            if id(pool) in seen:
                continue
            seen.add(id(pool))
            name, k = pool.name, 1
            while name in named:
                k += 1
                name = f"{pool.name}_{k}"
            named[name] = pool
        return named

    def counters(self) -> dict:
        """The host-side state: the frame and each emitter's counters, "emitter.NAME.COUNTER"."""
        out = {"frame": self.frame}
        for emitter in self.emitters:
            out.update({f"emitter.{emitter.name}.{key}": value for key, value in emitter.counters().items()})
        return out

    def snapshot(self) -> snapshots.Snapshot:
        """The whole scene's state now (pools, simulations, emitters, frame), with its meta."""
        meta = dict(self.meta, frame=self.frame, time=self.time, fps=self.fps)
        return snapshots.take(self.simulations, self.pools(), self.counters(), meta)

    def restore(self, snap: snapshots.Snapshot, checked: bool = False) -> None:
        """Continue from `snap` as if the run had never stopped (ParameterError if it does not fit:
        another preset, capacities, columns or emitters). checked: `snap` is this process's own, of a
        state its steps have checked for non-finite values, so the next step need not look at every
        particle's flags (as it does after loading a snapshot from elsewhere)."""
        pools = self.pools()
        snapshots.check_fits(snap, self.simulations, pools, self.meta)
        theirs = sorted({key.split(".")[1] for key in snap.counters if key.startswith("emitter.")})
        ours = sorted(e.name for e in self.emitters)
        if theirs != ours:
            raise ParameterError(f"the snapshot does not fit: it has emitters {theirs}, this scene has {ours}")
        snapshots.write_back(snap, self.simulations, pools, checked)
        for emitter in self.emitters:
            emitter.set_counters({key: snap.counters[f"emitter.{emitter.name}.{key}"] for key in emitter.counters()})
        self.frame = int(snap.counters["frame"])

    def __repr__(self) -> str:
        return (
            f"Scene(frame={self.frame}, fps={self.fps:g}, simulations={len(self.simulations)}, "
            f"emitters={[e.name for e in self.emitters]})"
        )


def _typed_list(name: str, values, kind, shown: str) -> list:
    if isinstance(values, (str, bytes)) or not hasattr(values, "__iter__"):
        raise ParameterError(f"{name}={values!r} is not allowed; pass a list of {shown}")
    values = list(values)
    for k, value in enumerate(values):
        if not isinstance(value, kind):
            raise ParameterError(f"{name}[{k}]={value!r} is not allowed; use {shown}")
    return values
