"""The CLI end to end: the quick suite, determinism over workers, resume after a kill, errors."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from transboat_bench import cli, schema, store

ROOT = Path(__file__).resolve().parents[2]
TINY = """
name: tiny
tasks:
  - name: dock
    env: docking
    policies: [nmpc]
    forms: [contracted]
    episodes: 8
  - name: track
    env: tracking
    options: {trajectory: circle}
    policies: [pid, zero, random, tests.benchmark.policies:HalfAhead]
    episodes: 2
    max_episode_steps: 150
"""


def load(path):
    return json.loads(Path(path).read_text())


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    out = tmp_path_factory.mktemp("quick")
    assert cli.main(["--suite", "quick", "--out", str(out), "--workers", "2", "--quiet"]) == 0
    return out


def test_the_quick_suite_runs_end_to_end_and_its_summary_validates(quick):
    summary = load(quick / "summary.json")
    schema.validate_summary(summary)
    assert summary["suite"] == "quick"
    lines = (quick / store.EPISODES).read_text().splitlines()
    assert len(lines) == 13 and sum(r["episodes"] for r in summary["rows"]) == 13
    keys = {(r["task"], r["policy"], r["form"], r["sea"]) for r in summary["rows"]}
    assert ("docking", "nmpc", "expanded", "turbulent") in keys
    dock = next(r for r in summary["rows"] if r["task"] == "docking")
    assert {"success_rate", "time_s", "roll_amp_deg", "pitch_amp_deg"} <= set(dock["metrics"])
    track = next(r for r in summary["rows"] if r["task"] == "tracking-square")
    assert track["metrics"]["mae_m"]["mean"] < 0.01  # the baselines track to within a cm
    entries = {e["quantity"]: e for e in summary["paper"]["entries"]}
    e = entries["docking success, calm, contracted"]
    assert e["paper"] == 90.0 and e["difference"] == pytest.approx(e["sim"] - 90.0)
    assert entries["tracking circle: the more accurate controller"]["sim"] is None
    for fidelity in ("paper", "realistic"):  # Table I, measured once for the run
        e = entries[f"Table I max steering speed, expanded, fidelity {fidelity}"]
        assert e["paper"] == 60.16 and e["sim"] > 0
    assert [(m["fidelity"], m["form"]) for m in summary["table_i"]] == [
        ("paper", "contracted"), ("paper", "expanded"),
        ("realistic", "contracted"), ("realistic", "expanded"),
    ]  # fmt: skip
    report = (quick / "report.md").read_text()
    assert "Against the paper" in report and "docking_box.png" in report
    assert "| Table I max speed, contracted, fidelity realistic | 0.6 |" in report
    for png in ("tracking_tracking-square.png", "docking_box.png", "docking_attitude.png",
                "bridge_timeline.png"):  # fmt: skip
        assert (quick / png).read_bytes()[:4] == b"\x89PNG"


@pytest.mark.slow
def test_the_summary_is_the_same_for_any_number_of_workers(quick, tmp_path):
    assert cli.main(["--suite", "quick", "--out", str(tmp_path), "--workers", "1", "--quiet",
                     "--no-plots"]) == 0  # fmt: skip
    assert load(tmp_path / "summary.json") == load(quick / "summary.json")


def test_user_policies_and_the_builtin_references_run(tmp_path):
    suite = tmp_path / "tiny.yaml"
    suite.write_text(TINY.replace("episodes: 8", "episodes: 1"))
    out = tmp_path / "out"
    assert cli.main(["--suite", str(suite), "--out", str(out), "--workers", "1", "--quiet",
                     "--no-plots"]) == 0  # fmt: skip
    rows = {r["policy"]: r for r in load(out / "summary.json")["rows"] if r["task"] == "track"}
    assert set(rows) == {"pid", "zero", "random", "tests.benchmark.policies:HalfAhead"}
    assert rows["zero"]["metrics"]["effort"]["mean"] == 0.0
    assert rows["pid"]["metrics"]["mae_m"]["mean"] < rows["zero"]["metrics"]["mae_m"]["mean"]


@pytest.mark.slow
def test_resume_after_a_kill_gives_the_uninterrupted_summary(tmp_path):
    suite = tmp_path / "tiny.yaml"
    suite.write_text(TINY)
    killed, whole = tmp_path / "killed", tmp_path / "whole"
    cmd = [sys.executable, "-m", "transboat_bench", "--suite", str(suite), "--out",
           str(killed), "--workers", "1", "--quiet", "--no-plots"]  # fmt: skip
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=subprocess.DEVNULL)
    episodes = killed / store.EPISODES
    n = 0
    while proc.poll() is None:  # no wall-clock bound: the test's pytest timeout stops a hang
        n = len(episodes.read_bytes().splitlines()) if episodes.exists() else 0
        if n >= 3:
            break
        time.sleep(0.02)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    n = len(episodes.read_bytes().splitlines())
    assert 3 <= n < 16, "the run must be killed mid-way"
    assert not (killed / "summary.json").exists()

    assert cli.main([*cmd[3:], "--resume"]) == 0
    assert cli.main(["--suite", str(suite), "--out", str(whole), "--workers", "1", "--quiet",
                     "--no-plots"]) == 0  # fmt: skip
    assert load(killed / "summary.json") == load(whole / "summary.json")
    ids = [json.loads(x)["id"] for x in episodes.read_text().splitlines()]
    assert len(ids) == len(set(ids)) == 16


def test_bad_input_is_a_clear_error_and_writes_nothing(tmp_path, capsys):
    out = tmp_path / "out"
    assert cli.main(["--suite", "nope", "--out", str(out)]) == 2
    assert "unknown suite 'nope'; valid ones are: paper, quick" in capsys.readouterr().err
    assert cli.main(["--suite", "quick", "--policy", "nmcp", "--out", str(out)]) == 2
    assert "unknown policy 'nmcp'; valid ones are" in capsys.readouterr().err
    bad = tmp_path / "bad.yaml"
    bad.write_text("tasks: [\n")
    assert cli.main(["--suite", str(bad), "--out", str(out)]) == 2
    assert "not valid YAML" in capsys.readouterr().err
    bad.write_text("tasks:\n  - env: tracking\n    policies: [pid]\n    options: {speed: 2}\n")
    assert cli.main(["--suite", str(bad), "--out", str(out)]) == 2
    assert "task 'tracking' (TransBoat/Tracking-v0): unknown option" in capsys.readouterr().err
    assert not out.exists()


def test_a_foreign_episodes_file_is_refused_and_left_alone(tmp_path, capsys):
    foreign = '{"id": "x", "config": "other", "suite": "paper", "task": "t", "policy": "p", ' \
              '"form": "f", "sea": "calm", "seed": 0, "metrics": {}}\n'  # fmt: skip
    (tmp_path / store.EPISODES).write_text(foreign)
    for extra in ([], ["--resume"]):
        assert cli.main(["--suite", "quick", "--out", str(tmp_path), *extra]) == 2
        assert "nothing was overwritten" in capsys.readouterr().err
    assert (tmp_path / store.EPISODES).read_text() == foreign
    assert sorted(p.name for p in tmp_path.iterdir()) == [store.EPISODES]
    (tmp_path / store.EPISODES).write_text("not json\n")
    assert cli.main(["--suite", "quick", "--out", str(tmp_path), "--resume"]) == 2
    assert "not a transboat-bench episodes file" in capsys.readouterr().err


def test_the_ray_engine_without_ray_names_the_extra(tmp_path, capsys):
    pytest.importorskip("numpy")
    try:
        import ray  # noqa: F401

        pytest.skip("ray is installed")
    except ImportError:
        pass
    assert cli.main(["--suite", "quick", "--engine", "ray", "--out", str(tmp_path / "o")]) == 2
    assert 'pip install "transboat-gym[distributed]"' in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_list_names_the_suites_and_policies(capsys):
    assert cli.main(["--list"]) == 0
    text = capsys.readouterr().out
    assert "suite paper" in text and "suite quick" in text and "nmpc, pid, zero, random" in text


@pytest.mark.ray
@pytest.mark.slow
def test_the_ray_engine_on_a_local_instance_gives_the_process_summary(tmp_path):
    ray = pytest.importorskip("ray")
    suite = tmp_path / "tiny.yaml"
    # Ray's workers need not have the tests on their path: built-in policies only
    text = TINY.replace("episodes: 8", "episodes: 2")
    suite.write_text(text.replace(", tests.benchmark.policies:HalfAhead", ""))
    args = ["--suite", str(suite), "--workers", "1", "--quiet", "--no-plots"]
    ray.init(num_cpus=2, include_dashboard=False)
    try:
        assert cli.main([*args, "--engine", "ray", "--out", str(tmp_path / "ray")]) == 0
    finally:
        ray.shutdown()
    assert cli.main([*args, "--out", str(tmp_path / "local")]) == 0
    assert load(tmp_path / "ray" / "summary.json") == load(tmp_path / "local" / "summary.json")


def test_a_failing_episode_is_named_and_the_finished_ones_are_kept(tmp_path, capsys):
    suite = tmp_path / "crash.yaml"
    suite.write_text(
        "tasks:\n  - env: tracking\n    policies: [zero, tests.benchmark.policies:Crash]\n"
        "    max_episode_steps: 20\n"
    )
    out = tmp_path / "out"
    assert cli.main(["--suite", str(suite), "--out", str(out), "--workers", "1", "--quiet"]) == 1
    err = capsys.readouterr().err
    assert "tests.benchmark.policies:Crash" in err and "ZeroDivisionError: oops" in err
    assert len((out / store.EPISODES).read_text().splitlines()) == 1  # the zero policy's
    assert not (out / "summary.json").exists()
