"""The NMPC baseline: model parity, a known optimum, bounds, tracking, memory and bad input."""

from __future__ import annotations

import sys

import gymnasium as gym
import numpy as np
import pytest

ca = pytest.importorskip("casadi")

import transboat_gym  # noqa: E402, F401 - registers the envs
from baselines import NMPC, Policy  # noqa: E402
from baselines.nmpc import PAPER_WEIGHTS, Weights, get_solver, transcribe  # noqa: E402
from baselines.nmpc.model import qdot_function, require_casadi, rk4_function  # noqa: E402
from transboat_gym.dynamics import PAPER_PARAMS, fossen, step  # noqa: E402
from transboat_gym.tasks.references import waypoints  # noqa: E402

ID = "TransBoat/Tracking-v0"
CTRL = {"obs_mode": "controller"}  # the NMPC reads the controller observation


# ---------------------------------------------------------------------------- model
def test_casadi_model_equals_the_dynamics_to_1e_9(rng):
    n = 500
    q = rng.normal(size=(n, 6)) * [2.0, 2.0, 4.0, 1.0, 1.0, 3.0]
    f = rng.uniform(-20.0, 20.0, (n, 4))
    l = rng.uniform(0.0, 0.5, n)
    want = step(q, f, l, 0.1)
    qd = fossen.qdot(q, f, l)
    F, Fd = rk4_function(PAPER_PARAMS, 0.1), qdot_function(PAPER_PARAMS)
    got = np.array(F.map(n)(q.T, f.T, l[None]), dtype=float).T
    got_d = np.array(Fd.map(n)(q.T, f.T, l[None]), dtype=float).T
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-9 * (1 + np.abs(want)).max())
    np.testing.assert_allclose(got_d, qd, rtol=1e-12, atol=1e-12)
    # a randomised boat's parameters as well
    boat = PAPER_PARAMS.randomize(np.random.default_rng(1), 1, 0.3).select(0)
    np.testing.assert_allclose(
        np.array(rk4_function(boat, 0.05)(q[0], f[0], l[0])).ravel(),
        step(q[0], f[0], l[0], 0.05, boat),
        atol=1e-12,
    )


def test_missing_casadi_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "casadi", None)
    with pytest.raises(ImportError, match=r'pip install "transboat-gym\[nmpc\]"'):
        require_casadi()
    with pytest.raises(ImportError, match="nmpc"):
        NMPC(gym.make(ID))


# ---------------------------------------------------------------------------- a known optimum
def surge_lq_optimum(N, dt, Q, QN, H, x_ref, l=0.0):
    """The NMPC's problem restricted to pure surge from rest (psi = v = r = 0, f1 = f3 = 0,
    f2 = f4 = X / 2) is linear-quadratic: ``[x, u]' = A [x, u] + B X``. Its optimum in closed form:
    the RK4 discretisation of a linear system is its 4th-order Taylor map, and the condensed
    cost is quadratic in ``X (N,)``."""
    h = PAPER_PARAMS.hydro(l)
    A = np.array([[0.0, 1.0], [0.0, -float(h.Xu) / float(h.m1)]])
    B = np.array([0.0, 1.0 / float(h.m1)])
    I2 = np.eye(2)
    Ad = I2 + dt * A + dt**2 * A @ A / 2 + dt**3 * A @ A @ A / 6 + dt**4 * A @ A @ A @ A / 24
    Bd = dt * (I2 + dt * A / 2 + dt**2 * A @ A / 6 + dt**3 * A @ A @ A / 24) @ B
    # s_k = S_k X (from rest at the origin)
    S = np.zeros((N + 1, 2, N))
    for k in range(1, N + 1):
        S[k] = Ad @ S[k - 1]
        S[k][:, k - 1] += Bd
    r = np.array([x_ref, 0.0])
    Wq, Wn = np.diag([Q[0], Q[3]]), np.diag([QN[0], QN[3]])
    Hm = np.zeros((N, N))
    g = np.zeros(N)
    for k in range(N + 1):
        W = Wn if k == N else Wq
        Hm += S[k].T @ W @ S[k]
        g += S[k].T @ W @ r
    D = np.eye(N) - np.eye(N, k=-1)  # X_k - X_{k-1}, X_{-1} = 0
    Hm += 0.5 * H[1] * D.T @ D  # H (dX/2)^2 on each of the two surge thrusters
    return np.linalg.solve(Hm, g)


@pytest.mark.parametrize("kind", ["sqp-qrqp", "ipopt"])
def test_reaches_the_closed_form_optimum_in_the_lq_limit(kind):
    N, dt, x_ref = 15, 0.1, 1e-3  # a 1 mm step: every bound inactive
    solver = get_solver(PAPER_PARAMS, N, dt, PAPER_WEIGHTS, kind, 10, None, 1e-10)
    tr = solver.tr
    ref = np.zeros((N + 1, 6))
    ref[:, 0] = x_ref
    lbw, ubw = tr.bounds(
        np.zeros(6), np.full(6, -10.0), np.full(6, 10.0), np.full(4, -19.0), np.full(4, 19.0)
    )
    p = tr.parameters(ref, np.zeros(4), 0.0)
    sol = solver.solve(p, lbw, ubw, np.zeros(tr.nw))
    assert sol.success
    q, u = tr.unpack(sol.w)
    want = surge_lq_optimum(N, dt, PAPER_WEIGHTS.Q, PAPER_WEIGHTS.Q_N, PAPER_WEIGHTS.H, x_ref)
    assert np.abs(want).max() < 5.0  # the bounds are far
    np.testing.assert_allclose(u[:, 1] + u[:, 3], want, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(u[:, 1], u[:, 3], atol=1e-9)
    np.testing.assert_allclose(u[:, [0, 2]], 0.0, atol=1e-9)
    np.testing.assert_allclose(q[:, [1, 2, 4, 5]], 0.0, atol=1e-12)


def test_sqp_and_ipopt_agree_on_a_nonlinear_problem():
    N = 20
    tr = transcribe(PAPER_PARAMS, N, 0.1)
    q0 = np.array([0.3, -0.2, 2.0, 0.2, -0.1, 0.5])
    ref = np.zeros((N + 1, 6))
    ref[:, 0] = 0.1 * np.arange(N + 1) * 0.1
    ref[:, 3] = 0.1
    inf, f_max = np.full(6, np.inf), np.full(4, 16.0)
    lbw, ubw = tr.bounds(q0, -inf, inf, -f_max, f_max)
    p = tr.parameters(ref, np.zeros(4), 0.2)
    w0 = tr.pack(np.repeat(q0[None], N + 1, 0), np.zeros((N, 4)))
    a = get_solver(PAPER_PARAMS, N, 0.1, kind="sqp-qrqp", max_iter=50, fallback=None)
    b = get_solver(PAPER_PARAMS, N, 0.1, kind="ipopt", fallback=None, tol=1e-10)
    sa, sb = a.solve(p, lbw, ubw, w0), b.solve(p, lbw, ubw, w0)
    assert sa.success and sb.success
    assert sa.cost == pytest.approx(sb.cost, rel=1e-6)
    np.testing.assert_allclose(tr.unpack(sa.w)[1][0], tr.unpack(sb.w)[1][0], atol=1e-3)


# ---------------------------------------------------------------------------- closed loop
def run(env, policy, steps, seed=0):
    obs, _ = env.reset(seed=seed)
    state, err, qs, forces, plans = None, [], [], [], []
    for _ in range(steps):
        action, state = policy.predict(obs, state)
        sol = policy.last_solutions[0]
        if sol is not None:
            plans.append(sol.w)
        obs, _, term, _, info = env.step(action)
        err.append(info["position_error_m"])
        qs.append(info["q"])
        forces.append(info["thrust_n"])
        assert not term
    return np.array(err), np.array(qs), np.array(forces), plans


@pytest.mark.parametrize("form", ["contracted", "expanded"])
def test_tracks_the_square_below_1_cm_mae(form):
    # One lap (12 m at 0.15 m/s = 80 s) of the paper model, from a start 0.25 m off; the MAE of
    # the env's position error is taken over t in [10, 80] s, after the initial transient.
    env = gym.make(ID, trajectory="square", form=form, **CTRL)
    err, *_ = run(env, NMPC(env), 800)
    assert err[99:].mean() < 0.01
    assert err[99:].mean() < 1e-3  # measured: 0.12-0.14 mm; the corners give the 8 mm peaks
    assert err[99:].max() < 0.02


def test_regulates_to_a_fixed_point_and_stops():
    ref = waypoints(np.array([[0.0, 0.0], [0.6, -0.4]]), speed_mps=50.0, heading_rad=0.3)
    env = gym.make(ID, trajectory=ref, reset_noise_m=0.0, **CTRL)
    pol = NMPC(env, stop_tolerance=(0.005, 0.01))
    err, q, f, _ = run(env, pol, 150)
    assert err[100:].max() < 0.005
    np.testing.assert_allclose(q[-1, 2], 0.3, atol=0.01)
    assert np.abs(q[-1, 3:]).max() < 0.01
    assert pol.last_solutions == [None]  # the stopping rule: the thrusters are off
    np.testing.assert_array_equal(f[-1], 0.0)


def test_respects_every_bound():
    # A reference past the wall: the state bound (pool less 5 cm) holds the boat; the thrusters
    # saturate on the way.
    ref = waypoints(np.array([[1.5, 0.0], [2.9, 0.0]]), speed_mps=1.0)
    env = gym.make(ID, trajectory=ref, reset_noise_m=0.0, **CTRL)
    boat = env.get_wrapper_attr("boat_spec")
    pol = NMPC(env)
    _, q, f, plans = run(env, pol, 25)
    reach = 3.0 - 0.6 - 0.05
    assert q[:, 0].max() <= reach + 1e-6
    assert q[-1, 0] == pytest.approx(reach, abs=1e-3)
    assert (f >= -boat.f_neg - 1e-12).all() and (f <= boat.f_pos + 1e-12).all()
    assert np.isclose(f, boat.f_pos).any() or np.isclose(f, -boat.f_neg).any()  # active
    tr = pol.tr
    for w in plans:
        qp, up = tr.unpack(w)
        assert (np.abs(qp[1:, :2]) <= reach + 1e-6).all()
        assert (up >= -boat.f_neg - 1e-6).all() and (up <= boat.f_pos + 1e-6).all()


# ---------------------------------------------------------------------------- SB3 and memory
def test_runs_in_evaluate_policy_single_and_vectorised():
    evaluation = pytest.importorskip("stable_baselines3.common.evaluation")
    sb3 = pytest.importorskip("transboat_gym.envs.sb3")
    steps = 30
    env = gym.make(ID, trajectory="circle", form="expanded", max_episode_steps=steps, **CTRL)
    pol = NMPC(env)
    assert isinstance(pol, Policy)
    _, n1 = evaluation.evaluate_policy(
        pol, env, n_eval_episodes=2, return_episode_rewards=True, warn=False
    )
    assert n1 == [steps, steps]
    venv = sb3.make_sb3_vec_env(
        ID, num_envs=4, trajectory="circle", max_episode_steps=steps, **CTRL
    )
    venv.seed(5)
    vpol = NMPC(venv)
    rv, nv = evaluation.evaluate_policy(
        vpol, venv, n_eval_episodes=8, return_episode_rewards=True, warn=False
    )
    assert nv == [steps] * 8
    for i in range(4):  # env i's first episode, alone with seed 5 + i
        single = gym.make(ID, trajectory="circle", max_episode_steps=steps, **CTRL)
        spol = NMPC(single)
        obs, _ = single.reset(seed=5 + i)
        state, total = None, 0.0
        for _ in range(steps):
            a, state = spol.predict(obs, state)
            obs, r, *_ = single.step(a)
            total += r
        assert any(r == pytest.approx(total, rel=1e-5) for r in rv)


def test_warm_start_resets_on_episode_start():
    venv = gym.make_vec(ID, num_envs=3, vectorization_mode="vector_entry_point", **CTRL)
    pol = NMPC(venv)
    obs, _ = venv.reset(seed=0)
    a, s = pol.predict(obs)
    assert a.shape == (3, 4) and s.warm.all() and s.w.shape == (3, pol.tr.nw)
    assert get_solver(PAPER_PARAMS) is pol.solver  # built once, shared
    assert NMPC(venv).solver is pol.solver
    obs, *_ = venv.step(a)
    _, s2 = pol.predict(obs, s, np.array([False, True, False]))
    assert s2.warm.all()
    cold = pol.reset_state(s, np.array([False, True, False]))
    assert cold.warm.tolist() == [True, False, True] and s.warm.all()  # not modified in place
    # a cold start gives the same action as a fresh controller
    a_cold, _ = pol.predict(obs, s, np.array([True, True, True]))
    a_new, _ = NMPC(venv).predict(obs)
    np.testing.assert_allclose(a_cold, a_new, atol=1e-6)


# ---------------------------------------------------------------------------- bad input
def test_bad_input_is_an_error():
    with pytest.raises(ValueError, match="obs_mode='controller'"):
        NMPC(gym.make(ID))  # the task observation alone has no state nor reference
    with pytest.raises(ValueError, match="reference_steps >= 30"):
        NMPC(gym.make(ID, obs_mode="controller", reference_steps=20), horizon=30)
    with pytest.raises(ValueError, match="whole number of the env's control steps"):
        NMPC(gym.make(ID, **CTRL), dt=0.15)
    env = gym.make(ID, **CTRL)
    with pytest.raises(ValueError, match=r"valid ones are: .*horizon"):
        NMPC(env, horizn=10)
    with pytest.raises(ValueError, match="sqp-qrqp"):
        NMPC(env, solver="snopt")
    with pytest.raises(ValueError, match="horizon"):
        NMPC(env, horizon=0)
    with pytest.raises(ValueError, match=r"weights\.Q"):
        NMPC(env, weights={"Q": (1.0, 2.0)})
    with pytest.raises(ValueError, match="on_failure"):
        NMPC(env, on_failure="ignore")
    with pytest.raises(ValueError, match="stop_tolerance"):
        NMPC(env, stop_tolerance=0.1)
    with pytest.raises(ValueError, match="TransBoat env"):
        NMPC(gym.make("CartPole-v1"))
    with pytest.raises(ValueError, match="H must be positive"):
        Weights(H=(0.0, 0.01, 0.01, 0.01))
    pol = NMPC(env)
    obs, _ = env.reset(seed=0)
    bad = {**obs, "task": obs["task"].copy()}
    bad["task"][5] = np.nan
    with pytest.raises(ValueError, match=r"observation\['task'\] must be finite"):
        pol.predict(bad)
    bad = {**obs, "q": np.r_[obs["q"][:5], np.inf]}
    with pytest.raises(ValueError, match=r"observation\['q'\] must be finite"):
        pol.predict(bad)
    with pytest.raises(ValueError, match="shape"):
        pol.predict({**obs, "task": obs["task"][:10]})
    with pytest.raises(ValueError, match="lacks 'reference'"):
        pol.predict({k: v for k, v in obs.items() if k != "reference"})
    with pytest.raises(ValueError, match="obs_mode='controller'"):
        pol.predict(obs["task"])  # the task observation alone
    stale = {**obs, "task": obs["task"].copy()}
    stale["task"][4] += 0.5  # a velocity the measured state does not have
    with pytest.raises(ValueError, match="do not match its measured state"):
        pol.predict(stale)
    with pytest.raises(ValueError, match=r"holds 2 rows but observation\['task'\] 1"):
        pol.predict({**obs, "task": np.repeat(obs["task"][None], 1, 0),
                     "q": np.repeat(obs["q"][None], 2, 0)})  # fmt: skip


def test_an_infeasible_problem_raises_or_is_applied_and_counted():
    env = gym.make(ID, reset_noise_m=0.0, **CTRL)
    obs, _ = env.reset(seed=0)
    q_max = [-2.0, np.inf, np.inf, np.inf, np.inf, np.inf]  # the boat is at x = -1.5 m, at rest
    with pytest.raises(RuntimeError, match="infeasible"):
        NMPC(env, q_max=q_max).predict(obs)
    pol = NMPC(env, q_max=q_max, on_failure="apply", fallback=None)
    a, _ = pol.predict(obs)
    assert pol.failures == 1 and not pol.last_solutions[0].success
    assert np.abs(a).max() <= 1.0
