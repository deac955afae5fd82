"""The geometry of the fleet's right of way: placed discs, swept legs, clearances."""

from __future__ import annotations

import math

import numpy as np
import pytest

from baselines import traffic


def test_a_carried_block_sits_ahead_of_the_hull_whatever_the_heading():
    shape = traffic.boat_shape(0.6, 0.86, 0.32)
    discs = traffic.place(shape, np.array([[1.0, -2.0, math.pi / 2]]))
    np.testing.assert_allclose(discs, [[1.0, -2.0, 0.6], [1.0, -1.14, 0.32]], atol=1e-12)
    assert traffic.boat_shape(0.6, None, 0.32).shape == (1, 3)


def test_a_sweep_moves_at_the_setpoint_speeds_and_stops_at_the_goal():
    pose, goal = np.array([0.0, 0.0, 0.0]), np.array([1.0, 0.0, math.pi / 2])
    short = traffic.sweep(pose, goal, 0.3, 0.5, horizon_s=2.0, step_s=0.25)
    np.testing.assert_allclose(short[0], pose)
    np.testing.assert_allclose(short[-1], [0.6, 0.0, 1.0], atol=1e-12)  # 2 s at 0.3 m/s, 0.5 rad/s
    assert np.all(np.diff(short[:, 0]) >= 0.0)
    whole = traffic.sweep(pose, goal, 0.3, 0.5, horizon_s=math.inf)
    np.testing.assert_allclose(whole[-1], goal, atol=1e-12)
    turn = traffic.sweep(pose, np.array([0.0, 0.0, -3.0]), 0.3, 0.5, horizon_s=math.inf)
    np.testing.assert_allclose(turn[-1], [0.0, 0.0, -3.0], atol=1e-12)  # the short way round
    assert np.all(np.diff(turn[:, 2]) <= 0.0)
    still = traffic.sweep(pose, pose, 0.3, 0.5, horizon_s=3.0)
    assert len(still) == 2 and np.allclose(still, pose)


@pytest.mark.parametrize(("dx", "gap"), [(2.0, 0.8), (1.2, 0.0), (1.0, -0.2)])
def test_clearance_is_the_gap_between_the_nearest_discs(dx, gap):
    a = np.array([[0.0, 0.0, 0.6], [5.0, 5.0, 0.1]])
    b = np.array([[dx, 0.0, 0.6]])
    assert traffic.clearance(a, b) == pytest.approx(gap)
    assert traffic.clearance(b, a) == pytest.approx(gap)
