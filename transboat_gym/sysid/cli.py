"""``transboat-sysid``: identify a boat's parameter functions from its logs (Section III-B).

    transboat-sysid LOG [LOG ...] --out params.json [--model paper|rich] [--order 2]
                    [--symmetric | --no-symmetric] [--plots DIR] [--commands a,b,c,d]
                    [--expansion L] [--rate-hz HZ] [--validate LOG ...]

Each LOG is a file (CSV/Parquet column table, Motive CSV export, hardware JSON lines; see
:mod:`.logs`) or a folder searched recursively for them. The expansion of each run is its ``l``
column (Motive takes: ``--expansion``, a sidecar or the ``Extension_<cm>`` folder). Prints the
stage-1 table, the fitted polynomials beside Table II and the residuals per run; writes the
parameter file (:mod:`.results`) atomically, and with ``--plots`` the Fig. 8-style figures.
Exit status 0, or 2 with a message naming the file, column or row on bad input.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from .fit import identify, validate
from .logs import EVENTS_SUFFIX, decimate, read_log
from .models import ModelStructure
from .results import document, plain, points_table, polynomial_table, residual_table, write_json

__all__ = ["check_outputs", "collect_logs", "main"]

_SUFFIXES = (".csv", ".parquet", ".pq", ".jsonl")


def _commands(text: str) -> tuple[int, int, int, int]:
    try:
        cmds = tuple(int(x) for x in text.replace(" ", "").split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"--commands takes a,b,c,d integers, got {text!r}"
        ) from None
    if len(cmds) != 4:
        raise argparse.ArgumentTypeError(f"--commands takes 4 board commands, got {text!r}")
    return cmds  # type: ignore[return-value]


def collect_logs(
    paths: Sequence[str | Path],
    commands: Sequence[int] | None = None,
    l: float | None = None,
    rate_hz: float | None = None,
) -> dict[float, dict[str, dict[str, Any]]]:
    """Read every log (folders searched recursively) and group them by expansion:
    ``{l: {file name: log}}``. A log whose ``l`` varies is an error (the fit is per expansion)."""
    files: list[Path] = []
    for p in map(Path, paths):
        if p.is_dir():
            found = sorted(
                f
                for f in p.rglob("*")
                if f.suffix.lower() in _SUFFIXES and not f.name.endswith(EVENTS_SUFFIX)
            )
            if not found:
                raise ValueError(f"{p}: no log file ({', '.join(_SUFFIXES)}) in this folder")
            files += found
        else:
            files.append(p)
    by_l: dict[float, dict[str, dict[str, Any]]] = {}
    for f in files:
        log = read_log(f, commands=commands, l=l) if (commands or l is not None) else read_log(f)
        ls = log["l"]
        if ls.max() - ls.min() > 1e-6:
            raise ValueError(
                f"log {f}: column l varies ({ls.min()} to {ls.max()} m); "
                "a run must keep one expansion"
            )
        key = round(float(ls[0]), 6)
        by_l.setdefault(key, {})[str(f)] = decimate(log, rate_hz)
    return by_l


def _writable_folder(folder: Path, option: str, target: Path) -> None:
    """Refuse ``folder`` (to hold ``target``, ``option``'s value) where it could not be made:
    the nearest part of it that exists must be a folder this user can write into."""
    for part in (folder, *folder.parents):
        if part.exists():
            if not part.is_dir():
                raise ValueError(f"{option} {target}: {part} is a file, not a folder")
            if not os.access(part, os.W_OK | os.X_OK):
                raise ValueError(f"{option} {target}: the folder {part} is not writable")
            return


def check_outputs(out: Path, plots: Path | None = None) -> None:
    """Refuse an ``--out`` (the parameter file) or ``--plots`` (a folder) that could not be
    written, before the fit spends its minutes; missing folders are created later."""
    if out.is_dir():
        raise ValueError(
            f"--out {out} is a directory; expected the path of the parameter file to write "
            f"(e.g. {out / 'params.json'})"
        )
    _writable_folder(out.parent, "--out", out)
    if plots is not None:
        if plots.exists() and not plots.is_dir():
            raise ValueError(f"--plots {plots} is a file; expected a folder for the figures")
        _writable_folder(plots, "--plots", plots)


def _print_table(title: str, header: list[str], rows: list[list[str]]) -> None:
    try:
        from rich.console import Console
        from rich.markup import escape
        from rich.table import Table
    except ImportError:
        print(f"\n{title}\n{plain(header, rows)}")
        return
    table = Table(title=title)
    for h in header:
        table.add_column(escape(h), justify="right", overflow="fold")
    for r in rows:
        table.add_row(*map(escape, r))
    Console().print(table)


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog="transboat-sysid", description=__doc__.split("\n")[0] if __doc__ else None
    )
    ap.add_argument("logs", nargs="+", metavar="LOG", help="log files or folders of them")
    ap.add_argument("--out", required=True, type=Path, help="parameter file to write (JSON)")
    ap.add_argument("--model", default="paper", choices=[m.value for m in ModelStructure])
    ap.add_argument("--order", type=int, default=2, help="degree of Eq. (18) (default 2)")
    ap.add_argument(
        "--symmetric",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="impose m1 = m2 and Xu = Yv (the paper's choice; default on)",
    )
    ap.add_argument("--plots", type=Path, metavar="DIR", help="write Fig. 8-style plots here")
    ap.add_argument("--commands", type=_commands, help="Motive takes: the 4 board commands a,b,c,d")
    ap.add_argument("--expansion", type=float, metavar="L", help="Motive takes: expansion [m]")
    ap.add_argument(
        "--rate-hz", type=float, help="fit every k-th row, about this rate (default: all rows)"
    )
    ap.add_argument(
        "--fit-initial-velocity",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="also fit each run's initial u, v, r (default on)",
    )
    ap.add_argument("--thrust-time-constant", type=float, default=0.15, help="rich model's lag [s]")
    ap.add_argument("--validate", nargs="+", metavar="LOG", help="held-out logs to score")
    return ap


def main(argv: Sequence[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    try:
        check_outputs(args.out, args.plots)
        logs = collect_logs(args.logs, args.commands, args.expansion, args.rate_hz)
        kwargs: dict[str, Any] = {"fit_initial_velocity": args.fit_initial_velocity}
        if args.model == "rich":
            kwargs["thrust_time_constant_s"] = args.thrust_time_constant
        params, report = identify(
            logs, order=args.order, symmetric=args.symmetric, model=args.model, **kwargs
        )
        held = None
        if args.validate:
            vlogs = collect_logs(args.validate, args.commands, args.expansion, args.rate_hz)
            held = validate(vlogs, params, report["drag"], args.thrust_time_constant)
        doc = document(params, report, sources=[n for v in logs.values() for n in v])
        if held is not None:
            doc["_validation"] = held
        args.out.parent.mkdir(parents=True, exist_ok=True)
        write_json(args.out, doc)
        plots = []
        if args.plots is not None:
            from .plots import plot_identification

            plots = plot_identification(params, report, args.plots)
    except ValueError as e:
        print(f"transboat-sysid: error: {e}", file=sys.stderr)
        return 2
    _print_table(f"Stage 1 ({args.model} model), per expansion", *points_table(report))
    _print_table(
        "Eq. (18) polynomials, highest order first", *polynomial_table(params, report["drag"])
    )
    _print_table("Residuals per run", *residual_table(report))
    if held is not None:
        print(
            f"held-out: rms speed {held['rms_speed']:.4f} m/s, rms r {held['rms_r']:.4f} rad/s "
            f"over {len(held['runs'])} runs"
        )
    print(f"wrote {args.out}")
    for p in plots:
        print(f"wrote {p}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
