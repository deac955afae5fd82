"""One benchmark episode: build the env and the policy, run to the end, measure.

:func:`run_episode` is the unit of work a worker runs; it depends on its :class:`EpisodeSpec`
only (the env is reset with the spec's seed, the policy is built fresh), so an episode's record
is the same in whatever process, and after whatever other episodes, it runs. Roll and pitch come
from the env's ``info`` (``roll_rad``, ``pitch_rad``), and count only where the plant simulates
them. A ``fleet`` episode (several boats, ``construction_v0``) runs
:func:`.fleet.run_fleet_episode`.
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

from . import metrics as m
from . import registry
from .suites import EpisodeSpec

__all__ = ["TRACE_POINTS", "EpisodeError", "check_envs", "env_form", "make_env", "run_episode"]

#: traces kept for the plots are thinned to at most this many samples
TRACE_POINTS = 400


def env_form(form: str) -> Any:
    """A suite's form name as the env's ``form`` option (a number in m stays a number)."""
    try:
        return float(form)
    except ValueError:
        return form


def _thin(n: int) -> np.ndarray:
    return np.unique(np.linspace(0, n - 1, min(n, TRACE_POINTS)).round().astype(int))


def _round(a: np.ndarray, digits: int = 5) -> list:
    return np.round(np.asarray(a, dtype=np.float64), digits).tolist()


def _nan_to_none(x: float) -> float | None:
    return None if x is None or not math.isfinite(x) else float(x)


def make_env(spec: EpisodeSpec) -> Any:
    """The spec's env: a gymnasium env, or for a fleet the ``construction_v0`` parallel env."""
    if spec.kind == "fleet":
        from .fleet import make_env as make_fleet_env

        return make_fleet_env(spec)
    import gymnasium as gym

    import transboat_gym  # noqa: F401 - registers the ids

    kwargs: dict[str, Any] = dict(spec.options)
    kwargs["form"] = env_form(spec.form)
    kwargs["sea_state"] = spec.sea
    if spec.max_episode_steps is not None:
        kwargs["max_episode_steps"] = spec.max_episode_steps
    return gym.make(spec.env_id, **kwargs)


def check_envs(specs: list[EpisodeSpec]) -> None:
    """Build each distinct env of ``specs`` once, so a bad option fails before anything runs."""
    seen = set()
    for spec in specs:
        key = repr((spec.env_id, spec.form, spec.sea, spec.options, spec.max_episode_steps,
                    spec.boats, spec.layout))  # fmt: skip
        if key in seen:
            continue
        seen.add(key)
        what = spec.env_id
        if spec.kind == "fleet":
            what += f", {spec.boats} boats, {spec.layout}"
        try:
            make_env(spec).close()
        except (ValueError, TypeError) as exc:
            raise ValueError(f"task {spec.task!r} ({what}): {exc}") from None


class EpisodeError(RuntimeError):
    """An episode raised: the message names the episode and the cause."""


def run_episode(spec: EpisodeSpec) -> dict[str, Any]:
    """Run ``spec``; its record for ``episodes.jsonl`` (metrics, traces for the plots, timing).

    Any exception (a policy's bug, an env's ``ValueError``) is an :class:`EpisodeError` that
    names the episode.
    """
    try:
        if spec.kind == "fleet":
            from .fleet import run_fleet_episode

            return run_fleet_episode(spec)
        return _run(spec)
    except Exception as exc:
        raise EpisodeError(f"episode {spec.id} failed: {type(exc).__name__}: {exc}") from exc


def _run(spec: EpisodeSpec) -> dict[str, Any]:
    t_wall = time.perf_counter()
    env = make_env(spec)
    core = env.unwrapped.core
    dt = float(core.dt)
    has_attitude = core.plant is not None and core.plant.attitude is not None
    obs, info = env.reset(seed=spec.seed)
    policy = registry.make_policy(spec.policy, spec.kind, spec.env_id, env, spec.seed)
    state, start = None, np.ones(1, dtype=bool)
    t, xy, thrust, err, att, blocks, lexp = [], [], [], [], [], [], []
    terminated = truncated = False
    while not (terminated or truncated):
        action, state = policy.predict(obs, state, start, deterministic=True)
        start = np.zeros(1, dtype=bool)
        obs, _, terminated, truncated, info = env.step(action)
        t.append(info["time_s"])
        xy.append(info["q"][:2])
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
    if spec.kind == "tracking":
        rec["mae_m"], rec["max_err_m"] = m.tracking_errors(np.asarray(err), dt)
    elif spec.kind == "docking":
        ok = bool(info["docked"])
        rec["success_rate"] = float(ok)
        rec["time_s"] = float(info["time_s"]) if ok else math.nan
        rec["retries"] = float(info["retries"])
    else:
        ok = bool(info["is_success"])
        rec["success_rate"] = float(ok)
        rec["time_s"] = float(info["time_s"]) if ok else math.nan
        rec["blocks_placed"] = float(info["blocks_placed"])
        rec["placement_err_m"] = float(info["placement_error_m"])
        rec["energy_j"] = float(info["energy_j"])
    att_a = np.asarray(att, dtype=np.float64).reshape(-1, 2)
    if has_attitude:
        rec["roll_amp_deg"] = m.oscillation_amplitude_deg(att_a[:, 0])
        rec["pitch_amp_deg"] = m.oscillation_amplitude_deg(att_a[:, 1])

    keep = _thin(len(t_a))
    trace: dict[str, Any] = {
        "t": _round(t_a[keep], 3),
        "x": _round(np.asarray(xy)[keep, 0], 4),
        "y": _round(np.asarray(xy)[keep, 1], 4),
        "uTu": _round(np.einsum("ij,ij->i", thrust_a, thrust_a)[keep], 3),
        "expansion_m": _round(np.asarray(lexp)[keep], 4),
    }
    if err:
        trace["err_m"] = _round(np.asarray(err)[keep], 9)
        ref = np.asarray(core.reference(0).points)
        trace["ref_xy"] = _round(ref[_thin(len(ref))], 4)
    if has_attitude:
        trace["roll_deg"] = _round(np.degrees(att_a[keep, 0]), 4)
        trace["pitch_deg"] = _round(np.degrees(att_a[keep, 1]), 4)
    if blocks:
        trace["blocks_placed"] = np.asarray(blocks)[keep].astype(int).tolist()
    return record(spec, len(t_a), bool(terminated), rec, t_wall, trace)


def record(
    spec: Any,
    steps: int,
    terminated: bool,
    metrics: dict[str, float],
    t_wall: float,
    trace: dict[str, Any],
    **fields: Any,
) -> dict[str, Any]:
    """One line of ``episodes.jsonl``: the spec's identity (then ``fields``, e.g. a fleet's
    ``boats`` and ``layout``), the metrics (non-finite as ``None``), the wall time since
    ``t_wall`` (``time.perf_counter``) and the trace."""
    return {
        "id": spec.id,
        "config": spec.config,
        "suite": spec.suite,
        "task": spec.task,
        "env": spec.env_id,
        "policy": spec.policy,
        "form": spec.form,
        "sea": spec.sea,
        "seed": spec.seed,
        **fields,
        "steps": steps,
        "terminated": terminated,
        "metrics": {k: _nan_to_none(v) for k, v in metrics.items()},
        "wall_s": round(time.perf_counter() - t_wall, 3),
        "trace": trace,
    }
