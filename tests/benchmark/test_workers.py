"""Policies that hang or end their process, and a run killed with ``kill -9``: the run goes on
(or ends) with a message naming the policy and the episode, and no worker outlives it."""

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
POL = "tests.benchmark.policies"


def _suite(tmp_path: Path, policies: list[str], steps: int = 10, episodes: int = 1) -> Path:
    path = tmp_path / "suite.yaml"
    path.write_text(
        f"name: misbehave\ntasks:\n  - env: tracking\n    policies: [{', '.join(policies)}]\n"
        f"    episodes: {episodes}\n    max_episode_steps: {steps}\n"
    )
    return path


def _bench(*args: str, **kw) -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    cmd = [sys.executable, "-m", "transboat_bench", "--quiet", "--no-plots", *args]
    return subprocess.Popen(cmd, cwd=ROOT, env=env, text=True, **kw)


def _finish(proc: subprocess.Popen, limit_s: float = 300.0) -> tuple[int, str]:
    try:
        _, err = proc.communicate(timeout=limit_s)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.communicate()
        pytest.fail(f"the run did not end within {limit_s} s")
    return proc.returncode, err


def _records(out: Path) -> dict[str, dict]:
    lines = (out / store.EPISODES).read_text().splitlines()
    return {json.loads(x)["policy"]: json.loads(x) for x in lines}


def test_a_policy_that_never_returns_is_stopped_at_the_time_limit_and_the_run_goes_on(tmp_path):
    suite = _suite(tmp_path, [f"{POL}:Hang", "zero"])
    out = tmp_path / "out"
    proc = _bench("--suite", str(suite), "--out", str(out), "--workers", "1",
                  "--episode-time-limit", "20", stderr=subprocess.PIPE)  # fmt: skip
    code, err = _finish(proc)
    assert code == 1, err
    assert f"policy '{POL}:Hang' did not finish episode" in err and "20 s" in err
    recs = _records(out)
    assert "within the episode time limit" in recs[f"{POL}:Hang"]["error"]
    assert "error" not in recs["zero"] and recs["zero"]["steps"] == 10
    summary = json.loads((out / "summary.json").read_text())
    assert [r["policy"] for r in summary["rows"]] == ["zero"]
    assert any(f"{POL}:Hang" in n for n in summary["notes"])


def test_a_policy_calling_sys_exit_or_os_exit_is_a_failed_episode_named_in_the_message(
    tmp_path,
):
    suite = _suite(tmp_path, [f"{POL}:Exit", f"{POL}:HardExit", "zero"])
    out = tmp_path / "out"
    proc = _bench("--suite", str(suite), "--out", str(out), "--workers", "1",
                  stderr=subprocess.PIPE)  # fmt: skip
    code, err = _finish(proc)
    assert code == 1, err
    assert "3 episodes (3 run, 0 resumed)" not in err  # that is stdout; the failures are here
    assert f"policy '{POL}:Exit' raised SystemExit(3) in episode" in err
    assert f"policy '{POL}:HardExit' ended its worker process (exit code 7) in episode" in err
    recs = _records(out)
    assert "error" not in recs["zero"]
    assert "SystemExit(3)" in recs[f"{POL}:Exit"]["error"]
    assert "exit code 7" in recs[f"{POL}:HardExit"]["error"]
    summary = json.loads((out / "summary.json").read_text())
    assert [r["policy"] for r in summary["rows"]] == ["zero"]
    # --resume runs the failed episodes again (they fail again), never the finished one
    code, err = _finish(_bench("--suite", str(suite), "--out", str(out), "--workers", "1",
                               "--resume", stderr=subprocess.PIPE))  # fmt: skip
    assert code == 1 and "2 episode(s) failed" in err
    lines = (out / store.EPISODES).read_text().splitlines()
    assert [json.loads(x)["policy"] for x in lines].count("zero") == 1 and len(lines) == 5


def test_sys_exit_in_process_without_a_time_limit_is_a_failed_episode_too(tmp_path, capsys):
    suite = _suite(tmp_path, [f"{POL}:Exit", "zero"])
    out = tmp_path / "out"
    args = ["--suite", str(suite), "--out", str(out), "--workers", "1", "--quiet",
            "--no-plots", "--episode-time-limit", "0"]  # fmt: skip
    assert cli.main(args) == 1
    assert f"policy '{POL}:Exit' raised SystemExit(3)" in capsys.readouterr().err
    assert "error" not in _records(out)["zero"]


def _children(pid: int) -> list[int]:
    kids = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                kids.append(int(entry.name))
    return kids


def _alive(pid: int) -> bool:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] != "Z"  # a zombie has ended


def _is_worker(pid: int) -> bool:
    try:
        cmd = Path(f"/proc/{pid}/cmdline").read_bytes()
    except OSError:
        return False
    return b"spawn_main" in cmd


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs Linux /proc")
def test_workers_die_with_a_run_killed_with_sigkill(tmp_path):
    suite = _suite(tmp_path, [f"{POL}:Slow"], steps=200, episodes=4)
    proc = _bench("--suite", str(suite), "--out", str(tmp_path / "out"), "--workers", "2",
                  stderr=subprocess.DEVNULL)  # fmt: skip
    workers: list[int] = []
    try:
        while len(workers) < 2:
            assert proc.poll() is None, "the run ended before its workers started"
            workers = [p for p in _children(proc.pid) if _is_worker(p)]
            time.sleep(0.05)
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        # the workers must go by themselves; no wall-clock bound here: workers that outlive
        # the run keep this loop going until the test's pytest timeout fails it (the finally
        # below then kills them)
        while any(_alive(p) for p in workers):
            time.sleep(0.1)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        for p in workers:  # the processes this test started, if they outlived it
            if _alive(p) and _is_worker(p):
                os.kill(p, signal.SIGKILL)


def test_the_time_limit_comes_from_the_flag_or_the_suite_file_and_is_checked(tmp_path, capsys):
    from transboat_bench import suite_file

    suite = _suite(tmp_path, ["zero"])
    text = suite.read_text()
    suite.write_text("episode_time_limit_s: 42\n" + text)
    assert suite_file.load(str(suite)).episode_time_limit_s == 42.0
    assert cli._time_limit(None, suite_file.load(str(suite))) == 42.0
    assert cli._time_limit(5.0, suite_file.load(str(suite))) == 5.0
    for bad in ('"fast"', "-1", ".inf", "true"):
        suite.write_text(f"episode_time_limit_s: {bad}\n" + text)
        with pytest.raises(ValueError, match="episode_time_limit_s must be a number of seconds"):
            suite_file.load(str(suite))
    out = tmp_path / "out"
    assert cli.main(["--suite", "quick", "--episode-time-limit", "-3", "--out", str(out)]) == 2
    assert "--episode-time-limit must be a number of seconds >= 0" in capsys.readouterr().err
    assert not out.exists()
