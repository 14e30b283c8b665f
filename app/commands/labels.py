"""`grasplab labels stats|export|import|undo|redo` and `grasplab label`: the label store from the shell.

JSON goes to stdout; user mistakes raise GraspLabError/ValueError (one line, exit 2).
"""

from __future__ import annotations

import json as json_module
import sys
from pathlib import Path
from typing import Literal

from tyro.conf import Positional

DEFAULT_DB = Path("labels.sqlite")


def _print_json(payload: object) -> None:
    print(json_module.dumps(payload, indent=2, sort_keys=True))


def stats(db: Positional[Path], json: bool = False) -> int:
    """Labeling progress of every scene in a store: labeled / total, by class and by source.

    Args:
        db: The label store file.
        json: Print JSON instead of a table.
    """
    from labeling.store import LabelStore

    with LabelStore(db, create=False) as store:
        progress = [store.progress(s.name) for s in store.scenes()]
        n_events = store.count_events()
    if json:
        _print_json({"db": str(db), "events": n_events, "scenes": [p.to_dict() for p in progress]})
        return 0
    header = f"{'scene':<24} {'labeled':>8} {'total':>7}   0/1/2          human/sim/auto"
    print(header)
    for p in progress:
        classes = "/".join(str(p.by_class[v]) for v in sorted(p.by_class))
        sources = "/".join(str(n) for n in p.by_source.values())
        print(f"{p.scene:<24} {p.labeled:>8} {p.total:>7}   {classes:<14} {sources}")
    print(f"{len(progress)} scenes, {n_events} events in {db}")
    return 0


def export(
    db: Positional[Path],
    out: Positional[Path],
    format: Literal["npz", "csv", "jsonl"] | None = None,
    what: Literal["labels", "events"] = "labels",
    scenes: tuple[str, ...] = (),
    scenes_root: tuple[Path, ...] = (),
) -> int:
    """Export current labels or the event log (CSV/JSONL), or a training set (npz).

    Args:
        db: The label store file.
        out: The file to write.
        format: npz (training arrays with recomputed features), csv or jsonl; default from OUT's suffix.
        what: For csv/jsonl: the current labels, or the full event log.
        scenes: Scenes to export (default: all).
        scenes_root: For npz: folders holding scene folders, searched before the shipped scenes.
    """
    from labeling.export import export_events, export_labels, format_of
    from labeling.store import LabelStore
    from labeling.training_set import export_training

    fmt = format or ("npz" if out.suffix.lower() == ".npz" else format_of(out))
    chosen = list(scenes) or None
    with LabelStore(db, create=False) as store:
        if fmt == "npz":
            path = export_training(store, chosen, None, list(scenes_root), out=out)
            import numpy as np

            with np.load(path) as arrays:
                rows = len(arrays["y"])
            if rows == 0:
                path.unlink()
                raise ValueError(f"{db}: labels: no human or sim labels to export as a training set")
        elif what == "events":
            rows = export_events(store, out, fmt, chosen)
        else:
            rows = export_labels(store, out, fmt, chosen)
    print(f"wrote {rows} rows to {out}", file=sys.stderr)
    _print_json({"out": str(out), "format": fmt, "what": "training" if fmt == "npz" else what, "rows": rows})
    return 0


def import_(db: Positional[Path], file: Positional[Path], format: Literal["csv", "jsonl"] | None = None) -> int:
    """Merge a labels or events file (CSV/JSONL) into a store, in one transaction.

    Args:
        db: The label store file (it must exist, with the file's scenes registered).
        file: The CSV or JSONL file to import.
        format: csv or jsonl; default from FILE's suffix.
    """
    from labeling.importer import import_file
    from labeling.store import LabelStore

    with LabelStore(db, create=False) as store:
        report = import_file(store, file, format)
    _print_json({"file": str(file), "kind": report.kind, "rows": report.rows, "written": report.written})
    return 0


def _reversal(db: Path, labeler: str, scene: str, redo: bool) -> int:
    from labeling.store import LabelStore

    with LabelStore(db, create=False) as store:
        if store.scene(scene) is None:
            raise ValueError(f"{db}: scene: unknown scene {scene!r}")
        event = store.redo(labeler, scene) if redo else store.undo(labeler, scene)
        current = None if event is None else store.current_label(scene, event.key)
    _print_json(
        {
            "event": None if event is None else event.to_dict(),
            "current": None if current is None else current._asdict(),
        }
    )
    if event is None:
        print(f"nothing to {'redo' if redo else 'undo'} for {labeler} in {scene}", file=sys.stderr)
    return 0


def undo(db: Positional[Path], labeler: str, scene: str) -> int:
    """Undo a labeler's latest label or clear in a scene (same history as the browser's Undo).

    Args:
        db: The label store file.
        labeler: Whose action to undo.
        scene: The scene name.
    """
    return _reversal(db, labeler, scene, redo=False)


def redo(db: Positional[Path], labeler: str, scene: str) -> int:
    """Redo a labeler's latest undo in a scene.

    Args:
        db: The label store file.
        labeler: Whose undo to redo.
        scene: The scene name.
    """
    return _reversal(db, labeler, scene, redo=True)


def _scene_name(scene: str) -> str:
    """The store name of a scene folder, ``.npz`` or catalogue name; ``scene`` itself otherwise."""
    from core.errors import SceneFormatError
    from core.scene_io import scene_identity

    try:
        return scene_identity(scene).name
    except SceneFormatError:
        return scene


def label(
    scene: Positional[str],
    key: str,
    value: int,
    labeler: str,
    db: Path = DEFAULT_DB,
    source: Literal["human", "sim", "auto"] = "human",
) -> int:
    """Label one candidate 0 (bad), 1 (mediocre) or 2 (perfect), as the browser's buttons do.

    Args:
        scene: The scene name (or its folder) as registered in the store.
        key: The candidate's key.
        value: 0, 1 or 2.
        labeler: Who labels.
        db: The label store file.
        source: human, sim or auto.
    """
    from labeling.store import LabelStore

    name = _scene_name(scene)
    with LabelStore(db, create=False) as store:
        event_id = store.label(name, key, value, labeler, source)
        current = store.current_label(name, key)
    _print_json(
        {"event": event_id, "scene": name, "key": key, "current": None if current is None else current._asdict()}
    )
    return 0
