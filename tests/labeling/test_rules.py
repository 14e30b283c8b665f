"""The segmentation labeling rule (seed 001 Table 2) on hand-made candidates."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from core.errors import GraspLabError
from core.grasps import GraspSet, GripperSpec, Prefilter
from labeling.rules import WIDTH_TOLERANCE, segmentation_labels
from tests.utils import box_scene

PG70 = GripperSpec.pg70()  # optimal 60 mm, maximum 72 mm
CENTRE = (80, 60)  # (u, v) on the box, segmentation id 1
BOX_EDGE = (75, 60)  # also on the box
TABLE = (2, 2)  # segmentation id 0
OTHER = (150, 5)  # on a second object, id 2
FUTURE_CODE = 6  # a prefilter code this test does not know (e.g. a new approach collision)


def two_object_scene():
    """The box scene (box = id 1) with a second object's pixels (id 2) in the top right corner."""
    scene = box_scene()
    segmentation = scene.segmentation.copy()
    segmentation[0:10, 140:160] = 2
    return dataclasses.replace(scene, segmentation=segmentation)


def pairs(px, distances, codes=None, opening=0.072) -> GraspSet:
    """Candidates with the given contact pixels, contacts ``distances`` m apart along x, and
    prefilter codes; ``width`` (the finger opening) is the same for all, to show the rule
    measures the contacts, not the opening."""
    n = len(px)
    contacts = np.zeros((n, 2, 3))
    contacts[:, 1, 0] = distances
    contacts[:, :, 2] = 0.05
    return GraspSet(
        planner="test", kind="two_finger", keys=np.array([f"k{i}" for i in range(n)]),
        T_world_grasp=np.tile(np.eye(4), (n, 1, 1)), width=np.full(n, opening),
        contacts_world=contacts, contacts_px=np.asarray(px),
        features=np.zeros((n, 0), np.float32), feature_names=(), quality=np.zeros(n),
        scores=np.zeros(n), prefilter=np.zeros(n, np.int8) if codes is None else np.asarray(codes, np.int8),
    )


# One case per row of the rule's table (labeling/rules.py), first matching row wins:
# (what the row says, contact pixels, contact distance m, prefilter code, gripper, label)
TABLE_2 = [
    # 0: marked, whatever else holds (a perfect pair apart from its code)
    ("marked too narrow", (CENTRE, BOX_EDGE), 0.060, Prefilter.TOO_NARROW, PG70, 0),
    ("marked too low", (CENTRE, BOX_EDGE), 0.060, Prefilter.TOO_LOW, PG70, 0),
    ("marked colliding", (CENTRE, BOX_EDGE), 0.060, Prefilter.COLLIDING, PG70, 0),
    ("marked too wide", (CENTRE, BOX_EDGE), 0.060, Prefilter.TOO_WIDE, PG70, 0),
    ("marked by a code added later", (CENTRE, BOX_EDGE), 0.060, FUTURE_CODE, PG70, 0),
    # 0: a contact on the table or background
    ("one contact on the table", (CENTRE, TABLE), 0.060, Prefilter.OK, PG70, 0),
    ("both contacts on the table", (TABLE, TABLE), 0.060, Prefilter.OK, PG70, 0),
    # 0: across two objects
    ("across two objects", (CENTRE, OTHER), 0.060, Prefilter.OK, PG70, 0),
    ("across two objects, mediocre width", (CENTRE, OTHER), 0.030, Prefilter.OK, PG70, 0),
    # 0: wider than the gripper opens
    ("wider than the PG-70 opens", (CENTRE, BOX_EDGE), 0.0721, Prefilter.OK, PG70, 0),
    ("75 mm: inside the old symmetric band", (CENTRE, BOX_EDGE), 0.075, Prefilter.OK, PG70, 0),
    # 2: same object, optimal - tolerance <= d <= max_width
    ("the optimal width", (CENTRE, BOX_EDGE), 0.060, Prefilter.OK, PG70, 2),
    ("exactly the maximum opening", (CENTRE, BOX_EDGE), 0.072, Prefilter.OK, PG70, 2),
    ("the band's lower end", (CENTRE, BOX_EDGE), 0.046, Prefilter.OK, PG70, 2),
    ("Panda: 78 mm, past the old band, within 80 mm", (CENTRE, BOX_EDGE), 0.078, Prefilter.OK,
     GripperSpec.panda(), 2),
    # 1: same object, below the band
    ("below the band", (CENTRE, BOX_EDGE), 0.044, Prefilter.OK, PG70, 1),
    ("narrow but not marked", (CENTRE, BOX_EDGE), 0.020, Prefilter.OK, PG70, 1),
    ("Panda: below its band (25 mm)", (CENTRE, BOX_EDGE), 0.024, Prefilter.OK, GripperSpec.panda(), 1),
    ("Panda: wider than 80 mm", (CENTRE, BOX_EDGE), 0.081, Prefilter.OK, GripperSpec.panda(), 0),
]


@pytest.mark.parametrize(
    ("contacts", "distance", "code", "gripper", "label"),
    [case[1:] for case in TABLE_2],
    ids=[case[0] for case in TABLE_2],
)
def test_each_row_of_the_table(contacts, distance, code, gripper, label) -> None:
    grasps = pairs([contacts], [distance], [int(code)])
    np.testing.assert_array_equal(segmentation_labels(two_object_scene(), grasps, gripper), [label])


def test_the_whole_table_at_once_gives_the_same_labels() -> None:
    # Vectorised over candidates: one call per gripper, every case of that gripper together.
    for gripper in (PG70, GripperSpec.panda()):
        cases = [case for case in TABLE_2 if case[4] == gripper]
        grasps = pairs([c[1] for c in cases], [c[2] for c in cases], [int(c[3]) for c in cases])
        labels = segmentation_labels(two_object_scene(), grasps, gripper)
        np.testing.assert_array_equal(labels, [c[5] for c in cases])
        assert labels.dtype == np.int64


def test_rule_equals_a_per_candidate_oracle_on_random_pairs() -> None:
    scene = two_object_scene()
    rng = np.random.default_rng(4)
    n = 400
    height, width = scene.segmentation.shape
    px = np.stack([rng.integers(0, width, (n, 2)), rng.integers(0, height, (n, 2))], axis=-1)
    px[: n // 2] = np.array(CENTRE) + rng.integers(-6, 7, (n // 2, 2, 2))  # many on the box
    px[n // 2 : n // 2 + 40] = np.array(OTHER) + rng.integers(-4, 5, (40, 2, 2))  # on object 2
    px = np.clip(px, 0, [width - 1, height - 1])
    distances = rng.uniform(0.0, 0.1, n)
    codes = rng.choice([0, 0, 0, 1, 2, 3, FUTURE_CODE], n)
    grasps = pairs(px, distances, codes)
    tolerance = 0.01
    labels = segmentation_labels(scene, grasps, PG70, width_tolerance=tolerance)
    for i in range(n):
        (u0, v0), (u1, v1) = px[i]
        a, b = scene.segmentation[v0, u0], scene.segmentation[v1, u1]
        if codes[i] != 0 or a == 0 or b == 0 or a != b or distances[i] > PG70.max_width:
            expected = 0
        elif distances[i] >= PG70.optimal_width - tolerance:
            expected = 2
        else:
            expected = 1
        assert labels[i] == expected, f"candidate {i}"
    assert set(np.unique(labels)) == {0, 1, 2}  # every row of the table was reached


def test_default_tolerance_gives_45_to_72_mm_for_the_pg70() -> None:
    assert PG70.optimal_width - WIDTH_TOLERANCE == pytest.approx(0.045)
    grasps = pairs([(CENTRE, BOX_EDGE)] * 2, [0.0455, 0.0445])
    np.testing.assert_array_equal(segmentation_labels(box_scene(), grasps, PG70), [2, 1])


def test_rule_needs_segmentation() -> None:
    scene = box_scene()
    bare = dataclasses.replace(scene, segmentation=None)
    with pytest.raises(GraspLabError, match="segmentation"):
        segmentation_labels(bare, pairs([[(1, 1), (2, 2)]], [0.05]), PG70)


def test_rule_needs_two_contacts() -> None:
    three = pairs([[CENTRE, BOX_EDGE]], [0.05])
    three = dataclasses.replace(
        three, contacts_px=np.zeros((1, 3, 2), int), contacts_world=np.zeros((1, 3, 3))
    )
    with pytest.raises(GraspLabError, match="contacts_px"):
        segmentation_labels(box_scene(), three, PG70)


@pytest.mark.parametrize("tolerance", [-0.001, float("nan")])
def test_rule_rejects_a_bad_tolerance(tolerance: float) -> None:
    with pytest.raises(ValueError, match="width_tolerance"):
        segmentation_labels(box_scene(), pairs([[CENTRE, BOX_EDGE]], [0.05]), PG70, tolerance)
