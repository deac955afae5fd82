"""The fleet planner's modes and memory layout (:mod:`baselines.fleet`).

A fleet boat's modes are Algorithm 1's (:class:`~baselines.algorithm1.Mode`, 0-7) and the
fleet's own (:class:`FleetMode`, 8-12). Its memory row, ``state[i]`` ``(16 + W,)``, is the
fleet's columns (:class:`FleetCol`) and then the planner driver's row
(:class:`~baselines.setpoint.Col`; ``W`` columns):

=======  =============  ===============================================================
column   name           meaning
=======  =============  ===============================================================
0        ``block``      the block the boat is assigned (``-1``: none)
1        ``turn``       its turn: turn ``k`` delivers to the ``k``-th slot (``-1``: none)
2        ``done``       the finish order of its last delivery (``-1``: none yet)
3-13     ``res``        its reservation of water (:class:`ResCol`; NaN: none)
14       ``stuck``      control steps it has held without a reservation
15       ``stuck_by``   the boats that blocked it the last step it held (read and write it
                        with :func:`blocked_by` / :func:`set_blocked_by`)
=======  =============  ===============================================================
"""

from __future__ import annotations

import enum
import math
from collections.abc import Iterable

import numpy as np

from ..algorithm1 import Mode
from ..setpoint import wrap_angle

__all__ = [
    "RANK",
    "FleetCol",
    "FleetMode",
    "ResCol",
    "blocked_by",
    "same_pose",
    "set_blocked_by",
]


class FleetMode(enum.IntEnum):
    """The fleet's modes around Algorithm 1's (a driver row's ``mode`` column)."""

    WAIT_DEPOT = 8  # at its waiting spot until it may go for its block
    WAIT_HEAD = 9  # with its block, off its slot until every slot before it is filled
    EXIT = 10  # clear of the structure's head along the row, for the next boat
    PARKED = 11  # no block for it: clear of the work
    LEAVE_DEPOT = 12  # with its block, straight back out of the depot before it turns


class FleetCol:
    """Where each of the fleet's entries of a boat's memory row lives (the module's map)."""

    BLOCK = 0
    TURN = 1
    DONE = 2
    RES = slice(3, 14)
    STUCK = 14
    STUCK_BY = 15
    WIDTH = 16


class ResCol:
    """The columns of a reservation (``state[i, FleetCol.RES]``)."""

    GOAL = slice(0, 3)  # the goal it is for [m, m, rad]
    GOAL_X = 0  # NaN: no reservation
    END = slice(3, 6)  # the segment end: where the granted stretch ends [m, m, rad]
    SPEED = 6  # the speed it was granted at [m/s]
    ASIDE = 7  # control steps into a step aside (0: not one)
    TRIP = slice(0, 8)  # the four above: the reservation proper
    HOLD = slice(8, 11)  # the latched holding pose while it has none [m, m, rad]
    HOLD_X = 8  # NaN: none latched


#: a mode's right-of-way rank (lower first): at the structure, carrying, picking up; waiting: 3
RANK = {
    Mode.ASSEMBLY_PREP: 0, Mode.ASSEMBLY_APPROACH: 0, Mode.RELEASE: 0, Mode.BACK_OFF: 0,
    FleetMode.EXIT: 0, Mode.BACK_OFF_WITH_BLOCK: 1, FleetMode.LEAVE_DEPOT: 1, Mode.TURN: 1,
    FleetMode.WAIT_HEAD: 1, Mode.PICKUP_PREP: 2, Mode.PICKUP_APPROACH: 2,
}  # fmt: skip


def blocked_by(fleet_row: np.ndarray, n_boats: int) -> list[int]:
    """The boats that blocked this boat the last step it held, in index order."""
    mask = int(fleet_row[FleetCol.STUCK_BY])  # a bit mask: bit k is boat k
    return [k for k in range(n_boats) if mask >> k & 1]


def set_blocked_by(fleet_row: np.ndarray, boats: Iterable[int]) -> None:
    """Note ``boats`` (indices ``>= 0``; others are ignored) as those that blocked it."""
    fleet_row[FleetCol.STUCK_BY] = sum(1 << k for k in set(boats) if k >= 0)


def same_pose(a: np.ndarray, b: np.ndarray, tol_m: float = 0.05, tol_rad: float = 0.1) -> bool:
    """Two poses ``[x, y, psi]`` within ``tol_m`` [m] and ``tol_rad`` [rad]."""
    return math.hypot(a[0] - b[0], a[1] - b[1]) < tol_m and abs(wrap_angle(a[2] - b[2])) < tol_rad
