"""The NMPC as an SB3-style policy: per env, read the state and reference, solve, apply ``u(0)``.

It reads the controller observation (``obs_mode="controller"``, ``transboat_gym.envs.spec``), so
everything it needs arrives as data. Each call, for each env ``i`` of the batch (in order; one
solve each):

1. ``q_0`` is env ``i``'s measured state (``q``: the true state unless a sensor model is on) and
   ``l`` its expansion; with ``check_observation`` the task observation's velocities and
   expansion are checked against them, so a mangled observation (normalised, stacked, from
   another env) is an error rather than a silent wrong answer.
2. The reference over the horizon is the observation's window ``Reference.state(t + k dt)``,
   ``k = 0..N`` (time-varying; its heading unwrapped to the branch nearest ``psi``), the
   previous input ``u(-1)`` is the env's last applied action (from the task observation), the
   bounds are the thrusters' limits and the pool's walls less ``wall_margin_m`` (intersected
   with ``q_min``/``q_max``).
3. The problem (:mod:`.transcription`) is solved (:mod:`.solver`) from the previous solution
   shifted by one step, or, at an episode's start, from the measured state held over the horizon
   with the last input. The first input is applied, normalised into the env's action.

Memory (``state``): an :class:`NMPCState` of the warm starts, one row per env, reset where
``episode_start`` is True. Diagnostics of the last call (solve time, iterations, status) are in
:attr:`NMPC.last_solutions`; they are not memory.

The paper's stopping rule ("the algorithm ends when the difference between the current state and
the target is lower than a preset threshold") is ``stop_tolerance=(metres, radians)``: when the
reference is at rest over the whole horizon and the boat is within the tolerances of it in pose
(m, rad) and in velocity (the same numbers in m/s, rad/s), the thrusters are switched off
instead of solving; the NMPC resumes if the boat drifts out.
"""

from __future__ import annotations

import enum
import math
from typing import Any, NamedTuple

import numpy as np

from transboat_gym.dynamics.mechanism import boat_half_length
from transboat_gym.tasks.references import POOL_HALF_SIZE_M
from transboat_gym.tasks.tracking import OBS_HIGH, OBS_LOW, TRACKING_OBS
from transboat_gym.validation import check_dt, check_positive_int

from ..policy import (
    BatchController,
    ControllerObservation,
    actions_to_forces,
    check_options,
    controller_spec,
    forces_to_actions,
)
from .model import require_casadi
from .solver import Solution, SolverKind, get_solver, parse_solver
from .transcription import NU, NX, PAPER_WEIGHTS, Weights

__all__ = ["NMPC", "NMPCState", "OnFailure"]

_I_NU = [TRACKING_OBS.index(k) for k in ("u", "v", "r")]
_I_L = TRACKING_OBS.index("l")
_N_TASK_OBS = len(TRACKING_OBS)


class OnFailure(str, enum.Enum):
    """What a step whose solve failed (primary and fallback) does."""

    RAISE = "raise"  # RuntimeError naming the env, time and solver status
    APPLY = "apply"  # apply the failed solve's first input (clipped to the limits); counted


class NMPCState(NamedTuple):
    """The NMPC's memory, one row per env: the last solution ``w (N, nw)``, its multipliers
    ``lam_g (N, ng)`` and ``warm (N,)``, whether the row holds one."""

    w: np.ndarray
    lam_g: np.ndarray
    warm: np.ndarray


_OPTIONS = (
    "horizon", "dt", "weights", "solver", "max_iter", "fallback", "tol", "wall_margin_m",
    "q_min", "q_max", "on_failure", "stop_tolerance", "check_observation", "expansion_m",
)  # fmt: skip


def _weights(value: Any) -> Weights:
    if isinstance(value, Weights):
        return value
    if isinstance(value, dict):
        check_options(value, ("Q", "H", "Q_N", "R"), "weights")
        return Weights(**value)
    raise ValueError(
        f"weights must be a baselines.nmpc.Weights or a dict of Q, H, Q_N, R, got {value!r}"
    )


def _bound_vector(value: Any, name: str, fill: float) -> np.ndarray:
    if value is None:
        return np.full(NX, fill)
    arr = np.asarray(value, dtype=np.float64)
    if arr.shape != (NX,) or np.isnan(arr).any():
        raise ValueError(
            f"{name} must be 6 numbers (inf allowed) for [x, y, psi, u, v, r], got {value!r}"
        )
    return arr


class NMPC(BatchController):
    """The paper's NMPC (Section III-C) for ``TransBoat/Tracking-v0``, as an SB3 policy.

    Args:
        env: a tracking env made with ``obs_mode="controller"`` (its native, sync or async
            vector env, or an SB3 ``VecEnv`` over them). The boat's parameters (the prediction
            model), ``dt``, form and thruster limits are read from its ``boat_spec``; each
            call's state, clock and reference window come in the observation.
        horizon: ``N``, shooting intervals (20; at most the env's ``reference_steps`` divided by
            ``dt`` in control steps).
        dt: shooting interval [s], a whole number of the env's control steps (default: one,
            0.1 s).
        weights: :class:`~.transcription.Weights` or a dict (the paper's by default).
        solver: ``"sqp-qrqp"`` (default), ``"sqp-osqp"`` or ``"ipopt"`` (:mod:`.solver`).
        max_iter: iteration cap of the SQP per step (3; see :mod:`.solver`).
        fallback: setup retried when the primary fails (``"ipopt"``; ``None`` for none).
        tol: the SQP's primal/dual tolerance (1e-6).
        wall_margin_m: the state bounds keep the hull this far inside the pool's walls (0.05).
        q_min, q_max: extra state bounds, 6 numbers each (``inf`` for none); default none.
        on_failure: ``"raise"`` (default) or ``"apply"``, see :class:`OnFailure`.
        stop_tolerance: ``(metres, radians)`` of the paper's stopping rule, or ``None`` (off).
        check_observation: check each task observation row against the measured state in the
            same observation (default True).
        expansion_m: in the free form, the expansion to command [m] (default: hold the current
            one; the NMPC predicts with ``l`` held over the horizon).

    Raises:
        ImportError: CasADi is missing (``pip install "transboat-gym[nmpc]"``).
        ValueError: an unknown option or a bad value, listing the valid ones.
    """

    obs_mode = "controller"

    def __init__(self, env: Any, **options: Any) -> None:
        require_casadi()
        check_options(options, _OPTIONS, "NMPC")
        spec, self.n_envs = controller_spec(env, "tracking", "NMPC")
        self.adopt(spec)
        self.env_dt = float(spec.dt)

        horizon = options.get("horizon", 20)
        horizon = check_positive_int(horizon, "horizon")
        dt = options.get("dt")
        dt = check_dt(self.env_dt if dt is None else dt)
        self.horizon, self.dt = horizon, dt
        # the reference window comes at the env's control step: the shooting interval is a
        # whole number of them
        self._stride = round(dt / self.env_dt)
        if self._stride < 1 or abs(self._stride * self.env_dt - dt) > 1e-9 * dt:
            raise ValueError(
                f"dt must be a whole number of the env's control steps ({self.env_dt} s), got {dt}"
            )
        self.reference_steps = self._stride * self.horizon
        if spec.mode.value != "controller" or spec.reference_steps < self.reference_steps:
            raise ValueError(
                "the NMPC reads the measured state and the reference window from the controller "
                "observation: make the env with obs_mode='controller' and reference_steps >= "
                f"{self.reference_steps} (horizon {self.horizon} x dt {dt} s), e.g. "
                "gym.make('TransBoat/Tracking-v0', obs_mode='controller'); got obs_mode="
                f"{spec.mode.value!r}, reference_steps={spec.reference_steps}"
            )
        self.weights = _weights(options.get("weights", PAPER_WEIGHTS))
        kind = parse_solver(options.get("solver", SolverKind.SQP_QRQP))
        fallback = options.get("fallback", SolverKind.IPOPT)
        fallback = None if fallback is None else parse_solver(fallback, "fallback")
        max_iter = options.get("max_iter", 3)
        max_iter = check_positive_int(max_iter, "max_iter")
        try:
            tol = float(options.get("tol", 1e-6))
        except (TypeError, ValueError):
            raise ValueError(f"tol must be a positive number, got {options['tol']!r}") from None
        self.solver = get_solver(
            self.params, self.horizon, self.dt, self.weights, kind, int(max_iter), fallback, tol
        )
        self.tr = self.solver.tr
        # warm starts advance by the env steps between calls, in shooting intervals
        self._shift = max(1, round(self.env_dt / self.dt))

        margin = float(options.get("wall_margin_m", 0.05))
        if not (math.isfinite(margin) and margin >= 0):
            raise ValueError(f"wall_margin_m must be >= 0 m, got {margin!r}")
        self.wall_margin_m = margin
        self.q_min = _bound_vector(options.get("q_min"), "q_min", -np.inf)
        self.q_max = _bound_vector(options.get("q_max"), "q_max", np.inf)
        if (self.q_min > self.q_max).any():
            raise ValueError(f"q_min must be <= q_max, got {self.q_min} and {self.q_max}")
        try:
            self.on_failure = OnFailure(options.get("on_failure", "raise"))
        except ValueError:
            raise ValueError(
                f"unknown on_failure {options['on_failure']!r}; valid ones are: "
                f"{', '.join(m.value for m in OnFailure)}"
            ) from None
        stop = options.get("stop_tolerance")
        if stop is not None:
            try:
                stop = tuple(float(x) for x in np.atleast_1d(np.asarray(stop, dtype=np.float64)))
            except (TypeError, ValueError):
                stop = ()
            if len(stop) != 2 or not all(math.isfinite(x) and x > 0 for x in stop):
                raise ValueError(
                    "stop_tolerance must be (metres, radians), both > 0, "
                    f"got {options['stop_tolerance']!r}"
                )
        self.stop_tolerance = stop
        self.check_observation = bool(options.get("check_observation", True))
        exp = options.get("expansion_m")
        self.expansion_m = (
            None if exp is None else float(self.params.check_expansion(exp, "expansion_m"))
        )
        self.last_solutions: list[Solution | None] = []
        self.failures = 0

    # ------------------------------------------------------------------ memory
    def initial_state(self, n: int) -> NMPCState:
        return NMPCState(
            np.zeros((n, self.tr.nw)), np.zeros((n, self.tr.ng)), np.zeros(n, dtype=bool)
        )

    def reset_state(self, state: NMPCState, mask: np.ndarray) -> NMPCState:
        state = self._check_state(state, len(mask))
        warm = np.array(state.warm, dtype=bool)
        warm[mask] = False
        return NMPCState(state.w, state.lam_g, warm)

    def _check_state(self, state: Any, n: int) -> NMPCState:
        if not isinstance(state, tuple) or len(state) != 3:
            raise ValueError("NMPC state must be the NMPCState a previous predict() returned")
        w, lam, warm = (np.asarray(a) for a in state)
        if w.shape != (n, self.tr.nw) or lam.shape != (n, self.tr.ng) or warm.shape != (n,):
            raise ValueError(
                f"NMPC state does not fit this controller: w {w.shape}, lam_g {lam.shape}, "
                f"warm {warm.shape}; expected ({n}, {self.tr.nw}), ({n}, {self.tr.ng}), ({n},)"
            )
        return NMPCState(w, lam, warm.astype(bool))

    # ------------------------------------------------------------------ one env
    def reference_window(self, window: np.ndarray, psi: float) -> np.ndarray:
        """The reference states ``(N+1, 6)`` at ``t, t + dt, ..., t + N dt`` from an
        observation's window ``(K+1, 6)`` at the env's control step, heading unwrapped onto the
        branch nearest ``psi``."""
        ref = np.array(window[:: self._stride][: self.horizon + 1], dtype=np.float64)
        head = np.unwrap(ref[:, 2])
        head += 2.0 * np.pi * np.round((psi - head[0]) / (2.0 * np.pi))
        ref[:, 2] = head
        return ref

    def state_bounds(self, l: float) -> tuple[np.ndarray, np.ndarray]:
        """``(q_lo, q_hi) (6,)``: the pool's walls for a hull of expansion ``l`` less the
        margin, intersected with ``q_min``/``q_max`` (the walls as ``tasks.tracking`` has them)."""
        reach = POOL_HALF_SIZE_M - boat_half_length(l) - self.wall_margin_m
        lo = np.array([-reach, -reach, -np.inf, -np.inf, -np.inf, -np.inf])
        return np.maximum(lo, self.q_min), np.minimum(-lo, self.q_max)

    def _sync_check(self, row: np.ndarray, q0: np.ndarray, l: float, i: int) -> None:
        want = np.r_[q0[3:6], l]
        idx = [*_I_NU, _I_L]
        want = np.clip(want, OBS_LOW[idx], OBS_HIGH[idx]).astype(np.float32).astype(np.float64)
        got = row[idx]
        if not np.allclose(got, want, rtol=1e-5, atol=1e-5):
            raise ValueError(
                f"observation row {i}: the task observation's velocities and expansion "
                f"{got.round(6).tolist()} do not match its measured state and expansion "
                f"{want.round(6).tolist()}: pass the observations the env returned, unchanged "
                "(not normalised or stacked), in its order (or check_observation=False)"
            )

    def _arrived(self, q0: np.ndarray, ref: np.ndarray) -> bool:
        """The stopping rule: the reference at rest over the horizon, and the boat within
        ``stop_tolerance = (m, rad)`` of it in pose and in velocity (m/s, rad/s)."""
        assert self.stop_tolerance is not None
        tol_m, tol_rad = self.stop_tolerance
        if np.abs(ref[:, 3:]).max() > 0.0 or np.ptp(ref[:, :3], axis=0).max() > 0.0:
            return False
        e = q0 - ref[0]
        return bool(
            math.hypot(e[0], e[1]) < tol_m
            and abs(e[2]) < tol_rad
            and math.hypot(e[3], e[4]) < tol_m
            and abs(e[5]) < tol_rad
        )

    def _solve_one(
        self, obs: ControllerObservation, i: int, w: np.ndarray, lam: np.ndarray, warm: bool
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, bool]:
        row = obs.task[i]
        q0 = np.array(obs.q[i], dtype=np.float64)
        l = float(obs.expansion[i])
        if self.check_observation:
            self._sync_check(row, q0, l, i)
        u_prev = actions_to_forces(row[_N_TASK_OBS : _N_TASK_OBS + NU], self.f_pos, self.f_neg)
        ref = self.reference_window(obs.reference[i], q0[2])
        if self.stop_tolerance is not None and self._arrived(q0, ref):
            self.last_solutions.append(None)
            return np.zeros(NU), w, lam, False
        q_lo, q_hi = self.state_bounds(l)
        lbw, ubw = self.tr.bounds(q0, q_lo, q_hi, -self.f_neg, self.f_pos)
        if warm:
            w0 = self.tr.shift(w, self._shift)
            lam0 = self.tr.shift_duals(lam, self._shift)
            w0[self.tr.xi[0]] = q0
        else:
            w0 = self.tr.pack(np.repeat(q0[None], self.horizon + 1, axis=0),
                              np.repeat(u_prev[None], self.horizon, axis=0))  # fmt: skip
            lam0 = np.zeros(self.tr.ng)
        p = self.tr.parameters(ref, u_prev, l)
        sol = self.solver.solve(p, lbw, ubw, w0, lam0)
        self.last_solutions.append(sol)
        if not sol.success:
            self.failures += 1
            if self.on_failure is OnFailure.RAISE or not np.isfinite(sol.w).all():
                raise RuntimeError(
                    f"NMPC solve failed for env {i} at t = {float(obs.time_s[i]):.2f} s "
                    f"({sol.solver.value}: {sol.status}); the problem may be infeasible (the "
                    "boat too close to a wall to stop, or bounds that exclude the state); "
                    "on_failure='apply' applies the best iterate instead"
                )
        _, u = self.tr.unpack(sol.w)
        f = np.clip(u[0], -self.f_neg, self.f_pos)
        return f, sol.w, sol.lam_g, True

    # ------------------------------------------------------------------ batch
    def act(self, obs: ControllerObservation, state: NMPCState) -> tuple[np.ndarray, NMPCState]:
        n = obs.task.shape[0]
        state = self._check_state(state, n)
        w = np.array(state.w, dtype=np.float64)
        lam = np.array(state.lam_g, dtype=np.float64)
        warm = np.array(state.warm, dtype=bool)
        forces = np.zeros((n, NU))
        self.last_solutions = []
        for i in range(n):
            forces[i], w[i], lam[i], warm[i] = self._solve_one(obs, i, w[i], lam[i], bool(warm[i]))
        a = forces_to_actions(forces, self.f_pos, self.f_neg)
        if self.n_act > NU:
            out = np.zeros((n, self.n_act))
            out[:, :NU] = a
            if self.form.free:
                l = obs.task[:, _I_L] if self.expansion_m is None else np.full(n, self.expansion_m)
                span = self.params.l_max_m - self.params.l_min_m
                out[:, NU] = 2.0 * (l - self.params.l_min_m) / span - 1.0
            a = out
        return a, NMPCState(w, lam, warm)
