"""The current field and a boat carried by it."""

from __future__ import annotations

import numpy as np
import pytest

from transboat_gym.dynamics import step_plant
from transboat_gym.dynamics.current import Current, current_velocity
from transboat_gym.dynamics.identified import load_realistic_drag


def test_uniform_current_everywhere(rng):
    c = Current(velocity_mps=(0.1, -0.05))
    v = current_velocity(c, rng.uniform(0, 100, 7), rng.normal(size=(7, 2)))
    np.testing.assert_array_equal(v, np.tile([0.1, -0.05], (7, 1)))


def test_shear_and_modulation():
    c = Current(
        (0.1, 0.0), shear_per_s=((0.0, 0.02), (0.0, 0.0)), modulation=0.5, modulation_period_s=40.0
    )
    v = current_velocity(c, [0.0, 10.0], [[0.0, 2.0], [0.0, 2.0]])
    np.testing.assert_allclose(v, [[0.14, 0.0], [0.14 * 1.5, 0.0]], atol=1e-15)


@pytest.mark.parametrize("l", [0.0, 0.5])
def test_boat_drifts_to_the_current_velocity(l):
    """A zero-thrust boat (with quadratic drag too) ends up moving with the water."""
    c = Current((0.12, -0.07))
    q = np.zeros(6)
    q[2] = 0.6
    quad = load_realistic_drag().at(l)
    for _ in range(900):
        q = step_plant(
            q, np.zeros(4), l, 0.1, current=current_velocity(c, 0.0, q[:2]), quad_drag=quad
        )
    R = np.array([[np.cos(q[2]), -np.sin(q[2])], [np.sin(q[2]), np.cos(q[2])]])
    np.testing.assert_allclose(R @ q[3:5], [0.12, -0.07], atol=1e-6)
    assert q[5] == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"velocity_mps": (0.1, 0.2, 0.3)}, r"velocity_mps must have shape \(2,\)"),
        ({"velocity_mps": (np.nan, 0.0)}, "velocity_mps must be finite"),
        ({"shear_per_s": (0.0, 0.0)}, r"shear_per_s must have shape \(2, 2\)"),
        ({"modulation": 1.5}, r"modulation must lie in \[0, 1\]"),
        ({"modulation_period_s": 0.0}, "modulation_period_s must be > 0"),
    ],
)
def test_bad_current_raises(kwargs, match):
    with pytest.raises(ValueError, match=match):
        Current(**kwargs)


def test_bad_position_raises():
    with pytest.raises(ValueError, match=r"position must have shape \(\.\.\., 2\)"):
        current_velocity(Current(), 0.0, np.zeros(3))
    with pytest.raises(ValueError, match="current must be a Current"):
        current_velocity((0.1, 0.0), 0.0, np.zeros(2))
