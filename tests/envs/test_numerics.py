"""Numbers that blow up are errors, not results (issue 15): ``dt`` against the model's stability
limit at construction, bounded randomisation, and a non-finite state as an error in every env
(the single envs, the native vector env, ``construction_v0``)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import transboat_gym  # noqa: F401 - registers the ids
from transboat_gym.envs.registration import ENV_IDS
from transboat_gym.multiagent import construction_v0

#: stiff but valid parameters (each > 0 over l): m = 0.001 kg, Xu = 100 kg/s
STIFF = {
    "m1": [0.001], "m2": [0.001], "m3": [7.58], "Xu": [100.0], "Yv": [100.0], "Nr": [2.27],
}  # fmt: skip
LIMIT = r"exceeds the stability limit of the RK4 step"


def _make(env_id: str, vector: bool, **options):
    if vector:
        return gym.make_vec(env_id, num_envs=2, vectorization_mode="vector_entry_point", **options)
    return gym.make(env_id, **options)


@pytest.mark.parametrize("vector", [False, True])
@pytest.mark.parametrize("env_id", ENV_IDS)
def test_dt_above_the_stability_limit_is_refused(env_id, vector):
    """``dt=10`` gave x = 1.3e15 m after 5 steps with no error; now refused at construction,
    naming the limit (3.07 s for Table II) and the mode that sets it."""
    with pytest.raises(ValueError, match=LIMIT + r", 3\.071 s.*surge at l = 0\.5 m"):
        _make(env_id, vector, dt=10.0)


def test_dt_limit_counts_the_realistic_plant_and_the_randomisation():
    """The realistic plant's limit is checked per sub-step with its quadratic drag at
    full-thrust speed (the identified boat is heavier than Table II's: its limit, 5.07 s, is
    above the paper model's 3.07 s), and a randomisation's lightest, most damped boat shortens
    the limit."""
    gym.make("TransBoat/Tracking-v0", dt=2.0).close()  # below the paper model's 3.07 s
    gym.make("TransBoat/Tracking-v0", dt=3.0, fidelity="realistic").close()
    with pytest.raises(ValueError, match=r"sub-step 1\.6 s = dt / 5\) " + LIMIT + ".*drag"):
        gym.make("TransBoat/Tracking-v0", dt=8.0, fidelity="realistic")
    with pytest.raises(ValueError, match=LIMIT + r".*with randomize = 0\.5"):
        gym.make("TransBoat/Tracking-v0", dt=2.0, randomize=0.5)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_stiff_parameters_are_refused_at_construction(env_id):
    """m = 0.001 kg, Xu = 100 kg/s pass the parameters' own checks but gave a NaN state, then NaN
    rewards with terminated=False forever."""
    with pytest.raises(ValueError, match=LIMIT + r", 2\.785e-05 s"):
        gym.make(env_id, params=STIFF)


def test_construction_refuses_dt_and_stiff_parameters():
    with pytest.raises(ValueError, match=LIMIT):
        construction_v0.parallel_env(dt=10.0)
    with pytest.raises(ValueError, match=LIMIT):
        construction_v0.parallel_env(params=STIFF)


@pytest.mark.parametrize("bad", ["x", -0.1, float("nan"), 0.99, 1.5, True, None, [0.1]])
@pytest.mark.parametrize("vector", [False, True])
def test_a_bad_randomize_names_the_option_and_the_range(bad, vector):
    with pytest.raises(ValueError, match=r"randomize must be a relative scale, a number in "):
        _make("TransBoat/Tracking-v0", vector, randomize=bad)


def test_the_largest_randomisation_stays_physical():
    """``randomize=0.99`` reached |u| = 1.1e8 m/s; at the largest allowed scale, full thrust
    for 30 s over many drawn boats keeps every speed below what the thrusters can give."""
    env = _make("TransBoat/Tracking-v0", True, randomize=0.5)
    env.reset(seed=3)
    top = 0.0
    for _ in range(300):
        _, reward, *_, info = env.step(np.ones((2, 4), dtype=np.float32))
        assert np.isfinite(reward).all()
        top = max(top, float(np.abs(info["q"][:, 3:5]).max()))
    env.close()
    assert 0.5 < top < 5.0  # m/s: full thrust moves the boat, at a physical speed


def _poison():
    """A state far beyond the physical (finite, but its Coriolis terms overflow)."""
    return [0.0, 0.0, 0.0, 1e200, 1e200, 1e200]


@pytest.mark.parametrize("options", [{}, {"fidelity": "realistic"}])
@pytest.mark.parametrize("env_id", ENV_IDS)
def test_a_non_finite_state_is_an_error_in_the_single_env(env_id, options):
    """The last line of defence: a step whose new state is not finite raises
    NonFiniteStateError (a ValueError) naming the env and the time, never a silent NaN."""
    env = gym.make(env_id, **options)
    env.reset(seed=0, options={"q0": _poison()})
    with np.errstate(all="ignore"), pytest.raises(ValueError, match="not finite") as exc:
        env.step(np.zeros(env.action_space.shape, dtype=np.float32))
    assert exc.type.__name__ == "NonFiniteStateError"
    env.close()


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_a_non_finite_state_is_an_error_in_the_vector_env(env_id):
    env = _make(env_id, True)
    q0 = np.zeros((2, 6))
    q0[1] = _poison()
    env.reset(seed=0, options={"q0": q0})
    with np.errstate(all="ignore"), pytest.raises(ValueError, match="not finite") as exc:
        env.step(np.zeros((2, *env.single_action_space.shape), dtype=np.float32))
    assert exc.type.__name__ == "NonFiniteStateError" and "reset the env" in str(exc.value)
    env.close()


def test_a_non_finite_state_is_an_error_in_construction():
    env = construction_v0.parallel_env(n_boats=2, n_blocks=2)
    q0 = np.array([[-2.0, -2.0, 0.0, 0.0, 0.0, 0.0], [2.0, -2.0, 0.0, 0.0, 0.0, 0.0]])
    q0[0, 3:] = 1e200
    env.reset(seed=0, options={"q0": q0})
    actions = {a: np.zeros(env.action_space(a).shape, dtype=np.float32) for a in env.agents}
    with np.errstate(all="ignore"), pytest.raises(ValueError, match="boat 0 is not finite"):
        env.step(actions)


def test_a_stiff_block_is_refused_at_construction():
    """A block is a body of its own and, carried, changes the boat's M and D: a valid but stiff
    block (a huge damping on a light box) is refused too, naming whose limit it is."""
    from transboat_gym.tasks.blocks import BlockParams

    stiff = BlockParams(linear_damping_kg_s_m2=1e5)
    with pytest.raises(ValueError, match=LIMIT + r", .* s, for (a boat carrying )?the block"):
        gym.make("TransBoat/Bridge-v0", block=stiff)
    with pytest.raises(ValueError, match=LIMIT + r", .* s, for (a boat carrying )?the block"):
        construction_v0.parallel_env(block=stiff)
    gym.make("TransBoat/Bridge-v0", block=BlockParams()).close()
