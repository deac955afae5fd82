"""``transboat-bench``: run a benchmark suite, print the tables, write the results.

Usage: ``transboat-bench [--suite paper|quick|fleet|FILE.yaml] [--policy NAME ...] [--workers K]
[--engine process|ray [--address ADDR]] [--episode-time-limit S] [--out DIR [--resume]]
[--no-plots] [--quiet]``; ``transboat-bench --list`` names the suites and policies. Also
``python -m transboat_bench``. Exit status: 0 on success, 1 when an episode raised (the run
stops) or failed (past its time limit, its policy ended the process: the run goes on and the
summary leaves it out), 2 on bad input or an ``--out`` in use by another run or not writable
(nothing written), 130 when interrupted; after 1 or 130 what finished is in
``DIR/episodes.jsonl``: rerun with ``--resume``.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

from transboat_gym.files import atomic_write_text

from . import (
    episode,
    lock,
    plots,
    registry,
    report,
    runner,
    schema,
    store,
    suite_file,
    suites,
    summary,
    table_i,
    tasks,
)
from .records import is_failed

__all__ = ["main"]


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog="transboat-bench",
        description="Run the TransBoat benchmark: the paper's experiments, or your own suite.",
    )
    ap.add_argument(
        "--suite",
        default="paper",
        help=f"{' | '.join(suites.BUILTIN_SUITES)} | a YAML suite file (default: paper)",
    )
    ap.add_argument(
        "--policy",
        action="append",
        metavar="NAME",
        help="run these policies instead of the suite's (repeatable): nmpc, pid, zero, random, "
        "module:Class, a saved agent .zip, or a shipped agent's name; for fleet tasks "
        "fleet-pid, fleet-nmpc, zero, random",
    )
    ap.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1),
                    help="worker processes (default: min(2, cores))")  # fmt: skip
    ap.add_argument("--engine", default="process", choices=[e.value for e in runner.Engine])
    ap.add_argument("--address", default=None, help="Ray cluster address (--engine ray)")
    ap.add_argument(
        "--episode-time-limit",
        type=float,
        default=None,
        metavar="SECONDS",
        help="stop an episode after this much wall time and record it as failed (0: no limit; "
        f"default: the suite's episode_time_limit_s, else {runner.DEFAULT_EPISODE_TIME_LIMIT_S:g})",
    )
    ap.add_argument("--out", default=None, metavar="DIR", help="write the results here")
    ap.add_argument("--resume", action="store_true", help="continue the run in --out")
    ap.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    ap.add_argument("--quiet", action="store_true", help="no progress bar")
    ap.add_argument("--list", action="store_true", help="list suites and policies, then exit")
    return ap


def _list() -> None:
    for name, make in suites.BUILTIN_SUITES.items():
        suite = make()
        n = len(suites.expand(suites.resolve_agents(suite)))
        print(f"suite {name}: {suite.description} ({n} episodes)")
        for t in suite.tasks:
            own = "".join(f" {f} {list(getattr(t, f))}" for f in tasks.get(t.kind).suite_fields)
            print(f"  {t.name}: {t.env_id} {dict(t.options)}{own} policies {list(t.policies)} "
                  f"forms {list(t.forms)} seas {list(t.seas)} seeds {len(t.seeds)}")  # fmt: skip
    print(f"built-in policies: {', '.join(registry.BUILTINS)}; also module:Class, agent.zip")
    print(
        f"fleet policies (env fleet): {', '.join(tasks.get('fleet').policies)}; also module:Class"
    )
    print(f"shipped agents: {', '.join(registry.available_agents()) or 'none yet'}")


def _timing_by_task(records: list[dict[str, Any]]) -> str:
    by: dict[str, float] = {}
    for r in records:
        by[r["task"]] = by.get(r["task"], 0.0) + r["wall_s"]
    return ", ".join(f"{k} {v:.1f} s" for k, v in by.items())


def run(args: argparse.Namespace) -> int:
    t0 = time.perf_counter()
    suite = suite_file.get_suite(args.suite)
    if args.policy:
        suite = replace(
            suite, tasks=tuple(replace(t, policies=tuple(args.policy)) for t in suite.tasks)
        )
    specs = suites.expand(suite)
    episode.check_envs(specs)
    if args.engine == "ray":
        runner.require_ray()  # before any episode runs
    limit = _time_limit(args.episode_time_limit, suite)
    config = suites.config_hash(suite)
    with lock.hold(args.out):  # one run at a time in --out; released however this run ends
        return _run(args, suite, specs, config, limit, t0)


def _run(
    args: argparse.Namespace,
    suite: suites.Suite,
    specs: list[suites.EpisodeSpec],
    config: str,
    limit: float,
    t0: float,
) -> int:
    st = store.open_store(args.out, suite.name, config, args.resume)
    todo = [s for s in specs if s.id not in st.done()]
    progress = report.Progress(len(specs), len(specs) - len(todo), enabled=not args.quiet)

    def on_result(record: dict[str, Any]) -> None:
        st.append(record)
        progress.advance(record)

    try:
        runner.run_all(todo, on_result, workers=args.workers, engine=args.engine,
                       address=args.address, time_limit_s=limit)  # fmt: skip
    except episode.EpisodeError as exc:
        kept = f"; the {len(st.records)} finished are kept, rerun with --resume" * bool(args.out)
        print(f"transboat-bench: {exc}{kept}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        progress.close()
        st.close()
        where = f"; {len(st.records)} episodes are in {args.out}/{store.EPISODES}, rerun with "
        print(
            "transboat-bench: interrupted"
            + (f"{where}--resume" if args.out else " (no --out: nothing kept)"),
            file=sys.stderr,
        )
        return 130
    finally:
        progress.close()
        st.close()
    records = [st.records[s.id] for s in specs if s.id in st.records]
    failed = [r for r in records if is_failed(r)]
    # the boat's own figures, no episode's: measured on every run of the paper's experiments
    paper_tasks = any(tasks.get(t.kind).paper_experiment for t in suite.tasks)
    result = summary.build_summary(suite, records, table_i.table_i() if paper_tasks else None)
    records = [r for r in records if not is_failed(r)]
    schema.validate_summary(result)
    wall = time.perf_counter() - t0
    report.print_tables(result)
    if args.out:
        out = Path(args.out)
        written = [] if args.no_plots else plots.write_plots(out, records, result)
        atomic_write_text(out / "summary.json", json.dumps(result, indent=1) + "\n")
        timing = {"episodes": len(specs), "ran": len(todo), "workers": args.workers,
                  "engine": args.engine, "wall_s": time.perf_counter() - t0}  # fmt: skip
        atomic_write_text(out / "report.md", report.markdown_report(result, timing, written))
        wall = time.perf_counter() - t0
        print(f"wrote {out}/summary.json, report.md, {store.EPISODES}, {len(written)} plots")
    for note in result["notes"]:
        print(f"note: {note}")
    print(f"episode time by task (summed over workers): {_timing_by_task(records)}")
    print(
        f"suite {suite.name}: {len(specs)} episodes ({len(todo)} run, "
        f"{len(specs) - len(todo)} resumed) in {wall:.1f} s wall with {args.workers} "
        f"worker(s), engine {args.engine}"
    )
    if failed:
        kept = f" (recorded in {args.out}/{store.EPISODES}; --resume runs them again)" * bool(
            args.out
        )
        print(f"transboat-bench: {len(failed)} episode(s) failed{kept}:", file=sys.stderr)
        for r in failed:
            print(f"  {r['error']}", file=sys.stderr)
        return 1
    return 0


def _time_limit(flag: float | None, suite: suites.Suite) -> float:
    """The episode time limit [s] (0: none): ``--episode-time-limit``, else the suite's, else
    :data:`.runner.DEFAULT_EPISODE_TIME_LIMIT_S`."""
    if flag is None:
        flag = suite.episode_time_limit_s
    if flag is None:
        return runner.DEFAULT_EPISODE_TIME_LIMIT_S
    if not 0 <= flag < float("inf"):
        raise ValueError(
            f"--episode-time-limit must be a number of seconds >= 0 (0: no limit), got {flag!r}"
        )
    return float(flag)


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    if args.list:
        _list()
        return 0
    try:
        return run(args)
    except ValueError as exc:
        print(f"transboat-bench: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
