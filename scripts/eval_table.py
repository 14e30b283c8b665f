"""Print the Markdown table of every ``summary_*.json`` that ``grasplab eval`` wrote to a folder.

Usage: ``python scripts/eval_table.py docs/eval`` (rows ordered by scene kind, ranker, mode, noise).

Each row gives VGN's two figures: grasp success rate (successes / attempts) and declutter
rate (objects removed by a grasp / objects placed). Summaries written before the
declutter rate existed show their ``percent_cleared`` (successes / objects) instead.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import tyro

KIND_ORDER = ("single", "packed", "pile")
RANKER_ORDER = ("random", "heuristic", "default")
MODE_ORDER = ("floating", "arm")
HEADER = (
    "| scenes | planner | ranker | mode | pose noise | rounds | attempts | success rate | declutter rate | reasons |"
)


def _rank(value: str, order: tuple[str, ...]) -> int:
    return order.index(value) if value in order else len(order)


def _noise(config: dict[str, Any]) -> tuple[float, float]:
    noise = config.get("pose_noise")
    return (0.0, 0.0) if not noise else (float(noise[0]), float(noise[1]))


def _order(summary: dict[str, Any]) -> tuple[Any, ...]:
    c = summary["config"]
    label = c["ranker_label"]
    return (_rank(c["kind"], KIND_ORDER), c.get("planner", "edge_pairs"), _rank(label, RANKER_ORDER), label,
            _rank(c["mode"], MODE_ORDER), _noise(c))


def noise_text(config: dict[str, Any]) -> str:
    """``3 mm / 3°`` or ``none``."""
    if not config.get("pose_noise"):
        return "none"
    metres, degrees = _noise(config)
    return f"{1000 * metres:g} mm / {degrees:g}°"


def declutter_text(summary: dict[str, Any]) -> str:
    """``92.0 % (46/50)``, from ``declutter_rate`` or an older summary's ``percent_cleared``."""
    if "declutter_rate" in summary:
        return (f"{100 * summary['declutter_rate']:.1f} % "
                f"({summary['objects_removed']}/{summary['objects_placed']})")
    return f"{summary['percent_cleared']:.1f} % ({summary['cleared']}/{summary['objects']}, successes only)"


def table(summaries: list[dict[str, Any]]) -> str:
    """The Markdown table, one row per summary, in ``_order``."""
    lines = [HEADER, "|" + "---|" * HEADER.count(" | ") + "---|"]
    for s in sorted(summaries, key=_order):
        c = s["config"]
        reasons = ", ".join(f"{reason} {n}" for reason, n in s["reasons"].items())
        lines.append(
            f"| {c['kind']} | {c.get('planner', 'edge_pairs')} | {c['ranker_label']} | {c['mode']} | "
            f"{noise_text(c)} | {s['rounds']} | {s['attempts']} | "
            f"{100 * s['success_rate']:.1f} % ({s['successes']}/{s['attempts']}) | {declutter_text(s)} | {reasons} |"
        )
    return "\n".join(lines)


def main(folder: Path, /) -> None:
    """Print one row per summary: success rate and declutter rate per kind, ranker, mode and noise.

    Args:
        folder: the eval output folder.
    """
    summaries = [json.loads(p.read_text()) for p in folder.glob("summary_*.json")]
    print(table(summaries))


if __name__ == "__main__":
    tyro.cli(main)
