"""The tracking task as batched numba kernels (each writes only the arrays its docstring names):
reference lookup, observation, reward terms, termination. The env classes (``envs/tracking.py``)
only wire these to spaces and seeding.

Observation (float32, body frame where that helps learning; ``TRACKING_OBS`` lists the entries):

=====  ====================  ==================================================  ==========
idx    name                  meaning                                             unit
=====  ====================  ==================================================  ==========
0-1    ``err_x, err_y``      reference point minus boat position, body frame     m
2-3    ``sin/cos_epsi``      heading error ``psi_ref - psi``                     -
4-6    ``u, v, r``           body velocities (measured)                          m/s, rad/s
7-8    ``uref, vref``        reference velocity in the body frame                m/s
9-12   ``ahead1/2_x, _y``    reference 1 s and 2 s ahead minus position, body    m
13     ``l``                 expansion                                           m
14-    ``a*``                the action just applied (normalised, clipped)       -
=====  ====================  ==================================================  ==========

Reward: the sum of the terms in ``TRACKING_TERMS`` (each reported in ``info``):
``position = -w_pos * |err|``, ``heading = -w_head * (1 - cos epsi)``,
``effort = -w_effort * mean(a_thrust^2)`` (the paper's ``u^T u``, normalised),
``smoothness = -w_smooth * mean((a - a_prev)^2)`` (the NMPC's ``H`` term on the input change),
``wall = -w_wall`` on the step the hull touches the pool wall (which ends the episode).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from .references import Reference

__all__ = [
    "CLOSED",
    "EFFORT",
    "HEADING",
    "HEADING_RAD",
    "HULL_HALF0",
    "NSEG",
    "PATH_S",
    "PATH_X",
    "PATH_Y",
    "POOL_HALF",
    "POSITION",
    "SMOOTHNESS",
    "SPEED",
    "TRACKING_OBS",
    "TRACKING_TERMS",
    "WALL",
    "ReferenceBank",
    "TrackingWeights",
    "pack_bounds",
    "pack_constants",
    "terms_by_name",
    "tracking_outputs",
]

TRACKING_OBS: tuple[str, ...] = (
    "err_x", "err_y", "sin_epsi", "cos_epsi", "u", "v", "r", "uref", "vref",
    "ahead1_x", "ahead1_y", "ahead2_x", "ahead2_y", "l",
)  # fmt: skip
TRACKING_TERMS: tuple[str, ...] = ("position", "heading", "effort", "smoothness", "wall")
#: Indices of the reward terms in ``terms (N, 5)`` and of their weights in
#: ``TrackingWeights.as_array()``, in ``TRACKING_TERMS``' order.
POSITION, HEADING, EFFORT, SMOOTHNESS, WALL = range(len(TRACKING_TERMS))
#: Indices of :func:`pack_constants`' entries after the weights (which sit at ``POSITION`` ..
#: ``WALL``): the pool's half size and the contracted hull's half length [m].
POOL_HALF, HULL_HALF0 = len(TRACKING_TERMS), len(TRACKING_TERMS) + 1


def terms_by_name(row: list[float]) -> dict[str, float]:
    """One env's reward terms (a row of ``terms (N, 5)``, as a list) by name, in
    ``TRACKING_TERMS``' order: ``info["reward_terms"]``. A dict display, not ``dict(zip(...))``
    (half the time, on every single-env step); a test holds its keys to ``TRACKING_TERMS``."""
    return {
        "position": row[POSITION],
        "heading": row[HEADING],
        "effort": row[EFFORT],
        "smoothness": row[SMOOTHNESS],
        "wall": row[WALL],
    }


#: Bounds of the observation entries (the observation is clipped to them; the pool's diagonal
#: is 8.5 m, the paper model's fastest steady speeds are ~1.8 m/s and ~29 rad/s).
OBS_HIGH = np.array([10, 10, 1, 1, 3, 3, 30, 3, 3, 10, 10, 10, 10, 0.5], dtype=np.float32)
OBS_LOW = -OBS_HIGH.copy()
OBS_LOW[13] = 0.0

_LOOKAHEAD_S = (1.0, 2.0)


@dataclass(frozen=True)
class TrackingWeights:
    """Reward weights (per step)."""

    position: float = 1.0  # per m of position error
    heading: float = 0.2
    effort: float = 0.05
    smoothness: float = 0.05
    wall: float = 10.0

    def as_array(self) -> np.ndarray:
        return np.array([self.position, self.heading, self.effort, self.smoothness, self.wall])


def pack_constants(weights: TrackingWeights, pool_half_m: float, hull_half0_m: float) -> np.ndarray:
    """The constants of :func:`tracking_outputs` as one float array ``(7,)``: the weights at
    ``POSITION`` .. ``WALL``, the pool's half size [m] at ``POOL_HALF`` and the contracted hull's
    half length [m] at ``HULL_HALF0``. Packed, because a numba kernel pays ~50 ns per argument
    on every call (``benchmarks/bench_kernel_args.py``)."""
    return np.concatenate([weights.as_array(), [pool_half_m, hull_half0_m]])


def pack_bounds(obs_low: np.ndarray, obs_high: np.ndarray) -> np.ndarray:
    """The observation's bounds as ``(2, 14)`` float64 rows (low, high), as
    :func:`tracking_outputs` takes them."""
    return np.ascontiguousarray(np.stack([obs_low, obs_high]), dtype=np.float64)


#: Columns of ``ReferenceBank.path (B, K+1, 3)``: a vertex's position [m] and the arc length to
#: it [m].
PATH_X, PATH_Y, PATH_S = range(3)
#: Columns of ``ReferenceBank.meta (B, 4)``: the number of segments, closed (1.0) or open (0.0),
#: the speed along the path [m/s] and the reference heading [rad].
NSEG, CLOSED, SPEED, HEADING_RAD = range(4)


class ReferenceBank:
    """References packed as arrays for the kernels: ``B`` polylines of up to ``K`` segments.

    Row ``b`` of ``path (B, K+1, 3)`` holds the vertices ``x, y`` [m] (the closing point
    repeated for a closed path) and the cumulative arc length ``s`` [m] of its ``nseg + 1``
    points; ``meta (B, 4)`` holds ``nseg``, closed, the speed [m/s] and the heading [rad]
    (columns ``NSEG, CLOSED, SPEED, HEADING_RAD``). Two float arrays, not six, because a numba
    kernel pays ~50 ns per argument on every call.
    """

    def __init__(self, n_slots: int, max_segments: int) -> None:
        self.path = np.zeros((n_slots, max_segments + 1, 3))
        self.meta = np.zeros((n_slots, 4))
        self.refs: list[Reference | None] = [None] * n_slots

    def set(self, b: int, ref: Reference) -> None:
        pts = np.vstack([ref.points, ref.points[:1]]) if ref.closed else ref.points
        n = len(pts) - 1
        if n > self.path.shape[1] - 1:
            raise ValueError(
                f"reference has {n} segments, more than this bank holds ({self.path.shape[1] - 1})"
            )
        self.path[b, : n + 1, :2] = pts
        self.path[b, : n + 1, PATH_S] = np.concatenate(
            [[0.0], np.cumsum(np.hypot(*np.diff(pts, axis=0).T))]
        )
        self.meta[b] = n, float(ref.closed), ref.speed_mps, ref.heading_rad
        self.refs[b] = ref


@njit(cache=True, error_model="numpy", inline="always")
def _ref_at(path, meta, b, t):
    """Position and velocity of reference ``b`` at time ``t`` (as ``Reference.position``)."""
    n = int(meta[b, NSEG])
    speed = meta[b, SPEED]
    total = path[b, n, PATH_S]
    s = t * speed
    moving = 1.0
    if meta[b, CLOSED] != 0.0:
        s = s - total * math.floor(s / total)
    elif s >= total:
        s = total
        moving = 0.0
    lo, hi = 0, n  # binary search: s[lo] <= s < s[hi]
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if path[b, mid, PATH_S] <= s:
            lo = mid
        else:
            hi = mid
    seg_len = path[b, lo + 1, PATH_S] - path[b, lo, PATH_S]
    frac = (s - path[b, lo, PATH_S]) / seg_len
    dx = path[b, lo + 1, PATH_X] - path[b, lo, PATH_X]
    dy = path[b, lo + 1, PATH_Y] - path[b, lo, PATH_Y]
    px = path[b, lo, PATH_X] + frac * dx
    py = path[b, lo, PATH_Y] + frac * dy
    k = moving * speed / seg_len
    return px, py, k * dx, k * dy


@njit(cache=True, error_model="numpy")
def reference_states(path, meta, slot, t, out):
    """Reference states ``out (N, 6)`` of env ``i``'s reference ``slot[i]`` at times ``t (N,)``."""
    for i in range(t.shape[0]):
        b = slot[i]
        px, py, vx, vy = _ref_at(path, meta, b, t[i])
        heading = meta[b, HEADING_RAD]
        c, s = math.cos(heading), math.sin(heading)
        out[i, 0], out[i, 1], out[i, 2] = px, py, heading
        out[i, 3], out[i, 4], out[i, 5] = c * vx + s * vy, -s * vx + c * vy, 0.0


@njit(cache=True, error_model="numpy")
def tracking_outputs(
    meas, q, l, t, path, meta, slot, action, prev_action, n_thrust, consts, obs_bounds,
    obs, terms, reward, terminated, err,
):  # fmt: skip
    """Observation, reward terms, reward and termination of ``N`` envs after a step.

    ``meas (6, N)`` is the state the agent sees (the true one, or the sensor's); ``q (6, N)`` the
    true state (errors and termination use it); ``l (N,)``; ``t (N,)`` the time the step ended at;
    ``path``, ``meta`` a :class:`ReferenceBank`'s, ``slot (N,)`` each env's row of it;
    ``action``/``prev_action (N, A)`` clipped, normalised; the first ``n_thrust`` of them are
    thrusters. ``consts`` are the weights and lengths of :func:`pack_constants`,
    ``obs_bounds (2, 14)`` the observation's bounds (:func:`pack_bounds`). Writes
    ``obs (N, O)``, ``terms (N, 5)``, ``reward (N,)``, ``terminated (N,)`` and the position
    error ``err (N,)`` [m].
    """
    n_env = q.shape[1]
    n_act = action.shape[1]
    for i in range(n_env):
        b = slot[i]
        x, y, psi = meas[0, i], meas[1, i], meas[2, i]
        c, s = math.cos(psi), math.sin(psi)
        hc, hs = math.cos(meta[b, HEADING_RAD]), math.sin(meta[b, HEADING_RAD])
        px, py, vx, vy = _ref_at(path, meta, b, t[i])
        dx, dy = px - x, py - y
        obs[i, 0] = c * dx + s * dy
        obs[i, 1] = -s * dx + c * dy
        obs[i, 2] = hs * c - hc * s  # sin(psi_ref - psi)
        obs[i, 3] = hc * c + hs * s  # cos(psi_ref - psi)
        obs[i, 4], obs[i, 5], obs[i, 6] = meas[3, i], meas[4, i], meas[5, i]
        obs[i, 7] = c * vx + s * vy
        obs[i, 8] = -s * vx + c * vy
        for j in range(2):
            ax, ay, _, _ = _ref_at(path, meta, b, t[i] + (j + 1.0))
            obs[i, 9 + 2 * j] = c * (ax - x) + s * (ay - y)
            obs[i, 10 + 2 * j] = -s * (ax - x) + c * (ay - y)
        obs[i, 13] = l[i]
        for j in range(13):  # documented: the observation is clipped to its bounds
            obs[i, j] = min(max(obs[i, j], obs_bounds[0, j]), obs_bounds[1, j])
        for a in range(n_act):
            obs[i, 14 + a] = action[i, a]
        # errors and termination from the true state (the same as meas without sensor models)
        cos_epsi = obs[i, 3]
        if meas[2, i] != q[2, i]:
            cos_epsi = math.cos(meta[b, HEADING_RAD] - q[2, i])
        tx, ty = px - q[0, i], py - q[1, i]
        e = math.sqrt(tx * tx + ty * ty)
        err[i] = e
        effort = 0.0
        change = 0.0
        for a in range(n_thrust):
            effort += action[i, a] * action[i, a]
            d = action[i, a] - prev_action[i, a]
            change += d * d
        for a in range(n_thrust, n_act):
            d = action[i, a] - prev_action[i, a]
            change += d * d
        reach = consts[POOL_HALF] - (consts[HULL_HALF0] + l[i])
        hit = abs(q[0, i]) > reach or abs(q[1, i]) > reach
        terminated[i] = hit
        terms[i, POSITION] = -consts[POSITION] * e
        terms[i, HEADING] = -consts[HEADING] * (1.0 - cos_epsi)
        terms[i, EFFORT] = -consts[EFFORT] * effort / n_thrust
        terms[i, SMOOTHNESS] = -consts[SMOOTHNESS] * change / n_act
        terms[i, WALL] = -consts[WALL] if hit else 0.0
        reward[i] = (
            terms[i, POSITION] + terms[i, HEADING] + terms[i, EFFORT] + terms[i, SMOOTHNESS]
            + terms[i, WALL]
        )  # fmt: skip
