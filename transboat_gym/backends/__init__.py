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

#: The values of the envs' ``backend`` option.
BACKENDS = ("sim", "hardware")


def make_hardware_env(env_id: str, config: Any, **env_options: Any) -> BackendEnv:
    """``env_id`` on the real boat (or its digital twin) described by ``config``.

    Args:
        env_id: a registered TransBoat id.
        config: ``boat.yaml`` (path), a mapping, or a ``hardware.HardwareConfig``; its ``env``
            section gives env options, which ``env_options`` override.

    Returns:
        The env (``max_episode_steps`` of the id kept), closing the backend on ``close()``.
    """
    import gymnasium as gym

    from .hardware.backend import HardwareBackend
    from .hardware.config import load_config

    cfg = load_config(config)
    options = {**cfg.env, **env_options}
    for bad in ("backend", "config"):
        if bad in options:
            raise ValueError(f"{bad!r} cannot be given inside the env options of a boat config")
    env = gym.make(env_id, **options)
    backend = HardwareBackend(cfg, dt=float(env.unwrapped.core.dt))
    try:
        return attach_backend(env, backend)
    except BaseException:
        backend.close()
        raise
