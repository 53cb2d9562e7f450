"""`fx studio`: tweak an effect in the browser and watch it change.

A local web server (Starlette on uvicorn, in the `studio` extra) serves a page of controls generated
from the preset's parameter model, and streams a live preview over a WebSocket: a change re-tunes
the warm effect (no kernel compiles when only values change) and sends each frame as it is drawn.

Threads: Taichi builds fields only on the thread that called ti.init, so the engine runs on the main
thread and the web server on a second one; they talk through a queue (engine.py).
"""

import socket
import sys
import threading
import webbrowser
from pathlib import Path
from urllib.parse import quote

from fx import arguments, interrupts
from fx.errors import OutputError, ParameterError
from fx.files import OUT
from fx.studio.guard import LOCAL_NAMES

DEFAULT_PORT = 8765
DEFAULT_HOST = "127.0.0.1"


def add_arguments(parser) -> None:
    parser.add_argument(
        "preset", nargs="?", default="fireworks", help="a preset (default fireworks), or your own effect file (.py)"
    )
    parser.add_argument(
        "--port", type=arguments.whole, default=DEFAULT_PORT, help=f"port (default {DEFAULT_PORT}; 0: any free)"
    )
    parser.add_argument(
        "--host", default=DEFAULT_HOST, help="address to listen on (default 127.0.0.1: this machine only)"
    )
    parser.add_argument("--out-dir", default=str(OUT), help=f"folder Render and Snapshot write into (default {OUT})")
    parser.add_argument("--no-browser", action="store_true", help="do not open the page in a browser")
    parser.add_argument("--arch", choices=("cpu", "gpu"), default="cpu", help="Taichi backend (default cpu)")


def catalogue(first: str) -> dict:
    """The presets the picker offers: fx's own, and the effect file named on the command line (its key
    is its path as given), the one named first."""
    import effects

    presets = {first: effects.get(first)}  # an unknown preset or a broken file: one line before anything starts
    presets.update({name: effects.get(name) for name in effects.names() if name != first})
    return presets


def _output_folder(text: str) -> Path:
    """The folder Render and Snapshot write into: one that exists and is writable, or can be made (it is
    made when the first file is written)."""
    import os

    folder = Path(text)
    if folder.exists() and not folder.is_dir():
        raise OutputError(f"--out-dir {text!r} is a file; give a folder")
    where = folder if folder.exists() else folder.parent
    if not where.is_dir():
        raise OutputError(f"--out-dir {text!r} cannot be made: {str(where)!r} does not exist")
    if not os.access(where, os.W_OK):
        raise OutputError(f"--out-dir {text!r} is not writable; choose another folder")
    return folder


def _listening_socket(host: str, port: int) -> socket.socket:
    if not 0 <= port <= 65535:
        raise ParameterError(f"--port {port} is out of range; use 0 to 65535 (0: any free port)")
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    sock = socket.socket(family, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        sock.bind((host, port))
    except OSError as error:
        sock.close()
        raise OutputError(
            f"cannot listen on {host}:{port} ({error.strerror}); choose another --port or --host"
        ) from None
    sock.listen(64)
    return sock


def _names(host: str) -> list:
    """The host names the server answers to: its address, and this machine's names when it listens on all."""
    names = [host]
    if host in ("0.0.0.0", "::", ""):
        names.append(socket.gethostname())
        try:
            names += socket.gethostbyname_ex(socket.gethostname())[2]
        except OSError:
            pass
    return names


def main(args) -> int:
    try:
        import uvicorn  # noqa: F401
        from starlette.applications import Starlette  # noqa: F401
    except ImportError:
        raise OutputError("fx studio needs the studio extra: pip install 'fx[studio]'") from None
    import fx
    from fx.studio.engine import Engine
    from fx.studio.server import Studio

    presets = catalogue(args.preset)
    out_dir = _output_folder(args.out_dir)
    sock = _listening_socket(args.host, args.port)
    if args.host not in LOCAL_NAMES:
        print(
            f"fx: warning: --host {args.host} lets other machines reach the studio and write into {out_dir}/",
            file=sys.stderr,
        )
    fx.init(arch=args.arch)
    engine = Engine(presets, out_dir)
    studio = Studio(engine, _names(args.host))
    import uvicorn

    config = uvicorn.Config(studio.app, log_level="warning", ws_max_size=1 << 20, lifespan="on")
    server = uvicorn.Server(config)
    thread = threading.Thread(target=server.run, kwargs={"sockets": [sock]}, name="fx-studio-web", daemon=True)
    thread.start()
    port = sock.getsockname()[1]
    shown = f"[{args.host}]" if ":" in args.host else ("127.0.0.1" if args.host in ("0.0.0.0", "") else args.host)
    url = f"http://{shown}:{port}/?preset={quote(args.preset)}"
    engine.submit(engine.warm, args.preset)
    print(f"fx studio: {url}  (Ctrl-C stops it)", flush=True)
    if not args.no_browser:
        webbrowser.open(url)
    try:
        engine.run_forever(lambda: server.should_exit or not thread.is_alive())
    except (KeyboardInterrupt, interrupts.Terminated):
        print("fx studio: stopped", file=sys.stderr)
    finally:
        server.should_exit = True
        thread.join(timeout=5)
    return 0
