"""Logs laid out on one simulation grid, and their open-loop errors, as ``sysid.fit`` scores.

The same arithmetic as :func:`transboat_gym.sysid.fit.validate` (one grid of the finest
median step of the logs, each log's thrust held from its latest row, the simulated
velocities interpolated linearly onto each log's own times), so that the physics scored here
and there gives the same bits (a test holds them equal).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..logs import validate_log

__all__ = ["LogGrid", "log_grid", "named_logs", "pooled_scores", "run_scores"]

_Q = ("x", "y", "psi", "u", "v", "r")
_VEL = ("u", "v", "r")


def named_logs(logs: Any) -> list[tuple[str, Any]]:
    """``[(name, log)]`` of a mapping (name -> log) or a sequence of logs (named by index)."""
    if isinstance(logs, Mapping):
        return [(str(k), v) for k, v in logs.items()]
    if isinstance(logs, Sequence) and not isinstance(logs, str):
        return [(str(i), v) for i, v in enumerate(logs)]
    raise ValueError(f"logs must be a mapping or a sequence of logs, got {type(logs).__name__}")


@dataclass(frozen=True)
class LogGrid:
    """The logs of one expansion on one grid.

    Attributes:
        names: the logs' names; q0: ``(n_logs, 6)`` first rows [m, m, rad, m/s, m/s, rad/s];
        f: ``(n_steps, n_logs, 4)`` logged thrust on the grid [N]; dt: the grid step [s];
        idx, frac: per log, the grid interval of each row after the first and the position
        in it; target: ``(rows, 3)`` the logged ``u, v, r`` of those rows, logs concatenated;
        bounds: ``(n_logs + 1,)`` each log's first target row.
    """

    names: tuple[str, ...]
    q0: np.ndarray
    f: np.ndarray
    dt: float
    idx: tuple[np.ndarray, ...]
    frac: tuple[np.ndarray, ...]
    target: np.ndarray
    bounds: np.ndarray


def log_grid(logs: Any, l: float) -> LogGrid:
    """Check the logs (:func:`transboat_gym.sysid.logs.validate_log`, all at ``l`` [m]) and lay
    them out on one grid."""
    named = named_logs(logs)
    if not named:
        raise ValueError("no log to score")
    cols = [validate_log(log, name, l) for name, log in named]
    rel = [c["t"] - c["t"][0] for c in cols]
    dt = min(float(np.median(np.diff(t))) for t in rel)
    n_steps = max(math.ceil(t[-1] / dt - 1e-9) for t in rel)
    grid = np.arange(n_steps) * dt
    f = np.empty((n_steps, len(cols), 4))
    idx, frac = [], []
    for i, (c, t) in enumerate(zip(cols, rel, strict=True)):
        row = np.clip(np.searchsorted(t, grid + 1e-9 * dt, side="right") - 1, 0, len(t) - 1)
        f[:, i] = np.stack([c[f"f{j}"][row] for j in range(1, 5)], axis=-1)
        pos = t[1:] / dt
        k = np.minimum(np.floor(pos).astype(int), n_steps - 1)
        idx.append(k)
        frac.append(pos - k)
    target = np.concatenate([np.stack([c[v][1:] for v in _VEL], axis=-1) for c in cols])
    q0 = np.stack([[c[k][0] for k in _Q] for c in cols])
    bounds = np.concatenate([[0], np.cumsum([len(t) - 1 for t in rel])])
    return LogGrid(tuple(n for n, _ in named), q0, f, dt, tuple(idx), tuple(frac), target, bounds)


def grid_errors(nu: np.ndarray, grid: LogGrid) -> np.ndarray:
    """``(rows, 3)`` logged minus simulated ``u, v, r`` of ``nu (n_steps + 1, n_logs, 3)``."""
    sim = []
    for i, (k, a) in enumerate(zip(grid.idx, grid.frac, strict=True)):
        lo, hi = nu[k, i], nu[k + 1, i]
        sim.append(lo + a[:, None] * (hi - lo))
    return grid.target - np.concatenate(sim)


def run_scores(err: np.ndarray, grid: LogGrid) -> dict[str, dict[str, float]]:
    """Per log: RMS error of ``u, v`` [m/s], ``r`` [rad/s], the planar speed [m/s], rows."""
    out = {}
    for i, name in enumerate(grid.names):
        e = err[grid.bounds[i] : grid.bounds[i + 1]]
        rms = np.sqrt(np.mean(e**2, axis=0))
        out[name] = {
            "rms_u": float(rms[0]),
            "rms_v": float(rms[1]),
            "rms_r": float(rms[2]),
            "rms_speed": float(np.sqrt(np.mean(e[:, 0] ** 2 + e[:, 1] ** 2))),
            "rows": len(e),
        }
    return out


def pooled_scores(errs: Sequence[np.ndarray]) -> dict[str, float]:
    """``rms_speed, rms_u, rms_v, rms_r`` over all rows of all ``(rows, 3)`` errors."""
    e = np.concatenate(list(errs))
    rms = np.sqrt(np.mean(e**2, axis=0))
    return {
        "rms_speed": float(np.sqrt(np.mean(e[:, 0] ** 2 + e[:, 1] ** 2))),
        "rms_u": float(rms[0]),
        "rms_v": float(rms[1]),
        "rms_r": float(rms[2]),
    }
