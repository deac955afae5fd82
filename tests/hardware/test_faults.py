"""More faults through the digital twin: geofence, low supply, what a fault leaves armed, and
the DTR reset's wait for the board's boot announcement. On the virtual clock
(``conftest.clock``): the bounds are the logic's, exact whatever the machine's load."""

from __future__ import annotations

import numpy as np
import pytest

import transboat_gym  # noqa: F401  (registers the ids)
from transboat_gym.backends import make_hardware_env
from transboat_gym.backends.hardware import HardwareFault
from transboat_gym.backends.hardware import protocol as p
from transboat_gym.backends.hardware.log import read_events

from .conftest import need_hw_extra, wait_for

need_hw_extra()
from transboat_gym.backends.hardware.emulator import BoardEmulator  # noqa: E402
from transboat_gym.backends.hardware.link import PROBE_S, BoardLink, LinkError  # noqa: E402
from transboat_gym.backends.hardware.twin import DigitalTwin  # noqa: E402

pytestmark = pytest.mark.timeout(30)
PUSH = np.array([0.0, 0.6, 0.0, 0.6], dtype=np.float32)  # surge forward
NEUTRAL = (1500,) * 4
SENDER_S = 0.02  # one sender period at 50 Hz
EPS = 0.0021  # the board's poll after a deadline (1 ms) and rounding


def _trip_then_neutral(twin, env, fault, bound_s, steps=400):
    """Step ``PUSH`` until ``fault`` raises; the thrusters must be neutral within ``bound_s`` of
    the trip (its latched time) and the boards disarmed, the servos where they were."""
    board, servo = twin.thruster_board, twin.servo_board
    clock = twin.clock
    angle = servo.angle_cdeg
    with pytest.raises(HardwareFault, match=fault) as e:
        for _ in range(steps):
            env.step(PUSH)
    assert "neutral" in str(e.value)
    t_trip = env.unwrapped.backend.supervisor.t_trip
    assert wait_for(
        lambda: board.pulse_us == NEUTRAL and not board.armed, bound_s + 1.0, clock=clock
    )
    dt = board.time_to_neutral(t_trip)
    assert dt is not None and dt <= bound_s, f"neutral {dt:.3f} s after the trip, bound {bound_s}"
    # disarmed on a fault: stray thrust rejected
    assert wait_for(lambda: not servo.armed, 1.0, clock=clock)
    assert servo.angle_cdeg == angle  # the servos hold (the hull keeps its form)
    return dt


def test_geofence_trip_sends_neutral_and_disarms(tmp_path, clock):
    # 2.1 m from the centre of the 6 m pool: the fence is at 3.0 - 0.6 = 2.4 m
    with DigitalTwin(q0=(2.1, 0.0, 0.0, 0.0, 0.0, 0.0), clock=clock) as twin:
        env = make_hardware_env(
            "TransBoat/Tracking-v0", twin.config(log=tmp_path / "run.jsonl"), reset_noise_m=0.0,
            clock=clock,
        )  # fmt: skip
        try:
            env.reset(seed=0)
            # the trip and the neutral frame are one sender tick
            _trip_then_neutral(twin, env, "geofence", SENDER_S)
            assert twin.plant.q[0] > 2.4  # it did leave the fence
            with pytest.raises(HardwareFault, match="geofence"):
                env.reset()  # outside the fence: cannot re-arm
            assert twin.thruster_board.pulse_us == NEUTRAL and not twin.thruster_board.armed
        finally:
            env.close()
    ev = read_events(tmp_path / "run.jsonl")
    assert next(e["fault"] for e in ev if e["kind"] == "fault") == "geofence"


def test_low_supply_trip_sends_neutral_and_disarms(tmp_path, clock):
    with DigitalTwin(clock=clock) as twin:
        cfg = twin.config(log=tmp_path / "run.jsonl", safety={"min_supply_v": 14.0})
        env = make_hardware_env("TransBoat/Tracking-v0", cfg, reset_noise_m=0.0, clock=clock)
        try:
            env.reset(seed=0)
            for _ in range(5):
                env.step(PUSH)
            assert twin.thruster_board.pulse_us != NEUTRAL
            twin.thruster_board.supply_mv = 13200  # a 4S pack sagging below 3.5 V a cell
            dt = _trip_then_neutral(twin, env, "low_supply", SENDER_S)
            assert dt >= 0.0
        finally:
            env.close()


def test_fault_keeps_the_magnet(tmp_path, clock):
    with DigitalTwin(magnet=True, clock=clock) as twin:
        env = make_hardware_env("TransBoat/Docking-v0", twin.config(), clock=clock)
        try:
            env.reset(seed=0)
            a = np.zeros(env.action_space.shape, dtype=np.float32)
            a[-1] = 1.0  # magnet on (the last action of the docking env)
            env.step(a)
            assert twin.magnet.on
            t = clock.now()
            clock.sleep(0.5)  # the policy stops: step timeout (3 control periods, 0.3 s)
            assert twin.thruster_board.pulse_us == NEUTRAL
            assert twin.thruster_board.time_to_neutral(t) <= 0.3 + SENDER_S + EPS
            with pytest.raises(HardwareFault, match="step_timeout"):
                env.step(a)
            assert twin.magnet.on  # the magnet holds what it had
        finally:
            env.close()


def test_dtr_reset_waits_for_the_boot_announcement_not_a_fixed_time(clock):
    with BoardEmulator(clock=clock) as em:
        em.dtr_reset(boot_s=0.3)  # the bootloader: deaf 0.3 s, then the firmware announces
        t0 = clock.now()
        link = BoardLink(em.port, "board", reset_wait_s=3.0, clock=clock)
        took = clock.now() - t0
        try:
            tel = link.boot_telemetry
            assert tel is not None and tel.ack_seq == 0 and not tel.armed
            assert tel.pulse_us == NEUTRAL
            # the announcement ended the wait (not the 3 s timeout), read within one read
            # timeout (5 ms) of it
            assert 0.3 <= took <= 0.3 + 0.005 + 1e-9, took
            assert link.boot_s == took
            seq = link.send(p.Heartbeat())
            assert wait_for(lambda: any(s == seq for s, _ in link.receive()), 1.0, clock=clock)
        finally:
            link.close()


def test_board_not_reset_answers_the_probe_and_a_silent_one_is_a_clear_error(clock):
    with BoardEmulator(clock=clock) as em:
        clock.sleep(0.05)  # its announcement went out before the host opened: flushed
        link = BoardLink(em.port, "board", reset_wait_s=0.2, clock=clock)
        # no announcement for 0.2 s, then the probe's answer at once
        assert link.boot_telemetry is not None and link.boot_telemetry.ack_seq != 0
        assert 0.2 <= link.boot_s <= 0.2 + 0.005 + 1e-9, link.boot_s
        link.close()
        em.mute = True
        t0 = clock.now()
        with pytest.raises(LinkError, match=r"no telemetry within 0\.2 s"):
            BoardLink(em.port, "board", reset_wait_s=0.2, clock=clock)
        # the announcement's wait, then the probe's: no longer
        assert 0.2 + PROBE_S <= clock.now() - t0 <= 0.2 + PROBE_S + 0.011


def test_a_telemetry_sent_to_the_board_is_dropped_as_the_firmware_does(clock):
    with BoardEmulator(clock=clock) as em:
        link = BoardLink(em.port, "board", clock=clock)
        try:
            tel = p.Telemetry(1, p.Flags(0), NEUTRAL, (0,) * 4, 0, 0, 0)
            bad = link.send(tel)
            seq = link.send(p.Heartbeat())
            got: dict[int, p.Telemetry] = {}
            assert wait_for(
                lambda: seq in got or got.update(link.receive()) or False, 1.0, clock=clock
            )
            assert bad not in got and got[seq].rx_errors == 1
        finally:
            link.close()
