"""Worker processes that can be stopped: a per-episode time limit, and no worker outlives the run.

:func:`run_pool` runs episodes in ``K`` spawned processes (not forked: CasADi, numba and BLAS
thread pools do not survive a fork), each with its own pipe, so that one worker can be stopped
without losing the others:

* an episode that runs past ``time_limit_s`` seconds of wall time (a policy that never
  returns) is recorded as failed (:func:`.records.failed`), its worker killed and replaced;
* a worker that ends mid-episode (a policy calling ``os._exit``, the OOM killer) gives a failed
  record naming the policy, the episode and the exit code, and is replaced;
* an episode that raises is an :class:`.episode.EpisodeError` in the parent, as in-process.

A worker dies with the run (``kill -9`` of ``transboat-bench`` included): on Linux it asks the
kernel for ``SIGKILL`` when its parent dies (``PR_SET_PDEATHSIG``); everywhere, a watchdog
thread ends it once its parent pid changes, and a worker waiting for work ends when its pipe
closes. Workers ignore ``SIGINT``: Ctrl-C reaches the parent, which stops them.
"""

from __future__ import annotations

import collections
import math
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from . import records
from .episode import EpisodeError, run_episode
from .suites import EpisodeSpec

__all__ = ["THREAD_VARS", "run_pool"]

THREAD_VARS = (
    "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS",
    "VECLIB_MAXIMUM_THREADS",
)  # fmt: skip

_PR_SET_PDEATHSIG = 1  # linux/prctl.h
#: how often a worker's watchdog checks that its parent is alive [s]
_WATCH_S = 0.5


def _die_with_parent(parent_pid: int) -> None:
    """End this process when ``parent_pid`` (the run) dies, however it dies."""
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL))
        except (OSError, AttributeError):
            pass  # the watchdog below still ends the worker

    def watch() -> None:
        while os.getppid() == parent_pid:
            time.sleep(_WATCH_S)
        os._exit(1)

    if os.getppid() != parent_pid:  # the parent died before we got here
        os._exit(1)
    threading.Thread(target=watch, name="transboat-bench-watchdog", daemon=True).start()


def _one_thread() -> None:
    """One thread for each numeric library (before they start pools)."""
    for var in THREAD_VARS:
        os.environ[var] = "1"
    try:
        import torch

        torch.set_num_threads(1)
    except ImportError:
        pass


def _worker_main(conn: Any, parent_pid: int) -> None:
    """A worker: runs the specs it receives and sends each outcome back, until told to stop."""
    _die_with_parent(parent_pid)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _one_thread()
    conn.send(("ready", None))
    while True:
        try:
            spec = conn.recv()
        except (EOFError, OSError):  # the run is gone
            return
        if spec is None:
            return
        try:
            outcome = ("done", run_episode(spec))
        except EpisodeError as exc:
            outcome = ("raised", str(exc))
        conn.send(outcome)


@dataclass
class _Worker:
    proc: Any
    conn: Any
    ready: bool = False
    spec: EpisodeSpec | None = None
    started: float = 0.0
    deadline: float = math.inf


def _start(ctx: Any) -> _Worker:
    parent_conn, child_conn = ctx.Pipe()
    # the child inherits these at spawn, before it imports numpy or numba
    saved = {v: os.environ.get(v) for v in THREAD_VARS}
    os.environ.update(dict.fromkeys(THREAD_VARS, "1"))
    try:
        proc = ctx.Process(
            target=_worker_main, args=(child_conn, os.getpid()), name="transboat-bench-worker",
            daemon=True,
        )  # fmt: skip
        proc.start()
    finally:
        for var, value in saved.items():
            if value is None:
                os.environ.pop(var, None)
            else:
                os.environ[var] = value
    child_conn.close()  # the worker holds the only other end: it sees EOF when we die
    return _Worker(proc, parent_conn)


def _stop(worker: _Worker) -> None:
    if worker.proc.is_alive():
        worker.proc.kill()
    worker.proc.join(10.0)
    worker.conn.close()


def _ended(code: int | None) -> str:
    if code is not None and code < 0:
        try:
            return f"killed by signal {signal.Signals(-code).name}"
        except ValueError:
            return f"killed by signal {-code}"
    return f"exit code {code}"


def run_pool(
    specs: Sequence[EpisodeSpec],
    on_result: Callable[[dict[str, Any]], None],
    workers: int,
    time_limit_s: float | None,
    clock: Callable[[], float] = time.monotonic,
) -> None:
    """Run ``specs`` in order over ``workers`` processes; ``on_result(record)`` in this process
    as each finishes (a failed record for an episode past ``time_limit_s`` [s of wall time,
    ``None``: no limit] or whose worker ended)."""
    import multiprocessing as mp
    from multiprocessing.connection import wait

    ctx = mp.get_context("spawn")
    todo = collections.deque(specs)
    pool: list[_Worker | None] = [_start(ctx) for _ in range(min(workers, len(todo)))]
    try:
        while todo or any(w.spec is not None for w in pool if w is not None):
            for w in pool:
                assert w is not None
                if w.ready and w.spec is None and todo:
                    w.spec = todo.popleft()
                    w.conn.send(w.spec)
                    w.started = clock()
                    w.deadline = w.started + time_limit_s if time_limit_s else math.inf
            first = min((w.deadline for w in pool), default=math.inf)
            timeout = None if first == math.inf else max(0.0, first - clock())
            wait([w.conn for w in pool] + [w.proc.sentinel for w in pool], timeout)
            for i, w in enumerate(pool):
                failure = _check(w, on_result, time_limit_s, clock)
                if failure is None:
                    continue
                spec = w.spec
                _stop(w)
                pool[i] = None
                if spec is None:  # died outside an episode: starting another would not help
                    raise RuntimeError(f"a benchmark worker process ended by itself ({failure})")
                on_result(records.failed(spec, failure, clock() - w.started))
                if todo:
                    pool[i] = _start(ctx)
            pool = [w for w in pool if w is not None]
    finally:
        pool = [w for w in pool if w is not None]
        for w in pool:
            if w.proc.is_alive() and w.spec is None:
                try:
                    w.conn.send(None)
                except OSError:
                    pass
        for w in pool:
            w.proc.join(5.0 if w.spec is None else 0.0)
            _stop(w)


def _check(
    w: _Worker,
    on_result: Callable[[dict[str, Any]], None],
    time_limit_s: float | None,
    clock: Callable[[], float],
) -> str | None:
    """Handle what worker ``w`` said; the reason its episode failed (it must be stopped), or
    ``None`` while it is well."""
    spec = w.spec
    try:
        while w.conn.poll():
            kind, payload = w.conn.recv()
            if kind == "ready":
                w.ready = True
            elif kind == "raised":
                w.spec, w.deadline = None, math.inf
                raise EpisodeError(payload)
            else:
                w.spec, w.deadline = None, math.inf
                on_result(payload)
            spec = w.spec
    except (EOFError, OSError):
        pass  # the worker ended: told below
    if not w.proc.is_alive() or w.conn.closed:
        w.proc.join(5.0)
        code = _ended(w.proc.exitcode)
        if spec is None:
            return code
        return f"policy {spec.policy!r} ended its worker process ({code}) in episode {spec.id}"
    if spec is not None and clock() >= w.deadline:
        return (
            f"policy {spec.policy!r} did not finish episode {spec.id} within the episode time "
            f"limit of {time_limit_s:g} s (--episode-time-limit); its worker was stopped"
        )
    return None
