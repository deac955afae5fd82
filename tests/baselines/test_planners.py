"""The task planners: DockingPlanner (R0 -> R1 -> R2, expand, magnet, retry) and BridgePlanner
(Algorithm 1) dock and build in the simulator, over the NMPC (the default) and the PID, through
SB3's evaluate_policy and on native vector envs, with their memory per env and reset by
episode_start."""

from __future__ import annotations

import importlib.util

import gymnasium as gym
import numpy as np
import pytest

import transboat_gym  # noqa: F401
from baselines import BridgePlanner, DockingPlanner
from baselines.algorithm1 import Mode
from baselines.setpoint import STATE_COLUMNS

DOCK, BRIDGE = "TransBoat/Docking-v0", "TransBoat/Bridge-v0"


def run(env, planner, seed, steps=None):
    obs, info = env.reset(seed=seed)
    state, start, trace = None, True, []
    for _ in range(steps or env.spec.max_episode_steps):
        action, state = planner.predict(obs, state, np.array([start]))
        start = False
        obs, _, term, trunc, info = env.step(action)
        trace.append((int(state[0, 0]), info["expansion_m"], info.get("carrying", False)))
        if term or trunc:
            break
    return info, bool(term), trace


needs_casadi = pytest.mark.skipif(
    importlib.util.find_spec("casadi") is None, reason="the NMPC needs CasADi"
)
CONTROLLERS = [pytest.param("nmpc", marks=needs_casadi), "pid"]


@pytest.mark.parametrize("controller", CONTROLLERS)
@pytest.mark.parametrize("form", ["contracted", "expanded"])
def test_docks_in_calm_water(form, controller):
    env = gym.make(DOCK, form=form)
    planner = DockingPlanner(env, controller=controller)
    for seed in range(3):  # measured: 20/20 seeds in either form, with either controller
        info, term, trace = run(env, planner, seed)
        assert term and info["docked"] and info["retries"] == 0, seed
        assert info["time_s"] < 40.0
        assert abs(info["lateral_offset_m"]) <= 0.025 and info["magnet_on"]
        assert trace[0][0] == 0 and trace[-1][0] == 1  # to R1, then the final approach


def test_expands_before_docking_in_the_free_form():
    env = gym.make(DOCK, form="free")
    info, term, trace = run(env, DockingPlanner(env), 0)
    assert term and info["docked"]
    assert info["expansion_m"] == pytest.approx(0.5)
    assert trace[0][1] < 0.5  # it started contracted and expanded on the way
    # the final approach starts only once expanded
    first_approach = next(k for k, (mode, _, _) in enumerate(trace) if mode == 1)
    assert trace[first_approach][1] == pytest.approx(0.5)


@pytest.mark.parametrize("controller", CONTROLLERS)
def test_docks_in_turbulent_water(controller):
    env = gym.make(DOCK, form="expanded", sea_state="turbulent")
    planner = DockingPlanner(env, controller=controller)
    docked = [run(env, planner, seed)[0]["docked"] for seed in range(2)]
    assert all(docked)  # measured: 10/10 seeds in either form, with either controller


@pytest.mark.parametrize("controller", CONTROLLERS)
def test_a_bounce_is_followed_by_a_slower_retry(controller):
    env = gym.make(DOCK)
    # contact beyond the damper's 0.15 m/s
    planner = DockingPlanner(env, controller=controller, approach_speed_mps=0.4)
    info, term, _ = run(env, planner, 0)
    assert term and info["docked"] and info["retries"] >= 1


@needs_casadi
def test_the_nmpc_is_the_default_and_keeps_its_warm_start_in_the_state():
    env = gym.make(DOCK)
    planner = DockingPlanner(env)
    assert planner.controller.value == "nmpc"
    assert DockingPlanner(env, controller="pid").state_width == len(STATE_COLUMNS)
    obs, _ = env.reset(seed=0)
    state, iterations = None, []
    for _ in range(100):  # on the way to R1: a solve every step
        action, state = planner.predict(obs, state)
        (sol,) = planner.last_solutions
        assert sol.success and sol.solver.value == "sqp-qrqp"  # no fallback needed
        iterations.append(sol.iterations)
        obs = env.step(action)[0]
    # warm-started from the row's previous solution: mostly one SQP iteration (measured: 70/100)
    assert max(iterations) <= 3 and np.mean(np.array(iterations) == 1) > 0.5
    assert np.any(state[0, len(STATE_COLUMNS) + 1 :] != 0.0)


@pytest.mark.parametrize("controller", CONTROLLERS)
@pytest.mark.parametrize("form", ["contracted", "free"])
def test_bridge_planner_builds_a_two_block_bridge(form, controller):
    env = gym.make(BRIDGE, form=form, n_blocks=2)
    info, term, trace = run(env, BridgePlanner(env, controller=controller), 0)
    assert term and info["is_success"] and info["blocks_placed"] == 2
    assert info["time_s"] < 120.0  # measured: 75 s contracted, 88 s free
    assert info["placement_error_m"] < 0.01
    modes = [m for m, _, _ in trace]
    for mode in Mode:  # every step of Algorithm 1 was gone through
        assert mode in modes
    if form == "free":
        carried_l = {round(l, 3) for m, l, c in trace if c and m == 4}
        assert 0.0 in carried_l  # contracted for the delivery
        picked = [l for m, l, c in trace if m == 1]
        assert picked[-1] == pytest.approx(0.5)  # expanded for the pickup


def test_evaluate_policy():
    evaluation = pytest.importorskip("stable_baselines3.common.evaluation")
    from stable_baselines3.common.monitor import Monitor

    env = Monitor(gym.make(DOCK))
    rewards, lengths = evaluation.evaluate_policy(
        DockingPlanner(env), env, n_eval_episodes=2, return_episode_rewards=True
    )
    assert len(rewards) == 2 and min(rewards) > 50.0  # success (+50) and progress
    assert max(lengths) < 400
    env = Monitor(gym.make(BRIDGE, n_blocks=2))
    rewards, _ = evaluation.evaluate_policy(
        BridgePlanner(env), env, n_eval_episodes=1, return_episode_rewards=True
    )
    assert rewards[0] > 2 * 50.0  # two placements


@pytest.mark.parametrize(
    ("env_id", "planner", "options", "key"),
    [
        (DOCK, DockingPlanner, {}, "docked"),
        (BRIDGE, BridgePlanner, {"n_blocks": 1}, "is_success"),
    ],
)
def test_native_vector_env_keeps_memory_per_env(env_id, planner, options, key):
    venv = gym.make_vec(env_id, num_envs=2, vectorization_mode="vector_entry_point", **options)
    policy = planner(venv)
    obs, _ = venv.reset(seed=3)
    state, start = None, np.ones(2, bool)
    done_once = np.zeros(2, bool)
    differed = False
    for _ in range(1500):
        action, state = policy.predict(obs, state, start)
        differed |= not np.array_equal(state[0], state[1])
        obs, _, term, trunc, info = venv.step(action)
        done_once |= term & info[key]
        start = term | trunc
        if done_once.all():
            break
    assert done_once.all() and differed


def test_episode_start_resets_memory():
    env = gym.make(DOCK)
    planner = DockingPlanner(env)
    obs, _ = env.reset(seed=1)
    state = None
    for _ in range(150):
        action, state = planner.predict(obs, state)
        obs = env.step(action)[0]
    assert state.shape == (1, planner.state_width) and np.any(state != 0.0)
    assert planner.state_width > len(STATE_COLUMNS) and state[0, len(STATE_COLUMNS)] == 1.0
    a_reset, s_reset = planner.predict(obs, state, episode_start=np.array([True]))
    a_fresh, s_fresh = planner.predict(obs, None)
    np.testing.assert_array_equal(a_reset, a_fresh)
    np.testing.assert_array_equal(s_reset, s_fresh)
    a_kept, _ = planner.predict(obs, state, episode_start=np.array([False]))
    assert not np.array_equal(a_kept, a_fresh)  # the memory matters


def test_a_batch_equals_single_calls():
    venv = gym.make_vec(DOCK, num_envs=3, vectorization_mode="vector_entry_point")
    planner = DockingPlanner(venv)
    obs, _ = venv.reset(seed=0)
    state = None
    for _ in range(30):
        action, new_state = planner.predict(obs, state)
        for i in range(3):
            a_i, s_i = planner.predict(obs[i], None if state is None else state[i : i + 1])
            np.testing.assert_array_equal(a_i, action[i])
            np.testing.assert_array_equal(s_i, new_state[i : i + 1])
        state = new_state
        obs = venv.step(action)[0]


def test_wrong_env_and_bad_options_raise():
    with pytest.raises(ValueError, match="plans the docking"):
        DockingPlanner(gym.make("TransBoat/Tracking-v0"))
    with pytest.raises(ValueError, match="plans the bridge"):
        BridgePlanner(gym.make(DOCK))
    with pytest.raises(ValueError, match="expected a TransBoat env"):
        DockingPlanner(gym.make("CartPole-v1"))
    with pytest.raises(ValueError, match="unknown controller 'mpc'; valid ones are: nmpc, pid"):
        DockingPlanner(gym.make(DOCK), controller="mpc")
    with pytest.raises(ValueError, match="unknown DockingPlanner option 'speed'"):
        DockingPlanner(gym.make(DOCK), speed=1.0)
    with pytest.raises(ValueError, match="approach_speed_mps"):
        DockingPlanner(gym.make(DOCK), approach_speed_mps=0.0)
    planner = DockingPlanner(gym.make(DOCK))
    with pytest.raises(ValueError, match="observation must have shape"):
        planner.predict(np.zeros(3))
