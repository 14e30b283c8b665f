"""Why each candidate a GPA planner considered was kept or dropped (issue 14's planner interface).

Every planning function takes a ``DropLog``: a ``Counter`` of drop reasons (the per-object
counts ``ObjectReport.dropped`` shows) that also keeps one entry per candidate dropped —
its key when it already had a pose (``sc:5:509,-102,20``, the key it would have had), else
what was considered (``sc:5:face 2`` for a whole face, ``cluster:5:walls 1-3`` for a wall
pair, ``ftf:5`` for the object). The decision flow then adds the kept candidates (valid or
colliding, with the quality or the colliding points) and the ones it set aside (beyond the
per-object cap, or of a mode it rejected), so every candidate has exactly one
``CandidateReason``.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable, Sequence
from dataclasses import dataclass


@dataclass(frozen=True)
class CandidateReason:
    """The fate of one considered candidate.

    Attributes:
        key: the candidate's key (as in the GraspSet when kept), or what was considered.
        object_id: the object's segment id.
        mode: the GPA mode (``metrics.MODES``) that considered it.
        kept: True when it is in the GraspSet.
        reason: one phrase: why kept, or why dropped.
    """

    key: str
    object_id: int
    mode: str
    kept: bool
    reason: str

    def line(self) -> str:
        """``<key>  kept: valid, quality 0.83`` or ``<key>  dropped: cup disc off the face``."""
        return f"{self.key}  {'kept' if self.kept else 'dropped'}: {self.reason}"


class DropLog(Counter):
    """Counts of drop reasons (a ``Counter``) plus one (subject, reason) entry per dropped candidate."""

    def __init__(self) -> None:
        super().__init__()
        self.entries: list[tuple[str, str]] = []

    def drop(self, reason: str, subject: str) -> None:
        """Record one candidate (``subject``) dropped for ``reason``."""
        self[reason] += 1
        self.entries.append((subject, reason))

    def drop_all(self, reason: str, subjects: Iterable[str]) -> None:
        """Record several candidates dropped for the same reason."""
        for subject in subjects:
            self.drop(reason, subject)


def reason_of(reports: Sequence, key: str) -> CandidateReason | None:
    """The reason recorded for ``key`` in per-object reports (``ObjectReport.candidates``), or None."""
    key = str(key)
    for report in reports:
        for reason in getattr(report, "candidates", ()):
            if reason.key == key:
                return reason
    return None


def reasons_text(reports: Sequence) -> str:
    """Every candidate's line (``CandidateReason.line``), object by object in picking order."""
    lines = []
    for report in reports:
        for reason in getattr(report, "candidates", ()):
            lines.append(f"object {reason.object_id} {reason.mode}: {reason.line()}")
    return "\n".join(lines)
