"""The shared-policy training path: SuperSuit's vector env over construction_v0, SB3's PPO."""

from __future__ import annotations

import numpy as np
import pytest

ss = pytest.importorskip("supersuit")
sb3 = pytest.importorskip("stable_baselines3")

from transboat_gym.multiagent import construction_v0  # noqa: E402


def _vec_env(n_copies: int = 2, max_cycles: int = 60):
    env = construction_v0.parallel_env(n_boats=2, n_blocks=6, max_cycles=max_cycles)
    env = ss.black_death_v3(env)  # agents that end early keep a zero observation
    venv = ss.pettingzoo_env_to_vec_env_v1(env)
    return ss.concat_vec_envs_v1(venv, n_copies, num_cpus=0, base_class="stable_baselines3")


def test_vec_env_shapes_and_autoreset():
    venv = _vec_env(max_cycles=5)
    assert venv.num_envs == 4  # 2 copies x 2 boats: one policy shared by every boat
    obs = venv.reset()
    assert obs.shape == (4, *construction_v0.parallel_env().observation_space("boat_0").shape)
    ends = 0
    for _ in range(12):  # past two episode ends: the wrapper resets the env
        obs, rew, done, _ = venv.step(np.zeros((4, 5), dtype=np.float32))
        assert np.isfinite(obs).all() and np.isfinite(rew).all()
        ends += int(done.all())
    assert ends >= 2
    venv.close()


def test_ppo_smoke():
    venv = _vec_env()
    # no seed= to PPO: SB3 would call venv.seed, which SuperSuit's ConcatVecEnv lacks
    model = sb3.PPO("MlpPolicy", venv, n_steps=64, batch_size=128, n_epochs=1, device="cpu")
    model.learn(total_timesteps=512)
    assert model.num_timesteps >= 512
    action, _ = model.predict(venv.reset(), deterministic=True)
    assert action.shape == (4, 5)
    venv.close()
