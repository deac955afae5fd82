"""The paper's Table I (max speed, max steering speed) measured through the env, as a user would.

Each figure is one open-loop run of ``gym.make("TransBoat/Tracking-v0", form=..., fidelity=...,
sea_state="calm")`` (the env whose action is the four thrusters and nothing else), reset at rest
with the reset option ``q0``, under a constant action decoded by the env itself
(``envs.actions``: ``+-1`` is a thruster's full forward / reverse thrust, the action bounds the
env's ``boat_spec.f_pos`` / ``f_neg`` state, whatever the fidelity):

* **max speed**: thrusters 2 and 4 (surge) at ``+1``. Their plateaus differ (18.94 / 18.62 N in
  the shipped table), which alone turns the boat (a circle of ~30 m radius contracted), so 1
  and 3 (sway, at the stern and the bow) trim the yaw moment with equal and opposite forces
  ``f3 = -f1 = (f2 - f4) / 2`` (0.16 N): no net sway force, no moment, a straight run. The boat
  starts at the pool's west wall heading east; the figure is the steady speed over ground
  ``sqrt(u^2 + v^2)`` [m/s], with the path length [m] and time [s] to 90 % of it.
* **max steering speed**: the largest *pure* yaw moment: thrusters 1 and 3 opposite, 2 and 4
  opposite, each pair at the weaker of the two limits it uses (net force zero; every thruster
  at its own limit would leave a net force of ~3 N), in the turning sense that gives the larger
  moment; from rest at the pool's centre, the steady ``|r|`` [deg/s].

A run ends when its figure changes by less than ``rel_tol`` (0.1 %) over ``window_s`` (5 s),
or at ``max_time_s`` (60 s; then ``steady`` is false and the figure is the last value). The
state read is the true one, ``info["q"]``: the realistic plant's sensor adds noise (and the
controller observation's ``q`` carries it), ``info`` does not. The pool's wall ends a tracking
episode but exerts no force, and the run carries on past an episode's end (the wall, the step
limit): the figures are the plant's in open water; ``pool_run_m`` says how far the boat could
run between the walls, to set the 90 % distance against.

Nothing is cached: each call builds the env, so ``fidelity="realistic"`` measures whatever plant
the env gives now. The benchmark runs :func:`table_i` once per run and puts the figures beside
the paper's (``paper.compare``).
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np

import transboat_gym  # noqa: F401  (registers the env ids)
from transboat_gym.dynamics.mechanism import boat_half_length
from transboat_gym.envs.spec import BoatSpec
from transboat_gym.tasks.references import POOL_HALF_SIZE_M
from transboat_gym.validation import check_number

__all__ = [
    "ENV_ID",
    "FIDELITIES",
    "FORMS",
    "measure_table_i",
    "pure_yaw_action",
    "straight_surge_action",
    "table_i",
]

#: The env the figures are measured in: its action is the four thrusters.
ENV_ID = "TransBoat/Tracking-v0"
#: The fidelities and forms :func:`table_i` measures by default.
FIDELITIES = ("paper", "realistic")
FORMS = ("contracted", "expanded")


def _action(forces: np.ndarray, spec: BoatSpec) -> np.ndarray:
    """The action ``(4,)`` the env decodes into ``forces (4,)`` [N] (``envs.actions``' scale
    inverted), checked to lie within ``[-1, 1]``."""
    a = np.where(forces >= 0.0, forces / spec.f_pos, forces / spec.f_neg)
    if not (np.abs(a) <= 1.0 + 1e-12).all():
        raise ValueError(f"forces {forces.tolist()} N exceed the thrusters' limits")
    return np.clip(a, -1.0, 1.0)


def straight_surge_action(spec: BoatSpec) -> np.ndarray:
    """Full forward thrust on a straight line: thrusters 2 and 4 at ``+1`` and thrusters 1 and 3
    trimming the moment of their unequal plateaus (``f3 = -f1 = (f2 - f4) / 2`` [N], Eq. 6:
    ``N = L (-f1 - f2 + f3 + f4) = 0``, sway ``f1 + f3 = 0``). Returns the action ``(4,)``."""
    f2, f4 = spec.f_pos[1], spec.f_pos[3]
    trim = 0.5 * (f2 - f4)
    return _action(np.array([-trim, f2, trim, f4]), spec)


def pure_yaw_action(spec: BoatSpec) -> np.ndarray:
    """The largest pure yaw moment (Eq. 6 with zero net surge and sway force): ``f1 = -f3`` and
    ``f2 = -f4``, each pair at the weaker limit it uses, in the turning sense with the larger
    moment (starboard, ``r > 0``, on a tie). Returns the action ``(4,)``."""
    fp, fn = spec.f_pos, spec.f_neg
    a_pos, b_pos = min(fp[2], fn[0]), min(fp[3], fn[1])  # r > 0: f3, f4 forward; f1, f2 reverse
    a_neg, b_neg = min(fp[0], fn[2]), min(fp[1], fn[3])  # r < 0: f1, f2 forward; f3, f4 reverse
    if a_pos + b_pos >= a_neg + b_neg:
        forces = np.array([-a_pos, -b_pos, a_pos, b_pos])
    else:
        forces = np.array([a_neg, b_neg, -a_neg, -b_neg])
    return _action(forces, spec)


def _crossing(t: np.ndarray, y: np.ndarray, level: float) -> float | None:
    """The first time [s] the samples ``y`` reach ``level``, linearly interpolated (``None`` if
    never)."""
    above = np.flatnonzero(y >= level)
    if not len(above):
        return None
    k = int(above[0])
    if k == 0:
        return float(t[0])
    return float(t[k - 1] + (level - y[k - 1]) / (y[k] - y[k - 1]) * (t[k] - t[k - 1]))


def _run(
    env: gym.Env,
    action: np.ndarray,
    q0: np.ndarray,
    figure: Any,
    seed: int,
    max_time_s: float,
    window_s: float,
    rel_tol: float,
) -> dict[str, Any]:
    """Hold ``action`` from rest at ``q0`` until ``figure(q)`` is steady; the time series."""
    _, info = env.reset(seed=seed, options={"q0": q0})
    dt = env.get_wrapper_attr("boat_spec").dt
    n_max = math.ceil(max_time_s / dt - 1e-9)
    lag = max(1, round(window_s / dt))
    t, y, xy = [0.0], [abs(figure(info["q"]))], [info["q"][:2]]
    steady = False
    for _ in range(n_max):
        _, _, _, _, info = env.step(action)  # on past the episode's end: see the module doc
        q = info["q"]
        t.append(info["time_s"])
        y.append(abs(figure(q)))
        xy.append(q[:2])
        if len(y) > lag and abs(y[-1] - y[-1 - lag]) <= rel_tol * abs(y[-1]):
            steady = True
            break
    path = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(xy, axis=0), axis=1))])
    thrust = info["thrust_n"]
    if not np.isfinite(y[-1]):
        raise ValueError(f"the run diverged: figure {y[-1]} at t = {t[-1]} s")
    return {"t": np.array(t), "y": np.array(y), "path": path, "steady": steady, "thrust": thrust}


def measure_table_i(
    fidelity: str = "paper",
    form: Any = "contracted",
    *,
    seed: int = 0,
    max_time_s: float = 60.0,
    window_s: float = 5.0,
    rel_tol: float = 1e-3,
    **env_kwargs: Any,
) -> dict[str, Any]:
    """Table I's two figures of one plant and form, measured through the env (module doc).

    Args:
        fidelity: the env's ``fidelity`` (``paper | realistic``).
        form: the env's ``form`` (``contracted | expanded`` or an expansion in m).
        seed: the reset seed (the figures do not depend on it unless ``randomize`` is given).
        max_time_s: the longest run [s] of simulated time, in (0, 3600].
        window_s: the steadiness window [s], in (0, 3600] (as long as the run: never steady).
        rel_tol: the relative change over ``window_s`` that counts as steady, in (0, 0.1].
        env_kwargs: further env options (``dt``, ``params``, ...); ``sea_state`` defaults to
            ``calm``.

    Returns a JSON-ready dict: ``fidelity``, ``form``, ``expansion_m`` [m]; ``max_speed_mps``
    [m/s], ``speed_steady`` (bool), ``speed_time_s`` [s] (the run's length),
    ``time_to_90_s`` [s], ``distance_to_90_m`` [m] (path length to 90 % of the steady speed),
    ``pool_run_m`` [m] (the straight run between the walls); ``max_yaw_rate_deg_s`` [deg/s],
    ``yaw_steady``, ``yaw_time_s``, ``yaw_time_to_90_s`` [s]; ``surge_action``,
    ``yaw_action`` (the actions held) and ``surge_thrust_n``, ``yaw_thrust_n`` [N] (the forces
    the env decoded them into, ``info["thrust_n"]`` at the end: the command in simulation,
    which the realistic plant's thrusters then follow with their lag).
    """
    max_time_s = check_number(max_time_s, "max_time_s", 0.0, 3600.0, "s", lo_open=True)
    window_s = check_number(window_s, "window_s", 0.0, 3600.0, "s", lo_open=True)
    rel_tol = check_number(rel_tol, "rel_tol", 0.0, 0.1, lo_open=True)
    options = {"sea_state": "calm", **env_kwargs}
    env = gym.make(ENV_ID, form=form, fidelity=fidelity, **options)
    try:
        spec: BoatSpec = env.get_wrapper_attr("boat_spec")
        _, info = env.reset(seed=seed)
        l = float(info["expansion_m"])
        half = float(boat_half_length(l))
        args = (seed, max_time_s, window_s, rel_tol)
        surge_act = straight_surge_action(spec)
        start = np.array([-(POOL_HALF_SIZE_M - half), 0.0, 0.0, 0.0, 0.0, 0.0])
        speed = _run(env, surge_act, start, lambda q: math.hypot(q[3], q[4]), *args)
        yaw_act = pure_yaw_action(spec)
        yaw = _run(env, yaw_act, np.zeros(6), lambda q: q[5], *args)
    finally:
        env.close()
    v = float(speed["y"][-1])
    t90 = _crossing(speed["t"], speed["y"], 0.9 * v)
    d90 = None if t90 is None else float(np.interp(t90, speed["t"], speed["path"]))
    r = float(yaw["y"][-1])
    return {
        "fidelity": str(spec.fidelity.value),
        "form": form if isinstance(form, str) else float(form),
        "expansion_m": l,
        "max_speed_mps": v,
        "speed_steady": bool(speed["steady"]),
        "speed_time_s": float(speed["t"][-1]),
        "time_to_90_s": t90,
        "distance_to_90_m": d90,
        "pool_run_m": 2.0 * (POOL_HALF_SIZE_M - half),
        "max_yaw_rate_deg_s": math.degrees(r),
        "yaw_steady": bool(yaw["steady"]),
        "yaw_time_s": float(yaw["t"][-1]),
        "yaw_time_to_90_s": _crossing(yaw["t"], yaw["y"], 0.9 * r),
        "surge_action": surge_act.tolist(),
        "yaw_action": yaw_act.tolist(),
        "surge_thrust_n": np.asarray(speed["thrust"], dtype=float).tolist(),
        "yaw_thrust_n": np.asarray(yaw["thrust"], dtype=float).tolist(),
    }


def table_i(
    fidelities: tuple[str, ...] = FIDELITIES,
    forms: tuple[Any, ...] = FORMS,
    **kwargs: Any,
) -> list[dict[str, Any]]:
    """:func:`measure_table_i` for every fidelity and form, fidelity-major; ``kwargs`` go to
    each call."""
    return [measure_table_i(fid, form, **kwargs) for fid in fidelities for form in forms]
