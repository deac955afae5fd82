"""An episode's record: the line of ``episodes.jsonl`` every task's episode writes.

:func:`record` lays out the line (the spec's identity, the metrics with non-finite values as
``None``, the wall time, the trace); :func:`thin` and :func:`rounded` keep the traces for the
plots small. The episode runners (:mod:`.single`, :mod:`.fleet`) share them, so their records
have one shape; :func:`failed` is the line of an episode that did not finish.
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

from .metrics import failures

__all__ = ["TRACE_POINTS", "env_form", "failed", "is_failed", "record", "rounded", "thin"]

#: traces kept for the plots are thinned to at most this many samples
TRACE_POINTS = 400


def env_form(form: str) -> Any:
    """A suite's form name as the env's ``form`` option (a number in m stays a number)."""
    try:
        return float(form)
    except ValueError:
        return form


def thin(n: int) -> np.ndarray:
    """Indices of at most :data:`TRACE_POINTS` samples spread evenly over ``n`` (ends kept)."""
    return np.unique(np.linspace(0, n - 1, min(n, TRACE_POINTS)).round().astype(int))


def rounded(a: Any, digits: int = 5) -> list:
    """``a`` as float64 rounded to ``digits`` decimals, as a (nested) list for JSON."""
    return np.round(np.asarray(a, dtype=np.float64), digits).tolist()


def _nan_to_none(x: float) -> float | None:
    return None if x is None or not math.isfinite(x) else float(x)


def _identity(spec: Any) -> dict[str, Any]:
    """The keys of an episode's line that say which episode it is (the spec's identity)."""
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
    }


def record(
    spec: Any,
    steps: int,
    terminated: bool,
    metrics: dict[str, float],
    t_wall: float,
    trace: dict[str, Any],
    invalid: list[str] | None = None,
    **fields: Any,
) -> dict[str, Any]:
    """One line of ``episodes.jsonl``: the spec's identity (then ``fields``, e.g. a fleet's
    ``boats`` and ``layout``), the metrics (non-finite as ``None``), the wall time since
    ``t_wall`` (``time.perf_counter``) and the trace.

    An episode whose metrics are not a measurement (``metrics.failures``: a non-finite or
    physically impossible value; ``invalid`` adds the runner's own reasons, e.g. a peak speed)
    is a failed episode (:func:`is_failed`): its line also gets ``error``, naming the episode,
    the policy and the reasons, and the summary leaves it out of the rows."""
    reasons = [*failures(metrics), *(invalid or [])]
    out = {
        **_identity(spec),
        **fields,
        "steps": steps,
        "terminated": terminated,
        "metrics": {k: _nan_to_none(v) for k, v in metrics.items()},
        "wall_s": round(time.perf_counter() - t_wall, 3),
        "trace": trace,
    }
    if reasons:  # a failed episode's line (is_failed), its metrics and trace kept
        out["error"] = (
            f"episode {spec.id} (policy {spec.policy}): its results are not a measurement: "
            + "; ".join(dict.fromkeys(reasons))
        )
    return out


def failed(spec: Any, error: str, wall_s: float) -> dict[str, Any]:
    """The line of an episode that did not finish (past its time limit, its process ended):
    the spec's identity, ``error`` (what happened, naming the policy and the episode), no
    metrics, no trace. :func:`is_failed` tells it from a finished episode's."""
    fields = {"boats": spec.boats, "layout": spec.layout} if spec.boats is not None else {}
    return {
        **_identity(spec),
        **fields,
        "steps": 0,
        "terminated": False,
        "metrics": {},
        "wall_s": round(float(wall_s), 3),
        "trace": {},
        "error": str(error),
    }


def is_failed(rec: dict[str, Any]) -> bool:
    """Whether ``rec`` is a :func:`failed` episode's line."""
    return "error" in rec
