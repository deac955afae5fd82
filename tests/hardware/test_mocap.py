"""Pose frames from Motive under faults and hostile input (issue 15): a non-finite pose, a
malformed packet, a frame forged by another host, the interface the sockets bind to. Real UDP
on 127.0.0.1 on the virtual clock (``conftest.clock``): the fake Motive and the client count
their datagrams in flight, so the stream's frames come at their simulated times whatever the
machine's load. The attacker's socket has no clock: what is asserted about its frames does not
depend on speed (real-time waits are bounds against hanging). Every wait has a deadline."""

from __future__ import annotations

import math
import socket
import struct

import numpy as np
import pytest

from .conftest import need_hw_extra, wait_for

need_hw_extra()
from transboat_gym.backends.hardware.mocap import FakeMotive, MocapClient  # noqa: E402

pytestmark = pytest.mark.timeout(60)
POSE = (0.5, -0.25, 0.2)


@pytest.fixture
def motive(clock):
    pose = {"value": POSE}
    srv = FakeMotive(lambda: pose["value"], rate_hz=100, clock=clock)
    client = MocapClient(srv.config(), clock=clock)
    try:
        assert wait_for(lambda: client.frames > 5 and srv.client is not None, 1.0, clock=clock)
        yield srv, client, pose
    finally:
        client.close()
        srv.close()


def _frames_go_on(client: MocapClient, more: int = 10) -> bool:
    """``more`` frames of the 100 Hz stream arrive within their time (+ 50 ms) on the clock."""
    n, clock = client.frames, client._clock
    return wait_for(lambda: client.frames >= n + more, more / 100 + 0.05, clock=clock)


@pytest.mark.parametrize("bad", [(math.nan, 0.0, 0.0), (0.0, math.inf, 0.0), (0.0, 0.0, math.nan)])
def test_a_non_finite_pose_frame_is_dropped_and_the_pose_stays_good(motive, bad, clock):
    srv, client, _ = motive
    srv.send_raw(srv.frame_bytes(*bad))
    assert wait_for(lambda: client.stats()["bad_poses"] >= 1, 0.05, clock=clock)
    assert _frames_go_on(client)
    q = client.latest()
    assert np.isfinite(q).all() and np.allclose(q[:3], POSE, atol=1e-5)
    assert client.fault() is None  # the stream goes on: no fault, the filter is not poisoned


def test_a_stream_of_non_finite_poses_is_pose_stale_not_nan(motive, clock):
    _, client, pose = motive
    pose["value"] = (math.nan, math.nan, math.nan)
    t0 = clock.now()
    assert wait_for(lambda: (client.fault() or ("",))[0] == "pose_stale", 1.0, clock=clock)
    assert clock.now() - t0 <= client.config.stale_s + 0.02  # stale_s after the last good one
    assert np.isfinite(client.latest()).all()
    pose["value"] = POSE  # Motive recovers: so does the pose
    assert wait_for(lambda: client.fault() is None, 0.05, clock=clock)
    assert np.allclose(client.latest()[:3], POSE, atol=1e-5)


def _garbage(srv: FakeMotive) -> list[bytes]:
    good = srv.frame_bytes(*POSE)
    wrong_size = good[:2] + struct.pack("<H", len(good)) + good[4:]
    short_body = struct.pack("<HH", 7, len(good) - 4 - 30) + good[4:-30]  # says it is short
    return [
        b"",
        b"\x07",
        good[:30],  # truncated
        wrong_size,
        short_body,
        struct.pack("<HH", 7, 8) + b"\xff" * 8,  # a frame claiming 2**32 - 1 marker sets
        struct.pack("<HH", 1, 3) + b"\xff\xfe\xfd",  # a server info that does not parse
        bytes(range(256)) * 4,
    ]


def test_malformed_packets_are_counted_and_the_receive_thread_survives(motive, clock):
    srv, client, _ = motive
    junk = _garbage(srv)
    for data in junk:
        srv.send_raw(data)
    # all read within one poll of 5 ms: time waits for datagrams in flight
    assert wait_for(lambda: client.stats()["malformed"] >= len(junk) - 1, 0.005, clock=clock)
    assert _frames_go_on(client, 20)  # still receiving
    assert client.fault() is None and np.allclose(client.latest()[:3], POSE, atol=1e-5)


def test_a_pose_forged_by_another_host_is_dropped(motive):
    srv, client, _ = motive
    attacker = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    attacker.bind(("127.0.0.1", 0))  # same machine, another port: not Motive
    try:
        forged = srv.frame_bytes(2.9, 2.9, 0.0)  # into the geofence
        for _ in range(50):
            for addr in client.local_addresses:
                attacker.sendto(forged, ("127.0.0.1", addr[1]))
        # real time: the attacker has no clock (a bound against hanging, not a measurement)
        assert wait_for(lambda: client.stats()["foreign"] >= 100, 10.0)
        assert _frames_go_on(client)
        assert np.allclose(client.latest()[:3], POSE, atol=1e-5)
    finally:
        attacker.close()


def test_the_sockets_bind_to_the_configured_interface_only(clock):
    srv = FakeMotive(lambda: POSE, rate_hz=100, clock=clock)
    try:
        client = MocapClient(srv.config(), clock=clock)
        try:
            assert [a for a, _ in client.local_addresses] == ["127.0.0.1", "127.0.0.1"]
        finally:
            client.close()
    finally:
        srv.close()


def test_a_nan_frame_mid_run_neither_stops_the_boat_nor_reaches_the_log(tmp_path, clock):
    import transboat_gym  # noqa: F401  (registers the ids)
    from transboat_gym.backends import make_hardware_env
    from transboat_gym.backends.hardware.twin import DigitalTwin
    from transboat_gym.sysid.logs import read_log

    log = tmp_path / "run.jsonl"
    with DigitalTwin(clock=clock) as twin:  # the default limits, on virtual time
        cfg = twin.config(log=log)
        env = make_hardware_env("TransBoat/Tracking-v0", cfg, reset_noise_m=0.0, clock=clock)
        try:
            env.reset(seed=0)
            a = np.zeros(env.action_space.shape, dtype=np.float32)
            for k in range(12):
                if k == 3:
                    twin.motive.send_raw(twin.motive.frame_bytes(math.nan, 0.0, math.nan))
                info = env.step(a)[-1]
                assert np.isfinite(info["q"]).all()
            env.reset(seed=1)  # re-arms: the pose was never poisoned
            env.step(a)
            backend = env.get_wrapper_attr("backend")
            assert backend.mocap.stats()["bad_poses"] >= 1
        finally:
            env.close()
    text = log.read_text()
    assert "NaN" not in text and "Infinity" not in text
    assert len(read_log(log)["t"]) == 15  # 2 resets, 13 steps


def test_in_multicast_the_data_socket_binds_to_the_group_not_every_interface(clock):
    from dataclasses import replace

    probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    probe.bind(("127.0.0.1", 0))
    port = probe.getsockname()[1]
    probe.close()
    srv = FakeMotive(lambda: POSE, rate_hz=100, clock=clock)
    try:
        cfg = replace(srv.config(), multicast="239.255.42.99", data_port=port)
        client = MocapClient(cfg, clock=clock)
        try:
            assert client.local_addresses == [
                ("127.0.0.1", client.local_addresses[0][1]),
                ("239.255.42.99", port),
            ]
            # the server's frames still come, on time
            assert wait_for(lambda: client.frames > 5, 0.1, clock=clock)
        finally:
            client.close()
    finally:
        srv.close()
