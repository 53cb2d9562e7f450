"""What animate() draws: a scene of simulations, drawing layers, a camera and a look.

A Scene is the live description a preset builds (state: its simulations advance). Each frame,
advance() runs the frame's hooks (emitters) and steps every simulation by one frame; the renderer
then draws each Layer in order: opaque quads first, translucent sprites composited over them,
additive light on top.
"""

import dataclasses

from fx import snapshot as snapshots
from fx import validate
from fx.errors import ParameterError
from render.camera import Camera, CameraPath
from render.post import Look

KINDS = ("points", "streaks", "strands", "quads", "translucent")


@dataclasses.dataclass
class Layer:
    """How to draw one particle pool (parameters).

    kind: one of KINDS. color: linear RGB, or "column" for the pool's color column. energy: light
    per particle (points, streaks: summed over pixels, in units of a 512-pixel-high frame; strands:
    radiance per px^2; quads: a brightness factor). size: world radius in m, or "column".
    shutter: streak length as a fraction of the frame time. width: strand width in m. nodes:
    particles per strand (strands are consecutive slots). root, tip: strand colours.
    half_size: (w/2, h/2) of a quad in m. light: direction towards the light (quads).
    ambient: unlit fraction of a quad's shade. alpha: peak opacity of a translucent sprite.
    falloff: m, points and streaks farther than this from the camera dim as (falloff / depth)^2,
    as lit objects do (rain, splashes); 0 keeps every particle's light (glowing sparks).
    """

    particles: object
    kind: str = "points"
    color: object = (1.0, 1.0, 1.0)
    energy: float = 1.0
    size: object = 0.01
    shutter: float = 0.5
    width: float = 0.002
    nodes: int = 2
    root: tuple = (1.0, 1.0, 1.0)
    tip: tuple = (1.0, 1.0, 1.0)
    half_size: tuple = (0.01, 0.01)
    light: tuple = (0.3, 1.0, 0.5)
    ambient: float = 0.25
    alpha: float = 0.5
    filter: str = "smooth"
    falloff: float = 0.0

    def __post_init__(self):
        validate.choice("kind", self.kind, KINDS)
        validate.choice("filter", self.filter, ("smooth", "nearest"))
        columns = getattr(self.particles, "columns", None)
        if columns is None:
            raise ParameterError(f"particles={self.particles!r} is not allowed; pass an fx.Particles pool")
        for name, value in (("color", self.color), ("size", self.size)):
            if value == "column" and name not in columns:
                raise ParameterError(f"{name}='column' needs the pool's {name} column; it has: {', '.join(columns) or 'none'}")
        if self.kind == "quads":
            for name in ("orientation", "color"):
                if name not in columns:
                    raise ParameterError(f"quads need the pool's {name} column; it has: {', '.join(columns) or 'none'}")
        if self.color != "column":
            self.color = validate.vector3("color", self.color)
        if self.size != "column":
            self.size = validate.scalar("size", self.size, low=0.0)
        validate.scalar("energy", self.energy, low=0.0)
        validate.scalar("shutter", self.shutter, low=0.0, high=1.0)
        validate.scalar("falloff", self.falloff, low=0.0)
        validate.integer("nodes", self.nodes, low=2)
        if self.kind == "strands" and self.particles.capacity % self.nodes:
            raise ParameterError(f"nodes={self.nodes} does not divide the pool's capacity {self.particles.capacity}")


class Scene:
    """Simulations, layers, camera and look at a frame rate (state: the simulations advance).

    before_frame, after_frame: callables f(scene) run at the start and end of every frame
    (emitters, sub-emitters on death, colour over life). emitters: the scene's fx Emitters (their
    counters are part of its state). meta: what built it ({"preset", "parameters", "seed"}),
    recorded in snapshots.

    The hooks may keep no state of their own between frames beyond the pools, the emitters and
    the frame count: that is what snapshot() saves, and what makes restore() continue exactly.
    """

    def __init__(self, simulations, layers, camera, look=None, fps: float = 30.0, before_frame=(), after_frame=()):
        self.simulations = list(simulations)
        self.layers = list(layers)
        if not isinstance(camera, (Camera, CameraPath)):
            raise ParameterError(f"camera={camera!r} is not allowed; use render.Camera or render.CameraPath")
        self.camera = camera
        self.look = Look() if look is None else look
        self.fps = validate.scalar("fps", fps, low=1.0, high=240.0)
        self.before_frame = list(before_frame)
        self.after_frame = list(after_frame)
        self.emitters = []
        self.frame = 0
        self.meta = {}
        for sim in self.simulations:
            if abs(sim.dt * self.fps - 1.0) > 1e-9:
                raise ParameterError(f"a simulation steps dt={sim.dt:g} s; a {self.fps:g} fps scene needs dt = 1/fps")

    @property
    def time(self) -> float:
        return self.frame / self.fps

    def advance(self) -> None:
        """One frame: the before hooks, one step of every simulation, the after hooks."""
        for hook in self.before_frame:
            hook(self)
        for sim in self.simulations:
            sim.step()
        self.frame += 1
        for hook in self.after_frame:
            hook(self)

    @property
    def dropped(self) -> int:
        """Particles the scene's emitters could not spawn because a pool was full."""
        return sum(emitter.dropped for emitter in self.emitters)

    def pools(self) -> dict:
        """Every particle pool of the scene by name (the simulations' first, then the layers'); a
        name used twice gets a suffix, "sparks", "sparks_2", in this fixed order."""
        named, seen = {}, set()
        for pool in [sim.particles for sim in self.simulations] + [layer.particles for layer in self.layers]:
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
        """The host-side state: the frame and each emitter's counters."""
        out = {"frame": self.frame}
        for k, emitter in enumerate(self.emitters):
            out.update({f"emitter{k}.{name}": value for name, value in emitter.counters().items()})
        return out

    def snapshot(self) -> snapshots.Snapshot:
        """The whole scene's state now (pools, simulations, emitters, frame), with its meta."""
        meta = dict(self.meta, frame=self.frame, time=self.time, fps=self.fps)
        return snapshots.take(self.simulations, self.pools(), self.counters(), meta)

    def restore(self, snap: snapshots.Snapshot) -> None:
        """Continue from `snap` as if the run had never stopped (ParameterError if it does not fit:
        another preset, capacities or columns)."""
        pools = self.pools()
        snapshots.check_fits(snap, self.simulations, pools, self.meta)
        emitter_keys = sorted(k for k in snap.counters if k.startswith("emitter"))
        if len(emitter_keys) != 3 * len(self.emitters):
            raise ParameterError(f"the snapshot does not fit: it has {len(emitter_keys) // 3} emitters, "
                                 f"this scene has {len(self.emitters)}")
        snapshots.write_back(snap, self.simulations, pools)
        for k, emitter in enumerate(self.emitters):
            emitter.set_counters({name: snap.counters[f"emitter{k}.{name}"] for name in ("spawned", "dropped", "carry")})
        self.frame = int(snap.counters["frame"])
