"""The evaluation's failure gallery: every failed attempt's scene, ready to open in the browser.

For each failed attempt of a run (up to ``limit``, in round then attempt order) the
gallery keeps the scene exactly as it was planned at that attempt (a lossless
``.npz``, :func:`core.scene_io.save_npz`), the candidate's key, the reason, the
outcome sentence, and two commands: one opens the scene in the browser with that
candidate selected, one re-runs that grasp in the simulator (without the
evaluation's pose noise, if it had any).

Files, in ``OUT/gallery/``:

- ``<stem>_r<round>_a<attempt>.npz``: the scenes of run ``<stem>``;
- ``gallery_<stem>.csv``: that run's failures;
- ``gallery.csv`` and ``README.md``: every run's failures in the folder, as a CSV and a
  Markdown table (rebuilt after each run, like the eval's chart).
"""

from __future__ import annotations

import csv
import json
import re
import shlex
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

GALLERY_FIELDS = ("run", "round", "attempt", "scene_file", "key", "reason", "sentence", "serve", "sim")
README_TITLE = "# Failure gallery"


@dataclass
class Gallery:
    """Collects one run's failures into ``folder`` as their results arrive.

    Attributes:
        folder: ``OUT/gallery``.
        stem: the run's name (``<kind>_<ranker>_<mode>[...]``), prefix of its files.
        limit: keep at most this many failures (the first ones).
        mode: the run's mode, for the re-run command.
        seed: the run's seed (the planner's sample seed and the trial seed).
        pose_noise: the run's (m, deg) execution noise, or None.
        failures: failed attempts seen so far (shown or not).
        entries: the rows written so far.
    """

    folder: Path
    stem: str
    limit: int
    mode: str
    seed: int = 0
    pose_noise: tuple[float, float] | None = None
    failures: int = 0
    entries: list[dict[str, Any]] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.folder.mkdir(parents=True, exist_ok=True)
        for old in self.folder.glob(f"{self.stem}_r*_a*.npz"):  # a previous run of the same config
            old.unlink()

    def add(self, failed: list[dict[str, Any]], scenes: dict[int, Any]) -> None:
        """One round's failed attempts (eval rows) and their scenes (attempt -> Scene)."""
        from core.scene_io import save_npz

        for row in failed:
            self.failures += 1
            if len(self.entries) >= self.limit or row["attempt"] not in scenes:
                continue
            name = f"{self.stem}_r{row['round']:03d}_a{row['attempt']:02d}.npz"
            path = save_npz(scenes[row["attempt"]], self.folder / name)
            self.entries.append(
                {
                    "run": self.stem,
                    "round": row["round"],
                    "attempt": row["attempt"],
                    "scene_file": name,
                    "key": row["key"],
                    "reason": row["reason"],
                    "sentence": row["sentence"],
                    "serve": self.serve_command(path, row["key"]),
                    "sim": self.sim_command(path, row["key"]),
                }
            )

    def serve_command(self, path: Path, key: str) -> str:
        """The command that opens ``path`` in the browser with candidate ``key`` selected."""
        seed = f" --seed {self.seed}" if self.seed else ""
        return f"grasplab serve --scene {shlex.quote(str(path))} --select {shlex.quote(key)}{seed}"

    def sim_command(self, path: Path, key: str) -> str:
        """The command that re-runs that grasp (nominal pose) in pybullet."""
        seed = f" --seed {self.seed}" if self.seed else ""
        return f"grasplab sim {shlex.quote(str(path))} --key {shlex.quote(key)} --mode {self.mode}{seed}"

    def write(self) -> dict[str, int]:
        """Write ``gallery_<stem>.csv``, then rebuild ``gallery.csv`` and ``README.md``; returns counts."""
        _write_csv(self.folder / f"gallery_{self.stem}.csv", self.entries)
        summary = {"failures": self.failures, "shown": len(self.entries), "limit": self.limit}
        run = {**summary, "pose_noise": None if self.pose_noise is None else list(self.pose_noise)}
        (self.folder / f"gallery_{self.stem}.json").write_text(json.dumps(run, sort_keys=True) + "\n")
        write_index(self.folder)
        return summary


def _write_csv(path: Path, entries: list[dict[str, Any]]) -> None:
    with path.open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=GALLERY_FIELDS)
        writer.writeheader()
        writer.writerows(entries)


def _read_csv(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as handle:
        return list(csv.DictReader(handle))


def _cell(text: str) -> str:
    return re.sub(r"\s+", " ", str(text)).replace("|", "\\|")


def write_index(folder: Path) -> Path:
    """``gallery.csv`` and ``README.md`` over every ``gallery_<stem>.csv`` in ``folder``."""
    runs = sorted(folder.glob("gallery_*.csv"))
    entries = [row for path in runs for row in _read_csv(path)]
    _write_csv(folder / "gallery.csv", entries)
    lines = [
        README_TITLE,
        "",
        "Failed attempts of `grasplab eval`, one scene file each: the scene as it was planned at",
        "that attempt. `serve` opens it in the browser with the candidate selected; `sim` re-runs",
        "the grasp at its nominal pose (a run with `--pose-noise` executed it off that pose).",
        "",
    ]
    for path in runs:
        stem = path.stem.removeprefix("gallery_")
        counts_path = folder / f"gallery_{stem}.json"
        if counts_path.is_file():
            counts = json.loads(counts_path.read_text())
            noise = counts.get("pose_noise")
            noise_text = "" if not noise else f", pose noise {noise[0]:g} m / {noise[1]:g}° RMS"
            capped = f" (capped at the first {counts['limit']})" if counts["failures"] > counts["shown"] else ""
            lines.append(f"- `{stem}`: {counts['failures']} failures, {counts['shown']} shown{capped}{noise_text}.")
    lines += ["", "| run | round | attempt | reason | what happened | key | open in the browser | re-run |",
              "|---|---|---|---|---|---|---|---|"]
    for row in entries:
        lines.append(
            f"| {row['run']} | {row['round']} | {row['attempt']} | {row['reason']} | {_cell(row['sentence'])} | "
            f"`{row['key']}` | `{_cell(row['serve'])}` | `{_cell(row['sim'])}` |"
        )
    readme = folder / "README.md"
    readme.write_text("\n".join(lines) + "\n")
    return readme
