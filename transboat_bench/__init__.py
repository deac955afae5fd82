"""The benchmark: the paper's experiments (and any user suite) over any policy.

``transboat-bench`` (:mod:`.cli`) runs a suite (:mod:`.suites`, from a file :mod:`.suite_file`)
of episodes (:mod:`.episode`), each by its task's record (:mod:`.tasks`: one boat
:mod:`.single`, several :mod:`.fleet`), resolving policies by name (:mod:`.registry`), over
worker processes or Ray (:mod:`.runner`), into ``episodes.jsonl`` (:mod:`.store`, records
:mod:`.records`); per-episode metrics (:mod:`.metrics`) are aggregated with mean, IQM and
bootstrap intervals (:mod:`.stats`) into ``summary.json`` (:mod:`.summary`, contract in
:mod:`.schema`) with the paper's numbers beside them (:mod:`.paper`), shown as tables and
``report.md`` (:mod:`.report`) and plots (:mod:`.plots`). Design: ``docs/design/benchmark.md``.
A package above the core, the baselines and the agents: it imports them, none of them
imports it.
"""

from __future__ import annotations

__all__ = ["main"]


def main(argv: list[str] | None = None) -> int:
    """The ``transboat-bench`` CLI (see :mod:`.cli`)."""
    from .cli import main as _main

    return _main(argv)
