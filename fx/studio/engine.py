"""The studio's engine: everything that touches Taichi, on the thread that called fx.init (Taichi
refuses to build fields from any other), fed by a queue from the web server's thread.

Each preset (and fps) keeps one warm Effect: a change re-tunes it in place, which compiles nothing
when only values change, and restarts it at frame 0. A preview streams every frame as it is drawn,
as JPEG; it checks before each frame whether its session has asked for something newer, and stops
if so, so a drag never waits for the renders of the positions it passed.
"""

import dataclasses
import io
import queue
import struct
import sys
import time
import traceback
from pathlib import Path

import numpy as np

from fx.errors import FxError

FRAME_HEADER = struct.Struct("<III")  # request id, frame index, frame count; the JPEG follows
JPEG_QUALITY = 88
PROGRESS_EVERY = 4  # frames between a render's progress messages
YIELD_S = 0.002  # s: how often a job hands the GIL to the server's thread at the most
WARM_FRAMES = 5  # preview frames the start-up warm-up draws: every kernel of a preset's loop has run by then


def jpeg(frame: np.ndarray) -> bytes:
    """An (H, W, 3) u8 frame as JPEG bytes (about 1 ms at 320x240)."""
    from PIL import Image

    buffer = io.BytesIO()
    Image.fromarray(frame).save(buffer, format="JPEG", quality=JPEG_QUALITY)
    return buffer.getvalue()


class Cancelled(Exception):
    """A render or snapshot its page cancelled, or whose page went away."""


class Session:
    """One page's connection (state): the id of its newest preview, which older ones yield to, whether
    it asked to cancel its render or has gone, the values its last preview showed (a re-tune's summary
    is told against them, not against another page's), and send(message), which the engine calls from
    its thread (dict: JSON; bytes: a frame)."""

    def __init__(self, send, latest: int = -1):
        self.send = send
        self.latest = latest
        self.preset = None  # the preset key it shows (the file watcher tells it of reloads)
        self.shown = None  # (preset key, values, seed) of its last preview
        self.cancelled: set = set()  # ids of its renders and snapshots it asked to stop
        self.closed = False

    def superseded(self, request_id: int) -> bool:
        _let_the_server_read()
        return self.closed or self.latest != request_id

    def check_cancelled(self, request_id: int) -> None:
        _let_the_server_read()
        if self.closed or request_id in self.cancelled:
            raise Cancelled()


def _let_the_server_read() -> None:
    """Hand the GIL to the server's thread, which reads the pages' messages and sends the frames,
    before a job asks whether a newer message came (once a frame, at most every YIELD_S). A job's loop
    holds the GIL but for the switch interval, and each of the server's sends and reads waits for it
    again: a cancel sent during a render took 1 to 20 s to be read, or was never read before it
    finished (measured). time.sleep(0) costs 75-100 us here (the kernel's timer slack): a snapshot's
    frames, which only simulate, can be shorter than that."""
    global _yielded_at
    if time.perf_counter() - _yielded_at >= YIELD_S:
        time.sleep(0)
        _yielded_at = time.perf_counter()


_yielded_at = 0.0  # when the engine's thread last handed over the GIL (it alone calls the above)


class Engine:
    """The warm effects and the job queue (state). run_forever() on the fx.init thread does the work;
    submit() from any thread queues it. presets: key -> Preset, read by the server's thread."""

    def __init__(self, presets: dict, out_dir: Path):
        self.presets = dict(presets)
        self.out_dir = Path(out_dir)
        self._effects: dict = {}  # preset key -> its one warm Effect (another fps builds anew, in its place)
        self._jobs: queue.Queue = queue.Queue()

    def submit(self, job, *args) -> None:
        self._jobs.put((job, args))

    def run_forever(self, stopped) -> None:
        """Do queued jobs until stopped() is true (checked every 0.2 s)."""
        while not stopped():
            try:
                job, args = self._jobs.get(timeout=0.2)
            except queue.Empty:
                continue
            try:
                job(*args)
            except (Exception, SystemExit):  # a job reports its own errors; this is a bug's last line of defence
                traceback.print_exc(file=sys.stderr)

    # jobs: each reports to its session and never raises

    def warm(self, key: str) -> None:
        """Build a preset at its defaults and draw its first WARM_FRAMES preview frames: the page's
        first preview then compiles nothing (the presets' emitters first spawn on frame 1)."""
        from fx.studio import requests

        preset = self.presets[key]
        request = requests.Request(
            "preview", 0, key, preset, preset.parameters(), 0, WARM_FRAMES, 30.0, requests.PREVIEW_SIZE
        )
        self.preview(Session(lambda message: None, latest=0), request)

    def preview(self, session: Session, request) -> None:
        """Re-tune and stream request.frames frames at request.size, as JPEG, while still the newest."""
        if session.superseded(request.id):
            return
        from fx.runtime import kernels_compiled

        with _reported(session, request):
            start, compiled = time.perf_counter(), kernels_compiled()
            effect, summary = self._tuned(request, session.shown)
            session.shown = (request.preset, request.values, request.seed)
            session.send({"type": "tuned", "id": request.id, **summary})
            from render.renderer import renderer_for

            renderer = renderer_for(*request.size)
            view = effect.view.preview  # a layer's draft where it has one (hair: fewer children)
            frame = np.empty((request.size[1], request.size[0], 3), dtype=np.uint8)
            for k in range(request.frames):
                if session.superseded(request.id):
                    return
                effect.scene.advance()
                renderer.render(effect.scene, view, frame)
                session.send(FRAME_HEADER.pack(request.id, k, request.frames) + jpeg(frame))
            seconds, kernels = time.perf_counter() - start, kernels_compiled() - compiled
            session.send({"type": "done", "id": request.id, "seconds": seconds, "kernels": kernels})

    def render(self, session: Session, request) -> None:
        """The full-size output into the output folder (atomically), with progress."""
        from render import writers
        from render.animate import check_memory, render_frames

        with _reported(session, request):
            session.check_cancelled(request.id)  # its page went away while it waited
            start = time.perf_counter()
            name = f"{request.model.name}.{request.format}"
            path = self.out_dir / name
            writers.check_output(path, create_folder=True, size=request.size)
            check_memory(request.frames, request.size)
            effect, _ = self._tuned(request)

            def progress(done: int) -> None:
                session.check_cancelled(request.id)
                if done % PROGRESS_EVERY == 0 or done == request.frames:
                    session.send({"type": "progress", "id": request.id, "done": done, "total": request.frames})

            images, _ = render_frames(effect.scene, effect.view, request.frames, request.size, on_frame=progress)
            session.send(
                {
                    "type": "progress",
                    "id": request.id,
                    "done": request.frames,
                    "total": request.frames,
                    "stage": "encoding",
                }
            )
            self.out_dir.mkdir(exist_ok=True)
            files = writers.write(path, images, request.fps)
            self._written(session, request, files, start)

    def snapshot(self, session: Session, request) -> None:
        """The state after request.frame frames, as a snapshot file in the output folder."""
        import fx
        from fx import snapshot

        with _reported(session, request):
            session.check_cancelled(request.id)
            start = time.perf_counter()
            path = self.out_dir / f"{request.model.name}-frame{request.frame}.npz"
            snapshot.check_output(path, create_folder=True)
            effect, _ = self._tuned(request)
            for _ in range(request.frame):
                session.check_cancelled(request.id)
                effect.scene.advance()
            self.out_dir.mkdir(exist_ok=True)
            fx.save(effect.scene.snapshot(), path)
            self._written(session, request, [path], start)

    def reload(self, key: str, on_done) -> None:
        """Load an effect file again after an edit; tell the sessions that show it (on_done(key,
        error), error None on success); a file that no longer loads keeps its last good preset."""
        import effects

        try:
            preset = effects.load_file(key)
        except FxError as error:
            on_done(key, str(error))
            return
        if preset is not self.presets.get(key):
            self.presets[key] = preset
            self._effects.pop(key, None)
        on_done(key, None)

    def _tuned(self, request, shown=None):
        """The preset's warm effect re-tuned to the request (built on first use, or when the fps or the
        effect file changed): (effect, summary). shown: (preset key, values, seed) the page saw last,
        which the summary's "what changed" is told against."""
        effect = self._effects.get(request.preset)
        preset = request.model  # the one the request was checked against, even if a reload came since
        if effect is None or effect.preset is not preset or effect.fps != request.fps:
            start = time.perf_counter()
            effect = self._effects[request.preset] = preset.build_from(
                request.params, seed=request.seed, fps=request.fps, tweaks=True
            )
            seconds = time.perf_counter() - start
            summary = f"built {preset.name} ({seconds:.2f} s; its kernels compile as the first frame draws)"
            return effect, {"built": True, "layout": [], "seconds": seconds, "summary": summary}
        record = effect.retune(request.params, seed=request.seed)
        summary = {"built": False, "layout": list(record.layout), "kernels": record.kernels_compiled}
        if shown is None or shown[0] != request.preset:  # the page's first look: nothing of its own changed
            said = f"{preset.name} from the warm effect ({record.seconds:.2f} s, {record.compiled})"
            return effect, dict(summary, seconds=record.seconds, summary=said)
        before, now = shown[1], request.values  # what this page changed, not what the effect had
        changed = {k: (before.get(k), v) for k, v in now.items() if before.get(k) != v}
        record = dataclasses.replace(record, changed=changed, seed_changed=shown[2] != request.seed)
        return effect, dict(summary, seconds=record.seconds, summary=str(record))

    def _written(self, session: Session, request, files, start: float) -> None:
        paths = [str(path) for path in files]
        session.send(
            {
                "type": "written",
                "id": request.id,
                "kind": request.kind,
                "paths": paths,
                "urls": [f"/out/{Path(path).name}" for path in paths],
                "seconds": time.perf_counter() - start,
            }
        )


class _reported:
    """A job's errors as messages to its session: an fx error's one line (and the parameter it is
    about); anything else as an internal error, with its traceback on the server's stderr."""

    def __init__(self, session: Session, request):
        self.session, self.request = session, request

    def __enter__(self):
        return self

    def __exit__(self, kind, error, tb):
        if error is None or not isinstance(error, Exception | SystemExit):
            return False
        message = {"type": "error", "id": self.request.id, "kind": self.request.kind}
        from_file = self.request.model.source is not None
        if isinstance(error, Cancelled):
            message.update(type="cancelled")
        elif isinstance(error, FxError):
            message.update(message=str(error), key=getattr(error, "key", None), error=type(error).__name__)
        elif from_file:  # the effect file's own code failed: its message, and the file and line as given
            import effects

            failure = effects.failure(self.request.preset, error)
            message.update(message=str(failure), key=None, error=type(error).__name__)
        else:
            traceback.print_exception(kind, error, tb, file=sys.stderr)
            message.update(message=f"internal error: {type(error).__name__}: {error}", key=None, error="internal")
        self.session.send(message)
        return True
