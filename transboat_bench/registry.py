"""Policies by name: what a single-boat task's ``policies`` entry means, and how it is built.

Resolution order for a name:

1. the built-ins :data:`BUILTINS`: ``nmpc`` and ``pid`` map to the task's controllers (passed in
   by the task, :data:`.tasks.TASKS`: tracking ``baselines.NMPC`` / ``baselines.PID``; docking
   ``baselines.DockingPlanner``; bridge ``baselines.BridgePlanner``, NMPC or
   ``controller="pid"``); ``zero`` (no thrust, magnet off) and ``random`` (uniform actions,
   seeded from the episode's seed);
2. ``module:Class``: imported and built as ``Class(env)``;
3. a path to a saved agent (an agent bundle, a file in one, or a train.py run directory; any
   existing path, or one ending ``.zip``): ``agents.load(path)``, which unpickles nothing;
4. any other name: a shipped agent, ``agents.load(name)`` (imported only then), if
   ``agents.available()`` lists it.

The ``fleet`` task has its own names (:data:`.fleet.POLICIES`), checked by
:func:`.fleet.check_policy`; each task's check is :attr:`.tasks.Task.check_policy`.

Anything else is a ``ValueError`` that lists the valid names. Every policy has SB3's
``predict(obs, state, episode_start, deterministic)``.
"""

from __future__ import annotations

import importlib
import importlib.util
import os
from collections.abc import Callable, Mapping
from types import MappingProxyType
from typing import Any

import numpy as np

__all__ = [
    "BUILTINS",
    "NO_CONTROLLERS",
    "RandomPolicy",
    "ZeroPolicy",
    "agent_form",
    "available_agents",
    "check_name",
    "class_of",
    "is_class_ref",
    "make_policy",
    "shipped_agents",
    "valid_names",
]

BUILTINS = ("nmpc", "pid", "zero", "random")
#: a task without controllers (``nmpc`` and ``pid`` then fail)
NO_CONTROLLERS: Mapping[str, Callable[[Any], Any]] = MappingProxyType({})


class ZeroPolicy:
    """No thrust, magnet off, expansion command 0 (the reference a controller must beat)."""

    def __init__(self, env: Any) -> None:
        self.shape = env.action_space.shape

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        return np.zeros(self.shape, dtype=np.float32), state


class RandomPolicy:
    """Uniform actions in ``[-1, 1]`` from a generator seeded with the episode's seed."""

    def __init__(self, env: Any, seed: int) -> None:
        self.shape = env.action_space.shape
        self.rng = np.random.default_rng([seed, 0x7B])

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        return self.rng.uniform(-1.0, 1.0, self.shape).astype(np.float32), state


def _agents_module() -> Any:
    try:
        return importlib.import_module("agents")
    except ImportError:
        return None


def available_agents() -> list[str]:
    """``agents.available()``, or ``[]`` where the agents package, its function or
    stable-baselines3 (needed to load an agent) is missing."""
    if importlib.util.find_spec("stable_baselines3") is None:
        return []
    mod = _agents_module()
    fn = getattr(mod, "available", None)
    if fn is None:
        return []
    return [str(n) for n in fn()]


def shipped_agents(kind: str) -> list[str]:
    """The shipped agents for task ``kind``: names from ``agents.available()`` with the task's
    name as a dash-separated token (``sac-tracking-contracted`` is a tracking agent)."""
    return [n for n in available_agents() if kind in n.split("-")]


def agent_form(name: str) -> str | None:
    """The ``form`` a shipped agent was trained on (read from its ``agent.json`` without loading
    torch), or ``None`` for anything that is not a shipped agent or names no form."""
    if name not in available_agents():
        return None
    from agents.loading import PRETRAINED_DIR, read_meta

    if not (PRETRAINED_DIR / name / "agent.json").is_file():
        return None
    _, meta = read_meta(name)
    form = meta.get("env_kwargs", {}).get("form", "contracted")
    return str(form)


def is_class_ref(name: str) -> bool:
    """Whether ``name`` reads ``module:Class`` (and is not an existing path)."""
    mod, sep, cls = name.partition(":")
    return bool(sep and mod and cls) and not os.path.exists(name)


def _is_path(name: str) -> bool:
    return name.endswith(".zip") or os.path.exists(name)


def valid_names(kind: str) -> str:
    """The valid policy names for a single-boat task ``kind``, for error messages."""
    agents = available_agents()
    shipped = f"; shipped agents: {', '.join(agents)}" if agents else "; no shipped agents yet"
    return (
        f"built-ins {', '.join(BUILTINS)} (the {kind} task's controllers), 'module:Class' "
        f"(built as Class(env)), or the path of a saved agent bundle{shipped}"
    )


def check_name(name: str, kind: str) -> None:
    """Raise ``ValueError`` (listing the valid names) unless ``name`` can be resolved for the
    single-boat task ``kind``."""
    if not isinstance(name, str) or not name:
        raise ValueError(f"a policy must be a non-empty name, got {name!r}")
    if name in BUILTINS:
        return
    if is_class_ref(name):
        class_of(name)
        return
    if _is_path(name):
        if not os.path.exists(name):
            raise ValueError(f"saved agent {name!r} does not exist")
        return
    if name in available_agents():
        return
    raise ValueError(f"unknown policy {name!r}; valid ones are: {valid_names(kind)}")


def obs_mode(name: str, builtin_modes: Mapping[str, str]) -> str:
    """The env's ``obs_mode`` that policy ``name`` reads: a built-in's from ``builtin_modes``
    (the task's, :attr:`.tasks.Task.obs_modes`: the tracking NMPC takes the controller
    observation), a ``module:Class``'s own ``obs_mode`` class attribute (as
    ``baselines.BatchController`` has), else ``"task"``."""
    if name in builtin_modes:
        return builtin_modes[name]
    if is_class_ref(name):
        return str(getattr(class_of(name), "obs_mode", "task"))
    return "task"


def _builtin(
    name: str, kind: str, env: Any, seed: int, controllers: Mapping[str, Callable[[Any], Any]]
) -> Any:
    if name == "zero":
        return ZeroPolicy(env)
    if name == "random":
        return RandomPolicy(env, seed)
    if name not in controllers:
        raise ValueError(
            f"the {kind} task has no {name!r} controller; it has: {', '.join(controllers)}"
        )
    return controllers[name](env)


def class_of(name: str) -> Any:
    """The class ``module:Class`` names; ``ValueError`` if it cannot be imported."""
    mod_name, _, cls_name = name.partition(":")
    try:
        mod = importlib.import_module(mod_name)
    except ImportError as exc:
        raise ValueError(f"policy {name!r}: cannot import module {mod_name!r}: {exc}") from None
    cls = getattr(mod, cls_name, None)
    if cls is None:
        raise ValueError(f"policy {name!r}: module {mod_name!r} has no attribute {cls_name!r}")
    return cls


def _from_class(name: str, env: Any) -> Any:
    return class_of(name)(env)


def _from_agents(name: str, env_id: str) -> Any:
    mod = _agents_module()
    load = getattr(mod, "load", None)
    if load is None:
        raise ValueError(f"policy {name!r} needs agents.load, which this install lacks")
    agent = load(name)
    agent_env = getattr(agent, "env_id", env_id)
    if agent_env != env_id:
        raise ValueError(f"agent {name!r} was trained on {agent_env}, not on {env_id}")
    return agent


def make_policy(
    name: str,
    kind: str,
    env_id: str,
    env: Any,
    seed: int,
    controllers: Mapping[str, Callable[[Any], Any]] = NO_CONTROLLERS,
) -> Any:
    """Build policy ``name`` for ``env`` (an env of task ``kind``, id ``env_id``); the built-ins
    ``nmpc`` and ``pid`` are ``controllers[name](env)``."""
    check_name(name, kind)
    if name in BUILTINS:
        policy = _builtin(name, kind, env, seed, controllers)
    elif is_class_ref(name):
        policy = _from_class(name, env)
    else:
        policy = _from_agents(name, env_id)
    if not callable(getattr(policy, "predict", None)):
        raise ValueError(
            f"policy {name!r} has no predict(obs, state, episode_start, deterministic) method"
        )
    return policy
