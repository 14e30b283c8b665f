"""scikit-learn's DBSCAN on many small clouds in one call.

GPA clusters every object's cloud several times (continuity, surfaces by orientation,
surfaces by gap). Each ``DBSCAN.fit`` costs a fixed ~10 ms of validation and set-up on
top of its neighbour search, so the clouds of one step are clustered together: each
group is shifted along x by more than its extent plus ``eps`` from the one before, so
no neighbourhood crosses groups and the labels are exactly those of one call per group
(up to numbering).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt


def dbscan_groups(
    groups: Sequence[npt.NDArray[np.float64]], eps: float, min_samples: int
) -> list[npt.NDArray[np.int64]]:
    """DBSCAN labels (-1 = noise) of each (N_i, D) cloud, from one ``sklearn.cluster.DBSCAN`` call."""
    from sklearn.cluster import DBSCAN

    sizes = [len(g) for g in groups]
    if sum(sizes) == 0:
        return [np.zeros(0, dtype=np.int64) for _ in groups]
    shifted = []
    offset = 0.0
    for group in groups:
        if len(group) == 0:
            continue
        moved = np.array(group, dtype=np.float64, copy=True)
        moved[:, 0] += offset - moved[:, 0].min()
        offset = float(moved[:, 0].max()) + 10.0 * eps
        shifted.append(moved)
    labels = DBSCAN(eps=eps, min_samples=min_samples).fit_predict(np.vstack(shifted)).astype(np.int64)
    return [part for part in np.split(labels, np.cumsum(sizes)[:-1])]
