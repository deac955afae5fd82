"""The hull: its checked fields."""

from __future__ import annotations

import pytest

from transboat_gym.dynamics.hull import Hull


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (lambda: Hull(reflection_coefficient=1.5), r"hull.reflection_coefficient must lie in"),
        (lambda: Hull(main_width_m=0.0), r"hull.main_width_m must lie in \(0.0"),
    ],
)
def test_bad_input_raises(make, match):
    with pytest.raises(ValueError, match=match):
        make()
