"""Per preset: the cheapest integrator and substep count that meets the accuracy the preset states
at its frame rate ("model only what a scene needs"), which should be its default, and its ms per
frame split into simulate, render and encode. PresetAccuracy describes the search.
"""

import dataclasses
import math
import statistics
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

from fx import stability
from fx.bench import timing
from fx.bench.problems import work_per_substep
from fx.errors import FxError
from fx.integrators import INTEGRATORS

LADDER = (1, 2, 3, 4, 6, 8, 12, 16, 24, 32, 48, 64, 96, 128, 192, 256)
FPS = 30.0


@dataclasses.dataclass(frozen=True)
class Candidate:
    integrator: str
    substeps: int
    auto: bool  # substeps is the scene's automatic count
    cost: int  # force evaluations per particle per frame

    @property
    def label(self) -> str:
        return f"{self.integrator} x {self.substeps}{' (auto)' if self.auto else ''}"


class PresetAccuracy:
    """The accuracy search of one preset; state: its scenes and runs.

    Each preset's accuracy contract (PRESET.accuracy) states tolerance_m (m: the largest position
    error it accepts for any particle at a frame time, about a quarter of a pixel at its default
    camera and size) and its default integrator and substeps ("auto": the fewest stable substeps,
    fx.stability); its bench sample (PRESET.bench) says what to run.

    1. Warm state: the preset (with the sample's small counts: per-particle accuracy does not
       depend on how many particles there are) runs the sample's warm frames, emitters and all,
       with RK4 at its automatic substeps (not the preset's own choice, which would make the start
       depend on what is being checked); the scene's state is saved.
    2. A configuration (integrator, S substeps per frame for every simulation) rebuilds the scene
       with that integrator, restores the saved state and runs the sample's horizon of frames (1 s;
       0.5 s for the chaotic ones: over longer, two runs that start almost alike drift apart by
       chaos, not by the step's error), hooks and all.
    3. Its error is the largest distance, over those frames and the particles alive at the warm
       state (and still alive in both runs), to the same particles in the reference run: RK4 at
       the sample's reference_factor x its own automatic substeps (its own error, against half
       that, is reported). Particles spawned later are left out: when they appear can depend on the step
       (a lifetime ends at a substep), which is not integration error.
    4. Cost: force evaluations per particle per frame, work_per_substep x S (deterministic, so a
       test can check the choice).
    5. Candidates per integrator: its automatic count (the fewest substeps within 90 % of the
       stability bound: the engine's safety margin is kept) and the larger counts of LADDER;
       methods a scene refuses (Exponential with springs, Euler on undamped oscillators) are
       skipped. choose() takes the cheapest candidate meeting the tolerance, ties to the smaller
       error.
    """

    def __init__(self, name: str, fps: float = FPS):
        import effects

        self.name, self.fps = name, fps
        self.preset = effects.get(name)
        sample = self.preset.bench
        self.overrides = sample.overrides
        self.tolerance = float(self.preset.accuracy.tolerance_m)
        self.horizon = sample.horizon
        self.reference_factor = sample.reference_factor
        self._scenes = {}
        # warm up with RK4 at its automatic substeps, whatever the preset's own choice, so the
        # state every candidate starts from does not depend on the choice being checked
        scene = self._scene("rk4")
        for _ in range(sample.warm_frames):
            scene.advance()
        self.warm = scene.snapshot()
        # the particles followed: those alive at the warm state, per simulation
        self.tracked = [set(sim.state()["id"].tolist()) for sim in scene.simulations]
        self._tracks = {}

    def _scene(self, integrator: str):
        import effects

        if integrator not in self._scenes:
            instance = INTEGRATORS[integrator]()
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                self._scenes[integrator] = effects.build(
                    self.name, self.overrides, seed=0, fps=self.fps, integrator=instance
                ).scene
        return self._scenes[integrator]

    def _restore(self, scene):
        scene.restore(self.warm)

    def auto_substeps(self, integrator: str) -> int | None:
        """The scene's automatic substep count with this integrator at the warm state (the largest
        over its simulations), or None if the scene refuses the integrator."""
        try:
            scene = self._scene(integrator)
            self._restore(scene)
            counts = []
            for sim in scene.simulations:
                report = sim.stability()
                counts.append(stability.auto_substeps(sim.dt, report.bound, report.monotone))
            return max(counts)
        except FxError:
            return None

    def candidates(self, integrator: str) -> list[Candidate]:
        auto = self.auto_substeps(integrator)
        if auto is None:
            return []
        work = work_per_substep(INTEGRATORS[integrator]())
        counts = [auto] + [s for s in LADDER if s > auto]
        return [Candidate(integrator, s, s == auto, work * s) for s in counts]

    def track(self, integrator: str, substeps: int):
        """Per frame of the horizon, per simulation: {id: position} of the tracked particles; None
        if the run is refused (unstable) or goes non-finite."""
        key = (integrator, substeps)
        if key in self._tracks:
            return self._tracks[key]
        scene = self._scene(integrator)
        self._restore(scene)
        result = []
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                for sim in scene.simulations:
                    sim.configure(substeps=substeps)  # StabilityError if S is beyond the bound
                for _ in range(self.horizon):
                    scene.advance()
                    frame = []
                    for sim, ids in zip(scene.simulations, self.tracked):
                        state = sim.state()
                        keep = np.isin(state["id"], list(ids)) if ids else np.zeros(len(state["id"]), bool)
                        frame.append(dict(zip(state["id"][keep].tolist(), state["pos"][keep].astype(np.float64))))
                    result.append(frame)
        except FxError:
            result = None
        self._tracks[key] = result
        return result

    @property
    def reference_substeps(self) -> int:
        return self.reference_factor * self.auto_substeps("rk4")

    def reference(self):
        """The reference track: RK4 at reference_factor x its automatic substeps."""
        return self.track("rk4", self.reference_substeps)

    def reference_error(self) -> float:
        """The reference's own error: its distance to the run at half its substeps."""
        return distance(self.reference(), self.track("rk4", self.reference_substeps // 2))

    def error(self, integrator: str, substeps: int) -> float:
        track = self.track(integrator, substeps)
        if track is None:
            return math.inf
        return distance(track, self.reference())


def distance(a, b) -> float:
    """Largest distance between the same particle (id, simulation) in two tracks, over frames."""
    if a is None or b is None:
        return math.inf
    worst = 0.0
    for frame_a, frame_b in zip(a, b):
        for pool_a, pool_b in zip(frame_a, frame_b):
            for pid in pool_a.keys() & pool_b.keys():
                worst = max(worst, float(np.linalg.norm(pool_a[pid] - pool_b[pid])))
    return worst


def choose(search: PresetAccuracy, log=None) -> tuple[Candidate | None, list[dict]]:
    """The cheapest candidate meeting the tolerance (ties: the smaller error) and every evaluated
    candidate as a row. Candidates are tried from the cheapest up; the search stops after the
    first cost level that has a candidate meeting the tolerance."""
    pool = [c for name in INTEGRATORS for c in search.candidates(name)]
    order = list(INTEGRATORS)
    pool.sort(key=lambda c: (c.cost, order.index(c.integrator), c.substeps))
    rows, best, best_error = [], None, math.inf
    for c in pool:
        if best is not None and c.cost > best.cost:
            break
        err = search.error(c.integrator, c.substeps)
        ok = err <= search.tolerance
        rows.append(
            dict(
                preset=search.name,
                integrator=c.integrator,
                substeps=c.substeps,
                auto=int(c.auto),
                cost=c.cost,
                error=err,
                tolerance=search.tolerance,
                meets=int(ok),
            )
        )
        if log:
            log(f"  {search.name:<9} {c.label:<28} cost {c.cost:>4}  error {err:.3g} m {'ok' if ok else ''}")
        if ok and err < best_error:
            best, best_error = c, err
    return best, rows


def default_choice(search: PresetAccuracy) -> Candidate:
    """The preset's own default (its accuracy contract's integrator and substeps) as a candidate at
    the warm state."""
    name, substeps = search.preset.accuracy.integrator, search.preset.accuracy.substeps
    auto = search.auto_substeps(name)
    count = auto if substeps == "auto" else max(int(substeps), auto)  # a count is a floor (fx.Accuracy)
    return Candidate(name, count, count == auto, work_per_substep(INTEGRATORS[name]()) * count)


def next_cheaper(search: PresetAccuracy, default: Candidate) -> list[Candidate]:
    """Per integrator, its most expensive candidate that costs less than the default (or the same,
    for other integrators: a tie must not be better)."""
    out = []
    for name in INTEGRATORS:
        cands = [
            c
            for c in search.candidates(name)
            if c.cost < default.cost or (c.cost == default.cost and name != default.integrator)
        ]
        if cands:
            out.append(max(cands, key=lambda c: (c.cost, c.substeps)))
    return out


# ------------------------------------------------------------------ ms per frame


def frame_split(name: str, frames: int, size=(512, 384), warm: int = 40, renderer=None) -> dict:
    """ms per frame of the preset at its defaults: simulate (advance + sync), render (to a u8
    frame), encode (GIF, per frame); median and spread over `frames` frames after `warm` untimed
    ones (the first of which compile every kernel), encode over 5 writes of those frames. A
    renderer of that size can be shared between presets (its kernels then compile once)."""
    import effects
    import render
    from render import writers

    effect = effects.build(name, seed=0)
    scene, view = effect.scene, effect.view
    renderer = renderer or render.Renderer(*size)
    for k in range(warm):
        scene.advance()
        if k < 2:
            renderer.render(scene, view)
    simulate, draw, images = [], [], []
    for _ in range(frames):
        simulate.append(timing.clock(scene.advance))
        start = time.perf_counter()
        images.append(renderer.render(scene, view))  # returns the u8 frame: nothing left to sync
        draw.append(time.perf_counter() - start)
    encode = []
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(5):
            write = timing.clock(
                lambda: writers.write(Path(tmp) / "bench.gif", np.stack(images), scene.fps), sync=False
            )
            encode.append(write / frames)
    particles = sum(sim.particles.count for sim in scene.simulations)
    row = dict(
        preset=name,
        frames=frames,
        particles=particles,
        width=size[0],
        height=size[1],
        integrator=scene.simulations[0].integrator.name,
        substeps=max(sim.substeps for sim in scene.simulations),
    )
    for key, samples in (("simulate", simulate), ("render", draw), ("encode", encode)):
        row[f"{key}_ms"] = 1e3 * statistics.median(samples)
        row[f"{key}_min"] = 1e3 * min(samples)
        row[f"{key}_max"] = 1e3 * max(samples)
    return row
