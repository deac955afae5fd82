"""``gym.make(env_id, backend="hardware", config=...)``: the env's own option drives the boat."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import transboat_gym  # noqa: F401

pytest.importorskip("serial", reason="the hardware backend needs pyserial (the hw extra)")
pytest.importorskip("natnet", reason="the hardware backend needs natnet (the hw extra)")

from transboat_gym.backends.hardware.twin import DigitalTwin

pytestmark = pytest.mark.timeout(60)
NEUTRAL = (1500,) * 4


def test_gym_make_with_the_hardware_backend_runs_the_task_on_the_twin(tmp_path, clock):
    twin = DigitalTwin(clock=clock)
    try:
        env = gym.make(
            "TransBoat/Tracking-v0",
            backend="hardware",
            config=twin.config(log=tmp_path / "run.jsonl"),
            trajectory="square",
            reset_noise_m=0.0,
            clock=clock,  # the twin's time reaches the backend through gym.make
        )
        assert env.unwrapped.backend is not None
        assert env.unwrapped.backend.clock is clock
        obs, info = env.reset(seed=0)
        assert env.observation_space.contains(obs)
        push = np.array([0.0, 0.3, 0.0, 0.3], dtype=np.float32)
        for _ in range(20):
            obs, _, _, _, info = env.step(push)
        assert twin.thruster_board.pulse_us != NEUTRAL
        assert info["q"][3] > 0.01  # the twin's boat surges forward under the push
        assert set(info["reward_terms"]) >= {"position", "effort"}
        env.close()  # neutral and disarm
        assert twin.thruster_board.pulse_us == NEUTRAL
    finally:
        twin.close()


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"backend": "boat"}, "backend must be one of sim, hardware"),
        ({"backend": "hardware"}, "needs config="),
        ({"config": {"env": {}}}, "the sim takes none"),
        ({"clock": object()}, "clock= is for backend='hardware'"),
        ({"backend": "hardware", "config": "/nonexistent/boat.yaml"}, "no such file"),
    ],
)
def test_bad_backend_options_are_clear(kwargs, message):
    with pytest.raises(ValueError, match=message):
        gym.make("TransBoat/Docking-v0", **kwargs)


def test_the_vector_env_refuses_the_hardware_backend():
    with pytest.raises(ValueError, match="the vector env runs the simulator only"):
        gym.make_vec(
            "TransBoat/Tracking-v0", num_envs=2, vectorization_mode="vector_entry_point",
            backend="hardware", config="boat.yaml",
        )  # fmt: skip
