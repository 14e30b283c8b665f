"""Documented labeling rules that stand in for a person where ground truth exists.

``segmentation_labels`` applies seed 001's Table 2 to a scene's ground-truth segmentation
(generated scenes have one). The table (seed 001 §3.5, "Table 2. Quality classes") reads:

    0 = Bad grasp, not viable at all
    1 = Mediocre grasp, points on the object, but not in good locations
    2 = Perfect grasp, contact points on the sides of the object in desired configuration

and the text under it: "0 = Bad was used for any grasp which was unlikely to produce decent
grasping results. [...] 1 = Mediocre was used for grasps that were on object, and look
reasonable, but have potential problems. [...] All grasps which could not be classified into the
best class were placed here. The final class 2 = Perfect signified the best grasp one could hope
for". "The object" is one object: a pair is on the object only if both contacts are on the same
one. The table gives no widths; the seed's distance feature does (§3.4.3: "the optimal grasp
width is around 60mm, with viable grasps between 10mm and 72mm", the PG-70's maximum
opening), and §3.6.1 marks the pairs the initial filter rejects (too narrow, too close to the
table, colliding) as failures. So, with d the 3-D distance between the two contacts (the seed's
d_pair, from ``contacts_world``, not ``GraspSet.width``, which is the finger opening), the first
matching row wins:

====  =====================================================================================
 0    the pair is marked: any prefilter code other than ``Prefilter.OK`` (seed §3.6.1)
 0    a contact pixel is on the table or background (segmentation id 0): not on the object
 0    the contacts are on two different objects: not on *the* object
 0    d > ``gripper.max_width``: the gripper cannot open that wide, "not viable at all"
 2    same object and ``optimal_width - width_tolerance <= d <= max_width``: the desired
      configuration; "perfect" stops at the gripper's maximum opening (issue 11)
 1    same object otherwise (d below that band): on the object, not in the best position
====  =====================================================================================

Before issue 11 the 2-band was ``|d - optimal_width| <= width_tolerance`` (45..75 mm for the
PG-70, past its 72 mm maximum), pairs across two objects were 1 and marked pairs were not
looked at.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from core.errors import GraspLabError
from core.grasps import GraspSet, GripperSpec, Prefilter
from core.scene import Scene

# How far below the optimal width a pair may still be "perfect" (PG-70: 60 mm, seed 001
# §3.4.3, so 45..72 mm). The seed gives no figure: a person judged "desired configuration".
WIDTH_TOLERANCE = 0.015  # m

LABEL_BAD, LABEL_MEDIOCRE, LABEL_PERFECT = 0, 1, 2  # seed 001 Table 2


def segmentation_labels(
    scene: Scene,
    grasps: GraspSet,
    gripper: GripperSpec,
    width_tolerance: float = WIDTH_TOLERANCE,
) -> npt.NDArray[np.int64]:
    """(N,) labels 0/1/2 of two-contact candidates by the table in the module docstring.

    Parameters:
        scene: needs ``segmentation`` (H, W) object ids, 0 = table/background.
        grasps: N candidates with k = 2 contacts (``contacts_px`` (N, 2, 2) as (u, v),
            ``contacts_world`` (N, 2, 3) m, ``prefilter`` (N,) codes).
        gripper: its ``optimal_width`` and ``max_width`` (m) bound the "perfect" band.
        width_tolerance: m, >= 0; how far below ``optimal_width`` a pair may still be 2.

    Returns:
        (N,) int64 in {0, 1, 2}.
    """
    if scene.segmentation is None:
        raise GraspLabError(f"scene {scene.name!r}: segmentation: the rule needs a segmentation image")
    if grasps.contacts_px.shape[1] != 2:
        raise GraspLabError(
            f"planner {grasps.planner!r}: contacts_px: the rule needs 2 contacts per candidate, "
            f"got {grasps.contacts_px.shape[1]}"
        )
    if not (np.isfinite(width_tolerance) and width_tolerance >= 0):
        raise ValueError(f"width_tolerance: expected a finite number >= 0 m, got {width_tolerance!r}")
    height, width = scene.segmentation.shape
    px = np.rint(grasps.contacts_px).astype(np.intp)
    u = np.clip(px[..., 0], 0, width - 1)
    v = np.clip(px[..., 1], 0, height - 1)
    ids = scene.segmentation[v, u]  # (N, 2)
    same_object = (ids[:, 0] > 0) & (ids[:, 0] == ids[:, 1])
    unmarked = grasps.prefilter == Prefilter.OK
    distance = np.linalg.norm(grasps.contacts_world[:, 1] - grasps.contacts_world[:, 0], axis=1)
    fits = distance <= gripper.max_width
    on_object = same_object & unmarked & fits
    perfect = on_object & (distance >= gripper.optimal_width - width_tolerance)
    return np.where(perfect, LABEL_PERFECT, np.where(on_object, LABEL_MEDIOCRE, LABEL_BAD)).astype(np.int64)
