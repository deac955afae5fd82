"""The task registry: one :class:`Task` record per kind of benchmark task, looked up by kind.

A suite task's ``kind`` (``tracking | docking | bridge | fleet``) names a record of
:data:`TASKS`: its env id, its built-in policies and how a policy name is checked, how a suite
task expands into episodes, its env, its episode runner (:mod:`.single` or :mod:`.fleet`), and
what it adds to a suite file, an episode's id and the summary. Everything in the benchmark that
depends on the kind reads it here, so a new kind is one record, not a switch in every module.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from functools import partial
from types import MappingProxyType
from typing import Any

from . import fleet, registry, single

__all__ = ["TASKS", "Task", "get"]


def _no_fields(*args: Any) -> dict[str, Any]:
    return {}


def _nothing(spec: Any) -> str:
    return ""


@dataclass(frozen=True)
class Task:
    """What the benchmark knows about one kind of task.

    ``spec`` below is an :class:`.suites.EpisodeSpec`, ``suite_task`` a :class:`.suites.SuiteTask`.
    """

    #: the suite files' ``env`` name and :attr:`.suites.SuiteTask.kind`
    kind: str
    #: the env the task runs (a gymnasium id, or ``construction_v0``)
    env_id: str
    #: what the task is, for messages (``a fleet of boats``)
    description: str
    #: its built-in policy names (besides ``module:Class`` and, for one boat, agents)
    policies: tuple[str, ...]
    #: ``check_policy(name)``: ``ValueError`` listing the valid names unless ``name`` resolves
    check_policy: Callable[[str], None]
    #: ``episodes(suite_task)``: each episode's spec fields (policy, form, sea, seed, and
    #: :attr:`spec_fields`), in report order; checks the policies and the task's own fields
    episodes: Callable[[Any], Iterator[dict[str, Any]]]
    #: ``make_env(spec)``: the episode's env (``ValueError``/``TypeError`` on a bad option)
    make_env: Callable[[Any], Any]
    #: ``run(spec)``: the episode's record for ``episodes.jsonl``
    run: Callable[[Any], dict[str, Any]]
    #: the env's default episode length [steps], for the runner's cost estimate
    default_steps: int
    #: ``step_cost(spec)``: a step's relative cost (1 for one boat)
    step_cost: Callable[[Any], float]
    #: options set through the suite task's own fields, never through ``options``
    reserved_options: tuple[str, ...]
    #: those fields, for the message that rejects a reserved option
    reserved_fields: str
    #: the :class:`.suites.SuiteTask` fields this kind crosses besides the common ones (and the
    #: suite file's keys that set them)
    suite_fields: tuple[str, ...] = ()
    #: the :class:`.suites.EpisodeSpec` fields that join an episode's id and row key
    spec_fields: tuple[str, ...] = ()
    #: ``parse_suite_fields(raw, seas, policies, where)``: :attr:`suite_fields` from a suite
    #: file's task mapping, checked
    parse_suite_fields: Callable[..., dict[str, Any]] = _no_fields
    #: ``describe(spec)``: the env beyond its id, for messages (``, 2 boats, bridge``)
    describe: Callable[[Any], str] = _nothing
    #: ``summarize(suite, rows)``: the task's object in ``summary.json`` under
    #: :attr:`summary_key` (``None``: nothing to add)
    summarize: Callable[[Any, list[dict[str, Any]]], dict[str, Any] | None] | None = None
    summary_key: str | None = None
    #: the env's ``obs_mode`` each built-in policy reads where it is not the task observation
    #: (the tracking NMPC: ``"controller"``)
    obs_modes: Mapping[str, str] = field(default_factory=lambda: MappingProxyType({}))
    #: one of the paper's single-boat experiments: a suite with a task of this kind gets the
    #: paper comparison, with the boat's Table I figures measured once per run (:mod:`.table_i`)
    paper_experiment: bool = True


# ---------------------------------------------------------------------- one boat
def _tracking_nmpc(env: Any) -> Any:
    import baselines

    # as benchmarks/bench_nmpc.py: a failed solve applies its best iterate
    return baselines.NMPC(env, on_failure="apply")


def _tracking_pid(env: Any) -> Any:
    import baselines

    return baselines.PID(env)


def _planner(env: Any, planner: str, pid: bool) -> Any:
    import baselines

    cls = getattr(baselines, planner)
    return cls(env, controller="pid") if pid else cls(env)


def _planners(planner: str) -> dict[str, Callable[[Any], Any]]:
    """``nmpc`` and ``pid``: ``baselines.<planner>`` with its NMPC or ``controller="pid"``."""
    return {
        "nmpc": partial(_planner, planner=planner, pid=False),
        "pid": partial(_planner, planner=planner, pid=True),
    }


def _check_single(name: str, kind: str) -> None:
    fleet_only = [p for p in fleet.POLICIES if p not in registry.BUILTINS]
    if name in fleet_only:
        raise ValueError(
            f"policy {name!r} drives a fleet (env: fleet) only; valid ones for the {kind} task "
            f"are: {registry.valid_names(kind)}"
        )
    registry.check_name(name, kind)


def _one_boat(spec: Any) -> float:
    return 1.0


def _single_boat(
    kind: str,
    env_id: str,
    description: str,
    controllers: Mapping[str, Callable[[Any], Any]],
    final_metrics: single.FinalMetrics,
    default_steps: int,
    obs_modes: Mapping[str, str] = MappingProxyType({}),
) -> Task:
    check = partial(_check_single, kind=kind)
    return Task(
        kind=kind,
        env_id=env_id,
        description=description,
        policies=registry.BUILTINS,
        check_policy=check,
        episodes=partial(single.episodes, check_policy=check),
        make_env=partial(single.make_env, obs_modes=obs_modes),
        run=partial(
            single.run_episode,
            controllers=controllers,
            final_metrics=final_metrics,
            obs_modes=obs_modes,
        ),
        default_steps=default_steps,
        step_cost=_one_boat,
        reserved_options=single.RESERVED_OPTIONS,
        reserved_fields="forms/seas",
        obs_modes=MappingProxyType(dict(obs_modes)),
    )


# ---------------------------------------------------------------------- the registry
_ALL = (
    _single_boat(
        "tracking",
        "TransBoat/Tracking-v0",
        "one boat following a reference path",
        {"nmpc": _tracking_nmpc, "pid": _tracking_pid},
        single.tracking_metrics,
        1000,
        {"nmpc": "controller"},  # the NMPC reads the measured state and the reference window
    ),
    _single_boat(
        "docking",
        "TransBoat/Docking-v0",
        "one boat docking",
        _planners("DockingPlanner"),
        single.docking_metrics,
        400,
    ),
    _single_boat(
        "bridge",
        "TransBoat/Bridge-v0",
        "one boat building a bridge",
        _planners("BridgePlanner"),
        single.bridge_metrics,
        3000,
    ),
    Task(
        kind="fleet",
        env_id="construction_v0",  # the PettingZoo env transboat_gym.multiagent.construction_v0
        description="a fleet of boats",
        policies=tuple(fleet.POLICIES),
        check_policy=fleet.check_policy,
        episodes=fleet.episodes,
        make_env=fleet.make_env,
        run=fleet.run_fleet_episode,
        default_steps=3000,
        step_cost=fleet.step_cost,
        reserved_options=fleet.RESERVED_OPTIONS,
        reserved_fields="boats/layouts/forms",
        suite_fields=("boats", "layouts"),
        spec_fields=("boats", "layout"),
        parse_suite_fields=fleet.parse_suite_fields,
        describe=fleet.describe,
        summarize=fleet.scaling,
        summary_key="fleet",
        paper_experiment=False,
    ),
)
#: task kind -> its record, in the order the suite files' messages list them
TASKS: Mapping[str, Task] = MappingProxyType({t.kind: t for t in _ALL})


def get(kind: str) -> Task:
    """The record of task ``kind``; ``ValueError`` listing the valid kinds."""
    try:
        return TASKS[kind]
    except (KeyError, TypeError):
        raise ValueError(
            f"unknown task kind {kind!r}; valid ones are: {', '.join(TASKS)}"
        ) from None
