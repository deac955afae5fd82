"""User suites from YAML files: parsing and checking, with errors that name the file and task.

Format (``docs/design/benchmark.md``): a mapping with ``name``, ``description``,
``episode_time_limit_s`` (an episode's wall-time limit [s], 0: none) and ``tasks``,
each task a mapping with ``name``, ``env``, ``options``, ``policies``, ``forms``, ``seas`` and
``seeds`` or ``episodes``, ``max_episode_steps``, and for ``env: fleet`` also ``boats`` (fleet
sizes, default ``[2]``) and ``layouts`` (``bridge | platform``, default ``[bridge]``). Unknown
keys and bad values are ``ValueError``s listing what is allowed; policies are checked when the
suite is expanded (:func:`.suites.expand`; a fleet task's here too), env options when its envs
are first built. :func:`get_suite` resolves ``--suite``: a built-in suite's name or a file.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from typing import Any

from transboat_gym.envs.options import parse_form
from transboat_gym.validation import read_text_file

from . import tasks
from .suites import BUILTIN_SUITES, ENV_IDS, SEAS, Suite, SuiteTask, resolve_agents

__all__ = ["get_suite", "load"]

_COMMON_KEYS = (
    "name", "env", "options", "policies", "forms", "seas", "seeds", "episodes",
    "max_episode_steps",
)  # fmt: skip
# then each kind's own keys (a fleet's boats and layouts)
_TASK_KEYS = tuple(
    dict.fromkeys([*_COMMON_KEYS, *(k for t in tasks.TASKS.values() for k in t.suite_fields)])
)
_SUITE_KEYS = ("name", "description", "episode_time_limit_s", "tasks")


def _fail(where: str, msg: str) -> ValueError:
    return ValueError(f"{where}: {msg}")


def _str_list(value: Any, where: str, key: str, allowed: Sequence[str] | None = None) -> tuple:
    items = [value] if isinstance(value, str) else value
    if not isinstance(items, list) or not items or not all(isinstance(v, str) for v in items):
        raise _fail(where, f"{key} must be a non-empty list of strings, got {value!r}")
    if allowed is not None:
        bad = [v for v in items if v not in allowed]
        if bad:
            raise _fail(where, f"unknown {key} {bad!r}; valid ones are: {', '.join(allowed)}")
    if len(set(items)) != len(items):
        raise _fail(where, f"{key} lists a name twice: {items!r}")
    return tuple(items)


def _forms(value: Any, where: str) -> tuple[str, ...]:
    """Form names, or expansions in m (kept as their text, the rows' ``form``)."""
    items = value if isinstance(value, list) else [value]
    items = [
        str(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else v for v in items
    ]
    forms = _str_list(items, where, "forms")
    for f in forms:
        try:
            parse_form(float(f) if f.replace(".", "", 1).isdigit() else f)
        except ValueError as exc:
            raise _fail(where, str(exc)) from None
    return forms


def _task_from_dict(raw: Any, where: str) -> SuiteTask:
    if not isinstance(raw, Mapping):
        raise _fail(where, f"a task must be a mapping, got {type(raw).__name__}")
    unknown = sorted(set(raw) - set(_TASK_KEYS))
    if unknown:
        raise _fail(where, f"unknown key(s) {unknown}; valid ones are: {', '.join(_TASK_KEYS)}")
    kind = raw.get("env")
    by_id = {v: k for k, v in ENV_IDS.items()}
    kind = by_id.get(kind, kind)
    if kind not in ENV_IDS:
        raise _fail(
            where,
            f"unknown env {raw.get('env')!r}; valid ones are: "
            f"{', '.join([*ENV_IDS, *ENV_IDS.values()])}",
        )
    name = raw.get("name", kind)
    if not isinstance(name, str) or not name:
        raise _fail(where, f"name must be a non-empty string, got {name!r}")
    options = raw.get("options", {}) or {}
    if not isinstance(options, Mapping) or not all(isinstance(k, str) for k in options):
        raise _fail(where, f"options must be a mapping of option names, got {options!r}")
    task = tasks.get(kind)
    for other in tasks.TASKS.values():
        stray = [k for k in other.suite_fields if k in raw and k not in task.suite_fields]
        if stray:
            raise _fail(where, f"{stray} only apply to env {other.kind} ({other.description})")
    reserved = sorted(set(options) & set(task.reserved_options))
    if reserved:
        raise _fail(
            where,
            f"set {reserved} through the task's {task.reserved_fields}/max_episode_steps, "
            "not options",
        )
    if "policies" not in raw:
        raise _fail(where, "policies is required (e.g. [nmpc, pid])")
    policies = _str_list(raw["policies"], where, "policies")
    forms = _forms(raw.get("forms", ["contracted"]), where)
    seas = _str_list(raw.get("seas", ["calm"]), where, "seas", SEAS)
    if "seeds" in raw and "episodes" in raw:
        raise _fail(where, "give either seeds (a list) or episodes (a count), not both")
    if "seeds" in raw:
        seeds = raw["seeds"]
        if (
            not isinstance(seeds, list)
            or not seeds
            or not all(isinstance(s, int) and not isinstance(s, bool) and s >= 0 for s in seeds)
            or len(set(seeds)) != len(seeds)
        ):
            raise _fail(where, f"seeds must be a list of distinct integers >= 0, got {seeds!r}")
    else:
        n = raw.get("episodes", 1)
        if not isinstance(n, int) or isinstance(n, bool) or n < 1:
            raise _fail(where, f"episodes must be a positive integer, got {n!r}")
        seeds = list(range(n))
    own = task.parse_suite_fields(raw, seas, policies, where)
    steps = raw.get("max_episode_steps")
    if steps is not None and (not isinstance(steps, int) or isinstance(steps, bool) or steps < 1):
        raise _fail(where, f"max_episode_steps must be a positive integer, got {steps!r}")
    return SuiteTask(
        name=name,
        kind=kind,
        policies=policies,
        forms=forms,
        seas=seas,
        seeds=tuple(seeds),
        options=tuple(sorted(options.items())),
        max_episode_steps=steps,
        **own,
    )


def load(path: str) -> Suite:
    """A user suite from the YAML file ``path``; ``ValueError`` naming the file and task."""
    try:
        import yaml
    except ImportError:
        raise ValueError('YAML suites need PyYAML: pip install "transboat-gym[bench]"') from None
    if not os.path.exists(path):
        raise ValueError(f"suite file {path!r} does not exist")
    text = read_text_file(path, f"suite file {path!r}", "a YAML suite file")
    try:
        raw = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ValueError(f"suite file {path!r} is not valid YAML: {exc}") from None
    where = f"suite file {path!r}"
    if not isinstance(raw, Mapping):
        raise _fail(where, f"must hold a mapping with {', '.join(_SUITE_KEYS)}, got {raw!r}")
    unknown = sorted(set(raw) - set(_SUITE_KEYS))
    if unknown:
        raise _fail(where, f"unknown key(s) {unknown}; valid ones are: {', '.join(_SUITE_KEYS)}")
    tasks = raw.get("tasks")
    if not isinstance(tasks, list) or not tasks:
        raise _fail(where, "tasks must be a non-empty list")
    parsed = tuple(_task_from_dict(t, f"{where}, task {i}") for i, t in enumerate(tasks))
    names = [t.name for t in parsed]
    if len(set(names)) != len(names):
        raise _fail(where, f"task names must be distinct, got {names}")
    default = os.path.splitext(os.path.basename(path))[0]
    name = raw.get("name", default)
    if not isinstance(name, str) or not name:
        raise _fail(where, f"name must be a non-empty string, got {name!r}")
    limit = raw.get("episode_time_limit_s")
    if limit is not None and (
        not isinstance(limit, (int, float)) or isinstance(limit, bool) or not 0 <= limit < math.inf
    ):
        raise _fail(
            where,
            f"episode_time_limit_s must be a number of seconds >= 0 (0: no limit), got {limit!r}",
        )
    return Suite(
        name,
        parsed,
        str(raw.get("description", "")),
        episode_time_limit_s=None if limit is None else float(limit),
    )


def get_suite(name_or_path: str) -> Suite:
    """A built-in suite by name, or a user suite from a YAML file; agents resolved."""
    if name_or_path in BUILTIN_SUITES:
        suite = BUILTIN_SUITES[name_or_path]()
    elif name_or_path.endswith((".yaml", ".yml")) or os.path.isfile(name_or_path):
        suite = load(name_or_path)
    else:
        raise ValueError(
            f"unknown suite {name_or_path!r}; valid ones are: {', '.join(BUILTIN_SUITES)}, "
            "or the path of a YAML suite file"
        )
    return resolve_agents(suite)
