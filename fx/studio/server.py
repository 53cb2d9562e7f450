"""The studio's web app (Starlette): the page and its two files, the presets' parameter trees, a
check of the current values, the files it wrote, and a WebSocket per page that carries changes one
way and frames, progress and errors the other.

Every Taichi call goes to the engine's thread; this thread only checks, routes and sends. No request
can stop the server: a bad one gets a 4xx (HTTP) or an error message (WebSocket) naming what was wrong.
"""

import asyncio
import contextlib
import json
import threading
from importlib import resources
from pathlib import Path

from starlette.applications import Starlette
from starlette.requests import Request as HttpRequest
from starlette.responses import FileResponse, JSONResponse, Response
from starlette.routing import Route, WebSocketRoute
from starlette.websockets import WebSocket, WebSocketDisconnect

from fx.errors import ParameterError
from fx.files import OUT
from fx.scene import DEFAULT_SIZE
from fx.studio import requests, tree
from fx.studio.engine import Engine, Session
from fx.studio.guard import HostGuard
from fx.watch import SETTLE_SECONDS, stamp

STATIC = {  # the only files it serves besides what it wrote: name -> media type
    "studio.js": "text/javascript; charset=utf-8",
    "studio.css": "text/css; charset=utf-8",
}
NO_STORE = {"cache-control": "no-store"}
WATCH_SECONDS = 0.3  # how often it looks at the effect files for edits


def _static(name: str) -> bytes:
    return resources.files("fx.studio").joinpath("static", name).read_bytes()


def _error(message: str, status: int = 400, key: str | None = None) -> JSONResponse:
    return JSONResponse({"error": message, "key": key}, status_code=status)


def preset_info(key: str, preset, out_dir: Path) -> dict:
    """A preset as the page's picker and controls see it; where Render writes it (output, without
    the format's extension), and where and at what size `fx render` would without -o and --size."""
    return {
        "key": key,
        "name": preset.name,
        "summary": preset.summary,
        "file": preset.source is not None,
        "frames": preset.frames,
        "sections": tree.sections(preset.params),
        "output": str(out_dir / preset.name),
        "default_output": str(OUT / f"{preset.name}.gif"),
        "default_size": "x".join(map(str, DEFAULT_SIZE)),  # fx render's --size when none is given
    }


def described(request: requests.Request) -> dict:
    """What the page shows of a checked request: the command line and TOML that reproduce it."""
    preset = request.model
    values = request.values
    return {
        "command": tree.command(
            request.preset, preset.params, values, request.seed, request.frames, preset.frames, request.fps
        ),
        "toml": tree.toml(values),
        "values": values,
    }


class Studio:
    """The app and what it shares with the engine (state): the engine, the open sessions, and the
    effect files it follows."""

    def __init__(self, engine: Engine, allowed_hosts=()):
        self.engine = engine
        self.sessions: set = set()
        self._sessions_lock = threading.Lock()  # the engine's thread reads the set, this one changes it
        self._stamps = {key: stamp(key) for key, preset in engine.presets.items() if preset.source is not None}
        routes = [
            Route("/", self.page),
            Route("/static/{name}", self.static),
            Route("/api/presets", self.presets),
            Route("/api/presets/{key:path}", self.preset),
            Route("/api/check", self.check, methods=["POST"]),
            Route("/out/{name}", self.written),
            WebSocketRoute("/ws", self.socket),
        ]
        self.app = HostGuard(Starlette(routes=routes, lifespan=self._lifespan), allowed_hosts)

    @contextlib.asynccontextmanager
    async def _lifespan(self, app):
        follower = asyncio.get_running_loop().create_task(self._follow_files()) if self._stamps else None
        yield
        if follower is not None:
            follower.cancel()

    # HTTP

    async def page(self, request: HttpRequest) -> Response:
        return Response(_static("index.html"), media_type="text/html; charset=utf-8", headers=NO_STORE)

    async def static(self, request: HttpRequest) -> Response:
        name = request.path_params["name"]
        if name not in STATIC:
            return _error(f"no static file {name!r}", 404)
        return Response(_static(name), media_type=STATIC[name], headers=NO_STORE)

    async def presets(self, request: HttpRequest) -> Response:
        return JSONResponse([preset_info(key, p, self.engine.out_dir) for key, p in self.engine.presets.items()])

    async def preset(self, request: HttpRequest) -> Response:
        key = request.path_params["key"]
        if key not in self.engine.presets:
            return _error(f"no preset {key!r}; the studio has: {', '.join(self.engine.presets)}", 404)
        return JSONResponse(preset_info(key, self.engine.presets[key], self.engine.out_dir))

    async def check(self, request: HttpRequest) -> Response:
        """Check a request's values without rendering: the command line and TOML, or the error."""
        body = await request.body()
        if len(body) > requests.MAX_MESSAGE_BYTES:
            return _error(f"a request of {len(body)} bytes is too large; at most {requests.MAX_MESSAGE_BYTES}", 413)
        try:
            checked = requests.parse(json.loads(body), self.engine.presets)
        except (json.JSONDecodeError, UnicodeDecodeError, RecursionError):
            return _error("the request body is not JSON (or nests too deeply)")
        except ParameterError as error:
            return _error(str(error), 422, error.key)
        return JSONResponse(described(checked))

    async def written(self, request: HttpRequest) -> Response:
        """A file the studio wrote into its output folder, by name (no folders: nothing else is reachable)."""
        name = request.path_params["name"]
        folder = self.engine.out_dir.resolve()
        try:
            path = (folder / name).resolve()
            found = path.parent == folder and path.is_file()
        except (OSError, ValueError):  # a NUL or an unreadable name
            found = False
        if "/" in name or "\\" in name or name.startswith(".") or not found:
            return _error(f"no output file {name!r}", 404)
        return FileResponse(path, headers=NO_STORE)

    # WebSocket

    async def socket(self, websocket: WebSocket) -> None:
        await websocket.accept()
        outbox: asyncio.Queue = asyncio.Queue()
        loop = asyncio.get_running_loop()
        session = Session(lambda message: loop.call_soon_threadsafe(outbox.put_nowait, message))
        with self._sessions_lock:
            self.sessions.add(session)
        sender = loop.create_task(_send_all(websocket, outbox))
        try:
            while True:
                message = await websocket.receive()
                if message["type"] == "websocket.disconnect":
                    break
                await self._received(session, message.get("text"))  # binary messages have no text: refused
        except WebSocketDisconnect:
            pass
        finally:
            with self._sessions_lock:
                self.sessions.discard(session)
            session.closed = True  # its running job stops at the next frame; its queued ones do nothing
            sender.cancel()

    async def _received(self, session: Session, text) -> None:
        """One message from a page: checked here, queued for the engine, or answered with its error."""
        if text is None:
            return session.send({"type": "invalid", "message": "messages are JSON text, not binary", "key": None})
        if len(text.encode()) > requests.MAX_MESSAGE_BYTES:
            return session.send(
                {"type": "invalid", "message": f"a message is at most {requests.MAX_MESSAGE_BYTES} bytes", "key": None}
            )
        try:
            message = json.loads(text)
            if isinstance(message, dict) and message.get("type") == "cancel":
                return self._cancel(session, message)
            checked = requests.parse(message, self.engine.presets)
        except (json.JSONDecodeError, RecursionError):
            return session.send(
                {"type": "invalid", "message": "a message must be JSON (nested at most a little)", "key": None}
            )
        except ParameterError as error:
            request_id = message.get("id") if isinstance(message, dict) else None
            return session.send({"type": "invalid", "id": request_id, "message": str(error), "key": error.key})
        session.send({"type": "checked", "id": checked.id, **described(checked)})
        session.preset = checked.preset
        if checked.kind == "preview":
            session.latest = checked.id
            self.engine.submit(self.engine.preview, session, checked)
        else:
            self.engine.submit(getattr(self.engine, checked.kind), session, checked)

    def _cancel(self, session: Session, message: dict) -> None:
        """{"type": "cancel", "id": n}: stop that render or snapshot at its next frame (or before it starts)."""
        request_id = message.get("id")
        if isinstance(request_id, bool) or not isinstance(request_id, int):
            return session.send(
                {"type": "invalid", "message": f"cancel needs the id of a render; got {request_id!r}", "key": "id"}
            )
        session.cancelled.add(request_id)

    # effect files

    async def _follow_files(self) -> None:
        """Every WATCH_SECONDS: an effect file saved since it was loaded is loaded again on the engine."""
        while True:
            await asyncio.sleep(WATCH_SECONDS)
            for key, seen in list(self._stamps.items()):
                now = stamp(key)
                if now != seen:
                    await asyncio.sleep(SETTLE_SECONDS)
                    if stamp(key) != now:  # still being written: a later look loads it
                        continue
                    self._stamps[key] = now
                    self.engine.submit(self.engine.reload, key, self._reloaded)

    def _reloaded(self, key: str, error) -> None:
        """On the engine's thread: tell the pages that show this file (they re-run their previews)."""
        with self._sessions_lock:
            sessions = list(self.sessions)
        for session in sessions:
            if session.preset != key:
                continue
            if error is not None:
                session.send({"type": "error", "id": None, "kind": "reload", "message": error, "key": None})
                continue
            session.send(
                {"type": "reloaded", "preset": preset_info(key, self.engine.presets[key], self.engine.out_dir)}
            )


async def _send_all(websocket: WebSocket, outbox: asyncio.Queue) -> None:
    """Send the engine's messages in order: dicts as JSON text, frames as binary."""
    try:
        while True:
            message = await outbox.get()
            if isinstance(message, bytes):
                await websocket.send_bytes(message)
            else:
                await websocket.send_text(json.dumps(message))
    except (WebSocketDisconnect, RuntimeError):
        return  # the page went away
