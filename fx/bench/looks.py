"""`fx bench looks`: what each look feature of a preset costs in its frame time.

For every preset with declared looks (fx.Preset.looks: {feature: {"off" or "on": overrides}, or
{"with": overrides, "without": overrides} for a part of a feature on by default, such as a dry
floor under a wet one's reflections}) the default effect and the variants are built with the same seed and
simulated `--warm` frames; then, repeat after repeat and variant after variant in turn (so the
machine's load moves them alike), one frame of each is simulated and drawn at `--size` (640x360),
between ti.sync() calls, each variant by a renderer of its own. A feature's cost is the median
frame with it less the median frame without it, and its share that cost over the default frame
(over the frame with it, for a feature off by default; target: at most LOOK_SHARE_TARGET, or off
by default).
"""

import statistics

LOOK_SHARE_TARGET = 0.20
SIZE = (640, 360)


def add_arguments(parser, count, size_type, preset_names) -> None:
    parser.add_argument(
        "--presets", type=preset_names, default=None, metavar="A,B", help="(default: every preset with looks)"
    )
    parser.add_argument("--size", type=size_type, default=SIZE, help="WIDTHxHEIGHT (default 640x360)")
    parser.add_argument("--repeats", type=count, default=15, help="timed frames of each variant (default 15)")
    parser.add_argument("--warm", type=count, default=60, help="frames simulated first (default 60)")
    parser.add_argument("--threads", type=count, default=None, metavar="N", help="CPU worker threads")


def frame_ms(effect, renderer) -> float:
    """ms of simulating and drawing one frame of the effect."""
    from fx.bench import timing

    return 1e3 * timing.clock(lambda: (effect.scene.advance(), renderer.render(effect.scene, effect.view)))


def measure(name: str, size, repeats: int, warm: int) -> dict:
    """{variant: median ms a frame}: "default" and one per look feature, measured in turn."""
    import effects
    import render

    preset = effects.get(name)
    variants = {"default": {}}
    for label, toggle in preset.looks.items():
        for side, overrides in toggle.items():
            variants[f"{label}/{side}"] = overrides
    built = {label: effects.build(name, overrides, seed=0) for label, overrides in variants.items()}
    # a renderer each: what a layer keeps from frame to frame (the floor's trace) stays its own
    renderers = {label: render.Renderer(*size) for label in built}
    for label, effect in built.items():
        for _ in range(warm):
            effect.scene.advance()
        renderers[label].render(effect.scene, effect.view)  # compiles
    samples = {label: [] for label in built}
    for _ in range(repeats):
        for label, effect in built.items():
            samples[label].append(frame_ms(effect, renderers[label]))
    return {label: statistics.median(values) for label, values in samples.items()}


def table(name: str, medians: dict, looks: dict) -> list:
    """The report's lines for one preset: the default frame, then each feature's cost and share."""
    default = medians["default"]
    lines = [f"{name}: {default:.1f} ms a frame at its defaults (simulate and draw)"]
    for label, toggle in looks.items():
        on = "on" not in toggle
        if "off" in toggle:
            with_it, without = default, medians[f"{label}/off"]
        elif "on" in toggle:
            with_it, without = medians[f"{label}/on"], default
        else:
            with_it, without = medians[f"{label}/with"], medians[f"{label}/without"]
        cost = with_it - without
        share = cost / default if on else cost / with_it
        if share <= LOOK_SHARE_TARGET:
            verdict = "within 20 %"
        else:
            verdict = "ABOVE 20 %, on by default" if on else "above 20 %, off by default"
        state = "on" if on else "off"
        lines.append(f"  {label:18s} ({state:3s}) {cost:+7.1f} ms  {100 * share:5.1f} %  {verdict}")
    return lines


def run(args) -> int:
    import fx

    fx.init(threads=args.threads)
    import taichi as ti

    import effects

    names = args.presets or [n for n in effects.names() if effects.get(n).looks]
    print(
        f"look features at {args.size[0]}x{args.size[1]}: medians of {args.repeats} frames after {args.warm}, "
        f"variants in turn, {ti.cfg.cpu_max_num_threads} threads"
    )
    for name in names:
        print("\n".join(table(name, measure(name, args.size, args.repeats, args.warm), effects.get(name).looks)))
    return 0
