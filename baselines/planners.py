"""Task planners: the paper's docking sequence (Section V-C) and bridge building (Algorithm 1) as
SB3-style policies over ``TransBoat/Docking-v0`` and ``TransBoat/Bridge-v0``.

A planner is a small state machine over a low-level pose controller. Each control step it

1. estimates the boat's pose ``[x, y, psi]`` from the observation alone (the task's body-frame
   target and heading error, plus the task's fixed geometry read from the env at construction);
2. picks, by its mode, a goal pose, a speed, the magnet and (free form) the expansion;
3. moves its **setpoint** toward the goal at that speed (a rate-limited, leashed reference:
   the moving setpoint), and
4. drives the boat to the setpoint with the low-level controller (:class:`Controller`):

   * ``"nmpc"`` (the default): the paper's NMPC (:class:`~.nmpc.target.TargetNMPC`, the same
     transcription and solver as :class:`~.nmpc.NMPC`) toward the setpoint run forward over the
     horizon at its speed toward the goal (:func:`~.nmpc.target.setpoint_window`), from the
     estimated pose and the observed velocities, warm-started from the env's last solution;
   * ``"pid"``: the three body-frame PIDs of :mod:`.pid` (Table III's gains at the observed
     ``l``, allocation through ``E(L)^+``, the same :func:`~baselines.pid.pid_law`), the
     setpoint's velocity as the rate reference; the integral runs only while the setpoint rests
     at its goal (conditional integration).

Memory, one row per env in ``state (N, 14)`` (:data:`STATE_COLUMNS`): the mode, the setpoint,
the integrals, steps in the mode, the heading estimate, a goal latched at a mode's entry; with
the NMPC each row goes on with a flag (the row holds a warm start) and that env's warm start
``[w, lam_g]`` (:attr:`_Planner.state_width` columns in all). Rows where ``episode_start`` is
True start afresh (zeros: no warm start).
"""

from __future__ import annotations

import enum
import math
from typing import Any

import numpy as np

from transboat_gym.envs.spec import BoatSpec

from .pid import pid_law, table_gains
from .policy import (
    BatchController,
    actions_to_forces,
    check_options,
    controller_spec,
    forces_to_actions,
)

__all__ = ["STATE_COLUMNS", "BridgePlanner", "Controller", "DockingPlanner"]

#: Columns of a planner's ``state``.
STATE_COLUMNS: tuple[str, ...] = (
    "mode", "sp_x", "sp_y", "sp_psi", "int_x", "int_y", "int_psi", "timer", "psi_est", "ready",
    "goal_x", "goal_y", "goal_psi", "attempts",
)  # fmt: skip
_MODE, _SP, _INT, _TIMER, _PSI, _READY, _GOAL, _ATT = 0, slice(1, 4), slice(4, 7), 7, 8, 9, 10, 13
_LEAD_M, _LEAD_RAD = 0.1, 0.3  # the setpoint stays this close to the boat (no saturating jumps)
# the NMPC's integral action: target shift = integral / _MPC_TI [s], the integral clamped so the
# shift stays within (0.1 m, 0.1 m, 0.2 rad)
_MPC_TI = 2.0
_MPC_INT_MAX = np.array([0.2, 0.2, 0.4])


class Controller(str, enum.Enum):
    """The low-level controller a planner drives its setpoint with."""

    NMPC = "nmpc"
    PID = "pid"


def _wrap(a: Any) -> Any:
    return np.arctan2(np.sin(a), np.cos(a))


def _rot(psi: float, x: float, y: float) -> tuple[float, float]:
    c, s = math.cos(psi), math.sin(psi)
    return c * x - s * y, s * x + c * y


class _Planner(BatchController):
    """Pose estimate -> mode -> goal -> moving setpoint -> NMPC or body-frame PID.

    ``env`` is the env (its ``boat_spec`` is read) or, for a planner inside another planner,
    the :class:`~transboat_gym.envs.spec.BoatSpec` itself."""

    task: str
    task_name: str
    _OPTIONS: tuple[str, ...] = ("cruise_speed_mps", "approach_speed_mps", "turn_rate_rps")

    def __init__(self, env: Any, controller: Any = None, **options: Any) -> None:
        name = type(self).__name__
        check_options(options, self._OPTIONS, name)
        try:
            self.controller = Controller(Controller.NMPC if controller is None else controller)
        except ValueError:
            raise ValueError(
                f"unknown controller {controller!r}; valid ones are: "
                f"{', '.join(c.value for c in Controller)}"
            ) from None
        if isinstance(env, BoatSpec):
            spec = env
        else:
            try:
                spec, _ = controller_spec(env, self.task, name)
            except ValueError as exc:
                raise ValueError(f"{name} plans the {self.task_name} task: {exc}") from None
        self.spec = spec
        self.params = spec.params
        self.dt = float(spec.dt)
        self.free = bool(spec.form.free)
        self.f_pos = np.array(spec.f_pos, dtype=np.float64)
        self.f_neg = np.array(spec.f_neg, dtype=np.float64)
        self.n_act = spec.n_act
        self.n_obs = spec.n_obs
        self.L0 = float(spec.lever_arm0_m)
        self.cruise = float(options.get("cruise_speed_mps", 0.3))
        self.approach = float(options.get("approach_speed_mps", 0.05))
        self.turn_rate = float(options.get("turn_rate_rps", 0.5))
        for key, v in (("cruise", self.cruise), ("approach", self.approach)):
            if not (0.0 < v <= 1.0):
                raise ValueError(f"{key}_speed_mps must lie in (0, 1] m/s, got {v}")
        if not (0.0 < self.turn_rate <= 3.0):
            raise ValueError(f"turn_rate_rps must lie in (0, 3] rad/s, got {self.turn_rate}")
        self.mpc = None
        self.state_width = len(STATE_COLUMNS)
        if self.controller is Controller.NMPC:
            from .nmpc.target import TargetNMPC
            from .nmpc.transcription import PAPER_WEIGHTS, Weights

            # the paper's weights but H = 1 (not 0.01): with its near-deadbeat input weight the
            # NMPC chases every wave bang-bang and, in turbulent water, takes the wave-driven
            # recoil near the face for bounces (measured: 2/5 expanded seeds dock; 5/5 with H = 1)
            w = Weights(PAPER_WEIGHTS.Q, (1.0,) * 4, PAPER_WEIGHTS.Q_N, PAPER_WEIGHTS.R)
            self.mpc = TargetNMPC(self.params, self.f_pos, self.f_neg, self.dt, weights=w)
            self.state_width += 1 + self.mpc.memory_size
        self.last_solutions: list[Any] = []  # the NMPC's diagnostics of the last call, not memory

    # ------------------------------------------------------------------ memory
    def initial_state(self, n: int) -> np.ndarray:
        return np.zeros((n, self.state_width))

    def reset_state(self, state: np.ndarray, mask: np.ndarray) -> np.ndarray:
        state = np.array(state, dtype=np.float64)
        state[mask] = 0.0
        return state

    # ------------------------------------------------------------------ hooks
    def pose(self, o: np.ndarray, row: np.ndarray) -> tuple[float, float, float]:
        """The boat's pose ``[x, y, psi]`` from observation ``o`` (and its memory ``row``)."""
        raise NotImplementedError

    def plan(self, o: np.ndarray, row: np.ndarray, p: np.ndarray) -> tuple[Any, ...]:
        """Advance ``row``'s mode in place; return ``(goal (3,), speed [m/s], magnet, l_cmd)``
        (``goal`` ``None`` to hold still with no thrust)."""
        raise NotImplementedError

    # ------------------------------------------------------------------ shared steps
    def enter(self, row: np.ndarray, mode: int, p: np.ndarray, goal: Any = None) -> None:
        """Switch ``row`` to ``mode``: the setpoint restarts at the pose ``p``, the integral at
        0, the timer at 0; ``goal`` is latched for modes that need one."""
        row[_MODE], row[_TIMER] = mode, 0.0
        row[_SP], row[_INT] = p, 0.0
        if goal is not None:
            row[_GOAL : _GOAL + 3] = goal

    @staticmethod
    def reached(row: np.ndarray, p: np.ndarray, goal: np.ndarray, o_nu: np.ndarray,
                tol_m: float = 0.04, tol_rad: float = 0.08) -> bool:  # fmt: skip
        """The setpoint rests at ``goal`` and the boat is there, nearly still."""
        at = np.allclose(row[_SP], goal, atol=1e-9)
        close = math.hypot(*(goal[:2] - p[:2])) < tol_m and abs(_wrap(goal[2] - p[2])) < tol_rad
        return bool(at and close and math.hypot(o_nu[0], o_nu[1]) < 0.05 and abs(o_nu[2]) < 0.1)

    def expansion_action(self, l_cmd: np.ndarray) -> np.ndarray:
        lo, hi = self.params.l_min_m, self.params.l_max_m
        return 2.0 * (np.clip(l_cmd, lo, hi) - lo) / (hi - lo) - 1.0

    def act(self, obs: np.ndarray, state: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        state = np.array(state, dtype=np.float64)
        if state.shape != (obs.shape[0], self.state_width):
            raise ValueError(
                f"{type(self).__name__} state must have shape ({obs.shape[0]}, "
                f"{self.state_width}), got {state.shape}"
            )
        n = obs.shape[0]
        nu, l = obs[:, self.i_nu], obs[:, self.i_l]
        e, e_dot = np.zeros((n, 3)), np.zeros((n, 3))
        hold, idle = np.zeros(n, dtype=bool), np.zeros(n, dtype=bool)
        magnet, l_cmd = np.zeros(n, dtype=bool), l.copy()
        f_mpc = np.zeros((n, 4))
        self.last_solutions = []
        for i in range(n):
            row = state[i]
            p = np.array(self.pose(obs[i], row))
            row[_PSI] = p[2]
            if row[_READY] == 0.0:  # first step of an episode: the setpoint starts at the boat
                row[_READY] = 1.0
                self.enter(row, 0, p)
            goal, speed, magnet[i], l_cmd[i] = self.plan(obs[i], row, p)
            row[_TIMER] += 1.0
            if goal is None:
                idle[i] = True
                if self.mpc is not None:
                    row[len(STATE_COLUMNS)] = 0.0  # no thrust: the plan is stale
                continue
            goal = np.asarray(goal, dtype=np.float64)
            sp = row[_SP].copy()
            step = goal[:2] - sp[:2]
            dist = math.hypot(*step)
            if dist > speed * self.dt:
                step *= speed * self.dt / dist
            new = sp[:2] + step
            lead = new - p[:2]
            if math.hypot(*lead) > _LEAD_M:  # leashed: the boat is not dragged by a far setpoint
                new = p[:2] + lead * _LEAD_M / math.hypot(*lead)
            dpsi = float(np.clip(_wrap(goal[2] - sp[2]), -self.turn_rate * self.dt,
                                 self.turn_rate * self.dt))  # fmt: skip
            new_psi = sp[2] + dpsi
            new_psi = p[2] + float(np.clip(_wrap(new_psi - p[2]), -_LEAD_RAD, _LEAD_RAD))
            vel = np.r_[(new - sp[:2]) / self.dt, _wrap(new_psi - sp[2]) / self.dt]
            if math.hypot(*(goal[:2] - new)) < 1e-9 and abs(_wrap(goal[2] - new_psi)) < 1e-9:
                new, new_psi, hold[i] = goal[:2], goal[2], True
            row[_SP] = (*new, new_psi)
            c, s = math.cos(p[2]), math.sin(p[2])
            dx, dy = new[0] - p[0], new[1] - p[1]
            e[i] = (c * dx + s * dy, -s * dx + c * dy, _wrap(new_psi - p[2]))
            vb = (c * vel[0] + s * vel[1], -s * vel[0] + c * vel[1])
            e_dot[i] = (vb[0] - nu[i, 0], vb[1] - nu[i, 1], vel[2] - nu[i, 2])
            if self.mpc is not None:
                f_mpc[i] = self.regulate(obs[i], row, p, nu[i], goal, speed, hold[i])
        if self.mpc is not None:
            f = np.where(idle[:, None], 0.0, f_mpc)
            return self.actions(f, magnet, l_cmd), state
        k = table_gains(l, "standard", self.params.l_min_m, self.params.l_max_m)
        f, integral = pid_law(
            e, e_dot, state[:, _INT], k, self.params.lever_arm(l), self.dt, self.f_pos,
            self.f_neg, integrate=hold,
        )  # fmt: skip
        f[idle] = 0.0
        state[:, _INT] = np.where(idle[:, None], 0.0, integral)
        return self.actions(f, magnet, l_cmd), state

    def regulate(self, o: np.ndarray, row: np.ndarray, p: np.ndarray, nu: np.ndarray,
                 goal: np.ndarray, speed: float, hold: bool) -> np.ndarray:  # fmt: skip
        """The NMPC's thrust ``(4,)`` [N] toward the setpoint ``row[_SP]`` run forward to
        ``goal``; ``row``'s warm start and integral are advanced in place.

        The NMPC's model has no current or waves, so alone it settles off the goal by their
        mean force; like the PID's, an integral of the world-frame pose error, run only while
        the setpoint rests at its goal, shifts the target against that offset (``_MPC_TI``)."""
        from .nmpc.target import setpoint_window

        assert self.mpc is not None
        k = len(STATE_COLUMNS)
        if hold:
            err = np.r_[row[_SP][:2] - p[:2], _wrap(row[_SP][2] - p[2])]
            row[_INT] = np.clip(row[_INT] + err * self.dt, -_MPC_INT_MAX, _MPC_INT_MAX)
        sp = row[_SP] + row[_INT] / _MPC_TI
        goal = np.asarray(goal) + row[_INT] / _MPC_TI
        target = setpoint_window(sp, goal, speed, self.turn_rate, self.dt, self.mpc.horizon)
        u_prev = actions_to_forces(o[self.n_obs - self.n_act : self.n_obs - self.n_act + 4],
                                   self.f_pos, self.f_neg)  # fmt: skip
        warm = row[k + 1 :] if row[k] > 0.5 else None
        q0 = np.r_[p, nu]
        f, memory, sol = self.mpc.solve(q0, target, u_prev, float(o[self.i_l]), warm)
        self.last_solutions.append(sol)
        row[k], row[k + 1 :] = 1.0, memory
        return f

    def actions(self, f: np.ndarray, magnet: np.ndarray, l_cmd: np.ndarray) -> np.ndarray:
        """The env's actions from thrust ``f (N, 4)`` [N], the magnet and the expansion."""
        out = np.zeros((f.shape[0], self.n_act))
        out[:, :4] = forces_to_actions(f, self.f_pos, self.f_neg)
        if self.free:
            out[:, 4] = self.expansion_action(l_cmd)
        out[:, -1] = np.where(magnet, 1.0, -1.0)
        return out


class DockingPlanner(_Planner):
    """The paper's docking sequence R0 -> R1 -> R2 on ``TransBoat/Docking-v0``.

    Modes: 0 to R1 (cruise speed, magnet off; in the free form the boat expands on the way and
    waits at R1 until expanded: the paper docks expanded); 1 final approach to R2 (magnet on, at
    ``approach_speed_mps``, aimed 3 cm into the face so contact is made at that speed inside the
    capture envelope); 2 back off to R1 after a bounce (the interface moving away from the face
    within 8 cm of it) or 40 s without capture, then approach again at half the last speed
    (down to 2 cm/s); 3 docked (hold, magnet on).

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
        self.psi_dock = float(_wrap(d.dock_heading_rad + math.pi))
        self.arm0 = self.L0 + d.interface_offset_m
        self.prep = d.prep_distance_m

    def waypoint(self, l: float, k: int, push_m: float = 0.0) -> np.ndarray:
        """R1 (``k = 0``) or R2 (``k = 1``) at expansion ``l`` [m], ``push_m`` into the face."""
        dist = l + self.arm0 + (self.prep if k == 0 else 0.0) - push_m
        return np.r_[self.face + dist * self.normal, self.psi_dock]

    def pose(self, o: np.ndarray, row: np.ndarray) -> tuple[float, float, float]:
        ix = self.ix
        psi = float(_wrap(self.psi_dock + math.atan2(o[ix["sin_yaw"]], o[ix["cos_yaw"]])))
        k = 0 if o[ix["phase0"]] > 0.5 else 1
        ref = self.waypoint(float(o[ix["l"]]), k)
        dx, dy = _rot(psi, o[ix["target_x"]], o[ix["target_y"]])
        return ref[0] - dx, ref[1] - dy, psi

    def plan(self, o: np.ndarray, row: np.ndarray, p: np.ndarray) -> tuple[Any, ...]:
        ix, l = self.ix, float(o[self.ix["l"]])
        l_max = self.params.l_max_m if self.free else l
        mode = int(row[_MODE])
        nu = o[self.i_nu]
        if o[ix["phase2"]] > 0.5:
            if mode != 3:
                self.enter(row, 3, p)
            return None, 0.0, True, l_max
        if mode == 0:
            r1 = self.waypoint(l, 0)
            if self.reached(row, p, r1, nu, 0.05, 0.1) and l >= l_max - 1e-3:
                self.enter(row, 1, p)
                return self.plan(o, row, p)
            return r1, self.cruise, False, l_max
        if mode == 1:
            bounced = o[ix["closing"]] < -0.02 and o[ix["gap"]] < 0.08
            if bounced or row[_TIMER] * self.dt > 40.0:
                row[_ATT] += 1.0
                self.enter(row, 2, p)
                return self.plan(o, row, p)
            speed = max(self.approach / 2.0 ** row[_ATT], 0.02)  # each retry slower
            return self.waypoint(l, 1, push_m=0.03), speed, True, l_max
        r1 = self.waypoint(l, 0)  # mode 2: back off to R1, then approach again
        if self.reached(row, p, r1, nu, 0.05, 0.1):
            self.enter(row, 1, p)
            return self.plan(o, row, p)
        return r1, min(3.0 * self.approach, self.cruise), False, l_max


class BridgePlanner(_Planner):
    """The paper's Algorithm 1 on ``TransBoat/Bridge-v0``.

    Per block (the state's ``mode``): 0 to the pickup preparation pose (0.4 m off the block's
    face; free form: expand there; magnet on there); 1 to the pickup pose at
    ``approach_speed_mps`` until the block is on the magnet (after 30 s without a pickup, or once
    the interface is past the face: back to 0, Algorithm 1's retry loop); 2 back to the
    preparation pose with the block; 3 spin to face the bridge (free form: contract for the
    delivery); 4 to the assembly preparation pose (the block 0.4 m past its slot along the
    bridge, on its free end's side; free form: expand there unless it is the last block); 5 to
    the assembly pose at ``approach_speed_mps`` until the block attaches (40 s without: back to
    4); 6 magnet off (release); 7 back to the pre-assembly pose (0.4 m straight back from the
    bridge), then 0 for the next block. Once the bridge is complete: no thrust, magnet off.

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
        self.pick_heading = float(_wrap(self.pick_psi - math.pi / 2))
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
            psi = base + math.pi * round(float(_wrap(row[_PSI] - base)) / math.pi)
            d = o[ix["l"]] + self.arm0 + self.half_w
            dx, dy = _rot(psi, o[ix["target_x"]] + d, o[ix["target_y"]])
            return slot[0] - dx, slot[1] - dy, float(_wrap(psi))
        if o[ix["placed"]] >= 1.0 - 1e-6:  # done: nothing to see; dead reckoning is enough
            return row[_SP][0], row[_SP][1], row[_PSI]
        psi = float(_wrap(e + self.pick_psi - math.pi / 2))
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
        psi = float(_wrap(slot[2] - math.pi / 2))
        d = l + self.arm0 + self.half_w
        bx = slot[0] + beyond_m * math.cos(slot[2])
        by = slot[1] + beyond_m * math.sin(slot[2])
        return np.r_[bx - d * math.cos(psi), by - d * math.sin(psi), psi]

    def plan(self, o: np.ndarray, row: np.ndarray, p: np.ndarray) -> tuple[Any, ...]:
        ix, l = self.ix, float(o[self.ix["l"]])
        lo, hi = (self.params.l_min_m, self.params.l_max_m) if self.free else (l, l)
        mode, t = int(row[_MODE]), row[_TIMER] * self.dt
        nu = o[self.i_nu]
        carrying = o[ix["carrying"]] > 0.5
        last = self._k(o) == self.n_blocks - 1
        if o[ix["placed"]] >= 1.0 - 1e-6:
            return None, 0.0, False, l
        if mode == 0:  # pickup preparation: expand and magnet on there
            goal = self._pick_goal(l, self.prep)
            if self.reached(row, p, goal, nu) and l >= hi - 1e-3:
                self.enter(row, 1, p)
                return self.plan(o, row, p)
            if self.reached(row, p, goal, nu, 0.1, 0.2):
                row[_GOAL] = 1.0  # there: expand and switch the docking system on (latched)
            there = row[_GOAL] > 0.5
            return goal, self.cruise, bool(there), hi if there else lo
        if mode == 1:  # pickup position: the docking system captures the block
            if carrying:
                self.enter(row, 2, p, self._pick_goal(l, self.prep))
                return self.plan(o, row, p)
            passed = o[ix["target_x"]] < -0.02  # through the face (no contact in the model)
            if t > 30.0 or passed:
                row[_ATT] += 1.0
                self.enter(row, 0, p, np.zeros(3))
                return self.plan(o, row, p)
            return self._pick_goal(l, 0.0), self.approach, True, hi
        if not carrying and mode in (2, 3, 4):  # lost the block: start this one again
            self.enter(row, 0, p, np.zeros(3))
            return self.plan(o, row, p)
        if mode == 2:  # back to the pickup preparation position, the block on the magnet
            goal = row[_GOAL : _GOAL + 3].copy()
            goal[:2] = self._pick_goal(l, self.prep)[:2]  # the arm follows l
            if self.reached(row, p, goal, nu, 0.06, 0.15):
                self.enter(row, 3, p, np.r_[p[:2], self._slot_goal(o, l, 0.0)[2]])
                return self.plan(o, row, p)
            return goal, min(2.0 * self.approach, self.cruise), True, hi
        if mode == 3:  # spin to face the bridge; contract for the delivery
            goal = row[_GOAL : _GOAL + 3]
            if self.reached(row, p, goal, nu, 0.08, 0.08):
                self.enter(row, 4, p, np.zeros(3))
                return self.plan(o, row, p)
            return goal, self.cruise, True, lo
        if mode == 4:  # assembly preparation; expand there unless it is the last block
            goal = self._slot_goal(o, l, self.prep)
            want = lo if last else hi
            if self.reached(row, p, goal, nu) and abs(l - want) < 1e-3:
                self.enter(row, 5, p)
                return self.plan(o, row, p)
            if self.reached(row, p, goal, nu, 0.1, 0.2):
                row[_GOAL] = 1.0  # there: expand (latched, the goal moves with l)
            return goal, self.cruise, True, want if row[_GOAL] > 0.5 else lo
        if mode == 5:  # assembly position: the block's magnets take hold
            if o[ix["docked"]] > 0.5:
                self.enter(row, 6, p)
                return self.plan(o, row, p)
            if not carrying:  # let go outside the slot: fetch it again
                self.enter(row, 0, p, np.zeros(3))
                return self.plan(o, row, p)
            if t > 40.0:
                self.enter(row, 4, p, np.zeros(3))
                return self.plan(o, row, p)
            return self._slot_goal(o, l, 0.0), self.approach, True, (lo if last else hi)
        if mode == 6:  # docking system off: the block stays in the bridge
            if o[ix["docked"]] < 0.5 and t >= 1.0:
                back = np.r_[p[:2] - self.prep * np.array([math.cos(p[2]), math.sin(p[2])]), p[2]]
                self.enter(row, 7, p, back)
                return self.plan(o, row, p)
            return None, 0.0, False, l
        goal = row[_GOAL : _GOAL + 3]  # mode 7: back to the pre-assembly position
        if self.reached(row, p, goal, nu, 0.08, 0.15):
            self.enter(row, 0, p, np.zeros(3))
            return self.plan(o, row, p)
        return goal, min(3.0 * self.approach, self.cruise), False, lo
