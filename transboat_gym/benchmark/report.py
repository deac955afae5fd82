"""What a run shows: the terminal tables (rich, with a plain-text fallback), the progress bar and
``report.md``."""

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
    groups: dict[tuple[str, ...], list[dict[str, Any]]] = {}
    for row in rows:
        groups.setdefault(tuple(row["metrics"]), []).append(row)
    out = []
    for names, group in groups.items():
        tasks = list(dict.fromkeys(r["task"] for r in group))
        header = ["task", "policy", "form", "sea", "n", *(_label(k) for k in names)]
        body = [
            [r["task"], r["policy"], r["form"], r["sea"], str(r["episodes"])]
            + [format_stat(k, r["metrics"][k]) for k in names]
            for r in group
        ]
        out.append((", ".join(tasks), header, body))
    return out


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
    paper = _paper_table(summary)
    try:
        from rich.console import Console
        from rich.table import Table
        from rich.text import Text
    except ImportError:
        for title, header, body in [*tables, ("paper comparison", *paper)]:
            print(f"\n{title}", file=file)
            print(" | ".join(header), file=file)
            for line in body:
                print(" | ".join(line), file=file)
        return
    console = Console(file=file, width=max(120, Console(file=file).width))
    for title, header, body in [*tables, (f"paper comparison ({summary['paper']['policy']})",
                                          *paper)]:  # fmt: skip
        table = Table(title=title, title_justify="left")
        for h in header:  # Text: "[mm]" is no markup tag
            table.add_column(Text(h), overflow="fold")
        for line in body:
            table.add_row(*(Text(c) for c in line))
        console.print(table)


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
    iqm_rows = []
    for r in summary["rows"]:
        for k, agg in r["metrics"].items():
            if agg["iqm"] is not None:
                scale = _DISPLAY.get(k, (1.0, ""))[0]
                iqm_rows.append(
                    [r["task"], r["policy"], r["form"], r["sea"], _label(k),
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
    header, body = _paper_table(summary)
    out += ["", f"## Against the paper (policy `{summary['paper']['policy']}`)", "",
            _md_table(header, body), ""]  # fmt: skip
    notes = [f"* {e['quantity']}: {e['note']}" for e in summary["paper"]["entries"] if "note" in e]
    out += notes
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
        what = f"{record['task']} {record['policy']} {record['form']} {record['sea']} " + (
            f"seed {record['seed']} ({record['wall_s']:.1f} s)"
        )
        if self._bar is not None:
            self._bar.update(self._task, advance=1, description=what)
        else:
            print(f"[{self.done}/{self.total}] {what}", flush=True)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.stop()
