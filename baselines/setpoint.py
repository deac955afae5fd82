"""The planners' driver: a moving setpoint toward a goal pose, driven by the NMPC or the PID.

A task planner (:mod:`.planners`: the docking sequence; :mod:`.algorithm1`: the bridge's
Algorithm 1, for one boat and for the fleet) is a :class:`SetpointDriver` that supplies two
hooks. Each control step, for each row of the batch, the driver

1. asks :meth:`~SetpointDriver.pose` for the boat's pose ``[x, y, psi]``;
2. asks :meth:`~SetpointDriver.plan` for the mode's goal pose, speed, magnet and (free form)
   expansion, the row's mode advanced in place;
3. moves the row's **setpoint** toward the goal at that speed (rate-limited and leashed to the
   boat: the moving setpoint), and
4. drives the boat to the setpoint with the low-level controller (:class:`Controller`):

   * ``"nmpc"``: the paper's NMPC (:class:`~.nmpc.target.TargetNMPC`, the transcription and
     solver of :class:`~.nmpc.NMPC`) toward the setpoint run forward over the horizon at its
     speed toward the goal (:func:`~.nmpc.target.setpoint_window`), from the pose and the
     observed velocities, warm-started from the row's last solution;
   * ``"pid"``: the three body-frame PIDs of :mod:`.pid` (Table III's gains at the observed
     ``l``, allocation through ``E(L)^+``, :func:`~baselines.pid.pid_law`), the setpoint's
     velocity as the rate reference; the integral runs only while the setpoint rests at its
     goal (conditional integration).

Memory, one row per env, the columns of :class:`Col` (``STATE_COLUMNS`` names them, in order):

=========  ===============  ==============================================================
column     name             meaning
=========  ===============  ==============================================================
0          ``mode``         the task's mode (an ``IntEnum``: :class:`~.algorithm1.Mode`, ...)
1-3        ``sp_*``         the setpoint ``[x, y, psi]`` [m, m, rad]
4-6        ``int_*``        the integral of the pose error [m s, m s, rad s]
7          ``timer``        control steps in the mode
8          ``psi_est``      the last heading estimate [rad]
9          ``ready``        1 once the row has started (0: a fresh episode)
10-12      ``goal_*``       a goal pose latched at a mode's entry; in a mode whose goal is
                            live, ``goal_x`` is its latch (:attr:`Col.LATCH`: 1 once there)
13         ``attempts``     pickup retries (Algorithm 1) or docking retries
=========  ===============  ==============================================================

with the NMPC each row goes on with a flag (the row holds a warm start) and that env's warm
start ``[w, lam_g]`` (:attr:`SetpointDriver.state_width` columns in all). Rows where
``episode_start`` is True start afresh (zeros: no warm start).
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

__all__ = ["STATE_COLUMNS", "Col", "Controller", "SetpointDriver", "wrap_angle"]

#: Columns of a planner's ``state``, by name (:class:`Col` gives their indices).
STATE_COLUMNS: tuple[str, ...] = (
    "mode", "sp_x", "sp_y", "sp_psi", "int_x", "int_y", "int_psi", "timer", "psi_est", "ready",
    "goal_x", "goal_y", "goal_psi", "attempts",
)  # fmt: skip


class Col:
    """Where each entry of a planner's memory row lives (the module's column map)."""

    MODE = 0
    SETPOINT = slice(1, 4)
    INTEGRAL = slice(4, 7)
    TIMER = 7
    PSI = 8
    READY = 9
    GOAL = slice(10, 13)
    LATCH = 10  # goal_x, in a mode whose goal is live: 1 once the boat got there
    ATTEMPTS = 13


_MODE, _SP, _INT, _TIMER = Col.MODE, Col.SETPOINT, Col.INTEGRAL, Col.TIMER
_PSI, _READY, _GOAL = Col.PSI, Col.READY, Col.GOAL
_LEAD_M, _LEAD_RAD = 0.1, 0.3  # the setpoint stays this close to the boat (no saturating jumps)
# the NMPC's integral action: target shift = integral / _MPC_TI [s], the integral clamped so the
# shift stays within (0.1 m, 0.1 m, 0.2 rad)
_MPC_TI = 2.0
_MPC_INT_MAX = np.array([0.2, 0.2, 0.4])


class Controller(str, enum.Enum):
    """The low-level controller a planner drives its setpoint with."""

    NMPC = "nmpc"
    PID = "pid"


def wrap_angle(a: Any) -> Any:
    """An angle (or an array of them) [rad] wrapped to ``[-pi, pi]``."""
    return np.arctan2(np.sin(a), np.cos(a))


class SetpointDriver(BatchController):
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
        self.adopt(spec)
        self.dt = float(spec.dt)
        self.free = bool(spec.form.free)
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
            row[_GOAL] = goal

    @staticmethod
    def reached(row: np.ndarray, p: np.ndarray, goal: np.ndarray, o_nu: np.ndarray,
                tol_m: float = 0.04, tol_rad: float = 0.08) -> bool:  # fmt: skip
        """The setpoint rests at ``goal`` and the boat is there, nearly still."""
        at = np.allclose(row[_SP], goal, atol=1e-9)
        close = (
            math.hypot(*(goal[:2] - p[:2])) < tol_m and abs(wrap_angle(goal[2] - p[2])) < tol_rad
        )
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
            dpsi = float(np.clip(wrap_angle(goal[2] - sp[2]), -self.turn_rate * self.dt,
                                 self.turn_rate * self.dt))  # fmt: skip
            new_psi = sp[2] + dpsi
            new_psi = p[2] + float(np.clip(wrap_angle(new_psi - p[2]), -_LEAD_RAD, _LEAD_RAD))
            vel = np.r_[(new - sp[:2]) / self.dt, wrap_angle(new_psi - sp[2]) / self.dt]
            if math.hypot(*(goal[:2] - new)) < 1e-9 and abs(wrap_angle(goal[2] - new_psi)) < 1e-9:
                new, new_psi, hold[i] = goal[:2], goal[2], True
            row[_SP] = (*new, new_psi)
            c, s = math.cos(p[2]), math.sin(p[2])
            dx, dy = new[0] - p[0], new[1] - p[1]
            e[i] = (c * dx + s * dy, -s * dx + c * dy, wrap_angle(new_psi - p[2]))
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
            err = np.r_[row[_SP][:2] - p[:2], wrap_angle(row[_SP][2] - p[2])]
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
