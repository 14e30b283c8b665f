"""Scene commands: `info`, `import-cloud` and `export-cloud`."""

from __future__ import annotations

import json
import sys
from pathlib import Path


def scene_summary(scene_arg: str, scenes_dir: Path | None = None) -> dict[str, object]:
    """Load, validate and summarise one scene (what `grasplab info` prints)."""
    import numpy as np

    from core.depth import DepthFilterConfig, filter_depth
    from core.scene_io import load_any

    scene = load_any(scene_arg, scenes_dir)
    height, width = scene.shape
    valid = scene.valid
    depths = scene.depth[valid]
    filtered = filter_depth(scene.depth, DepthFilterConfig())
    return {
        "name": scene.name,
        "image_size": [width, height],
        "valid_depth_fraction": round(float(valid.mean()), 4),
        "depth_range_m": [round(float(depths.min()), 4), round(float(depths.max()), 4)]
        if depths.size
        else None,
        "table_z": scene.table_z,
        "objects": [{"id": o.id, "urdf": o.urdf, "scale": o.scale} for o in scene.objects],
        "points_after_filtering": int(np.isfinite(filtered.depth).sum()),
        "has_segmentation": scene.segmentation is not None,
    }


def info(scene: str, /, json_output: bool = False, scenes_dir: Path | None = None) -> int:
    """Print a summary of a scene and exit 0; exit 2 with one error line if it is invalid.

    Args:
        scene: a scene folder, a native .npz, or the name of a shipped scene.
        json_output: print the summary as JSON instead of text.
        scenes_dir: an extra folder of scenes to look names up in.
    """
    summary = scene_summary(scene, scenes_dir)
    if json_output:
        print(json.dumps(summary, indent=2))
        return 0
    width, height = summary["image_size"]  # type: ignore[misc]
    lo_hi = summary["depth_range_m"]
    lines = [
        f"scene        {summary['name']}",
        f"image        {width} x {height}",
        f"valid depth  {100 * summary['valid_depth_fraction']:.1f} % (raw, before filtering)",  # type: ignore[operator]
        f"depth range  {lo_hi[0]:.3f} – {lo_hi[1]:.3f} m" if lo_hi else "depth range  (no valid depth)",  # type: ignore[index]
        f"table z      {summary['table_z']:.4f} m",
        f"points       {summary['points_after_filtering']} after filtering",
        f"segmentation {'yes' if summary['has_segmentation'] else 'no'}",
        f"objects      {len(summary['objects'])}",  # type: ignore[arg-type]
    ]
    lines += [f"  #{o['id']:<3} {o['urdf']}  (scale {o['scale']:g})" for o in summary["objects"]]  # type: ignore[union-attr]
    print("\n".join(lines))
    return 0


def import_cloud(cloud: Path, out_dir: Path, /, camera: Path) -> int:
    """Project a PLY/PCD point cloud through a camera into a scene folder (z-buffered).

    Args:
        cloud: the PLY or PCD file (points in the world frame unless the camera JSON says
            "frame": "camera").
        out_dir: the scene folder to write.
        camera: camera JSON with K, T_world_cam, width, height (optional name, table_z,
            T_world_robot, frame).
    """
    from core.cloud_io import import_cloud as import_cloud_scene
    from core.scene_io import save_scene

    scene = import_cloud_scene(cloud, camera)
    save_scene(scene, out_dir)
    print(f"wrote {out_dir} ({int(scene.valid.sum())} valid depth pixels)", file=sys.stderr)
    return 0


def export_cloud(scene: str, out: Path, /, filtered: bool = True, scenes_dir: Path | None = None) -> int:
    """Export a scene's coloured world point cloud to PLY (with a camera JSON beside it).

    Args:
        scene: a scene folder, a native .npz, or the name of a shipped scene.
        out: the PLY file to write.
        filtered: export the filtered depth (median + far-side fill) instead of the raw one.
        scenes_dir: an extra folder of scenes to look names up in.
    """
    from core.cloud_io import camera_json_dict, export_ply
    from core.depth import DepthFilterConfig, filter_depth
    from core.scene_io import load_any

    loaded = load_any(scene, scenes_dir)
    depth = filter_depth(loaded.depth, DepthFilterConfig()).depth if filtered else None
    count = export_ply(loaded, out, depth=depth)
    camera_path = out.with_suffix(".camera.json")
    camera_path.write_text(json.dumps(camera_json_dict(loaded), indent=2) + "\n")
    print(f"wrote {out} ({count} points) and {camera_path}", file=sys.stderr)
    return 0
