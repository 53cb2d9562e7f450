"""`fx bench hair`: the ms of one frame of the hair preset's groom (render.Hair) at 512 x 512 (--size), pass by
pass (children, shadow map, visibility, resolve) and whole (raster and post), with shadows on and
off (target: the whole frame with shadows within HAIR_FRAME_TARGET ms).

The preset runs at its defaults (2000 guides x 24 nodes, 10 children a guide: 20,000 strands, 460,000
segments) for `--warm` frames, so the hair has draped and swings; then every pass is timed in turn,
repeat after repeat (the machine's load moves them alike), each between ti.sync() calls, after
one untimed frame (compiling). Medians are printed.
"""

import statistics
import time

HAIR_FRAME_TARGET = 60.0  # ms
SIZE = (512, 512)


def add_arguments(parser, count, size_type) -> None:
    parser.add_argument("--size", type=size_type, default=SIZE, help="WIDTHxHEIGHT (default 512x512)")
    parser.add_argument("--repeats", type=count, default=9, help="timed frames (default 9)")
    parser.add_argument("--warm", type=count, default=30, help="frames simulated first (default 30)")
    parser.add_argument("--threads", type=count, default=None, metavar="N", help="CPU worker threads")


def _ms(fn) -> float:
    import taichi as ti

    ti.sync()
    began = time.perf_counter()
    fn()
    ti.sync()
    return (time.perf_counter() - began) * 1e3


def run(args) -> int:
    import dataclasses

    import fx

    fx.init(threads=args.threads)
    import effects
    import render

    effect = effects.build("hair")
    for _ in range(args.warm):
        effect.scene.advance()
    view = effect.view
    hair = view.layers[0]
    unshadowed = render.View([dataclasses.replace(hair, shadows=False)], view.camera, view.look)
    renderer = render.renderer_for(*args.size)
    cam = view.camera.at(effect.scene.time).packed(*args.size)
    timings = {}
    for frame_view in (view, unshadowed):
        renderer.render(effect.scene, frame_view)  # compiles
    for _ in range(args.repeats):
        for name, step in hair.passes(renderer.raster, cam).items():
            timings.setdefault(name, []).append(_ms(step))
        for label, frame_view in (("shadows", view), ("no shadows", unshadowed)):
            timings.setdefault(f"whole frame, {label}", []).append(
                _ms(lambda v=frame_view: renderer.render(effect.scene, v))
            )
    import taichi as ti

    segments = hair.strand_count * (hair.nodes - 1)
    print(
        f"hair at {args.size[0]}x{args.size[1]}: {hair.strand_count} strands x {hair.nodes - 1} segments "
        f"({segments} segments), "
        f"{hair.guides.capacity // hair.nodes} guides, {hair.supersample}x{hair.supersample} subpixels, "
        f"medians of {args.repeats} frames, {ti.cfg.cpu_max_num_threads} threads"
    )
    for name, samples in timings.items():
        print(f"  {name:26s} {statistics.median(samples):7.1f} ms")
    whole = statistics.median(timings["whole frame, shadows"])
    verdict = "met" if whole <= HAIR_FRAME_TARGET else "NOT met"
    print(f"  the frame with shadows: {whole:.1f} ms (target {HAIR_FRAME_TARGET:g} ms): {verdict}")
    return 0
