"""Backends: what an env's boat is, behind one protocol (:class:`Backend`).

* :class:`SimBackend`: the paper's model through the propulsion map and the servo.
* :class:`ReplayBackend`: a recorded run (the hardware log) played back step by step.
* ``hardware.HardwareBackend``: the real boat (boards over serial, Motive over NatNet, the
  magnet over UDP), imported lazily: it needs the ``hw`` extra.

``make_hardware_env("TransBoat/Docking-v0", "boat.yaml")`` builds the env the config names and
drives it through the hardware backend; ``gym.make(env_id, backend="hardware",
config="boat.yaml")`` calls it (``docs/design/hardware.md``).
"""

from __future__ import annotations

from typing import Any

from ..envs.base import BACKENDS  # the envs' ``backend`` option values
from .base import Backend, Command, Observation, Pacer
from .env import BackendEnv, attach_backend
from .replay import EndOfLog, ReplayBackend
from .sim import SimBackend

__all__ = [
    "BACKENDS",
    "Backend",
    "BackendEnv",
    "Command",
    "EndOfLog",
    "Observation",
    "Pacer",
    "ReplayBackend",
    "SimBackend",
    "attach_backend",
    "make_hardware_env",
]


def make_hardware_env(env_id: str, config: Any, **env_options: Any) -> Any:
    """``env_id`` on the real boat (or its digital twin) described by ``config``: the same as
    ``gym.make(env_id, backend="hardware", config=config, **env_options)``, which it calls.

    Args:
        env_id: a registered TransBoat id.
        config: ``boat.yaml`` (path), a mapping, or a ``hardware.HardwareConfig``; its ``env``
            section gives env options, which ``env_options`` override.

    Returns:
        The env (``max_episode_steps`` of the id kept), closing the backend on ``close()``.
    """
    import gymnasium as gym

    for bad in ("backend", "config"):
        if bad in env_options:
            raise ValueError(f"{bad!r} cannot be given inside the env options of a boat config")
    return gym.make(env_id, backend="hardware", config=config, **env_options)
