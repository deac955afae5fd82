"""Replay: a run recorded through the digital twin, played back to the same policy offline."""

from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import pytest

import transboat_gym  # noqa: F401  (registers the ids)
from transboat_gym.backends import (
    Backend,
    Command,
    EndOfLog,
    ReplayBackend,
    attach_backend,
    make_hardware_env,
)
from transboat_gym.backends.hardware.log import RunLog, events_path

from .conftest import need_hw_extra

pytestmark = pytest.mark.timeout(30)
STEPS = 40


def _pid_run(env, steps):
    """The PID's actions ``(steps, 4)`` and the last step's info."""
    import baselines

    pid = baselines.PID(env)
    obs, info = env.reset(seed=1)
    state, actions = None, []
    for k in range(steps):
        a, state = pid.predict(obs, state, episode_start=np.array([k == 0]))
        actions.append(a)
        obs, _, _, _, info = env.step(a)
    return np.array(actions), info


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    need_hw_extra()
    from transboat_gym.backends.hardware.clock import VirtualClock
    from transboat_gym.backends.hardware.twin import DigitalTwin

    log = tmp_path_factory.mktemp("replay") / "run.jsonl"
    with VirtualClock() as clock:  # no safety timeout trips on a loaded machine
        with DigitalTwin(q0=(0.05, -0.05, 0.1, 0, 0, 0), clock=clock) as twin:
            env = make_hardware_env(
                "TransBoat/Tracking-v0", twin.config(log=log), trajectory="square", clock=clock
            )
            try:
                _pid_run(env, STEPS)
            finally:
                env.close()
    return log


def test_replaying_the_same_policy_reproduces_its_logged_commands(recorded):
    replay = ReplayBackend(recorded)
    assert isinstance(replay, Backend) and replay.dt == 0.1 and len(replay.episodes) == 1
    env = attach_backend(gym.make("TransBoat/Tracking-v0", trajectory="square"), replay)
    _, info = _pid_run(env, STEPS)
    logged, replayed = replay.commands()
    assert logged.shape == replayed.shape == (STEPS, 4)
    assert np.abs(logged).max() > 0.5  # the policy did push
    assert np.allclose(replayed, logged, rtol=0, atol=1e-9)
    # the env saw the logged poses: its info q is the log's
    samples = [json.loads(x) for x in recorded.read_text().splitlines()[1:]]
    assert samples[0]["reset"] is True and samples[0]["cmd_f"] is None
    assert np.isclose(info["q"][0], samples[STEPS]["x"], rtol=0, atol=0)
    with pytest.raises(EndOfLog, match=f"episode 0 has {STEPS} logged step"):
        env.step(env.action_space.sample())
    with pytest.raises(EndOfLog, match="all 1 episode"):
        env.reset()
    env.close()


def test_a_different_policy_is_recorded_next_to_the_logged_one(recorded):
    replay = ReplayBackend(recorded)
    obs = replay.reset()
    assert obs.time_s == pytest.approx(0.0, abs=0.05)
    for _ in range(3):
        replay.apply(Command(np.array([1.0, -1.0, 2.0, 0.0]), 0.1, magnet=True))
        obs = replay.observe()
    rec = replay.records[-1]
    assert np.array_equal(rec["cmd_f"], [1.0, -1.0, 2.0, 0.0]) and rec["magnet"] is True
    assert rec["logged_cmd_f"] is not None and not np.array_equal(rec["cmd_f"], rec["logged_cmd_f"])
    assert obs.time_s == pytest.approx(0.3, abs=0.05)


def test_episodes_and_errors(tmp_path):
    path = tmp_path / "two.jsonl"
    log = RunLog(path, dt=0.5)
    for ep in range(2):
        for k in range(4):
            q = np.array([ep + 0.1 * k, 0, 0, 0, 0, 0])
            log.sample(q, np.zeros(4), 0.0, t_run=0.5 * k, **({"reset": True} if k == 0 else {}))
    log.close()
    replay = ReplayBackend(path)
    assert replay.episodes == [(0, 4), (4, 8)] and replay.dt == 0.5
    replay.reset()
    for _ in range(3):
        replay.observe()
    with pytest.raises(EndOfLog, match="episode 0 has 3 logged step"):
        replay.observe()
    assert replay.reset().q[0] == 1.0  # the second episode
    with pytest.raises(ValueError, match="events file"):
        ReplayBackend(events_path(path))
    with pytest.raises(ValueError, match="no such file"):
        ReplayBackend(tmp_path / "none.jsonl")
    with pytest.raises(RuntimeError, match="reset"):
        ReplayBackend(path).observe()
