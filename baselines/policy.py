"""What every baseline controller is: an SB3-style policy with explicit memory.

A controller implements ``predict(observation, state=None, episode_start=None,
deterministic=False) -> (actions, state)``, the signature of SB3's ``BasePolicy.predict``, so
``stable_baselines3.common.evaluation.evaluate_policy``, the benchmark and a hardware run treat
it like a trained agent. Its memory (an integrator, a warm start) lives in ``state``, one row per
env, never in the object: the caller passes back what the last call returned, and rows whose
``episode_start`` is True are reset first. That is what makes a vectorised evaluation correct.

:class:`BatchController` does the bookkeeping once (a single observation or a batch, creating
and resetting the state, checking shapes and NaNs); a controller supplies
:meth:`~BatchController.initial_state`, :meth:`~BatchController.reset_state` and
:meth:`~BatchController.act`. :func:`env_slots` finds the TransBoat task core(s) behind whatever
env a controller is given (a single env, a native vector env, an SB3 ``VecEnv``), which is where
it reads the boat's parameters, control step, form and thruster limits.
"""

from __future__ import annotations

import abc
from collections.abc import Iterable, Mapping
from typing import Any, Protocol, runtime_checkable

import numpy as np

from transboat_gym.validation import reject_unknown

__all__ = [
    "BatchController",
    "Policy",
    "actions_to_forces",
    "check_options",
    "env_slots",
    "forces_to_actions",
    "tracking_slots",
]


@runtime_checkable
class Policy(Protocol):
    """The SB3 ``predict`` protocol every baseline (and a trained SB3 model) satisfies."""

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = False,
    ) -> tuple[np.ndarray, Any]: ...


def check_options(given: Mapping[str, Any], valid: Iterable[str], who: str) -> None:
    """Raise ``ValueError`` for option names outside ``valid``, listing the valid ones."""
    reject_unknown(given, valid, f"{who} option")


def _is_core(obj: Any) -> bool:
    return all(hasattr(obj, a) for a in ("params", "dt", "f_pos", "f_neg", "form", "n", "q"))


def env_slots(env: Any) -> list[tuple[Any, int]]:
    """``[(core, i), ...]``: the task core and index of each env, in batch order.

    Accepts a TransBoat env (any Gymnasium wrappers around it), its native vector env, the SB3
    adapter (``transboat_gym.envs.sb3.TransBoatVecEnv``), an SB3 ``DummyVecEnv`` of single envs
    and SB3 ``VecEnvWrapper`` s around these. Raises ``ValueError`` for anything else.
    """
    seen: set[int] = set()

    def walk(obj: Any) -> list[tuple[Any, int]] | None:
        if obj is None or id(obj) in seen:
            return None
        seen.add(id(obj))
        core = obj.__dict__.get("core") if hasattr(obj, "__dict__") else None
        if core is not None and _is_core(core):
            return [(core, i) for i in range(core.n)]
        envs = obj.__dict__.get("envs") if hasattr(obj, "__dict__") else None
        if isinstance(envs, (list, tuple)) and envs:  # SB3 DummyVecEnv
            out: list[tuple[Any, int]] = []
            for e in envs:
                sub = walk(e)
                if sub is None:
                    return None
                out.extend(sub)
            return out
        for attr in ("unwrapped", "venv", "env"):
            try:
                inner = getattr(obj, attr, None)
            except Exception:  # an attribute that raises is not the way in
                inner = None
            if inner is not None and inner is not obj:
                sub = walk(inner)
                if sub is not None:
                    return sub
        return None

    slots = walk(env)
    if not slots:
        raise ValueError(
            "expected a TransBoat env (gym.make('TransBoat/...')), its native vector env or an "
            f"SB3 VecEnv over them, got {type(env).__name__}"
        )
    return slots


def tracking_slots(env: Any, who: str) -> list[tuple[Any, int]]:
    """:func:`env_slots` of a ``TransBoat/Tracking-v0`` env, whose envs must share the control
    step, parameters, form and action layout (they are one controller's configuration)."""
    from transboat_gym.envs.tracking import TrackingCore

    slots = env_slots(env)
    core = slots[0][0]
    if not isinstance(core, TrackingCore):
        raise ValueError(
            f"the {who} baseline drives the tracking task (TransBoat/Tracking-v0); got an env "
            f"over a {type(core).__name__}"
        )
    for other, _ in slots:
        if other is not core and (
            not isinstance(other, TrackingCore)
            or other.dt != core.dt
            or other.params is not core.params
            or other.form != core.form
            or other.n_act != core.n_act
        ):
            raise ValueError(f"every env the {who} drives must share dt, params, form and actions")
    return slots


def forces_to_actions(f: np.ndarray, f_pos: np.ndarray, f_neg: np.ndarray) -> np.ndarray:
    """Thruster forces ``(..., 4)`` [N] as the env's normalised actions (``envs.actions``):
    ``f / f_max_i`` forward, ``f / |f_min_i|`` reverse."""
    f = np.asarray(f, dtype=np.float64)
    return np.where(f >= 0.0, f / f_pos, f / f_neg)


def actions_to_forces(a: np.ndarray, f_pos: np.ndarray, f_neg: np.ndarray) -> np.ndarray:
    """The inverse of :func:`forces_to_actions` (the env's decoding), ``(..., 4)`` [N]."""
    a = np.clip(np.asarray(a, dtype=np.float64), -1.0, 1.0)
    return np.where(a >= 0.0, a * f_pos, a * f_neg)


class BatchController(abc.ABC):
    """Base of the baselines: ``predict`` over one observation ``(O,)`` or a batch ``(N, O)``.

    Subclasses set ``n_obs``, ``n_act``, ``action_dtype`` and implement the three hooks. State
    objects are never modified in place: :meth:`reset_state` and :meth:`act` return new ones.
    """

    n_obs: int
    n_act: int
    action_dtype: Any = np.float32

    # ------------------------------------------------------------------ hooks
    @abc.abstractmethod
    def initial_state(self, n: int) -> Any:
        """The memory of ``n`` envs at the start of an episode."""

    @abc.abstractmethod
    def reset_state(self, state: Any, mask: np.ndarray) -> Any:
        """``state`` with the rows where ``mask (N,)`` is True set to their initial value."""

    @abc.abstractmethod
    def act(self, obs: np.ndarray, state: Any) -> tuple[np.ndarray, Any]:
        """Normalised actions ``(N, n_act)`` and the new state for ``obs (N, n_obs)`` float64."""

    def state_size(self, state: Any) -> int:
        """How many envs ``state`` holds (rows of its first array)."""
        first = state[0] if isinstance(state, tuple) else state
        return int(np.shape(first)[0])

    # ------------------------------------------------------------------ predict
    def predict(
        self,
        observation: Any,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = False,
    ) -> tuple[np.ndarray, Any]:
        """SB3's ``predict``: actions in the env's action space and the controller's memory.

        Args:
            observation: ``(n_obs,)`` for one env or ``(N, n_obs)`` for a batch, in env order.
            state: what the previous call returned, or ``None`` at the start (fresh memory).
            episode_start: ``(N,)`` bools; True rows have their memory reset before acting.
            deterministic: accepted for SB3's signature; the baselines are deterministic.

        Returns:
            ``(actions, state)``: actions ``(n_act,)`` or ``(N, n_act)``, ``float32`` in
            ``[-1, 1]``.
        """
        del deterministic
        obs = np.asarray(observation, dtype=np.float64)
        single = obs.ndim == 1
        if single:
            obs = obs[None]
        if obs.ndim != 2 or obs.shape[1] != self.n_obs:
            want = f"({self.n_obs},) or (N, {self.n_obs})"
            raise ValueError(f"observation must have shape {want}, got {np.shape(observation)}")
        if not np.isfinite(obs).all():
            row, col = np.argwhere(~np.isfinite(obs))[0]
            raise ValueError(
                f"observation must be finite, got {obs[row, col]} at "
                f"{(int(col),) if single else (int(row), int(col))}"
            )
        n = obs.shape[0]
        if state is None:
            state = self.initial_state(n)
        elif self.state_size(state) != n:
            raise ValueError(
                f"state holds {self.state_size(state)} envs but the observation {n}; pass "
                "state=None to start fresh"
            )
        if episode_start is not None:
            mask = np.asarray(episode_start, dtype=bool).reshape(-1)
            if mask.size == 1 and n > 1:
                mask = np.repeat(mask, n)
            if mask.shape != (n,):
                raise ValueError(
                    f"episode_start must have shape ({n},), got {np.shape(episode_start)}"
                )
            if mask.any():
                state = self.reset_state(state, mask)
        actions, state = self.act(obs, state)
        actions = np.clip(actions, -1.0, 1.0).astype(self.action_dtype)
        return (actions[0] if single else actions), state
