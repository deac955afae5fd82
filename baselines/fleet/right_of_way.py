"""Right of way for :class:`~baselines.fleet.FleetPlanner`: each boat moves only in water it has
reserved (the discs it sweeps toward its goal over the next seconds, :mod:`baselines.traffic`),
granted in priority order; a boat without a reservation holds and asks the boats standing in
its way to step aside; waiting boats wait clear of the work.

A mixin: it reads the planner's geometry (``_pick_goal``, ``_slot_goal``, ``_head_wait``,
``_reach``), its priorities (``_priority``) and its memory (``_fleet``, ``_rows``, ``_res``).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .. import traffic
from ..algorithm1 import FACE_MODES, Mode
from ..setpoint import Col, wrap_angle
from .state import FleetCol, FleetMode, ResCol, blocked_by, same_pose, set_blocked_by

__all__ = ["RightOfWay"]

_WAITING = (FleetMode.WAIT_DEPOT, FleetMode.PARKED)


class RightOfWay:
    """The reservation of water for a fleet (see the module's docstring)."""

    def _shape(self, i: int) -> np.ndarray:
        """Boat ``i``'s discs in its body frame (:func:`.traffic.boat_shape`)."""
        c = self._data
        off = None
        if c.carried[i] >= 0:
            off = float(c.l[i]) + self.arm0 + self.half_w
        return traffic.boat_shape(float(c.radius[i]), off, self.block_r)

    def _evade_goals(self, i: int, p: np.ndarray, wanted: np.ndarray) -> list[np.ndarray]:
        """Goals ``evade_m`` or twice that away, in eight directions inside the pool, that open
        the gap to ``wanted`` (the discs the boats asking for room want): first those that
        clear it by ``safety_m``, the nearest first; then the rest, the widest gap first."""
        lim = self.pool_half - self._reach(i) - 0.05
        shape = self._shape(i)
        now = traffic.clearance(traffic.place(shape, p[None]), wanted)
        slots = self.slots[:, :2]
        near = min(float(np.hypot(*(slots - p[:2]).T).min()), self.structure_keep_m + 0.6)
        scored = []
        for step in (self.evade_m, 2.0 * self.evade_m):
            for a in np.arange(8) * (math.pi / 4):
                target = p[:2] + step * np.array([math.cos(a), math.sin(a)])
                if (np.abs(target) > lim).any():
                    continue
                if float(np.hypot(*(slots - target).T).min()) < near:  # not behind the structure
                    continue
                goal = np.r_[target, p[2]]
                gap = traffic.clearance(traffic.place(shape, goal[None]), wanted)
                if gap > now + 0.02:
                    clear = gap >= self.safety
                    scored.append(((not clear, step if clear else -gap, float(a)), goal))
        return [g for _, g in sorted(scored, key=lambda x: x[0])]

    def _wait_spot(self, i: int, p: np.ndarray, avoid: np.ndarray | None = None) -> np.ndarray:
        """Where boat ``i`` waits for the depot: the point of a 0.2 m grid nearest its block's
        pickup preparation pose that keeps ``wait_clearance`` from every place work is about
        to be done (the other boats and their waiting spots, the pickup poses of the free
        blocks, the preparation and contact poses of the open slots and their waiting spots,
        the blocks), in the pool; the most open point if none does."""
        c, K = self._data, self.K
        r = float(c.radius[i])
        keep = []
        for k in range(K):
            if k != i:
                keep.append((c.q[0, k], c.q[1, k], self._reach(k)))
                waiting = int(self._rows[k, Col.MODE]) in _WAITING
                if waiting and self._rows[k, Col.READY]:
                    spot = self._rows[k, Col.GOAL]
                    keep.append((spot[0], spot[1], r))
        for j in range(self.M):  # every block not carried: the depot and the structure
            if c.carrier[j] < 0:
                keep.append(
                    (c.q[0, K + j], c.q[1, K + j], self.block_r + 0.05 - self.wait_clearance)
                )
        for j in range(self.M):
            if c.carrier[j] < 0 and c.slot_of[j] < 0:  # not picked up yet
                g = self._pick_goal(j, 0.0, self.prep)
                keep.append((g[0], g[1], r))
        for slot in self.slots:  # never beside the structure: a boat there can be walled in
            keep.append((slot[0], slot[1], self.structure_keep_m))
        for s_ in [t for t in range(self.M) if c.filled[t] < 0]:  # the open slots
            for g in (self._slot_goal(s_, 0.0, self.prep), self._slot_goal(s_, 0.0, 0.0),
                      self._head_wait(i, s_, 0.0)):  # fmt: skip
                keep.append((g[0], g[1], r))
            slot = self.slots[s_]  # and the block brought there, from its preparation pose on
            along = np.array([math.cos(slot[2]), math.sin(slot[2])])
            for b in (slot[:2], slot[:2] + self.prep * along):
                keep.append((b[0], b[1], self.block_r))
        keep_arr = np.array(keep)
        if avoid is not None:  # discs another boat needs, kept ``safety_m`` from
            keep_arr = np.concatenate(
                [keep_arr, avoid + np.array([0.0, 0.0, self.safety - self.wait_clearance])]
            )
        lim = self.pool_half - r - 0.1
        g = np.arange(-lim, lim + 1e-9, 0.2)
        gx, gy = np.meshgrid(g, g, indexing="ij")
        cand = np.stack([gx.ravel(), gy.ravel()], axis=1)
        gap = np.hypot(
            cand[:, None, 0] - keep_arr[None, :, 0], cand[:, None, 1] - keep_arr[None, :, 1]
        )
        gap = (gap - keep_arr[None, :, 2] - r).min(axis=1)
        ok = cand[gap >= self.wait_clearance]
        j = int(self._fleet[i, FleetCol.BLOCK])
        if not len(ok) or j < 0:  # the pool is full, or it parks for good: the most open water
            return np.r_[cand[np.argmax(gap)], p[2]]
        target = self._pick_goal(j, 0.0, self.prep + self.depot_wait_m)[:2] if j >= 0 else p[:2]
        best = ok[np.argmin(np.hypot(*(ok - target).T))]
        return np.r_[best, p[2]]

    def _detours(
        self, i: int, p: np.ndarray, goal: np.ndarray, by: list[int], speed: float
    ) -> list:
        """Waypoints round each boat in ``by`` (one that stays put: lost at the wall, or touching
        a face): beside it, either side of the leg to ``goal``, clear by ``safety_m``, inside
        the pool; as steps aside (``(goal, speed, 1.0)``)."""
        d = goal[:2] - p[:2]
        if math.hypot(*d) < 1e-6:
            return []
        along = d / math.hypot(*d)
        side = np.array([-along[1], along[0]])
        lim = self.pool_half - self._reach(i) - 0.05
        out = []
        for k in by:
            gap = self._reach(i) + self._reach(k) + self.safety + 0.1
            for sign in (1.0, -1.0):
                way = self._data.q[:2, k] + sign * gap * side
                if (np.abs(way) <= lim).all():
                    out.append((np.r_[way, p[2]], speed, 1.0))
        return out

    def _blockers(self, i: int, mine: np.ndarray, here: list[np.ndarray],
                  others: dict[int, np.ndarray], obstacles: np.ndarray) -> list[int]:  # fmt: skip
        """The boats (``-1`` for the free blocks, the structure and the wall) whose claims
        ``mine`` (boat ``i``'s swept discs) comes within the margin of, where it does not keep a
        gap already smaller."""
        out = []

        def wall(discs: np.ndarray) -> float:
            return float((self.pool_half - np.abs(discs[:, :2]) - discs[:, 2:3]).min())

        if wall(mine) < min(0.0, wall(here[i]) - 1e-3):  # (the discs are conservative)
            out.append(-1)
        if len(obstacles):
            now = traffic.clearance(here[i], obstacles)
            if traffic.clearance(mine, obstacles) < min(self.block_margin, now - 1e-3):
                out.append(-1)
        if len(self._placed):  # the structure, against the hull (a carried block docks to it)
            n = len(here[i])
            now = traffic.clearance(here[i][:1], self._placed)
            if traffic.clearance(mine[::n], self._placed) < min(self.block_margin, now - 1e-3):
                out.append(-1)
        for k, other in others.items():
            now = traffic.clearance(here[i], other)
            if traffic.clearance(mine, other) < min(self.safety, now - 1e-3):
                out.append(k)
        return out

    def _stopping(self, k: int, shape: np.ndarray, pose: np.ndarray) -> np.ndarray:
        """Boat ``k``'s discs from where it is to where it would be ``stop_s`` on at its present
        velocity: what it needs if it is told to hold now."""
        q = self._data.q[:, k]
        c, s = math.cos(q[2]), math.sin(q[2])
        v = np.array([c * q[3] - s * q[4], s * q[3] + c * q[4]])
        end = np.r_[pose[:2] + self.stop_s * v, pose[2] + self.stop_s * q[5]]
        n = max(1, math.ceil(math.hypot(*(end[:2] - pose[:2])) / 0.05))
        poses = pose + np.linspace(0.0, 1.0, n + 1)[:, None] * (end - pose)
        return traffic.place(shape, poses)

    def _arbitrate(self, poses: np.ndarray, plans: list[tuple[Any, ...]]) -> None:
        """Reserve each boat's next stretch of water, in priority order (:mod:`.traffic`).

        A boat moves only inside a **reservation**: the discs it sweeps from where it is to a
        *segment end*, the pose the moving setpoint reaches ``segment_s`` on toward the boat's
        goal. A reservation is granted when it keeps ``safety_m`` from every other boat's claim
        (its reservation, or where it would stop; free blocks: ``block_margin``), or at least
        does not close a gap already smaller; it is renewed toward the goal before the boat
        reaches its end, and kept while the goal stays put, so a lower-priority boat is never
        cut off mid-stretch and nobody flips between moving and holding. A boat without one
        holds (its claim: where it would stop) and asks the lower-priority boats standing in
        its way to step off its whole leg; a boat asked, or one that has held for ``stuck_s``,
        tries ``evade_m`` moves into open water instead (never while it touches a face: modes
        1, 5, 6). Rewrites ``plans`` in place."""
        c, d = self._data, self.driver
        K = self.K
        shapes = [self._shape(k) for k in range(K)]
        here = [traffic.place(shapes[k], poses[k][None]) for k in range(K)]
        stop = [self._stopping(k, shapes[k], poses[k]) for k in range(K)]
        res, stuck = self._res, self._fleet[:, FleetCol.STUCK]

        def leg(k: int, end: np.ndarray, speed: float) -> np.ndarray:
            return traffic.place(shapes[k], traffic.sweep(poses[k], end, speed, d.turn_rate,
                                                          math.inf))  # fmt: skip

        claims: dict[int, np.ndarray] = {}
        for k in range(K):  # the reservations standing from the last step
            if not np.isnan(res[k, ResCol.GOAL_X]):
                claims[k] = np.concatenate(
                    [stop[k], leg(k, res[k, ResCol.END], res[k, ResCol.SPEED])]
                )
            else:
                claims[k] = stop[k]
        evade: dict[int, list[np.ndarray]] = {}
        free = [j for j in range(self.M) if c.carrier[j] < 0 and c.slot_of[j] < 0]
        blocks = np.array([[c.q[0, K + j], c.q[1, K + j], self.block_r] for j in free])
        self._placed = np.array([[c.q[0, K + j], c.q[1, K + j], self.block_r]
                                 for j in range(self.M) if c.slot_of[j] >= 0])  # fmt: skip
        for i in sorted(range(K), key=self._priority):
            goal, speed, magnet, l_cmd = plans[i]
            if not c.alive[i] or goal is None:
                res[i], stuck[i] = np.nan, 0.0
                claims[i] = stop[i]
                continue
            goal = np.asarray(goal, dtype=np.float64)
            mode = int(self._rows[i, Col.MODE])
            # the free blocks are obstacles too (a nudged depot block may turn its face to the
            # wall), but for the one the boat is picking up
            picking = mode in (Mode.PICKUP_PREP, Mode.PICKUP_APPROACH)
            mine_j = int(self._fleet[i, FleetCol.BLOCK]) if picking else -1
            obstacles = blocks[[j != mine_j for j in free]] if free else blocks
            others = {k: v for k, v in claims.items() if k != i}
            aside = not np.isnan(res[i, ResCol.GOAL_X]) and res[i, ResCol.ASIDE] > 0.5
            if aside:
                res[i, ResCol.ASIDE] += 1.0
                # stepped aside (or gave up on it: a step aside is short): back to work
                back = same_pose(poses[i], res[i, ResCol.GOAL], 0.1, 0.2)
                if back or res[i, ResCol.ASIDE] * d.dt > self.aside_s:
                    res[i, ResCol.TRIP], aside = np.nan, False
                    if mode in _WAITING:  # a new waiting spot, clear of the work
                        goal = self._wait_spot(i, poses[i])
                        self._rows[i, Col.GOAL] = goal
            if aside and mode not in FACE_MODES:
                goal, speed = res[i, ResCol.GOAL].copy(), res[i, ResCol.SPEED]
            kept = not np.isnan(res[i, ResCol.GOAL_X]) and same_pose(res[i, ResCol.GOAL], goal)
            if kept and i in evade and self._standing(i, poses[i]):
                kept = False  # asked to make room while it stands: it steps aside
            if kept:
                end = res[i, ResCol.END]
                left = max(math.hypot(*(end[:2] - poses[i, :2])) / speed,
                           abs(wrap_angle(end[2] - poses[i, 2])) / d.turn_rate)  # fmt: skip
                if left < self.renew_s and not same_pose(end, goal):
                    new = self._segment(poses[i], goal, speed)
                    mine = leg(i, new, speed)
                    if not self._blockers(i, mine, here, others, obstacles):
                        res[i, ResCol.END], end = new, new
                    elif same_pose(end, poses[i], 0.05, 0.05):
                        kept = False  # at the end of its stretch and not renewed: ask again
            if kept:
                if same_pose(end, goal) and not aside:  # the last stretch: the live goal
                    end = res[i, ResCol.END] = res[i, ResCol.GOAL] = goal
                claims[i] = np.concatenate([stop[i], leg(i, end, speed)])
                plans[i] = (end.copy(), speed, magnet, l_cmd)
                stuck[i] = 0.0
                continue
            tries = [(goal, speed, 0.0)]
            if mode not in FACE_MODES:
                if i in evade:
                    wanted = np.concatenate(evade[i])
                    tries = [(g, d.cruise, 1.0) for g in self._evade_goals(i, poses[i], wanted)]
                    if mode in _WAITING:  # or a new waiting spot off the wish
                        spot = self._wait_spot(i, poses[i], wanted)
                        tries.insert(0, (spot, d.cruise, -1.0))
                elif stuck[i] * d.dt > self.stuck_s:
                    by = blocked_by(self._fleet[i], K)
                    tries += self._detours(i, poses[i], goal, by, d.cruise)
                    if by:
                        wanted = np.concatenate([claims[k] for k in by])
                        tries += [(g, d.cruise, 1.0)
                                  for g in self._evade_goals(i, poses[i], wanted)]  # fmt: skip
                    # a way round what blocks it: toward the open middle of the pool
                    base = math.atan2(-poses[i, 1], -poses[i, 0])
                    lim = self.pool_half - self._reach(i) - 0.05
                    for turn in (0.0, 0.25, -0.25, 0.5, -0.5):
                        a = base + turn * math.pi
                        way = poses[i, :2] + 2.0 * self.evade_m * np.array(
                            [math.cos(a), math.sin(a)]
                        )
                        if (np.abs(way) <= lim).all():  # never toward the wall
                            tries.append((np.r_[way, poses[i, 2]], d.cruise, 1.0))
            blockers: list[int] = []
            for g, v, side in tries:
                end = self._segment(poses[i], g, v)
                mine = leg(i, end, v)
                found = self._blockers(i, mine, here, others, obstacles)
                if not found:
                    if same_pose(end, g):
                        end = g
                    if side < 0:  # its new waiting spot
                        self._rows[i, Col.GOAL], side = g, 0.0
                    res[i, ResCol.GOAL], res[i, ResCol.END] = g, end
                    res[i, ResCol.SPEED], res[i, ResCol.ASIDE] = v, side
                    res[i, ResCol.HOLD] = np.nan
                    claims[i] = np.concatenate([stop[i], mine])
                    plans[i] = (end.copy(), v, magnet, l_cmd)
                    stuck[i] = 0.0
                    break
                blockers = blockers or found
            else:  # nothing granted: hold where it is
                res[i, ResCol.TRIP] = np.nan
                if np.isnan(res[i, ResCol.HOLD_X]):
                    res[i, ResCol.HOLD] = poses[i]  # the latched holding pose
                stuck[i] += 1.0
                set_blocked_by(self._fleet[i], blockers)
                claims[i] = stop[i]
                plans[i] = (res[i, ResCol.HOLD].copy(), d.cruise, magnet, l_cmd)
                # the lower-priority boats standing in the way step off the whole leg
                movers = [k for k in blockers if k >= 0 and self._standing(k, poses[k])
                          and self._priority(k) > self._priority(i)]  # fmt: skip
                if movers:
                    whole = leg(i, goal, speed)
                    for k in movers:
                        evade.setdefault(k, []).append(whole)

    def _standing(self, k: int, pose: np.ndarray) -> bool:
        """Boat ``k`` is not on its way anywhere: no reservation, or one that ends where it
        is (waiting, parked)."""
        res = self._res[k]
        return bool(np.isnan(res[ResCol.GOAL_X]) or same_pose(res[ResCol.END], pose, 0.1, 0.3))

    def _segment(self, pose: np.ndarray, goal: np.ndarray, speed: float) -> np.ndarray:
        """The pose the moving setpoint reaches ``segment_s`` on from ``pose`` toward
        ``goal``."""
        return traffic.sweep(pose, goal, speed, self.driver.turn_rate, self.segment_s)[-1]
