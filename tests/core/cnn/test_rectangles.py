"""The Cornell rectangle metric on hand-computed rectangles (issue 16 §3)."""

from __future__ import annotations

import numpy as np
import pytest

from core.cnn.rectangles import Rectangles, angle_difference, jaccard, rectangle_matches, wrap_angle


def _rect(u: float, v: float, angle_deg: float, width: float, height: float) -> Rectangles:
    return Rectangles(np.array([[u, v]]), np.array([np.deg2rad(angle_deg)]), np.array([width]), np.array([height]))


def test_identical_rectangle_is_correct():
    truth = _rect(100, 80, 20, 60, 20)
    assert jaccard(truth, truth)[0, 0] == pytest.approx(1.0)
    assert rectangle_matches(truth, truth)[0]


def test_rotated_31_degrees_is_wrong_even_though_overlapping():
    truth = _rect(100, 80, 0, 40, 30)
    rotated = _rect(100, 80, 31, 40, 30)
    assert jaccard(rotated, truth)[0, 0] > 0.5  # the overlap alone would pass
    assert not rectangle_matches(rotated, truth)[0]
    assert rectangle_matches(_rect(100, 80, 29, 40, 30), truth)[0]


def test_shift_to_20_percent_overlap_is_wrong():
    # 60 x 20 shifted by d along its width: IoU = (60 - d) / (60 + d); d = 40 gives 20 / 100.
    truth = _rect(100, 80, 0, 60, 20)
    shifted = _rect(140, 80, 0, 60, 20)
    assert jaccard(shifted, truth)[0, 0] == pytest.approx(0.2, abs=1e-4)
    assert not rectangle_matches(shifted, truth)[0]
    # d = 20: IoU = 40 / 80 = 0.5 -> correct.
    assert jaccard(_rect(120, 80, 0, 60, 20), truth)[0, 0] == pytest.approx(0.5, abs=1e-4)
    assert rectangle_matches(_rect(120, 80, 0, 60, 20), truth)[0]


def test_jaccard_of_rotated_square_hand_computed():
    # A square of side 2 and the same square turned 45°: the intersection is a regular
    # octagon of area 8(sqrt(2) - 1); IoU = that / (8 - that).
    square = _rect(0, 0, 0, 2, 2)
    turned = _rect(0, 0, 45, 2, 2)
    octagon = 8 * (np.sqrt(2) - 1)
    assert jaccard(square, turned)[0, 0] == pytest.approx(octagon / (8 - octagon), abs=1e-4)


def test_any_positive_is_enough_and_disjoint_is_zero():
    truths = Rectangles.concat([_rect(300, 300, 0, 50, 20), _rect(100, 80, 90, 50, 20)])
    predicted = _rect(100, 80, -88, 50, 20)  # -88° is 2° from 90° modulo 180°
    assert rectangle_matches(predicted, truths)[0]
    assert jaccard(_rect(0, 0, 0, 10, 10), _rect(50, 50, 0, 10, 10))[0, 0] == 0.0
    assert not rectangle_matches(predicted, Rectangles.empty()).any()


def test_angles_wrap_modulo_pi():
    assert wrap_angle(np.pi / 2) == pytest.approx(-np.pi / 2)
    assert np.rad2deg(angle_difference(np.deg2rad(89), np.deg2rad(-89))) == pytest.approx(2.0)
    assert np.rad2deg(angle_difference(np.deg2rad(10), np.deg2rad(190))) == pytest.approx(0.0, abs=1e-9)


def test_corners_round_trip_and_cornell_order():
    rng = np.random.default_rng(3)
    rects = Rectangles(rng.uniform(0, 200, (20, 2)), rng.uniform(-1.5, 1.5, 20), rng.uniform(5, 80, 20),
                       rng.uniform(5, 40, 20))
    back = Rectangles.from_corners(rects.corners())
    np.testing.assert_allclose(back.params(), rects.params(), atol=1e-9)
    # p0 -> p1 runs along the closing axis with the width's length.
    c = _rect(10, 10, 0, 40, 20).corners()[0]
    np.testing.assert_allclose(c[1] - c[0], [40, 0])
    np.testing.assert_allclose(c[2] - c[1], [0, 20])


def test_bad_values_are_refused():
    with pytest.raises(ValueError, match="width"):
        Rectangles(np.zeros((1, 2)), np.zeros(1), np.array([-1.0]), np.ones(1))
    with pytest.raises(ValueError, match="angle"):
        Rectangles(np.zeros((2, 2)), np.zeros(1), np.ones(2), np.ones(2))
