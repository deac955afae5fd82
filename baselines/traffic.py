"""Right of way for a fleet of boats in a small pool: each boat's next stretch of motion is a
swept set of discs, granted in priority order only if it keeps clear of everything already
granted (pure functions; :class:`~baselines.fleet.FleetPlanner` uses them).

A boat's *shape* is a few discs in its body frame ``(n, 3)`` ``[x, y, r]`` [m]: the hull disc
and, while it carries a block, the block's circumscribed disc. A *claim* is that shape at a
sequence of poses (its :func:`sweep` toward its goal over a look-ahead, or its pose alone while
it holds), flattened to world discs ``(m, 3)``. Two claims conflict when some pair of their
discs comes closer than a margin (:func:`clearance`).

Why swept discs and not velocity obstacles: the planner's goals are straight legs of a moving
setpoint at a known speed, so the space a boat will use over the next seconds is known exactly
up to its tracking error (a few centimetres with the PID); a swept claim gives a hard,
checkable separation where velocity obstacles assume constant velocities that these boats,
stopping and turning at every waypoint, rarely have (Erdmann and Lozano-Perez, "On multiple
moving objects", 1987: prioritised planning; Wurman et al. 2008, Kiva's reserved grid cells:
the same idea on a grid).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["boat_shape", "clearance", "place", "sweep"]


def boat_shape(
    hull_radius_m: float, carry_offset_m: float | None, block_radius_m: float
) -> np.ndarray:
    """Body-frame discs ``(n, 3)`` of a boat: its hull, plus the carried block's disc ``carry_
    offset_m`` ahead of its centre when it carries one (``None``: it does not)."""
    if carry_offset_m is None:
        return np.array([[0.0, 0.0, hull_radius_m]])
    return np.array([[0.0, 0.0, hull_radius_m], [carry_offset_m, 0.0, block_radius_m]])


def place(shape: np.ndarray, poses: np.ndarray) -> np.ndarray:
    """World discs ``(len(poses) * n, 3)`` of ``shape (n, 3)`` at ``poses (k, 3)``."""
    c, s = np.cos(poses[:, 2])[:, None], np.sin(poses[:, 2])[:, None]
    x = poses[:, :1] + c * shape[:, 0] - s * shape[:, 1]
    y = poses[:, 1:2] + s * shape[:, 0] + c * shape[:, 1]
    r = np.broadcast_to(shape[:, 2], x.shape)
    return np.stack([x.ravel(), y.ravel(), r.ravel()], axis=1)


def sweep(
    pose: np.ndarray,
    goal: np.ndarray,
    speed_mps: float,
    turn_rate_rps: float,
    horizon_s: float,
    step_s: float = 0.25,
) -> np.ndarray:
    """Poses ``(k, 3)`` of a boat going from ``pose`` to ``goal`` as the planners' moving
    setpoint does (straight at ``speed_mps``, turning at ``turn_rate_rps``, each stopping at the
    goal) over the next ``horizon_s``, every ``step_s``, the first pose included."""
    d = goal[:2] - pose[:2]
    dist = math.hypot(*d)
    dpsi = math.remainder(float(goal[2] - pose[2]), 2.0 * math.pi)
    # no time spent once both have arrived
    horizon = min(horizon_s, max(dist / speed_mps, abs(dpsi) / turn_rate_rps))
    t = np.linspace(0.0, horizon, max(1, math.ceil(horizon / step_s)) + 1)
    along = np.minimum(speed_mps * t, dist) / max(dist, 1e-12)
    out = np.empty((len(t), 3))
    out[:, :2] = pose[:2] + along[:, None] * d
    out[:, 2] = pose[2] + np.sign(dpsi) * np.minimum(turn_rate_rps * t, abs(dpsi))
    return out


def clearance(a: np.ndarray, b: np.ndarray) -> float:
    """The smallest gap between a disc of ``a (m, 3)`` and one of ``b (k, 3)`` [m] (negative:
    they overlap)."""
    d = np.hypot(a[:, None, 0] - b[None, :, 0], a[:, None, 1] - b[None, :, 1])
    return float((d - a[:, None, 2] - b[None, :, 2]).min())
