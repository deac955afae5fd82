"""Driving a TransBoat env through a single-boat backend, without changing the env's task code.

A task core (``envs.boats.BoatBatch``) advances its boats through one
:class:`~transboat_gym.envs.physics.BatchBackend`. :class:`SingleBoatBackend` is the one
adapter from the hardware-facing :class:`~.base.Backend` (one boat: reset / apply / observe /
close) to it: each step it sends the command the core decoded (``envs.actions``, the same decode
as in simulation) as a :class:`~.base.Command` and writes the backend's
:class:`~.base.Observation` into the core's state, so the task (observation, reward,
termination, info) runs unchanged on it. The envs' ``backend="hardware"`` option
(``envs/base.py``) passes the ``HardwareBackend`` so; :func:`attach_backend` does it from
outside, for any backend (``ReplayBackend``, ``SimBackend`` included). Nothing is written over
a method: the core is handed the adapter (``BoatBatch.use_backend``). See
``docs/design/backends.md``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import gymnasium as gym
import numpy as np

from .base import Backend, Command, Observation

if TYPE_CHECKING:
    from ..dynamics.waves import WaveField
    from ..envs.boats import BoatBatch

__all__ = ["BackendEnv", "SingleBoatBackend", "attach_backend"]


class SingleBoatBackend:
    """A single-boat :class:`~.base.Backend` as the batch backend of a core with ``N = 1``.

    Attributes:
        boat: the wrapped backend (``HardwareBackend``, ``ReplayBackend``, ``SimBackend``).
    """

    def __init__(self, boat: Backend) -> None:
        if not isinstance(boat, Backend):
            raise ValueError(
                "backend must implement transboat_gym.backends.Backend (reset, apply, observe, "
                f"close, dt), got {type(boat).__name__}"
            )
        self.boat = boat

    def attach(self, boats: BoatBatch) -> None:
        if boats.n != 1:
            raise ValueError(f"a backend drives one boat; the core has num_envs = {boats.n}")
        if abs(self.boat.dt - boats.dt) > 1e-12:
            raise ValueError(f"backend dt {self.boat.dt} s differs from the env's dt {boats.dt} s")

    def reset(self, boats: BoatBatch, idx: np.ndarray, rngs: list[np.random.Generator]) -> None:
        """Simulation puts the boat at the start; the real boat reports where it is."""
        self._write(boats, self.boat.reset(boats.q[:, 0].copy(), float(boats.l[0])))

    def step(
        self,
        boats: BoatBatch,
        rngs: list[np.random.Generator],
        skip: np.ndarray | None,
        tau_ext: np.ndarray | None,
    ) -> None:
        """The command to the boat, then its observation into the core (``tau_ext``, the
        task's simulated force, has no real counterpart and is not sent)."""
        command = Command(boats.f[:, 0].copy(), float(boats.l_cmd[0]), bool(boats.magnet[0]))
        self.boat.apply(command)
        self._write(boats, self.boat.observe())

    def place(self, boats: BoatBatch, idx: np.ndarray, attitude: bool) -> None:
        raise ValueError(
            f"{type(self.boat).__name__} cannot move its boat: place() and the reset option "
            "q0 are the simulator's"
        )

    def params_changed(self, boats: BoatBatch) -> None:
        pass  # the real boat's dynamics are its own

    def wave_field(self) -> WaveField | None:
        return None

    def close(self) -> None:
        self.boat.close()

    @staticmethod
    def _write(boats: BoatBatch, obs: Observation) -> None:
        boats.q[:, 0] = obs.q
        if boats.meas is not boats.q:
            boats.meas[:, 0] = obs.q
        boats.l[0] = obs.expansion_m
        boats.f[:, 0] = obs.thrust_n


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
    """Drive a single TransBoat env's boat through ``backend`` (the core is handed a
    :class:`SingleBoatBackend`); returns the env wrapped to close the backend with it."""
    core: Any = getattr(env.unwrapped, "core", None)
    if core is None or not hasattr(core, "use_backend"):
        raise ValueError(f"{env!r} is not a TransBoat env (no task core)")
    core.use_backend(SingleBoatBackend(backend))
    return BackendEnv(env, backend)
