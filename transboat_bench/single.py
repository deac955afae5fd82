"""The single-boat tasks (tracking, docking, bridge): their env, their episode, their metrics.

:func:`run_episode` builds the spec's gymnasium env and policy, runs to the end and measures;
each task's final metrics come from its function here (:func:`tracking_metrics`,
:func:`docking_metrics`, :func:`bridge_metrics`), which :data:`.tasks.TASKS` pairs with the task.
Roll and pitch come from the env's ``info`` (``roll_rad``, ``pitch_rad``), and count only where
the plant simulates them.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterator, Mapping
from typing import Any

import numpy as np

from . import metrics as m
from . import registry
from .records import env_form, record, rounded, thin

__all__ = [
    "RESERVED_OPTIONS",
    "FinalMetrics",
    "bridge_metrics",
    "docking_metrics",
    "episodes",
    "make_env",
    "run_episode",
    "tracking_metrics",
]

#: options set by a suite task's own fields, never through ``options``
RESERVED_OPTIONS = ("form", "sea_state", "max_episode_steps", "render_mode")

#: ``final_metrics(info, err, dt)``: a task's metrics from the last ``info``, the position
#: errors ``err: (T,) [m]`` (empty where the env reports none) and the step ``dt [s]``
FinalMetrics = Callable[[dict[str, Any], np.ndarray, float], dict[str, float]]


def episodes(task: Any, check_policy: Callable[[str], None]) -> Iterator[dict[str, Any]]:
    """A suite task's episodes as spec fields: policies x forms x seas x seeds, in report order.

    Each policy name is checked by ``check_policy`` (the task's, :attr:`.tasks.Task.check_policy`)
    as its episodes come; a shipped agent runs only on the form it was trained for."""
    for policy in task.policies:
        check_policy(policy)
        trained_form = registry.agent_form(policy)
        for form in task.forms:
            if trained_form is not None and form != trained_form:
                continue  # a shipped agent runs on the form it was trained for
            for sea in task.seas:
                for seed in task.seeds:
                    yield {"policy": policy, "form": form, "sea": sea, "seed": int(seed)}


def make_env(spec: Any, obs_modes: Mapping[str, str]) -> Any:
    """The spec's gymnasium env, made with the observation its policy reads
    (:func:`.registry.obs_mode` over the task's built-ins' ``obs_modes``)."""
    import gymnasium as gym

    import transboat_gym  # noqa: F401 - registers the ids

    kwargs: dict[str, Any] = dict(spec.options)
    kwargs["form"] = env_form(spec.form)
    kwargs["sea_state"] = spec.sea
    mode = registry.obs_mode(spec.policy, obs_modes)
    if mode != "task":
        kwargs["obs_mode"] = mode
    if spec.max_episode_steps is not None:
        kwargs["max_episode_steps"] = spec.max_episode_steps
    return gym.make(spec.env_id, **kwargs)


def tracking_metrics(info: dict[str, Any], err: np.ndarray, dt: float) -> dict[str, float]:
    """``mae_m`` and ``max_err_m`` of the position errors (:func:`.metrics.tracking_errors`)."""
    mae, max_err = m.tracking_errors(err, dt)
    return {"mae_m": mae, "max_err_m": max_err}


def docking_metrics(info: dict[str, Any], err: np.ndarray, dt: float) -> dict[str, float]:
    """``success_rate`` (docked), ``time_s`` (to dock; NaN if not docked) and ``retries``."""
    ok = bool(info["docked"])
    return {
        "success_rate": float(ok),
        "time_s": float(info["time_s"]) if ok else math.nan,
        "retries": float(info["retries"]),
    }


def bridge_metrics(info: dict[str, Any], err: np.ndarray, dt: float) -> dict[str, float]:
    """``success_rate``, ``time_s`` (to build; NaN if unfinished), ``blocks_placed``,
    ``placement_err_m`` and ``energy_j`` from the last ``info``."""
    ok = bool(info["is_success"])
    return {
        "success_rate": float(ok),
        "time_s": float(info["time_s"]) if ok else math.nan,
        "blocks_placed": float(info["blocks_placed"]),
        "placement_err_m": float(info["placement_error_m"]),
        "energy_j": float(info["energy_j"]),
    }


def run_episode(
    spec: Any,
    controllers: Mapping[str, Callable[[Any], Any]],
    final_metrics: FinalMetrics,
    obs_modes: Mapping[str, str],
) -> dict[str, Any]:
    """Run ``spec``; its record for ``episodes.jsonl`` (metrics, traces for the plots, timing).

    ``controllers`` build the built-in ``nmpc`` and ``pid`` (:func:`.registry.make_policy`);
    ``final_metrics`` are the task's metrics beside the control effort and the attitude;
    ``obs_modes`` the observation each built-in reads (:func:`make_env`). The boat is read
    through its public description (``boat_spec``)."""
    t_wall = time.perf_counter()
    env = make_env(spec, obs_modes)
    boat = env.get_wrapper_attr("boat_spec")
    dt = float(boat.dt)
    has_attitude = boat.attitude
    obs, info = env.reset(seed=spec.seed)
    policy = registry.make_policy(spec.policy, spec.kind, spec.env_id, env, spec.seed, controllers)
    state, start = None, np.ones(1, dtype=bool)
    t, qs, thrust, err, att, blocks, lexp = [], [], [], [], [], [], []
    terminated = truncated = False
    while not (terminated or truncated):
        action, state = policy.predict(obs, state, start, deterministic=True)
        start = np.zeros(1, dtype=bool)
        obs, _, terminated, truncated, info = env.step(action)
        t.append(info["time_s"])
        qs.append(info["q"])  # x, y for the trace; u, v for the peak speed
        thrust.append(info["thrust_n"])
        lexp.append(info["expansion_m"])
        if "position_error_m" in info:
            err.append(info["position_error_m"])
        if has_attitude:
            att.append((info["roll_rad"], info["pitch_rad"]))
        if "blocks_placed" in info:
            blocks.append(info["blocks_placed"])
    env.close()

    t_a, thrust_a = np.asarray(t), np.asarray(thrust)
    rec: dict[str, float | None] = {"effort": m.control_effort(thrust_a, dt)}
    rec.update(final_metrics(info, np.asarray(err), dt))
    att_a = np.asarray(att, dtype=np.float64).reshape(-1, 2)
    if has_attitude:
        rec["roll_amp_deg"] = m.oscillation_amplitude_deg(att_a[:, 0])
        rec["pitch_amp_deg"] = m.oscillation_amplitude_deg(att_a[:, 1])

    keep = thin(len(t_a))
    q_a = np.asarray(qs, dtype=np.float64).reshape(-1, 6)
    trace: dict[str, Any] = {
        "t": rounded(t_a[keep], 3),
        "x": rounded(q_a[keep, 0], 4),
        "y": rounded(q_a[keep, 1], 4),
        "uTu": rounded(np.einsum("ij,ij->i", thrust_a, thrust_a)[keep], 3),
        "expansion_m": rounded(np.asarray(lexp)[keep], 4),
    }
    path = boat.geometry.get("reference")
    if err:
        trace["err_m"] = rounded(np.asarray(err)[keep], 9)
        if path is not None:  # a fixed path (a random one is new every episode)
            ref = np.asarray(path.points)
            trace["ref_xy"] = rounded(ref[thin(len(ref))], 4)
    if has_attitude:
        trace["roll_deg"] = rounded(np.degrees(att_a[keep, 0]), 4)
        trace["pitch_deg"] = rounded(np.degrees(att_a[keep, 1]), 4)
    if blocks:
        trace["blocks_placed"] = np.asarray(blocks)[keep].astype(int).tolist()
    extent = 0.0 if path is None else float(np.hypot(*np.asarray(path.points).T).max())
    failed = m.failures(  # over the whole episode: its physically possible bounds
        rec, error_limit=m.error_limit_m(extent),
        peak_speed_mps=float(np.hypot(q_a[:, 3], q_a[:, 4]).max(initial=0.0)),
    )  # fmt: skip
    return record(spec, len(t_a), bool(terminated), rec, t_wall, trace, invalid=failed)
