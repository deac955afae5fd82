"""Run benchmarks on the code before a change and after it, side by side in one run.

Each benchmark script under ``benchmarks/`` prints its own figures (with ratios against a
reference it measures in the same process, since these machines are shared and noisy). This
runs a script on a git revision from before the change (checked out in a temporary worktree)
and on the working tree (or ``--after REV``), alternating ``--rounds`` times so that both sides
see the same load, and prints each run's output under a heading that names its side. Lines that
hold numbers are shown side by side (``before | after``) when the two outputs have the same
shape, so a figure that got worse stands out.

    python tools/compare_benchmarks.py --before 5429f9f benchmarks/bench_envs.py
    python tools/compare_benchmarks.py --before 5429f9f --rounds 2 \\
        benchmarks/bench_dynamics.py -- --quick

Arguments after ``--`` go to every script. Each side runs the script from its own tree (its own
version of the script and of the package). Exit status: 0, or 2 on bad input; a script that
fails is reported and its side marked failed.
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
_NUMBER = re.compile(r"[-+]?\d+(?:\.\d+)?(?:e[-+]?\d+)?")


def _git(*args: str) -> str:
    return subprocess.run(
        ["git", *args], cwd=ROOT, check=True, capture_output=True, text=True
    ).stdout.strip()


def _run(tree: Path, script: str, extra: list[str]) -> tuple[int, str]:
    env = dict(os.environ, PYTHONPATH=str(tree) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    proc = subprocess.run(
        [sys.executable, str(tree / script), *extra], cwd=tree, env=env,
        capture_output=True, text=True,
    )  # fmt: skip
    return proc.returncode, proc.stdout + (proc.stderr if proc.returncode else "")


def _shape(line: str) -> str:
    """A line with its numbers and spacing blanked out."""
    return " ".join(_NUMBER.sub("#", line).split())


def _side_by_side(before: str, after: str) -> list[str]:
    """The lines with numbers, ``before | after``, where the outputs have the same shape."""
    a, b = before.splitlines(), after.splitlines()
    if len(a) != len(b):
        return []
    rows = []
    for x, y in zip(a, b, strict=True):
        if _NUMBER.search(x) and _shape(x) == _shape(y) and x != y:
            rows.append(f"{x.rstrip()}  |  {y.strip()}")
        elif _NUMBER.search(x):
            rows.append(x.rstrip())
    return rows


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    extra: list[str] = []
    if "--" in argv:
        cut = argv.index("--")
        argv, extra = argv[:cut], argv[cut + 1 :]
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--before", required=True, help="git revision from before the change")
    ap.add_argument("--after", default=None, help="git revision (default: the working tree)")
    ap.add_argument("--rounds", type=int, default=1, help="before/after pairs (default 1)")
    ap.add_argument("scripts", nargs="+", help="benchmark scripts, relative to the repo root")
    args = ap.parse_args(argv)
    if args.rounds < 1:
        print(f"--rounds must be >= 1, got {args.rounds}")
        return 2
    try:
        revs = {"before": _git("rev-parse", "--verify", args.before + "^{commit}")}
        if args.after:
            revs["after"] = _git("rev-parse", "--verify", args.after + "^{commit}")
    except subprocess.CalledProcessError:
        print("unknown revision")
        return 2
    missing = [s for s in args.scripts if not (ROOT / s).is_file()]
    if missing:
        print(f"no such benchmark script: {', '.join(missing)}")
        return 2
    with tempfile.TemporaryDirectory(prefix="tb-bench-") as tmp:
        trees = {"after": ROOT}
        for side, sha in revs.items():
            trees[side] = Path(tmp) / side
            _git("worktree", "add", "--detach", str(trees[side]), sha)
        try:
            for script in args.scripts:
                for r in range(args.rounds):
                    out = {}
                    for side in ("before", "after"):
                        code, text = _run(trees[side], script, extra)
                        name = revs.get(side, "working tree")[:12]
                        status = "" if code == 0 else f" FAILED ({code})"
                        print(f"\n===== {script} round {r + 1}: {side} ({name}){status}")
                        print(text.rstrip())
                        out[side] = text
                    rows = _side_by_side(out["before"], out["after"])
                    if rows:
                        print(f"\n===== {script} round {r + 1}: before | after")
                        print("\n".join(rows))
        finally:
            for side in revs:
                _git("worktree", "remove", "--force", str(trees[side]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
