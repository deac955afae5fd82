"""Check that a change leaves the benchmark's answers byte for byte as they were.

Runs ``transboat-bench`` on the built-in suites twice, once on the code of a git revision from
before the change (``--before``, checked out in a temporary git worktree) and once on the working
tree (or ``--after REV``), with the same seeds, and compares the two ``summary.json`` files byte
for byte. Each side runs its own revision's ``transboat-bench`` entry point (read from that
revision's ``pyproject.toml``), so the check survives the CLI moving between packages.

    python tools/check_identical.py --before 5429f9f                 # quick, paper, fleet
    python tools/check_identical.py --before 5429f9f --suite quick   # one suite
    python tools/check_identical.py --before 5429f9f --after HEAD

The ``--before`` revision's results are kept under ``runs/identity/<sha>/<suite>/`` and reused on
the next call (``--fresh`` reruns them); the side under test is always rerun. Exit status: 0
when every suite is identical, 1 when one differs (the first differing lines are printed), 2 on
bad input. Needs Python 3.11+ (``tomllib``).
"""

from __future__ import annotations

import argparse
import difflib
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import tomllib

ROOT = Path(__file__).resolve().parent.parent
SUITES = ("quick", "paper", "fleet")


def _git(*args: str, cwd: Path = ROOT) -> str:
    return subprocess.run(
        ["git", *args], cwd=cwd, check=True, capture_output=True, text=True
    ).stdout.strip()


def _entry_point(tree: Path) -> tuple[str, str]:
    """``(module, function)`` of the ``transboat-bench`` script declared in ``tree``."""
    with open(tree / "pyproject.toml", "rb") as fh:
        scripts = tomllib.load(fh)["project"]["scripts"]
    module, _, func = scripts["transboat-bench"].partition(":")
    return module, func


def _run_suite(tree: Path, suite: str, out: Path, workers: int) -> Path:
    """Run one suite on the code in ``tree``; returns the path of its ``summary.json``."""
    module, func = _entry_point(tree)
    if out.exists():
        shutil.rmtree(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    argv = ["transboat-bench", "--suite", suite, "--out", str(out), "--workers", str(workers)]
    argv += ["--no-plots", "--quiet"]
    code = f"import sys; from {module} import {func} as m; sys.argv = {argv!r}; sys.exit(m())"
    env = dict(os.environ, PYTHONPATH=str(tree) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    # Run from inside the tree so that nothing of another checkout comes first on sys.path.
    proc = subprocess.run([sys.executable, "-c", code], cwd=tree, env=env)
    if proc.returncode != 0:
        raise SystemExit(f"transboat-bench --suite {suite} failed in {tree} ({proc.returncode})")
    return out / "summary.json"


def _compare(suite: str, before: Path, after: Path) -> bool:
    a, b = before.read_bytes(), after.read_bytes()
    if a == b:
        print(f"{suite}: identical ({len(a)} bytes, {before} == {after})")
        return True
    print(f"{suite}: DIFFERENT ({before} vs {after})")
    diff = difflib.unified_diff(
        a.decode().splitlines(), b.decode().splitlines(), "before", "after", lineterm="", n=1
    )
    for i, line in enumerate(diff):
        if i >= 40:
            print("  ...")
            break
        print("  " + line)
    return False


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--before", required=True, help="git revision from before the change")
    ap.add_argument("--after", default=None, help="git revision (default: the working tree)")
    ap.add_argument("--suite", action="append", choices=SUITES, help="default: all three")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--fresh", action="store_true", help="rerun the revisions' cached results")
    args = ap.parse_args(argv)
    suites = args.suite or list(SUITES)
    try:
        before = _git("rev-parse", "--verify", args.before + "^{commit}")
        after = _git("rev-parse", "--verify", args.after + "^{commit}") if args.after else None
    except subprocess.CalledProcessError:
        print(f"unknown revision: {args.before if args.after is None else args.after}")
        return 2
    store = ROOT / "runs" / "identity"
    same = True
    with tempfile.TemporaryDirectory(prefix="tb-identity-") as tmp:
        trees: dict[str, Path] = {}
        for sha in {before, after} - {None}:
            trees[sha] = Path(tmp) / sha[:12]
            _git("worktree", "add", "--detach", str(trees[sha]), sha)
        try:
            for suite in suites:
                summary = store / before[:12] / suite / "summary.json"
                if args.fresh or not summary.exists():
                    summary = _run_suite(trees[before], suite, summary.parent, args.workers)
                # The side under test is always rerun (also when it is the same revision: then
                # the check is one of determinism).
                tree, name = (ROOT, "worktree") if after is None else (trees[after], after[:12])
                again = _run_suite(tree, suite, store / f"after-{name}" / suite, args.workers)
                same &= _compare(suite, summary, again)
        finally:
            for tree in trees.values():
                _git("worktree", "remove", "--force", str(tree))
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
