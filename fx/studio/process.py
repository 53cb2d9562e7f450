"""`fx studio` in a subprocess, for the tests and `fx bench studio`: started in a folder of its own on any
free port, and known by the address it prints."""

import dataclasses
import os
import subprocess
import sys
from pathlib import Path


@dataclasses.dataclass
class RunningStudio:
    """A started `fx studio` (state): its process, the page's address and the folder it runs in."""

    process: subprocess.Popen
    url: str
    folder: Path

    @property
    def base(self) -> str:
        return self.url.split("/?", 1)[0]

    @property
    def ws_url(self) -> str:
        return self.base.replace("http://", "ws://") + "/ws"

    def stop(self) -> str:
        """Stop it (SIGTERM, then SIGKILL after 20 s); its stderr."""
        self.process.terminate()
        try:
            _, err = self.process.communicate(timeout=20)
        except subprocess.TimeoutExpired:
            self.process.kill()
            _, err = self.process.communicate()
        return err


def start(folder: Path, preset: str = "fireworks", *options) -> RunningStudio:
    """`fx studio PRESET --port 0 --no-browser` in `folder`; returns once it has printed its address."""
    process = subprocess.Popen(
        [sys.executable, "-m", "fx", "studio", preset, "--port", "0", "--no-browser", *options],
        cwd=folder,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=dict(os.environ, CI="1"),
    )
    line = process.stdout.readline()
    if not line.startswith("fx studio: http://"):
        process.kill()
        raise RuntimeError(f"fx studio did not start: {line!r} {process.stderr.read()}")
    return RunningStudio(process, line.split()[2], Path(folder))
