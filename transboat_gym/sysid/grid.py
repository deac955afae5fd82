"""Logs laid out on one simulation grid, and their open-loop errors: what every fit scores.

One grid of the finest median step of the logs, each log's thrust held from its latest row
(zero-order hold), the simulated velocities interpolated linearly onto each log's own times.
:mod:`.fit`, :mod:`.whole` and :mod:`.residual` all simulate on a :class:`LogGrid` and score
with :func:`grid_errors` and :func:`run_scores`, so a physics scored by any of them gives the
same bits.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .logs import validate_log

__all__ = [
    "LogGrid",
    "channel_weights",
    "grid_errors",
    "layout",
    "log_grid",
    "named_logs",
    "pooled_scores",
    "run_scores",
]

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
    return layout(cols, [n for n, _ in named])


def layout(cols: Sequence[Mapping[str, np.ndarray]], names: Sequence[str]) -> LogGrid:
    """Checked log columns (:func:`~.logs.validate_log`'s) on one grid."""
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
    return LogGrid(tuple(names), q0, f, dt, tuple(idx), tuple(frac), target, bounds)


def channel_weights(target: np.ndarray, weights: Any = None) -> np.ndarray:
    """``(3,)`` square roots of the diagonal of ``W`` for the ``u, v, r`` errors: ``weights``
    (3 non-negative numbers), or by default one over each channel's mean square velocity in
    ``target (rows, 3)``, so that the three count alike."""
    if weights is None:
        rms = np.sqrt(np.mean(target**2, axis=0))
        w = 1.0 / np.maximum(rms, 1e-3 * max(float(rms.max()), 1e-12)) ** 2
    else:
        w = np.asarray(weights, dtype=np.float64)
        if w.shape != (3,) or not (np.isfinite(w).all() and (w >= 0).all() and w.sum() > 0):
            raise ValueError(f"weights must be 3 non-negative numbers [W_u, W_v, W_r], got {w}")
    return np.sqrt(w)


def grid_errors(nu: np.ndarray, grid: LogGrid) -> np.ndarray:
    """Logged minus simulated ``u, v, r`` of ``nu (n_steps + 1, [P,] n_logs, 3)`` (simulated
    on the grid, ``P`` parameter sets optional): ``([P,] rows, 3)``."""
    sim = []
    for i, (k, a) in enumerate(zip(grid.idx, grid.frac, strict=True)):
        lo, hi = nu[k, ..., i, :], nu[k + 1, ..., i, :]  # (rows_i, [P,] 3)
        w = a.reshape((-1,) + (1,) * (lo.ndim - 1))
        sim.append(lo + w * (hi - lo))
    err = (grid.target.reshape((-1,) + (1,) * (nu.ndim - 3) + (3,))) - np.concatenate(sim)
    return err if nu.ndim == 3 else np.moveaxis(err, 0, -2)


def run_scores(err: np.ndarray, grid: LogGrid) -> dict[str, dict[str, float]]:
    """Per log: RMS error of ``u, v`` [m/s], ``r`` [rad/s], the planar speed [m/s], rows."""
    out = {}
    for i, name in enumerate(grid.names):
        e = err[grid.bounds[i] : grid.bounds[i + 1]]
        out[name] = {**_rms(e), "rows": len(e)}
    return out


def pooled_scores(errs: Sequence[np.ndarray]) -> dict[str, float]:
    """``rms_speed, rms_u, rms_v, rms_r`` over all rows of all ``(rows, 3)`` errors."""
    r = _rms(np.concatenate(list(errs)))
    return {k: r[k] for k in ("rms_speed", "rms_u", "rms_v", "rms_r")}


def _rms(e: np.ndarray) -> dict[str, float]:
    """RMS of the ``u, v, r`` errors ``e (rows, 3)`` and of the planar speed error."""
    rms = np.sqrt(np.mean(e**2, axis=0))
    return {
        "rms_u": float(rms[0]),
        "rms_v": float(rms[1]),
        "rms_r": float(rms[2]),
        "rms_speed": float(np.sqrt(np.mean(e[:, 0] ** 2 + e[:, 1] ** 2))),
    }
