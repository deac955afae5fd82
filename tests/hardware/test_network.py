"""The magnet's UDP link under hostile input (issue 15): answers from another host, a stream of
junk, forged or replayed commands, a missing key, a dead magnet. Real UDP on 127.0.0.1 on the
virtual clock (``conftest.clock``): the client, the emulator and the test's fake boards count
their datagrams in flight, so the number of tries and when they end are the logic's, whatever
the machine's load. An attacker socket with no clock sends in real time; what the tests assert
about it does not depend on how fast it runs. Every wait has a deadline."""

from __future__ import annotations

import socket
import threading

import numpy as np
import pytest

from transboat_gym.backends.hardware import magnet as mg
from transboat_gym.backends.hardware.magnet import MagnetClient, MagnetEmulator, MagnetError

from .conftest import wait_for

pytestmark = pytest.mark.timeout(60)
KEY = b"k" * 16


@pytest.fixture
def board(clock):
    em = MagnetEmulator(clock=clock)
    client = MagnetClient(
        "127.0.0.1", em.port, key=em.key.encode(), timeout_s=0.05, retries=3, clock=clock
    )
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


def _to_board(clock, sock: socket.socket, data: bytes, port: int) -> None:
    """Send ``data`` to the emulator on ``port``, counted in flight like the client's."""
    clock.ledger(mg.request_ledger_key(port)).add_sent(1)
    sock.sendto(data, ("127.0.0.1", port))


class _Stream:
    """``send()`` from a plain thread every 5 ms of real time until stopped (at most
    ``cap_s``): an attacker with no clock."""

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


class _FakeBoard:
    """A board at a socket of its own, a thread on ``clock``: ``answer(data) -> [datagrams]``
    for each request; ``junk_every_s`` also sends junk that often until ``junk_until_s``.
    What it sends is counted in flight in the client's ledger."""

    def __init__(self, clock, answer=None, junk_every_s=None, junk_until_s=2.0) -> None:
        self.clock, self.answer = clock, answer
        self.junk_every_s, self.junk_until_s = junk_every_s, junk_until_s
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.setblocking(False)
        self.port = self.sock.getsockname()[1]
        self.peer = None
        self.requests, self.junk = 0, 0
        self._stop = clock.event()
        self._thread = None

    def start(self, client: MagnetClient) -> None:
        self.peer = ("127.0.0.1", _client_port(client))
        self._thread = self.clock.thread(self._run, "fake-board")
        self._thread.start()

    def _send(self, data: bytes) -> None:
        self.clock.ledger(mg.ack_ledger_key(self.peer[1])).add_sent(1)
        self.sock.sendto(data, self.peer)

    def _run(self) -> None:
        clock, t0 = self.clock, self.clock.now()
        next_junk = t0
        while not self._stop.is_set():
            try:
                data = self.sock.recv(256)
            except BlockingIOError:
                data = None
            if data is not None:
                self.requests += 1
                for out in self.answer(data) if self.answer else ():
                    self._send(out)
                continue
            wait_s = 1.0
            if self.junk_every_s is not None and clock.now() - t0 < self.junk_until_s:
                if clock.now() >= next_junk:
                    self._send(b"junk")
                    self.junk += 1
                    next_junk += self.junk_every_s
                wait_s = max(0.0, next_junk - clock.now())
            clock.wait(self._stop, wait_s, fds=(self.sock,))

    def close(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
        self.sock.close()


def test_an_ack_from_another_host_is_not_taken(board, clock):
    em, client, attacker = board
    em.mute = True  # the board is dead; someone else answers for it
    port = _client_port(client)

    def forge():
        seq = client.counter
        for text in (f"ACK {seq} 1", f"ACK {seq} 1 {'0' * 64}"):
            attacker.sendto(text.encode(), ("127.0.0.1", port))

    with _Stream(forge) as stream:
        assert wait_for(lambda: stream.sent > 3, 10.0)  # the attacker is sending
        t0 = clock.now()
        with pytest.raises(MagnetError, match="did not acknowledge on after 4 tries"):
            client.set(True)
        assert clock.now() - t0 == pytest.approx(4 * 0.05)  # its own 4 tries, no more
    assert client.state is None and not em.on
    assert client.dropped["foreign"] == 0  # the kernel never handed them to the socket
    assert wait_for(lambda: em.requests == 4, 1.0, clock=clock)


def test_a_stream_of_junk_does_not_keep_set_waiting(clock):
    """Junk from the board's own address every 5 ms (was: every datagram restarted the wait,
    so a stream every 30 ms kept ``set()`` waiting as long as it lasted, here 2 s)."""
    fake = _FakeBoard(clock, junk_every_s=0.005, junk_until_s=2.0)
    client = MagnetClient("127.0.0.1", fake.port, key=KEY, timeout_s=0.05, retries=3, clock=clock)
    try:
        fake.start(client)
        assert wait_for(lambda: fake.junk > 3, 1.0, clock=clock)
        t0 = clock.now()
        with pytest.raises(MagnetError, match="after 4 tries"):
            client.set(True)
        assert clock.now() - t0 == pytest.approx(4 * 0.05)  # the fixed ends, junk or not
        assert fake.requests == 4 and client.dropped["invalid"] >= 30  # junk came all along
        assert clock.now() - t0 < fake.junk_until_s  # given up while the junk still came
    finally:
        client.close()
        fake.close()


def test_forged_answers_from_the_board_address_are_refused(clock):
    """Even from the board's address and port (a spoofed source), an answer needs the MAC."""

    def answer_wrongly(data: bytes) -> list[bytes]:
        counter = int(data.split()[1])
        return [
            f"ACK {counter} 1 {'0' * 64}".encode(),  # right counter, no key
            mg.signed(b"x" * 16, "ACK", counter, 1),  # another key
            mg.signed(KEY, "ACK", 1, 1),  # a valid MAC on a counter this command never sent
        ]

    fake = _FakeBoard(clock, answer_wrongly)
    client = MagnetClient("127.0.0.1", fake.port, key=KEY, timeout_s=0.05, clock=clock)
    try:
        fake.start(client)
        with pytest.raises(MagnetError, match="after 4 tries"):
            client.set(True)
        assert fake.requests == 4 and client.state is None
        assert client.dropped == {"foreign": 0, "invalid": 8, "stale": 4}
    finally:
        client.close()
        fake.close()


def test_the_board_refuses_unauthenticated_and_replayed_commands(board, clock):
    em, client, attacker = board
    port = em.port
    _to_board(clock, attacker, b"MAGNET 99999999999999 1", port)  # the old, unsigned format
    _to_board(clock, attacker, mg.signed(b"wrong key 123456", "MAGNET", 2**60, 1), port)
    assert wait_for(lambda: em.refused >= 2, 1.0, clock=clock) and not em.on
    assert client.set(True) == 1 and em.on
    key = em.key.encode()
    captured = mg.signed(key, "MAGNET", client.counter, 1)  # what a sniffer saw go by
    assert client.set(False) == 1 and not em.on
    refused = em.refused
    _to_board(clock, attacker, captured, port)  # replayed: its counter is not above the last
    _to_board(clock, attacker, mg.signed(key, "MAGNET", client.counter - 5, 1), port)
    assert wait_for(lambda: em.refused >= refused + 2, 1.0, clock=clock)
    assert not em.on and em.refused == refused + 2
    assert client.set(True) == 1 and em.on  # the real host goes on


def test_acks_match_the_command_and_retries_still_work(board, clock):
    em, client, _ = board
    assert client.set(True) == 1 and em.on
    em.drop = 2
    t0 = clock.now()
    assert client.set(False) == 3 and not em.on  # two requests lost: the third is answered
    assert 2 * 0.05 <= clock.now() - t0 < 3 * 0.05  # within the third try's window
    assert em.last_counter == client.counter and em.requests == 4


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


def test_a_missing_key_is_a_config_error_naming_where_to_put_it(monkeypatch, clock):
    make_hardware_env, _, DigitalTwin = _hw()
    monkeypatch.delenv("TRANSBOAT_MAGNET_KEY", raising=False)
    with DigitalTwin(magnet=True, clock=clock) as twin:  # the default limits, virtual time
        cfg = twin.config()
        cfg["magnet"] = {k: v for k, v in cfg["magnet"].items() if k != "key"}
        with pytest.raises(ValueError, match=r"magnet\.key.*TRANSBOAT_MAGNET_KEY"):
            make_hardware_env("TransBoat/Docking-v0", cfg, clock=clock)
        monkeypatch.setenv("TRANSBOAT_MAGNET_KEY", twin.magnet.key)  # the key from the env
        env = make_hardware_env("TransBoat/Docking-v0", cfg, clock=clock)
        try:
            env.reset(seed=0)
            a = np.zeros(env.action_space.shape, dtype=np.float32)
            a[-1] = 1.0
            env.step(a)
            assert twin.magnet.on
        finally:
            env.close()


def test_a_dead_magnet_is_a_magnet_fault_not_a_step_timeout(clock):
    make_hardware_env, HardwareFault, DigitalTwin = _hw()
    with DigitalTwin(time_scale=2.0, magnet=True, clock=clock) as twin:
        cfg = twin.config()  # the step timeout: 3 control periods of 0.05 s, 0.15 s
        env = make_hardware_env("TransBoat/Docking-v0", cfg, clock=clock)
        try:
            env.reset(seed=0)
            twin.magnet.mute = True  # the ESP8266 died
            a = np.zeros(env.action_space.shape, dtype=np.float32)
            a[-1] = 1.0
            t0 = clock.now()
            with pytest.raises(HardwareFault) as info:
                env.step(a)
            assert info.value.fault.value == "magnet", info.value
            assert clock.now() - t0 == pytest.approx(2 * 0.03)  # its 2 tries of 30 ms, no more
            assert twin.magnet.requests >= 2
            board = twin.thruster_board
            assert wait_for(lambda: board.pulse_us == (1500,) * 4, 0.1, clock=clock)
        finally:
            env.close()


def test_magnet_tries_that_outlast_the_step_timeout_are_refused_at_start(clock):
    make_hardware_env, _, DigitalTwin = _hw()
    with DigitalTwin(time_scale=2.0, magnet=True, clock=clock) as twin:  # step timeout 0.15 s
        cfg = twin.config()
        cfg["magnet"] = {**cfg["magnet"], "timeout_s": 0.05, "retries": 3}  # 0.2 s
        with pytest.raises(ValueError, match=r"2/3 of safety\.step_timeout_s"):
            make_hardware_env("TransBoat/Docking-v0", cfg, clock=clock)


def test_the_signed_request_matches_the_protocol_doc_vector():
    want = b"MAGNET 1 1 b553003e9864279fe762798f99ddb28e2a4a4615c08833c4373d793f8724fe02"
    assert mg.signed(b"0123456789abcdef", "MAGNET", 1, 1) == want
    assert mg.verify(b"0123456789abcdef", "MAGNET", want) == (1, 1)
    assert mg.verify(b"0123456789abcdef", "ACK", want) is None  # a request is not an answer
    assert mg.verify(b"0123456789abcdeF", "MAGNET", want) is None


def test_a_magnet_host_that_does_not_resolve_is_a_magnet_error():
    with pytest.raises(MagnetError, match=r"no-such-host\.invalid:4210: cannot reach it"):
        MagnetClient("no-such-host.invalid", 4210, key=b"k" * 16)
