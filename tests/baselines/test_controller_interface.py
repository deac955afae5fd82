"""The controllers read data only (``envs.spec``): they run unchanged on Gymnasium's async vector
env, SB3's ``SubprocVecEnv`` and recorded observations, with the native vector env's results."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import transboat_gym  # noqa: F401 - registers the envs
from baselines import PID, DockingPlanner
from transboat_gym.envs.spec import BoatSpec, boat_specs

ID = "TransBoat/Tracking-v0"
N_ENVS, STEPS, SEED = 4, 300, 3


def _nmpc(env):
    pytest.importorskip("casadi")
    from baselines import NMPC

    return NMPC(env, on_failure="apply")


def _mae_gym(venv, make_policy):
    """Position MAE of each env over steps 100..STEPS (after the start's transient)."""
    policy = make_policy(venv)
    obs, _ = venv.reset(seed=SEED)
    state, err = None, []
    for _ in range(STEPS):
        action, state = policy.predict(obs, state)
        obs, _, terminated, truncated, info = venv.step(action)
        assert not (terminated.any() or truncated.any())
        err.append(np.asarray(info["position_error_m"], dtype=np.float64))
    venv.close()
    return np.mean(err[100:], axis=0)


def _mae_sb3(venv, make_policy):
    policy = make_policy(venv)
    venv.seed(SEED)
    obs = venv.reset()
    state, err = None, []
    for _ in range(STEPS):
        action, state = policy.predict(obs, state)
        obs, _, done, infos = venv.step(action)
        assert not done.any()
        err.append([info["position_error_m"] for info in infos])
    venv.close()
    return np.mean(err[100:], axis=0)


@pytest.mark.slow
@pytest.mark.parametrize(("name", "make_policy", "mode"), [
    ("nmpc", _nmpc, "controller"), ("pid", PID, "task"), ("pid-on-dict", PID, "controller"),
])  # fmt: skip
def test_controllers_track_the_square_through_async_and_subprocess_vector_envs(
    name, make_policy, mode
):
    vec_env = pytest.importorskip("stable_baselines3.common.vec_env")
    options = {"trajectory": "square", "obs_mode": mode}
    native = gym.make_vec(ID, num_envs=N_ENVS, vectorization_mode="vector_entry_point", **options)
    want = _mae_gym(native, make_policy)
    assert want.shape == (N_ENVS,) and (want < 0.01).all()  # the paper model: mm-level tracking
    asyn = gym.make_vec(ID, num_envs=N_ENVS, vectorization_mode="async", **options)
    np.testing.assert_array_equal(_mae_gym(asyn, make_policy), want)
    # "module:id": a fresh (spawned) process imports transboat_gym, which registers the ids
    fns = [lambda: gym.make(f"transboat_gym:{ID}", **options) for _ in range(N_ENVS)]
    sub = vec_env.SubprocVecEnv(fns, start_method="spawn")
    np.testing.assert_array_equal(_mae_sb3(sub, make_policy), want)


def test_recorded_observations_replay_the_same_actions():
    """A controller fed observations from a log (no env at all) acts as it did live."""
    pytest.importorskip("casadi")
    from baselines import NMPC

    env = gym.make(ID, trajectory="circle", obs_mode="controller")
    spec = env.get_wrapper_attr("boat_spec")
    live, log, actions = NMPC(env), [], []
    obs, _ = env.reset(seed=0)
    state = None
    for _ in range(20):
        log.append(obs)
        action, state = live.predict(obs, state)
        actions.append(action)
        obs, *_ = env.step(action)
    replay = NMPC(env)  # built from the spec alone: the env is never stepped again
    state = None
    for obs, action in zip(log, actions, strict=True):
        again, state = replay.predict(obs, state)
        np.testing.assert_array_equal(again, action)
    assert isinstance(spec, BoatSpec) and spec.task == "tracking"


def test_boat_spec_is_static_typed_data_on_every_env_and_vector_env():
    for env_id, task in [(ID, "tracking"), ("TransBoat/Docking-v0", "docking"),
                         ("TransBoat/Bridge-v0", "bridge")]:  # fmt: skip
        env = gym.make(env_id, form="free")
        spec = env.get_wrapper_attr("boat_spec")
        assert spec.task == task and spec.dt == 0.1 and spec.form.free
        assert spec.n_obs == env.observation_space.shape[0]
        assert spec.n_act == env.action_space.shape[0] == len(spec.action_names)
        assert spec.action_names[4] == "expansion"
        venv = gym.make_vec(
            env_id, num_envs=3, vectorization_mode="vector_entry_point", form="free"
        )
        specs = boat_specs(venv)
        assert len(specs) == 3 and all(s.same_boat(spec) for s in specs)
    bridge = gym.make("TransBoat/Bridge-v0").get_wrapper_attr("boat_spec")
    assert bridge.geometry["slots"].shape == (bridge.geometry["design"].n_blocks, 3)
    assert gym.make(ID, trajectory="random").get_wrapper_attr("boat_spec").geometry == {
        "reference": None
    }


def test_the_controller_observation_is_the_task_observation_plus_data():
    env = gym.make(ID, trajectory="square", obs_mode="controller", reference_steps=5)
    plain = gym.make(ID, trajectory="square")
    obs, info = env.reset(seed=1)
    want, _ = plain.reset(seed=1)
    spec = env.get_wrapper_attr("boat_spec")
    path = spec.geometry["reference"]
    for _ in range(3):
        np.testing.assert_array_equal(obs["task"], want)
        np.testing.assert_array_equal(obs["q"], info["q"])  # no sensor: the true state
        assert obs["time_s"][0] == info["time_s"] and obs["expansion"][0] == info["expansion_m"]
        times = info["time_s"] + 0.1 * np.arange(6)
        np.testing.assert_array_equal(obs["reference"], path.state(times))
        assert env.observation_space.contains(obs)
        action = env.action_space.sample()
        obs, _, _, _, info = env.step(action)
        want, *_ = plain.step(action)


def test_interface_errors_name_what_is_allowed():
    with pytest.raises(ValueError, match="valid ones are: task, controller"):
        gym.make(ID, obs_mode="dict")
    with pytest.raises(ValueError, match="reference_steps is the window of obs_mode"):
        gym.make(ID, reference_steps=10)
    with pytest.raises(ValueError, match="reference_steps"):
        gym.make("TransBoat/Docking-v0", reference_steps=10)  # docking has no reference
    with pytest.raises(ValueError, match="docking task"):
        DockingPlanner(gym.make(ID))
    with pytest.raises(ValueError, match="TransBoat env"):
        boat_specs(gym.make("CartPole-v1"))


@pytest.mark.parametrize("env_id", [ID, "TransBoat/Docking-v0", "TransBoat/Bridge-v0"])
def test_the_controller_observation_passes_the_api_checkers(env_id):
    from gymnasium.utils.env_checker import check_env

    check_env(gym.make(env_id, obs_mode="controller").unwrapped, skip_render_check=True)
    sb3_checker = pytest.importorskip("stable_baselines3.common.env_checker")
    sb3_checker.check_env(gym.make(env_id, obs_mode="controller"), warn=False)
