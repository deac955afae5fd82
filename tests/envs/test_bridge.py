"""TransBoat/Bridge-v0: API checkers, seeding, vector parity, reward terms, the blocks' physics
(stepped by the Fossen core with their own parameters), capture, carry, release, attachment
and bad input."""

from __future__ import annotations

import dataclasses
import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from transboat_gym.envs.bridge import BridgeEnv, BridgeVectorEnv
from transboat_gym.tasks.blocks import BlockParams
from transboat_gym.tasks.bridge import BRIDGE_TERMS
from transboat_gym.tasks.bridge_design import BridgeDesign
from transboat_gym.tasks.docking import DockingParams

from .parity import assert_vector_equals_singles

ID = "TransBoat/Bridge-v0"
L0 = 0.4435  # Eq. (6)
ARM = L0 + DockingParams().interface_offset_m  # the interface's arm at l = 0


def docked_design(l: float = 0.0, noise: float = 0.0, **changes) -> BridgeDesign:
    """A design whose boat starts with its interface on the pickup block's face."""
    d = BridgeDesign()
    face_x = d.pickup_x_m + BlockParams().width_m / 2  # the default pickup face looks along +x
    return dataclasses.replace(
        d, start_x_m=face_x + l + ARM, start_y_m=d.pickup_y_m, start_heading_rad=math.pi,
        start_noise_m=noise, start_noise_rad=noise, **changes,
    )  # fmt: skip


OPTION_SETS = [
    {},
    {"fidelity": "realistic", "sea_state": "turbulent"},
    {"form": "free", "n_blocks": 3},
    {"form": "expanded", "randomize": 0.2, "design": docked_design(0.5, 0.01)},
]


@pytest.mark.parametrize("options", OPTION_SETS)
def test_gymnasium_check_env(options):
    check_env(gym.make(ID, **options).unwrapped, skip_render_check=False)


@pytest.mark.parametrize("options", OPTION_SETS)
def test_sb3_check_env(options):
    sb3_checker = pytest.importorskip("stable_baselines3.common.env_checker")
    sb3_checker.check_env(gym.make(ID, **options), warn=True)


def rollout(env, seed, n, actions):
    obs, _ = env.reset(seed=seed)
    out = [obs]
    for k in range(n):
        obs, r, term, trunc, _info = env.step(actions[k])
        out.append(np.r_[obs, r, term, trunc])
        if term or trunc:
            break
    return np.concatenate(out)


def test_seeded_runs_reproduce_exactly():
    acts = np.random.default_rng(0).uniform(-1, 1, (200, 6))
    opts = {"form": "free", "design": docked_design(noise=0.01)}
    a = rollout(gym.make(ID, **opts), 7, 200, acts)
    b = rollout(gym.make(ID, **opts), 7, 200, acts)
    c = rollout(gym.make(ID, **opts), 8, 200, acts)
    np.testing.assert_array_equal(a, b)
    assert a.shape != c.shape or not np.array_equal(a, c)


def test_reward_terms_sum_to_reward():
    env = gym.make(ID, design=docked_design(noise=0.01))
    env.reset(seed=0)
    rng = np.random.default_rng(1)
    seen = set()
    for _ in range(150):
        _, reward, term, _, info = env.step(rng.uniform(-1, 1, 5) * [0.1, 0.1, 0.1, 0.1, 1.0])
        assert set(info["reward_terms"]) == set(BRIDGE_TERMS)
        assert sum(info["reward_terms"].values()) == pytest.approx(reward, abs=1e-12)
        seen |= {k for k, v in info["reward_terms"].items() if v != 0}
        if term:
            break
    assert {"progress", "pickup", "effort"} <= seen  # random magnet switching picks and drops


@pytest.mark.parametrize(
    ("options", "n", "steps", "max_steps"),
    [
        ({}, 4, 60, 25),
        ({"form": "free", "randomize": 0.3, "design": docked_design(noise=0.01)}, 4, 60, 25),
        (
            {"fidelity": "realistic", "sea_state": "turbulent", "randomize": 0.2,
             "design": docked_design(noise=0.01)},
            2, 24, 10,
        ),
        # the pickup point inside slot 0: the one-block bridge completes on every first step
        ({"design": BridgeDesign(n_blocks=1, pickup_x_m=2.0, pickup_y_m=-1.25,
                                 pickup_heading_rad=math.pi / 2)}, 3, 12, 50),
    ],
)  # fmt: skip
def test_vector_env_equals_single_envs_step_for_step(options, n, steps, max_steps):
    assert_vector_equals_singles(
        ID, options, n, steps, max_steps, BridgeVectorEnv, ("q", "block_q", "blocks_placed")
    )


def make(**options):
    """The env reset with seed 0, its reset info and its ``BoatSpec``."""
    env = gym.make(ID, **options)
    _, info = env.reset(seed=0)
    return env, info, env.get_wrapper_attr("boat_spec")


def test_free_block_with_no_forces_stays_still():
    env, info, _ = make()
    q0 = info["block_q"].copy()
    for _ in range(100):
        _, _, _, _, info = env.step(np.zeros(5))  # magnet off, boat idle
    np.testing.assert_array_equal(info["block_q"], q0)


@pytest.mark.parametrize("drag_coefficient", [0.0, None])
def test_block_velocity_decays_by_its_own_damping(drag_coefficient):
    """A free block's surge obeys m11 u' = -X_u u - X_uu |u| u: exponential for the linear
    part, ``a u0 e^{-at} / (a + b u0 (1 - e^{-at}))`` with the quadratic one."""
    block = BlockParams() if drag_coefficient is None else BlockParams(drag_coefficient=0.0)
    env, info, _ = make(block=block)
    m11, _, m66, xu, _, nr = block.hydro()
    x_uu = block.quadratic()[0]
    u0, r0 = 0.3, 0.4
    qb = info["block_q"].copy()
    qb[3] = u0
    env.unwrapped.place_block(qb)
    for _ in range(30):
        _, _, _, _, info = env.step(np.zeros(5))
    a, b, t = xu / m11, x_uu / m11, 3.0
    expected = a * u0 * math.exp(-a * t) / (a + b * u0 * (1 - math.exp(-a * t)))
    # RK4's truncation at dt = 0.1 s: ~1e-7 linear, ~2e-6 with the quadratic drag's faster rate
    assert info["block_q"][3] == pytest.approx(expected, rel=1e-6 if b == 0 else 1e-5)
    assert info["block_q"][4] == 0.0 and info["block_q"][5] == 0.0
    if drag_coefficient == 0.0:  # pure yaw: r(t) = r0 exp(-N_r t / m66)
        qb = info["block_q"].copy()
        qb[3:] = [0.0, 0.0, r0]
        env.unwrapped.place_block(qb)
        for _ in range(10):
            _, _, _, _, info = env.step(np.zeros(5))
        assert info["block_q"][5] == pytest.approx(r0 * math.exp(-nr / m66 * 1.0), rel=1e-6)


def put_block_at_slot(env, dx=0.0, dy=0.0, dpsi=0.0, k=0):
    """Put the active block at rest at slot ``k`` (of the env's ``BoatSpec``) plus an offset."""
    slots = env.get_wrapper_attr("boat_spec").geometry["slots"]
    return env.unwrapped.place_block(np.r_[slots[k] + [dx, dy, dpsi], 0.0, 0.0, 0.0])


@pytest.mark.parametrize(
    ("dx", "dy", "dpsi_deg", "attaches"),
    [
        (0.0, 0.0, 0.0, True),
        (0.0, 0.0399, 0.0, True),  # along the bridge, just inside 4 cm
        (0.0, 0.0401, 0.0, False),  # just outside
        (-0.0399, 0.0, 0.0, True),  # across it
        (0.0401, 0.0, 0.0, False),
        (0.0399, -0.0399, 0.0, True),  # a box, not a disc
        (0.03, 0.041, 0.0, False),
        (0.0, 0.0, 9.9, True),
        (0.0, 0.0, -10.1, False),
        (0.0, 0.0, 185.0, True),  # turned round: its magnets are on both ends
        (0.0, 0.3, 0.0, False),  # nearer the next slot than its own
    ],
)
def test_block_attaches_only_at_its_slot_within_tolerance(dx, dy, dpsi_deg, attaches):
    env, _, spec = make()
    put_block_at_slot(env, dx, dy, math.radians(dpsi_deg))
    _, _, _, _, info = env.step(np.zeros(5))
    assert info["blocks_placed"] == int(attaches)
    if attaches:  # the magnets close the gap along the bridge (y); the offset across stays
        assert info["placement_error_m"] == pytest.approx(abs(dx), abs=1e-12)
        assert info["reward_terms"]["placement"] == 50.0
        d = spec.geometry["design"]
        pickup = [d.pickup_x_m, d.pickup_y_m, d.pickup_heading_rad]
        np.testing.assert_array_equal(info["block_q"][:3], pickup)  # the next one appears
        _, _, _, _, info = env.step(np.zeros(5))  # once attached it stays: one placed, fixed
        assert info["blocks_placed"] == 1
        pose = spec.geometry["slots"][0] + [dx, 0.0, math.radians(dpsi_deg)]
        placed = env.unwrapped.scene().blocks[0]
        assert placed.attached
        np.testing.assert_array_equal(placed.pose, pose)
    else:
        assert info["reward_terms"]["placement"] == 0.0


def test_scripted_placement_counts_blocks_and_completes_the_bridge():
    env, _, _ = make()
    for k in range(6):
        put_block_at_slot(env, k=k, dx=0.01, dy=-0.02)
        _, reward, term, _, info = env.step(np.zeros(5))
        assert info["blocks_placed"] == k + 1
        assert info["placement_error_m"] == pytest.approx(0.01)
        assert info["reward_terms"]["placement_error"] == pytest.approx(-2.5)
        assert term == (k == 5) and info["is_success"] == (k == 5)
    blocks = env.unwrapped.scene().blocks  # no block left to fetch: all six attached
    assert len(blocks) == 6 and all(b.attached for b in blocks)
    with pytest.raises(ValueError, match="no block is left"):
        put_block_at_slot(env)
    assert reward == pytest.approx(50.0 - 2.5)  # no progress paid across the change of target


def capture(env):
    """Step once with the magnet on from the docked start; the block is then on the magnet."""
    _, _, _, _, info = env.step(np.r_[np.zeros(env.action_space.shape[0] - 1), 1.0])
    assert info["carrying"] and info["reward_terms"]["pickup"] == 10.0
    return info


def test_capture_needs_the_magnet_and_the_envelope():
    env, _, _ = make(design=docked_design())
    _, _, _, _, info = env.step(np.zeros(5))  # magnet off: nothing happens
    assert not info["carrying"]
    q = info["q"].copy()
    q[1] += 0.03  # 3 cm sideways: outside the damper's 2.5 cm
    env.unwrapped.place_boat(q)
    _, _, _, _, info = env.step(np.r_[np.zeros(4), 1.0])
    assert not info["carrying"]
    q = info["q"].copy()
    q[1] -= 0.03
    q[3:] = 0.0
    env.unwrapped.place_boat(q)
    capture(env)


def test_magnet_pulls_block_and_boat_together():
    env, info, _ = make(design=docked_design())
    q = info["q"].copy()
    q[0] += 0.05  # a 5 cm gap: beyond the envelope, within the magnet's 6 cm reach
    _, info = env.reset(seed=0, options={"q0": q})
    boat_x, block_x = info["q"][0], info["block_q"][0]
    _, _, _, _, info = env.step(np.r_[np.zeros(4), 1.0])
    assert not info["carrying"]
    q, qb = info["q"], info["block_q"]
    assert q[0] < boat_x and q[3] > 0  # the boat (heading pi) moves to -x
    assert qb[0] > block_x  # the block to +x: toward each other
    # the pull acts along the line of centres: no sideways motion, no turning
    assert abs(q[1]) < 1e-12 and abs(qb[1]) < 1e-12


def rigid_offset(info):
    """The carried block's pose in the boat's body frame (from an ``info``)."""
    q, qb = info["q"], info["block_q"]
    x, y, psi = q[:3]
    c, s = math.cos(psi), math.sin(psi)
    dx, dy = qb[0] - x, qb[1] - y
    return np.array([c * dx + s * dy, -s * dx + c * dy, (qb[2] - psi) % (2 * math.pi)])


def test_carried_block_moves_with_the_boat_as_one_body():
    block = BlockParams(drag_coefficient=0.0)  # linear: the combined body's surge is analytic
    env, _, spec = make(design=docked_design(), block=block)
    info = capture(env)
    offset = np.array([ARM + block.width_m / 2, 0.0, math.pi / 2])
    np.testing.assert_allclose(rigid_offset(info), offset, atol=1e-12)
    f = 0.2 * spec.f_neg[1]  # astern (away from the wall behind the block) on 2 and 4
    a4 = -f / spec.f_neg[3]  # equal forces: pure surge
    energy = 0.0
    for _ in range(40):
        _, _, term, _, info = env.step(np.array([0.0, -0.2, 0.0, a4, 1.0]))
        np.testing.assert_allclose(rigid_offset(info), offset, atol=1e-12)
        energy += 0.1 * 2 * f * abs(info["q"][3])  # sum |f_i u_i| dt
    assert info["carrying"] and not term
    _, m22, _, _, yv, _ = block.hydro()
    m1, xu_b = 22.82839307 + m22, 19.79519544 + yv  # Table II at l = 0 plus the block
    expected = -2 * f / xu_b * (1 - math.exp(-4.0 * xu_b / m1))
    assert info["q"][3] == pytest.approx(expected, rel=1e-6)
    assert info["energy_j"] == pytest.approx(energy, rel=1e-12)


def test_releasing_leaves_the_block_floating():
    block = BlockParams(drag_coefficient=0.0)
    env, _, spec = make(design=docked_design(), block=block)
    capture(env)
    push = np.array([0.0, -0.3, 0.0, -0.3 * spec.f_neg[1] / spec.f_neg[3], 1.0])  # astern
    for _ in range(20):
        env.step(push)
    _, _, _, _, info = env.step(np.r_[push[:4], -1.0])  # magnet off: let go
    assert not info["carrying"] and info["reward_terms"]["pickup"] == -10.0
    boat_v = info["q"][3] * np.array([math.cos(info["q"][2]), math.sin(info["q"][2])])
    qb = info["block_q"]
    block_v = qb[4] * np.array([-math.sin(qb[2]), math.cos(qb[2])])  # its sway, pool frame
    np.testing.assert_allclose(block_v, boat_v, atol=1e-12)  # it leaves with the boat's speed
    v0 = qb[4]
    for _ in range(30):
        _, _, _, _, info = env.step(np.r_[push[:4], -1.0])
    _, m22, _, _, yv, _ = block.hydro()
    assert info["block_q"][4] == pytest.approx(v0 * math.exp(-yv / m22 * 3.0), rel=1e-6)
    gap = np.hypot(*(info["q"][:2] - info["block_q"][:2]))
    assert gap > ARM + 0.5  # the boat went on, the block stayed behind


def test_assembly_docks_the_boat_to_the_bridge_until_the_magnet_is_off():
    env, _, spec = make(design=docked_design())
    capture(env)
    # carry it to slot 0: put the boat where the carried block sits 1 cm off the bridge's line
    d = ARM + BlockParams().width_m / 2
    sx, sy, _ = spec.geometry["slots"][0]
    env.unwrapped.place_boat([sx - d - 0.01, sy, 0.0, 0.0, 0.0, 0.0])
    _, _, _, _, info = env.step(np.r_[np.zeros(4), 1.0])
    assert info["blocks_placed"] == 1 and info["docked"] and not info["carrying"]
    assert info["placement_error_m"] == pytest.approx(0.01)
    held = info["q"].copy()
    for _ in range(10):  # full thrust cannot break the magnet's hold
        _, _, _, _, info = env.step(np.ones(5))
    np.testing.assert_array_equal(info["q"], held)
    env.step(np.r_[np.ones(4), -1.0])  # magnet off: free again
    _, _, _, _, info = env.step(np.r_[np.ones(4), -1.0])
    assert not info["docked"] and not np.array_equal(info["q"], held)
    placed = env.unwrapped.scene().blocks[0]  # the block stays where it attached
    assert placed.attached and placed.pose[0] == pytest.approx(sx - 0.01)


def test_collision_and_wall_penalties():
    env, info, _ = make()
    q = info["q"].copy()
    q[:2] = info["block_q"][:2]  # the hull over the pickup block
    env.reset(seed=0, options={"q0": q})
    _, _, term, _, info = env.step(np.zeros(5))
    assert info["reward_terms"]["collision"] == -0.5 and not term
    env.unwrapped.place_boat([2.5, 0.0, 0.0, 0.0, 0.0, 0.0])  # hull past the wall at x = 3 m
    _, _, term, _, info = env.step(np.zeros(5))
    assert term and info["reward_terms"]["wall"] == -20.0 and not info["is_success"]


def test_time_limit_truncates():
    env = gym.make(ID, max_episode_steps=5)
    env.reset(seed=0)
    flags = [env.step(np.zeros(5))[3] for _ in range(5)]
    assert flags == [False] * 4 + [True]
    assert gym.spec(ID).max_episode_steps == 6000


def test_rgb_array_render():
    pytest.importorskip("pygame")
    env = gym.make(ID, render_mode="rgb_array", design=docked_design())
    env.reset(seed=0)
    env.step(np.r_[np.zeros(4), 1.0])
    frame = env.render()
    assert frame.shape == (600, 600, 3) and frame.dtype == np.uint8
    scene = env.unwrapped.scene()
    assert scene.bridge_slots.shape == (6, 3) and scene.blocks[0].carried
    env.close()


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"n_blocks": 0}, "n_blocks must be a positive integer, got 0"),
        ({"n_blocks": 2.5}, "n_blocks must be a positive integer"),
        ({"n_blocks": 12}, "n_blocks=12 leaves the pool at slot 8"),
        ({"colour": "red"}, "unknown option 'colour'; valid ones are"),
        ({"form": "folded"}, "unknown form 'folded'; valid ones are"),
        ({"sea_state": "stormy"}, "unknown sea_state 'stormy'"),
        ({"fidelity": "exact"}, "unknown fidelity 'exact'; valid ones are"),
        ({"dt": 0.0}, "dt must be a positive number"),
        ({"block": "foam"}, "block must be a transboat_gym.tasks.blocks.BlockParams"),
        (
            {"design": {"n_blocks": 3}},
            "design must be a transboat_gym.tasks.bridge_design.BridgeDesign",
        ),
        ({"docking": 1}, "docking must be a transboat_gym.tasks.docking.DockingParams"),
        ({"design": BridgeDesign(start_x_m=2.3)}, "put the hull at the pool wall"),
    ],
)
def test_bad_options_raise(kwargs, match):
    with pytest.raises(ValueError, match=match):
        BridgeEnv(**kwargs)


@pytest.mark.parametrize(
    ("make_bad", "match"),
    [
        (lambda: BlockParams(length_m=-0.5), "block.length_m must be > 0"),
        (lambda: BlockParams(hardware_kg=float("nan")), "block.hardware_kg must be finite"),
        (lambda: BlockParams(hardware_kg=40.0), "block sinks"),
        (lambda: BridgeDesign(attach_tolerance_m=0.0), "design.attach_tolerance_m must be > 0"),
        (lambda: BridgeDesign(start_noise_m=-1.0), "design.start_noise_m must be >= 0"),
    ],
)
def test_bad_parameters_raise(make_bad, match):
    with pytest.raises(ValueError, match=match):
        make_bad()


def test_bad_actions_raise():
    (env, _, _), (twin, _, _) = make(design=docked_design()), make(design=docked_design())
    for e in (env, twin):  # the twin never sees the rejected action
        e.step(np.zeros(5))
    with pytest.raises(ValueError, match="action must be finite"):
        env.step(np.array([0.0, np.nan, 0.0, 0.0, 1.0]))
    # a rejected action changes nothing: no capture either (the magnet stays off)
    after, same = env.step(np.zeros(5)), twin.step(np.zeros(5))
    np.testing.assert_array_equal(after[0], same[0])
    np.testing.assert_array_equal(after[4]["q"], same[4]["q"])
    np.testing.assert_array_equal(after[4]["block_q"], same[4]["block_q"])
    assert after[1:4] == same[1:4] and after[4]["time_s"] == same[4]["time_s"]
    assert not after[4]["carrying"]
    with pytest.raises(ValueError, match=r"action must have shape \(5,\)"):
        env.step(np.zeros(4))
    venv = BridgeVectorEnv(num_envs=2)
    venv.reset(seed=0)
    with pytest.raises(ValueError, match=r"action must have shape \(2, 5\)"):
        venv.step(np.zeros(5))


def test_placing_mid_episode_gives_the_observation_of_that_state():
    env, info, _ = make(design=docked_design())
    twin = gym.make(ID, design=docked_design())
    q = info["q"] + [0.3, -0.2, 0.1, 0.0, 0.0, 0.0]
    obs, placed = env.unwrapped.place_boat(q)
    np.testing.assert_array_equal(placed["q"], q)
    np.testing.assert_array_equal(obs, twin.reset(seed=0, options={"q0": q})[0])  # reset's
    qb = info["block_q"] + [0.0, 0.1, 0.2, 0.0, 0.0, 0.0]
    obs_b, placed = env.unwrapped.place_block(qb)
    np.testing.assert_array_equal(placed["block_q"], qb)
    assert not np.array_equal(obs_b, obs)  # the block's offset is in the observation
    assert env.observation_space.contains(obs_b)


def test_bad_placements_raise():
    env = gym.make(ID, design=docked_design())
    with pytest.raises(RuntimeError, match=r"call reset\(\) before place_block"):
        env.unwrapped.place_block(np.zeros(6))
    with pytest.raises(RuntimeError, match=r"call reset\(\) before scene"):
        env.unwrapped.scene()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="qb must be 6 finite numbers"):
        env.unwrapped.place_block([0.0, 0.0, np.nan, 0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="q must be 6 finite numbers"):
        env.unwrapped.place_boat(np.zeros(5))
    capture(env)
    with pytest.raises(ValueError, match="the carried block moves with the boat"):
        env.unwrapped.place_block(np.zeros(6))
