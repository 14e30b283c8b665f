"""`grasplab serve`: the web app on viser."""

from __future__ import annotations

import logging
from pathlib import Path


def served_models(model: tuple[Path, ...], default_model: bool = True, manifest: Path | None = None) -> tuple[Path, ...]:
    """The models to offer: ``model`` if given, else the shipped default model if the
    manifest ships one (:func:`core.ranking.default.default_ranker`), else none (the heuristic).

    The file is only checked for existence here; the server validates it on start and
    loads it again on first use.
    """
    from core.ranking.default import DEFAULT_MANIFEST, default_ranker

    if model or not default_model:
        return tuple(model)
    shipped = default_ranker(manifest or DEFAULT_MANIFEST).model_path
    return () if shipped is None else (shipped,)


def serve(
    scene: str | None = None,
    host: str = "127.0.0.1",
    port: int = 8080,
    scenes_dir: Path | None = None,
    max_points: int = 150_000,
    sample: int = 10_000,
    seed: int = 0,
    model: tuple[Path, ...] = (),
    default_model: bool = True,
    db: Path = Path("labels.sqlite"),
    labeling_token: str | None = None,
    labelers: Path | None = None,
    select: str | None = None,
) -> int:
    """Serve GraspLab in the browser.

    Args:
        scene: the scene to open first: a shipped scene's name or a scene folder
            (default: the bundled default scene).
        host: the interface to bind. The default stays on this machine; pass 0.0.0.0 to
            let other machines connect.
        port: the TCP port.
        scenes_dir: a folder whose sub-folders are scenes, offered beside the shipped ones.
        max_points: at most this many cloud points are sent to each browser.
        sample: how many candidate pairs the planner samples per scene (seed 001: 10,000).
        seed: the planner's sampling seed.
        model: saved ranker models (JSON) to offer; the first is used by default.
        default_model: without --model, rank with the shipped default model when
            models/default.json ships one (else the heuristic).
        db: the label store (SQLite), created on first use.
        labeling_token: clients must enter this token for anything that writes or costs the
            server (label, train, simulate, re-plan, present, the hand camera); others view read-only. Defaults to the GRASPLAB_TOKEN environment variable.
        labelers: a JSON file of labeler name -> token: each name then needs its own token
            to label (without it, labeler names are self-asserted).
        select: open with the candidate of this key selected (in the start scene, at the
            default sample and seed).
    """
    from app.permissions import load_labelers
    from app.scene_view import ViewStyle
    from app.server import GraspLabApp, PlannerBounds, PlannerDefaults, ServeConfig

    if not 0 < port < 65536:
        raise ValueError(f"--port: expected 1..65535, got {port}")
    if scenes_dir is not None and not scenes_dir.is_dir():
        raise ValueError(f"--scenes-dir: {scenes_dir} is not a folder")
    logging.getLogger("grasplab").setLevel(logging.INFO)
    bounds = PlannerBounds()
    if not bounds.min_sample_size <= sample <= bounds.max_sample_size:
        raise ValueError(f"--sample: expected {bounds.min_sample_size}..{bounds.max_sample_size}, got {sample}")
    if not 0 <= seed <= bounds.max_seed:
        raise ValueError(f"--seed: expected 0..{bounds.max_seed}, got {seed}")
    if select is not None and not select.strip():
        raise ValueError("--select: expected a candidate key, e.g. edge:312,118:355,120")
    labeler_tokens = load_labelers(labelers) if labelers is not None else None
    for path in model:
        if not path.is_file():
            raise ValueError(f"--model: {path} is not a file")
    model = served_models(model, default_model)
    import os

    token = labeling_token if labeling_token is not None else os.environ.get("GRASPLAB_TOKEN") or None
    config = ServeConfig(
        scene=scene, host=host, port=port, scenes_dir=scenes_dir, style=ViewStyle(max_points=max_points),
        planner=PlannerDefaults(sample_size=sample, seed=seed), models=tuple(model), db=db,
        labeling_token=token, labelers=labeler_tokens, select=select.strip() if select else None,
    )
    app = GraspLabApp(config)
    print(f"GraspLab: open http://{'localhost' if host == '127.0.0.1' else host}:{app.port}", flush=True)
    app.serve_forever()
    return 0
