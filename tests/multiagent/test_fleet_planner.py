"""FleetPlanner: two boats build the two-block bridge of ``construction_v0`` without touching."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("pettingzoo")
pytest.importorskip("scipy")

from baselines import FleetPlanner
from transboat_gym.multiagent import construction_v0


def _episode(seed: int) -> dict:
    env = construction_v0.parallel_env(n_boats=2, n_blocks=2, layout="bridge")
    obs, _ = env.reset(seed=seed)
    planner = FleetPlanner(env, controller="pid")
    core = env.core
    contacts, min_gap, steps, picked = 0, np.inf, 0, set()
    trace = []
    while env.agents:
        actions = planner.act(obs)
        assert set(actions) == set(env.agents)
        obs, _, _, _, _ = env.step(actions)
        steps += 1
        d = float(np.hypot(*(core.q[:2, 0] - core.q[:2, 1])))
        gap = d - core.radius[0] - core.radius[1]
        min_gap = min(min_gap, gap)
        contacts += int(gap < 0.0)
        picked |= {i for i in range(2) if core.carried[i] >= 0}
        trace.append(core.q[:3, :2].copy())
    return {
        "placed": core.n_filled,
        "success": core.success,
        "steps": steps,
        "contacts": contacts,
        "min_gap": min_gap,
        "picked": picked,
        "trace": np.array(trace),
    }


def test_two_boats_build_the_two_block_bridge_without_contact():
    run = _episode(seed=0)
    assert run["success"] and run["placed"] == 2
    assert run["picked"] == {0, 1}  # both boats carried a block (not one boat doing it all)
    assert run["contacts"] == 0 and run["min_gap"] > 0.05
    assert run["steps"] < construction_v0.DEFAULT_MAX_CYCLES


def test_seeded_runs_reproduce():
    a, b = _episode(seed=3), _episode(seed=3)
    assert a["steps"] == b["steps"]
    np.testing.assert_array_equal(a["trace"], b["trace"])


def test_predict_matches_act_and_has_sb3_signature():
    env = construction_v0.parallel_env(n_boats=2, n_blocks=2)
    obs, _ = env.reset(seed=1)
    planner = FleetPlanner(env)
    actions, state = planner.predict(obs, state=None, episode_start=True, deterministic=True)
    assert set(actions) == set(env.agents)
    for a, act in actions.items():
        assert env.action_space(a).contains(act)
    assert state.shape == (2, planner.state_width)
    again, _ = FleetPlanner(env).predict(obs)
    for a in actions:
        np.testing.assert_array_equal(actions[a], again[a])


def test_bad_input_is_a_clear_error():
    import gymnasium as gym

    import transboat_gym  # noqa: F401

    with pytest.raises(ValueError, match="construction_v0"):
        FleetPlanner(gym.make("TransBoat/Bridge-v0"))
    with pytest.raises(ValueError, match="construction_v0"):
        FleetPlanner(object())
    env = construction_v0.parallel_env(n_boats=2, n_blocks=2)
    with pytest.raises(ValueError, match=r"unknown controller 'lqr'.*nmpc.*pid"):
        FleetPlanner(env, controller="lqr")
    with pytest.raises(ValueError, match="unknown FleetPlanner option"):
        FleetPlanner(env, speed=1.0)
    planner = FleetPlanner(env)
    obs, _ = env.reset(seed=0)
    with pytest.raises(ValueError, match="unknown agents"):
        planner.act({"boat_9": obs["boat_0"]})
    with pytest.raises(ValueError, match="must be 75 finite"):
        planner.act({"boat_0": np.zeros(3)})
    with pytest.raises(ValueError, match="dict"):
        planner.act(np.zeros((2, 10)))
