"""Seed 000 Tables 1-2 analogues: d_CoG and grasp depth of each planner's top grasp.

15 objects of varied shape (project-made boxes, cylinders and balls written as
primitive URDFs, pybullet_data's jenga, lego, duck and teddy, and irregular
``random_urdfs`` from 000-499), each dropped in 5 seeded poses onto the table and
rendered by the scene generator's camera with its sensor noise. On each scene every
planner proposes grasps; its top grasp (valid ones first, then its own score) is
measured against the simulator's ground truth:

- d_CoG: horizontal distance from the grasp point (the contacts' centre; suction: the
  cup point) to the object's centre of mass, mm (seed 000 Table 1);
- depth: the object's highest point minus the grasp point's height, mm (Table 2).

``random`` is a seeded random candidate of the edge-pair planner (the baseline). A pose
counts as found when the planner has a valid (prefilter OK) candidate on the object.

Writes ``docs/gpa/tables.md`` and ``docs/gpa/tables.json``.

Run: ``nice -n 10 .venv/bin/python scripts/gpa_tables.py [--poses 5] [--out docs/gpa]``
"""

from __future__ import annotations

import argparse
import json
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

PLANNERS = ("edge_pairs", "random", "suction", "three_finger", "cluster", "bbox", "gpa")
SEED = 14  # issue 14
DENSITY = 600.0  # kg/m^3 of the primitives (ours: wood)
POSE_SPREAD = 0.03  # m, the objects land within this of the workspace centre


@dataclass(frozen=True)
class TestObject:
    """One object: a primitive (``box`` / ``cylinder`` / ``ball`` with ``size`` m) or a URDF reference."""

    name: str
    shape: str
    size: tuple[float, ...] = ()
    urdf: str = ""
    scale: float = 1.0


OBJECTS = (
    TestObject("cube block", "box", (0.05, 0.05, 0.05)),
    TestObject("flat brick", "box", (0.08, 0.045, 0.025)),
    TestObject("tall box", "box", (0.06, 0.035, 0.045)),
    TestObject("cylinder block", "cylinder", (0.025, 0.06)),
    TestObject("puck", "cylinder", (0.035, 0.025)),
    TestObject("thin rod", "cylinder", (0.014, 0.08)),
    TestObject("ball", "ball", (0.032,)),
    TestObject("small ball", "ball", (0.022,)),
    TestObject("jenga block", "urdf", urdf="pybullet_data:jenga/jenga.urdf", scale=0.9),
    TestObject("lego brick", "urdf", urdf="pybullet_data:lego/lego.urdf", scale=1.41),
    TestObject("duck", "urdf", urdf="pybullet_data:duck_vhacd.urdf", scale=0.582),
    TestObject("teddy", "urdf", urdf="pybullet_data:teddy_vhacd.urdf", scale=0.592),
    TestObject("random 012", "random", urdf="012"),
    TestObject("random 261", "random", urdf="261"),
    TestObject("random 440", "random", urdf="440"),
)


def _primitive_urdf(obj: TestObject) -> str:
    if obj.shape == "box":
        sx, sy, sz = obj.size
        geometry = f'<box size="{sx} {sy} {sz}"/>'
        mass = DENSITY * sx * sy * sz
        inertia = (mass / 12 * (sy**2 + sz**2), mass / 12 * (sx**2 + sz**2), mass / 12 * (sx**2 + sy**2))
    elif obj.shape == "cylinder":
        r, h = obj.size
        geometry = f'<cylinder radius="{r}" length="{h}"/>'
        mass = DENSITY * np.pi * r**2 * h
        side = mass / 12 * (3 * r**2 + h**2)
        inertia = (side, side, mass * r**2 / 2)
    else:
        (r,) = obj.size
        geometry = f'<sphere radius="{r}"/>'
        mass = DENSITY * 4 / 3 * np.pi * r**3
        inertia = (2 / 5 * mass * r**2,) * 3
    ixx, iyy, izz = inertia
    return (
        f'<?xml version="1.0"?>\n<robot name="{obj.shape}">\n <link name="base">\n'
        f'  <inertial><origin xyz="0 0 0"/><mass value="{mass:.6f}"/>'
        f'<inertia ixx="{ixx:.3e}" iyy="{iyy:.3e}" izz="{izz:.3e}" ixy="0" ixz="0" iyz="0"/></inertial>\n'
        f'  <visual><geometry>{geometry}</geometry><material name="c"><color rgba="0.8 0.5 0.3 1"/></material></visual>\n'
        f"  <collision><geometry>{geometry}</geometry></collision>\n </link>\n</robot>\n"
    )


def _primitive_points(obj: TestObject) -> np.ndarray:
    """(M, 3) points on the primitive's surface in its link frame (for its top and bottom)."""
    if obj.shape == "box":
        return np.stack(np.meshgrid([-0.5, 0.5], [-0.5, 0.5], [-0.5, 0.5]), -1).reshape(-1, 3) * obj.size
    if obj.shape == "cylinder":
        r, h = obj.size
        t = np.linspace(0, 2 * np.pi, 72, endpoint=False)
        rim = np.column_stack([r * np.cos(t), r * np.sin(t)])
        return np.vstack([np.column_stack([rim, np.full(72, z)]) for z in (-h / 2, h / 2)])
    (r,) = obj.size
    return np.array([[0, 0, r], [0, 0, -r]], dtype=np.float64)


def _reference(obj: TestObject, assets: Path) -> tuple[str, float, Path | None]:
    """(urdf reference, scale, scene folder for relative references)."""
    from sim.objects import RANDOM_URDF_SCALES, random_urdf_reference

    if obj.shape == "random":
        index = int(obj.urdf)
        return random_urdf_reference(index), RANDOM_URDF_SCALES[index], None
    if obj.shape == "urdf":
        return obj.urdf, obj.scale, None
    path = assets / f"{obj.name.replace(' ', '_')}.urdf"
    path.write_text(_primitive_urdf(obj))
    return path.name, 1.0, assets


def render_pose(obj: TestObject, pose: int, assets: Path):
    """(Scene with segmentation id 1, (3,) CoM, top z) of ``obj`` dropped in pose ``pose``."""
    from core.scene import Scene
    from core.sensor_noise import apply_sensor_noise
    from core.transforms import make_transform
    from sim.bullet import connect_direct
    from sim.objects import collision_vertices, load_object, random_rotation, settle
    from sim.scenegen import SceneGenConfig, add_table, render

    config = SceneGenConfig(kind="single")
    rng = np.random.default_rng([SEED, OBJECTS.index(obj), pose])
    urdf, scale, scene_dir = _reference(obj, assets)
    K = config.camera.intrinsics()
    T_world_cam = config.camera.pose(config.workspace_center_3d)
    client = connect_direct()
    try:
        client.setGravity(0.0, 0.0, -9.81)
        client.setTimeStep(config.dt)
        add_table(client, config)
        xy = np.asarray(config.workspace_center) + rng.uniform(-POSE_SPREAD, POSE_SPREAD, 2)
        T = make_transform(random_rotation(rng), [xy[0], xy[1], config.table_z + 0.12])
        body = load_object(client, urdf, scale, T, scene_dir)
        client.changeDynamics(body, -1, rollingFriction=0.002, spinningFriction=0.002)
        settle(client, [body], config.settle_max_steps)
        position, orientation = client.getBasePositionAndOrientation(body)
        com = np.asarray(position, dtype=np.float64)
        if obj.shape in ("box", "cylinder", "ball"):
            R = np.asarray(client.getMatrixFromQuaternion(orientation)).reshape(3, 3)
            top = float((_primitive_points(obj) @ R.T + com)[:, 2].max())
        else:
            top = float(collision_vertices(client, body)[:, 2].max())
        rgb, depth, body_map = render(client, K, T_world_cam, config.camera, config.shadows)
    finally:
        client.disconnect()
    depth = apply_sensor_noise(depth, K[0, 0], config.noise, rng)
    segmentation = (body_map == body).astype(np.int32)
    scene = Scene(name=f"{obj.name.replace(' ', '_')}_{pose}", rgb=rgb, depth=depth, K=K, T_world_cam=T_world_cam,
                  table_z=config.table_z, T_world_robot=config.robot_pose(), segmentation=segmentation)
    return scene, com, top


def top_grasp(grasps, ranker: str, rng: np.random.Generator) -> int | None:
    """Index of the planner's top valid grasp (``random``: a random valid one), or None."""
    from core.grasps import Prefilter
    from sim.evaluate import rank_order

    if not len(grasps):
        return None
    best = int(rank_order(grasps, ranker, rng)[0])
    return best if grasps.prefilter[best] == Prefilter.OK else None


def measure(poses: int) -> list[dict]:
    from core.planners import get_planner
    from sim.bullet import stdout_to_stderr

    planners = {name: get_planner("edge_pairs" if name == "random" else name) for name in PLANNERS}
    rows = []
    with tempfile.TemporaryDirectory() as tmp, stdout_to_stderr():
        for obj in OBJECTS:
            for pose in range(poses):
                scene, com, top = render_pose(obj, pose, Path(tmp))
                plans = {}
                for name, planner in planners.items():
                    if name == "random":
                        grasps = plans["edge_pairs"]
                    else:
                        grasps = plans[name] = planner.plan(scene, seed=SEED)
                    rng = np.random.default_rng([SEED, OBJECTS.index(obj), pose])
                    best = top_grasp(grasps, "random" if name == "random" else "heuristic", rng)
                    row = {"object": obj.name, "pose": pose, "planner": name, "height_mm": 1000 * (top - scene.table_z)}
                    if best is not None:
                        point = np.nanmean(grasps.contacts_world[best], axis=0)
                        row |= {"found": True, "key": str(grasps.keys[best]),
                                "d_cog_mm": round(1000 * float(np.linalg.norm(point[:2] - com[:2])), 3),
                                "depth_mm": round(1000 * float(top - point[2]), 3)}
                    else:
                        row |= {"found": False}
                    rows.append(row)
                print(f"{scene.name}: " + ", ".join(
                    f"{r['planner']} {r.get('d_cog_mm', float('nan')):.1f}" for r in rows[-len(PLANNERS):]), flush=True)
    return rows


def _cell(rows: list[dict], field: str) -> str:
    found = [r for r in rows if r["found"]]
    if not found:
        return f"– (0/{len(rows)})"
    return f"{np.mean([r[field] for r in found]):.1f} ({len(found)}/{len(rows)})"


def tables_markdown(rows: list[dict]) -> str:
    """The two tables: per object, per planner, the mean over the poses where it found a grasp."""
    lines = []
    for title, field in (("Table 1 analogue: mean d_CoG (mm) of the top grasp, lower is better "
                          "(poses with a valid grasp / poses)", "d_cog_mm"),
                         ("Table 2 analogue: mean grasp depth (mm) below the object's top; h = object height "
                          "(suction grips the top, its depth is not a quality)", "depth_mm")):
        lines += [f"### {title}", "", "| object | h (mm) | " + " | ".join(PLANNERS) + " |",
                  "|---|---|" + "---|" * len(PLANNERS)]
        for obj in OBJECTS:
            mine = [r for r in rows if r["object"] == obj.name]
            h = np.mean([r["height_mm"] for r in mine])
            cells = [_cell([r for r in mine if r["planner"] == p], field) for p in PLANNERS]
            lines.append(f"| {obj.name} | {h:.1f} | " + " | ".join(cells) + " |")
        overall = [_cell([r for r in rows if r["planner"] == p], field) for p in PLANNERS]
        lines += ["| **all** | | " + " | ".join(overall) + " |", ""]
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--poses", type=int, default=5)
    parser.add_argument("--out", type=Path, default=Path("docs/gpa"))
    args = parser.parse_args()
    rows = measure(args.poses)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "tables.json").write_text(json.dumps(rows, indent=1))
    (args.out / "tables.md").write_text(
        "# GPA: seed 000 Tables 1-2 analogues\n\n"
        f"`nice -n 10 .venv/bin/python scripts/gpa_tables.py --poses {args.poses}` "
        "(seeded; raw rows in `tables.json`).\n\n" + tables_markdown(rows)
    )
    print(tables_markdown(rows))


if __name__ == "__main__":
    main()
