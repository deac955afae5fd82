"""FleetPlanner: fleets build the bridge and the platform of ``construction_v0`` without a
boat-boat contact."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("pettingzoo")
pytest.importorskip("scipy")

from baselines import FleetPlanner
from transboat_gym.multiagent import construction_v0


def _episode(seed: int, n_boats: int = 2, n_blocks: int = 2, layout: str = "bridge",
             obs_mode: str = "controller") -> dict:  # fmt: skip
    """An episode of the fleet planner, measured through the env's public data only."""
    env = construction_v0.parallel_env(
        n_boats=n_boats, n_blocks=n_blocks, layout=layout, obs_mode=obs_mode
    )
    obs, _ = env.reset(seed=seed)
    planner = FleetPlanner(env, controller="pid")
    r0 = env.boat_spec.geometry["hull_radius0_m"]
    contacts, min_gap, steps, picked = 0, np.inf, 0, set()
    trace = []
    while env.agents:
        actions = planner.act(obs)
        assert set(actions) == set(env.agents)
        obs, _, _, _, _ = env.step(actions)
        steps += 1
        fleet = env.fleet_observation()
        q, radius = fleet["q"], r0 + fleet["expansion"]
        for i in range(n_boats):
            for k in range(i + 1, n_boats):
                d = float(np.hypot(*(q[i, :2] - q[k, :2])))
                min_gap = min(min_gap, d - radius[i] - radius[k])
        contacts += int(env.episode_figures().boat_contact.any())  # hulls and carried blocks
        picked |= {i for i in range(n_boats) if fleet["carried"][i] >= 0}
        trace.append(q[:n_boats, :3].T.copy())
    figures = env.episode_figures()
    return {
        "placed": figures.blocks_placed,
        "success": figures.success,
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


def test_the_task_observation_alone_is_a_clear_error():
    """The planner reads the fleet's state from its observations: an env in the default mode
    does not give it, and both entry points say how to get it."""
    env = construction_v0.parallel_env(n_boats=2, n_blocks=2)
    obs, _ = env.reset(seed=1)
    planner = FleetPlanner(env)
    for call in (planner.act, planner.predict):
        with pytest.raises(ValueError, match="obs_mode='controller'"):
            call(obs)


def test_predict_matches_act_and_has_sb3_signature():
    env = construction_v0.parallel_env(n_boats=2, n_blocks=2, obs_mode="controller")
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
    by_act = FleetPlanner(env).act(obs)
    for a in actions:
        np.testing.assert_array_equal(actions[a], by_act[a])


def test_predict_is_a_function_of_its_arguments():
    """The same observations and state give the same actions and state, on any planner of the
    env's description: nothing of the env is read but its static ``boat_spec``."""
    env = construction_v0.parallel_env(n_boats=2, n_blocks=2, obs_mode="controller")
    obs, _ = env.reset(seed=2)
    one, two = FleetPlanner(env), FleetPlanner(env)
    recorded, state = [], None
    for _ in range(30):
        actions, state = one.predict(obs, state)
        recorded.append((obs, state.copy(), actions))
        obs, *_ = env.step(actions)
    env.reset(seed=5)  # the env moves on: the recorded data alone decide
    state = None
    for obs_k, state_k, actions_k in recorded:
        actions, state = two.predict(obs_k, state)
        np.testing.assert_array_equal(state, state_k)
        for a in actions_k:
            np.testing.assert_array_equal(actions[a], actions_k[a])


def test_the_controller_observation_needs_the_fleet_state():
    env = construction_v0.parallel_env(n_boats=2, n_blocks=2, obs_mode="controller")
    obs, _ = env.reset(seed=0)
    planner = FleetPlanner(env)
    with pytest.raises(ValueError, match="controller observation"):
        planner.predict({a: o["task"] for a, o in obs.items()})
    del obs["boat_0"]["filled"]
    with pytest.raises(ValueError, match=r"missing \['filled'\]"):
        planner.predict(obs)


def test_bad_input_is_a_clear_error():
    import gymnasium as gym

    import transboat_gym  # noqa: F401

    with pytest.raises(ValueError, match="construction_v0"):
        FleetPlanner(gym.make("TransBoat/Bridge-v0"))
    with pytest.raises(ValueError, match="construction_v0"):
        FleetPlanner(object())
    env = construction_v0.parallel_env(n_boats=2, n_blocks=2, obs_mode="controller")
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
        planner.act({"boat_0": {**obs["boat_0"], "task": np.zeros(3)}})
    with pytest.raises(ValueError, match="dict"):
        planner.act(np.zeros((2, 10)))


def test_a_boat_lost_at_the_wall_hands_its_block_and_slot_on():
    env = construction_v0.parallel_env(
        n_boats=2, n_blocks=2, layout="bridge", obs_mode="controller"
    )
    obs, _ = env.reset(seed=0)
    q0 = np.zeros((2, 6))
    q0[0, :3] = env.fleet_observation()["q"][0, :3]  # boat_0 where seed 0 puts it
    q0[1] = [2.4, 2.4, np.pi / 4, 0.1, 0.0, 0.0]  # boat_1 in a corner, against the wall
    obs, _ = env.reset(seed=0, options={"q0": q0})
    planner = FleetPlanner(env)
    obs, _, term, _, _ = env.step(planner.act(obs))
    assert planner._state[:, 1].tolist() == [0, 1]  # boat_1 has the second turn: slot 1
    assert term["boat_1"] and env.agents == ["boat_0"]  # at the wall: a passive obstacle
    while env.agents and env.fleet_observation()["time_s"].max() < 400.0:
        obs, *_ = env.step(planner.act(obs))
    assert planner._state[1, :2].tolist() == [-1, -1]  # its block and its turn handed on
    assert env.episode_figures().success  # boat_0 fetched both blocks
    fleet = env.fleet_observation()
    assert fleet["carried"][1] == -1 and sorted(fleet["filled"].tolist()) == [0, 1]


def test_the_nmpc_below_the_fleet_planner_builds_too():
    pytest.importorskip("casadi")
    env = construction_v0.parallel_env(
        n_boats=2, n_blocks=2, layout="bridge", obs_mode="controller"
    )
    obs, _ = env.reset(seed=0)
    planner = FleetPlanner(env, controller="nmpc")
    touched = 0
    while env.agents:
        obs, *_ = env.step(planner.act(obs))
        touched += int(env.episode_figures().boat_contact.any())
    assert env.episode_figures().success and touched == 0


def test_the_fleet_modes_extend_algorithm_1s_and_the_memory_has_named_columns():
    from baselines.algorithm1 import Mode
    from baselines.fleet.state import RANK, FleetCol, FleetMode, blocked_by, set_blocked_by

    assert not {int(m) for m in Mode} & {int(m) for m in FleetMode}  # one mode column, no clash
    assert set(RANK) <= set(Mode) | set(FleetMode)
    row = np.zeros(FleetCol.WIDTH)
    set_blocked_by(row, [3, -1, 0, 3])  # -1: the wall or a block, not a boat
    assert blocked_by(row, 4) == [0, 3]
    set_blocked_by(row, [])
    assert blocked_by(row, 4) == []
