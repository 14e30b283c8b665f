"""Real-server, real-browser helpers: start `grasplab serve` on a free port, drive Chromium."""

from __future__ import annotations

import contextlib
import os
import shutil
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

CHROMIUM_ARGS = [
    "--no-sandbox",
    "--use-angle=swiftshader",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--disable-quic",
]
SERVER_START_TIMEOUT = 180.0  # seconds, for the server to accept connections (a loaded 2-core machine)


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def wait_for_port(port: int, process: subprocess.Popen, timeout: float = SERVER_START_TIMEOUT, log: Path | None = None) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if process.poll() is not None:
            output = log.read_text()[-2000:] if log is not None and log.exists() else ""
            raise RuntimeError(f"server exited with {process.returncode}: {output}")
        with contextlib.suppress(OSError), socket.create_connection(("127.0.0.1", port), timeout=0.5):
            return
        time.sleep(0.2)
    raise TimeoutError(f"server did not listen on port {port}")


@contextlib.contextmanager
def running_server(
    *args: str,
    cwd: Path | None = None,
    env: dict[str, str] | None = None,
    port: int | None = None,
    log_path: Path | None = None,
) -> Iterator[tuple[str, subprocess.Popen]]:
    """Run `grasplab serve ARGS --port P` in a subprocess; yield (url, process).

    Without ``--db`` in ARGS the label store goes to a fresh temporary folder, so a test
    never writes into the working directory. The server's output goes to ``log_path``
    (a temporary file by default): a file never fills up and blocks the server the way
    an unread pipe would.
    """
    port = port or free_port()
    scratch = tempfile.TemporaryDirectory(prefix="grasplab-test-")
    if "--db" not in args:
        args = (*args, "--db", str(Path(scratch.name) / "labels.sqlite"))
    log_path = log_path or Path(scratch.name) / "serve.log"
    with log_path.open("w") as log:
        process = subprocess.Popen(
            [sys.executable, "-c", "from app.cli import entrypoint; entrypoint()", "serve", "--port", str(port), *args],
            cwd=cwd, stdout=log, stderr=log, text=True, env={**os.environ, **(env or {})},
        )
        try:
            wait_for_port(port, process, log=log_path)
            yield f"http://127.0.0.1:{port}", process
        finally:
            process.terminate()
            try:
                process.wait(timeout=10)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()
            scratch.cleanup()


def chromium_path() -> str:
    path = shutil.which("chromium")
    if path is None:
        raise RuntimeError("Debian's chromium is not installed: run `make setup` (apt-get install -y chromium)")
    return path
