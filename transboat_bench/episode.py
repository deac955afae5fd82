"""One benchmark episode: the unit of work a worker runs, whatever the task's kind.

:func:`run_episode` runs a spec through its task's runner (:attr:`.tasks.Task.run`: one boat,
:func:`.single.run_episode`; several, :func:`.fleet.run_fleet_episode`); it depends on its
:class:`.suites.EpisodeSpec` only (the env is reset with the spec's seed, the policy is built
fresh), so an episode's record is the same in whatever process, and after whatever other
episodes, it runs. :func:`check_envs` builds each distinct env once before anything runs.
"""

from __future__ import annotations

import time
from typing import Any

from . import records, tasks
from .suites import EpisodeSpec

__all__ = ["EpisodeError", "check_envs", "make_env", "run_episode"]


def make_env(spec: EpisodeSpec) -> Any:
    """The spec's env: a gymnasium env, or for a fleet the ``construction_v0`` parallel env."""
    return tasks.get(spec.kind).make_env(spec)


def check_envs(specs: list[EpisodeSpec]) -> None:
    """Build each distinct env of ``specs`` once, so a bad option fails before anything runs."""
    seen = set()
    for spec in specs:
        key = repr((spec.env_id, spec.form, spec.sea, spec.options, spec.max_episode_steps,
                    spec.boats, spec.layout))  # fmt: skip
        if key in seen:
            continue
        seen.add(key)
        what = spec.env_id + tasks.get(spec.kind).describe(spec)
        try:
            make_env(spec).close()
        except (ValueError, TypeError) as exc:
            raise ValueError(f"task {spec.task!r} ({what}): {exc}") from None


class EpisodeError(RuntimeError):
    """An episode raised: the message names the episode and the cause."""


def run_episode(spec: EpisodeSpec) -> dict[str, Any]:
    """Run ``spec``; its record for ``episodes.jsonl`` (metrics, traces for the plots, timing).

    Any exception (a policy's bug, an env's ``ValueError``) is an :class:`EpisodeError` that
    names the episode. A ``SystemExit`` (a policy calling ``sys.exit``) does not end the run: it
    gives the episode's failed record (:func:`.records.failed`), naming the policy.
    """
    t0 = time.perf_counter()
    try:
        return tasks.get(spec.kind).run(spec)
    except SystemExit as exc:
        return records.failed(
            spec,
            f"policy {spec.policy!r} raised SystemExit({exc.code!r}) in episode {spec.id}",
            time.perf_counter() - t0,
        )
    except Exception as exc:
        raise EpisodeError(f"episode {spec.id} failed: {type(exc).__name__}: {exc}") from exc
