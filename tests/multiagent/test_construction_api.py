"""construction_v0 against PettingZoo's own checkers, and its API promises."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("pettingzoo")

from pettingzoo.test import api_test, parallel_api_test, parallel_seed_test

from transboat_gym.multiagent import construction_v0
from transboat_gym.multiagent.kernels import TERMS

CONFIGS = [
    {"n_boats": 1, "n_blocks": 6, "layout": "bridge"},
    {"n_boats": 2, "n_blocks": 6, "layout": "bridge"},
    {"n_boats": 4, "n_blocks": 6, "layout": "bridge"},
    {"n_boats": 2, "n_blocks": 6, "layout": "platform"},
    {"n_boats": 3, "n_blocks": 8, "layout": "platform", "form": "free"},
]
IDS = [f"{c['layout']}-K{c['n_boats']}-M{c['n_blocks']}{'-free' if 'form' in c else ''}"
       for c in CONFIGS]  # fmt: skip


@pytest.mark.parametrize("config", CONFIGS, ids=IDS)
def test_parallel_api(config):
    parallel_api_test(construction_v0.parallel_env(**config, max_cycles=60), num_cycles=60)


@pytest.mark.parametrize("config", CONFIGS, ids=IDS)
def test_parallel_seed(config):
    parallel_seed_test(lambda: construction_v0.parallel_env(**config), num_cycles=40)


@pytest.mark.parametrize("config", CONFIGS, ids=IDS)
def test_aec_api(config):
    api_test(construction_v0.env(**config, max_cycles=30), num_cycles=30)


#: the controller observation mode, on a bridge and on a platform of the free form
CONTROLLER_CONFIGS = [CONFIGS[1], CONFIGS[4]]
CONTROLLER_IDS = [IDS[1], IDS[4]]


@pytest.mark.parametrize("config", CONTROLLER_CONFIGS, ids=CONTROLLER_IDS)
def test_parallel_api_controller_mode(config):
    env = construction_v0.parallel_env(**config, max_cycles=60, obs_mode="controller")
    parallel_api_test(env, num_cycles=60)


@pytest.mark.parametrize("config", CONTROLLER_CONFIGS, ids=CONTROLLER_IDS)
def test_parallel_seed_controller_mode(config):
    parallel_seed_test(
        lambda: construction_v0.parallel_env(**config, obs_mode="controller"), num_cycles=40
    )


@pytest.mark.parametrize("config", CONTROLLER_CONFIGS, ids=CONTROLLER_IDS)
def test_aec_api_controller_mode(config):
    api_test(construction_v0.env(**config, max_cycles=30, obs_mode="controller"), num_cycles=30)


def test_contract_defaults():
    env = construction_v0.parallel_env()
    assert env.possible_agents == ["boat_0", "boat_1"]
    geometry = env.boat_spec.geometry
    assert geometry["n_blocks"] == 6 and geometry["layout"].value == "bridge"
    assert env.boat_spec.mode.value == "task"


def test_the_boat_spec_describes_the_boats_and_the_structure():
    from transboat_gym.envs.spec import BoatSpec

    env = construction_v0.parallel_env(n_boats=3, n_blocks=4, layout="platform")
    spec = env.unwrapped.boat_spec
    assert isinstance(spec, BoatSpec) and spec.task == "construction"
    assert spec.n_obs == env.observation_space("boat_0").shape[0] == len(spec.obs_names)
    assert spec.n_act == env.action_space("boat_0").shape[0] == 5
    assert spec.obs_names[:3] == ("target_x", "target_y", "sin_yaw")
    g = spec.geometry
    assert (g["n_boats"], g["n_blocks"]) == (3, 4)
    assert g["slots"].shape == (4, 3) and g["depot"].shape == (4, 3)
    assert g["pool_half_size_m"] == 3.0 and g["hull_radius0_m"] > 0.0
    assert spec.lever_arm0_m > 0.0 and spec.dt == pytest.approx(0.1)


def test_the_controller_observation_is_the_task_box_and_the_fleet_state():
    """The ``task`` entry is the default mode's observation exactly; the fleet's entries are
    every body's state and the boats' and slots' bookkeeping, the same for every agent."""
    config = {"n_boats": 2, "n_blocks": 6, "layout": "bridge"}
    plain = construction_v0.parallel_env(**config)
    rich = construction_v0.parallel_env(**config, obs_mode="controller")
    space = rich.observation_space("boat_0")
    assert set(space.spaces) == {"task", "q", "expansion", "alive", "carried", "filled", "time_s"}
    assert space["task"] == plain.observation_space("boat_0")
    a, _ = plain.reset(seed=4)
    b, _ = rich.reset(seed=4)
    rng = np.random.default_rng(1)
    for step in range(40):
        for agent in a:
            np.testing.assert_array_equal(a[agent], b[agent]["task"])
            assert space.contains(b[agent])
        fleet = rich.fleet_observation()
        for key, value in fleet.items():
            for agent in b:
                np.testing.assert_array_equal(b[agent][key], value)
        assert fleet["q"].shape == (8, 6) and fleet["filled"].shape == (6,)
        np.testing.assert_allclose(fleet["time_s"], np.full(2, 0.1 * step), atol=1e-9)
        acts = {ag: rng.uniform(-1, 1, 5).astype(np.float32) for ag in plain.agents}
        a, *_ = plain.step(acts)
        b, *_ = rich.step(acts)
    assert rich.state().tolist() == plain.state().tolist()


def test_the_observations_of_an_agent_that_ends_show_it_gone():
    env = construction_v0.parallel_env(n_boats=2, obs_mode="controller", max_cycles=3)
    obs, _ = env.reset(seed=0)
    assert obs["boat_0"]["alive"].tolist() == [1, 1]
    for _ in range(3):
        obs, _, _, trunc, _ = env.step({a: np.zeros(5) for a in env.agents})
    assert all(trunc.values()) and env.agents == []
    assert obs["boat_1"]["alive"].tolist() == [0, 0]


def test_reset_places_the_boats_at_q0():
    env = construction_v0.parallel_env(n_boats=2, obs_mode="controller")
    q0 = np.array([[0.5, 2.0, 0.3, 0.1, 0.0, 0.0], [-0.5, 1.0, -0.2, 0.0, 0.0, 0.05]])
    obs, _ = env.reset(seed=0, options={"q0": q0})
    np.testing.assert_array_equal(obs["boat_0"]["q"][:2], q0)
    again, _ = env.reset(seed=0)  # no q0: the start spots again
    assert not np.allclose(again["boat_0"]["q"][:2], q0)
    with pytest.raises(ValueError, match=r"q0 must be the boats' states, 2 rows of 6"):
        env.reset(seed=0, options={"q0": np.zeros((3, 6))})
    with pytest.raises(ValueError, match=r"q0 must be the boats' states"):
        env.reset(seed=0, options={"q0": np.full((2, 6), np.nan)})
    with pytest.raises(ValueError, match="reset options must be a dict"):
        env.reset(seed=0, options=[1])


def test_the_episode_figures_are_copies_for_every_boat():
    env = construction_v0.parallel_env(n_boats=2, n_blocks=6)
    env.reset(seed=0)
    for _ in range(5):
        env.step({a: np.ones(5, dtype=np.float32) for a in env.agents})
    f = env.episode_figures()
    assert f.time_s.shape == f.energy_j.shape == f.boat_contact.shape == (2,)
    assert f.blocks_placed == 0 and not f.success
    np.testing.assert_allclose(f.time_s, 0.5)
    assert (f.energy_j > 0.0).all()
    f.energy_j[:] = -1.0  # a copy: the env's own figures stay
    assert (env.episode_figures().energy_j > 0.0).all()
    with pytest.raises(AttributeError):
        f.success = True  # frozen


def test_spaces_are_the_same_objects_on_each_call():
    env = construction_v0.parallel_env(n_boats=3)
    env.reset(seed=0)
    for a in env.possible_agents:
        assert env.observation_space(a) is env.observation_space(a)
        assert env.action_space(a) is env.action_space(a)
    assert env.observation_space("boat_0") is not env.observation_space("boat_1")
    # the single-boat bridge env's observation and action, then the neighbours
    n_act = env.action_space("boat_0").shape[0]
    assert n_act == 5
    assert env.observation_space("boat_0").shape == (18 + 5 + 3 * 8 + 4 * 7,)


def test_reward_terms_sum_and_team_share():
    env = construction_v0.parallel_env(n_boats=3, n_blocks=6, layout="bridge")
    env.reset(seed=3)
    rng = np.random.default_rng(0)
    for _ in range(80):
        acts = {a: rng.uniform(-1, 1, 5).astype(np.float32) for a in env.agents}
        _, rew, _, _, info = env.step(acts)
        team = None
        for a, r in rew.items():
            terms = info[a]["reward_terms"]
            assert set(terms) == set(TERMS)
            assert r == pytest.approx(sum(terms.values()), abs=1e-12)
            assert info[a]["team_reward"] + info[a]["own_reward"] == pytest.approx(r, abs=1e-12)
            team = info[a]["team_reward"] if team is None else team
            assert info[a]["team_reward"] == team  # shared by every agent
        if not env.agents:
            break


def test_agents_never_revive():
    env = construction_v0.parallel_env(n_boats=2, max_cycles=10)
    env.reset(seed=1)
    seen_dead: set[str] = set()
    for _ in range(10):
        acts = {a: np.ones(5, dtype=np.float32) for a in env.agents}
        _, _, term, trunc, _ = env.step(acts)
        for a in term:
            if term[a] or trunc[a]:
                seen_dead.add(a)
        assert not seen_dead & set(env.agents)
        if not env.agents:
            break
    assert env.agents == []
    assert env.step({}) == ({}, {}, {}, {}, {})  # nothing comes back to life
    assert env.agents == []
    with pytest.raises(ValueError, match="no live agents"):
        env.step({"boat_0": np.zeros(5)})


def test_a_boat_placed_at_a_block_face_captures_it():
    """Boat 0 starts (reset option ``q0``) at a block's face with the magnet on: it captures
    the block and is paid (the placement that follows: ``test_core``)."""
    env = construction_v0.parallel_env(n_boats=2, n_blocks=6, layout="bridge")
    env.reset(seed=0)
    spec = env.boat_spec
    K = spec.geometry["n_boats"]
    # block 0's face looks toward +x; put boat 0's interface 1 cm in front of it, facing it
    bx, by, bpsi = env.fleet_observation()["q"][K, :3]
    nx, ny = -np.sin(bpsi), np.cos(bpsi)
    arm = spec.lever_arm0_m + spec.geometry["docking"].interface_offset_m
    half_w = spec.geometry["block"].width_m / 2
    fx, fy = bx + half_w * nx, by + half_w * ny
    q0 = np.zeros((2, 6))
    q0[0] = [fx + (arm + 0.01) * nx, fy + (arm + 0.01) * ny, np.arctan2(-ny, -nx), 0, 0, 0]
    q0[1, :3] = [0.5, 2.0, 0.0]
    env.reset(seed=0, options={"q0": q0})
    act = {a: np.zeros(5, dtype=np.float32) for a in env.agents}
    act["boat_0"][4] = 1.0
    picked = False
    for _ in range(20):
        info = env.step(act)[4]
        if info["boat_0"]["carrying"] >= 0:
            picked = True
            assert info["boat_0"]["reward_terms"]["pickup"] > 0
            break
    assert picked
    assert env.fleet_observation()["carried"].tolist() == [0, -1]  # block 0, on boat 0
