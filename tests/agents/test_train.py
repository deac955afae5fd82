"""train.py: a short run learns, checkpoints are atomic and verified, resume loses nothing."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("stable_baselines3")
pytest.importorskip("yaml")

import agents
import transboat_gym  # noqa: F401
from agents.checkpoint import CorruptCheckpointError, latest_checkpoint, verify_checkpoint
from agents.train import TrainRun, main, train

ROOT = Path(__file__).resolve().parents[2]
TRACK = "TransBoat/Tracking-v0"
# small and fast: short episodes, small buffers, no progress bar or TensorBoard
FAST = {
    "progress": False,
    "tensorboard": False,
    "eval_freq": 10**9,
    "eval_episodes": 2,
}


def _sac(tmp_path, steps, **kw):
    return train(
        TrainRun(
            TRACK,
            "sac",
            seed=3,
            timesteps=steps,
            out=tmp_path,
            n_envs=4,
            hyperparams={"learning_starts": 200, "buffer_size": 20_000, "batch_size": 64},
            env_kwargs={"max_episode_steps": 100},
            checkpoint_freq=400,
            **{**FAST, **kw},
        )
    )


def test_save_load_gives_identical_actions(tmp_path):
    result = _sac(tmp_path, 800)
    run = Path(result["run"])
    agent = agents.load(run)
    assert agent.env_id == TRACK and agent.algo == "sac"
    assert agent.env_kwargs["max_episode_steps"] == 100
    again = agents.load(run / "agent")
    env = gym.make(TRACK, **{k: v for k, v in agent.env_kwargs.items()})
    obs, _ = env.reset(seed=11)
    for _ in range(20):
        a1, _ = agent.predict(obs)
        a2, _ = again.predict(obs)
        np.testing.assert_array_equal(a1, a2)
        obs, *_ = env.step(a1)
    # the loaded agent normalises as VecNormalize did: the model sees the same input
    from stable_baselines3.common.vec_env import VecNormalize

    from agents.envs import make_training_env, normalized

    ckpt = latest_checkpoint(run / "checkpoints")
    from agents.algos import algo_class
    from agents.config import load_config

    cfg = load_config(TRACK, "sac", algo_class("sac"), run / "config.yml")
    norm = normalized(make_training_env(cfg, 0), cfg, False, ckpt / "vecnormalize.npz")
    assert isinstance(norm, VecNormalize)
    np.testing.assert_allclose(agent.normalize(obs), norm.normalize_obs(obs), rtol=1e-6)
    assert (run / "agent" / "weights.pt").stat().st_size < 500_000


def test_resume_continues_step_count_and_replay_buffer(tmp_path):
    first = _sac(tmp_path, 800)
    run = Path(first["run"])
    ckpt = latest_checkpoint(run / "checkpoints")
    assert verify_checkpoint(ckpt)["num_timesteps"] == 800
    with pytest.raises(ValueError, match="pass --resume"):
        _sac(tmp_path, 800)
    second = train(TrainRun(
        TRACK, "sac", seed=3, timesteps=1600, out=tmp_path, name=run.name, resume=True,
        checkpoint_freq=400, **FAST,
    ))  # fmt: skip
    assert second["num_timesteps"] == 1600
    from stable_baselines3 import SAC

    last = latest_checkpoint(run / "checkpoints")
    model = SAC.load(last / "model.zip")
    model.load_replay_buffer(last / "replay_buffer.pkl")
    assert model.num_timesteps == 1600
    # every transition of both legs is in the buffer: 1600 steps over 4 envs
    assert model.replay_buffer.size() * 4 == 1600
    assert model.replay_buffer.size() == model.replay_buffer.pos


def test_corrupt_checkpoint_is_a_clear_error(tmp_path):
    run = Path(_sac(tmp_path, 400)["run"])
    ckpt = latest_checkpoint(run / "checkpoints")
    model = ckpt / "model.zip"
    model.write_bytes(model.read_bytes()[:1000])
    with pytest.raises(CorruptCheckpointError, match=r"model.zip does not match its checksum"):
        verify_checkpoint(ckpt)
    code = main(
        ["--env", TRACK, "--algo", "sac", "--seed", "3", "--out", str(tmp_path), "--resume",
         "--name", run.name, "--no-progress", "--no-tensorboard"]
    )  # fmt: skip
    assert code == 2
    (ckpt / "state.json").write_text("{not json")
    with pytest.raises(CorruptCheckpointError, match="not valid JSON"):
        verify_checkpoint(ckpt)


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--env", "TransBoat/Sailing-v0", "--algo", "sac"], "unknown env id"),
        (["--env", TRACK, "--algo", "dqn"], "unknown algorithm 'dqn'"),
        (["--env", TRACK, "--algo", "sac", "--hyperparams", "n_epochs:3"], "SAC takes no"),
        (["--env", TRACK, "--algo", "ppo", "--resume"], "no checkpoint"),
        (["--env", TRACK, "--algo", "sac", "--env-kwargs", "colour:red"], "colour"),
    ],
)
def test_bad_input_is_a_clear_error(tmp_path, capsys, argv, message):
    code = main([*argv, "--out", str(tmp_path), "--no-progress", "--no-tensorboard"])
    assert code == 2
    assert message in capsys.readouterr().err


def test_interrupted_run_leaves_a_loadable_checkpoint_and_resumes(tmp_path):
    """A real SIGINT to a real train.py process, then --resume to the end."""
    args = [
        sys.executable, str(ROOT / "train.py"), "--env", TRACK, "--algo", "sac", "--seed", "5",
        "--out", str(tmp_path), "--n-envs", "2", "--timesteps", "1000000",
        "--hyperparams", "learning_starts:100", "buffer_size:5000", "batch_size:32",
        "--checkpoint-freq", "200", "--eval-freq", "10000000", "--no-progress",
        "--no-tensorboard",
    ]  # fmt: skip
    # stderr to a file, not a pipe nobody reads while waiting; faulthandler dumps the stacks on
    # SIGABRT if the child ever hangs, so a failure says where
    env = {**os.environ, "PYTHONUNBUFFERED": "1", "PYTHONFAULTHANDLER": "1"}
    log = tmp_path / "stderr.txt"
    run = tmp_path / "tracking-v0_sac_s5"
    with open(log, "w") as err_file:
        proc = subprocess.Popen(args, cwd=ROOT, env=env, stderr=err_file, text=True)
        try:
            # learning has started and >= 200 steps are checkpointed (no wall-clock bound: a
            # run that never gets there is stopped by the test's pytest timeout)
            while latest_checkpoint(run / "checkpoints") is None:
                assert proc.poll() is None, log.read_text()
                time.sleep(0.1)
            proc.send_signal(signal.SIGINT)
            try:
                proc.wait(timeout=180)
            except subprocess.TimeoutExpired:
                proc.send_signal(signal.SIGABRT)
                proc.wait(timeout=30)
                pytest.fail("train.py did not exit after SIGINT:\n" + log.read_text())
        finally:
            if proc.poll() is None:
                proc.kill()
    err = log.read_text()
    assert "training sac on" in err
    assert proc.returncode == 130, err
    assert "continue with --resume" in err
    ckpt = latest_checkpoint(run / "checkpoints")
    state = verify_checkpoint(ckpt)
    steps = state["num_timesteps"]
    assert steps >= 200
    done = train(
        TrainRun(TRACK, "sac", seed=5, timesteps=steps + 200, out=tmp_path, resume=True, **FAST)
    )  # fmt: skip
    assert done["num_timesteps"] == steps + 200


@pytest.mark.slow
def test_short_training_beats_a_random_policy(tmp_path):
    """PPO on the native vector env for 30k steps: tracking error well below a random policy's."""
    result = train(
        TrainRun(
            TRACK,
            "ppo",
            seed=0,
            timesteps=30_000,
            out=tmp_path,
            n_envs=16,
            hyperparams={"n_steps": 128, "batch_size": 512, "learning_rate": 1e-3},
            env_kwargs={
                "max_episode_steps": 200,
                "trajectory": "circle",
                "sea_state": "calm",
                "fidelity": "paper",
            },
            checkpoint_freq=10**9,
            **FAST,
        )
    )
    agent = agents.load(result["run"])

    def mean_error(policy) -> float:
        venv = gym.make_vec(
            TRACK, num_envs=8, vectorization_mode="vector_entry_point",
            max_episode_steps=200, trajectory="circle",
        )  # fmt: skip
        obs, _ = venv.reset(seed=10_000)
        errs = []
        for _ in range(200):
            obs, _, _, _, info = venv.step(policy(obs))
            errs.append(info["position_error_m"])
        return float(np.mean(errs))

    rng = np.random.default_rng(0)
    random_err = mean_error(lambda o: rng.uniform(-1, 1, (len(o), 4)))
    trained_err = mean_error(lambda o: agent.predict(o)[0])
    print(f"mean tracking error: trained {trained_err:.3f} m, random {random_err:.3f} m")
    assert trained_err < 0.5 * random_err, (trained_err, random_err)


def test_frame_stacked_agent_acts_as_the_trained_chain(tmp_path):
    """frame_stack and action_scale: the loaded agent's own stack and scaling == the training
    chain's VecFrameStack + VecNormalize + scaled actions, through resets."""
    from agents.algos import algo_class
    from agents.config import load_config
    from agents.envs import make_training_env, normalized

    result = train(TrainRun(
        TRACK, "sac", seed=4, timesteps=400, out=tmp_path, n_envs=2,
        hyperparams={
            "learning_starts": 100, "buffer_size": 5000, "frame_stack": 3, "action_scale": 0.5,
        },
        env_kwargs={"max_episode_steps": 30}, checkpoint_freq=10**9, **FAST,
    ))  # fmt: skip
    run = Path(result["run"])
    agent = agents.load(run)
    assert agent.frame_stack == 3 and agent.obs_dim * 3 == agent.observation_space.shape[0]
    cfg = load_config(TRACK, "sac", algo_class("sac"), run / "config.yml")
    ckpt = latest_checkpoint(run / "checkpoints")
    chain = normalized(make_training_env(cfg, 77), cfg, False, ckpt / "vecnormalize.npz")
    d = agent.obs_dim
    stacked = chain.reset()
    raw = chain.get_original_obs()[:, -d:]
    state, starts = None, np.ones(2, dtype=bool)
    for _ in range(70):  # crosses two episode ends (30 steps each)
        policy_action, _ = agent.model.predict(stacked, deterministic=True)
        action, state = agent.predict(raw, state, starts)
        np.testing.assert_allclose(action, 0.5 * policy_action, rtol=1e-5, atol=1e-6)
        stacked, _, dones, _ = chain.step(policy_action)  # the chain scales it itself
        raw = chain.get_original_obs()[:, -d:]
        starts = dones
    with pytest.raises(ValueError, match=r"takes observations of shape \(\d+,\)"):
        agent.predict(np.zeros(3))
