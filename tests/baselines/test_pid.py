"""The PID baseline: step response, gains, anti-windup, memory, SB3 evaluation and bad input."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import transboat_gym  # noqa: F401 - registers the envs
from baselines import PID, PIDGains, Policy
from baselines.pid import TABLE_III, form_gains, table_gains
from transboat_gym.dynamics.allocation import body_forces
from transboat_gym.envs.spec import boat_specs
from transboat_gym.tasks.references import waypoints
from transboat_gym.tasks.tracking import TRACKING_OBS

ID = "TransBoat/Tracking-v0"


def step_env(form, axis, **kw):
    """A 0.5 m reference step along body ``axis`` at t = 0+: an open path run at 50 m/s holds
    its end point from the first control step on; the boat starts at rest at its start."""
    end = [0.5, 0.0] if axis == 0 else [0.0, 0.5]
    ref = waypoints(np.array([[0.0, 0.0], end]), speed_mps=50.0)
    return gym.make(ID, trajectory=ref, form=form, reset_noise_m=0.0, **kw)


def run(env, policy, steps, seed=0):
    obs, _ = env.reset(seed=seed)
    state, out = None, []
    for _ in range(steps):
        action, state = policy.predict(obs, state)
        obs, _, term, _, info = env.step(action)
        out.append(np.r_[info["position_error_m"], info["q"]])
        assert not term
    return np.array(out), state


@pytest.mark.parametrize("form", ["contracted", "expanded"])
@pytest.mark.parametrize("axis", [0, 1])
def test_step_settles_within_7_s(form, axis):
    # Table III (standard reading) on the paper model: ~20% overshoot, within 2 cm and 0.02 rad
    # of the target by 5-6 s (measured; docs/design/baselines.md), held there.
    env = step_env(form, axis)
    hist, _ = run(env, PID(env), 150)
    err, psi = hist[:, 0], hist[:, 3]
    assert err[:10].max() > 0.3  # the step is there
    assert err[70:].max() < 0.02  # settled from t = 7 s on
    assert np.abs(psi[70:]).max() < 0.02
    assert err[-1] < 2e-3  # and still converging (the integrators remove the rest)


def test_literal_table_reading_leaves_the_yaw_loop_oscillating():
    # The documented reason the default reads K_I, K_D as T_i, T_d: taken literally, K_D is
    # tiny beside M and the 10 Hz yaw loop keeps oscillating (a limit cycle with saturation).
    env = step_env("contracted", 0)
    hist, _ = run(env, PID(env, table_reading="parallel"), 400)
    assert np.abs(hist[300:, 3]).max() > 0.05


def test_gains_follow_table_iii_and_interpolate_in_l():
    kp, ki, kd = (np.array(r) for r in TABLE_III["contracted"])
    g = form_gains("contracted")
    np.testing.assert_allclose(g.kp, kp)
    np.testing.assert_allclose(g.ki, kp / ki)
    np.testing.assert_allclose(g.kd, kp * kd)
    lit = form_gains("expanded", "parallel")
    np.testing.assert_allclose(lit.as_array(), np.array(TABLE_III["expanded"]))
    c, e = form_gains("contracted").as_array(), form_gains("expanded").as_array()
    np.testing.assert_allclose(table_gains(0.0), c)
    np.testing.assert_allclose(table_gains(0.5), e)
    np.testing.assert_allclose(table_gains(0.25), 0.5 * (c + e))
    np.testing.assert_allclose(
        PID(gym.make(ID, form=0.25)).gains_at(np.array([0.25]))[0], table_gains(0.25)
    )


def fake_obs(env, err=(0.0, 0.0), epsi=0.0, nu=(0.0, 0.0, 0.0), l=0.0):
    n_act = env.get_wrapper_attr("boat_spec").n_act
    obs = np.zeros(len(TRACKING_OBS) + n_act)
    obs[0:2] = err
    obs[2], obs[3] = np.sin(epsi), np.cos(epsi)
    obs[4:7] = nu
    obs[13] = l
    return obs


def test_pid_law_allocation_and_normalisation():
    env = gym.make(ID)
    boat = env.get_wrapper_attr("boat_spec")
    pid = PID(env, gains=PIDGains(kp=(10.0, 20.0, 5.0), ki=(0.0, 0.0, 0.0), kd=(3.0, 4.0, 2.0)))
    obs = fake_obs(env, err=(0.3, -0.2), epsi=0.1, nu=(0.1, 0.05, -0.2))
    a, _ = pid.predict(obs)
    f = np.where(a >= 0, a * boat.f_pos, a * boat.f_neg)
    tau = body_forces(f, boat.params.lever_arm(0.0))
    want = [10 * 0.3 + 3 * -0.1, 20 * -0.2 + 4 * -0.05, 5 * 0.1 + 2 * 0.2]
    np.testing.assert_allclose(tau, want, rtol=1e-6)  # float32 actions


@pytest.mark.parametrize("saturation", ["clip", "scale"])
def test_saturation_keeps_thrust_in_limits(saturation):
    env = gym.make(ID)
    boat = env.get_wrapper_attr("boat_spec")
    pid = PID(env, saturation=saturation)
    obs = fake_obs(env, err=(2.0, 1.0), epsi=0.5)
    a, _ = pid.predict(obs)
    assert a.dtype == np.float32 and np.abs(a).max() <= 1.0 and np.abs(a).max() == 1.0
    if saturation == "scale":  # tau keeps its direction
        f = np.where(a >= 0, a * boat.f_pos, a * boat.f_neg)
        tau = body_forces(f, boat.params.lever_arm(0.0))
        k = form_gains("contracted").kp
        want = np.array([k[0] * 2.0, k[1] * 1.0, k[2] * 0.5])
        np.testing.assert_allclose(
            tau / np.linalg.norm(tau), want / np.linalg.norm(want), atol=1e-5
        )


def test_anti_windup_freezes_a_saturated_axis():
    env = gym.make(ID)
    pid = PID(env)
    dt = env.get_wrapper_attr("boat_spec").dt
    _, s = pid.predict(fake_obs(env, err=(2.0, 0.0)))  # X far beyond the thrusters
    assert s[0, 0] == 0.0
    _, s = pid.predict(fake_obs(env, err=(0.01, -0.02), epsi=0.01))  # linear range
    np.testing.assert_allclose(s[0], [0.01 * dt, -0.02 * dt, 0.01 * dt], rtol=1e-6)
    _, s2 = pid.predict(fake_obs(env, err=(-2.0, 0.0)), s)  # saturated the same way: frozen
    assert s2[0, 0] == s[0, 0]
    wound = np.array([[1.0, 0.0, 0.0]])  # ki * 1 m s saturates X forward
    _, s3 = pid.predict(fake_obs(env, err=(-0.01, 0.0)), wound)  # the error unwinds it
    assert s3[0, 0] == pytest.approx(1.0 - 0.01 * dt)


def test_integrator_resets_on_episode_start():
    env = gym.make(ID)
    pid = PID(env)
    obs = fake_obs(env, err=(0.01, 0.01), epsi=0.01)
    wound = np.array([[0.01, -0.005, 0.002]])  # small: no axis saturates
    a_fresh, s_fresh = pid.predict(obs)
    a_reset, s_reset = pid.predict(obs, wound, episode_start=np.array([True]))
    a_keep, s_keep = pid.predict(obs, wound, episode_start=np.array([False]))
    np.testing.assert_array_equal(a_reset, a_fresh)
    np.testing.assert_array_equal(s_reset, s_fresh)
    assert not np.array_equal(a_keep, a_fresh)
    np.testing.assert_allclose(s_keep - s_fresh, wound)
    np.testing.assert_array_equal(wound, [[0.01, -0.005, 0.002]])  # the caller's, unmodified
    # a batch: only the flagged rows reset
    batch = np.repeat(obs[None], 3, axis=0)
    _, s = pid.predict(batch, np.repeat(wound, 3, axis=0), np.array([False, True, False]))
    np.testing.assert_allclose(s[1], s_fresh[0])
    np.testing.assert_allclose(s[[0, 2]], s_keep[[0, 0]])


def test_free_form_holds_the_expansion():
    env = gym.make(ID, form="free")
    pid = PID(env)
    a, _ = pid.predict(fake_obs(env, err=(0.1, 0.0), l=0.2))
    assert a.shape == (5,) and a[4] == pytest.approx(4 * 0.2 - 1)
    a, _ = PID(env, expansion_m=0.5).predict(fake_obs(env, l=0.2))
    assert a[4] == pytest.approx(1.0)


def test_is_a_policy_and_runs_in_evaluate_policy_on_a_single_env():
    evaluation = pytest.importorskip("stable_baselines3.common.evaluation")
    env = gym.make(ID, trajectory="square", max_episode_steps=200)
    pid = PID(env)
    assert isinstance(pid, Policy)
    rewards, lengths = evaluation.evaluate_policy(
        pid, env, n_eval_episodes=2, return_episode_rewards=True, warn=False
    )
    assert lengths == [200, 200]
    assert max(rewards) < 0.0 and min(rewards) > -20.0  # position term ~ -0.003 m per step


def test_vectorised_evaluation_equals_single_envs():
    sb3 = pytest.importorskip("transboat_gym.envs.sb3")
    evaluation = pytest.importorskip("stable_baselines3.common.evaluation")
    n, steps = 4, 60
    venv = sb3.make_sb3_vec_env(ID, num_envs=n, trajectory="hourglass", max_episode_steps=steps)
    venv.seed(11)
    pid = PID(venv)
    rewards, lengths = evaluation.evaluate_policy(
        pid, venv, n_eval_episodes=2 * n, return_episode_rewards=True, warn=False
    )
    assert lengths == [steps] * (2 * n)
    # the first episode of env i, run alone with seed 11 + i
    for i in range(n):
        env = gym.make(ID, trajectory="hourglass", max_episode_steps=steps)
        obs, _ = env.reset(seed=11 + i)
        state, total = None, 0.0
        for _ in range(steps):
            a, state = pid.predict(obs, state)
            obs, r, *_ = env.step(a)
            total += r
        assert any(r == pytest.approx(total, rel=1e-6) for r in rewards)


def test_batch_state_shape_and_native_vector_env():
    venv = gym.make_vec(ID, num_envs=4, vectorization_mode="vector_entry_point")
    pid = PID(venv)
    obs, _ = venv.reset(seed=0)
    a, s = pid.predict(obs)
    assert a.shape == (4, 4) and s.shape == (4, 3)
    obs, *_ = venv.step(a)
    a2, s2 = pid.predict(obs, s, np.zeros(4, bool))
    assert a2.shape == (4, 4) and not np.array_equal(s2, s)


def test_finds_the_envs_behind_wrappers_and_sb3_vec_envs():
    vec_env = pytest.importorskip("stable_baselines3.common.vec_env")
    envs = [gym.make(ID, trajectory="circle") for _ in range(2)]
    dummy = vec_env.VecMonitor(vec_env.DummyVecEnv([lambda e=e: e for e in envs]))
    specs = boat_specs(dummy)
    assert specs == [e.get_wrapper_attr("boat_spec") for e in envs]  # the envs' own objects
    obs = dummy.reset()
    a, s = PID(dummy).predict(obs)
    assert a.shape == (2, 4) and s.shape == (2, 3)
    mixed = vec_env.DummyVecEnv([lambda: gym.make(ID), lambda: gym.make(ID, form="expanded")])
    with pytest.raises(ValueError, match="must share"):
        PID(mixed)


def test_bad_input_is_an_error():
    env = gym.make(ID)
    with pytest.raises(ValueError, match=r"valid ones are: .*feedforward.*gains"):
        PID(env, kp=1.0)
    with pytest.raises(ValueError, match=r"saturation .* valid ones are: clip, scale"):
        PID(env, saturation="soft")
    with pytest.raises(ValueError, match="table_reading"):
        PID(env, table_reading="ziegler")
    with pytest.raises(ValueError, match="gains"):
        PID(env, gains={"kp": 1})
    with pytest.raises(ValueError, match=r"gains\.kp"):
        PIDGains(kp=(1.0, -1.0, 1.0), ki=(0, 0, 0), kd=(0, 0, 0))
    with pytest.raises(ValueError, match="expansion_m"):
        PID(env, expansion_m=0.7)
    with pytest.raises(ValueError, match="TransBoat env"):
        PID(gym.make("CartPole-v1"))
    with pytest.raises(ValueError, match="tracking task"):
        PID(gym.make("TransBoat/Docking-v0"))
    pid = PID(env)
    obs = fake_obs(env)
    with pytest.raises(ValueError, match=r"shape \(18,\) or \(N, 18\)"):
        pid.predict(obs[:-1])
    bad = obs.copy()
    bad[4] = np.nan
    with pytest.raises(ValueError, match="finite"):
        pid.predict(bad)
    with pytest.raises(ValueError, match="state holds 2 envs"):
        pid.predict(obs, np.zeros((2, 3)))
    with pytest.raises(ValueError, match="episode_start"):
        pid.predict(np.repeat(obs[None], 3, 0), None, np.array([True, False]))
