"""Episode records -> ``summary.json`` rows (schema: :mod:`.schema`).

One row per (suite task, policy, form, sea state), in the suite's order, with every metric its
episodes report aggregated by :func:`.stats.aggregate`. Rows depend on the records only, not on
the order they finished in, so the summary is the same for any number of workers.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

from . import paper, stats
from .metrics import METRICS
from .suites import Suite, config_hash, expand

__all__ = ["FORMAT", "build_rows", "build_summary"]

FORMAT = "transboat-bench/summary/1"


def build_rows(suite: Suite, records: Iterable[dict[str, Any]]) -> list[dict[str, Any]]:
    by_id = {r["id"]: r for r in records}
    groups: dict[tuple[str, str, str, str], list[dict[str, Any]]] = {}
    for spec in expand(suite):
        if spec.id in by_id:
            groups.setdefault(spec.row_key, []).append(by_id[spec.id])
    rows = []
    for (task, policy, form, sea), recs in groups.items():
        names = [k for k in METRICS if any(k in r["metrics"] for r in recs)]
        row_metrics = {
            k: stats.aggregate(
                [r["metrics"].get(k) for r in recs], stats.seed_for(task, policy, form, sea, k)
            )
            for k in names
        }
        rows.append(
            {
                "task": task,
                "policy": policy,
                "form": form,
                "sea": sea,
                "episodes": len(recs),
                "metrics": row_metrics,
            }
        )
    return rows


def build_summary(suite: Suite, records: Iterable[dict[str, Any]]) -> dict[str, Any]:
    rows = build_rows(suite, records)
    return {
        "format": FORMAT,
        "suite": suite.name,
        "config": config_hash(suite),
        "notes": list(suite.notes),
        "rows": rows,
        "paper": paper.compare(suite, rows),
    }
