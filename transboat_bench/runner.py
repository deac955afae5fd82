"""Run episodes: in this process, over local worker processes, or over a Ray cluster.

Episodes are independent and seeded from their spec alone (:func:`.episode.run_episode`), so the
records, and the summary built from them, are the same for any number of workers; only the
order in which they finish differs. Workers are spawned (not forked: CasADi, numba and BLAS
thread pools do not survive a fork) and pin numba, BLAS and torch to one thread each, so ``K``
workers use ``K`` cores.
"""

from __future__ import annotations

import enum
import os
from collections.abc import Callable, Sequence
from typing import Any

from transboat_gym.validation import parse_enum

from . import tasks
from .episode import run_episode
from .suites import EpisodeSpec

__all__ = ["THREAD_VARS", "Engine", "run_all"]

THREAD_VARS = (
    "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS",
    "VECLIB_MAXIMUM_THREADS",
)  # fmt: skip


class Engine(str, enum.Enum):
    PROCESS = "process"
    RAY = "ray"


def _one_thread() -> None:
    """Worker initializer: one thread for each numeric library (before they start pools)."""
    for var in THREAD_VARS:
        os.environ[var] = "1"
    try:
        import torch

        torch.set_num_threads(1)
    except ImportError:
        pass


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
) -> None:
    """Run every spec and call ``on_result(record)`` in this process as each one finishes."""
    engine = parse_enum(Engine, engine, "engine")
    if not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers must be a positive integer, got {workers!r}")
    order = sorted(specs, key=_cost, reverse=True)
    if engine is Engine.RAY:
        _run_ray(order, on_result, address)
    elif workers == 1 or len(order) <= 1:
        for spec in order:
            on_result(run_episode(spec))
    else:
        _run_pool(order, on_result, workers)


def _run_pool(specs: Sequence[EpisodeSpec], on_result, workers: int) -> None:
    import multiprocessing as mp
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

    # the children inherit these at spawn, before they import numpy or numba
    saved = {v: os.environ.get(v) for v in THREAD_VARS}
    for var in THREAD_VARS:
        os.environ[var] = "1"
    try:
        pool = ProcessPoolExecutor(
            max_workers=min(workers, len(specs)),
            mp_context=mp.get_context("spawn"),
            initializer=_one_thread,
        )
    finally:
        for var, value in saved.items():
            if value is None:
                os.environ.pop(var, None)
            else:
                os.environ[var] = value
    with pool:
        pending = {pool.submit(run_episode, s) for s in specs}
        try:
            while pending:
                done, pending = wait(pending, return_when=FIRST_COMPLETED)
                for fut in done:
                    on_result(fut.result())
        except BaseException:
            for fut in pending:
                fut.cancel()
            raise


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
