"""Build a ranking training set from the shipped scenes, labeled by the segmentation rule.

The labels come from :func:`labeling.rules.segmentation_labels` (documented there), not
from a person or the simulator, so `grasplab train` can be tried without labeling first:

    .venv/bin/python scripts/shipped_training_npz.py out/shipped.npz
    .venv/bin/grasplab train out/shipped.npz --ranker all --cv loso --out out/model.json
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from core.planners.edge_pairs import PlannerConfig, plan  # noqa: E402
from core.scene_io import load_any, shipped_scene_names  # noqa: E402
from labeling.rules import segmentation_labels  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", type=Path, help="the .npz to write")
    parser.add_argument("--seed", type=int, default=0, help="the planner's sampling seed")
    args = parser.parse_args()
    config = PlannerConfig()
    X, y, groups, keys = [], [], [], []
    for name in shipped_scene_names():
        scene = load_any(name)
        grasps = plan(scene, config, seed=args.seed)
        labels = segmentation_labels(scene, grasps, config.gripper)
        print(f"{name}: {len(labels)} candidates, labels 0/1/2 = {np.bincount(labels, minlength=3).tolist()}", file=sys.stderr)
        X.append(grasps.features)
        y.append(labels)
        groups += [name] * len(labels)
        keys += grasps.keys.tolist()
        feature_names = grasps.feature_names
    args.out.parent.mkdir(parents=True, exist_ok=True)
    np.savez(
        args.out, X=np.concatenate(X), y=np.concatenate(y), groups=np.array(groups), keys=np.array(keys),
        feature_names=np.array(feature_names),
    )
    print(f"wrote {args.out}", file=sys.stderr)


if __name__ == "__main__":
    main()
