"""Benchmark suites: what to run, declared as data.

A :class:`Suite` is a name and a tuple of :class:`SuiteTask`; a task is one env with fixed options
crossed with policies x forms x sea states x seeds. :func:`expand` turns a suite into its
:class:`EpisodeSpec` list, each episode keyed by a stable id (suite, task, policy, form, sea,
seed; a fleet's also its size and layout), and :func:`config_hash` fingerprints everything that
changes the results, so a resumed run can tell that its ``episodes.jsonl`` came from the same
configuration. What depends on a task's kind (its env, its axes, its episodes) is its record in
:mod:`.tasks`.

Built in: ``paper`` (the paper's experiments, the default), ``quick`` (a smoke version) and
``fleet`` (1, 2 and 4 boats building the 6-block bridge and platform, :mod:`.fleet`); any other
suite comes from a YAML file (:mod:`.suite_file`, which also resolves a ``--suite`` name:
:func:`.suite_file.get_suite`; format in ``docs/design/benchmark.md``).
The policy token :data:`SHIPPED_AGENT` stands for "the shipped agent for this task, if one is
shipped": it expands to the names :func:`agents.available` lists for the task, or to nothing
with a note.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field, replace
from typing import Any

from . import registry, tasks

__all__ = [
    "BUILTIN_SUITES",
    "ENV_IDS",
    "SEAS",
    "SHIPPED_AGENT",
    "EpisodeSpec",
    "Suite",
    "SuiteTask",
    "config_hash",
    "expand",
    "resolve_agents",
]

#: task kind -> env id (from :data:`.tasks.TASKS`)
ENV_IDS: dict[str, str] = {kind: task.env_id for kind, task in tasks.TASKS.items()}
SEAS = ("calm", "turbulent")
SHIPPED_AGENT = "shipped-agent"
#: bumped whenever a change to the benchmark changes what an episode record means
FORMAT_VERSION = 1


@dataclass(frozen=True)
class SuiteTask:
    """One env crossed with policies x forms x seas x seeds.

    ``name`` is the row's ``task`` in ``summary.json`` (e.g. ``tracking-square``); ``kind`` is
    ``tracking | docking | bridge | fleet`` (:data:`.tasks.TASKS`); ``options`` are the env's
    other options (``trajectory``, ``fidelity``, ``n_blocks``...); ``max_episode_steps``
    ``None`` keeps the env's default.
    A ``fleet`` task also crosses ``boats`` (fleet sizes) x ``layouts`` (``bridge | platform``);
    the other kinds leave both empty.
    """

    name: str
    kind: str
    policies: tuple[str, ...]
    forms: tuple[str, ...]
    seas: tuple[str, ...]
    seeds: tuple[int, ...]
    options: tuple[tuple[str, Any], ...] = ()
    max_episode_steps: int | None = None
    boats: tuple[int, ...] = ()
    layouts: tuple[str, ...] = ()

    @property
    def env_id(self) -> str:
        return tasks.get(self.kind).env_id

    def as_dict(self) -> dict[str, Any]:
        d = {
            "name": self.name,
            "env": self.kind,
            "options": dict(self.options),
            "policies": list(self.policies),
            "forms": list(self.forms),
            "seas": list(self.seas),
            "seeds": list(self.seeds),
            "max_episode_steps": self.max_episode_steps,
        }
        # only a kind's own fields (a fleet's boats, layouts): the others keep their hashes
        for name in tasks.get(self.kind).suite_fields:
            d[name] = list(getattr(self, name))
        return d


@dataclass(frozen=True)
class Suite:
    name: str
    tasks: tuple[SuiteTask, ...]
    description: str = ""
    #: what :func:`resolve_agents` left out, for the report
    notes: tuple[str, ...] = field(default=())
    #: an episode's wall-time limit [s] (0: none; ``None``: the runner's default); not part of
    #: the configuration hash, as it changes no finished episode's result
    episode_time_limit_s: float | None = None


@dataclass(frozen=True)
class EpisodeSpec:
    """One episode: everything a worker needs, and nothing that differs between workers.

    ``boats`` and ``layout`` are a fleet episode's (``None`` for the other kinds); they join its
    id and row key only there, so the other episodes keep their ids.
    """

    suite: str
    task: str
    kind: str
    policy: str
    form: str
    sea: str
    seed: int
    options: tuple[tuple[str, Any], ...]
    max_episode_steps: int | None
    config: str
    boats: int | None = None
    layout: str | None = None

    def _own_fields(self) -> list[Any]:
        return [getattr(self, name) for name in tasks.get(self.kind).spec_fields]

    @property
    def id(self) -> str:
        fields = [self.suite, self.task, self.policy, self.form, self.sea, self.seed]
        return json.dumps(fields + self._own_fields())

    @property
    def row_key(self) -> tuple:
        """``(task, policy, form, sea)``, and the kind's own fields after them (a fleet's
        ``(boats, layout)``)."""
        return (self.task, self.policy, self.form, self.sea, *self._own_fields())

    @property
    def env_id(self) -> str:
        return tasks.get(self.kind).env_id


# ---------------------------------------------------------------------- built-in suites
def _paper() -> Suite:
    tracking = tuple(
        SuiteTask(
            name=f"tracking-{traj}",
            kind="tracking",
            policies=("nmpc", "pid", SHIPPED_AGENT),
            forms=("contracted", "expanded"),
            seas=("calm",),
            seeds=tuple(range(5)),
            options=(("trajectory", traj),),
        )
        for traj in ("circle", "square", "hourglass")
    )
    docking = SuiteTask(
        name="docking",
        kind="docking",
        policies=("nmpc", SHIPPED_AGENT),
        forms=("contracted", "expanded"),
        seas=SEAS,
        seeds=tuple(range(20)),  # "Each test is repeated 20 times."
    )
    bridge = SuiteTask(
        name="bridge",
        kind="bridge",
        policies=("nmpc",),
        forms=("free",),  # Algorithm 1 contracts to deliver and expands to pick up and place
        seas=("calm",),
        seeds=tuple(range(5)),
        options=(("n_blocks", 6),),
    )
    return Suite(
        "paper",
        (*tracking, docking, bridge),
        "the paper's tracking, docking and bridge experiments in simulation",
    )


def _quick() -> Suite:
    return Suite(
        "quick",
        (
            SuiteTask(
                name="tracking-square",
                kind="tracking",
                policies=("nmpc", "pid"),
                forms=("contracted", "expanded"),
                seas=("calm",),
                seeds=(0,),
                options=(("trajectory", "square"),),
                max_episode_steps=300,
            ),
            SuiteTask(
                name="docking",
                kind="docking",
                policies=("nmpc",),
                forms=("contracted", "expanded"),
                seas=SEAS,
                seeds=(0, 1),
            ),
            SuiteTask(
                name="bridge",
                kind="bridge",
                policies=("nmpc",),
                forms=("free",),
                seas=("calm",),
                seeds=(0,),
                options=(("n_blocks", 2),),
            ),
        ),
        "a smoke version of the paper suite (under a minute)",
    )


def _fleet() -> Suite:
    return Suite(
        "fleet",
        (
            SuiteTask(
                name="fleet",
                kind="fleet",
                policies=("fleet-pid",),
                forms=("contracted",),
                seas=("calm",),
                seeds=tuple(range(20)),
                options=(("n_blocks", 6),),  # the platform: 2 rows x 3 (design.platform_rows)
                boats=(1, 2, 4),
                layouts=("bridge", "platform"),
            ),
        ),
        "1, 2 and 4 boats (baselines.FleetPlanner, PID) building the 6-block bridge and "
        "platform: build time, collisions, energy and the scaling against one boat",
    )


BUILTIN_SUITES = {"paper": _paper, "quick": _quick, "fleet": _fleet}


# ---------------------------------------------------------------------- agents, expansion
def resolve_agents(suite: Suite) -> Suite:
    """Replace :data:`SHIPPED_AGENT` by the shipped agents for each task (or drop it, noted)."""
    tasks, notes = [], list(suite.notes)
    for task in suite.tasks:
        if SHIPPED_AGENT not in task.policies:
            tasks.append(task)
            continue
        shipped = registry.shipped_agents(task.kind)
        if not shipped:
            notes.append(
                f"{task.name}: no shipped agent for the {task.kind} task (agents.available() "
                'lists none, or stable-baselines3 is missing: pip install "transboat-gym[rl]"); '
                "its rows are skipped"
            )
        policies: list[str] = []
        for p in task.policies:
            policies.extend(shipped if p == SHIPPED_AGENT else [p])
        tasks.append(replace(task, policies=tuple(dict.fromkeys(policies))))
    return replace(suite, tasks=tuple(tasks), notes=tuple(notes))


def config_hash(suite: Suite) -> str:
    """A fingerprint of everything that changes the results (not the notes or description)."""
    blob = json.dumps(
        {
            "format": FORMAT_VERSION,
            "suite": suite.name,
            "tasks": [t.as_dict() for t in suite.tasks],
        },
        sort_keys=True,
        default=repr,
    )
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def expand(suite: Suite) -> list[EpisodeSpec]:
    """Every episode of ``suite``, in report order; the policy names are checked here."""
    cfg = config_hash(suite)
    specs: list[EpisodeSpec] = []
    for task in suite.tasks:
        for fields in tasks.get(task.kind).episodes(task):
            specs.append(
                EpisodeSpec(
                    suite=suite.name,
                    task=task.name,
                    kind=task.kind,
                    options=task.options,
                    max_episode_steps=task.max_episode_steps,
                    config=cfg,
                    **fields,
                )
            )
    ids = [s.id for s in specs]
    if len(set(ids)) != len(ids):
        raise ValueError(f"suite {suite.name!r} lists an episode twice")
    return specs
