"""`fx bench encode` and the report's encoding section: per preset (at its defaults, 512 x 384), the
ms per frame of every writer on the same frames, the GIF palette against Pillow's per-frame
quantisation (time, and PSNR against the true-colour frames), and the bloom's ms per frame and its
share of the frame's render.

- Writers: each writes the preset's frames to a temporary folder, after one untimed round; they
  take turns within each repeat, in an order rotated every repeat, so a burst of load hits them
  alike; ms per frame is the median over the repeats of a write's time / frames. Rows marked
  "(before)" are the settings these writers replaced, measured beside them: Pillow's per-frame
  palettes through imageio for GIF, zlib level 6 for PNG, CRF 10 at x264's medium preset for MP4.
- PSNR (dB) = 10 log10(255^2 / MSE) over every pixel and channel of the frames, read back from the
  file (for the palettes: from the paletted frames).
- Bloom: each frame is rendered with the preset's look and with its bloom off, in turn; bloom ms is
  the median of the differences, its share that over the median render with bloom.
"""

import contextlib
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

SIZE = (512, 384)
FULL = dict(frames=60, warm=30, repeats=3)
QUICK = dict(frames=8, warm=3, repeats=1)


def add_arguments(parser, count_type, presets_type) -> None:
    """The options of `fx bench encode` (count_type: the CLI's >= 1 parser; presets_type: names)."""
    parser.add_argument("--frames", type=count_type, default=FULL["frames"], help="frames per preset (default 60)")
    parser.add_argument("--warm", type=count_type, default=FULL["warm"], help="frames simulated first (default 30)")
    parser.add_argument("--repeats", type=count_type, default=FULL["repeats"], help="writes of each (default 3)")
    parser.add_argument("--presets", type=presets_type, default=None, metavar="A,B", help="(default: all five)")
    parser.add_argument("--threads", type=count_type, default=None, metavar="N", help="CPU worker threads")


# ------------------------------------------------------------------ frames and bloom


def render_frames(name: str, frames: int, warm: int, renderer) -> tuple[np.ndarray, dict]:
    """The preset's frames after `warm` untimed ones, and its bloom row (render_ms, bloom_ms, share)."""
    import dataclasses

    import effects
    import render

    effect = effects.build(name, seed=0)
    scene, view = effect.scene, effect.view
    look = view.look
    plain = render.View(view.layers, view.camera, dataclasses.replace(look, bloom=0.0))
    for k in range(warm):
        scene.advance()
        if k < 2:  # compile both looks' kernels outside the timing
            renderer.render(scene, view), renderer.render(scene, plain)
    images, with_bloom, differences = [], [], []
    for k in range(frames):
        scene.advance()
        pair = {}
        for which in ("bloom", "plain") if k % 2 == 0 else ("plain", "bloom"):
            start = time.perf_counter()
            image = renderer.render(scene, view if which == "bloom" else plain)
            pair[which] = time.perf_counter() - start
            if which == "bloom":
                images.append(image)
        with_bloom.append(pair["bloom"])
        differences.append(pair["bloom"] - pair["plain"])
    render_ms = 1e3 * statistics.median(with_bloom)
    bloom_ms = 1e3 * statistics.median(differences) if look.bloom > 0 else 0.0
    row = dict(preset=name, bloom=look.bloom, render_ms=render_ms, bloom_ms=bloom_ms, share=bloom_ms / render_ms)
    return np.stack(images), row


# ------------------------------------------------------------------ the cases


def _read_back(path: Path) -> np.ndarray:
    """Every frame of an animated GIF, WebP or MP4 as (n, H, W, 3) u8."""
    if path.suffix == ".mp4":
        import imageio.v2 as iio2

        return np.stack(iio2.mimread(path, format="FFMPEG", memtest=False))
    from PIL import Image, ImageSequence

    with Image.open(path) as image:
        return np.stack([np.asarray(frame.convert("RGB")) for frame in ImageSequence.Iterator(image)])


def _before(kind: str, folder: Path, frames: np.ndarray, fps: float) -> Path:
    """The writer these replaced, for the reference rows."""
    import imageio.v2 as iio2
    import imageio.v3 as iio

    from render import writers

    if kind == "gif":
        kept, delays = writers.frame_delays(len(frames), fps, 10, writers.MIN_GIF_DELAY_MS)
        iio.imwrite(folder / "before.gif", frames[kept], duration=delays, loop=0)
        return folder / "before.gif"
    if kind == "png":
        for k, frame in enumerate(frames):
            iio.imwrite(folder / f"before_{k:04d}.png", frame)
        return folder / "before_0000.png"
    iio2.mimwrite(folder / "before.mp4", list(frames), fps=fps, codec="libx264", quality=8, macro_block_size=2)
    return folder / "before.mp4"


def writer_cases(folder: Path, frames: np.ndarray, fps: float) -> dict:
    """case -> (a function that writes and returns the path it wrote, the format)."""
    from render import writers

    def ours(name):
        return lambda: writers.write(folder / name, frames, fps)[0]

    cases = {
        "gif": (ours("a.gif"), "gif"),
        "gif, Pillow per frame (before)": (lambda: _before("gif", folder, frames, fps), "gif"),
        "png": (ours("a.png"), "png"),
        "png, zlib 6 (before)": (lambda: _before("png", folder, frames, fps), "png"),
        "webp": (ours("a.webp"), "webp"),
    }
    with contextlib.suppress(ImportError):
        import imageio_ffmpeg  # noqa: F401

        cases["mp4"] = (ours("a.mp4"), "mp4")
        cases["mp4, CRF 10 medium (before)"] = (lambda: _before("mp4", folder, frames, fps), "mp4")
    return cases


def palette_cases(frames: np.ndarray) -> dict:
    """case -> (a function that quantises the frames and returns them as paletted RGB, None)."""
    from PIL import Image

    from render import palette

    def pillow():
        images = [Image.fromarray(frame).convert("P", palette=Image.Palette.ADAPTIVE) for frame in frames]
        return lambda: np.stack([np.asarray(image.convert("RGB")) for image in images])

    def ours():
        indices, palettes = palette.quantize(frames)
        return lambda: palette.rgb(indices, palettes)

    return {"palette: Pillow per frame": (pillow, None), "palette: render.palette": (ours, None)}


# ------------------------------------------------------------------ measuring


def _files(path: Path) -> list[Path]:
    """The files a write made: the file, or a PNG sequence's frames."""
    if path.suffix == ".png":
        return sorted(path.parent.glob(path.stem.rsplit("_", 1)[0] + "_[0-9]*.png"))
    return [path]


def _decoded(path_or_result, kind) -> np.ndarray:
    if kind is None:
        return path_or_result()  # a palette case: its paletted frames
    if kind == "png":
        import imageio.v3 as iio

        return np.stack([iio.imread(f) for f in _files(path_or_result)])
    return _read_back(path_or_result)


def timed_rounds(cases: dict, repeats: int) -> tuple[dict, dict]:
    """(case -> seconds of each repeat, case -> the last result): one untimed round first (Taichi's
    compilation, ffmpeg's start), then `repeats` rounds, the cases taking turns in an order rotated
    every round."""
    results, samples = {}, {case: [] for case in cases}
    names = list(cases)
    for case in names:
        results[case] = cases[case][0]()
    for repeat in range(repeats):
        shift = repeat % len(names)
        for case in names[shift:] + names[:shift]:
            start = time.perf_counter()
            results[case] = cases[case][0]()
            samples[case].append(time.perf_counter() - start)
    return samples, results


def measure(name: str, frames: np.ndarray, fps: float, repeats: int) -> list[dict]:
    """One row per writer and palette case of the preset's frames: ms per frame (median, min, max),
    MB written, PSNR of what it wrote against the frames."""
    from render import palette

    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        cases = {**writer_cases(Path(tmp), frames, fps), **palette_cases(frames)}
        samples, results = timed_rounds(cases, repeats)
        for case, (_, kind) in cases.items():
            per_frame = [1e3 * t / len(frames) for t in samples[case]]
            decoded = _decoded(results[case], kind)
            files = _files(results[case]) if kind else []
            rows.append(
                dict(
                    preset=name,
                    case=case,
                    format=kind or "palette",
                    ms=statistics.median(per_frame),
                    ms_min=min(per_frame),
                    ms_max=max(per_frame),
                    mb=sum(f.stat().st_size for f in files) / 1e6 if files else "",
                    psnr=palette.psnr(frames, decoded) if len(decoded) == len(frames) else "",
                    frames=len(frames),
                )
            )
    return rows


def run_all(names, frames: int, warm: int, repeats: int, log=None) -> tuple[list[dict], list[dict]]:
    """(writer and palette rows, bloom rows) of every preset in names, one shared renderer."""
    import render

    renderer = render.Renderer(*SIZE)
    rows, blooms = [], []
    for name in names:
        if log:
            log(f"  encode: {name}")
        images, bloom = render_frames(name, frames, warm, renderer)
        blooms.append(bloom)
        rows += measure(name, images, 30.0, repeats)
    return rows, blooms


# ------------------------------------------------------------------ printing


def _psnr(value) -> str:
    if value == "":
        return "-"
    return "exact" if value == float("inf") else f"{value:.2f}"


def psnr_gain(ours: float, theirs: float) -> float:
    """ours - theirs in dB; 0 where both are exact (inf)."""
    return 0.0 if ours == theirs else ours - theirs


def table(rows: list[dict], blooms: list[dict]) -> list[str]:
    """`fx bench encode`'s printed summary."""
    lines = [f"{'preset':<10} {'case':<32} {'ms/frame':>9} {'spread':>13} {'MB':>7} {'PSNR dB':>9}"]
    for r in rows:
        spread = f"{r['ms_min']:.2f}..{r['ms_max']:.2f}"
        mb = f"{r['mb']:.2f}" if r["mb"] != "" else "-"
        lines.append(f"{r['preset']:<10} {r['case']:<32} {r['ms']:9.2f} {spread:>13} {mb:>7} {_psnr(r['psnr']):>9}")
    lines += ["", "GIF palette, per preset: Pillow per frame against render.palette"]
    for name in dict.fromkeys(r["preset"] for r in rows):
        cases = {r["case"]: r for r in rows if r["preset"] == name}
        pillow, ours = cases["palette: Pillow per frame"], cases["palette: render.palette"]
        lines.append(
            f"  {name:<10} {pillow['ms']:6.2f} ms, PSNR {_psnr(pillow['psnr'])}  ->  {ours['ms']:5.2f} ms, PSNR "
            f"{_psnr(ours['psnr'])}: {pillow['ms'] / ours['ms']:.1f}x as fast, "
            f"{psnr_gain(ours['psnr'], pillow['psnr']):+.2f} dB"
        )
    lines += ["", "Bloom, per preset: ms per frame and share of the frame's render (render ms with bloom)"]
    for b in blooms:
        cost = f"{b['bloom_ms']:.2f} ms, {b['share']:.2f} of {b['render_ms']:.2f} ms" if b["bloom"] > 0 else "off"
        lines.append(f"  {b['preset']:<10} {cost}")
    return lines


def run(args) -> int:
    """`fx bench encode` from parsed arguments."""
    import effects
    import fx
    from fx.bench import speed

    fx.init(threads=args.threads)
    names = args.presets or effects.names()
    rows, blooms = run_all(names, args.frames, args.warm, args.repeats)
    print(
        f"encode benchmark: {args.frames} frames of each preset at {SIZE[0]}x{SIZE[1]} after {args.warm}, "
        f"median of {args.repeats} writes, interleaved; spread is min..max; {speed.versions()}"
    )
    print()
    print("\n".join(table(rows, blooms)))
    return 0
