"""The core's own tests: ``envs.boats.BoatBatch``, the physics half of every task core (its
per-episode draws, its one backend, the order of a step), read on the batch itself
(``env.unwrapped.core``). The env tests (``test_reset_options.py`` and the task files) hold the
same behaviour through the public API; these check what only the batch holds: the drawn
coefficients, which backend it steps, the state a rejected action must leave untouched."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import transboat_gym  # noqa: F401  (registers the ids)
from transboat_gym.backends import SimBackend, attach_backend
from transboat_gym.backends.env import SingleBoatBackend
from transboat_gym.envs.physics import BatchBackend, KernelBackend, PlantBackend

from .test_reset_options import CASES


@pytest.mark.parametrize(("env_id", "options"), CASES)
def test_q0_keeps_the_parameter_draws(env_id, options):
    """The coefficients drawn for an episode (``randomize``) are those of the plain reset."""
    plain, placed = gym.make(env_id, **options), gym.make(env_id, **options)
    _, i1 = plain.reset(seed=3)
    q0 = np.array([0.3, -0.4, 0.7, 0.05, -0.02, 0.1])
    l0 = 0.2 if options.get("form") == "free" else i1["expansion_m"]
    placed.reset(seed=3, options={"q0": q0, "expansion_m": l0})
    core1, core2 = plain.unwrapped.core, placed.unwrapped.core
    np.testing.assert_array_equal(core1.coef, core2.coef)  # the same parameter draws
    if options.get("randomize"):  # they are drawn: another seed draws others
        other = gym.make(env_id, **options)
        other.reset(seed=4)
        assert not np.array_equal(other.unwrapped.core.coef, core1.coef)


def test_the_batch_holds_one_backend_and_attaching_one_writes_no_method():
    env = gym.make("TransBoat/Tracking-v0")
    core = env.unwrapped.core
    assert isinstance(core.backend, KernelBackend) and isinstance(core.backend, BatchBackend)
    dock = gym.make("TransBoat/Docking-v0").unwrapped.core  # roll and pitch: the plant
    assert isinstance(dock.backend, PlantBackend)
    routed = attach_backend(env, SimBackend(dt=0.1))
    assert isinstance(core.backend, SingleBoatBackend)
    assert all(name not in vars(core) for name in ("apply", "reset_boats", "step"))
    # SimBackend puts the boat where the option says; a direct placement is the simulator's
    _, info = routed.reset(seed=0, options={"q0": [0.5, 0.0, 0.0, 0.0, 0.0, 0.0]})
    np.testing.assert_array_equal(info["q"], [0.5, 0.0, 0.0, 0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="SimBackend cannot move its boat"):
        core.place(0, np.zeros(6))
    routed.close()
    with pytest.raises(ValueError, match="a backend drives one boat"):
        gym.make_vec(
            "TransBoat/Tracking-v0", num_envs=2, vectorization_mode="vector_entry_point"
        ).unwrapped.core.use_backend(SingleBoatBackend(SimBackend(dt=0.1)))
    with pytest.raises(ValueError, match=r"must implement envs\.physics\.BatchBackend"):
        core.use_backend(SimBackend(dt=0.1))


def test_a_rejected_action_advances_no_clock():
    env = gym.make("TransBoat/Tracking-v0", form="free")
    env.reset(seed=0)
    core = env.unwrapped.core
    env.step(np.full(5, 0.5, np.float32))
    before = core.t.copy(), core.steps.copy(), core.action.copy(), core.prev_action.copy()
    with pytest.raises(ValueError, match="action must be finite"):
        env.step(np.array([0.0, 0.0, np.inf, 0.0, 0.0]))
    for a, b in zip(before, (core.t, core.steps, core.action, core.prev_action), strict=True):
        np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(core.l_cmd, [0.25 * 1.5])
