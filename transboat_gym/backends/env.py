"""Driving a TransBoat env through a backend, without changing the env's task code.

A task core (``envs.boats.BoatBatch``) advances its boats in ``apply()`` and puts them at their
start in ``reset_boats()``. :func:`attach_backend` replaces those two, on one core instance, by
:class:`BackendStep`, which decodes the action exactly as the core does (``envs.actions``),
sends the :class:`~.base.Command` to the backend and writes what the backend observes into the
core's state, so the task (observation, reward, termination, info) runs unchanged on it. The
env does not know which backend it drives. The envs' own ``backend="hardware"`` option
(``envs/base.py``) routes their core through :class:`BackendStep` the same way
(``docs/design/hardware.md``); :func:`attach_backend` does it from outside, for any backend
(``ReplayBackend`` included).
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from ..envs.actions import check_action_batch, decode_actions
from .base import Backend, Command

__all__ = ["BackendEnv", "BackendStep", "attach_backend"]


class BackendStep:
    """``apply`` / ``reset_boats`` of a single-boat core routed through ``backend``."""

    def __init__(self, core: Any, backend: Backend) -> None:
        if core.n != 1:
            raise ValueError(f"a backend drives one boat; the core has num_envs = {core.n}")
        if abs(backend.dt - core.dt) > 1e-12:
            raise ValueError(f"backend dt {backend.dt} s differs from the env's dt {core.dt} s")
        self.core, self.backend = core, backend
        self._reset_boats = core.reset_boats  # the core's own, bound
        names = core.action_names
        self.expansion_col = names.index("expansion") if "expansion" in names else None
        self.magnet_col = names.index("magnet") if "magnet" in names else None

    def reset_boats(self, idx, rngs, q0, l0=None) -> None:
        core = self.core
        self._reset_boats(idx, rngs, q0, l0)  # the same draws as the simulated env
        obs = self.backend.reset(np.asarray(q0[0], dtype=np.float64), float(core.l[0]))
        self._write(obs)

    def apply(self, action, rngs, skip=None, tau_ext=None) -> None:
        core = self.core
        a = check_action_batch(action, 1, core.n_act)
        core.prev_action, core.action = core.action, core.prev_action
        if decode_actions(a, core.f_pos, core.f_neg, core.action, core.f, core.t, core.steps,
                          core.dt):  # fmt: skip
            core.action, core.prev_action = core.prev_action, core.action
            core.t -= core.dt
            core.steps -= 1
            bad = np.argwhere(~np.isfinite(a))[0]
            raise ValueError(
                f"action must be finite, got {a[tuple(bad)]} at index {tuple(int(i) for i in bad)}"
            )
        col = self.expansion_col
        l_cmd = core.form.l_m if col is None else 0.25 * (float(core.action[0, col]) + 1.0)
        magnet = self.magnet_col is not None and bool(core.action[0, self.magnet_col] > 0)
        self.backend.apply(Command(core.f[:, 0].copy(), l_cmd, magnet))
        self._write(self.backend.observe())

    def _write(self, obs) -> None:
        core = self.core
        core.q[:, 0] = obs.q
        if core.meas is not core.q:
            core.meas[:, 0] = obs.q
        core.l[0] = obs.expansion_m
        core.f[:, 0] = obs.thrust_n


class BackendEnv(gym.Wrapper):
    """The env, closing its backend with it (also as a context manager)."""

    def __init__(self, env: gym.Env, backend: Backend) -> None:
        super().__init__(env)
        self.backend = backend

    def close(self) -> None:
        try:
            self.backend.close()
        finally:
            super().close()


def attach_backend(env: gym.Env, backend: Backend) -> BackendEnv:
    """Route a single TransBoat env's physics through ``backend``; returns the wrapped env."""
    core = getattr(env.unwrapped, "core", None)
    if core is None or not hasattr(core, "reset_boats"):
        raise ValueError(f"{env!r} is not a TransBoat env (no task core)")
    step = BackendStep(core, backend)
    core.reset_boats = step.reset_boats
    core.apply = step.apply
    core.backend = backend
    return BackendEnv(env, backend)
