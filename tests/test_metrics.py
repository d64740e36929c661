"""The metrics of SPEC.md section 7 on hand-made numbers."""

import numpy as np
import pytest

from morph_tasks import metrics


class TestGeometry:

  def test_footprint_of_a_square_with_corners_at_radius(self):
    r = 0.65
    tips = [(r, 0, 0), (0, r, 0), (-r, 0, 0), (0, -r, 0)]
    assert metrics.footprint_area(tips) == pytest.approx(2 * r ** 2)

  def test_footprint_ignores_order_and_interior_points(self):
    square = [(1, 1), (-1, -1), (1, -1), (-1, 1), (0.2, 0.1)]
    assert metrics.footprint_area(square) == pytest.approx(4.0)

  def test_degenerate_footprints_have_no_area(self):
    assert metrics.footprint_area([(0, 0), (1, 1), (2, 2)]) == 0.0
    assert metrics.footprint_area([(0.3, 0.3)] * 4) == 0.0

  def test_arm_radius_is_horizontal_mean_distance(self):
    com = np.array([1.0, 2.0, 1.5])
    tips = com + np.array([[0.3, 0, -0.7], [0, 0.3, -0.7], [-0.1, 0, 0],
                           [0, -0.1, -0.2]])
    assert metrics.arm_radius(tips, com) == pytest.approx(0.2)

  def test_reductions(self):
    assert metrics.reduction_pct(0.84, 0.09) == pytest.approx(89.2857, 1e-4)
    assert metrics.reduction_pct(None, 0.1) is None
    assert metrics.reduction_pct(0.0, 0.1) is None


class TestTracking:

  def test_rms_over_all_axes(self):
    reference = np.zeros((4, 3))
    actual = np.array([[0.1, 0, 0], [0, 0.1, 0], [0, 0, 0.1], [0, 0, 0]])
    assert metrics.rms_position_error(reference, actual) == pytest.approx(
        np.sqrt(0.03 / 4))

  def test_overshoot_counts_running_past_a_stopped_reference(self):
    reference = np.zeros((6, 3))
    reference[:, 0] = [0.0, 0.5, 1.0, 1.0, 1.0, 1.0]
    actual = reference.copy()
    actual[:, 0] = [0.0, 0.4, 0.9, 1.12, 1.05, 1.0]
    assert metrics.max_overshoot(reference, actual, 0) == pytest.approx(0.12)

  def test_lag_is_not_overshoot(self):
    reference = np.zeros((5, 3))
    reference[:, 2] = [0.5, 0.8, 1.1, 1.4, 1.5]
    actual = reference.copy()
    actual[:, 2] -= 0.1  # Below a rising reference: lagging.
    assert metrics.max_overshoot(reference, actual, 2) == 0.0

  def test_overshoot_below_a_descending_reference(self):
    reference = np.zeros((5, 3))
    reference[:, 2] = [1.5, 1.2, 0.9, 0.9, 0.9]
    actual = reference.copy()
    actual[:, 2] = [1.5, 1.25, 0.92, 0.86, 0.9]
    assert metrics.max_overshoot(reference, actual, 2) == pytest.approx(0.04)

  def test_drop_error_is_a_distance(self):
    assert metrics.drop_error((5.1, 0.0, 0.1), (5.0, 0.0, 0.1)) == (
        pytest.approx(0.1))

  def test_relative_error(self):
    assert metrics.relative_error_pct(0.22, 0.2) == pytest.approx(10.0)
    assert metrics.relative_error_pct(None, 0.2) is None
