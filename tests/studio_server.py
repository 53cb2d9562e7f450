"""`fx studio` for the tests: the real command in a subprocess, in a folder of its own, and a small
WebSocket client that speaks the page's protocol."""

import json
import time
from pathlib import Path

from websockets.sync.client import connect

from fx.studio import process
from fx.studio.engine import FRAME_HEADER

EFFECTS = Path(__file__).resolve().parent / "studio_effects"


def start(folder: Path, preset: str = "fireworks", *options):
    """`fx studio` in a subprocess (fx.studio.process), with socket(**headers) for a protocol client."""
    running = process.start(folder, preset, *options)
    running.socket = lambda **headers: Client(
        connect(running.ws_url, additional_headers=headers or None, max_size=1 << 24, open_timeout=30)
    )
    return running


class Client:
    """The page's side of the protocol: send a request, collect what comes back for it."""

    def __init__(self, ws):
        self.ws = ws
        self.next_id = 1

    def send(self, kind: str, preset: str, **fields) -> int:
        request_id = fields.pop("id", None) or self.next_id
        self.next_id = request_id + 1
        self.ws.send(json.dumps({"type": kind, "id": request_id, "preset": preset, **fields}))
        return request_id

    def raw(self, text) -> None:
        self.ws.send(text)

    def message(self, timeout: float = 60.0):
        """The next message: a dict, or (request id, frame index, frame count, JPEG bytes) for a frame."""
        data = self.ws.recv(timeout=timeout)
        if isinstance(data, bytes):
            return (*FRAME_HEADER.unpack_from(data), data[FRAME_HEADER.size :])
        return json.loads(data)

    def until(self, request_id: int, ends=("done", "error", "invalid", "written"), timeout: float = 120.0):
        """Everything that arrives until request_id ends: (its JSON messages by type, its frames)."""
        deadline = time.monotonic() + timeout
        messages, frames = {}, {}
        while True:
            item = self.message(max(0.1, deadline - time.monotonic()))
            if isinstance(item, tuple):
                if item[0] == request_id:
                    frames[item[1]] = item[3]
                continue
            if item.get("id") != request_id:
                continue
            messages.setdefault(item["type"], []).append(item)
            if item["type"] in ends:
                return messages, frames

    def close(self) -> None:
        self.ws.close()
