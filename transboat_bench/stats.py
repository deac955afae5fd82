"""Aggregation over episodes: mean, interquartile mean and a seeded 95 % bootstrap interval.

As rliable recommends (Agarwal et al. 2021, "Deep RL at the edge of the statistical precipice"),
computed here (rliable itself breaks with pandas 3). The interval is the percentile bootstrap of
the **mean**; its generator is seeded from the row and metric names, so a summary is the same
whatever order the rows are built in.
"""

from __future__ import annotations

import math
import zlib
from collections.abc import Sequence

import numpy as np

__all__ = ["N_BOOTSTRAP", "aggregate", "bootstrap_ci", "iqm", "seed_for"]

N_BOOTSTRAP = 2000


def _finite(values: Sequence[float] | np.ndarray) -> np.ndarray:
    x = np.asarray([np.nan if v is None else v for v in values], dtype=np.float64)
    return x[np.isfinite(x)]


def iqm(values: Sequence[float] | np.ndarray) -> float:
    """Interquartile mean: the mean of the middle 50 % of ``values``.

    ``floor(n / 4)`` values are cut at each end (``scipy.stats.trim_mean(x, 0.25)``); fewer than
    four values leave the plain mean.
    """
    x = np.sort(_finite(values))
    n = x.size
    if n == 0:
        return math.nan
    cut = n // 4
    return float(x[cut : n - cut].mean())


def seed_for(*names: str) -> int:
    """A stable seed from names (CRC-32 of them joined)."""
    return zlib.crc32("|".join(names).encode())


def bootstrap_ci(
    values: Sequence[float] | np.ndarray,
    seed: int,
    n_boot: int = N_BOOTSTRAP,
    level: float = 0.95,
) -> tuple[float, float]:
    """Percentile bootstrap interval ``(lo, hi)`` of the mean of ``values``.

    ``n_boot`` resamples with replacement from a generator seeded with ``seed``; one value (or
    all equal) gives a zero-width interval; none gives NaNs.
    """
    x = _finite(values)
    n = x.size
    if n == 0:
        return math.nan, math.nan
    if n == 1 or np.all(x == x[0]):
        return float(x[0]), float(x[0])
    rng = np.random.default_rng(seed)
    means = x[rng.integers(0, n, size=(n_boot, n))].mean(axis=1)
    tail = 100.0 * (1.0 - level) / 2.0
    lo, hi = np.percentile(means, [tail, 100.0 - tail])
    return float(lo), float(hi)


def aggregate(values: Sequence[float] | np.ndarray, seed: int) -> dict[str, object]:
    """``{"mean", "iqm", "ci95": [lo, hi], "n"}`` over the finite entries of ``values``
    (NaN/None, e.g. the docking time of a failed episode, are left out; ``n`` counts the rest).
    Empty: ``None`` for each number."""
    x = _finite(values)
    if x.size == 0:
        return {"mean": None, "iqm": None, "ci95": [None, None], "n": 0}
    lo, hi = bootstrap_ci(x, seed)
    return {"mean": float(x.mean()), "iqm": iqm(x), "ci95": [lo, hi], "n": int(x.size)}
