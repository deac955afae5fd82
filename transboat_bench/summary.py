"""Episode records -> ``summary.json`` rows (schema: :mod:`.schema`).

One row per (suite task, policy, form, sea state), and for a fleet task also per fleet size and
layout (the row's optional ``boats`` and ``layout``), in the suite's order, with every metric
its episodes report aggregated by :func:`.stats.aggregate`. A suite with fleet tasks also gets
the ``fleet`` object (its task's :attr:`.tasks.Task.summarize`, :func:`.fleet.scaling`: build
time against one boat, the issue's target). Rows depend on the records only, not on the order
they finished in, so the summary is the same for any number of workers.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

from . import paper, stats, tasks
from .metrics import METRICS
from .records import is_failed
from .store import SUMMARY_FORMAT_PREFIX
from .suites import Suite, config_hash, expand

__all__ = ["FORMAT", "build_rows", "build_summary"]

FORMAT = f"{SUMMARY_FORMAT_PREFIX}1"


def build_rows(suite: Suite, records: Iterable[dict[str, Any]]) -> list[dict[str, Any]]:
    by_id = {r["id"]: r for r in records}
    groups: dict[tuple, list[dict[str, Any]]] = {}
    own_fields: dict[tuple, tuple[str, ...]] = {}
    for spec in expand(suite):
        if spec.id in by_id:
            groups.setdefault(spec.row_key, []).append(by_id[spec.id])
            own_fields[spec.row_key] = tasks.get(spec.kind).spec_fields
    rows = []
    for key, recs in groups.items():
        task, policy, form, sea = key[:4]
        # a fleet row's bootstrap seed names its fleet size and layout too
        names_for_seed = [str(k) for k in key]
        names = [k for k in METRICS if any(k in r["metrics"] for r in recs)]
        row_metrics = {
            k: stats.aggregate(
                [r["metrics"].get(k) for r in recs], stats.seed_for(*names_for_seed, k)
            )
            for k in names
        }
        row: dict[str, Any] = {"task": task, "policy": policy, "form": form, "sea": sea}
        row.update(zip(own_fields[key], key[4:], strict=True))  # a fleet's boats, layout
        row["episodes"] = len(recs)
        row["metrics"] = row_metrics
        rows.append(row)
    return rows


def build_summary(
    suite: Suite,
    records: Iterable[dict[str, Any]],
    table_i: list[dict[str, Any]] | None = None,
) -> dict[str, Any]:
    """The summary of ``records``; a failed episode's (:func:`.records.failed`) is left out of
    the rows and named in the notes. ``table_i``, the boat's Table I figures measured for this
    run (:func:`.table_i.table_i`), adds the ``table_i`` object and its rows of the paper
    comparison; without it both are as before."""
    records = list(records)
    failed = [r for r in records if is_failed(r)]
    rows = build_rows(suite, [r for r in records if not is_failed(r)])
    out = {
        "format": FORMAT,
        "suite": suite.name,
        "config": config_hash(suite),
        "notes": [*suite.notes, *(f"left out of the rows: {r['error']}" for r in failed)],
        "rows": rows,
        "paper": paper.compare(suite, rows, table_i),
    }
    if table_i is not None:
        out["table_i"] = table_i
    # only a suite with such rows (fleet rows): the others' summaries are unchanged
    for task in tasks.TASKS.values():
        if task.summarize is None or task.summary_key is None:
            continue
        extra = task.summarize(suite, rows)
        if extra is not None:
            out[task.summary_key] = extra
    return out
