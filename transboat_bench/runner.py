"""Run episodes: in this process, over local worker processes, or over a Ray cluster.

Episodes are independent and seeded from their spec alone (:func:`.episode.run_episode`), so the
records, and the summary built from them, are the same for any number of workers; only the
order in which they finish differs. Workers (:mod:`.workers`) are spawned, pin numba, BLAS and
torch to one thread each, so ``K`` workers use ``K`` cores, stop an episode past its time limit
and die with the run.
"""

from __future__ import annotations

import enum
from collections.abc import Callable, Sequence
from typing import Any

from transboat_gym.validation import parse_enum

from . import tasks
from .episode import run_episode
from .suites import EpisodeSpec
from .workers import THREAD_VARS, run_pool

__all__ = ["DEFAULT_EPISODE_TIME_LIMIT_S", "THREAD_VARS", "Engine", "run_all"]

#: an episode's wall-time limit when neither ``--episode-time-limit`` nor the suite sets one [s]
DEFAULT_EPISODE_TIME_LIMIT_S = 600.0


class Engine(str, enum.Enum):
    PROCESS = "process"
    RAY = "ray"


def _cost(spec: EpisodeSpec) -> float:
    """A rough relative cost, to start the long episodes first (better load balance)."""
    task = tasks.get(spec.kind)
    # a fleet's step costs more with more boats (and larger fleets may not finish)
    steps = (spec.max_episode_steps or task.default_steps) * task.step_cost(spec)
    return steps * (3.0 if spec.policy in ("nmpc", "fleet-nmpc") else 1.0)


def run_all(
    specs: Sequence[EpisodeSpec],
    on_result: Callable[[dict[str, Any]], None],
    workers: int = 1,
    engine: Engine | str = Engine.PROCESS,
    address: str | None = None,
    time_limit_s: float | None = DEFAULT_EPISODE_TIME_LIMIT_S,
) -> None:
    """Run every spec and call ``on_result(record)`` in this process as each one finishes.

    With a ``time_limit_s`` [s of wall time per episode] the episodes run in worker processes
    (:func:`.workers.run_pool`, one at least), so an episode past the limit, or one whose policy
    ends its process, is a failed record and the run goes on; with ``None`` (or 0) and one
    worker they run in this process (nothing can stop a policy that hangs or exits there). The
    Ray engine applies no limit.
    """
    engine = parse_enum(Engine, engine, "engine")
    if not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers must be a positive integer, got {workers!r}")
    if time_limit_s is not None and (
        not isinstance(time_limit_s, (int, float)) or not time_limit_s >= 0
    ):
        raise ValueError(
            f"the episode time limit must be a number of seconds >= 0 (0: none), "
            f"got {time_limit_s!r}"
        )
    order = sorted(specs, key=_cost, reverse=True)
    if engine is Engine.RAY:
        _run_ray(order, on_result, address)
    elif not time_limit_s and (workers == 1 or len(order) <= 1):
        for spec in order:
            on_result(run_episode(spec))
    elif order:
        run_pool(order, on_result, workers, time_limit_s or None)


def require_ray():
    """The ``ray`` module, or a ``ValueError`` naming the extra that provides it."""
    try:
        import ray
    except ImportError:
        raise ValueError(
            '--engine ray needs Ray: pip install "transboat-gym[distributed]" '
            "(or use the default --engine process)"
        ) from None
    return ray


def _run_ray(specs: Sequence[EpisodeSpec], on_result, address: str | None) -> None:
    ray = require_ray()
    if not ray.is_initialized():
        ray.init(address=address, runtime_env={"env_vars": dict.fromkeys(THREAD_VARS, "1")})
    remote = ray.remote(num_cpus=1)(run_episode)
    pending = [remote.remote(s) for s in specs]
    while pending:
        done, pending = ray.wait(pending, num_returns=1)
        for ref in done:
            on_result(ray.get(ref))
