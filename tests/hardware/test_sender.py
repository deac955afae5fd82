"""The 50 Hz sender thread under its own failures: an exception in it is a fault (neutral,
DISARM, the next step raises naming it), bad set-points fail in the caller, and after a link
fault it keeps its period and stops sending once the boards have acknowledged the DISARM.
Counted on the virtual clock (``conftest.clock``)."""

from __future__ import annotations

import threading

import numpy as np
import pytest

import transboat_gym  # noqa: F401  (registers the ids)
from transboat_gym.backends import make_hardware_env
from transboat_gym.backends.hardware import HardwareFault
from transboat_gym.backends.hardware.safety import Fault, Supervisor

from .conftest import need_hw_extra, wait_for

need_hw_extra()
from transboat_gym.backends.hardware.emulator import BoardEmulator  # noqa: E402
from transboat_gym.backends.hardware.link import BoardLink  # noqa: E402
from transboat_gym.backends.hardware.twin import DigitalTwin  # noqa: E402

pytestmark = pytest.mark.timeout(60)
NEUTRAL = (1500,) * 4
PUSH = np.array([0.0, 0.3, 0.0, 0.3], dtype=np.float32)


class Rig:
    """Two emulated boards, their links and a Supervisor logging into a list."""

    def __init__(self, clock, **supervisor_kw) -> None:
        self.boards = [BoardEmulator(clock=clock), BoardEmulator(clock=clock)]
        self.links = [
            BoardLink(b.port, name, clock=clock)
            for b, name in zip(self.boards, ("thrusters", "servos"), strict=True)
        ]
        self.events: list[tuple[str, dict]] = []
        self.sup = Supervisor(
            *self.links, clock=clock, log=lambda kind, **f: self.events.append((kind, f)),
            **supervisor_kw,
        )  # fmt: skip

    def close(self) -> None:
        self.sup.stop()
        for x in (*self.links, *self.boards):
            x.close()


@pytest.fixture
def rig_of(clock):
    made: list[Rig] = []

    def make(**kw) -> Rig:
        made.append(Rig(clock, **kw))
        return made[-1]

    yield make
    for r in made:
        r.close()


def _stalled_guard(clock, real_s: float = 20.0) -> threading.Event:
    """An event a plain thread sets after ``real_s`` of real time: a clock.wait on it ends a
    test whose virtual time stopped (a sender spinning without waiting) instead of hanging."""
    ev = clock.event()
    t = threading.Timer(real_s, ev.set)
    t.daemon = True
    t.start()
    return ev


def test_an_exception_in_the_sender_is_a_fault_neutral_disarm_and_raises(rig_of, clock):
    # a quoted timeout (a config loader that let it through) fails only inside the thread
    r = rig_of(step_timeout_s="0.6")
    thr, srv = r.boards
    with pytest.raises(HardwareFault, match=r"'sender'.*TypeError"):
        r.sup.arm()  # armed, then the first armed tick compares a float with a str
        r.sup.command((1700,) * 4, (9000,) * 4)
        assert wait_for(lambda: r.sup.fault is not None, 1.0, clock=clock)
        r.sup.command((1700,) * 4, (9000,) * 4)  # the next step raises naming it
    assert r.sup.fault is not None and r.sup.fault.fault is Fault.SENDER
    assert "step_timeout_s" not in r.sup.fault.detail or "TypeError" in r.sup.fault.detail
    assert wait_for(lambda: not thr.armed and not srv.armed, 1.0, clock=clock)
    assert thr.pulse_us == NEUTRAL
    assert ("fault", {"fault": "sender", "detail": r.sup.fault.detail}) in r.events
    sent = [f["msg"] for k, f in r.events if k == "tx"]
    assert sent[-3:] == ["Thrust", "Disarm", "Disarm"]  # neutral, then DISARM to both boards
    with pytest.raises(HardwareFault, match="'sender'"):
        r.sup.arm()  # the thread is gone: re-arming cannot clear it


def test_the_next_step_raises_when_the_sender_dies_through_the_env(clock):
    with DigitalTwin(clock=clock) as twin:
        env = make_hardware_env("TransBoat/Tracking-v0", twin.config(), clock=clock)
        try:
            env.reset(seed=0)
            env.step(PUSH)
            sup = env.unwrapped.backend.supervisor

            class Broken:  # a layer with a bug: it raises inside the sender's tick
                def check(self, x, y):
                    raise ZeroDivisionError("float division by zero")

            sup.geofence = Broken()
            with pytest.raises(HardwareFault, match=r"'sender'.*ZeroDivisionError"):
                for _ in range(3):
                    env.step(PUSH)
            board = twin.thruster_board
            assert wait_for(lambda: board.pulse_us == NEUTRAL and not board.armed, 1.0, clock=clock)
            assert not twin.servo_board.armed
            sup.geofence = None  # reset() checks the fence itself; the sender is still gone
            with pytest.raises(HardwareFault, match="'sender'"):
                env.reset()
        finally:
            env.close()


def test_bad_set_points_fail_in_the_caller_and_the_sender_lives(rig_of, clock):
    r = rig_of()
    r.sup.arm()
    with pytest.raises(ValueError, match=r"pulse_us must be 4 integers in \[1000, 2000\] us"):
        r.sup.command((70000, 1500, 1500, 1500), (0,) * 4)
    with pytest.raises(ValueError, match=r"angle_cdeg must be 4 integers in \[0, 18000\]"):
        r.sup.command(NEUTRAL, (70000, 0, 0, 0))
    with pytest.raises(ValueError, match="pulse_us"):
        r.sup.command((1500.5, 1500, 1500, 1500), (0,) * 4)
    with pytest.raises(ValueError, match="pulse_us"):
        r.sup.command((1500,) * 3, (0,) * 4)
    r.sup.command((1600,) * 4, (9000,) * 4)
    assert wait_for(lambda: r.boards[0].pulse_us == (1600,) * 4, 1.0, clock=clock)
    assert r.sup.fault is None and r.sup._thread.is_alive()


def test_a_servo_map_beyond_the_servos_range_is_an_error_before_the_boat_moves(clock):
    with DigitalTwin(clock=clock) as twin:
        # 700-800 deg: angles of 70000-80000 cdeg, beyond what the frame (uint16) can carry
        with pytest.raises(ValueError, match=r"servo_deg.*\[0, 180\] deg"):
            make_hardware_env(
                "TransBoat/Tracking-v0", twin.config(servo_deg=(700.0, 800.0)), clock=clock
            )
        assert not twin.thruster_board.armed and twin.thruster_board.frames == 0


def test_after_a_link_fault_the_sender_keeps_its_period_and_goes_quiet(rig_of, clock):
    r = rig_of()
    thr, srv = r.boards
    r.sup.arm()
    r.sup.command((1600,) * 4, (9000,) * 4)
    clock.sleep(0.1)
    thr.pull_cable()  # the thruster board's USB cable: its link fails, the servo board lives
    stalled = _stalled_guard(clock)
    assert not clock.wait(stalled, 0.2), "virtual time stopped: the sender never waits"
    assert r.sup.fault is not None and r.sup.fault.fault is Fault.LINK
    assert wait_for(lambda: not srv.armed, 0.5, clock=clock)
    # one virtual second after the fault has settled
    cycles, n_events, frames = r.sup.cycles, len(r.events), srv.frames
    assert not clock.wait(stalled, 1.0), "virtual time stopped: the sender never waits"
    ticks = r.sup.cycles - cycles
    assert 49 <= ticks <= 51, f"{ticks} sender ticks in one second (50 Hz)"
    assert srv.frames == frames, "the disarmed servo board is still being sent frames"
    assert r.events[n_events:] == [], "the log grows after the fault"
