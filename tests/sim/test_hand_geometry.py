"""The Panda hand boxes of core (GripperSpec.panda, core.sweep.hand_boxes) against pybullet's hand.

pybullet's link AABBs bound the collision meshes grown by its collision margin (4 mm
for these meshes, measured); shrunk by it, each link must lie inside the boxes the
swept-volume check uses, and the boxes must not be much larger.
"""

from __future__ import annotations

import numpy as np
import pytest

from core.grasps import GripperSpec
from core.sweep import hand_boxes
from sim.bullet import connect_direct
from sim.robot import FINGER_JOINTS, TCP_OFFSET, hand_urdf_path

MARGIN = 0.004  # m, pybullet's collision margin on the hand's convex meshes (AABB minus mesh bounds)
TOLERANCE = 0.0003  # m
SLACK = 0.0045  # m, how much larger than the mesh a box may be on a face


@pytest.fixture(scope="module")
def hand():
    client = connect_direct()
    try:
        body = client.loadURDF(str(hand_urdf_path()), [0, 0, 0], [0, 0, 0, 1], useFixedBase=True)
        joints = {client.getJointInfo(body, j)[1].decode(): j for j in range(client.getNumJoints(body))}
        yield client, body, joints
    finally:
        client.disconnect()


def _link_bounds(client, body, link: int) -> tuple[np.ndarray, np.ndarray]:
    """The link's mesh bounds in the grasp (TCP) frame: its AABB shrunk by the margin, z shifted."""
    lo, hi = (np.array(v) for v in client.getAABB(body, link))
    shift = np.array([0.0, 0.0, TCP_OFFSET])
    return lo + MARGIN - shift, hi - MARGIN - shift


@pytest.mark.parametrize("opening", [0.0, 0.03, 0.08])
def test_the_boxes_cover_the_panda_links_tightly(hand, opening: float) -> None:
    client, body, joints = hand
    for name in FINGER_JOINTS:
        client.resetJointState(body, joints[name], opening / 2)
    spec = GripperSpec.panda()
    lo, hi = hand_boxes(spec, [opening])
    finger_lo, finger_hi = lo[0, :2], hi[0, :2]
    palm_lo, palm_hi = lo[0, 2], hi[0, 2]
    # The palm: the hand link (base, -1).
    mesh_lo, mesh_hi = _link_bounds(client, body, -1)
    assert np.all(palm_lo <= mesh_lo + TOLERANCE) and np.all(palm_hi >= mesh_hi - TOLERANCE)
    assert np.all(mesh_lo - palm_lo <= SLACK) and np.all(palm_hi - mesh_hi <= SLACK)
    # Each finger below the palm's underside is in its box; above, inside the palm's.
    links = sorted(client.getJointInfo(body, joints[name])[16] + 1 for name in FINGER_JOINTS)
    for link in links:
        mesh_lo, mesh_hi = _link_bounds(client, body, link)
        side = 0 if mesh_lo[1] + mesh_hi[1] > 0 else 1  # box 0 is the +y finger
        box_lo, box_hi = finger_lo[side], finger_hi[side]
        assert np.all(box_lo[:2] <= mesh_lo[:2] + TOLERANCE) and np.all(box_hi[:2] >= mesh_hi[:2] - TOLERANCE)
        assert np.all(mesh_lo[:2] - box_lo[:2] <= SLACK) and np.all(box_hi[:2] - mesh_hi[:2] <= SLACK)
        assert box_hi[2] == pytest.approx(mesh_hi[2], abs=TOLERANCE)  # the fingertip
        assert mesh_lo[2] < box_lo[2]  # the finger's root is inside the hand ...
        assert np.all(palm_lo[:2] <= mesh_lo[:2]) and np.all(palm_hi[:2] >= mesh_hi[:2])  # ... and the palm
        # The inner faces are the opening apart.
        inner = mesh_lo[1] if side == 0 else -mesh_hi[1]
        assert inner == pytest.approx(opening / 2, abs=0.0005)
    assert spec.tip_offset == pytest.approx(_link_bounds(client, body, links[0])[1][2], abs=TOLERANCE)
