"""The markdown tables of docs/gpa/eval.md from the eval runs' CSVs in docs/gpa/eval/.

- per run (scene kind, planner): attempts, grasp success rate, declutter rate, reasons;
- per GPA mode, from each attempt's key (``gpa:sc:``, ``gpa:ftf:``, ``gpa:cluster:``,
  ``gpa:bbox:``): attempts and successes, beside the seed's real-robot anchors;
- stack unloading in the style of the seed's Table 6: per pile round, how many of its
  objects were left on the table (not removed by a grasp).

Run: ``.venv/bin/python scripts/gpa_eval_table.py [FOLDER ...]`` (default docs/gpa/eval; several
folders: the chunks of one run, e.g. the stacks of seeds 0-3, count as one run).
"""

from __future__ import annotations

import csv
import sys
from collections import Counter, defaultdict
from pathlib import Path

MODE_PREFIX = {"sc": "suction", "ftf": "three fingers", "cluster": "two fingers (Cluster)",
               "bbox": "two fingers (BBox)"}
SEED_ANCHORS = {"suction": "95.5 %", "three fingers": "90.9 %", "two fingers (Cluster)": "84.7 % (two fingers)",
                "two fingers (BBox)": "84.7 % (two fingers)"}
NOT_ATTEMPTS = ("no_candidates", "no_attempt")
REMOVING = ("success", "wrong_object")


def _runs(folders: list[Path]) -> dict[tuple[str, str, str], list[dict]]:
    """(scene kind, mode, planner) -> the attempts rows of each run's CSV in ``folders``; a run in
    several folders (chunks by seed of one long run) is one run, its rounds told apart by folder."""
    runs: dict[tuple[str, str, str], list[dict]] = {}
    for index, folder in enumerate(folders):
        for path in sorted(folder.glob("attempts_*.csv")):
            parts = path.stem.split("_")  # attempts_<kind>_<ranker>_<arm|floating>[_<planner...>]
            if len(parts) < 4 or parts[3] not in ("arm", "floating"):
                continue
            kind, mode = parts[1], parts[3]
            planner = "_".join(parts[4:]) or "edge_pairs"
            with path.open() as f:
                rows = [{**r, "round": f"{index}:{r['round']}"} for r in csv.DictReader(f)]
            runs.setdefault((kind, mode, planner), []).extend(rows)
    return runs


def _pct(k: int, n: int) -> str:
    return f"{100 * k / n:.1f} % ({k}/{n})" if n else "–"


def run_table(runs: dict[tuple[str, str], list[dict]]) -> str:
    lines = ["| scenes | hands | planner | rounds | attempts | success rate | cleared | reasons |",
             "|---|---|---|---|---|---|---|---|"]
    for (kind, mode, planner), rows in sorted(runs.items()):
        attempts = [r for r in rows if r["reason"] not in NOT_ATTEMPTS]
        successes = sum(r["success"] == "True" for r in attempts)
        placed = sum({r["round"]: int(r["objects_total"]) for r in rows}.values())
        removed = sum(r["reason"] in REMOVING for r in attempts)
        reasons = Counter(r["reason"] for r in rows)
        lines.append(f"| {kind} | {mode} | {planner} | {len({r['round'] for r in rows})} | {len(attempts)} | "
                     f"{_pct(successes, len(attempts))} | {_pct(removed, placed)} | "
                     + ", ".join(f"{k} {v}" for k, v in sorted(reasons.items())) + " |")
    return "\n".join(lines)


def mode_table(runs: dict[tuple[str, str], list[dict]]) -> str:
    lines = ["| scenes | hands | mode (GPA's choice) | attempts | success rate | seed 000 real robot |",
             "|---|---|---|---|---|---|"]
    for (kind, hands, planner), rows in sorted(runs.items()):
        if planner != "gpa":
            continue
        by_mode: dict[str, list[bool]] = defaultdict(list)
        for r in rows:
            if r["reason"] in NOT_ATTEMPTS:
                continue
            prefix = r["key"].split(":")[1]
            by_mode[MODE_PREFIX.get(prefix, prefix)].append(r["success"] == "True")
        for mode in MODE_PREFIX.values():
            if mode in by_mode:
                results = by_mode[mode]
                lines.append(f"| {kind} | {hands} | {mode} | {len(results)} | {_pct(sum(results), len(results))} | "
                             f"{SEED_ANCHORS[mode]} |")
        every = [r["success"] == "True" for r in rows if r["reason"] not in NOT_ATTEMPTS]
        anchor = "91.25 %" if kind == "single" else "92.24 % (100 stacks)"
        lines.append(f"| {kind} | {hands} | **all** | {len(every)} | {_pct(sum(every), len(every))} | {anchor} |")
    return "\n".join(lines)


def stack_table(runs: dict[tuple[str, str], list[dict]]) -> str:
    lines = ["| hands | planner | stacks | objects per stack | stacks by objects left on the table (0, 1, 2, ...) |"
             " objects removed |", "|---|---|---|---|---|---|"]
    for (kind, mode, planner), rows in sorted(runs.items()):
        if kind != "pile":
            continue
        left: Counter[int] = Counter()
        per_round: dict[str, list[dict]] = defaultdict(list)
        for r in rows:
            per_round[r["round"]].append(r)
        for round_rows in per_round.values():
            total = int(round_rows[0]["objects_total"])
            removed = sum(r["reason"] in REMOVING for r in round_rows)
            left[total - removed] += 1
        most = max(left) if left else 0
        counts = ", ".join(str(left.get(k, 0)) for k in range(most + 1))
        totals = {int(r[0]["objects_total"]) for r in per_round.values()}
        placed = sum(int(r[0]["objects_total"]) for r in per_round.values())
        removed = sum(r["reason"] in REMOVING for rr in per_round.values() for r in rr)
        lines.append(f"| {mode} | {planner} | {len(per_round)} | {', '.join(map(str, sorted(totals)))} | {counts} | "
                     f"{_pct(removed, placed)} |")
    return "\n".join(lines)


def main() -> None:
    runs = _runs([Path(a) for a in sys.argv[1:]] or [Path("docs/gpa/eval")])
    print("### Runs\n\n" + run_table(runs) + "\n\n### GPA by mode\n\n" + mode_table(runs)
          + "\n\n### Stack unloading (seed 000 Table 6 style)\n\n" + stack_table(runs))


if __name__ == "__main__":
    main()
