"""The fleet planner's memory layout and modes (:mod:`baselines.fleet`)."""

from __future__ import annotations

import math

import numpy as np

from ..planners import _wrap

#: per boat: its block, turn, finish order, reservation (the goal it is for, the segment end,
# the speed, steps into a step aside (0: not one), then the latched holding pose), and steps held
_BLOCK, _TURN, _DONE, _RES, _STUCK = 0, 1, 2, slice(3, 14), 14
#: the boats that blocked it the last step it held, as a bit mask (bit k: boat k)
_STUCK_BY = 15
_N_FLEET = 16
_MODE, _TIMER, _PSI, _READY, _GOAL, _ATT = 0, 7, 8, 9, 10, 13
# modes 0-7 as BridgePlanner's; the fleet's own:
_WAIT_DEPOT, _WAIT_HEAD, _EXIT, _PARKED, _TURN_OUT = 8, 9, 10, 11, 12
_DEPOT_MODES = (0, 1, 2, 3, 12)
#: a mode's right-of-way rank (lower first): at the structure, carrying, picking up; waiting: 3
_RANK = {4: 0, 5: 0, 6: 0, 7: 0, _EXIT: 0, 2: 1, 3: 1, _TURN_OUT: 1, _WAIT_HEAD: 1, 0: 2, 1: 2}


def _same(a: np.ndarray, b: np.ndarray, tol_m: float = 0.05, tol_rad: float = 0.1) -> bool:
    """Two poses within ``tol_m`` and ``tol_rad``."""
    return math.hypot(a[0] - b[0], a[1] - b[1]) < tol_m and abs(_wrap(a[2] - b[2])) < tol_rad
