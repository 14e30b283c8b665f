"""A bare viser websocket client: reads the server's GUI messages and sends crafted ones.

It is how a test checks that the server itself refuses a request, whatever the browser's
GUI shows (e.g. a click on a disabled button sent straight down the websocket).
"""

from __future__ import annotations

import asyncio
import contextlib
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import msgspec
import viser
import websockets
import zstandard

HEADER_BYTES = 8  # little-endian uint64 sizes before the zstd payload


def decode_frame(data: bytes) -> list[dict[str, Any]]:
    """The messages of one server frame (viser's wire format: sizes, zstd msgpack, buffers)."""
    inner_size = int.from_bytes(data[:HEADER_BYTES], "little")
    compressed_size = int.from_bytes(data[HEADER_BYTES : 2 * HEADER_BYTES], "little")
    payload = data[2 * HEADER_BYTES : 2 * HEADER_BYTES + compressed_size]
    inner = zstandard.ZstdDecompressor().decompress(payload, max_output_size=inner_size)
    return list(msgspec.msgpack.decode(inner)["messages"])


class RawViserClient:
    """Connects like a browser, collects GUI components by label, sends updates."""

    def __init__(self, url: str) -> None:
        self.url = url.replace("http://", "ws://")
        self.components: dict[str, str] = {}  # label -> uuid
        self.values: dict[str, object] = {}  # uuid -> the value the server last sent
        self.labels: dict[str, str] = {}  # uuid -> label, of every input
        self.commands: dict[str, str] = {}  # command label -> uuid
        self.forms: dict[str, str] = {}  # form label -> uuid
        self.notifications: list[tuple[str, str]] = []  # (title, body), in arrival order
        self.contents: dict[str, str] = {}  # uuid -> the content of a markdown or HTML element

    async def __aenter__(self) -> RawViserClient:
        self.ws = await websockets.connect(
            self.url, subprotocols=[f"viser-v{viser.__version__}"], max_size=None
        )
        await self.send({  # a browser reports its camera first; the server waits for it
            "type": "ViewerCameraMessage", "wxyz": (1.0, 0.0, 0.0, 0.0), "position": (0.0, 0.0, 1.0),
            "fov": 1.0, "near": 0.01, "far": 100.0, "image_height": 800, "image_width": 1280,
            "look_at": (0.0, 0.0, 0.0), "up_direction": (0.0, 0.0, 1.0),
        })
        return self

    async def send(self, message: dict[str, Any]) -> None:
        await self.ws.send(msgspec.msgpack.encode(message))

    async def __aexit__(self, *exc: object) -> None:
        await self.ws.close()

    async def collect(self, seconds: float) -> None:
        """Read frames for ``seconds``, remembering each GUI input's uuid by its label.

        Only components with a value (inputs and buttons) count, so a folder that shares
        its label with a dropdown (the "Scene" folder and its "Scene" dropdown) is skipped.
        """
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            try:
                data = await asyncio.wait_for(self.ws.recv(), timeout=max(0.05, deadline - time.monotonic()))
            except TimeoutError:
                continue
            for message in decode_frame(data):
                self._read(message)

    async def wait_until(self, predicate, timeout: float = 300.0, poll: float = 0.2) -> None:
        """Keep reading the server's frames (as a browser would) until ``predicate()`` holds.

        The time-out only bounds a failure: with ``make test``'s two workers on a loaded 2-core
        machine a dozen re-plans and notices took over 120 s.
        """
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if predicate():
                return
            await self.collect(poll)
        raise AssertionError("condition not reached in time")

    def _read(self, message: dict[str, Any]) -> None:
        props = message.get("props")
        kind = message.get("type", "")
        for field in ("_markdown", "content"):  # markdown keeps its text in a private prop
            if isinstance(props, dict) and isinstance(props.get(field), str):
                self.contents[message["uuid"]] = props[field]
            if kind == "GuiUpdateMessage" and isinstance(message.get("updates", {}).get(field), str):
                self.contents[message["uuid"]] = message["updates"][field]
        if isinstance(props, dict) and isinstance(props.get("label"), str) and "value" in message:
            self.components.setdefault(props["label"], message["uuid"])
            self.labels[message["uuid"]] = props["label"]
            self.values[message["uuid"]] = message["value"]
        elif kind == "GuiUpdateMessage" and "value" in message.get("updates", {}):
            self.values[message["uuid"]] = message["updates"]["value"]
        elif kind == "RegisterCommandMessage" and isinstance(props, dict):
            self.commands[str(props.get("label"))] = message["uuid"]
        elif kind == "GuiFormMessage" and isinstance(props, dict):
            self.forms[str(props.get("label"))] = message["uuid"]
        elif kind == "NotificationShowMessage" and isinstance(props, dict):
            self.notifications.append((str(props.get("title", "")), str(props.get("body", ""))))

    async def trigger(self, label: str) -> None:
        """Send the message a hotkey (or the command palette) sends for the command ``label``."""
        await self.send({"type": "CommandTriggerMessage", "uuid": self.commands[label]})

    async def submit_form(self, label: str) -> None:
        """Send the message Enter in a form's text box sends."""
        await self.send({"type": "GuiFormSubmitMessage", "uuid": self.forms[label]})

    async def click_node(self, name: str, instance_index: int | None) -> None:
        """Send the message a click on a scene node (one instance of a batched node) sends."""
        await self.send({
            "type": "SceneNodeClickMessage", "name": name, "instance_index": instance_index,
            "ray_origin": (0.0, 0.0, 1.0), "ray_direction": (0.0, 0.0, -1.0), "screen_pos": (0.5, 0.5),
            "modifier": None,
        })

    async def update(self, label: str, value: object) -> None:
        """Send the update a browser sends when the component labelled ``label`` changes."""
        await self.send({"type": "GuiUpdateMessage", "uuid": self.components[label], "updates": {"value": value}})


def run_async(coroutine_function) -> None:
    """Run an async test body to completion in its own thread and event loop.

    Playwright's sync API keeps an event loop running in the main thread of the test
    session, where ``asyncio.run`` is refused; a thread has none.
    """
    import threading

    errors: list[BaseException] = []

    def target() -> None:
        try:
            asyncio.run(coroutine_function())
        except BaseException as exc:  # re-raised in the caller's thread
            errors.append(exc)

    thread = threading.Thread(target=target, name="raw-viser-client")
    thread.start()
    thread.join()
    if errors:
        raise errors[0]


async def connect(
    app: Any, stack: contextlib.AsyncExitStack, url: str | None = None, client_class: type[RawViserClient] = RawViserClient,
) -> tuple[Any, Any]:
    """A raw client (``client_class``) of ``app`` (entered on ``stack``) whose new session has
    planned its first scene and built its panels; returns (client, session)."""
    before = set(app.sessions)
    client = await stack.enter_async_context(client_class(url or f"http://127.0.0.1:{app.port}"))
    await client.wait_until(lambda: set(app.sessions) - before)
    session = app.sessions[(set(app.sessions) - before).pop()]
    await client.wait_until(lambda: session.state.grasps is not None and "Your name" in client.components)
    return client, session


@contextlib.contextmanager
def served_app(folder: Path, scene: str = "single_000", sample: int = 200, max_points: int = 3000) -> Iterator[Any]:
    """A real in-process GraspLab server on a free port, its label store in ``folder``; closed on exit."""
    from app.config import PlannerDefaults, ServeConfig
    from app.scene_view import ViewStyle
    from app.server import GraspLabApp
    from tests.app.browser import free_port

    config = ServeConfig(
        scene=scene, port=free_port(), db=Path(folder) / "labels.sqlite", style=ViewStyle(max_points=max_points),
        planner=PlannerDefaults(sample_size=sample),
    )
    app = GraspLabApp(config)
    try:
        yield app
    finally:
        app.close()
