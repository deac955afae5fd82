"""What a run shows: the terminal tables (rich, with a plain-text fallback), the progress bar and
``report.md``. A suite with fleet rows also gets the fleet table (build time, success,
collisions, energy and the speed-up against one boat, from ``summary["fleet"]``) and the
target's line."""

from __future__ import annotations

import sys
from collections.abc import Iterable
from typing import Any

from .metrics import METRICS

__all__ = ["Progress", "format_stat", "markdown_report", "print_tables"]

# metric -> (scale, shown unit) for display; summary.json keeps SI
_DISPLAY = {
    "mae_m": (1e3, "mm"),
    "max_err_m": (1e3, "mm"),
    "placement_err_m": (1e3, "mm"),
    "success_rate": (100.0, "%"),
}


def _label(name: str) -> str:
    unit = _DISPLAY.get(name, (1.0, METRICS[name][0]))[1]
    base = name.removesuffix("_m").removesuffix("_deg").removesuffix("_s").removesuffix("_j")
    return f"{base} [{unit}]"


def format_stat(name: str, agg: dict[str, Any], ci: bool = True) -> str:
    if agg["mean"] is None:
        return "-"
    scale = _DISPLAY.get(name, (1.0, ""))[0]
    v = agg["mean"] * scale
    text = f"{v:.3g}"
    lo, hi = agg["ci95"]
    if ci and lo is not None and hi > lo:
        text += f" [{lo * scale:.3g}, {hi * scale:.3g}]"
    return text


def _tables(rows: list[dict[str, Any]]) -> list[tuple[str, list[str], list[list[str]]]]:
    """One table per group of rows with the same metrics: (title, header, body)."""
    groups: dict[tuple, list[dict[str, Any]]] = {}
    for row in rows:
        groups.setdefault((tuple(row["metrics"]), "boats" in row), []).append(row)
    out = []
    for (names, fleet), group in groups.items():
        tasks = list(dict.fromkeys(r["task"] for r in group))
        key = ["boats", "layout"] if fleet else []
        header = ["task", "policy", "form", "sea", *key, "n", *(_label(k) for k in names)]
        body = [
            [r["task"], r["policy"], r["form"], r["sea"], *(str(r[k]) for k in key),
             str(r["episodes"])]
            + [format_stat(k, r["metrics"][k]) for k in names]
            for r in group
        ]  # fmt: skip
        out.append((", ".join(tasks), header, body))
    return out


def _fleet_table(summary: dict[str, Any]) -> tuple[list[str], list[list[str]]] | None:
    """The fleet scaling table (``None`` without fleet rows)."""
    fleet = summary.get("fleet")
    if not fleet:
        return None
    header = ["task", "policy", "layout", "blocks", "boats", "n", "build time [s]",
              "success [%]", "collisions (total)", "energy [J]", "time / 1 boat",
              "speed-up"]  # fmt: skip
    body = []
    for e in fleet["scaling"]:
        agg = {"mean": e["build_time_s"], "ci95": e.get("build_time_ci95", [None, None])}
        body.append(
            [e["task"], e["policy"], e["layout"], str(e["blocks"]), str(e["boats"]),
             str(e["episodes"]), format_stat("build_time_s", agg),
             _cell(None if e["success_rate"] is None else 100 * e["success_rate"], "{:.0f}"),
             _cell(e["collisions"], "{}"), _cell(e["energy_j"], "{:.4g}"),
             _cell(e["time_ratio"], "{:.3g}"), _cell(e["speedup"], "{:.3g}x")]
        )  # fmt: skip
    return header, body


def _fleet_lines(summary: dict[str, Any]) -> list[str]:
    fleet = summary.get("fleet") or {}
    lines = [f"target ({t['task']}, {t['policy']}): {t['quantity']}: {t['text']}"
             for t in fleet.get("targets", [])]  # fmt: skip
    if fleet and not lines:
        lines = ["target (4 boats <= 0.4x of 1 boat on the 6-block bridge, 0 collisions over "
                 "20 seeds): not evaluated, the suite lacks 1- and 4-boat bridge rows"]  # fmt: skip
    return lines


def _has_paper(summary: dict[str, Any]) -> bool:
    """Whether the suite holds anything to compare with the paper."""
    return any(e["sim"] is not None for e in summary["paper"]["entries"])


def _cell(value: Any, fmt: str) -> str:
    if value is None:
        return "-"
    return fmt.format(value) if isinstance(value, float) else str(value)


def _paper_table(summary: dict[str, Any]) -> tuple[list[str], list[list[str]]]:
    header = ["quantity", "paper", "simulated", "difference", "unit"]
    body = []
    for e in summary["paper"]["entries"]:
        body.append(
            [
                e["quantity"],
                str(e["paper"]),
                _cell(e["sim"], "{:.4g}"),
                _cell(e["difference"], "{:+.4g}"),
                e["unit"],
            ]
        )
    return header, body


def print_tables(summary: dict[str, Any], file: Any = None) -> None:
    """The summary's rows and its paper comparison in the terminal (mean [95 % CI])."""
    file = file or sys.stdout
    tables = _tables(summary["rows"])
    fleet = _fleet_table(summary)
    if fleet is not None:
        tables.append(("fleet: build time against one boat", *fleet))
    # a suite without the paper's experiments (e.g. fleet) skips the empty comparison
    if _has_paper(summary) or not summary.get("fleet"):
        tables.append((f"paper comparison ({summary['paper']['policy']})", *_paper_table(summary)))
    lines = _fleet_lines(summary)
    try:
        from rich.console import Console
        from rich.table import Table
        from rich.text import Text
    except ImportError:
        for title, header, body in tables:
            print(f"\n{title}", file=file)
            print(" | ".join(header), file=file)
            for line in body:
                print(" | ".join(line), file=file)
        for line in lines:
            print(line, file=file)
        return
    console = Console(file=file, width=max(120, Console(file=file).width))
    for title, header, body in tables:
        table = Table(title=title, title_justify="left")
        for h in header:  # Text: "[mm]" is no markup tag
            table.add_column(Text(h), overflow="fold")
        for line in body:
            table.add_row(*(Text(c) for c in line))
        console.print(table)
    for line in lines:
        console.print(Text(line))


def _md_table(header: list[str], body: Iterable[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(c.replace("|", "\\|") for c in line) + " |" for line in body]
    return "\n".join(lines)


def markdown_report(summary: dict[str, Any], timing: dict[str, Any], plots: list[str]) -> str:
    """``report.md``: the tables (mean, IQM, 95 % CI), the paper comparison, notes, plots."""
    out = [
        f"# transboat-bench: suite `{summary['suite']}`",
        "",
        f"Configuration `{summary['config']}`; {timing['episodes']} episodes "
        f"({timing['ran']} run now, {timing['episodes'] - timing['ran']} resumed) on "
        f"{timing['workers']} worker(s), engine `{timing['engine']}`, wall time "
        f"{timing['wall_s']:.1f} s.",
        "",
        "Each cell: mean [95 % bootstrap CI of the mean] (IQM in the second table). Units: "
        "mm for errors, % for success, SI otherwise; `summary.json` holds SI throughout.",
    ]
    if summary["notes"]:
        out += ["", "## Notes", ""] + [f"* {n}" for n in summary["notes"]]
    for title, header, body in _tables(summary["rows"]):
        out += ["", f"## {title}", "", _md_table(header, body)]
    fleet = _fleet_table(summary)
    if fleet is not None:
        out += ["", "## Fleet: build time against one boat", "",
                "Build time: mean over the episodes that completed the structure [95 % CI]; "
                "time / 1 boat: this mean over the one-boat row's; collisions: boat-boat "
                "contact onsets summed over the boats and episodes (one collision of two boats "
                "counts 2).", "", _md_table(*fleet), ""]  # fmt: skip
        out += [f"* {line}" for line in _fleet_lines(summary)]
    iqm_rows = []
    for r in summary["rows"]:
        fleet_key = f" ({r['boats']} boats, {r['layout']})" if "boats" in r else ""
        for k, agg in r["metrics"].items():
            if agg["iqm"] is not None:
                scale = _DISPLAY.get(k, (1.0, ""))[0]
                iqm_rows.append(
                    [r["task"] + fleet_key, r["policy"], r["form"], r["sea"], _label(k),
                     f"{agg['mean'] * scale:.4g}", f"{agg['iqm'] * scale:.4g}",
                     f"[{agg['ci95'][0] * scale:.4g}, {agg['ci95'][1] * scale:.4g}]",
                     str(agg.get("n", r["episodes"]))]
                )  # fmt: skip
    out += [
        "",
        "## Every metric: mean, IQM, 95 % CI",
        "",
        _md_table(
            ["task", "policy", "form", "sea", "metric", "mean", "IQM", "95 % CI", "n"], iqm_rows
        ),
    ]
    if _has_paper(summary) or not summary.get("fleet"):
        header, body = _paper_table(summary)
        out += ["", f"## Against the paper (policy `{summary['paper']['policy']}`)", "",
                _md_table(header, body), ""]  # fmt: skip
        out += [f"* {e['quantity']}: {e['note']}" for e in summary["paper"]["entries"]
                if "note" in e]  # fmt: skip
    if plots:
        out += ["", "## Plots", ""] + [f"![{p}]({p})" for p in plots]
    return "\n".join(out) + "\n"


class Progress:
    """A progress bar over episodes (rich), or one line per episode without rich."""

    def __init__(self, total: int, done: int, enabled: bool = True) -> None:
        self.total, self.done = total, done
        self._bar = None
        self.quiet = not enabled
        if self.quiet:
            return
        try:
            from rich.progress import (
                BarColumn,
                MofNCompleteColumn,
                TextColumn,
                TimeElapsedColumn,
                TimeRemainingColumn,
            )
            from rich.progress import Progress as RichProgress
        except ImportError:
            return
        self._bar = RichProgress(
            TextColumn("[bold]episodes"), BarColumn(), MofNCompleteColumn(),
            TimeElapsedColumn(), TimeRemainingColumn(), TextColumn("{task.description}"),
            transient=False,
        )  # fmt: skip
        self._task = self._bar.add_task("", total=total, completed=done)
        self._bar.start()

    def advance(self, record: dict[str, Any]) -> None:
        self.done += 1
        if self.quiet:
            return
        fleet = f"{record['boats']} boats {record['layout']} " if "boats" in record else ""
        what = f"{record['task']} {fleet}{record['policy']} {record['form']} {record['sea']} " + (
            f"seed {record['seed']} ({record['wall_s']:.1f} s)"
        )
        if self._bar is not None:
            self._bar.update(self._task, advance=1, description=what)
        else:
            print(f"[{self.done}/{self.total}] {what}", flush=True)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.stop()
