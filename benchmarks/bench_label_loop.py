"""Benchmark of the labeling loop at 10,000 candidates, to the websocket frame (issue 13 §2).

Issue 13 §2, "Targets": hotkey → label committed and the next candidate's inspector
received ≤ 30 ms median at 10,000 candidates (72 ms before); Next → inspector ≤ 50 ms;
a colour switch ≤ 10 ms. Each is measured on today's server and, side by side in the same
run, on the server before issue 13 (commit ``--old``, default ``fcb561d``: the intents
already ran in order, but every selection re-read all labels, rebuilt the selected
gripper's nodes, computed the explanation and all five plots, and wrote the resume row).

Method. Each server is the real ``grasplab serve --scene pile_000 --sample 10000`` in its
own subprocess (the old one from ``git archive`` of the old commit into a temporary folder),
with a fresh label store. A bare websocket client (viser's wire format, as a browser sends
it: ``tests/app/raw_client.py``) signs in, selects the first candidate and then, each time
after the server has been quiet for ``QUIET_S``:

- **label**: sends the hotkey's ``CommandTriggerMessage`` ("Label 1 (mediocre)"; the
  selection then moves to the next unlabeled candidate) and stops the clock at the first
  server frame whose inspector summary names a new key. The label's store write happens
  before that frame is built, in the same handler; the store's events are checked after
  the run (one per label, on the keys that were selected);
- **next**: sends "Next candidate" and stops at the inspector summary of the new key;
- **colour**: sends the "Colour by" dropdown's ``GuiUpdateMessage`` (alternating label /
  score) and stops at the ``batched_colors`` update of the glyph node.

Times are ``perf_counter`` in this process, from just before the send to the frame's
arrival (no browser: what the page would draw is not counted; VISER_NOTES). The first
``WARMUP`` of each series (the store registers the 10,000 candidates on the first label)
are reported apart.

Run: ``.venv/bin/python benchmarks/bench_label_loop.py [--labels 30]`` (about 3 minutes).
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import msgspec  # noqa: E402
import viser  # noqa: E402
import websockets  # noqa: E402

from labeling.store import LabelStore  # noqa: E402
from tests.app.browser import free_port, wait_for_port  # noqa: E402
from tests.app.raw_client import decode_frame  # noqa: E402

SCENE = "pile_000"  # 10,000 sampled pairs give 10,000 candidates
SAMPLE = 10_000
MAX_POINTS = 20_000
OLD_COMMIT = "fcb561d"  # main before issue 13's labeling-loop changes
LABELS = 30
NEXTS = 30
COLOURS = 20
WARMUP = 3
QUIET_S = 0.3  # s without a server frame: the previous action's updates are all in
TIMEOUT_S = 60.0
TARGETS_MS = {"label": 30.0, "next": 50.0, "colour": 10.0}
KEY_IN_SUMMARY = re.compile(r"\*\*key\*\*: `(edge:[^`]+)`")
GLYPHS = "/candidates/glyphs"


@dataclass
class Series:
    label: str
    values: list[float] = field(default_factory=list)

    @property
    def median_ms(self) -> float:
        return 1e3 * statistics.median(self.values) if self.values else float("nan")

    def describe(self) -> str:
        if not self.values:
            return f"{self.label}: no measurements"
        ms = sorted(1e3 * v for v in self.values)
        p90 = ms[min(len(ms) - 1, int(0.9 * len(ms)))]
        return f"{self.label}: {self.median_ms:7.1f} ms median (p90 {p90:.1f}, {ms[0]:.1f}–{ms[-1]:.1f}, n={len(ms)})"


class TimedClient:
    """A bare viser client that stamps every server frame with ``perf_counter`` on arrival."""

    def __init__(self, url: str) -> None:
        self.url = url.replace("http://", "ws://")
        self.frames: list[tuple[float, list[dict]]] = []
        self.components: dict[str, str] = {}
        self.commands: dict[str, str] = {}
        self._reader: asyncio.Task | None = None

    async def __aenter__(self) -> TimedClient:
        self.ws = await websockets.connect(self.url, subprotocols=[f"viser-v{viser.__version__}"], max_size=None)
        await self.send({
            "type": "ViewerCameraMessage", "wxyz": (1.0, 0.0, 0.0, 0.0), "position": (0.0, 0.0, 1.0),
            "fov": 1.0, "near": 0.01, "far": 100.0, "image_height": 800, "image_width": 1280,
            "look_at": (0.0, 0.0, 0.0), "up_direction": (0.0, 0.0, 1.0),
        })
        self._reader = asyncio.create_task(self._read())
        return self

    async def __aexit__(self, *exc: object) -> None:
        if self._reader is not None:
            self._reader.cancel()
        await self.ws.close()

    async def send(self, message: dict) -> None:
        await self.ws.send(msgspec.msgpack.encode(message))

    async def _read(self) -> None:
        with contextlib.suppress(websockets.ConnectionClosed):
            while True:
                data = await self.ws.recv()
                now = time.perf_counter()
                messages = decode_frame(data)
                self.frames.append((now, messages))
                for message in messages:
                    props = message.get("props")
                    if isinstance(props, dict) and isinstance(props.get("label"), str) and "value" in message:
                        self.components.setdefault(props["label"], message["uuid"])
                    if message.get("type") == "RegisterCommandMessage" and isinstance(props, dict):
                        self.commands[str(props.get("label"))] = message["uuid"]

    async def wait_for(self, predicate: Callable[[dict], object], since: int, timeout: float = TIMEOUT_S):
        """(arrival time, value) of the first message since frame ``since`` where predicate is truthy."""
        checked = since
        deadline = time.perf_counter() + timeout
        while time.perf_counter() < deadline:
            while checked < len(self.frames):
                t, messages = self.frames[checked]
                checked += 1
                for message in messages:
                    value = predicate(message)
                    if value:
                        return t, value
            await asyncio.sleep(0.0005)
        raise TimeoutError("no matching frame")

    async def quiet(self, seconds: float = QUIET_S, timeout: float = TIMEOUT_S) -> None:
        deadline = time.perf_counter() + timeout
        while time.perf_counter() < deadline:
            last = self.frames[-1][0] if self.frames else 0.0
            if time.perf_counter() - last >= seconds:
                return
            await asyncio.sleep(0.02)
        raise TimeoutError("the server kept sending")

    async def trigger(self, label: str) -> None:
        await self.send({"type": "CommandTriggerMessage", "uuid": self.commands[label]})

    async def update(self, label: str, value: object) -> None:
        await self.send({"type": "GuiUpdateMessage", "uuid": self.components[label], "updates": {"value": value}})


def summary_key(previous: str | None) -> Callable[[dict], str | None]:
    """A predicate: a markdown update whose inspector summary names a key other than ``previous``."""

    def predicate(message: dict) -> str | None:
        text = None
        if message.get("type") == "GuiUpdateMessage":
            text = (message.get("updates") or {}).get("_markdown")
        elif isinstance(message.get("props"), dict):
            text = message["props"].get("_markdown")
        if not isinstance(text, str):
            return None
        match = KEY_IN_SUMMARY.search(text)
        return match.group(1) if match and match.group(1) != previous else None

    return predicate


def count_line(message: dict) -> bool:
    """The filter panel's count line, sent once the candidates are shown."""
    text = (message.get("updates") or {}).get("_markdown") if message.get("type") == "GuiUpdateMessage" else None
    return isinstance(text, str) and text.startswith("showing ")


def glyph_colours(message: dict) -> bool:
    return (
        message.get("type") == "SceneNodeUpdateMessage" and message.get("name") == GLYPHS
        and "batched_colors" in (message.get("updates") or {})
    )


@contextlib.contextmanager
def serve(cwd: Path, db: Path, log: Path) -> Iterator[str]:
    port = free_port()
    args = ["serve", "--port", str(port), "--scene", SCENE, "--sample", str(SAMPLE), "--max-points", str(MAX_POINTS),
            "--db", str(db), "--no-default-model"]
    env = {**os.environ, "PYTHONPATH": str(cwd)}
    with log.open("w") as out:
        process = subprocess.Popen(
            [sys.executable, "-c", "from app.cli import entrypoint; entrypoint()", *args], cwd=cwd, env=env,
            stdout=out, stderr=out,
        )
        try:
            wait_for_port(port, process, log=log)
            yield f"http://127.0.0.1:{port}"
        finally:
            process.terminate()
            try:
                process.wait(timeout=10)
            except subprocess.TimeoutExpired:
                process.kill()


async def measure(url: str, args: argparse.Namespace) -> tuple[dict[str, Series], list[str]]:
    series = {name: Series(title) for name, title in (
        ("label", "hotkey → label committed, next inspector received"), ("next", "Next → inspector received"),
        ("colour", "colour-by → colours received"), ("warm_label", "  (first labels, warm-up)"),
    )}
    labeled: list[str] = []
    async with TimedClient(url) as client:
        deadline = time.perf_counter() + 300.0
        while "Your name" not in client.components or "Colour by" not in client.components:
            if time.perf_counter() > deadline:
                raise TimeoutError("the page did not load")
            await asyncio.sleep(0.1)
        await client.wait_for(count_line, 0, timeout=300.0)  # the candidates are planned and drawn
        await client.quiet(1.0, timeout=300.0)
        await client.update("Your name", "bench")
        await client.update("Start labeling", True)
        await client.quiet(1.0)
        since = len(client.frames)
        await client.trigger("Next candidate")
        _, selected = await client.wait_for(summary_key(None), since)
        await client.quiet()
        for n in range(WARMUP + args.labels):
            since = len(client.frames)
            t0 = time.perf_counter()
            await client.trigger("Label 1 (mediocre)")
            t1, new = await client.wait_for(summary_key(selected), since)
            series["warm_label" if n < WARMUP else "label"].values.append(t1 - t0)
            labeled.append(selected)
            selected = new
            await client.quiet()
        for _ in range(args.nexts):
            since = len(client.frames)
            t0 = time.perf_counter()
            await client.trigger("Next candidate")
            t1, selected = await client.wait_for(summary_key(selected), since)
            series["next"].values.append(t1 - t0)
            await client.quiet()
        for n in range(args.colours):
            since = len(client.frames)
            t0 = time.perf_counter()
            await client.update("Colour by", "label" if n % 2 == 0 else "score")
            t1, _ = await client.wait_for(glyph_colours, since)
            series["colour"].values.append(t1 - t0)
            await client.quiet()
    return series, labeled


def check_store(db: Path, labeled: list[str]) -> str:
    with LabelStore(db, create=False) as store:
        events = [(e.action, e.key, e.value) for e in store.events()]
    expected = [("label", key, 1) for key in labeled]
    return "ok" if events == expected else f"WRONG: {len(events)} events, first differences {events[:3]} vs {expected[:3]}"


def run_server(name: str, cwd: Path, scratch: Path, args: argparse.Namespace) -> tuple[dict[str, Series], str]:
    db = scratch / f"{name}.sqlite"
    started = time.perf_counter()
    with serve(cwd, db, scratch / f"{name}.log") as url:
        series, labeled = asyncio.run(measure(url, args))
    print(f"  {name}: measured in {time.perf_counter() - started:.0f} s", flush=True)
    return series, check_store(db, labeled)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--labels", type=int, default=LABELS)
    parser.add_argument("--nexts", type=int, default=NEXTS)
    parser.add_argument("--colours", type=int, default=COLOURS)
    parser.add_argument("--old", default=OLD_COMMIT, help="the commit of the old path")
    args = parser.parse_args()
    print(f"bench_label_loop: {SCENE}, sample {SAMPLE:,}; os.cpu_count() = {os.cpu_count()}; "
          f"load {' '.join(f'{x:.2f}' for x in os.getloadavg())}", flush=True)
    with tempfile.TemporaryDirectory(prefix="bench-label-loop-") as tmp:
        scratch = Path(tmp)
        old_tree = scratch / "old"
        old_tree.mkdir()
        archive = subprocess.run(["git", "-C", str(ROOT), "archive", args.old], capture_output=True, check=True).stdout
        subprocess.run(["tar", "-x", "-C", str(old_tree)], input=archive, check=True)
        results = {}
        for name, cwd in (("today", ROOT), ("old", old_tree)):
            results[name] = run_server(name, cwd, scratch, args)
    print(f"\nload after: {' '.join(f'{x:.2f}' for x in os.getloadavg())}; os.cpu_count() = {os.cpu_count()}")
    for name, (series, store_check) in results.items():
        print(f"\n[{name}] store events: {store_check}")
        for s in series.values():
            print(f"  {s.describe()}")
    print(f"\n{'case':<54}{'today':>10}{'old':>10}{'old/today':>11}{'target':>9}")
    for key, target in TARGETS_MS.items():
        today, old = results["today"][0][key].median_ms, results["old"][0][key].median_ms
        verdict = "ok" if today <= target else "OVER"
        print(f"{results['today'][0][key].label:<54}{today:>7.1f} ms{old:>7.1f} ms{old / today:>10.1f}x"
              f"{target:>6.0f} ms {verdict}")


if __name__ == "__main__":
    main()
