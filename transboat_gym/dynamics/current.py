"""Water current (opt-in, beyond the paper): the inertial velocity for ``step_plant(current=)``.

A uniform current, optionally with a linear horizontal shear and a slow sinusoidal modulation,

    V_c(x, y, t) = (V0 + G [x, y]) (1 + m sin(2 pi t / T_m)),

evaluated at each boat's position and held over a (sub)step. The dynamics treat it as locally
uniform and steady over that step (Fossen 2011, Sec. 10.3: Coriolis and damping act on the
velocity relative to the water); a shear makes the flow rotational, which that form neglects,
so keep ``|G|`` small compared with the boat's yaw dynamics (``|G| << Nr / m3 ~ 0.3 1/s``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..validation import as_float_array, check_finite, check_last_axis

__all__ = ["Current", "current_velocity"]


def _frozen(value: Any, name: str, shape: tuple[int, ...]) -> np.ndarray:
    arr = np.array(as_float_array(value, name), dtype=np.float64)
    if arr.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {arr.shape}")
    check_finite(arr, name)
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class Current:
    """Current field in the inertial frame.

    Attributes:
        velocity_mps: ``V0 = (Vx, Vy)`` [m/s] at the origin.
        shear_per_s: ``G (2, 2)`` [1/s], ``dV_i / dx_j``; zero for a uniform current.
        modulation: ``m`` in [0, 1], relative amplitude of the slow variation (0: steady).
        modulation_period_s: ``T_m`` > 0 [s].
    """

    velocity_mps: Any = (0.0, 0.0)
    shear_per_s: Any = ((0.0, 0.0), (0.0, 0.0))
    modulation: float = 0.0
    modulation_period_s: float = 60.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "velocity_mps", _frozen(self.velocity_mps, "velocity_mps", (2,)))
        object.__setattr__(self, "shear_per_s", _frozen(self.shear_per_s, "shear_per_s", (2, 2)))
        m, period = float(self.modulation), float(self.modulation_period_s)
        if not 0.0 <= m <= 1.0:
            raise ValueError(f"modulation must lie in [0, 1], got {m}")
        if not (math.isfinite(period) and period > 0.0):
            raise ValueError(f"modulation_period_s must be > 0 s and finite, got {period}")
        object.__setattr__(self, "modulation", m)
        object.__setattr__(self, "modulation_period_s", period)


def current_velocity(current: Current, t: Any, position: Any) -> np.ndarray:
    """``V_c`` ``(..., 2)`` [m/s] at time ``t`` [s] (scalar or ``(...)``) and inertial
    ``position (..., 2)`` [m] (e.g. ``q[..., :2]``)."""
    if not isinstance(current, Current):
        raise ValueError(f"current must be a Current, got {type(current).__name__}")
    p = as_float_array(position, "position")
    check_last_axis(p, 2, "position", "[x, y] in m, inertial frame")
    check_finite(p, "position")
    t = as_float_array(t, "t")
    check_finite(t, "t")
    v = current.velocity_mps + p @ current.shear_per_s.T
    if current.modulation:
        v = (
            v
            * (1.0 + current.modulation * np.sin(2.0 * math.pi * t / current.modulation_period_s))[
                ..., None
            ]
        )
    return np.broadcast_to(v, np.broadcast_shapes(v.shape, (*t.shape, 2))).copy()
