"""The board emulator over a real pty, the magnet over UDP, Motive over NatNet, the log.

Times are those of the virtual clock (``conftest.clock``): exact, whatever the machine's load."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from transboat_gym.backends.hardware import protocol as p
from transboat_gym.backends.hardware.emulator import BoardEmulator
from transboat_gym.backends.hardware.link import BoardLink
from transboat_gym.backends.hardware.log import RunLog, read_events, read_samples
from transboat_gym.backends.hardware.magnet import MagnetClient, MagnetEmulator, MagnetError
from transboat_gym.backends.hardware.mocap import FakeMotive, MocapClient, pose_to_motive
from transboat_gym.sysid.logs import read_log
from transboat_gym.sysid.motive import planar_state

from .conftest import need_hw_extra, wait_for

need_hw_extra()
pytestmark = pytest.mark.timeout(20)


def ask(link: BoardLink, msg, timeout_s: float = 10.0) -> p.Telemetry:
    """Send ``msg`` and read until its acknowledgement (``timeout_s`` of real time: a bound
    against hanging, not a measurement)."""
    seq = link.send(msg)
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        for _, m in link.receive():
            if isinstance(m, p.Telemetry) and m.ack_seq == seq:
                return m
    raise AssertionError(f"no acknowledgement of {msg} within {timeout_s} s")


@pytest.fixture
def board(clock):
    with BoardEmulator(clock=clock) as em:
        link = BoardLink(em.port, "board", clock=clock)
        yield em, link
        link.close()


def test_boots_disarmed_at_neutral_and_rejects_thrust(board):
    _, link = board
    t = ask(link, p.Heartbeat())
    assert not t.armed and t.pulse_us == (1500,) * 4
    t = ask(link, p.Thrust((1700,) * 4))
    assert t.flags & p.Flags.REJECTED and t.pulse_us == (1500,) * 4


def test_arm_thrust_clamp_and_telemetry(board):
    _, link = board
    assert ask(link, p.Arm()).armed
    t = ask(link, p.Thrust((1000, 1650, 1350, 2000)))
    assert t.pulse_us == (1100, 1650, 1350, 1900) and t.flags & p.Flags.CLAMPED
    assert t.supply_mv == 16000 and t.since_valid_ms < 1000
    t = ask(link, p.Servo((20000, 9000, 0, 100)))
    assert t.angle_cdeg == (18000, 9000, 0, 100)
    t = ask(link, p.Disarm())
    assert not t.armed and t.pulse_us == (1500,) * 4 and t.angle_cdeg == (18000, 9000, 0, 100)


def test_link_watchdog_neutral_within_250ms(board, clock):
    em, link = board
    ask(link, p.Arm())
    ask(link, p.Thrust((1700,) * 4))
    t_last = clock.now()  # the THRUST was acknowledged: the board's last valid frame
    assert em.pulse_us == (1700,) * 4
    assert wait_for(lambda: em.pulse_us == (1500,) * 4, 1.0, clock=clock)
    dt = em.history[-1][0] - t_last
    # 250 ms after the last valid frame, seen at the board's next poll (1 ms later)
    assert 0.25 < dt <= 0.25 + 0.002, dt
    assert em.failsafe and not em.armed
    t = ask(link, p.Heartbeat())
    assert t.failsafe and not t.armed


def test_garbage_and_bad_crc_are_counted_not_acknowledged(board):
    _, link = board
    link.write_raw(b"\x13\x37garbage\x00\xff" * 10 + b"\x00")
    bad = bytearray(p.encode_frame(p.Arm(), 9))
    bad[2] ^= 0x01
    link.write_raw(bytes(bad))
    t = ask(link, p.Heartbeat())
    assert t.rx_errors >= 2 and not t.armed


def test_magnet_ack_retry_and_failure(clock):
    em = MagnetEmulator(clock=clock)
    c = MagnetClient(
        "127.0.0.1", em.port, key=em.key.encode(), timeout_s=0.05, retries=3, clock=clock
    )
    try:
        assert c.set(True) == 1 and em.on
        em.drop = 2
        assert c.set(False) == 3 and not em.on
        em.mute = True
        asked = em.requests
        t0 = clock.now()
        with pytest.raises(MagnetError, match="did not acknowledge on after 4 tries"):
            c.set(True)
        assert clock.now() - t0 == pytest.approx(4 * 0.05)
        assert wait_for(lambda: em.requests == asked + 4, 1.0, clock=clock)  # 4, then no more
        clock.sleep(0.5)
        assert em.requests == asked + 4
    finally:
        c.close()
        em.close()


def test_motive_frame_conversion_matches_sysid():
    for x, y, psi in [(1.0, -2.0, 0.3), (0.0, 0.5, -2.9), (-1.2, 0.1, 3.1)]:
        pos, rot = pose_to_motive(x, y, psi)
        _, eta = planar_state(np.array([[0.0, *rot, *pos]]))
        assert np.allclose(eta[0, :2], [x, y])
        assert math.isclose(math.remainder(eta[0, 2] - psi, 2 * math.pi), 0.0, abs_tol=1e-12)


def test_natnet_client_reads_fake_motive_and_detects_faults(clock):
    pose = [0.5, -0.25, 0.2]
    srv = FakeMotive(lambda: tuple(pose), rate_hz=100, clock=clock)
    client = MocapClient(srv.config(), clock=clock)
    try:
        assert wait_for(lambda: client.frames > 20, 3.0, clock=clock)
        q = client.latest()
        assert np.allclose(q[:3], pose, atol=1e-6) and np.allclose(q[3:], 0, atol=1e-6)
        assert client.fault() is None
        srv.frozen = True
        t_frozen = clock.now()
        assert wait_for(lambda: client.fault() is not None, 1.0, clock=clock)
        assert client.fault()[0] == "pose_stale"
        # stale_s (0.1 s) after the last frame, which came at most one period (10 ms) before
        assert 0.1 - 0.01 < clock.now() - t_frozen <= 0.1 + 0.005 + 1e-9
        srv.frozen, srv.tracking_valid = False, False
        assert wait_for(lambda: (client.fault() or ("",))[0] == "tracking_lost", 1.0, clock=clock)
    finally:
        client.close()
        srv.close()


def test_run_log_is_sysid_readable_and_survives_a_torn_line(tmp_path):
    path = tmp_path / "run.jsonl"
    log = RunLog(path, dt=0.1)
    for k in range(20):
        q = np.array([0.01 * k, 0.0, 0.0, 0.1, 0.0, 0.0])
        log.sample(q, [0.0, 2.0, 0.0, 2.0], 0.0, pulse_us=[1500, 1450, 1500, 1450])
        log.event("tx", seq=k)
    log.close()
    with open(path, "a") as fh:
        fh.write('{"t": 99, "x": ')  # a crash mid-line
    assert len(read_samples(path)) == 20
    assert len(read_events(path)) == 20
    path.write_text("".join(path.read_text().splitlines(keepends=True)[:21]))
    cols = read_log(path)
    assert cols["f2"][0] == 2.0 and len(cols["t"]) == 20
