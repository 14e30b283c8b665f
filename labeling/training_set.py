"""Training sets from a label store: features recomputed from each scene for its labeled keys.

The store keeps labels and geometry, not features, so a training set always uses the
current feature code: each scene is loaded from its folder or ``.npz`` and
``core.planners.edge_pairs.features_for_keys`` recomputes the features of the stored
keys. Scenes are found by their identity's name (``core.scene_io.scene_identity``): at
the path the store recorded, then under the given roots, then among the shipped scenes
(``static_scenes/``).

Arrays (``np.savez``, no pickles):

- ``X`` : (n, F) float32 features
- ``y`` : (n,) int64 labels 0/1/2
- ``groups`` : (n,) int32 index into ``scenes`` (one group per scene, for
  leave-one-scene-out and per-scene ranking)
- ``scenes`` : (S,) str scene names
- ``keys`` : (n,) str candidate keys
- ``sources`` : (n,) str source of each label
- ``feature_names`` : (F,) str
"""

from __future__ import annotations

import json
import logging
import os
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from labeling.errors import LabelValueError
from labeling.store import LabelStore

logger = logging.getLogger(__name__)

# Seed 001 §3.6.1 filters the prefilter's rejects out *before* machine learning, so
# `auto` labels (which are exactly those rejects) are left out of training by default.
TRAINING_SOURCES = ("human", "sim")
SCENE_JSON = "scene.json"


def _default_roots() -> list[Path]:
    from core.scene_io import static_scenes_dir

    return [static_scenes_dir()]


def find_scene_source(
    name: str, roots: Sequence[str | os.PathLike[str]] = (), recorded: str | os.PathLike[str] | None = None
) -> Path:
    """The folder or ``.npz`` of the scene called ``name`` (its scene.json ``name``).

    Tries ``recorded`` (the path the store remembers) first, then under ``roots`` in order
    and the shipped scenes: ``root/name``, ``root/name.npz``, then any folder or ``.npz``
    whose scene.json says ``name``. Raises LabelValueError if none matches.
    """
    if recorded is not None and _source_name(Path(recorded)) == name:
        return Path(recorded)
    search = [Path(r) for r in roots] + _default_roots()
    for root in search:
        for candidate in (root / name, root / f"{name}.npz"):
            if _source_name(candidate) == name:
                return candidate
    for root in search:
        for candidate in [root, *sorted(root.glob("*/")), *sorted(root.glob("*.npz"))]:
            if _source_name(candidate) == name:
                return candidate
    raise LabelValueError(f"scene: no folder or .npz for scene {name!r} under {[str(r) for r in search]}")


find_scene_dir = find_scene_source  # the name before .npz scenes were found too


def _source_name(path: Path) -> str | None:
    """The scene.json ``name`` of a scene folder or native ``.npz``; None if it is neither."""
    try:
        if path.is_dir():
            text = (path / SCENE_JSON).read_text(encoding="utf-8")
        elif path.suffix == ".npz" and path.is_file():
            with np.load(path, allow_pickle=False) as arrays:
                text = str(arrays["scene_json"])
        else:
            return None
        data = json.loads(text)
    except (OSError, ValueError, KeyError):
        return None
    value = data.get("name") if isinstance(data, dict) else None
    return value if isinstance(value, str) else None


def _scene_features(
    name: str, scene: object, source: Path, keys: list[str], planner_config: object | None
) -> tuple[dict[str, npt.NDArray[np.float32]], tuple[str, ...]]:
    """Features per key recomputed for one scene, and the feature names."""
    from core.planners.edge_pairs import features_for_keys

    try:
        grasps = features_for_keys(scene, keys, planner_config)
    except ValueError as exc:  # a key that no longer fits the scene: say which scene
        raise LabelValueError(f"scene {name!r} ({source}): {exc}") from None
    features = np.asarray(grasps.features, dtype=np.float32)
    by_key = {str(k): features[i] for i, k in enumerate(grasps.keys)}
    missing = [k for k in keys if k not in by_key]
    if missing:
        logger.warning("scene %r: %d labeled keys were not recomputed (e.g. %r); left out", name, len(missing), missing[0])
    return by_key, tuple(str(n) for n in grasps.feature_names)


def training_arrays(
    store: LabelStore,
    scenes: Iterable[str] | None = None,
    planner_config: object | None = None,
    scenes_root: Sequence[str | os.PathLike[str]] | str | os.PathLike[str] | None = None,
    sources: Sequence[str] = TRAINING_SOURCES,
) -> dict[str, npt.NDArray[Any]]:
    """The training arrays (see the module docstring) for the labeled keys of ``scenes``.

    scenes : scene names, default every registered scene with a label.
    planner_config : passed to ``features_for_keys`` (its default when None).
    scenes_root : folder(s) to find scene folders in, before the shipped scenes.
    sources : label sources to train on (default human and sim; see TRAINING_SOURCES).
    """
    from core.scene_io import load_any, scene_identity

    roots = [] if scenes_root is None else [scenes_root] if isinstance(scenes_root, str | os.PathLike) else list(scenes_root)
    names = [s.name for s in store.scenes()] if scenes is None else list(scenes)
    rows_X: list[npt.NDArray[np.float32]] = []
    y: list[int] = []
    groups: list[int] = []
    keys_out: list[str] = []
    sources_out: list[str] = []
    used_scenes: list[str] = []
    feature_names: tuple[str, ...] | None = None
    for name in names:
        record = store.scene(name)
        if record is None:
            raise LabelValueError(f"{store.path}: scene: unknown scene {name!r}")
        labels = {k: r for k, r in store.current_label_records(name).items() if r.source in sources}
        if not labels:
            continue
        source = find_scene_source(name, roots, record.source)
        scene = load_any(source)
        if scene_identity(scene).content_hash != record.content_hash:
            logger.warning("scene %r: %s differs from the labeled content; keys may be stale", name, source)
        features, names_here = _scene_features(name, scene, source, sorted(labels), planner_config)
        if feature_names is not None and names_here != feature_names:
            raise LabelValueError(f"scene {name!r}: feature_names differ from the previous scenes'")
        feature_names = names_here
        group = len(used_scenes)
        used_scenes.append(name)
        for key in sorted(labels):
            if key in features:
                rows_X.append(features[key])
                y.append(labels[key].value)
                groups.append(group)
                keys_out.append(key)
                sources_out.append(labels[key].source)
    n_features = len(feature_names or ())
    return {
        "X": np.array(rows_X, dtype=np.float32).reshape(len(rows_X), n_features),
        "y": np.array(y, dtype=np.int64),
        "groups": np.array(groups, dtype=np.int32),
        "scenes": np.array(used_scenes, dtype=str),
        "keys": np.array(keys_out, dtype=str),
        "sources": np.array(sources_out, dtype=str),
        "feature_names": np.array(feature_names or (), dtype=str),
    }


def export_training_arrays(
    db_path: str | os.PathLike[str],
    scenes: Iterable[str] | None = None,
    planner_config: object | None = None,
    scenes_root: Sequence[str | os.PathLike[str]] | str | os.PathLike[str] | None = None,
    sources: Sequence[str] = TRAINING_SOURCES,
) -> dict[str, npt.NDArray[Any]]:
    """Open the store at ``db_path`` (it must exist) and return :func:`training_arrays`."""
    with LabelStore(db_path, create=False) as store:
        return training_arrays(store, scenes, planner_config, scenes_root, sources)


def export_training(
    store: LabelStore,
    scenes: Iterable[str] | None = None,
    planner_config: object | None = None,
    scenes_root: Sequence[str | os.PathLike[str]] | str | os.PathLike[str] | None = None,
    out: str | os.PathLike[str] = "labels_training.npz",
    sources: Sequence[str] = TRAINING_SOURCES,
) -> Path:
    """Write :func:`training_arrays` to the ``.npz`` file ``out``; return its path."""
    arrays = training_arrays(store, scenes, planner_config, scenes_root, sources)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    with out.open("wb") as handle:
        np.savez(handle, **arrays)
    return out
