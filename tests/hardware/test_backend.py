"""The hardware backend through the digital twin: closed loop, faults, shutdown, parity.

The twin, the backend and the test share a virtual clock (``conftest.clock``): the bounds below
are the logic's (a timeout plus one sender period), exact whatever the machine's load."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import transboat_gym  # noqa: F401  (registers the ids)
from transboat_gym.backends import SimBackend, attach_backend, make_hardware_env
from transboat_gym.backends.hardware import HardwareFault
from transboat_gym.backends.hardware.log import read_events
from transboat_gym.dynamics import PAPER_PARAMS
from transboat_gym.sysid.logs import read_log

from .conftest import need_hw_extra, wait_for

need_hw_extra()
from transboat_gym.backends.hardware.twin import DigitalTwin  # noqa: E402

pytestmark = pytest.mark.timeout(30)
PUSH = np.array([0.0, 0.3, 0.0, 0.3], dtype=np.float32)  # surge forward, ~5 N per thruster
NEUTRAL = (1500,) * 4
SENDER_S = 0.02  # one sender period at 50 Hz
EPS = 0.0021  # the board's poll after a deadline (1 ms) and rounding


def test_sim_backend_through_the_env_equals_the_env():
    plain = gym.make("TransBoat/Tracking-v0", trajectory="square")
    routed = attach_backend(
        gym.make("TransBoat/Tracking-v0", trajectory="square"), SimBackend(dt=0.1)
    )
    o1, _ = plain.reset(seed=3)
    o2, _ = routed.reset(seed=3)
    rng = np.random.default_rng(0)
    for _ in range(50):
        a = rng.uniform(-1, 1, 4).astype(np.float32)
        o1, r1, *_, i1 = plain.step(a)
        o2, r2, *_, i2 = routed.step(a)
        assert np.allclose(i1["q"], i2["q"], rtol=0, atol=1e-9)
        assert np.allclose(o1, o2, atol=1e-5) and abs(r1 - r2) < 1e-6
    routed.close()


@pytest.fixture
def rig(tmp_path, clock):
    """A twin on the virtual clock and the tracking env on it, pushing forward."""
    twin = DigitalTwin(time_scale=1.0, clock=clock)
    log = tmp_path / "run.jsonl"
    env = make_hardware_env(
        "TransBoat/Tracking-v0", twin.config(log=log), trajectory="square", reset_noise_m=0.0,
        clock=clock,
    )  # fmt: skip
    env.reset(seed=0)
    for _ in range(12):  # the identification reader wants >= 10 samples
        env.step(PUSH)
    assert twin.thruster_board.pulse_us != NEUTRAL
    yield twin, env, log
    env.close()
    twin.close()


def _fault_then_neutral(twin, env, t_fault, bound_s, fault):
    board = twin.thruster_board
    clock = twin.clock
    assert wait_for(lambda: board.pulse_us == NEUTRAL, bound_s + 1.0, clock=clock)
    dt = board.time_to_neutral(t_fault)
    assert dt is not None and dt < bound_s, f"neutral after {dt:.3f} s, bound {bound_s} s"
    with pytest.raises(HardwareFault, match=fault) as e:
        for _ in range(5):
            env.step(PUSH)
    assert "neutral" in str(e.value)
    return dt


def _log_intact(log):
    cols = read_log(log)
    assert len(cols["t"]) >= 4 and np.isfinite(cols["x"]).all()
    kinds = {e["kind"] for e in read_events(log)}
    assert {"tx", "rx", "pose", "fault"} <= kinds


def test_policy_stops_calling_step(rig, clock):
    twin, env, log = rig
    for _ in range(2):  # every time: trip, re-arm by reset, trip again
        t = clock.now()  # the last step's command was sent before this
        clock.sleep(0.6)
        # 3 control periods (0.3 s) + one sender period (20 ms)
        _fault_then_neutral(twin, env, t, 0.3 + SENDER_S + EPS, "step_timeout")
        env.reset()
        for _ in range(3):
            env.step(PUSH)
    _log_intact(log)


def test_frozen_mocap_stream(rig, clock):
    twin, env, log = rig
    twin.motive.frozen = True
    t = clock.now()
    _fault_then_neutral(twin, env, t, 0.1 + SENDER_S + EPS, "pose_stale")  # stale_s + a tick
    with pytest.raises(HardwareFault, match="pose_stale"):
        env.reset()  # no pose: cannot re-arm
    assert twin.thruster_board.pulse_us == NEUTRAL  # still neutral: nothing re-armed it
    _log_intact(log)


def test_pulled_cable(rig, clock):
    twin, env, log = rig
    t = clock.now()
    twin.thruster_board.pull_cable()
    # the board cannot hear the host any more: its own 250 ms watchdog (+ its 1 ms poll)
    dt = _fault_then_neutral(twin, env, t, 0.25 + EPS, "link")
    assert dt > 0.25 - SENDER_S  # its last valid frame came at most one sender period before
    _log_intact(log)


def test_corrupted_crc_from_the_board(rig, clock):
    twin, env, log = rig
    twin.thruster_board.corrupt_tx = True
    t = clock.now()
    # no valid telemetry for link_timeout (0.15 s) -> host trips at its next tick, neutral
    dt = _fault_then_neutral(twin, env, t, 0.15 + SENDER_S + EPS, "link")
    assert dt > 0.15 - SENDER_S
    _log_intact(log)


def test_garbage_bytes_are_survived(rig, clock):
    twin, env, log = rig
    rng = np.random.default_rng(5)
    for _ in range(10):
        twin.thruster_board.inject(rng.integers(0, 256, 64, dtype=np.uint8).tobytes())
        env.step(PUSH)  # no fault: garbage is dropped, the next frames get through
    assert env.unwrapped.backend.thrusters.decoder.errors > 0
    assert twin.thruster_board.pulse_us != NEUTRAL
    env.close()
    assert wait_for(lambda: twin.thruster_board.pulse_us == NEUTRAL, 0.5, clock=clock)
    assert not twin.thruster_board.armed  # close() disarmed it
    _log_intact_no_fault(log)


def _log_intact_no_fault(log):
    cols = read_log(log)
    assert len(cols["t"]) >= 10


def test_context_manager_neutral_and_disarm(tmp_path, clock):
    with DigitalTwin(clock=clock) as twin:
        with make_hardware_env("TransBoat/Tracking-v0", twin.config(), clock=clock) as env:
            env.reset(seed=0)
            env.step(PUSH)
            env.step(PUSH)
            assert twin.thruster_board.armed
        assert wait_for(lambda: not twin.thruster_board.armed, 0.5, clock=clock)
        assert twin.thruster_board.pulse_us == NEUTRAL
        assert not twin.servo_board.armed


def test_bad_config_lists_valid_keys():
    with pytest.raises(ValueError, match="valid ones are"):
        make_hardware_env("TransBoat/Tracking-v0", {"thrusterz": {}})
    with pytest.raises(ValueError, match="unknown key"):
        make_hardware_env("TransBoat/Tracking-v0", {"safety": {"rate": 5}})


@pytest.mark.timeout(120)
def test_pid_tracks_the_square_through_the_twin(clock):
    """One lap of the 3 m square (80 s at 0.15 m/s) on the virtual clock (the default safety
    timeouts hold whatever the machine's load): the MAE over t in [10, 80] s within 20x the
    pure simulation's of the same (realistic) boat and below 3 cm (the twin adds the Motive
    filter's lag and integer pulse widths)."""
    import baselines

    def run(env, steps=800):
        pid = baselines.PID(env)
        obs, info = env.reset(seed=0)
        state, errs = None, []
        for k in range(steps):
            a, state = pid.predict(obs, state, episode_start=np.array([k == 0]))
            obs, _, term, _, info = env.step(a)
            assert not term
            errs.append(info["position_error_m"])
        return float(np.mean(errs[100:]))

    # the twin's plant and the hardware env's spec are the identified boat by default: compare
    # with the simulation of the same boat (calm water, its mocap noise)
    sim = gym.make("TransBoat/Tracking-v0", trajectory="square", fidelity="realistic")
    q0 = sim.reset(seed=0)[1]["q"]
    sim_mae = run(sim)
    with DigitalTwin(q0=q0, clock=clock) as twin:
        assert twin.plant.fidelity == "realistic"
        env = make_hardware_env(
            "TransBoat/Tracking-v0", twin.config(), trajectory="square", clock=clock
        )
        try:
            twin_mae = run(env)
        finally:
            env.close()
    print(f"PID square MAE: twin {1e3 * twin_mae:.2f} mm, sim {1e3 * sim_mae:.3f} mm")
    assert twin_mae < min(20 * sim_mae, 0.03), (twin_mae, sim_mae)


def test_the_twin_and_the_hardware_spec_are_the_identified_boat_by_default(clock):
    """The real boat's stand-in is the realistic plant's boat, and a controller reading the
    hardware env's ``boat_spec`` predicts with the identified parameters (Table II by name)."""
    from transboat_gym.dynamics.identified import load_identified_plant

    ident = load_identified_plant().params.to_dict()
    assert SimBackend(dt=0.1, fidelity="realistic").params.to_dict() == ident
    assert SimBackend(dt=0.1).fidelity == "paper"
    with DigitalTwin(clock=clock) as twin:
        assert twin.plant.params.to_dict() == ident
        for fidelity, expected in ((None, ident), ("paper", PAPER_PARAMS.to_dict())):
            extra = {} if fidelity is None else {"fidelity": fidelity}
            env = make_hardware_env("TransBoat/Tracking-v0", twin.config(), clock=clock, **extra)
            try:
                assert env.get_wrapper_attr("boat_spec").params.to_dict() == expected
            finally:
                env.close()
