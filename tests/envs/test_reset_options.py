"""The reset options ``q0`` and ``expansion_m``: the boats start exactly there, after the
episode's own draws, with the task's outputs of that start. Through the public API only; what
the batch itself holds (its parameter draws, its one backend) is ``test_boat_batch.py``'s."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import transboat_gym  # noqa: F401  (registers the ids)

CASES = [
    ("TransBoat/Tracking-v0", {"trajectory": "random", "form": "free"}),
    ("TransBoat/Tracking-v0", {"fidelity": "realistic", "sea_state": "turbulent"}),
    ("TransBoat/Docking-v0", {}),
    ("TransBoat/Docking-v0", {"form": "free", "sea_state": "turbulent", "randomize": 0.2}),
    ("TransBoat/Bridge-v0", {"form": "free"}),
]


def _actions(env, k, seed=0):
    rng = np.random.default_rng(seed)
    return rng.uniform(-1, 1, (k, *env.action_space.shape)).astype(np.float32)


@pytest.mark.parametrize(("env_id", "options"), CASES)
def test_the_drawn_start_given_back_is_the_plain_reset(env_id, options):
    """``q0`` equal to the start a plain reset draws gives that reset, step for step: the
    options change no draw and the outputs are those of the start."""
    plain, placed = gym.make(env_id, **options), gym.make(env_id, **options)
    o1, i1 = plain.reset(seed=5)
    o2, i2 = placed.reset(seed=5, options={"q0": i1["q"], "expansion_m": i1["expansion_m"]})
    np.testing.assert_array_equal(o1, o2)
    np.testing.assert_array_equal(i1["q"], i2["q"])
    for a in _actions(plain, 30):
        s1, s2 = plain.step(a), placed.step(a)
        np.testing.assert_array_equal(s1[0], s2[0])
        assert s1[1:4] == s2[1:4]
        if s1[2] or s1[3]:
            break


@pytest.mark.parametrize(("env_id", "options"), CASES)
def test_q0_places_the_boat_exactly_and_keeps_the_draws(env_id, options):
    plain, placed = gym.make(env_id, **options), gym.make(env_id, **options)
    _, i1 = plain.reset(seed=3)
    q0 = np.array([0.3, -0.4, 0.7, 0.05, -0.02, 0.1])
    l0 = 0.2 if options.get("form") == "free" else i1["expansion_m"]
    obs, info = placed.reset(seed=3, options={"q0": q0, "expansion_m": l0})
    np.testing.assert_array_equal(info["q"], q0)
    assert info["expansion_m"] == l0 and info["time_s"] == 0.0
    assert placed.observation_space.contains(obs)
    # (the same parameter draws: test_boat_batch.py, on the batch's coefficients)
    s1, s2 = plain.unwrapped.scene(), placed.unwrapped.scene()
    w1, w2 = s1.wave_elevation, s2.wave_elevation
    assert (w1 is None) == (w2 is None)
    if w1 is not None:  # the same wave realisation: the same sea over the pool
        x, y = np.meshgrid(np.linspace(-3.0, 3.0, 13), np.linspace(-3.0, 3.0, 11))
        assert np.ptp(w1(x, y)) > 0.0
        np.testing.assert_array_equal(w1(x, y), w2(x, y))
    if env_id == "TransBoat/Docking-v0":
        np.testing.assert_array_equal(s2.targets[0], q0[:3])  # R0 is the given start
    for e in (plain, placed):
        e.step(np.zeros(e.action_space.shape, np.float32))
    # the next episode draws as without the options
    o1, i1 = plain.reset()
    o2, i2 = placed.reset()
    np.testing.assert_array_equal(o1, o2)
    np.testing.assert_array_equal(i1["q"], i2["q"])


def test_vector_env_q0_equals_single_envs_with_their_rows():
    n = 3
    q0 = np.array([[0.1 * i, -0.2, 0.3 * i, 0.0, 0.01 * i, 0.0] for i in range(n)])
    l0 = np.array([0.0, 0.25, 0.5])
    venv = gym.make_vec(
        "TransBoat/Docking-v0", num_envs=n, vectorization_mode="vector_entry_point",
        form="free", sea_state="turbulent",
    )  # fmt: skip
    obs, infos = venv.reset(seed=10, options={"q0": q0, "expansion_m": l0})
    np.testing.assert_array_equal(infos["q"], q0)
    np.testing.assert_array_equal(infos["expansion_m"], l0)
    rng = np.random.default_rng(1)
    singles = [gym.make("TransBoat/Docking-v0", form="free", sea_state="turbulent")
               for _ in range(n)]  # fmt: skip
    single_obs = [
        e.reset(seed=10 + i, options={"q0": q0[i], "expansion_m": l0[i]})[0]
        for i, e in enumerate(singles)
    ]
    np.testing.assert_array_equal(obs, np.stack(single_obs))
    for _ in range(20):
        a = rng.uniform(-1, 1, (n, 6)).astype(np.float32)
        obs = venv.step(a)[0]
        np.testing.assert_array_equal(
            obs, np.stack([e.step(a[i])[0] for i, e in enumerate(singles)])
        )
    venv.close()


def test_bad_reset_options_raise_listing_the_valid_ones():
    env = gym.make("TransBoat/Tracking-v0")
    with pytest.raises(ValueError, match=r"unknown reset option 'start'.*expansion_m, q0"):
        env.reset(options={"start": [0, 0, 0]})
    with pytest.raises(ValueError, match=r"q0 must be \(6,\) finite"):
        env.reset(options={"q0": [0.0, 0.0, 0.0]})
    with pytest.raises(ValueError, match=r"q0 must be \(6,\) finite"):
        env.reset(options={"q0": [0.0, 0.0, np.nan, 0.0, 0.0, 0.0]})
    with pytest.raises(ValueError, match=r"expansion_m must be 0.0 m \(the form's\)"):
        env.reset(options={"expansion_m": 0.3})  # the contracted form's expansion is fixed
    free = gym.make("TransBoat/Tracking-v0", form="free")
    with pytest.raises(ValueError, match=r"expansion_m must be in \[0.0, 0.5\] m"):
        free.reset(options={"expansion_m": 0.7})
    venv = gym.make_vec(
        "TransBoat/Tracking-v0", num_envs=2, vectorization_mode="vector_entry_point"
    )
    with pytest.raises(ValueError, match=r"q0 must be \(2, 6\) finite"):
        venv.reset(options={"q0": np.zeros(6)})
    with pytest.raises(ValueError, match="unknown reset option"):
        venv.reset(options={"seed": 1})
