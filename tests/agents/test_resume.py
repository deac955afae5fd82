"""train.py --resume after a crash: the history is rolled back to the checkpoint, a fresh run
does not inherit a crashed run's history, temporaries of dead writers are removed, and nothing
a checkpoint holds runs code unless it is the user's own file."""

from __future__ import annotations

import hashlib
import itertools
import json
import os
import pickle
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")
pytest.importorskip("yaml")

from agents.checkpoint import latest_checkpoint
from agents.train import TrainRun, train

ROOT = Path(__file__).resolve().parents[2]
TRACK = "TransBoat/Tracking-v0"
QUIET = {"progress": False, "tensorboard": False}
# no gradient steps (learning never starts): a run is env steps, evaluations and checkpoints
NO_LEARNING = {"learning_starts": 10**7, "buffer_size": 5000, "batch_size": 32}


class _Payload:
    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self):
        return (exec, (f"open({str(self.marker)!r}, 'w').write('ran')",))


def _wait(predicate, proc, log: Path) -> None:
    """Until ``predicate()``; the training process ending first is a failure. No wall-clock
    bound: a run that never gets there is stopped by the test's pytest timeout."""
    while not predicate():
        assert proc.poll() is None, log.read_text()
        time.sleep(0.05)


def _rows(run: Path) -> list[dict]:
    try:
        return json.loads((run / "eval" / "metrics.json").read_text())
    except (FileNotFoundError, json.JSONDecodeError):
        return []


def _increasing(values) -> bool:
    return all(a < b for a, b in itertools.pairwise(values))


def test_kill_9_then_resume_rolls_the_history_back_to_the_checkpoint(tmp_path):
    """A real train.py killed with SIGKILL after evaluating past its last checkpoint, then
    --resume: metrics.json, evaluations.npz and agent.json hold each evaluation once, in order
    of timesteps and of wall time; the dead writer's temporary checkpoint directory is gone."""
    args = [
        sys.executable, str(ROOT / "train.py"), "--env", TRACK, "--algo", "sac", "--seed", "6",
        "--out", str(tmp_path), "--n-envs", "2", "--timesteps", "1000000",
        "--hyperparams", *(f"{k}:{v}" for k, v in NO_LEARNING.items()),
        "--env-kwargs", "max_episode_steps:20", "--eval-freq", "100", "--eval-episodes", "2",
        "--checkpoint-freq", "1000", "--no-progress", "--no-tensorboard",
    ]  # fmt: skip
    env = {**os.environ, "PYTHONUNBUFFERED": "1", "PYTHONFAULTHANDLER": "1"}
    log = tmp_path / "stderr.txt"
    run = tmp_path / "tracking-v0_sac_s6_max_episode_steps-20"
    with open(log, "w") as err_file:
        proc = subprocess.Popen(args, cwd=ROOT, env=env, stderr=err_file, text=True)
        try:
            _wait(lambda: latest_checkpoint(run / "checkpoints") is not None, proc, log)
            first = int(latest_checkpoint(run / "checkpoints").name.split("_")[1])
            # evaluated 200 steps past the checkpoint: those rows are lost with the process
            _wait(lambda: any(r["timesteps"] >= first + 200 for r in _rows(run)), proc, log)
            proc.send_signal(signal.SIGKILL)
            proc.wait(timeout=60)
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait(timeout=60)
    ckpt_steps = int(latest_checkpoint(run / "checkpoints").name.split("_")[1])
    assert max(r["timesteps"] for r in _rows(run)) > ckpt_steps  # the crash left rows past it
    # what a kill -9 inside atomic_write_dir leaves; ours (a live pid) must stay
    dead = run / "checkpoints" / f".step_0000099999.tmp-{proc.pid}-0123abcd"
    live = run / "checkpoints" / f".step_0000099998.tmp-{os.getpid()}-0123abcd"
    for d in (dead, live):
        d.mkdir()
        (d / "model.zip").write_bytes(b"partial")

    done = train(TrainRun(
        TRACK, "sac", seed=6, timesteps=ckpt_steps + 400, out=tmp_path, name=run.name,
        resume=True, eval_freq=100, eval_episodes=2, checkpoint_freq=1000, **QUIET,
    ))  # fmt: skip
    assert done["num_timesteps"] == ckpt_steps + 400
    assert not dead.exists() and live.exists()
    rows = _rows(run)
    steps = [r["timesteps"] for r in rows]
    assert _increasing(steps), steps
    assert steps[-1] == ckpt_steps + 400 and all(s % 100 == 0 for s in steps), steps
    walls = [r["train_wall_s"] for r in rows]
    assert walls == sorted(walls), walls
    with np.load(run / "eval" / "evaluations.npz") as h:
        assert list(h["timesteps"]) == steps
        assert len(h["results"]) == len(steps)
    evaluation = json.loads((run / "agent" / "agent.json").read_text())["evaluation"]
    assert evaluation["timesteps"] == steps
    assert evaluation["train_wall_s"] == sorted(evaluation["train_wall_s"])


def _small_run(tmp_path, steps=200, **kw):
    return Path(train(TrainRun(
        TRACK, "sac", seed=2, timesteps=steps, out=tmp_path, n_envs=2, hyperparams=NO_LEARNING,
        env_kwargs={"max_episode_steps": 20}, checkpoint_freq=100, eval_episodes=2, **QUIET,
        **kw,
    ))["run"])  # fmt: skip


def _resume(tmp_path, run: Path, steps=400):
    return train(TrainRun(
        TRACK, "sac", seed=2, timesteps=steps, out=tmp_path, name=run.name, resume=True,
        eval_episodes=2, **QUIET,
    ))  # fmt: skip


def test_a_fresh_run_in_a_crashed_run_s_folder_starts_clean(tmp_path):
    """The crashed run evaluated (metrics.json, evaluations.npz) but died before its first
    checkpoint: nothing to resume, so a fresh run starts clean instead of inheriting its rows."""
    run = tmp_path / "tracking-v0_sac_s2_max_episode_steps-20"
    (run / "eval").mkdir(parents=True)
    stale = [{"timesteps": 5000, "train_wall_s": 99.0, "mean_reward": 1.0}]
    (run / "eval" / "metrics.json").write_text(json.dumps(stale))
    np.savez(run / "eval" / "evaluations.npz", timesteps=[5000], results=[[1.0, 1.0]],
             ep_lengths=[[20, 20]])  # fmt: skip
    assert _small_run(tmp_path, eval_freq=100) == run
    steps = [r["timesteps"] for r in _rows(run)]
    assert steps == [100, 200], steps
    with np.load(run / "eval" / "evaluations.npz") as h:
        assert list(h["timesteps"]) == [100, 200]
    assert json.loads((run / "agent" / "agent.json").read_text())["evaluation"]["timesteps"] == [
        100, 200,
    ]  # fmt: skip
    # a finished run's agent is never deleted: without a checkpoint its folder refuses
    for ckpt in (run / "checkpoints").iterdir():
        shutil.rmtree(ckpt)
    with pytest.raises(ValueError, match=r"holds a finished run's agent .* pass --name"):
        _small_run(tmp_path, eval_freq=100)
    assert (run / "agent" / "agent.json").is_file()


def _relist(ckpt: Path, name: str) -> None:
    """Put ``name``'s digest in state.json, as an attacker who edits the checkpoint would."""
    state = json.loads((ckpt / "state.json").read_text())
    state["files"][name] = hashlib.sha256((ckpt / name).read_bytes()).hexdigest()
    (ckpt / "state.json").write_text(json.dumps(state))


def test_a_tampered_vecnormalize_pickle_with_its_checksum_runs_no_code_on_resume(tmp_path):
    run = _small_run(tmp_path)
    ckpt = latest_checkpoint(run / "checkpoints")
    marker = tmp_path / "marker"
    (ckpt / "vecnormalize.pkl").write_bytes(pickle.dumps(_Payload(marker)))
    _relist(ckpt, "vecnormalize.pkl")
    with pytest.raises(ValueError) as err:
        _resume(tmp_path, run)
    assert not marker.exists(), "--resume ran the crafted pickle"
    assert "vecnormalize.pkl, a pickle, which is never loaded" in str(err.value)


def test_normalisation_statistics_are_read_as_plain_arrays_only(tmp_path):
    run = _small_run(tmp_path)
    ckpt = latest_checkpoint(run / "checkpoints")
    marker = tmp_path / "marker"
    np.savez(ckpt / "vecnormalize.npz", obs_mean=np.array([_Payload(marker)], dtype=object))
    _relist(ckpt, "vecnormalize.npz")
    with pytest.raises(ValueError, match=r"vecnormalize.npz: not the normalisation statistics"):
        _resume(tmp_path, run)
    assert not marker.exists()


def test_resume_unpickles_only_the_user_s_own_checkpoint_files(tmp_path):
    """model.zip and replay_buffer.pkl hold pickles (SB3's formats): a resume reads them only
    when they are the user's own files, writable by nobody else (the trust boundary)."""
    run = _small_run(tmp_path)
    ckpt = latest_checkpoint(run / "checkpoints")
    for name in ("model.zip", "replay_buffer.pkl"):
        f = ckpt / name
        f.chmod(0o666)
        with pytest.raises(ValueError, match=rf"refusing to unpickle .*{name}: writable by others"):
            _resume(tmp_path, run)
        f.chmod(0o644)
    assert _resume(tmp_path, run)["num_timesteps"] == 400


@pytest.mark.parametrize(
    "content, says",
    [
        (b"\xff\xfe binary", r"not UTF-8 text"),
        (b"algo: [sac\n", r"is not YAML"),
        (b"- just a list\n", r"is not a run recipe"),
    ],
)
def test_a_damaged_run_recipe_is_named_on_resume(tmp_path, content, says):
    run = _small_run(tmp_path)
    (run / "config.yml").write_bytes(content)
    with pytest.raises(ValueError, match=says) as err:
        _resume(tmp_path, run)
    assert "config.yml" in str(err.value)
