"""The paper's Algorithm 1 (bridge building, Section V-D) as one mode machine, for one boat
(:class:`~baselines.planners.BridgePlanner`) and for each boat of a fleet
(:class:`~baselines.fleet.FleetPlanner`).

Per block a boat goes through the eight :class:`Mode` s: to the pickup preparation pose, the
approach until the block is on the magnet, back off with it, turn to face the structure, to the
assembly preparation pose, the approach until the block attaches, release, back off. The
machine (:class:`Algorithm1`) holds every transition of these modes once; a variant supplies
its geometry and where a block's cycle leaves the eight modes (hooks, below), and may add its
own modes before and after them (the fleet's waiting, leaving the depot and parking:
``baselines.fleet.state.FleetMode``).

A mode's step returns the driver's plan (:meth:`~baselines.setpoint.SetpointDriver.plan`):
``(goal (3,) | None, speed [m/s], magnet, l_cmd [m])``. A transition restarts the setpoint at
the boat (:meth:`~baselines.setpoint.SetpointDriver.enter`) and takes the new mode's step at
once, in the same control step.
"""

from __future__ import annotations

import enum
import math
from typing import Any, NamedTuple

import numpy as np

from .setpoint import Col

__all__ = ["FACE_MODES", "Algorithm1", "BoatView", "Mode"]


class Mode(enum.IntEnum):
    """Algorithm 1's modes (a planner row's ``mode`` column)."""

    PICKUP_PREP = 0  # to the pickup preparation pose (free form: expand there; magnet on there)
    PICKUP_APPROACH = 1  # to the pickup pose at the approach speed until the block is on
    BACK_OFF_WITH_BLOCK = 2  # back to the preparation pose, the block on the magnet
    TURN = 3  # spin to face the structure (free form: contract for the delivery)
    ASSEMBLY_PREP = 4  # the block just past its slot along the row (free form: expand there)
    ASSEMBLY_APPROACH = 5  # into the slot at the approach speed until the block attaches
    RELEASE = 6  # magnet off: the block stays in the structure
    BACK_OFF = 7  # straight back from the structure


#: The modes in which the boat touches a face (a block's or the structure's): never moved aside.
FACE_MODES = (Mode.PICKUP_APPROACH, Mode.ASSEMBLY_APPROACH, Mode.RELEASE)


class BoatView(NamedTuple):
    """What a mode step knows of its boat this control step (read from its observation).

    ``i`` the row; ``o`` its observation; ``l`` the expansion [m]; ``lo``, ``hi`` the expansions
    commanded while contracted and expanded [m] (``l`` both where the form is fixed); ``nu (3,)``
    the body velocities [m/s, m/s, rad/s]; ``carrying``: a block is on the magnet; ``docked``: the
    observation's docked entry (1: the block attached); ``last``: its block is the last one."""

    i: int
    o: np.ndarray
    l: float
    lo: float
    hi: float
    nu: np.ndarray
    carrying: bool
    docked: float
    last: bool


class Algorithm1:
    """The mode machine of Algorithm 1, a mixin over a
    :class:`~baselines.setpoint.SetpointDriver` (its ``enter``, ``reached``, ``cruise``,
    ``approach`` and ``dt``; ``prep``: the preparation distance [m]).

    A variant implements the geometry (:meth:`pickup_goal`, :meth:`assembly_goal`,
    :meth:`passed_face`) and the exits (:meth:`lost`, :meth:`after_block_back_off`,
    :meth:`after_turn`, :meth:`after_back_off`), and may override :meth:`before` (its own
    checks ahead of the modes), :meth:`extension` (its own modes), :meth:`on_pickup` and
    :meth:`block_back_off_goal`. ``latch_at_prep``: at a preparation pose the magnet and the
    expansion switch on once the boat is near and stay on (:attr:`~baselines.setpoint.Col.
    LATCH`); ``False``: only while it is near. ``carrying_modes``: the modes in which losing
    the block ends the cycle (:meth:`lost`).
    """

    latch_at_prep: bool = True
    carrying_modes: tuple[int, ...] = (
        Mode.BACK_OFF_WITH_BLOCK, Mode.TURN, Mode.ASSEMBLY_PREP,
    )  # fmt: skip
    prep: float
    cruise: float
    approach: float
    dt: float

    # ------------------------------------------------------------------ hooks
    def before(self, v: BoatView, row: np.ndarray, p: np.ndarray) -> tuple[Any, ...] | None:
        """A plan that overrides the modes this step (``None``: none)."""
        return None

    def extension(self, mode: int, v: BoatView, row: np.ndarray, p: np.ndarray) -> Any:
        """The step of a mode of the variant's own."""
        raise ValueError(f"{type(self).__name__} has no mode {mode}")

    def pickup_goal(self, v: BoatView, l: float, back_m: float) -> np.ndarray:
        """The boat's pose ``back_m`` [m] off its block's docking face at expansion ``l``."""
        raise NotImplementedError

    def assembly_goal(self, v: BoatView, l: float, beyond_m: float) -> np.ndarray:
        """The boat's pose that puts its block ``beyond_m`` [m] past its slot along the row."""
        raise NotImplementedError

    def passed_face(self, v: BoatView, p: np.ndarray, goal: np.ndarray) -> bool:
        """The interface went through the block's face (``goal``: the pickup pose)."""
        raise NotImplementedError

    def on_pickup(self, v: BoatView) -> None:
        """The magnet took a block (the variant may note which)."""

    def block_back_off_goal(self, v: BoatView, row: np.ndarray) -> np.ndarray:
        """The goal of :attr:`Mode.BACK_OFF_WITH_BLOCK` (a copy): the one latched at entry."""
        return row[Col.GOAL].copy()

    def lost(self, v: BoatView, row: np.ndarray, p: np.ndarray) -> tuple[int, Any]:
        """``(mode, goal)`` after the block came off the magnet on the way."""
        raise NotImplementedError

    def after_block_back_off(self, v: BoatView, row: np.ndarray, p: np.ndarray) -> tuple:
        """``(mode, goal)`` once backed off with the block."""
        raise NotImplementedError

    def after_turn(self, v: BoatView, row: np.ndarray, p: np.ndarray) -> tuple[int, Any]:
        """``(mode, goal)`` once turned to face the structure."""
        raise NotImplementedError

    def after_back_off(self, v: BoatView, row: np.ndarray, p: np.ndarray) -> tuple[int, Any]:
        """``(mode, goal)`` once backed off from the placed block."""
        raise NotImplementedError

    # ------------------------------------------------------------------ the machine
    def advance(self, v: BoatView, row: np.ndarray, p: np.ndarray) -> tuple[Any, ...]:
        """Advance ``row``'s mode in place; the plan of the mode it ends in."""
        plan = self.before(v, row, p)
        if plan is not None:
            return plan
        mode = int(row[Col.MODE])
        if mode == Mode.PICKUP_PREP:
            return self._pickup_prep(v, row, p)
        if mode == Mode.PICKUP_APPROACH:
            return self._pickup_approach(v, row, p)
        if not v.carrying and mode in self.carrying_modes:  # lost the block on the way
            return self._go(v, row, p, *self.lost(v, row, p))
        step = _STEPS.get(mode)
        if step is None:
            return self.extension(mode, v, row, p)
        return step(self, v, row, p)

    def _go(self, v: BoatView, row: np.ndarray, p: np.ndarray, mode: int, goal: Any = None):
        """Enter ``mode`` (``goal`` latched) and take its step."""
        self.enter(row, mode, p, goal)  # type: ignore[attr-defined]
        return self.advance(v, row, p)

    def _reached(self, row, p, goal, v, *tol: float) -> bool:
        return self.reached(row, p, goal, v.nu, *tol)  # type: ignore[attr-defined]

    def _pickup_prep(self, v: BoatView, row: np.ndarray, p: np.ndarray) -> tuple[Any, ...]:
        goal = self.pickup_goal(v, v.l, self.prep)
        if self._reached(row, p, goal, v) and v.l >= v.hi - 1e-3:
            return self._go(v, row, p, Mode.PICKUP_APPROACH)
        near = self._reached(row, p, goal, v, 0.1, 0.2)
        if self.latch_at_prep:
            if near:
                row[Col.LATCH] = 1.0  # there: expand and switch the docking system on
            there = row[Col.LATCH] > 0.5
        else:
            there = near
        return goal, self.cruise, bool(there), v.hi if there else v.lo

    def _pickup_approach(self, v: BoatView, row: np.ndarray, p: np.ndarray) -> tuple[Any, ...]:
        if v.carrying:  # the docking system captured the block
            self.on_pickup(v)
            back = self.pickup_goal(v, v.l, self.prep)
            return self._go(v, row, p, Mode.BACK_OFF_WITH_BLOCK, back)
        goal = self.pickup_goal(v, v.l, 0.0)
        if row[Col.TIMER] * self.dt > 30.0 or self.passed_face(v, p, goal):
            row[Col.ATTEMPTS] += 1.0  # Algorithm 1's retry loop
            return self._go(v, row, p, Mode.PICKUP_PREP, np.zeros(3))
        return goal, self.approach, True, v.hi

    def _block_back_off(self, v: BoatView, row: np.ndarray, p: np.ndarray) -> tuple[Any, ...]:
        goal = self.block_back_off_goal(v, row)
        if self._reached(row, p, goal, v, 0.06, 0.15):
            return self._go(v, row, p, *self.after_block_back_off(v, row, p))
        return goal, min(2.0 * self.approach, self.cruise), True, v.hi

    def _turn(self, v: BoatView, row: np.ndarray, p: np.ndarray) -> tuple[Any, ...]:
        goal = row[Col.GOAL]
        if self._reached(row, p, goal, v, 0.08, 0.08):
            return self._go(v, row, p, *self.after_turn(v, row, p))
        return goal, self.cruise, True, v.lo

    def _assembly_prep(self, v: BoatView, row: np.ndarray, p: np.ndarray) -> tuple[Any, ...]:
        goal = self.assembly_goal(v, v.l, self.prep)
        want = v.lo if v.last else v.hi  # expand there unless it is the last block
        if self._reached(row, p, goal, v) and abs(v.l - want) < 1e-3:
            return self._go(v, row, p, Mode.ASSEMBLY_APPROACH)
        near = self._reached(row, p, goal, v, 0.1, 0.2)
        if self.latch_at_prep:
            if near:
                row[Col.LATCH] = 1.0  # there: expand (the goal moves with l)
            there = row[Col.LATCH] > 0.5
        else:
            there = near
        return goal, self.cruise, True, want if there else v.lo

    def _assembly_approach(self, v: BoatView, row: np.ndarray, p: np.ndarray) -> tuple:
        if v.docked > 0.5:  # the block's magnets took hold
            return self._go(v, row, p, Mode.RELEASE)
        if not v.carrying:  # let go outside the slot
            return self._go(v, row, p, *self.lost(v, row, p))
        if row[Col.TIMER] * self.dt > 40.0:
            return self._go(v, row, p, Mode.ASSEMBLY_PREP, np.zeros(3))
        return self.assembly_goal(v, v.l, 0.0), self.approach, True, (v.lo if v.last else v.hi)

    def _release(self, v: BoatView, row: np.ndarray, p: np.ndarray) -> tuple[Any, ...]:
        if v.docked < 0.5 and row[Col.TIMER] * self.dt >= 1.0:
            back = np.r_[p[:2] - self.prep * np.array([math.cos(p[2]), math.sin(p[2])]), p[2]]
            return self._go(v, row, p, Mode.BACK_OFF, back)
        return None, 0.0, False, v.l

    def _back_off(self, v: BoatView, row: np.ndarray, p: np.ndarray) -> tuple[Any, ...]:
        goal = row[Col.GOAL]  # straight back from the structure
        if self._reached(row, p, goal, v, 0.08, 0.15):
            return self._go(v, row, p, *self.after_back_off(v, row, p))
        return goal, min(3.0 * self.approach, self.cruise), False, v.lo


_STEPS = {
    Mode.BACK_OFF_WITH_BLOCK: Algorithm1._block_back_off,
    Mode.TURN: Algorithm1._turn,
    Mode.ASSEMBLY_PREP: Algorithm1._assembly_prep,
    Mode.ASSEMBLY_APPROACH: Algorithm1._assembly_approach,
    Mode.RELEASE: Algorithm1._release,
    Mode.BACK_OFF: Algorithm1._back_off,
}
