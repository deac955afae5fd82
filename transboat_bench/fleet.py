"""The ``fleet`` task: several boats building a structure (``construction_v0``), measured.

A fleet task crosses ``boats`` (fleet sizes) x ``layouts`` (``bridge | platform``) with the usual
policies x forms x seeds (calm water only: the multi-boat env simulates no waves). Its episode,
:func:`run_fleet_episode`, drives ``construction_v0.parallel_env(n_boats, n_blocks, layout)``
with a fleet policy (:data:`POLICIES`) until every agent is done, and reports

* ``build_time_s``: the env's time when the structure was complete (successful episodes only);
* ``success_rate``: 1 when every slot is filled, else 0;
* ``blocks_placed``: blocks attached at the end (an unfinished build counts what it placed);
* ``collisions``: boat-boat contact onsets (:func:`contact_onsets`), summed over the boats;
* ``energy_j``: the fleet's thruster energy, summed over the boats.

:func:`scaling` turns a summary's fleet rows into the build-time scaling against one boat and
the issue's target (4 boats build the 6-block bridge in at most 0.4x one boat's time, with no
boat-boat collision over 20 seeded episodes), reported, never forced.
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterator, Mapping
from typing import Any

import numpy as np

from .records import env_form, record, rounded, thin
from .registry import class_of, is_class_ref

__all__ = [
    "LAYOUTS",
    "MAX_BOATS",
    "POLICIES",
    "TARGET_BOATS",
    "TARGET_EPISODES",
    "TARGET_RATIO",
    "check_policy",
    "check_task",
    "contact_onsets",
    "describe",
    "episodes",
    "make_env",
    "make_policy",
    "parse_suite_fields",
    "run_fleet_episode",
    "scaling",
    "step_cost",
]

#: fleet policy name -> FleetPlanner's controller (``None``: a reference policy)
POLICIES: dict[str, str | None] = {
    "fleet-pid": "pid",
    "fleet-nmpc": "nmpc",
    "zero": None,
    "random": None,
}
LAYOUTS = ("bridge", "platform")
#: as ``transboat_gym.multiagent.core.MAX_BOATS`` (not imported: suites load without pettingzoo)
MAX_BOATS = 8
#: options set by the fleet task's own fields, never through ``options``
RESERVED_OPTIONS = ("n_boats", "layout", "form", "max_cycles", "render_mode", "sea_state")
DEFAULT_MAX_CYCLES = 6000  # construction_v0.DEFAULT_MAX_CYCLES
#: the issue's target: TARGET_BOATS boats on the 6-block bridge within TARGET_RATIO of one boat
TARGET_BOATS, TARGET_BLOCKS, TARGET_RATIO, TARGET_EPISODES = 4, 6, 0.4, 20


# ---------------------------------------------------------------------- checks
def check_policy(name: Any) -> None:
    """``ValueError`` (listing the valid names) unless ``name`` is a fleet policy."""
    if not isinstance(name, str) or not name:
        raise ValueError(f"a policy must be a non-empty name, got {name!r}")
    if name in POLICIES:
        return
    if _is_class_ref(name):
        class_of(name)
        return
    raise ValueError(
        f"unknown fleet policy {name!r}; valid ones are: {', '.join(POLICIES)} "
        "(fleet-pid / fleet-nmpc: baselines.FleetPlanner with that controller), or "
        "'module:Class' (built as Class(env), with act(observations) -> actions)"
    )


def check_task(boats: Any, layouts: Any, seas: Any, where: str) -> None:
    """``ValueError`` naming ``where`` unless the fleet sizes, layouts and seas are valid."""
    if (
        not isinstance(boats, (list, tuple))
        or not boats
        or not all(isinstance(k, int) and not isinstance(k, bool) for k in boats)
    ):
        raise ValueError(f"{where}: boats must be a non-empty list of integers, got {boats!r}")
    bad = [k for k in boats if not 1 <= k <= MAX_BOATS]
    if bad:
        raise ValueError(
            f"{where}: boats {bad} out of range; a fleet has 1..{MAX_BOATS} boats "
            "(construction_v0's n_boats)"
        )
    if len(set(boats)) != len(boats):
        raise ValueError(f"{where}: boats lists a fleet size twice: {list(boats)!r}")
    if (
        not isinstance(layouts, (list, tuple))
        or not layouts
        or not all(isinstance(v, str) for v in layouts)
    ):
        raise ValueError(f"{where}: layouts must be a non-empty list of names, got {layouts!r}")
    bad = [v for v in layouts if v not in LAYOUTS]
    if bad:
        raise ValueError(f"{where}: unknown layouts {bad!r}; valid ones are: {', '.join(LAYOUTS)}")
    if len(set(layouts)) != len(layouts):
        raise ValueError(f"{where}: layouts lists a name twice: {list(layouts)!r}")
    if any(s != "calm" for s in seas):
        raise ValueError(
            f"{where}: the fleet task runs in calm water only (construction_v0 simulates no "
            f"waves), got seas {list(seas)!r}"
        )


def _is_class_ref(name: str) -> bool:
    mod, sep, cls = name.partition(":")
    return bool(sep and mod and cls)


# ---------------------------------------------------------------------- suites and episodes
def parse_suite_fields(
    raw: Mapping[str, Any], seas: tuple[str, ...], policies: tuple[str, ...], where: str
) -> dict[str, Any]:
    """A suite file task's ``boats`` (default ``[2]``) and ``layouts`` (default ``[bridge]``),
    checked with its seas and policies; ``ValueError`` naming ``where``."""
    boats = raw.get("boats", [2])
    boats = [boats] if isinstance(boats, int) else boats
    layouts = raw.get("layouts", ["bridge"])
    layouts = [layouts] if isinstance(layouts, str) else layouts
    check_task(boats, layouts, seas, where)
    for policy in policies:
        try:
            check_policy(policy)
        except ValueError as exc:
            raise ValueError(f"{where}: {exc}") from None
    return {"boats": tuple(boats), "layouts": tuple(layouts)}


def episodes(task: Any) -> Iterator[dict[str, Any]]:
    """A fleet suite task's episodes as spec fields: policies x layouts x boats x forms x seas x
    seeds (calm water), after checking its fleet sizes, layouts, seas and policies."""
    check_task(list(task.boats), list(task.layouts), task.seas, f"task {task.name!r}")
    for policy in task.policies:
        check_policy(policy)
    for policy in task.policies:
        for layout in task.layouts:
            for boats in task.boats:
                for form in task.forms:
                    for sea in task.seas:
                        for seed in task.seeds:
                            yield {"policy": policy, "form": form, "sea": sea, "seed": int(seed),
                                   "boats": int(boats), "layout": layout}  # fmt: skip


def describe(spec: Any) -> str:
    """What a fleet episode's env is beyond its id, for error messages: ``, 2 boats, bridge``."""
    return f", {spec.boats} boats, {spec.layout}"


def step_cost(spec: Any) -> float:
    """A fleet step's relative cost: more with more boats (larger fleets may not finish)."""
    return 0.5 + 0.5 * (spec.boats or 1)


# ---------------------------------------------------------------------- env and policies
def obs_mode(name: str) -> str:
    """The env's ``obs_mode`` fleet policy ``name`` reads: the fleet planners' controller
    observation (``FleetPlanner.obs_mode``), a ``module:Class``'s own ``obs_mode`` class
    attribute, else the task observation."""
    if name in POLICIES:
        return "controller"
    if is_class_ref(name):
        return str(getattr(class_of(name), "obs_mode", "task"))
    return "task"


def make_env(spec: Any) -> Any:
    """The spec's ``construction_v0.parallel_env``, made with the observation its policy reads
    (:func:`obs_mode`; ``ValueError`` if pettingzoo is missing)."""
    try:
        from transboat_gym.multiagent import construction_v0
    except ImportError as exc:
        raise ValueError(
            f'the fleet task needs the multi-agent extra: pip install "transboat-gym[marl]" ({exc})'
        ) from None
    kwargs: dict[str, Any] = dict(spec.options)
    kwargs["form"] = env_form(spec.form)
    if spec.max_episode_steps is not None:
        kwargs["max_cycles"] = spec.max_episode_steps
    mode = obs_mode(spec.policy)
    if mode != "task":
        kwargs["obs_mode"] = mode
    return construction_v0.parallel_env(n_boats=spec.boats, layout=spec.layout, **kwargs)


class ZeroFleet:
    """No thrust, magnets off, for every live agent."""

    def __init__(self, env: Any) -> None:
        self.env = env

    def act(self, observations: dict[str, Any]) -> dict[str, np.ndarray]:
        return {a: np.zeros(self.env.action_space(a).shape, np.float32) for a in self.env.agents}


class RandomFleet:
    """Uniform actions in ``[-1, 1]`` per live agent, from a generator seeded with the seed."""

    def __init__(self, env: Any, seed: int) -> None:
        self.env = env
        self.rng = np.random.default_rng([seed, 0x7B, 0xF1])

    def act(self, observations: dict[str, Any]) -> dict[str, np.ndarray]:
        return {
            a: self.rng.uniform(-1.0, 1.0, self.env.action_space(a).shape).astype(np.float32)
            for a in self.env.agents
        }


def make_policy(name: str, env: Any, seed: int) -> Any:
    """Fleet policy ``name`` for ``env``: anything with ``act(observations) -> actions``."""
    check_policy(name)
    if name == "zero":
        return ZeroFleet(env)
    if name == "random":
        return RandomFleet(env, seed)
    if name in POLICIES:
        from baselines import FleetPlanner

        return FleetPlanner(env, controller=POLICIES[name])
    policy = class_of(name)(env)
    if not callable(getattr(policy, "act", None)):
        raise ValueError(f"fleet policy {name!r} has no act(observations) -> actions method")
    return policy


# ---------------------------------------------------------------------- metrics
def contact_onsets(contact: Any) -> int:
    """Boat-boat contact onsets in ``contact (T, K)`` (boat ``k`` touching another boat's hull or
    carried block at step ``t``): the steps where a boat goes from no contact to contact,
    summed over the boats; each boat starts out of contact. A collision of two boats is one
    onset for each of them, so 2; a contact held over many steps counts once."""
    c = np.asarray(contact, dtype=bool)
    if c.ndim == 1:
        c = c[:, None]
    if c.size == 0:
        return 0
    before = np.vstack([np.zeros((1, c.shape[1]), dtype=bool), c[:-1]])
    return int((c & ~before).sum())


def run_fleet_episode(spec: Any) -> dict[str, Any]:
    """The record of fleet episode ``spec`` (as :func:`.episode.run_episode`'s)."""
    t_wall = time.perf_counter()
    env = make_env(spec)
    K = int(env.unwrapped.boat_spec.geometry["n_boats"])
    obs, _ = env.reset(seed=spec.seed)
    policy = make_policy(spec.policy, env, spec.seed)
    t, blocks, energy, contact = [], [], [], []
    build_time = math.nan
    while env.agents:
        obs, _, _, _, _ = env.step(policy.act(obs))
        # the env's episode figures, not the infos: a boat that hit the wall (no agent any
        # more) still drifts as an obstacle another boat can run into
        fig = env.unwrapped.episode_figures()
        contact.append(fig.boat_contact)
        now = round(float(fig.time_s.max()), 6)  # the env sums dt: drop its float noise
        t.append(now)
        blocks.append(fig.blocks_placed)
        energy.append(float(fig.energy_j.sum()))
        if fig.success and not math.isfinite(build_time):
            build_time = now
    env.close()
    fig = env.unwrapped.episode_figures()
    contact_a = np.asarray(contact, dtype=bool).reshape(-1, K)
    rec = {
        "build_time_s": build_time if fig.success else math.nan,
        "success_rate": float(fig.success),
        "blocks_placed": float(fig.blocks_placed),
        "collisions": float(contact_onsets(contact_a)),
        "energy_j": float(fig.energy_j.sum()),
    }
    t_a = np.asarray(t)
    keep = thin(len(t_a))
    trace = {
        "t": rounded(t_a[keep], 3),
        "blocks_placed": np.asarray(blocks, dtype=int)[keep].tolist(),
        "energy_j": rounded(np.asarray(energy)[keep], 3),
        "boats_in_contact": contact_a.sum(axis=1)[keep].astype(int).tolist(),
    }
    return record(
        spec, len(t_a), fig.success, rec, t_wall, trace, boats=spec.boats, layout=spec.layout
    )


# ---------------------------------------------------------------------- scaling and target
def _mean(row: dict[str, Any], name: str) -> float | None:
    agg = row["metrics"].get(name)
    return None if agg is None else agg["mean"]


def scaling(suite: Any, rows: list[dict[str, Any]]) -> dict[str, Any] | None:
    """The ``fleet`` object of ``summary.json`` from its fleet rows (``None`` without any):

    ``scaling``: per fleet row its build time (mean of the successful episodes, 95 % CI),
    ``time_ratio`` (this mean over the one-boat row's of the same task, policy, form and
    layout), ``speedup`` (its inverse), the success rate, the collisions summed over the
    episodes and the mean fleet energy; ``targets``: the issue's target for each bridge task
    with one- and four-boat rows, with the measured numbers and whether it is met.
    """
    blocks = {t.name: int(dict(t.options).get("n_blocks", 6)) for t in suite.tasks}
    fleet_rows = [r for r in rows if "boats" in r]
    if not fleet_rows:
        return None
    index = {(r["task"], r["policy"], r["form"], r["layout"], r["boats"]): r for r in fleet_rows}
    entries = []
    for r in fleet_rows:
        key = (r["task"], r["policy"], r["form"], r["layout"])
        one = index.get((*key, 1))
        t_k = _mean(r, "build_time_s")
        t_1 = None if one is None else _mean(one, "build_time_s")
        ratio = None if t_k is None or t_1 is None or t_1 == 0 else t_k / t_1
        coll = _mean(r, "collisions")
        n_coll = r["metrics"].get("collisions", {}).get("n", r["episodes"])
        ci = r["metrics"].get("build_time_s", {}).get("ci95", [None, None])
        entries.append(
            {
                "task": r["task"],
                "policy": r["policy"],
                "form": r["form"],
                "layout": r["layout"],
                "blocks": blocks.get(r["task"], 6),
                "boats": r["boats"],
                "episodes": r["episodes"],
                "build_time_s": t_k,
                "build_time_ci95": list(ci),
                "time_ratio": ratio,
                "speedup": None if ratio is None or ratio == 0 else 1.0 / ratio,
                "success_rate": _mean(r, "success_rate"),
                "collisions": None if coll is None else round(coll * n_coll),
                "energy_j": _mean(r, "energy_j"),
            }
        )
    targets = []
    by_key = {(e["task"], e["policy"], e["form"], e["layout"], e["boats"]): e for e in entries}
    for e in entries:
        if e["layout"] != "bridge" or e["boats"] != TARGET_BOATS:
            continue
        one = by_key.get((e["task"], e["policy"], e["form"], "bridge", 1))
        if one is None:
            continue
        targets.append(_target(e, one))
    return {"scaling": entries, "targets": targets}


def _target(four: dict[str, Any], one: dict[str, Any]) -> dict[str, Any]:
    quantity = (
        f"{TARGET_BOATS} boats build the {TARGET_BLOCKS}-block bridge in <= {TARGET_RATIO:g}x "
        f"one boat's time, 0 boat-boat collisions over {TARGET_EPISODES} seeds"
    )
    ratio, coll = four["time_ratio"], four["collisions"]
    built = round((four["success_rate"] or 0.0) * four["episodes"])
    why = []
    if four["blocks"] != TARGET_BLOCKS:
        why.append(f"{four['blocks']} blocks, not {TARGET_BLOCKS}")
    if four["episodes"] < TARGET_EPISODES:
        why.append(f"{four['episodes']} episodes, not {TARGET_EPISODES}")
    if built < four["episodes"]:
        why.append(f"{TARGET_BOATS} boats finished {built}/{four['episodes']}")
    if ratio is None:
        why.append("no build-time ratio (an unfinished row)")
    elif ratio > TARGET_RATIO:
        why.append(f"time ratio {ratio:.3g} > {TARGET_RATIO:g}")
    if coll is None or coll > 0:
        why.append(f"{coll} collisions")
    met = not why
    t1 = "-" if one["build_time_s"] is None else f"{one['build_time_s']:.1f} s"
    tk = "-" if four["build_time_s"] is None else f"{four['build_time_s']:.1f} s"
    text = (
        f"{'met' if met else 'not met'}: {TARGET_BOATS} boats {tk} vs 1 boat {t1} "
        f"(ratio {'-' if ratio is None else f'{ratio:.3g}'}), built {built}/{four['episodes']}, "
        f"{coll} collisions over {four['episodes']} episodes"
        + ("" if met else f" ({'; '.join(why)})")
    )
    return {
        "quantity": quantity,
        "task": four["task"],
        "policy": four["policy"],
        "form": four["form"],
        "blocks": four["blocks"],
        "episodes": four["episodes"],
        "time_ratio": ratio,
        "collisions": coll,
        "met": met,
        "text": text,
    }
