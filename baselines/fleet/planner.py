"""A multi-boat planner baseline over ``construction_v0``: Algorithm 1 for every boat of a fleet,
with block assignment, turn-ordered access to the depot and the structure, and reserved water.

:class:`FleetPlanner` is a policy over the PettingZoo parallel env: a dict of observations in, a
dict of actions out (``act`` and SB3-style ``predict``). Each control step it

1. **assigns** blocks to boats: at an episode's start the Hungarian assignment
   (``scipy.optimize.linear_sum_assignment``) of the first ``max_working`` boats to free blocks
   by the distance to each block's pickup preparation pose; a boat that has placed its block
   claims the nearest block nobody has (greedy), while fewer than ``max_working`` boats have
   one. Claims are numbered (the boat's *turn*): turn ``k`` delivers to the ``k``-th slot of
   the structure (row by row); boats without a block park clear of the work;
2. **sequences** the boats: a boat goes for its block when it has the lowest turn of those
   waiting and no boat is going for a block within ``1.5 m`` of it; it goes to its slot once
   every slot before it is filled, waiting at a spot diagonally off the slot's preparation pose
   until then; after release it backs off and leaves the structure's head along the row;
3. keeps the boats apart by **reserving water** (:meth:`_arbitrate`, :mod:`.traffic`): a boat
   moves only within the discs it will sweep over the next seconds toward its goal, granted in
   priority order (boats at the structure, then carrying, then picking up, then waiting) when
   they keep ``safety_m`` from every other boat's claim; a boat not granted holds and asks the
   boats standing in its way to step aside (to a new waiting spot, or ``0.5-1 m`` into open
   water); and
4. runs **Algorithm 1** for its block and slot: the mode machine of :mod:`baselines.algorithm1`
   (the one :class:`~baselines.planners.BridgePlanner` runs: pickup preparation, approach with
   the magnet on, back off, turn, assembly preparation, approach, release, back off), with the
   fleet's modes around it (:class:`~.modes.FleetDriver`, :class:`~.state.FleetMode`), through the
   planners' moving setpoint and low level controller (:mod:`baselines.setpoint`,
   :class:`~baselines.setpoint.Controller`: the body-frame PID of :mod:`.pid`, or the NMPC):
   the K boats are the K rows of one planner batch.

Unlike :class:`~baselines.planners.BridgePlanner`, which estimates the boat's pose from its
observation, the fleet planner reads the **true state** of the boats and blocks from the
controller observation of ``construction_v0`` (``obs_mode="controller"``: every body's ``q``,
the expansions, who is alive, who carries which block, the filled slots, the clocks;
:class:`~.data.FleetData`): a construction observation describes the *nearest* free block,
not the one assigned to the boat. The static rest (slots, block and docking geometry, lever
arm, pool, hull radius) is the env's ``boat_spec``. Velocities, ``l``, carrying and docked of
the driver come from each agent's task observation.

Memory, ``state (K, 16 + W)``: per boat the fleet's columns (:class:`~.state.FleetCol`: its
block, turn, finish order, reservation, steps held, the boats that blocked it), then the
driver's row (:class:`~baselines.setpoint.Col`; ``W`` columns).

Measured (``docs/design/multiagent.md``): with the default ``max_working=2`` 1, 2 and 4 boats
build the 6-block bridge and the 2 x 3 platform on every one of 20 seeds without a boat-boat
contact; more boats at work at once deadlock on some seeds in the 6 m pool.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from transboat_gym.validation import check_positive_int

from ..algorithm1 import Mode
from ..setpoint import Col, Controller, wrap_angle
from .data import FleetData, fleet_data
from .modes import FleetDriver
from .right_of_way import RightOfWay
from .state import RANK, FleetCol, FleetMode

__all__ = ["FleetPlanner"]

_OPTIONS = (
    "cruise_speed_mps", "approach_speed_mps", "turn_rate_rps", "safety_m", "max_working",
)  # fmt: skip


class FleetPlanner(RightOfWay):
    """Algorithm 1 for a fleet on ``construction_v0`` (see the module's docstring).

    Args:
        env: a ``construction_v0`` parallel env (``construction_v0.parallel_env(...)``).
        controller: ``"pid"`` (the default) or ``"nmpc"`` (:class:`~.planners.Controller`).
        cruise_speed_mps, approach_speed_mps, turn_rate_rps: the setpoint's speeds (0.3 m/s,
            0.05 m/s, 0.5 rad/s), as :class:`~.planners.BridgePlanner`'s.
        safety_m: the gap kept between the water two boats claim [m] (0.15; a carried block
            counted in).
        max_working: boats at work at once (2; at most ``K``); the others park clear of the
            work.

    Both read the env's controller observations (``obs_mode="controller"``).
    ``act(observations)`` keeps the memory in the object (reset on ``env.reset``: call
    :meth:`reset`, or it is reset when the observations hold every agent at ``t = 0``);
    ``predict(observation_dict, state, episode_start)`` takes and returns it explicitly.
    """

    #: the env's observation this planner reads (the benchmark makes the env with it)
    obs_mode = "controller"

    def __init__(self, env: Any, controller: Any = "pid", **options: Any) -> None:
        from transboat_gym.envs.spec import BoatSpec

        spec = getattr(getattr(env, "unwrapped", None), "boat_spec", None)
        if not isinstance(spec, BoatSpec) or spec.task != "construction":
            raise ValueError(
                "FleetPlanner drives a construction_v0 parallel env "
                f"(construction_v0.parallel_env(...)), got {type(env).__name__}"
            )
        if controller is None:
            controller = Controller.PID
        try:
            controller = Controller(controller)
        except ValueError:
            raise ValueError(
                f"unknown controller {controller!r}; valid ones are: "
                f"{', '.join(c.value for c in Controller)}"
            ) from None
        own = {k: options.pop(k) for k in ("safety_m", "max_working") if k in options}
        unknown = set(options) - set(_OPTIONS)
        if unknown:
            raise ValueError(
                f"unknown FleetPlanner option(s) {sorted(unknown)}; valid ones: {list(_OPTIONS)}"
            )
        geometry = spec.geometry
        self.env = env  # for act() on an env in the task observation mode only
        self.spec = spec
        self.agents = list(env.possible_agents)
        self.K, self.M = int(geometry["n_boats"]), int(geometry["n_blocks"])
        self.safety = float(own.get("safety_m", 0.15))
        working = own.get("max_working", 2)
        if not (0.0 < self.safety <= 1.0):
            raise ValueError(f"safety_m must lie in (0, 1] m, got {self.safety}")
        self.max_working = min(check_positive_int(working, "max_working"), self.K)
        docking, block = geometry["docking"], geometry["block"]
        self.n_obs = spec.n_obs
        self.slots = np.array(geometry["slots"])
        self.hull_r0 = float(geometry["hull_radius0_m"])
        self.arm0 = float(spec.lever_arm0_m + docking.interface_offset_m)
        self.prep = float(docking.prep_distance_m)
        self.half_w = float(block.width_m / 2)
        self.block_r = 0.5 * math.hypot(block.length_m, block.width_m)
        self.pool_half = float(geometry["pool_half_size_m"])
        self.driver = FleetDriver(self, spec, controller, **options)
        self.controller = self.driver.controller
        self.horizon_s, self.evade_m, self.block_margin = 3.0, 0.5, 0.05
        self.depot_exit_m, self.depot_wait_m, self.depot_gap = 0.5, 1.0, 1.5
        self.head_wait_m, self.exit_m = (0.8, 1.0), 0.6
        self.stop_s, self.stuck_s, self.wait_clearance = 1.0, 5.0, 0.2
        self.structure_keep_m = 0.5
        self.segment_s, self.renew_s, self.aside_s = 3.0, 1.5, 6.0
        self.state_width = FleetCol.WIDTH + self.driver.state_width
        self._state: np.ndarray | None = None
        self._grants: dict[str, int] = {}

    # ------------------------------------------------------------------ memory
    def initial_state(self) -> np.ndarray:
        s = np.zeros((self.K, self.state_width))
        s[:, FleetCol.BLOCK], s[:, FleetCol.TURN], s[:, FleetCol.DONE] = -1.0, -1.0, -1.0
        s[:, FleetCol.RES], s[:, FleetCol.STUCK], s[:, FleetCol.STUCK_BY] = np.nan, 0.0, 0.0
        return s

    def reset(self) -> None:
        """Forget the episode (``act``'s memory)."""
        self._state = None

    # ------------------------------------------------------------------ geometry
    def _pick_goal(self, j: int, l: float, back_m: float) -> np.ndarray:
        """The boat's pose ``back_m`` off block ``j``'s docking face (its true pose)."""
        q = self._data.q
        b = self.K + j
        psi = float(q[2, b])
        n = np.array([-math.sin(psi), math.cos(psi)])
        face = q[:2, b] + self.half_w * n
        return np.r_[face + (l + self.arm0 + back_m) * n, wrap_angle(psi - math.pi / 2)]

    def _slot_goal(self, s: int, l: float, beyond_m: float) -> np.ndarray:
        """The boat's pose that puts its block ``beyond_m`` past slot ``s`` along the row (as
        :meth:`BridgePlanner._slot_goal`)."""
        slot = self.slots[s]
        psi = float(wrap_angle(slot[2] - math.pi / 2))
        d = l + self.arm0 + self.half_w
        bx = slot[0] + beyond_m * math.cos(slot[2])
        by = slot[1] + beyond_m * math.sin(slot[2])
        return np.r_[bx - d * math.cos(psi), by - d * math.sin(psi), psi]

    def _head_wait(self, i: int, s: int, l: float) -> np.ndarray:
        """Where a boat waits for slot ``s``: ``head_wait_m`` (along the row, back from the
        structure) off the slot's preparation pose, diagonally clear of the boat at the slot
        before, inside the pool."""
        along, back = self.head_wait_m
        goal = self._slot_goal(s, l, self.prep + along)
        goal[:2] -= back * np.array([math.cos(goal[2]), math.sin(goal[2])])
        lim = self.pool_half - float(self._data.radius[i]) - 0.1
        goal[:2] = np.clip(goal[:2], -lim, lim)
        return goal

    def _reach(self, i: int) -> float:
        """Boat ``i``'s extent from its centre: the hull disc, or the far edge of its block."""
        r = float(self._data.radius[i])
        if self._data.carried[i] >= 0:
            r = max(r, float(self._data.l[i]) + self.arm0 + 2 * self.half_w)
        return r

    # ------------------------------------------------------------------ fleet logic
    def _assign(self, fleet: np.ndarray) -> None:
        """The Hungarian assignment of boats to free blocks at the episode's start."""
        from scipy.optimize import linear_sum_assignment

        c = self._data
        free = [j for j in range(self.M) if c.carrier[j] < 0 and c.slot_of[j] < 0]
        if not free:
            return
        cost = np.zeros((self.K, len(free)))
        for i in range(self.K):
            for k, j in enumerate(free):
                g = self._pick_goal(j, float(c.l[i]), self.prep)
                cost[i, k] = math.hypot(*(g[:2] - c.q[:2, i]))
        rows, cols = linear_sum_assignment(cost)
        order = np.argsort(cost[rows, cols], kind="stable")
        for turn, m in enumerate(order[: self.max_working]):
            fleet[rows[m], FleetCol.BLOCK] = free[cols[m]]
            fleet[rows[m], FleetCol.TURN] = turn

    def _claim(self, i: int, fleet: np.ndarray) -> bool:
        """Boat ``i`` takes the nearest free block nobody has claimed (greedy); False: none."""
        c = self._data
        taken = {int(b) for b in fleet[:, FleetCol.BLOCK] if b >= 0}
        if len(taken) >= self.max_working:  # enough boats at work: it stays parked
            return False
        best, bj = math.inf, -1
        for j in range(self.M):
            if j in taken or c.carrier[j] >= 0 or c.slot_of[j] >= 0:
                continue
            g = self._pick_goal(j, float(c.l[i]), self.prep)
            d = math.hypot(*(g[:2] - c.q[:2, i]))
            if d < best:
                best, bj = d, j
        if bj < 0:
            return False
        fleet[i, FleetCol.BLOCK] = bj
        fleet[i, FleetCol.TURN] = fleet[:, FleetCol.TURN].max() + 1
        return True

    def _slot_for(self, turn: int) -> int:
        return min(max(turn, 0), self.M - 1)

    def _head_ready(self, i: int) -> bool:
        """Every slot before boat ``i``'s is filled (the row grows from its anchored end)."""
        s = self._slot_for(int(self._fleet[i, FleetCol.TURN]))
        return all(self._data.filled[t] >= 0 for t in range(s))

    def _depot_next(self, i: int) -> bool:
        """Boat ``i`` has the lowest turn of the boats waiting for the depot, and no boat is
        going for a block within ``depot_gap`` of its own."""
        fleet, rows, c = self._fleet, self._rows, self._data
        mine = fleet[i, FleetCol.TURN]
        here = c.q[:2, self.K + int(fleet[i, FleetCol.BLOCK])]
        for k in range(self.K):
            if k == i:
                continue
            mode = int(rows[k, Col.MODE])
            if mode == FleetMode.WAIT_DEPOT and 0 <= fleet[k, FleetCol.TURN] < mine:
                return False
            if (
                mode in (Mode.PICKUP_PREP, Mode.PICKUP_APPROACH) and fleet[k, FleetCol.BLOCK] >= 0
            ):  # going for a block near its own
                there = c.q[:2, self.K + int(fleet[k, FleetCol.BLOCK])]
                if math.hypot(*(here - there)) < self.depot_gap:
                    return False
        return True

    def _priority(self, k: int) -> tuple[int, int, int]:
        """Lower is first: boats at the structure, then carrying, then picking up, then
        waiting for the depot, then without work; by turn within each."""
        mode = int(self._rows[k, Col.MODE])
        turn = int(self._fleet[k, FleetCol.TURN])
        if self._fleet[k, FleetCol.BLOCK] < 0 or mode == FleetMode.PARKED or turn < 0:
            return (4, 0, k)
        rank = RANK.get(mode, 3)
        return (rank, turn, k)

    # ------------------------------------------------------------------ policy
    def _obs_matrix(self, observations: dict[str, Any]) -> tuple[np.ndarray, FleetData]:
        """The planner batch's observation rows (task observation, live, boat index) and the
        fleet's state from a dict of controller observations."""
        if not isinstance(observations, dict):
            raise ValueError(
                f"observations must be a dict agent -> observation, got "
                f"{type(observations).__name__}"
            )
        unknown = set(observations) - set(self.agents)
        if unknown:
            raise ValueError(f"unknown agents {sorted(unknown)}; the env's: {self.agents}")
        if not observations:
            raise ValueError("observations must hold at least one agent's observation")
        data: FleetData | None = None
        obs = np.zeros((self.K, self.n_obs + 2))
        for a, o in observations.items():
            if not isinstance(o, dict) or "task" not in o:
                raise ValueError(
                    f"observation of {a} must be construction_v0's controller observation (a "
                    "dict with 'task' and the fleet's state: obs_mode='controller'), got "
                    f"{type(o).__name__}"
                )
            arr = np.asarray(o["task"], dtype=np.float64)
            if arr.shape != (self.n_obs,) or not np.isfinite(arr).all():
                raise ValueError(
                    f"observation of {a} must be {self.n_obs} finite numbers, got shape {arr.shape}"
                )
            if data is None:  # every agent's holds the same fleet state
                data = fleet_data(o, self.K, self.M, self.hull_r0)
            obs[self.agents.index(a), : self.n_obs] = arr
        assert data is not None
        for a in observations:  # an agent that just ended (or is not in the dict): no action
            i = self.agents.index(a)
            obs[i, -2] = float(data.alive[i])
        obs[:, -1] = np.arange(self.K)
        return obs, data

    def predict(
        self,
        observation: dict[str, Any],
        state: np.ndarray | None = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[dict[str, np.ndarray], np.ndarray]:
        """SB3's ``predict`` over the fleet: ``({agent: action}, state)`` for the live agents
        of ``observation`` (a dict agent -> controller observation, ``obs_mode="controller"``);
        ``state`` as the last call returned (``None``: the start of an episode);
        ``episode_start`` True resets it. A function of its arguments."""
        del deterministic
        obs, self._data = self._obs_matrix(observation)
        if state is None or bool(np.any(episode_start)):
            state = self.initial_state()
        state = np.array(state, dtype=np.float64)
        if state.shape != (self.K, self.state_width):
            raise ValueError(
                f"state must have shape ({self.K}, {self.state_width}), got {state.shape}"
            )
        fleet = state[:, : FleetCol.WIDTH]
        if (fleet[:, FleetCol.TURN] < 0).all():
            self._assign(fleet)
        rows = state[:, FleetCol.WIDTH :]
        self._fleet, self._rows, self._res = fleet, rows, fleet[:, FleetCol.RES]
        for i in np.flatnonzero(~self._data.alive & (fleet[:, FleetCol.BLOCK] >= 0)):
            turn = fleet[
                i, FleetCol.TURN
            ]  # a boat lost at the wall: its slot goes to the next turn
            if self._data.filled[self._slot_for(int(turn))] < 0:
                fleet[i, FleetCol.BLOCK] = fleet[i, FleetCol.TURN] = -1.0
                fleet[fleet[:, FleetCol.TURN] > turn, FleetCol.TURN] -= 1.0
        for i in np.flatnonzero(rows[:, Col.READY] == 0.0):  # a fresh row waits for the depot
            p = np.array(self.driver.pose(obs[i], rows[i]))
            rows[i, Col.READY], rows[i, Col.PSI] = 1.0, p[2]
            self.driver.enter(rows[i], FleetMode.WAIT_DEPOT, p, self._wait_spot(i, p))
        poses = np.zeros((self.K, 3))
        plans: list[tuple[Any, ...]] = []
        for i in range(self.K):  # every boat's mode step first, then the right of way
            poses[i] = self.driver.pose(obs[i], rows[i])
            rows[i, Col.PSI] = poses[i, 2]
            plans.append(self.driver.mode_step(i, obs[i], rows[i], poses[i]))
        self._arbitrate(poses, plans)
        self._plans = plans
        actions, rows = self.driver.act(obs, rows)
        state[:, FleetCol.WIDTH :] = rows
        actions = np.clip(actions, -1.0, 1.0).astype(np.float32)
        alive = self._data.alive
        out = {a: actions[i] for a in observation if alive[i := self.agents.index(a)]}
        return out, state

    def act(self, observations: dict[str, Any]) -> dict[str, np.ndarray]:
        """``{agent: action}`` for the live agents, from the env's controller observations;
        the memory is kept here (a new episode: :meth:`reset`, or observations of every agent
        at ``t = 0``)."""
        if isinstance(observations, dict) and observations:
            first = next(iter(observations.values()))
            t = np.asarray(first.get("time_s", 1.0) if isinstance(first, dict) else 1.0)
            if self._state is not None and len(observations) == self.K and not np.any(t):
                self._state = None
        actions, self._state = self.predict(observations, self._state)
        return actions

    def __repr__(self) -> str:
        return f"FleetPlanner(K={self.K}, M={self.M}, controller={self.controller.value!r})"
