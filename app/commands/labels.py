"""`grasplab labels stats|export|import|undo|redo` and `grasplab label`: the label store from the shell.

JSON goes to stdout; user mistakes raise GraspLabError/ValueError (one line, exit 2).
"""

from __future__ import annotations

import json as json_module
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Literal

from tyro.conf import Positional

if TYPE_CHECKING:
    from core.scene import Scene
    from core.scene_io import SceneIdentity
    from labeling.store import LabelStore

DEFAULT_DB = Path("labels.sqlite")
DEFAULT_SAMPLE = 10_000  # as `grasplab serve --sample` (seed 001 §3.3.2)


NO_STORE_HINT = (
    "create one with `grasplab label SCENE --key KEY --value 0|1|2 --labeler NAME`, "
    "`grasplab simlabel SCENE` or `grasplab serve`"
)


def open_existing_store(db: Path) -> LabelStore:
    """Open a store that must exist; a missing one is a one-line error saying how to create it."""
    from labeling.errors import LabelStoreError
    from labeling.store import LabelStore

    if not Path(db).exists():
        raise LabelStoreError(f"{db}: no label store here; {NO_STORE_HINT}")
    return LabelStore(db, create=False)


def _print_json(payload: object) -> None:
    print(json_module.dumps(payload, indent=2, sort_keys=True))


def stats(db: Positional[Path], json: bool = False) -> int:
    """Labeling progress of every scene in a store: labeled / total, by class and by source.

    Args:
        db: The label store file.
        json: Print JSON instead of a table.
    """

    with open_existing_store(db) as store:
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
    from labeling.training_set import export_training

    fmt = format or ("npz" if out.suffix.lower() == ".npz" else format_of(out))
    chosen = list(scenes) or None
    with open_existing_store(db) as store:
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

    with open_existing_store(db) as store:
        report = import_file(store, file, format)
    _print_json({"file": str(file), "kind": report.kind, "rows": report.rows, "written": report.written})
    return 0


def _reversal(db: Path, labeler: str, scene: str, redo: bool) -> int:

    with open_existing_store(db) as store:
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


def _register_for_label(store: LabelStore, scene: Scene, identity: SceneIdentity, key: str, sample: int, seed: int) -> None:
    """Register the scene and plan its candidates as the browser does; make sure ``key`` is one.

    A scene the store has no candidates for is planned (``sample`` pairs, ``seed``) and
    its candidates stored, so `labels stats` counts them. A key outside that sample but
    valid for the scene (keys are stable) is recomputed and stored on its own.
    """
    import dataclasses

    from core.planners.edge_pairs import PLANNER_NAME, PlannerConfig, features_for_keys, plan

    base = PlannerConfig()
    config = dataclasses.replace(base, candidates=dataclasses.replace(base.candidates, sample_size=sample))
    store.register_identity(identity)
    record = store.scene(identity.name)
    if record is not None and record.n_candidates == 0:
        grasps = plan(scene, config, seed=seed)
        store.add_candidates(identity.name, PLANNER_NAME, grasps)
        print(f"planned {len(grasps)} candidates of {identity.name} into {store.path}", file=sys.stderr)
    if store.missing_candidates(identity.name, [key]):
        try:
            one = features_for_keys(scene, [key], config)
        except ValueError as exc:
            raise ValueError(f"--key: {exc}; see `grasplab plan {identity.name}` for candidate keys") from None
        store.add_candidates(identity.name, PLANNER_NAME, one)


def label(
    scene: Positional[str],
    key: str,
    value: int,
    labeler: str,
    db: Path = DEFAULT_DB,
    source: Literal["human", "sim", "auto"] = "human",
    sample: int = DEFAULT_SAMPLE,
    seed: int = 0,
) -> int:
    """Label one candidate 0 (bad), 1 (mediocre) or 2 (perfect), as the browser's buttons do.

    Creates the store when it is absent. A scene seen for the first time is registered
    and its candidates planned, as the browser does when it opens the scene.

    Args:
        scene: a scene folder, a native .npz, a shipped scene name, or a name already in the store.
        key: The candidate's key (`grasplab plan SCENE` lists them).
        value: 0, 1 or 2.
        labeler: Who labels.
        db: The label store file (created if missing).
        source: human, sim or auto.
        sample: pairs the planner samples when it plans a new scene (as `serve --sample`).
        seed: the planner's sampling seed (as `serve --seed`).
    """
    from core.errors import SceneFormatError
    from core.scene_io import load_any, resolve_scene, scene_identity
    from labeling.schema import LABEL_VALUES
    from labeling.store import LabelStore

    if value not in LABEL_VALUES:  # before anything is created or planned
        raise ValueError(f"{db}: value: expected one of {list(LABEL_VALUES)}, got {value}")
    if sample < 1:
        raise ValueError(f"--sample: expected a positive integer, got {sample}")
    try:
        path = resolve_scene(scene)
    except SceneFormatError:
        if not _store_has_scene(db, scene):
            raise
        path = None  # a name registered earlier whose files are not at hand: label it by name
    if path is None:
        name = scene
        with open_existing_store(db) as store:
            event_id = store.label(name, key, value, labeler, source)
            current = store.current_label(name, key)
    else:
        loaded = load_any(path)
        identity = scene_identity(loaded, path=path)
        name = identity.name
        with LabelStore(db) as store:
            _register_for_label(store, loaded, identity, key, sample, seed)
            event_id = store.label(name, key, value, labeler, source)
            current = store.current_label(name, key)
    _print_json(
        {"event": event_id, "scene": name, "key": key, "current": None if current is None else current._asdict()}
    )
    return 0


def _store_has_scene(db: Path, name: str) -> bool:

    if not db.is_file():
        return False
    with open_existing_store(db) as store:
        return store.scene(name) is not None
