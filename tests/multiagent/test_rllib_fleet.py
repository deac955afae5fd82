"""construction_v0 under RLlib's multi-agent API: one PPO policy shared by every boat.

The training tests need Ray, which pins gymnasium 1.2, so they run in their own venv
(``tools/test_rllib.sh``, called by CI) and skip elsewhere; the option and algorithm checks
happen before Ray is imported and run everywhere.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("pettingzoo")

from agents.rllib import (
    SHARED_POLICY,
    _lookup,
    check_fleet_env,
    load_rllib_fleet,
    rllib_fleet_config,
    shared_policy_mapping,
    train_rllib_fleet,
)
from agents.train import main
from transboat_gym.multiagent import construction_v0

NO_RAY = (
    "needs the distributed extra; Ray pins gymnasium 1.2, so CI runs these in their own venv "
    "with tools/test_rllib.sh"
)
SMALL = {"n_boats": 2, "n_blocks": 2, "max_cycles": 40}
FULL_THRUST = np.array([1.0, 1.0, 1.0, 1.0, 0.0], dtype=np.float32)  # boat_0 reaches the wall


@pytest.fixture(scope="module")
def ray_session():
    ray = pytest.importorskip("ray", reason=NO_RAY)
    pytest.importorskip("ray.rllib", reason=NO_RAY)
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield
    ray.shutdown()


# ------------------------------------------------------------------ checks before Ray
def test_unknown_env_kwarg_is_the_envs_value_error(tmp_path):
    with pytest.raises(ValueError, match="construction_v0 option") as err:
        train_rllib_fleet(env_kwargs={"n_boats": 2, "sea_state": "calm"}, out=tmp_path)
    assert "sea_state" in str(err.value) and "n_near_boats" in str(err.value)
    assert not any(tmp_path.iterdir())  # failed before the run directory was made
    with pytest.raises(ValueError, match="max_cycles"):
        check_fleet_env("construction_v0", {"max_cycles": 0})


def test_only_ppo_for_fleets_and_the_cli_says_so(tmp_path, capsys):
    with pytest.raises(ValueError, match="with ppo only"):
        train_rllib_fleet(algo="sac", out=tmp_path)
    base = ["--engine", "rllib", "--env", "construction_v0", "--out", str(tmp_path)]
    assert main([*base, "--algo", "sac"]) == 2
    assert "with ppo only" in capsys.readouterr().err
    assert main([*base, "--algo", "ppo", "--env-kwargs", "layout:tower"]) == 2
    assert "layout" in capsys.readouterr().err
    # a fleet under the SB3 engine points at the two paths that train one
    assert main(["--env", "construction_v0", "--algo", "ppo", "--out", str(tmp_path)]) == 2
    assert "--engine rllib" in capsys.readouterr().err


def test_every_boat_maps_to_the_shared_policy():
    assert {shared_policy_mapping(f"boat_{i}", None) for i in range(8)} == {SHARED_POLICY}


# ------------------------------------------------------------------ RLlib
@pytest.mark.ray
@pytest.mark.parametrize("runners", [0, 1])
def test_one_iteration_trains_checkpoints_and_resumes(ray_session, tmp_path, runners, capsys):
    kw = {"out": tmp_path, "env_kwargs": SMALL, "iterations": 1, "train_batch_size": 160}
    result = train_rllib_fleet(num_env_runners=runners, **kw)
    assert result["agents"] == ["boat_0", "boat_1"] and result["policy"] == SHARED_POLICY
    assert result["num_timesteps"] >= 160
    assert result["num_agent_steps"] > result["num_timesteps"]  # two boats per env step
    assert "iteration 1/1" in capsys.readouterr().err
    run = Path(result["run"])
    ckpt = Path(result["checkpoint"])
    assert ckpt == run / "rllib" and any(ckpt.iterdir())
    assert not list(run.glob(".rllib.tmp-*"))
    summary = json.loads((run / "rllib_summary.json").read_text())
    assert summary["history"][0]["iteration"] == 1 and not summary["resumed"]
    if runners == 0:  # the checkpoint restores: the step count goes on from it
        again = train_rllib_fleet(num_env_runners=0, progress=False, **kw)
        assert again["resumed"] and again["run"] == result["run"]
        assert again["num_timesteps"] >= 2 * result["num_timesteps"]
    else:  # and loads as a policy
        import torch

        algorithm = load_rllib_fleet(ckpt)
        try:
            module = algorithm.get_module(SHARED_POLICY)
            env = construction_v0.parallel_env(**SMALL)
            obs, _ = env.reset(seed=1)
            batch = torch.as_tensor(np.stack([obs[a] for a in env.agents]))
            out = module.forward_inference({"obs": batch})
        finally:
            algorithm.stop()
        assert out["action_dist_inputs"].shape == (2, 10)  # mean and log-std of 5 actions


class _Boat0FullThrust:
    """construction_v0 with boat_0's action replaced by full thrust: it hits the wall and
    terminates alone after ~21 steps, while boat_1 goes on to ``max_cycles``."""

    def __init__(self, **kwargs):
        self.env = construction_v0.parallel_env(**kwargs)

    def __getattr__(self, name):
        return getattr(self.env, name)

    def step(self, actions):
        if "boat_0" in actions:
            actions = {**actions, "boat_0": FULL_THRUST}
        return self.env.step(actions)


@pytest.mark.ray
def test_wrapper_sees_every_agent_and_one_terminates_alone():
    pytest.importorskip("ray.rllib", reason=NO_RAY)
    from ray.rllib.env.wrappers.pettingzoo_env import ParallelPettingZooEnv

    env = ParallelPettingZooEnv(construction_v0.parallel_env(**SMALL))
    assert sorted(env.possible_agents) == ["boat_0", "boat_1"]
    assert set(env.observation_space.spaces) == {"boat_0", "boat_1"}
    assert env.action_space["boat_1"].shape == (5,)
    obs, infos = env.reset(seed=0)
    assert set(obs) == {"boat_0", "boat_1"} and obs["boat_0"].shape == (75,)
    zero = np.zeros(5, dtype=np.float32)
    step = 0
    while True:
        step += 1
        obs, rew, term, trunc, infos = env.step({"boat_0": FULL_THRUST, "boat_1": zero})
        assert set(obs) == set(rew) == {"boat_0", "boat_1"}
        assert not trunc["__all__"], "boat_0 never reached the wall"
        if term["boat_0"]:
            break
    assert not term["boat_1"] and not term["__all__"] and not trunc["__all__"]
    assert env.par_env.agents == ["boat_1"]
    # boat_0 is gone from then on (it never revives); boat_1 acts alone until truncation
    while True:
        step += 1
        obs, rew, term, trunc, infos = env.step({"boat_1": zero})
        assert set(obs) == set(rew) == set(infos) == {"boat_1"}
        assert set(term) == set(trunc) == {"boat_1", "__all__"}
        if trunc["__all__"]:
            break
    assert step == SMALL["max_cycles"] and not term["__all__"]


@pytest.mark.ray
def test_training_goes_on_past_a_boat_that_terminates_early(ray_session, tmp_path):
    from ray.rllib.env.wrappers.pettingzoo_env import ParallelPettingZooEnv
    from ray.tune.registry import register_env

    register_env(
        "test-fleet-boat0-wall",
        lambda cfg: ParallelPettingZooEnv(_Boat0FullThrust(**cfg)),
    )
    config = rllib_fleet_config(env_kwargs=SMALL, num_env_runners=0, train_batch_size=160)
    config = config.environment("test-fleet-boat0-wall", env_config=SMALL)
    algorithm = config.build_algo()
    try:
        result = algorithm.train()
    finally:
        algorithm.stop()
    per_agent = _lookup(result, "num_agent_steps_sampled_lifetime")
    env_steps = _lookup(result, "num_env_steps_sampled_lifetime")
    assert env_steps >= 160
    # boat_0 leaves each 40-step episode at the wall after ~21 steps; boat_1 stays to the end
    assert 0 < per_agent["boat_0"] < 0.75 * per_agent["boat_1"]
    assert per_agent["boat_1"] == env_steps
    assert np.isfinite(_lookup(result, "episode_return_mean"))


def test_without_ray_the_error_says_what_to_install(tmp_path):
    try:
        import ray  # noqa: F401
    except ImportError:
        with pytest.raises(ImportError, match=r"transboat-gym\[distributed\]"):
            train_rllib_fleet(env_kwargs=SMALL, out=tmp_path, progress=False)
    else:
        pytest.skip("Ray is installed")
