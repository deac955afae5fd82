"""TransBoat/Docking-v0: API checkers, seeding, vector parity, reward terms, the capture envelope,
contact, the magnet's pull, a scripted docking and bad input."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from transboat_gym.envs.docking import DockingEnv, DockingVectorEnv
from transboat_gym.envs.spec import boat_specs
from transboat_gym.tasks import docking as task
from transboat_gym.tasks.docking import DOCKING_TERMS, DockingParams

from .parity import assert_vector_equals_singles

ID = "TransBoat/Docking-v0"
OPTION_SETS = [
    {},
    {"form": "expanded"},
    {"form": 0.25, "docking": DockingParams(dock_magnet=True)},
    {"form": "free", "randomize": 0.2},
    {"sea_state": "turbulent", "form": "expanded"},
    {"fidelity": "realistic", "sea_state": "turbulent"},
]
_L0 = 0.4435
_OBS = {name: k for k, name in enumerate(task.DOCKING_OBS)}


def spec_of(env):
    """The ``BoatSpec`` (thruster limits, form, the dock's geometry) of a single or vector env."""
    return boat_specs(env)[0]


def pd(obs, spec, magnet=True, push_m=0.0, vmax=(0.3, 0.05)):
    """A scripted controller on the observation: a speed-limited PD to R1, then to R2 (pushed
    ``push_m`` further toward the dock), yaw to the docked heading, magnet on near the dock;
    ``spec`` is the env's ``BoatSpec``."""
    o = np.atleast_2d(obs).astype(np.float64)
    phase = o[:, 14:17].argmax(axis=1)
    err = o[:, 0:2].copy()
    err[:, 0] += np.where(phase >= 1, push_m, 0.0)
    vd = 1.0 * err
    lim = np.where(phase == 0, vmax[0], vmax[1])
    vd *= np.minimum(1.0, lim / np.maximum(np.hypot(*vd.T), 1e-12))[:, None]
    X, Y = (20.0 * vd + 80.0 * (vd - o[:, 7:9])).T
    e = np.arctan2(o[:, _OBS["sin_yaw"]], o[:, _OBS["cos_yaw"]])
    N = -8.0 * e - 10.0 * o[:, _OBS["r"]]
    k = N / (4.0 * (o[:, _OBS["l"]] + _L0))
    f = np.stack([Y / 2 - k, X / 2 - k, Y / 2 + k, X / 2 + k], axis=1)
    a = np.clip(np.where(f >= 0, f / spec.f_pos, f / spec.f_neg), -1.0, 1.0)
    on = (phase >= 1) | (o[:, _OBS["gap"]] < 0.15) if magnet else np.zeros(len(o), bool)
    free = [np.ones((len(o), 1))] if spec.form.free else []
    cols = [a, *free, np.where(on, 1.0, -1.0)[:, None]]
    out = np.hstack(cols)
    return out[0] if np.ndim(obs) == 1 else out


def run_pd(env, seed, steps=3000, **kw):
    obs, info = env.reset(seed=seed)
    spec = spec_of(env)
    for _ in range(steps):
        obs, _, term, trunc, info = env.step(pd(obs, spec, **kw))
        if term or trunc:
            break
    return info, term


def place(env, gap=0.01, lat=0.01, yaw=0.1, closing=0.05, roll=0.0, pitch=0.0):
    """Put the boat so that its interface is at ``gap, lat`` [m] from the face, yaw error
    ``yaw``, closing at ``closing`` [m/s]; roll and pitch are set as given (they persist in
    an env made with ``attitude=False``, which does not simulate them in calm water).
    Returns the info of that start."""
    _, info = env.reset(seed=0)
    d = spec_of(env).geometry["docking"]
    n = np.array([np.cos(d.dock_heading_rad), np.sin(d.dock_heading_rad)])
    t = np.array([-n[1], n[0]])
    psi = d.dock_heading_rad + np.pi + yaw
    a = info["expansion_m"] + _L0 + d.interface_offset_m
    p = np.array([d.dock_x_m, d.dock_y_m]) + gap * n + lat * t
    centre = p - a * np.array([np.cos(psi), np.sin(psi)])
    vel = -closing * n
    c, s = np.cos(psi), np.sin(psi)
    q = [*centre, psi, c * vel[0] + s * vel[1], -s * vel[0] + c * vel[1], 0.0]
    _, info = env.reset(seed=0, options={"q0": q})
    if roll or pitch:  # mid-episode placement, with roll and pitch
        _, info = env.unwrapped.place_boat(q, [roll, pitch])
    return info


def zero_action(env, magnet=True):
    return np.r_[np.zeros(env.action_space.shape[0] - 1), 1.0 if magnet else -1.0]


@pytest.mark.parametrize("options", OPTION_SETS)
def test_gymnasium_check_env(options):
    check_env(gym.make(ID, **options).unwrapped, skip_render_check=False)


@pytest.mark.parametrize("options", OPTION_SETS)
def test_sb3_check_env(options):
    sb3_checker = pytest.importorskip("stable_baselines3.common.env_checker")
    sb3_checker.check_env(gym.make(ID, **options), warn=True)


def rollout(env, seed, actions):
    obs, _ = env.reset(seed=seed)
    out = [obs]
    for a in actions:
        obs, r, term, trunc, _info = env.step(a)
        out.append(np.r_[obs, r, term, trunc])
        if term or trunc:
            break
    return np.concatenate(out)


def test_seeded_runs_reproduce_exactly():
    acts = np.random.default_rng(0).uniform(-1, 1, (200, 6))
    a = rollout(gym.make(ID, form="free"), 7, acts)
    b = rollout(gym.make(ID, form="free"), 7, acts)
    c = rollout(gym.make(ID, form="free"), 8, acts)
    np.testing.assert_array_equal(a, b)
    assert a.shape != c.shape or not np.array_equal(a, c)


def test_start_distribution_keeps_clear_of_walls_and_r1():
    for form in ("contracted", "expanded"):
        env = gym.make(ID, form=form)
        for seed in range(30):
            _, info = env.reset(seed=seed)
            r0, r1, _ = env.unwrapped.scene().targets  # the waypoints R0, R1, R2
            np.testing.assert_array_equal(info["q"][:3], r0)
            assert np.abs(r0[:2]).max() <= 3.0 - 0.6 - info["expansion_m"] - 0.2
            assert np.hypot(*(r0[:2] - r1[:2])) >= 1.0
            assert r0[0] < r1[0]  # on the pool side of R1 (the dock is at x = 2.6, facing -x)


def test_waypoints_follow_the_expansion():
    d = DockingParams()
    for l in (0.0, 0.25, 0.5):
        r1, r2 = task.waypoints(l, d, _L0)
        arm = l + _L0 + d.interface_offset_m  # L = l + 0.4435 plus the interface's offset
        np.testing.assert_allclose(r2, [2.6 - arm, 0.0, 2 * np.pi], atol=1e-12)
        np.testing.assert_allclose(r1, [2.6 - arm - 0.4, 0.0, 2 * np.pi], atol=1e-12)


def test_expansion_moves_the_interface():
    env = gym.make(ID, form="free")
    gap0 = place(env, gap=0.5, lat=0.0, yaw=0.0, closing=0.0)["gap_m"]
    act = np.array([0, 0, 0, 0, 1.0, -1.0])  # expand, magnet off, no thrust
    for _ in range(10):
        info = env.step(act)[4]
    assert info["expansion_m"] == pytest.approx(0.1)
    np.testing.assert_allclose(info["q"][:2], env.unwrapped.scene().boats[0].pose[:2])
    assert info["gap_m"] == pytest.approx(gap0 - 0.1, abs=1e-9)  # the bow moved 0.1 m out


@pytest.mark.parametrize("form", ["contracted", "expanded"])
def test_scripted_pd_docks_in_calm_water(form):
    env = gym.make(ID, form=form)
    for seed in range(3):
        info, term = run_pd(env, seed)
        assert term and info["docked"] and info["phase"] == 2 and info["retries"] == 0
        assert info["time_s"] < 60.0
        assert info["reward_terms"]["success"] == 50.0
        assert info["gap_m"] == pytest.approx(0.0, abs=1e-12)
        assert abs(info["lateral_offset_m"]) <= 0.025
        np.testing.assert_array_equal(info["q"][3:], 0.0)


def test_docked_boat_is_held():
    env = gym.make(ID)
    info, _ = run_pd(env, 1)
    assert info["docked"]
    for _ in range(20):  # full thrust pulling away: thrusters (< 40 N) cannot break 340 N
        _, reward, term, _, after = env.step(np.array([-1.0, -1.0, -1.0, -1.0, 1.0]))
    np.testing.assert_array_equal(after["q"], info["q"])
    assert term and after["docked"] and reward == 0.0


CAPTURE_CASES = {
    "inside": ({}, True),
    "yaw 40 deg": ({"yaw": np.radians(40)}, True),
    "pitch within the face": ({"pitch": 0.03}, True),  # 0.66 m * sin(0.03) = 2.0 cm
    "lateral 3 cm": ({"lat": 0.03}, False),
    "gap 5 cm": ({"gap": 0.05, "closing": 0.0}, False),
    "too fast": ({"closing": 0.3}, False),
    "yaw 60 deg": ({"yaw": np.radians(60)}, False),
    "pitch beyond the face": ({"pitch": 0.05}, False),  # 3.3 cm > 2.5 cm
    "roll shifts it sideways": ({"lat": 0.0, "roll": 0.35}, False),  # 0.1 m * sin 0.35 = 3.4 cm
    "magnet off": ({"magnet": False}, False),
}


@pytest.mark.parametrize("case", list(CAPTURE_CASES))
def test_capture_only_inside_the_damper_envelope(case):
    kwargs, expected = CAPTURE_CASES[case]
    kwargs = dict(kwargs)
    magnet = kwargs.pop("magnet", True)
    env = gym.make(ID, attitude=False)
    place(env, **kwargs)
    _, _, term, _, info = env.step(zero_action(env, magnet))
    assert info["docked"] is expected and term is expected
    assert (info["reward_terms"]["success"] > 0) is expected
    if expected:
        assert info["phase"] == 2 and info["retries"] == 0


def press(spec, info, lat=0.0, yaw=0.0, magnet=True, push_m=0.05):
    """A stiff PD on the true interface geometry (the env's ``BoatSpec`` and its last ``info``):
    drive the interface ``push_m`` into the face at lateral offset ``lat`` [m], holding the yaw
    error ``yaw`` [rad], at <= 5 cm/s."""
    d = spec.geometry["docking"]
    n = np.array([np.cos(d.dock_heading_rad), np.sin(d.dock_heading_rad)])
    t = np.array([-n[1], n[0]])
    gap, lateral, e = info["gap_m"], info["lateral_offset_m"], info["yaw_error_rad"]
    v = np.clip(-5.0 * (gap + push_m), -0.05, 0.05) * n
    v += np.clip(-5.0 * (lateral - lat), -0.05, 0.05) * t
    psi, u, w, r = info["q"][2:]
    c, s = np.cos(psi), np.sin(psi)
    vb = np.array([c * v[0] + s * v[1], -s * v[0] + c * v[1]])
    X, Y = 20.0 * vb + 200.0 * (vb - [u, w])
    k = (-60.0 * (e - yaw) - 30.0 * r) / (4.0 * (info["expansion_m"] + _L0))
    f = np.array([Y / 2 - k, X / 2 - k, Y / 2 + k, X / 2 + k])
    a = np.clip(np.where(f >= 0, f / spec.f_pos, f / spec.f_neg), -1.0, 1.0)
    return np.r_[a, 1.0 if magnet else -1.0]


@pytest.mark.parametrize(
    "violation",
    [{"lat": 0.04}, {"pitch": 0.05}, {"magnet": False}, {"yaw": np.radians(60)}],
    ids=["lateral 4 cm", "pitch", "magnet off", "yaw 60 deg"],
)
def test_pressing_on_outside_the_envelope_never_captures(violation):
    """Held outside the envelope against the dock for 30 s, the boat bounces and never docks.
    (At 3 cm the magnet's centring shear, 4 N, can pull a boat in: that is a capture.)"""
    env = gym.make(ID, attitude=False)
    lat, yaw = violation.get("lat", 0.0), violation.get("yaw", 0.0)
    info = place(env, gap=0.2, lat=lat, yaw=yaw, closing=0.0, pitch=violation.get("pitch", 0.0))
    spec = spec_of(env)
    bounces = 0
    for _ in range(300):
        info = env.step(press(spec, info, lat, yaw, violation.get("magnet", True)))[4]
        assert not info["docked"] and info["phase"] != 2
        bounces += info["reward_terms"]["bounce"] < 0
        if lat:  # the violation is held throughout (the magnet's shear would centre it)
            assert abs(info["lateral_offset_m"]) > spec.geometry["docking"].capture_lateral_m
    assert info["retries"] >= 1 and bounces == info["retries"]  # it touched, and bounced


def test_a_fast_contact_bounces_then_a_slow_retry_docks():
    env = gym.make(ID)
    place(env, gap=0.01, lat=0.0, yaw=0.0, closing=0.3)
    obs, _, term, _, info = env.step(zero_action(env))
    assert not term and not info["docked"] and info["retries"] == 1
    assert info["reward_terms"]["bounce"] == -1.0
    assert -0.15 < info["closing_speed_mps"] < 0.0  # moving away, at ~restitution x impact speed
    assert info["gap_m"] >= -1e-12  # pushed out of the dock
    for _ in range(600):
        obs, _, term, _, info = env.step(pd(obs, spec_of(env)))
        if term:
            break
    assert info["docked"] and info["retries"] == 1


def test_magnet_pull_points_to_the_face_centre():
    d = DockingParams()
    P = d.pack(_L0, 0.1565)
    fn, ft = task.magnet_pull(0.02, 0.01, P)
    assert fn < 0 and ft < 0  # toward the face (-n) and toward its centre (-t)
    assert task.magnet_pull(0.02, -0.01, P)[1] == -ft  # centring, both ways
    assert task.magnet_pull(0.02, 0.0, P)[1] == 0.0
    assert task.magnet_pull(0.07, 0.0, P) == (0.0, 0.0)  # beyond the attraction range
    f3 = task.magnet_pull(0.03, 0.0, P)[0]
    f4 = task.magnet_pull(0.04, 0.0, P)[0]
    assert f3 == pytest.approx(-340.0 / (1 + 6.0**2)) and abs(f4) < abs(f3)
    assert task.magnet_pull(0.0, 0.0, P)[0] == -d.pull_cap_n  # capped at contact
    both = DockingParams(dock_magnet=True).pack(_L0, 0.1565)
    assert task.magnet_pull(0.03, 0.0, both)[0] == pytest.approx(570 / 340 * f3)
    # in the env: the boat faces the dock at +x, so the pull is body +x, and it docks the boat
    env = gym.make(ID)
    info = place(env, gap=0.055, lat=0.0, yaw=0.0, closing=0.0)
    tau, c0 = np.zeros((3, 1)), np.zeros(1)
    act = zero_action(env)[None]
    q, l = info["q"][:, None], np.array([info["expansion_m"]])
    attitude = np.array([[info["roll_rad"], info["pitch_rad"]]])
    docked = np.array([info["docked"]])
    P = spec_of(env).geometry["docking"].pack(_L0, 0.1565)  # the env's dock, packed as above
    assert task.magnet_wrench(q, l, attitude, act, 4, docked, P, tau, c0)  # the env's state
    assert tau[0, 0] > 0 and tau[1, 0] == pytest.approx(0.0, abs=1e-9)
    for _ in range(30):
        _, _, term, _, info = env.step(zero_action(env))
        if term:
            break
    assert info["docked"]
    place(env, gap=0.055, lat=0.0, yaw=0.0, closing=0.0)
    for _ in range(30):
        info = env.step(zero_action(env, magnet=False))[4]
    assert info["gap_m"] == pytest.approx(0.055)  # magnet off: nothing moves it


def test_reward_terms_sum_to_reward():
    env = gym.make(ID)
    obs, _ = env.reset(seed=2)
    spec = spec_of(env)
    seen = set()
    rng = np.random.default_rng(1)
    for k in range(3000):
        act = pd(obs, spec, push_m=0.05 if k < 400 else 0.0, magnet=k >= 400)
        if k < 100:
            act = rng.uniform(-1, 1, 5)
        obs, reward, term, _, info = env.step(act)
        assert set(info["reward_terms"]) == set(DOCKING_TERMS)
        assert sum(info["reward_terms"].values()) == pytest.approx(reward, abs=1e-12)
        seen |= {k for k, v in info["reward_terms"].items() if v != 0}
        if term:
            break
    assert info["docked"] and info["retries"] >= 1
    assert seen == set(DOCKING_TERMS) - {"wall"}


def test_info_keys_and_units():
    env = gym.make(ID)
    _, info = env.reset(seed=0)
    _, _, _, _, info = env.step(np.array([0.0, 1.0, 0.0, -1.0, 1.0]))
    spec = spec_of(env)
    assert info["q"].shape == (6,)
    np.testing.assert_allclose(info["thrust_n"], [0.0, spec.f_pos[1], 0.0, -spec.f_neg[3]])
    assert info["expansion_m"] == 0.0 and info["time_s"] == pytest.approx(0.1)
    assert info["magnet_on"] is True and info["docked"] is False and info["phase"] == 0
    assert info["retries"] == 0 and info["roll_rad"] == 0.0  # no sway thrust: no heel
    surge = spec.f_pos[1] - spec.f_neg[3]  # surge thrust below the hulls lifts the bow
    assert np.sign(info["pitch_rad"]) == np.sign(surge) and abs(info["pitch_rad"]) < 0.01
    x, y, psi = info["q"][:3]
    bow = np.array([x, y]) + (_L0 + 0.22) * np.array([np.cos(psi), np.sin(psi)])
    assert info["gap_m"] == pytest.approx(2.6 - bow[0])
    assert info["lateral_offset_m"] == pytest.approx(-bow[1])  # t = (0, -1) for a face at -x


def test_wall_ends_the_episode_with_its_penalty():
    env = gym.make(ID)
    env.reset(seed=0)
    for _ in range(400):
        _, _, term, trunc, info = env.step(np.array([1.0, 0.0, 1.0, 0.0, -1.0]))
        if term:
            break
    assert term and not trunc and not info["docked"]
    assert info["reward_terms"]["wall"] == -20.0
    assert np.abs(info["q"][:2]).max() > 3.0 - 0.6


def test_time_limit_truncates():
    assert gym.spec(ID).max_episode_steps == 3000
    env = gym.make(ID, max_episode_steps=5)
    env.reset(seed=0)
    flags = [env.step(np.zeros(5))[3] for _ in range(5)]
    assert flags == [False] * 4 + [True]


@pytest.mark.parametrize(
    ("options", "n", "steps", "max_steps", "policy"),
    [
        ({}, 4, 60, 25, "rand"),
        ({"form": "free", "randomize": 0.3}, 4, 60, 25, "rand"),
        ({"form": "expanded"}, 3, 450, 400, "pd"),  # docks: terminations and autoresets
        ({"fidelity": "realistic", "sea_state": "turbulent", "randomize": 0.2}, 2, 24, 10, "rand"),
    ],
)
def test_vector_env_equals_single_envs_step_for_step(options, n, steps, max_steps, policy):
    act = (lambda obs, venv: pd(obs, spec_of(venv))) if policy == "pd" else None
    infos = assert_vector_equals_singles(
        ID, options, n, steps, max_steps, DockingVectorEnv, ("q", "docked", "retries"), act
    )
    assert policy != "pd" or sum(i["docked"] for i in infos) >= n


def test_sb3_vec_env_adapter_reports_terminal_observation():
    pytest.importorskip("stable_baselines3")
    from transboat_gym.envs.sb3 import make_sb3_vec_env

    venv = make_sb3_vec_env(ID, num_envs=2, max_episode_steps=400)
    venv.seed(0)
    obs = venv.reset()
    single = gym.make(ID, max_episode_steps=400)
    s_obs, _ = single.reset(seed=0)
    np.testing.assert_array_equal(obs[0], s_obs)
    for _ in range(400):
        act = pd(obs, spec_of(single))
        obs, _, done, infos = venv.step(act)
        s_obs, _, term, _, s_info = single.step(act[0])
        if done[0]:
            break
    assert done[0] and term and s_info["docked"] and infos[0]["docked"]
    assert not infos[0]["TimeLimit.truncated"]
    np.testing.assert_array_equal(infos[0]["terminal_observation"], s_obs)
    assert not np.array_equal(obs[0], s_obs)  # obs is the next episode's start


def test_rgb_array_render():
    pytest.importorskip("pygame")
    env = gym.make(ID, render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (600, 600, 3) and frame.dtype == np.uint8
    scene = env.unwrapped.scene()
    assert scene.targets.shape == (3, 3) and len(scene.docks) == 1
    env.close()


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"form": "folded"}, "unknown form 'folded'; valid ones are"),
        ({"sea_state": "stormy"}, "unknown sea_state 'stormy'"),
        ({"fidelity": "exact"}, "unknown fidelity 'exact'; valid ones are"),
        ({"trajectory": "circle"}, "unknown option 'trajectory'; valid ones are"),
        ({"docking": {"dock_x_m": 2.0}}, "docking must be a tasks.docking.DockingParams"),
        ({"reward_weights": 3}, "reward_weights must be a tasks.docking.DockingWeights"),
    ],
)
def test_bad_options_raise(kwargs, match):
    with pytest.raises(ValueError, match=match):
        DockingEnv(**kwargs)


@pytest.mark.parametrize(
    ("field", "value", "match"),
    [
        ("capture_gap_m", -0.01, "docking.capture_gap_m must be finite and >= 0"),
        ("restitution", 1.5, r"docking.restitution must lie in \[0, 1\]"),
        ("dock_magnet", "yes", "docking.dock_magnet must be a bool"),
        ("face_half_height_m", float("nan"), "docking.face_half_height_m must be finite"),
        ("start_margin_m", 5.0, "leaves no room in the pool"),
    ],
)
def test_bad_docking_params_raise(field, value, match):
    with pytest.raises(ValueError, match=match):
        DockingEnv(docking=DockingParams(**{field: value})).reset(seed=0)


def test_bad_actions_raise():
    env, twin = gym.make(ID), gym.make(ID)  # the twin never sees the rejected actions
    for e in (env, twin):
        e.reset(seed=0)
        e.step(np.zeros(5))
    with pytest.raises(ValueError, match="action must be finite"):
        env.step(np.array([0.0, np.nan, 0.0, 0.0, 1.0]))
    with pytest.raises(ValueError, match="action must be finite"):
        env.step(np.array([0.0, 0.0, 0.0, 0.0, np.nan]))
    after, same = env.step(np.zeros(5)), twin.step(np.zeros(5))  # a rejected action changes nothing
    np.testing.assert_array_equal(after[0], same[0])
    np.testing.assert_array_equal(after[4]["q"], same[4]["q"])
    assert after[1:4] == same[1:4] and after[4]["time_s"] == same[4]["time_s"]
    with pytest.raises(ValueError, match=r"action must have shape \(5,\)"):
        env.step(np.zeros(4))
    venv = DockingVectorEnv(num_envs=2)
    venv.reset(seed=0)
    with pytest.raises(ValueError, match=r"action must have shape \(2, 5\)"):
        venv.step(np.zeros(5))


@pytest.mark.parametrize("form", ["contracted", "expanded"])
def test_scripted_pd_docks_in_turbulent_water(form):
    env = gym.make(ID, form=form, sea_state="turbulent")
    pitch = []
    for seed in range(2):
        info, term = run_pd(env, seed)
        assert term and info["docked"] and info["time_s"] < 120.0
        pitch.append(abs(info["pitch_rad"]))
    assert max(pitch) > 0.0  # the waves pitch the boat (and it still docked inside the face)


def test_placing_mid_episode_gives_the_observation_of_that_state():
    env, twin = gym.make(ID), gym.make(ID)
    with pytest.raises(RuntimeError, match=r"call reset\(\) before place_boat"):
        env.unwrapped.place_boat(np.zeros(6))
    env.reset(seed=0)
    q = np.array([1.0, 0.5, 0.3, 0.1, 0.0, 0.0])
    obs, info = env.unwrapped.place_boat(q)
    np.testing.assert_array_equal(info["q"], q)
    obs_r, info_r = twin.reset(seed=0, options={"q0": q})  # the observation of that state
    np.testing.assert_array_equal(obs, obs_r)
    assert info["gap_m"] == info_r["gap_m"] and info["phase"] == info_r["phase"] == 0
    obs, info = env.unwrapped.place_boat(q, [0.01, -0.02])  # roll and pitch too
    assert (info["roll_rad"], info["pitch_rad"]) == (0.01, -0.02)
    assert obs[_OBS["roll"]] == pytest.approx(0.01) and obs[_OBS["pitch"]] == pytest.approx(-0.02)
    with pytest.raises(ValueError, match="q must be 6 finite numbers"):
        env.unwrapped.place_boat([0.0, np.inf, 0.0, 0.0, 0.0, 0.0])
