"""TransBoat/Tracking-v0: API checkers, seeding, vector parity, reward terms and bad input."""

from __future__ import annotations

import importlib.util

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import transboat_gym
from transboat_gym.envs.tracking import TrackingEnv, TrackingVectorEnv
from transboat_gym.tasks.tracking import TRACKING_TERMS, terms_by_name

from .parity import assert_vector_equals_singles

ID = "TransBoat/Tracking-v0"
OPTION_SETS = [
    {},
    {"fidelity": "realistic", "sea_state": "turbulent"},
    {"trajectory": "circle", "form": "expanded"},
    {"trajectory": "hourglass", "form": 0.25},
    {"trajectory": "random", "form": "free"},
    {"trajectory": np.array([[0.0, 0.0], [1.0, 0.5], [1.5, -0.5]]), "randomize": 0.2},
]


HAVE_PYGAME = importlib.util.find_spec("pygame") is not None


@pytest.mark.parametrize("options", OPTION_SETS)
def test_gymnasium_check_env(options):
    check_env(gym.make(ID, **options).unwrapped, skip_render_check=not HAVE_PYGAME)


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
    acts = np.random.default_rng(0).uniform(-1, 1, (200, 5))
    a = rollout(gym.make(ID, trajectory="random", form="free"), 7, 200, acts)
    b = rollout(gym.make(ID, trajectory="random", form="free"), 7, 200, acts)
    c = rollout(gym.make(ID, trajectory="random", form="free"), 8, 200, acts)
    np.testing.assert_array_equal(a, b)
    assert a.shape != c.shape or not np.array_equal(a, c)


def test_reward_terms_sum_to_reward():
    env = gym.make(ID, trajectory="hourglass")
    env.reset(seed=0)
    rng = np.random.default_rng(1)
    for _ in range(100):
        _, reward, term, _, info = env.step(rng.uniform(-1, 1, 4))
        assert set(info["reward_terms"]) == set(TRACKING_TERMS)
        assert sum(info["reward_terms"].values()) == pytest.approx(reward, abs=1e-12)
        if term:
            break


def test_terms_by_name_follows_tracking_terms():
    row = [float(k) for k in range(len(TRACKING_TERMS))]
    terms = terms_by_name(row)
    assert tuple(terms) == TRACKING_TERMS
    assert list(terms.values()) == row


def test_info_holds_python_numbers_and_fresh_copies():
    env = gym.make(ID)
    env.reset(seed=0)
    _, reward, term, _, info = env.step(np.array([0.3, 1.0, 0.0, -1.0], np.float32))
    assert type(reward) is float and type(term) is bool
    for key in ("expansion_m", "time_s", "roll_rad", "pitch_rad", "position_error_m"):
        assert type(info[key]) is float, key
    assert all(type(v) is float for v in info["reward_terms"].values())
    q, thrust = info["q"].copy(), info["thrust_n"].copy()
    _, _, _, _, later = env.step(np.ones(4))
    np.testing.assert_array_equal(info["q"], q)  # the caller's to keep: not the core's arrays
    np.testing.assert_array_equal(info["thrust_n"], thrust)
    assert not np.shares_memory(info["q"], later["q"])
    assert not np.array_equal(later["q"], q)


@pytest.mark.parametrize("form", ["contracted", "free"])
def test_float32_and_float64_actions_step_alike(form):
    n_act = 5 if form == "free" else 4
    acts = np.random.default_rng(2).uniform(-1.3, 1.3, (30, n_act))
    out = []
    for dtype in (np.float32, np.float64):
        env = gym.make(ID, form=form)
        env.reset(seed=4)
        steps = [env.step(a.astype(np.float32).astype(dtype)) for a in acts]
        out.append([(o, r, info["q"], info["thrust_n"]) for o, r, _, _, info in steps])
    for x, y in zip(*out, strict=True):
        for u, v in zip(x, y, strict=True):
            np.testing.assert_array_equal(u, v)


def test_info_keys_and_units():
    env = gym.make(ID)
    _, info = env.reset(seed=0)
    _, _, _, _, info = env.step(np.array([0.0, 1.0, 0.0, -1.0]))
    assert info["q"].shape == (6,)
    spec = env.get_wrapper_attr("boat_spec")
    np.testing.assert_allclose(info["thrust_n"], [0.0, spec.f_pos[1], 0.0, -spec.f_neg[3]])
    assert info["expansion_m"] == 0.0
    ref = spec.geometry["reference"].position(info["time_s"])
    assert info["position_error_m"] == pytest.approx(np.hypot(*(ref - info["q"][:2])))


def test_zero_thrust_boat_stays_still_in_calm_water():
    env = gym.make(ID, reset_noise_m=0.0)
    _, info0 = env.reset(seed=3)
    for _ in range(100):
        _, _, _, _, info = env.step(np.zeros(4))
    np.testing.assert_array_equal(info["q"], info0["q"])


def test_full_surge_reaches_the_paper_models_speed():
    env = gym.make(ID, trajectory="circle", reset_noise_m=0.0)
    env.reset(seed=0, options={"q0": [-2.0, 0.0, 0.0, 0.0, 0.0, 0.0]})  # room along +x
    f_pos = env.get_wrapper_attr("boat_spec").f_pos
    a4 = 0.3 * f_pos[1] / f_pos[3]  # thrusters 2 and 4 differ: equal forces, no yaw
    for _ in range(40):
        _, _, term, _, info = env.step(np.array([0.0, 0.3, 0.0, a4]))
    F = 0.6 * f_pos[1]
    m1, Xu = 22.82839307, 19.79519544  # Table II at l = 0: u(t) = F/Xu (1 - exp(-t Xu/m1))
    assert info["q"][3] == pytest.approx(F / Xu * (1 - np.exp(-4.0 * Xu / m1)), rel=1e-6)
    assert not term


def test_wall_ends_the_episode_with_its_penalty():
    env = gym.make(ID, trajectory="circle")
    env.reset(seed=0)
    for _ in range(400):
        _, _reward, term, trunc, info = env.step(np.array([1.0, 1.0, 1.0, 1.0]))
        if term:
            break
    assert term and not trunc
    assert info["reward_terms"]["wall"] == -10.0
    assert np.abs(info["q"][:2]).max() > 3.0 - 0.6


def test_time_limit_truncates():
    env = gym.make(ID, max_episode_steps=5, reset_noise_m=0.0)
    env.reset(seed=0)
    flags = [env.step(np.zeros(4))[3] for _ in range(5)]
    assert flags == [False] * 4 + [True]


def test_free_form_expands_at_the_servo_rate():
    env = gym.make(ID, form="free")
    env.reset(seed=0)
    ls = [env.step(np.array([0, 0, 0, 0, 1.0]))[4]["expansion_m"] for _ in range(8)]
    np.testing.assert_allclose(ls[:5], 0.01 * np.arange(1, 6))  # 0.1 m/s x 0.1 s
    assert ls[-1] == pytest.approx(0.08)


@pytest.mark.parametrize(
    ("options", "n", "steps", "max_steps"),
    [
        ({}, 4, 60, 25),
        ({"trajectory": "random", "form": "free", "randomize": 0.3}, 4, 60, 25),
        ({"fidelity": "realistic", "sea_state": "turbulent", "randomize": 0.2}, 2, 24, 10),
    ],
)
def test_vector_env_equals_single_envs_step_for_step(options, n, steps, max_steps):
    assert_vector_equals_singles(ID, options, n, steps, max_steps, TrackingVectorEnv)


def test_sb3_vec_env_adapter_reports_terminal_observation():
    pytest.importorskip("stable_baselines3")
    from transboat_gym.envs.sb3 import make_sb3_vec_env

    venv = make_sb3_vec_env(ID, num_envs=3, max_episode_steps=10)
    venv.seed(0)
    venv.reset()
    act = np.random.default_rng(0).uniform(-1, 1, (10, 3, 4))
    for k in range(10):
        obs, reward, done, infos = venv.step(act[k])
    assert done.all() and all(i["TimeLimit.truncated"] for i in infos)
    assert reward.dtype == np.float32
    for i in range(3):  # the terminal observation is the single env's last one; obs is a new start
        single = gym.make(ID)
        first, _ = single.reset(seed=i)
        for k in range(10):
            last = single.step(act[k, i])[0]
        np.testing.assert_array_equal(infos[i]["terminal_observation"], last)
        assert not np.array_equal(obs[i], first)


def test_record_video_writes_a_clip(tmp_path):
    pytest.importorskip("pygame")
    pytest.importorskip("moviepy")
    env = gym.wrappers.RecordVideo(
        gym.make(ID, render_mode="rgb_array", sea_state="turbulent"),
        str(tmp_path),
        episode_trigger=lambda e: True,
        disable_logger=True,
    )
    env.reset(seed=0)
    for _ in range(15):
        env.step(np.zeros(4))
    env.close()
    clips = list(tmp_path.glob("*.mp4"))
    assert clips and clips[0].stat().st_size > 1000


def test_rgb_array_render():
    pytest.importorskip("pygame")
    env = gym.make(ID, render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (600, 600, 3) and frame.dtype == np.uint8
    env.close()


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"trajectory": "zigzag"}, "unknown trajectory 'zigzag'; valid ones are"),
        ({"form": "folded"}, "unknown form 'folded'; valid ones are"),
        ({"form": 0.7}, r"form as an expansion must lie in \[0.0, 0.5\] m"),
        ({"sea_state": "stormy"}, "unknown sea_state 'stormy'"),
        ({"fidelity": "exact"}, "unknown fidelity 'exact'; valid ones are"),
        ({"dt": -0.1}, "dt must be a positive number"),
        ({"colour": "red"}, "unknown option 'colour'; valid ones are"),
        ({"randomize": 1.5}, r"randomize must be a relative scale, a number in \[0, 0.5\]"),
    ],
)
def test_bad_options_raise(kwargs, match):
    with pytest.raises(ValueError, match=match):
        TrackingEnv(**kwargs)


def test_bad_actions_raise():
    env, twin = gym.make(ID), gym.make(ID)  # the twin never sees the rejected action
    for e in (env, twin):
        e.reset(seed=0)
        e.step(np.zeros(4))
    with pytest.raises(ValueError, match="action must be finite"):
        env.step(np.array([0.0, np.nan, 0.0, 0.0]))
    after, same = env.step(np.zeros(4)), twin.step(np.zeros(4))  # a rejected action changes nothing
    np.testing.assert_array_equal(after[0], same[0])
    np.testing.assert_array_equal(after[4]["q"], same[4]["q"])
    assert after[1:4] == same[1:4] and after[4]["time_s"] == same[4]["time_s"]
    with pytest.raises(ValueError, match=r"action must have shape \(4,\)"):
        env.step(np.zeros(5))
    venv = TrackingVectorEnv(num_envs=2)
    venv.reset(seed=0)
    with pytest.raises(ValueError, match=r"action must have shape \(2, 4\)"):
        venv.step(np.zeros(4))
    with pytest.raises(ValueError, match="unknown autoreset_mode"):
        TrackingVectorEnv(num_envs=2, autoreset_mode="sometimes")


def test_servo_kernel_equals_the_mechanism_rate_limit():
    from transboat_gym.dynamics import mechanism
    from transboat_gym.envs.actions import servo_expansion

    rng = np.random.default_rng(0)
    a = rng.uniform(-1, 1, (500, 5))
    l = rng.uniform(0, 0.5, 500)
    expected = mechanism.rate_limit(l, 0.25 * (a[:, 4] + 1), 0.1)
    mid = np.zeros(500)
    got = l.copy()
    servo_expansion(0.25 * (a[:, 4] + 1), got, mechanism.DEFAULT_EXPANSION_RATE_M_S * 0.1, mid)
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-15)
    np.testing.assert_allclose(mid, 0.5 * (l + expected), atol=1e-15)


def test_zero_thrust_boat_drifts_only_with_the_waves():
    calm = gym.make(ID, reset_noise_m=0.0)
    rough = gym.make(ID, reset_noise_m=0.0, sea_state="turbulent")
    _, c0 = calm.reset(seed=4)
    _, r0 = rough.reset(seed=4)
    for _ in range(150):
        _, _, _, _, c = calm.step(np.zeros(4))
        _, _, _term, _, r = rough.step(np.zeros(4))
    np.testing.assert_array_equal(c["q"], c0["q"])
    drift = r["q"][:2] - r0["q"][:2]
    assert np.linalg.norm(drift) > 1e-3  # the waves move it
    direction = transboat_gym.dynamics.waves.POOL_TURBULENT.direction_rad
    assert drift @ [np.cos(direction), np.sin(direction)] > 0  # mean drift runs with the waves


def test_realistic_fidelity_observes_through_the_sensor():
    env = gym.make(ID, fidelity="realistic", reset_noise_m=0.0)
    env.reset(seed=0)
    obs, _, _, _, info = env.step(np.zeros(4))
    true_u = info["q"][3]
    assert obs[4] != np.float32(true_u)  # measured surge speed carries the sensor's noise
    assert abs(obs[4] - true_u) < 0.1


def test_reward_weights_from_a_mapping_as_a_config_writes_them():
    env = gym.make(ID, reward_weights={"effort": 0.0, "smoothness": 0.0})
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.ones(4, dtype=np.float32))
    assert info["reward_terms"]["effort"] == 0.0 and info["reward_terms"]["smoothness"] == 0.0
    with pytest.raises(ValueError, match=r"unknown reward_weights key 'speed'.*position"):
        gym.make(ID, reward_weights={"speed": 1.0})
    with pytest.raises(ValueError, match="reward_weights must be"):
        gym.make(ID, reward_weights=[1.0])
