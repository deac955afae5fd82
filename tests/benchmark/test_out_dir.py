"""The ``--out`` folder under faults: one run at a time, foreign outputs and read-only folders
refused before any episode runs."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from transboat_bench import cli, store

ROOT = Path(__file__).resolve().parents[2]
SLOW = """
name: slow
tasks:
  - env: tracking
    policies: [tests.benchmark.policies:Slow]
    episodes: 3
    max_episode_steps: 40
"""
ZERO = """
name: zero
tasks:
  - env: tracking
    policies: [zero]
    max_episode_steps: 10
"""


OTHER_SUMMARY = json.dumps(
    {"format": "transboat-bench/summary/1", "suite": "paper", "config": "0123456789abcdef"}
)


def _bench(*args: str) -> list[str]:
    return [sys.executable, "-m", "transboat_bench", *args]


def _wait_for(cond, what: str, proc=None, limit_s: float = 120.0) -> None:
    deadline = time.monotonic() + limit_s
    while not cond():
        if proc is not None and proc.poll() is not None:
            pytest.fail(f"the run ended (status {proc.returncode}) before {what}")
        if time.monotonic() > deadline:
            pytest.fail(f"no {what} within {limit_s} s")
        time.sleep(0.05)


def test_a_second_run_into_a_busy_out_is_refused_naming_the_holder(tmp_path, capsys):
    slow, zero, out = tmp_path / "slow.yaml", tmp_path / "zero.yaml", tmp_path / "out"
    slow.write_text(SLOW)
    zero.write_text(ZERO)
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    first = subprocess.Popen(
        _bench("--suite", str(slow), "--out", str(out), "--workers", "1", "--quiet",
               "--no-plots"),
        cwd=ROOT, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )  # fmt: skip
    try:
        _wait_for((out / store.EPISODES).exists, "episodes.jsonl", first)
        # another configuration, and the same one resumed: both refused while the first runs
        for args in (["--suite", str(zero)], ["--suite", str(slow), "--resume"]):
            assert cli.main([*args, "--out", str(out), "--workers", "1", "--quiet"]) == 2
            err = capsys.readouterr().err
            assert "in use by another transboat-bench run" in err
            assert f"pid {first.pid}" in err and str(out) in err
        assert first.poll() is None, "the first run must still be running"
    finally:
        first.send_signal(signal.SIGKILL)
        first.wait()
    # the lock died with its holder: the killed run resumes, nothing of the refused runs in it
    assert cli.main(["--suite", str(slow), "--out", str(out), "--resume", "--workers", "1",
                     "--quiet", "--no-plots"]) == 0  # fmt: skip
    records = [json.loads(x) for x in (out / store.EPISODES).read_text().splitlines()]
    assert {r["suite"] for r in records} == {"slow"} and len(records) == 3
    assert json.loads((out / "summary.json").read_text())["suite"] == "slow"


def _read_only_dir(tmp_path: Path) -> Path:
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    try:
        (ro / "probe").write_text("x")
    except PermissionError:
        return ro
    # root ignores the mode bits: sysfs refuses new files to everyone
    (ro / "probe").unlink()
    if not Path("/sys/kernel").is_dir():
        pytest.skip("no folder this user cannot write")
    return Path("/sys/kernel")


def test_a_read_only_out_is_a_clear_error_before_any_episode(tmp_path, capsys):
    ro = _read_only_dir(tmp_path)
    before = sorted(p.name for p in ro.iterdir())
    assert cli.main(["--suite", "quick", "--out", str(ro), "--workers", "1", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert f"--out {str(ro)!r} is not writable" in err and "Traceback" not in err
    assert sorted(p.name for p in ro.iterdir()) == before
    ro_sub = ro / "run"
    assert cli.main(["--suite", "quick", "--out", str(ro_sub), "--quiet"]) == 2
    assert f"--out {str(ro_sub)!r}" in capsys.readouterr().err
    assert not ro_sub.exists()


@pytest.mark.parametrize(
    ("name", "content"),
    [
        ("summary.json", '{"format": "someone-else/1", "rows": []}\n'),
        ("summary.json", "not json"),
        ("summary.json", OTHER_SUMMARY),
        ("report.md", "# my notes\n\nkeep these\n"),
        ("report.md", "# transboat-bench: suite `paper`\n\nConfiguration `0123456789abcdef`;\n"),
    ],
    ids=["other-format", "not-json", "other-config", "my-notes", "other-report"],
)
def test_a_foreign_summary_or_report_is_refused_untouched(tmp_path, capsys, name, content):
    (tmp_path / name).write_text(content)
    for extra in ([], ["--resume"]):
        assert cli.main(["--suite", "quick", "--out", str(tmp_path), "--quiet", *extra]) == 2
        err = capsys.readouterr().err
        assert f"{tmp_path / name} was not written by this run" in err
        assert "nothing was overwritten" in err
    assert (tmp_path / name).read_text() == content
    assert sorted(p.name for p in tmp_path.iterdir()) == [name]


def test_our_own_summary_and_report_are_rewritten_on_resume(tmp_path):
    zero = tmp_path / "zero.yaml"
    zero.write_text(ZERO)
    args = ["--suite", str(zero), "--out", str(tmp_path / "out"), "--workers", "1", "--quiet",
            "--no-plots"]  # fmt: skip
    assert cli.main(args) == 0
    first = (tmp_path / "out" / "summary.json").read_text()
    assert cli.main([*args, "--resume"]) == 0
    assert (tmp_path / "out" / "summary.json").read_text() == first
    assert (tmp_path / "out" / "report.md").read_text().startswith("# transboat-bench: suite")
