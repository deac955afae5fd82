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


def test_contract_defaults():
    env = construction_v0.parallel_env()
    assert env.possible_agents == ["boat_0", "boat_1"]
    assert env.core.M == 6 and env.core.layout.value == "bridge"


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


def test_a_boat_captures_carries_and_the_team_places():
    """Scripted: boat 0 sits at a block's face with the magnet on, captures it and is paid;
    the block placed by hand-placing it at its slot pays the whole team."""
    env = construction_v0.parallel_env(n_boats=2, n_blocks=6, layout="bridge")
    env.reset(seed=0)
    c = env.core
    K = c.K
    # block 0's face looks toward +x; put boat 0's interface 1 cm in front of it, facing it
    bx, by, bpsi = c.q[:3, K]
    nx, ny = -np.sin(bpsi), np.cos(bpsi)
    arm = c.L0 + c.docking.interface_offset_m
    fx, fy = bx + c.half[1] * nx, by + c.half[1] * ny
    c.q[:, 0] = [fx + (arm + 0.01) * nx, fy + (arm + 0.01) * ny, np.arctan2(-ny, -nx), 0, 0, 0]
    c.q[:3, 1] = [0.5, 2.0, 0.0]
    c.observe()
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
    assert c.carrier[0] == 0
    # the same block cannot be taken by boat 1 while carried: the carrier stays boat 0
    j = int(c.carried[0])
    # carry it into slot 0 by moving the boat there (rigid carry)
    slot = c.slots[0]
    d = c.l[0] + arm + c.half[1]
    psi = slot[2] - np.pi / 2
    c.q[:, 0] = [slot[0] - d * np.cos(psi), slot[1] - d * np.sin(psi), psi, 0, 0, 0]
    _, _, _, _, info = env.step(act)
    assert c.slot_of[j] == 0 and info["boat_0"]["blocks_placed"] == 1
    assert info["boat_0"]["docked"]
    for a in ("boat_0", "boat_1"):
        assert info[a]["reward_terms"]["placement"] == pytest.approx(50.0)
