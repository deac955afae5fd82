"""The fleet's layer over Algorithm 1 (:mod:`baselines.algorithm1`): :class:`FleetDriver`, the
mode machine and the planners' setpoint and controller over the fleet's boats, with the fleet's
own modes (:class:`~.state.FleetMode`) around Algorithm 1's and its geometry from the true
poses of the boats and blocks (:class:`~.data.FleetData`).
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import TYPE_CHECKING, Any

import numpy as np

from ..algorithm1 import Algorithm1, BoatView, Mode
from ..setpoint import Col, SetpointDriver, wrap_angle
from .state import FleetCol, FleetMode

if TYPE_CHECKING:
    from .planner import FleetPlanner

__all__ = ["FleetDriver"]


class FleetDriver(Algorithm1, SetpointDriver):
    """Algorithm 1 (:mod:`baselines.algorithm1`) and the planners' setpoint and controller
    over the fleet's rows, with the fleet's modes (:class:`~.state.FleetMode`) around it: its
    checks before the modes (:meth:`before`), its own modes (:meth:`extension`) and its
    geometry, from the true poses of the boats and blocks (:class:`~.data.FleetData`). The
    boat's index is the last column of the observation row it gets; ``pose`` and ``plan``
    read the fleet's state and the plans :class:`FleetPlanner` settled this step."""

    task = "bridge"
    task_name = "construction"
    latch_at_prep = False
    carrying_modes = (
        Mode.BACK_OFF_WITH_BLOCK, FleetMode.LEAVE_DEPOT, Mode.TURN, FleetMode.WAIT_HEAD,
        Mode.ASSEMBLY_PREP,
    )  # fmt: skip

    def __init__(self, fleet: FleetPlanner, spec: Any, controller: Any, **options: Any) -> None:
        from transboat_gym.envs.spec import ObsMode
        from transboat_gym.tasks.bridge import BRIDGE_OBS

        # one lane: the planner batch's rows are the fleet's boats, each a bridge boat
        n = len(BRIDGE_OBS) + spec.n_act
        lane = replace(spec, task="bridge", obs_names=spec.obs_names[:n], mode=ObsMode.TASK,
                       geometry={})  # fmt: skip
        super().__init__(lane, controller, **options)
        self.fleet = fleet
        ix = {k: j for j, k in enumerate(BRIDGE_OBS)}
        self.ix = ix
        self.i_nu = [ix["u"], ix["v"], ix["r"]]
        self.i_l = ix["l"]
        self.prep = fleet.prep

    def pose(self, o: np.ndarray, row: np.ndarray) -> tuple[float, float, float]:
        q = self.fleet._data.q
        i = int(o[-1])
        return float(q[0, i]), float(q[1, i]), float(wrap_angle(q[2, i]))

    def plan(self, o: np.ndarray, row: np.ndarray, p: np.ndarray) -> tuple[Any, ...]:
        return self.fleet._plans[int(o[-1])]

    def mode_step(self, i: int, o: np.ndarray, row: np.ndarray, p: np.ndarray) -> Any:
        """Advance boat ``i``'s ``row`` (observation row ``o``, pose ``p``); its plan."""
        ix, l = self.ix, float(o[self.ix["l"]])
        view = BoatView(
            i=i, o=o, l=l, lo=l, hi=l, nu=o[self.i_nu], carrying=bool(o[ix["carrying"]] > 0.5),
            docked=o[ix["docked"]], last=False,
        )  # fmt: skip
        return self.advance(view, row, p)

    # ------------------------------------------------------------------ the fleet's modes
    def before(self, v: BoatView, row: np.ndarray, p: np.ndarray) -> tuple[Any, ...] | None:
        f, c, fleet, i = self.fleet, self.fleet._data, self.fleet._fleet, v.i
        if v.o[-2] < 0.5 or not c.alive[i]:  # not a live agent (or boat): nothing to do
            return None, 0.0, False, v.l
        if c.success:
            return None, 0.0, False, v.l
        mode, j = int(row[Col.MODE]), int(fleet[i, FleetCol.BLOCK])
        if mode == FleetMode.PARKED:  # no block left: stay put (and step aside if asked)
            if j < 0 and not f._claim(i, fleet):
                return row[Col.GOAL].copy(), self.cruise, False, v.l
            return self._go(v, row, p, FleetMode.WAIT_DEPOT, f._wait_spot(i, p))
        if j < 0:
            return self._go(v, row, p, FleetMode.PARKED, f._wait_spot(i, p))
        if mode == FleetMode.WAIT_DEPOT:
            if f._depot_next(i):
                return self._go(v, row, p, Mode.PICKUP_PREP, np.zeros(3))
            return row[Col.GOAL].copy(), self.cruise, False, v.l  # its waiting spot
        if mode == Mode.PICKUP_PREP and (
            (c.carrier[j] >= 0 and c.carrier[j] != i) or c.slot_of[j] >= 0
        ):  # its block is gone: pick anew
            fleet[i, FleetCol.BLOCK] = -1
            return self._go(v, row, p, FleetMode.PARKED, f._wait_spot(i, p))
        return None

    def extension(self, mode: int, v: BoatView, row: np.ndarray, p: np.ndarray) -> Any:
        f = self.fleet
        if mode == FleetMode.LEAVE_DEPOT:
            goal = row[Col.GOAL]
            if self.reached(row, p, goal, v.nu, 0.08, 0.15):  # out: now turn
                turn = np.r_[p[:2], self.assembly_goal(v, v.l, 0.0)[2]]
                return self._go(v, row, p, Mode.TURN, turn)
            return goal, self.cruise, True, v.l
        if mode == FleetMode.WAIT_HEAD:
            if f._head_ready(v.i):
                return self._go(v, row, p, Mode.ASSEMBLY_PREP)
            return f._head_wait(v.i, self._slot(v), v.l), self.cruise, True, v.l
        if mode == FleetMode.EXIT:  # clear of the structure's head, then the next block
            goal = row[Col.GOAL]
            if self.reached(row, p, goal, v.nu, 0.1, 0.2):
                f._fleet[v.i, FleetCol.BLOCK] = -1
                return self._go(v, row, p, FleetMode.PARKED, f._wait_spot(v.i, p))
            return goal, self.cruise, False, v.l
        return super().extension(mode, v, row, p)

    # ------------------------------------------------------------------ Algorithm 1's hooks
    def _slot(self, v: BoatView) -> int:
        return self.fleet._slot_for(int(self.fleet._fleet[v.i, FleetCol.TURN]))

    def pickup_goal(self, v: BoatView, l: float, back_m: float) -> np.ndarray:
        return self.fleet._pick_goal(int(self.fleet._fleet[v.i, FleetCol.BLOCK]), l, back_m)

    def assembly_goal(self, v: BoatView, l: float, beyond_m: float) -> np.ndarray:
        return self.fleet._slot_goal(self._slot(v), l, beyond_m)

    def passed_face(self, v: BoatView, p: np.ndarray, goal: np.ndarray) -> bool:
        psi = goal[2] + math.pi / 2
        n = np.array([-math.sin(psi), math.cos(psi)])
        face = self.pickup_goal(v, -self.fleet.arm0, 0.0)[:2]  # the face itself
        arm = v.l + self.fleet.arm0
        tip = p[:2] + arm * np.array([math.cos(p[2]), math.sin(p[2])])
        return float(np.dot(tip - face, n)) < -0.02

    def on_pickup(self, v: BoatView) -> None:
        self.fleet._fleet[v.i, FleetCol.BLOCK] = int(self.fleet._data.carried[v.i])

    def lost(self, v: BoatView, row: np.ndarray, p: np.ndarray) -> tuple[int, Any]:
        return FleetMode.WAIT_DEPOT, self.fleet._wait_spot(v.i, p)  # fetch it again

    def after_block_back_off(self, v: BoatView, row: np.ndarray, p: np.ndarray) -> tuple:
        # out of the depot first, then turn: clear of the neighbouring blocks
        out = p[:2] - self.fleet.depot_exit_m * np.array([math.cos(p[2]), math.sin(p[2])])
        return FleetMode.LEAVE_DEPOT, np.r_[out, p[2]]

    def after_turn(self, v: BoatView, row: np.ndarray, p: np.ndarray) -> tuple[int, Any]:
        return FleetMode.WAIT_HEAD, None

    def after_back_off(self, v: BoatView, row: np.ndarray, p: np.ndarray) -> tuple[int, Any]:
        fleet = self.fleet._fleet
        fleet[v.i, FleetCol.DONE] = fleet[:, FleetCol.DONE].max() + 1
        slot = self.fleet.slots[self._slot(v)]
        back = np.array([math.cos(p[2]), math.sin(p[2])])
        along = np.array([math.cos(slot[2]), math.sin(slot[2])])
        return FleetMode.EXIT, np.r_[p[:2] - self.fleet.exit_m * (back + 0.5 * along), p[2]]
