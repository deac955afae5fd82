"""FleetPlanner: fleets build the bridge and the platform of ``construction_v0`` without a
boat-boat contact."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("pettingzoo")
pytest.importorskip("scipy")

from baselines import FleetPlanner
from transboat_gym.multiagent import construction_v0


def _episode(seed: int, n_boats: int = 2, n_blocks: int = 2, layout: str = "bridge") -> dict:
    env = construction_v0.parallel_env(n_boats=n_boats, n_blocks=n_blocks, layout=layout)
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
        for i in range(n_boats):
            for k in range(i + 1, n_boats):
                d = float(np.hypot(*(core.q[:2, i] - core.q[:2, k])))
                min_gap = min(min_gap, d - core.radius[i] - core.radius[k])
        contacts += int(core.boat_touched[:n_boats].any())  # hulls and carried blocks
        picked |= {i for i in range(n_boats) if core.carried[i] >= 0}
        trace.append(core.q[:3, :n_boats].copy())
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


@pytest.mark.parametrize(("n_boats", "layout", "seed"), [(4, "bridge", 0), (4, "platform", 1)])
def test_four_boats_build_six_blocks_without_contact(n_boats, layout, seed):
    """Two at work (``max_working``), two parked clear of the work."""
    run = _episode(seed, n_boats=n_boats, n_blocks=6, layout=layout)
    assert run["success"] and run["placed"] == 6
    assert run["contacts"] == 0 and run["min_gap"] > 0.05
    assert len(run["picked"]) == 2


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
    with pytest.raises(ValueError, match="max_working must be a positive integer"):
        FleetPlanner(env, max_working=0)
    with pytest.raises(ValueError, match="safety_m"):
        FleetPlanner(env, safety_m=-1.0)
    planner = FleetPlanner(env)
    obs, _ = env.reset(seed=0)
    with pytest.raises(ValueError, match="unknown agents"):
        planner.act({"boat_9": obs["boat_0"]})
    with pytest.raises(ValueError, match="must be 75 finite"):
        planner.act({"boat_0": np.zeros(3)})
    with pytest.raises(ValueError, match="dict"):
        planner.act(np.zeros((2, 10)))


def test_a_boat_lost_at_the_wall_hands_its_block_and_slot_on():
    env = construction_v0.parallel_env(n_boats=2, n_blocks=2, layout="bridge")
    obs, _ = env.reset(seed=0)
    planner = FleetPlanner(env)
    obs, *_ = env.step(planner.act(obs))
    assert planner._state[:, 1].tolist() == [0, 1]  # boat_1 has the second turn: slot 1
    env.core.alive[1] = False  # as if boat_1 had touched the wall: a passive obstacle from now
    while env.agents and env.core.t.max() < 400.0:
        obs, *_ = env.step(planner.act(obs))
    assert planner._state[1, :2].tolist() == [-1, -1]  # its block and its turn handed on
    assert env.core.success  # boat_0 fetched both blocks
    assert env.core.carried[1] == -1 and sorted(env.core.filled.tolist()) == [0, 1]


def test_the_nmpc_below_the_fleet_planner_builds_too():
    pytest.importorskip("casadi")
    env = construction_v0.parallel_env(n_boats=2, n_blocks=2, layout="bridge")
    obs, _ = env.reset(seed=0)
    planner = FleetPlanner(env, controller="nmpc")
    touched = 0
    while env.agents:
        obs, *_ = env.step(planner.act(obs))
        touched += int(env.core.boat_touched[:2].any())
    assert env.core.success and touched == 0
