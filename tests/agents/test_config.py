"""Hyperparameter files: the Zoo format, checked against the algorithm's constructor."""

from __future__ import annotations

import pytest

pytest.importorskip("stable_baselines3")
pytest.importorskip("yaml")

from agents.algos import ALGOS, algo_class
from agents.config import config_path, load_config, parse_literal, parse_overrides

ENV_IDS = ("TransBoat/Tracking-v0", "TransBoat/Docking-v0", "TransBoat/Bridge-v0")


@pytest.mark.parametrize("algo", ["ppo", "sac", "td3"])
@pytest.mark.parametrize("env_id", ENV_IDS)
def test_every_shipped_entry_is_valid_for_its_algorithm(algo, env_id):
    cfg = load_config(env_id, algo, algo_class(algo))
    assert cfg.n_envs >= 1 and cfg.n_timesteps >= 1
    assert cfg.env_id == env_id and cfg.policy == "MlpPolicy"
    assert isinstance(cfg.hyperparams.get("policy_kwargs", {}), dict)


def test_a_key_the_algorithm_does_not_take_is_named_with_the_valid_ones(tmp_path):
    f = tmp_path / "bad.yml"
    f.write_text("TransBoat/Tracking-v0:\n  n_envs: 2\n  n_epochs: 4\n")
    with pytest.raises(ValueError, match=r"SAC takes no 'n_epochs'.*buffer_size"):
        load_config("TransBoat/Tracking-v0", "sac", algo_class("sac"), f)
    # the same key is fine for PPO
    cfg = load_config("TransBoat/Tracking-v0", "ppo", algo_class("ppo"), f)
    assert cfg.hyperparams == {"n_epochs": 4} and cfg.n_envs == 2


def test_malformed_yaml_missing_entry_and_bad_values_are_clear(tmp_path):
    f = tmp_path / "broken.yml"
    f.write_text("TransBoat/Tracking-v0: [unclosed\n")
    with pytest.raises(ValueError, match="malformed YAML"):
        load_config("TransBoat/Tracking-v0", "sac", algo_class("sac"), f)
    f.write_text("TransBoat/Docking-v0:\n  n_envs: 2\n")
    with pytest.raises(ValueError, match=r"no entry for 'TransBoat/Tracking-v0'.*Docking"):
        load_config("TransBoat/Tracking-v0", "sac", algo_class("sac"), f)
    f.write_text("TransBoat/Tracking-v0:\n  vec_env: threads\n")
    with pytest.raises(ValueError, match="vec_env must be native, subproc or dummy"):
        load_config("TransBoat/Tracking-v0", "sac", algo_class("sac"), f)
    with pytest.raises(FileNotFoundError):
        load_config("TransBoat/Tracking-v0", "sac", algo_class("sac"), tmp_path / "none.yml")


def test_unknown_algorithm_lists_the_known_ones():
    with pytest.raises(ValueError, match=r"unknown algorithm 'dqn'.*ppo, sac, td3, tqc"):
        algo_class("dqn")
    assert set(ALGOS) >= {"ppo", "sac", "td3"}


def test_zoo_literals_parse_without_eval():
    from torch import nn

    kw = parse_literal("dict(net_arch=[64, 64], activation_fn=nn.Tanh, log_std_init=-2)", "pk")
    assert kw == {"net_arch": [64, 64], "activation_fn": nn.Tanh, "log_std_init": -2}
    assert parse_literal("{'norm_obs': True, 'norm_reward': False}", "n") == {
        "norm_obs": True,
        "norm_reward": False,
    }
    with pytest.raises(ValueError, match="not allowed"):
        parse_literal("__import__('os').system('true')", "pk")
    with pytest.raises(ValueError, match="cannot parse"):
        parse_literal("dict(net_arch=[64", "pk")


def test_overrides_and_linear_schedules(tmp_path):
    over = parse_overrides(["learning_rate:lin_1e-3", "batch_size:64", "form:expanded"], "x")
    assert over == {"learning_rate": "lin_1e-3", "batch_size": 64, "form": "expanded"}
    cfg = load_config(
        "TransBoat/Tracking-v0", "ppo", algo_class("ppo"), config_path("ppo"), over_hp(over)
    )
    lr = cfg.hyperparams["learning_rate"]
    assert lr(1.0) == pytest.approx(1e-3) and lr(0.5) == pytest.approx(5e-4)
    with pytest.raises(ValueError, match="expected key:value"):
        parse_overrides(["batch_size"], "--hyperparams")


def over_hp(over):
    return {k: v for k, v in over.items() if k != "form"}


def test_exponent_floats_without_a_dot_are_numbers(tmp_path):
    f = tmp_path / "c.yml"
    f.write_text("TransBoat/Tracking-v0:\n  learning_rate: 1e-3\n  ent_coef: auto\n")
    cfg = load_config("TransBoat/Tracking-v0", "sac", algo_class("sac"), f)
    assert cfg.hyperparams == {"learning_rate": 0.001, "ent_coef": "auto"}


def test_action_noise_keys(tmp_path):
    f = tmp_path / "c.yml"
    f.write_text("TransBoat/Tracking-v0:\n  noise_type: normal\n  noise_std: 0.2\n")
    cfg = load_config("TransBoat/Tracking-v0", "td3", algo_class("td3"), f)
    assert (cfg.noise_type, cfg.noise_std) == ("normal", 0.2) and cfg.hyperparams == {}
    f.write_text("TransBoat/Tracking-v0:\n  noise_type: pink\n")
    with pytest.raises(ValueError, match="noise_type must be one of normal, ornstein-uhlenbeck"):
        load_config("TransBoat/Tracking-v0", "td3", algo_class("td3"), f)
