"""Every registered id: reachable through ``module:id``, native vector env, SB3 adapter."""

from __future__ import annotations

import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest

import transboat_gym

IDS = transboat_gym.ENV_IDS


def test_ids_are_the_three_experiments():
    assert set(IDS) == {"TransBoat/Tracking-v0", "TransBoat/Docking-v0", "TransBoat/Bridge-v0"}


@pytest.mark.parametrize("env_id", IDS)
def test_module_prefixed_make_imports_the_package(env_id):
    code = (
        "import gymnasium as gym, sys\n"
        f"env = gym.make('transboat_gym:{env_id}')\n"
        "env.reset(seed=0)\n"
        "assert 'transboat_gym' in sys.modules\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, timeout=120)


@pytest.mark.parametrize("env_id", IDS)
def test_native_vector_env_and_spaces(env_id):
    venv = gym.make_vec(env_id, num_envs=3, vectorization_mode="vector_entry_point")
    single = gym.make(env_id)
    assert venv.single_observation_space == single.observation_space
    assert venv.single_action_space == single.action_space
    assert venv.metadata["autoreset_mode"] is gym.vector.AutoresetMode.NEXT_STEP
    obs, info = venv.reset(seed=0)
    assert obs.shape == (3, *single.observation_space.shape) and obs.dtype == np.float32
    assert venv.observation_space.contains(obs)
    obs, reward, term, trunc, info = venv.step(venv.action_space.sample())
    assert reward.shape == term.shape == trunc.shape == (3,)
    assert set(info["reward_terms"]) and info["q"].shape == (3, 6)
    venv.close()


@pytest.mark.parametrize("env_id", IDS)
def test_sb3_adapter_runs_ppo(env_id):
    pytest.importorskip("stable_baselines3")
    from stable_baselines3 import PPO

    from transboat_gym.envs.sb3 import make_sb3_vec_env

    venv = make_sb3_vec_env(env_id, num_envs=2, max_episode_steps=16)
    model = PPO("MlpPolicy", venv, n_steps=16, batch_size=32, n_epochs=1, device="cpu")
    model.learn(64)
    action, _ = model.predict(venv.reset(), deterministic=True)
    assert action.shape == (2, *venv.action_space.shape)


def test_sb3_adapter_info_keys_keep_only_those_and_the_sb3_entries():
    pytest.importorskip("stable_baselines3")
    from transboat_gym.envs.sb3 import make_sb3_vec_env

    full = make_sb3_vec_env("TransBoat/Tracking-v0", num_envs=3, max_episode_steps=4)
    slim = make_sb3_vec_env(
        "TransBoat/Tracking-v0", num_envs=3, max_episode_steps=4, info_keys=("position_error_m",)
    )
    for v in (full, slim):
        v.seed(5)
        v.reset()
    a = np.zeros((3, 4), np.float32)
    for step in range(4):
        *_, done_f, info_f = full.step(a)
        *_, done_s, info_s = slim.step(a)
        np.testing.assert_array_equal(done_f, done_s)
        for f, s in zip(info_f, info_s, strict=True):
            assert s["position_error_m"] == f["position_error_m"]
            assert s["TimeLimit.truncated"] == f["TimeLimit.truncated"] == (step == 3)
            extra = {"position_error_m", "TimeLimit.truncated", "terminal_observation"}
            assert set(s) == extra & set(f)
            if step == 3:
                np.testing.assert_array_equal(s["terminal_observation"], f["terminal_observation"])
    assert isinstance(info_f[0]["reward_terms"], dict) and "q" in info_f[0]
