"""Task planners: the paper's docking sequence (Section V-C) and bridge building (Algorithm 1) as
SB3-style policies over ``TransBoat/Docking-v0`` and ``TransBoat/Bridge-v0``.

A planner is a small mode machine over the moving setpoint and low-level controller of
:class:`~baselines.setpoint.SetpointDriver` (NMPC by default, or the PID). Each control step it
estimates the boat's pose ``[x, y, psi]`` from the observation alone (the task's body-frame
target and heading error, plus the task's fixed geometry read from the env's ``boat_spec`` at
construction), then picks, by its mode, a goal pose, a speed, the magnet and (free form) the
expansion; the driver moves the setpoint and drives the boat to it. The bridge planner's modes
are :mod:`.algorithm1`'s, shared with the fleet planner (:mod:`.fleet`).

Memory: the driver's rows (:data:`~baselines.setpoint.STATE_COLUMNS`, the column map of
:class:`~baselines.setpoint.Col`; with the NMPC, its warm start after them).
"""

from __future__ import annotations

import enum
import math
from typing import Any

import numpy as np

from .algorithm1 import Algorithm1, BoatView, Mode
from .setpoint import Col, SetpointDriver, wrap_angle

__all__ = ["BridgePlanner", "DockingMode", "DockingPlanner"]


class DockingMode(enum.IntEnum):
    """The docking sequence's modes (a :class:`DockingPlanner` row's ``mode`` column)."""

    TO_R1 = 0  # to R1 at cruise speed (free form: expand on the way, wait there until expanded)
    APPROACH = 1  # the final approach to R2, magnet on
    BACK_OFF = 2  # back to R1 after a bounce or 40 s without capture
    DOCKED = 3  # hold, magnet on


def _rot(psi: float, x: float, y: float) -> tuple[float, float]:
    c, s = math.cos(psi), math.sin(psi)
    return c * x - s * y, s * x + c * y


class DockingPlanner(SetpointDriver):
    """The paper's docking sequence R0 -> R1 -> R2 on ``TransBoat/Docking-v0``.

    Modes (:class:`DockingMode`): 0 to R1 (cruise speed, magnet off; in the free form the boat
    expands on the way and waits at R1 until expanded: the paper docks expanded); 1 final approach
    to R2 (magnet on, at ``approach_speed_mps``, aimed 3 cm into the face so contact is made at that
    speed inside the capture envelope); 2 back off to R1 after a bounce (the interface moving away
    from the face within 8 cm of it) or 40 s without capture, then approach again at half the last
    speed (down to 2 cm/s); 3 docked (hold, magnet on).

    Args:
        env: a ``TransBoat/Docking-v0`` env, its native vector env or an SB3 ``VecEnv`` over them.
        controller: ``"nmpc"`` (``None``: the default) or ``"pid"`` (:class:`Controller`).
        cruise_speed_mps, approach_speed_mps, turn_rate_rps: the setpoint's speeds (0.3 m/s,
            0.05 m/s, 0.5 rad/s).
    """

    task = "docking"
    task_name = "docking (TransBoat/Docking-v0)"

    def __init__(self, env: Any, controller: Any = None, **options: Any) -> None:
        from transboat_gym.tasks.docking import DOCKING_OBS

        super().__init__(env, controller, **options)
        ix = {k: j for j, k in enumerate(DOCKING_OBS)}
        self.ix = ix
        self.i_nu = [ix["u"], ix["v"], ix["r"]]
        self.i_l = ix["l"]
        d = self.spec.geometry["docking"]
        self.face = np.array([d.dock_x_m, d.dock_y_m])
        self.normal = np.array([math.cos(d.dock_heading_rad), math.sin(d.dock_heading_rad)])
        self.psi_dock = float(wrap_angle(d.dock_heading_rad + math.pi))
        self.arm0 = self.L0 + d.interface_offset_m
        self.prep = d.prep_distance_m

    def waypoint(self, l: float, k: int, push_m: float = 0.0) -> np.ndarray:
        """R1 (``k = 0``) or R2 (``k = 1``) at expansion ``l`` [m], ``push_m`` into the face."""
        dist = l + self.arm0 + (self.prep if k == 0 else 0.0) - push_m
        return np.r_[self.face + dist * self.normal, self.psi_dock]

    def pose(self, o: np.ndarray, row: np.ndarray) -> tuple[float, float, float]:
        ix = self.ix
        psi = float(wrap_angle(self.psi_dock + math.atan2(o[ix["sin_yaw"]], o[ix["cos_yaw"]])))
        k = 0 if o[ix["phase0"]] > 0.5 else 1
        ref = self.waypoint(float(o[ix["l"]]), k)
        dx, dy = _rot(psi, o[ix["target_x"]], o[ix["target_y"]])
        return ref[0] - dx, ref[1] - dy, psi

    def plan(self, o: np.ndarray, row: np.ndarray, p: np.ndarray) -> tuple[Any, ...]:
        ix, l = self.ix, float(o[self.ix["l"]])
        l_max = self.params.l_max_m if self.free else l
        mode = int(row[Col.MODE])
        nu = o[self.i_nu]
        if o[ix["phase2"]] > 0.5:
            if mode != DockingMode.DOCKED:
                self.enter(row, DockingMode.DOCKED, p)
            return None, 0.0, True, l_max
        if mode == DockingMode.TO_R1:
            r1 = self.waypoint(l, 0)
            if self.reached(row, p, r1, nu, 0.05, 0.1) and l >= l_max - 1e-3:
                self.enter(row, DockingMode.APPROACH, p)
                return self.plan(o, row, p)
            return r1, self.cruise, False, l_max
        if mode == DockingMode.APPROACH:
            bounced = o[ix["closing"]] < -0.02 and o[ix["gap"]] < 0.08
            if bounced or row[Col.TIMER] * self.dt > 40.0:
                row[Col.ATTEMPTS] += 1.0
                self.enter(row, DockingMode.BACK_OFF, p)
                return self.plan(o, row, p)
            speed = max(self.approach / 2.0 ** row[Col.ATTEMPTS], 0.02)  # each retry slower
            return self.waypoint(l, 1, push_m=0.03), speed, True, l_max
        r1 = self.waypoint(l, 0)  # DockingMode.BACK_OFF: back off to R1, then approach again
        if self.reached(row, p, r1, nu, 0.05, 0.1):
            self.enter(row, DockingMode.APPROACH, p)
            return self.plan(o, row, p)
        return r1, min(3.0 * self.approach, self.cruise), False, l_max


class BridgePlanner(Algorithm1, SetpointDriver):
    """The paper's Algorithm 1 on ``TransBoat/Bridge-v0``.

    Per block (the state's ``mode``, :class:`~baselines.algorithm1.Mode`): 0 to the pickup
    preparation pose (0.4 m off the block's face; free form: expand there; magnet on there); 1 to
    the pickup pose at ``approach_speed_mps`` until the block is on the magnet (after 30 s without a
    pickup, or once the interface is past the face: back to 0, Algorithm 1's retry loop); 2 back to
    the preparation pose with the block; 3 spin to face the bridge (free form: contract for the
    delivery); 4 to the assembly preparation pose (the block 0.4 m past its slot along the bridge,
    on its free end's side; free form: expand there unless it is the last block); 5 to the assembly
    pose at ``approach_speed_mps`` until the block attaches (40 s without: back to 4); 6 magnet off
    (release); 7 back to the pre-assembly pose (0.4 m straight back from the bridge), then 0 for the
    next block. Once the bridge is complete: no thrust, magnet off.

    The pose comes from the observation: while picking, relative to the block (taken to lie at the
    design's pickup pose, so a drifting block carries the frame with it: the pickup stays
    relative); while carrying, relative to the slot, the heading (observed modulo ``pi``) chosen
    nearest the last estimate.

    Args: as :class:`DockingPlanner`, for a ``TransBoat/Bridge-v0`` env.
    """

    task = "bridge"
    task_name = "bridge-building (TransBoat/Bridge-v0)"

    def __init__(self, env: Any, controller: Any = None, **options: Any) -> None:
        from transboat_gym.tasks.bridge import BRIDGE_OBS

        super().__init__(env, controller, **options)
        ix = {k: j for j, k in enumerate(BRIDGE_OBS)}
        self.ix = ix
        self.i_nu = [ix["u"], ix["v"], ix["r"]]
        self.i_l = ix["l"]
        geometry = self.spec.geometry
        design, block, docking = geometry["design"], geometry["block"], geometry["docking"]
        self.n_blocks = design.n_blocks
        self.slots = np.array(geometry["slots"])
        self.pick = np.array([design.pickup_x_m, design.pickup_y_m])
        self.pick_psi = float(design.pickup_heading_rad)
        self.half_w = block.width_m / 2
        pn = np.array([-math.sin(self.pick_psi), math.cos(self.pick_psi)])
        self.pick_normal = pn
        self.pick_face = self.pick + self.half_w * pn
        self.pick_heading = float(wrap_angle(self.pick_psi - math.pi / 2))
        self.arm0 = self.L0 + docking.interface_offset_m
        self.prep = docking.prep_distance_m

    def _k(self, o: np.ndarray) -> int:
        return min(int(np.rint(o[self.ix["placed"]] * self.n_blocks)), self.n_blocks - 1)

    def pose(self, o: np.ndarray, row: np.ndarray) -> tuple[float, float, float]:
        ix = self.ix
        e = math.atan2(o[ix["sin_yaw"]], o[ix["cos_yaw"]])
        if o[ix["carrying"]] > 0.5:
            slot = self.slots[self._k(o)]
            base = slot[2] - math.pi / 2 + e
            psi = base + math.pi * round(float(wrap_angle(row[Col.PSI] - base)) / math.pi)
            d = o[ix["l"]] + self.arm0 + self.half_w
            dx, dy = _rot(psi, o[ix["target_x"]] + d, o[ix["target_y"]])
            return slot[0] - dx, slot[1] - dy, float(wrap_angle(psi))
        if o[ix["placed"]] >= 1.0 - 1e-6:  # done: nothing to see; dead reckoning is enough
            return row[Col.SETPOINT][0], row[Col.SETPOINT][1], row[Col.PSI]
        psi = float(wrap_angle(e + self.pick_psi - math.pi / 2))
        dx, dy = _rot(psi, o[ix["block_x"]], o[ix["block_y"]])
        return self.pick[0] - dx, self.pick[1] - dy, psi

    def _pick_goal(self, l: float, back_m: float) -> np.ndarray:
        dist = l + self.arm0 + back_m
        return np.r_[self.pick_face + dist * self.pick_normal, self.pick_heading]

    def _slot_goal(self, o: np.ndarray, l: float, beyond_m: float) -> np.ndarray:
        """The boat's pose that puts the carried block ``beyond_m`` past its slot along the
        bridge's heading (the free end's side: the block slides in along the bridge, so the
        magnets that close the gap leave no offset across it)."""
        slot = self.slots[self._k(o)]
        psi = float(wrap_angle(slot[2] - math.pi / 2))
        d = l + self.arm0 + self.half_w
        bx = slot[0] + beyond_m * math.cos(slot[2])
        by = slot[1] + beyond_m * math.sin(slot[2])
        return np.r_[bx - d * math.cos(psi), by - d * math.sin(psi), psi]

    def plan(self, o: np.ndarray, row: np.ndarray, p: np.ndarray) -> tuple[Any, ...]:
        ix, l = self.ix, float(o[self.ix["l"]])
        lo, hi = (self.params.l_min_m, self.params.l_max_m) if self.free else (l, l)
        view = BoatView(
            i=0, o=o, l=l, lo=lo, hi=hi, nu=o[self.i_nu], carrying=bool(o[ix["carrying"]] > 0.5),
            docked=o[ix["docked"]], last=self._k(o) == self.n_blocks - 1,
        )  # fmt: skip
        return self.advance(view, row, p)

    # ------------------------------------------------------------------ Algorithm 1's hooks
    def before(self, v: BoatView, row: np.ndarray, p: np.ndarray) -> tuple[Any, ...] | None:
        if v.o[self.ix["placed"]] >= 1.0 - 1e-6:  # the bridge is complete
            return None, 0.0, False, v.l
        return None

    def pickup_goal(self, v: BoatView, l: float, back_m: float) -> np.ndarray:
        return self._pick_goal(l, back_m)

    def assembly_goal(self, v: BoatView, l: float, beyond_m: float) -> np.ndarray:
        return self._slot_goal(v.o, l, beyond_m)

    def passed_face(self, v: BoatView, p: np.ndarray, goal: np.ndarray) -> bool:
        return bool(v.o[self.ix["target_x"]] < -0.02)  # through the face (no contact)

    def block_back_off_goal(self, v: BoatView, row: np.ndarray) -> np.ndarray:
        goal = row[Col.GOAL].copy()
        goal[:2] = self._pick_goal(v.l, self.prep)[:2]  # the arm follows l
        return goal

    def lost(self, v: BoatView, row: np.ndarray, p: np.ndarray) -> tuple[int, Any]:
        return Mode.PICKUP_PREP, np.zeros(3)  # start this block again

    def after_block_back_off(self, v: BoatView, row: np.ndarray, p: np.ndarray) -> tuple:
        return Mode.TURN, np.r_[p[:2], self._slot_goal(v.o, v.l, 0.0)[2]]

    def after_turn(self, v: BoatView, row: np.ndarray, p: np.ndarray) -> tuple[int, Any]:
        return Mode.ASSEMBLY_PREP, np.zeros(3)

    def after_back_off(self, v: BoatView, row: np.ndarray, p: np.ndarray) -> tuple[int, Any]:
        return Mode.PICKUP_PREP, np.zeros(3)  # the next block
