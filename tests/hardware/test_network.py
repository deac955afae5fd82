"""The magnet's UDP link under hostile input (issue 15): answers from another host, a stream of
junk, forged or replayed commands, a missing key, a dead magnet. Real UDP on 127.0.0.1, an
attacker socket on another port; every wait has a deadline."""

from __future__ import annotations

import socket
import threading

import numpy as np
import pytest

from transboat_gym.backends.hardware import magnet as mg
from transboat_gym.backends.hardware.magnet import MagnetClient, MagnetEmulator, MagnetError

from .conftest import wait_for

pytestmark = pytest.mark.timeout(60)


@pytest.fixture
def board():
    em = MagnetEmulator()
    client = MagnetClient("127.0.0.1", em.port, key=em.key.encode(), timeout_s=0.05, retries=3)
    attacker = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    attacker.bind(("127.0.0.1", 0))
    try:
        yield em, client, attacker
    finally:
        attacker.close()
        client.close()
        em.close()


def _client_port(client: MagnetClient) -> int:
    return client._sock.getsockname()[1]


class _Stream:
    """``send()`` from a thread every 5 ms until stopped (at most ``cap_s``)."""

    def __init__(self, send, cap_s: float = 20.0) -> None:
        self._send, self._stop, self.sent = send, threading.Event(), 0
        self.capped = False
        self._cap_s = cap_s
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        timer = threading.Timer(self._cap_s, self._cap)
        timer.start()
        while not self._stop.wait(0.005):
            try:
                self._send()
                self.sent += 1
            except OSError:
                pass
        timer.cancel()

    def _cap(self) -> None:
        self.capped = True
        self._stop.set()

    def __enter__(self) -> _Stream:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join(timeout=5.0)


def test_an_ack_from_another_host_is_not_taken(board):
    em, client, attacker = board
    em.mute = True  # the board is dead; someone else answers for it
    port = _client_port(client)

    def forge():
        seq = getattr(client, "counter", getattr(client, "_seq", 0))
        for text in (f"ACK {seq} 1", f"ACK {seq} 1 {'0' * 64}"):
            attacker.sendto(text.encode(), ("127.0.0.1", port))

    with _Stream(forge) as stream:
        assert wait_for(lambda: stream.sent > 3, 10.0)
        with pytest.raises(MagnetError, match="did not acknowledge on"):
            client.set(True)
    assert client.state is None and not em.on


def test_a_stream_of_junk_does_not_keep_set_waiting(board):
    em, client, attacker = board
    em.mute = True
    port = _client_port(client)
    with _Stream(lambda: attacker.sendto(b"junk", ("127.0.0.1", port))) as stream:
        assert wait_for(lambda: stream.sent > 3, 10.0)
        with pytest.raises(MagnetError, match="after 4 tries"):
            client.set(True)
        assert not stream.capped  # set() gave up while the junk still came


def test_forged_answers_from_the_board_address_are_refused():
    """Even from the board's address and port (a spoofed source), an answer needs the MAC."""
    fake = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    fake.bind(("127.0.0.1", 0))
    fake.settimeout(0.01)
    client = MagnetClient("127.0.0.1", fake.getsockname()[1], key=b"k" * 16, timeout_s=0.05)

    def answer_wrongly():
        try:
            data, addr = fake.recvfrom(256)
        except TimeoutError:
            return
        counter = data.split()[1].decode()
        fake.sendto(f"ACK {counter} 1 {'0' * 64}".encode(), addr)  # right counter, no key
        fake.sendto(mg.signed(b"x" * 16, "ACK", int(counter), 1), addr)  # another key
        fake.sendto(mg.signed(b"k" * 16, "ACK", int(counter) - 1, 1), addr)  # another try's

    try:
        with _Stream(answer_wrongly):
            with pytest.raises(MagnetError):
                client.set(True)
        assert client.dropped["invalid"] >= 2 and client.state is None
    finally:
        client.close()
        fake.close()


def test_the_board_refuses_unauthenticated_and_replayed_commands(board):
    em, client, attacker = board
    addr = ("127.0.0.1", em.port)
    attacker.sendto(b"MAGNET 99999999999999 1", addr)  # the old, unsigned format
    attacker.sendto(mg.signed(b"wrong key 123456", "MAGNET", 2**60, 1), addr)
    assert wait_for(lambda: em.refused >= 2, 10.0) and not em.on
    assert client.set(True) == 1 and em.on
    key = em.key.encode()
    captured = mg.signed(key, "MAGNET", client.counter, 1)  # what a sniffer saw go by
    assert client.set(False) == 1 and not em.on
    refused = em.refused
    attacker.sendto(captured, addr)  # replayed: its counter is not above the last one
    attacker.sendto(mg.signed(key, "MAGNET", client.counter - 5, 1), addr)
    assert wait_for(lambda: em.refused >= refused + 2, 10.0)
    assert not em.on
    assert client.set(True) == 1 and em.on  # the real host goes on


def test_acks_match_the_command_and_retries_still_work(board):
    em, client, _ = board
    assert client.set(True) == 1 and em.on
    em.drop = 2
    assert client.set(False) == 3 and not em.on
    assert em.last_counter == client.counter


def test_the_client_takes_answers_only_from_the_configured_board(board):
    _, client, _ = board
    assert client._sock.getpeername() == client.addr  # connected: the kernel filters sources


# ---------------------------------------------------------------- through the backend
def _hw():
    from .conftest import need_hw_extra

    need_hw_extra()
    import transboat_gym  # noqa: F401  (registers the ids)
    from transboat_gym.backends import make_hardware_env
    from transboat_gym.backends.hardware import HardwareFault
    from transboat_gym.backends.hardware.twin import DigitalTwin

    return make_hardware_env, HardwareFault, DigitalTwin


def test_a_missing_key_is_a_config_error_naming_where_to_put_it(monkeypatch):
    make_hardware_env, _, DigitalTwin = _hw()
    monkeypatch.delenv("TRANSBOAT_MAGNET_KEY", raising=False)
    with DigitalTwin(time_scale=2.0, magnet=True) as twin:
        cfg = twin.config(safety={"step_timeout_s": 1.0, "link_timeout_s": 0.25})
        cfg["mocap"] = {**cfg["mocap"], "stale_s": 0.5}  # limits no loaded machine reaches
        cfg["magnet"] = {k: v for k, v in cfg["magnet"].items() if k != "key"}
        with pytest.raises(ValueError, match=r"magnet\.key.*TRANSBOAT_MAGNET_KEY"):
            make_hardware_env("TransBoat/Docking-v0", cfg)
        monkeypatch.setenv("TRANSBOAT_MAGNET_KEY", twin.magnet.key)  # the key from the env
        env = make_hardware_env("TransBoat/Docking-v0", cfg)
        try:
            env.reset(seed=0)
            a = np.zeros(env.action_space.shape, dtype=np.float32)
            a[-1] = 1.0
            env.step(a)
            assert twin.magnet.on
        finally:
            env.close()


def test_a_dead_magnet_is_a_magnet_fault_not_a_step_timeout():
    make_hardware_env, HardwareFault, DigitalTwin = _hw()
    with DigitalTwin(time_scale=2.0, magnet=True) as twin:
        cfg = twin.config(safety={"link_timeout_s": 0.25})  # the step timeout stays 0.15 s
        cfg["mocap"] = {**cfg["mocap"], "stale_s": 0.5}
        env = make_hardware_env("TransBoat/Docking-v0", cfg)
        try:
            env.reset(seed=0)
            twin.magnet.mute = True  # the ESP8266 died
            a = np.zeros(env.action_space.shape, dtype=np.float32)
            a[-1] = 1.0
            with pytest.raises(HardwareFault) as info:
                env.step(a)
            assert info.value.fault.value == "magnet", info.value
            assert wait_for(lambda: twin.thruster_board.pulse_us == (1500,) * 4, 5.0)
        finally:
            env.close()


def test_magnet_tries_that_outlast_the_step_timeout_are_refused_at_start():
    make_hardware_env, _, DigitalTwin = _hw()
    with DigitalTwin(time_scale=2.0, magnet=True) as twin:  # step timeout 0.15 s
        cfg = twin.config()
        cfg["magnet"] = {**cfg["magnet"], "timeout_s": 0.05, "retries": 3}  # 0.2 s
        with pytest.raises(ValueError, match=r"2/3 of safety\.step_timeout_s"):
            make_hardware_env("TransBoat/Docking-v0", cfg)


def test_the_signed_request_matches_the_protocol_doc_vector():
    want = b"MAGNET 1 1 b553003e9864279fe762798f99ddb28e2a4a4615c08833c4373d793f8724fe02"
    assert mg.signed(b"0123456789abcdef", "MAGNET", 1, 1) == want
    assert mg.verify(b"0123456789abcdef", "MAGNET", want) == (1, 1)
    assert mg.verify(b"0123456789abcdef", "ACK", want) is None  # a request is not an answer
    assert mg.verify(b"0123456789abcdeF", "MAGNET", want) is None


def test_a_magnet_host_that_does_not_resolve_is_a_magnet_error():
    with pytest.raises(MagnetError, match=r"no-such-host\.invalid:4210: cannot reach it"):
        MagnetClient("no-such-host.invalid", 4210, key=b"k" * 16)
