"""The docking magnet behind the ESP8266, over UDP: authenticated on/off, acknowledged, retried.

Request ``MAGNET <counter> <0|1> <mac>`` (ASCII, one datagram); the ESP8266 checks the MAC,
refuses a counter not above the last one it accepted (a replay), switches and answers
``ACK <counter> <0|1> <mac>`` with the state it now holds. ``mac``: the lowercase hex
HMAC-SHA256, under the shared key, of the text before it (``"MAGNET <counter> <0|1>"``,
``"ACK <counter> <0|1>"``). ``counter``: a decimal u64, the host's wall clock in microseconds at
the first command and one more than the last at least, so it grows across runs of the host too.

:class:`MagnetClient` sends to the configured board only and takes datagrams from it only (a
connected socket); an answer counts only with a valid MAC, the counter of one of this
command's tries and the state asked for. A request is sent again after ``timeout_s``, up to
``retries`` times; try ``k`` waits until ``k * timeout_s`` after the first was sent, ends fixed
in advance that no stream of junk extends, so the whole takes ``timeout_s * (retries + 1)`` at
most; then :class:`MagnetError`. :class:`MagnetEmulator` is that ESP8266 on 127.0.0.1
for tests (``drop`` loses the next requests, ``mute`` all of them). Wire format and key
handling: ``docs/hardware-protocol.md``.

Time: both take ``clock=`` (:mod:`.clock`, default the real monotonic clock); the client's
deadlines and waits and the emulator's thread run on it. On a :class:`~.clock.VirtualClock`
the datagrams in flight are counted (ledgers ``magnet:<board port>`` for the requests, kept by
the emulator, and ``magnet-ack:<client port>`` for the answers, kept by the client: the reader
of each direction registers it, every writer on that clock counts what it sends), so virtual
time never passes a datagram still on its way and the number of tries is the logic's, not the
machine's. The counter stays the host's wall clock in microseconds: it is a nonce that must
grow across runs, not a timer, and no deadline reads it.
"""

from __future__ import annotations

import hashlib
import hmac
import secrets
import socket
import time

from .clock import REAL, Clock

__all__ = [
    "MagnetClient",
    "MagnetEmulator",
    "MagnetError",
    "ack_ledger_key",
    "request_ledger_key",
    "sign",
    "signed",
    "verify",
]

MAX_COUNTER = 2**64 - 1
MAX_DATAGRAM = 256
POLL_S = 0.5  # the emulator looks for close() this often when no request comes [s]


def request_ledger_key(board_port: int) -> str:
    """The in-flight count of the requests to the emulator on ``board_port``."""
    return f"magnet:{int(board_port)}"


def ack_ledger_key(client_port: int) -> str:
    """The in-flight count of the answers to the client bound to ``client_port``."""
    return f"magnet-ack:{int(client_port)}"


class MagnetError(RuntimeError):
    """The magnet did not acknowledge; the message says how often it was asked."""


def sign(key: bytes, text: str) -> str:
    """The hex HMAC-SHA256 of ``text`` (ASCII) under ``key``."""
    return hmac.new(key, text.encode("ascii"), hashlib.sha256).hexdigest()


def signed(key: bytes, kind: str, counter: int, state: int) -> bytes:
    """The datagram ``<kind> <counter> <state> <mac>`` (``kind``: ``MAGNET`` or ``ACK``)."""
    text = f"{kind} {counter} {state}"
    return f"{text} {sign(key, text)}".encode("ascii")


def verify(key: bytes, kind: str, data: bytes) -> tuple[int, int] | None:
    """``(counter, state)`` of a well-formed datagram of ``kind`` with a valid MAC, else
    ``None`` (malformed, another kind, a wrong MAC: compared in constant time)."""
    try:
        parts = data.decode("ascii").split(" ")
    except UnicodeDecodeError:
        return None
    if len(parts) != 4 or parts[0] != kind or parts[2] not in ("0", "1"):
        return None
    if not (parts[1].isdigit() and len(parts[1]) <= 20 and int(parts[1]) <= MAX_COUNTER):
        return None
    if not hmac.compare_digest(parts[3], sign(key, " ".join(parts[:3]))):
        return None
    return int(parts[1]), int(parts[2])


class MagnetClient:
    """The magnet at ``host:port``; ``key``: the ESP8266's HMAC key (bytes, >= 16);
    ``clock``: the time of its deadlines and waits."""

    def __init__(
        self,
        host: str,
        port: int,
        *,
        key: bytes,
        timeout_s: float = 0.05,
        retries: int = 3,
        clock: Clock = REAL,
    ) -> None:
        if not isinstance(key, bytes) or len(key) < 16:
            raise ValueError("MagnetClient: key must be at least 16 bytes (the ESP8266's key)")
        self._key = key
        self._clock = clock
        self.timeout_s, self.retries = float(timeout_s), int(retries)
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self._sock.connect((host, int(port)))  # the kernel drops datagrams from anyone else
        except OSError as e:  # a name that does not resolve, a network that is not there
            self._sock.close()
            raise MagnetError(f"magnet at {host}:{port}: cannot reach it ({e})") from None
        self._sock.setblocking(False)  # every wait is the clock's
        self.addr = self._sock.getpeername()
        # answers on their way to us (a MagnetEmulator on this clock counts what it sends)
        self._acks_in = clock.ledger(ack_ledger_key(self._sock.getsockname()[1]), lambda: 0)
        self._counter = 0
        self.state: bool | None = None
        self.attempts = 0
        self.dropped = {"foreign": 0, "invalid": 0, "stale": 0}  # answers not taken, by why

    @property
    def counter(self) -> int:
        """The counter of the last request sent (0 before the first)."""
        return self._counter

    def _next_counter(self) -> int:
        self._counter = max(self._counter + 1, time.time_ns() // 1000)
        return self._counter

    def set(self, on: bool) -> int:
        """Switch the magnet; returns the tries it took. :class:`MagnetError` if none was
        acknowledged within ``timeout_s * (retries + 1)``."""
        want = int(bool(on))
        start = self._clock.now()
        sent: set[int] = set()
        requests_out = self._clock.ledger(request_ledger_key(self.addr[1]))  # an emulator's
        for tries in range(1, self.retries + 2):
            self.attempts += 1
            counter = self._next_counter()
            sent.add(counter)
            requests_out.add_sent(1)
            try:
                self._sock.send(signed(self._key, "MAGNET", counter, want))
            except OSError as e:
                requests_out.add_got(1)  # not sent: not in flight
                raise MagnetError(f"magnet at {self.addr}: send failed ({e})") from None
            # try k waits until start + k * timeout_s: fixed ends, which nothing received moves
            if self._wait_ack(sent, want, start + tries * self.timeout_s):
                self.state = bool(on)
                return tries
        raise MagnetError(
            f"magnet at {self.addr[0]}:{self.addr[1]} did not acknowledge "
            f"{'on' if on else 'off'} after {self.retries + 1} tries of {self.timeout_s} s"
        )

    def _wait_ack(self, sent: set[int], want: int, deadline: float) -> bool:
        """Wait until ``deadline`` for a valid answer to one of the counters ``sent``; junk,
        foreign or stale datagrams are dropped and do not extend the wait."""
        while True:
            left = deadline - self._clock.now()  # checked before every datagram: a flood too
            if left <= 0:
                return False
            try:
                data, addr = self._sock.recvfrom(MAX_DATAGRAM)
            except (BlockingIOError, InterruptedError):
                self._clock.wait(None, left, fds=(self._sock,))
                continue
            except OSError:  # an ICMP "port unreachable" from an earlier send: wait on
                continue
            self._acks_in.add_got(1)
            if addr != self.addr:
                self.dropped["foreign"] += 1
                continue
            ack = verify(self._key, "ACK", data)
            if ack is None:
                self.dropped["invalid"] += 1
            elif ack[0] not in sent:
                self.dropped["stale"] += 1
            else:
                return ack[1] == want

    def close(self) -> None:
        self._acks_in.close()  # answers still coming are no longer waited for
        self._sock.close()


class MagnetEmulator:
    """The ESP8266's UDP service on ``127.0.0.1:<port>``: checks the MAC under ``key`` (a
    random one by default) and refuses replays. ``refused``: requests refused (malformed,
    unauthenticated, replayed). ``clock``: the time its thread waits on.

    On a virtual clock it counts every datagram it receives (ledger
    :func:`request_ledger_key`); a test that sends to it from a socket of its own counts its
    sends there too (``clock.ledger(request_ledger_key(em.port)).add_sent(1)``)."""

    def __init__(self, key: str | None = None, clock: Clock = REAL) -> None:
        self.key = key if key is not None else secrets.token_hex(16)
        self._key = self.key.encode("utf-8")
        self._clock = clock
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._sock.bind(("127.0.0.1", 0))
        self._sock.setblocking(False)
        self.port = self._sock.getsockname()[1]
        self._requests_in = clock.ledger(request_ledger_key(self.port), lambda: 0)
        self.on = False
        self.drop = 0
        self.mute = False
        self.requests = 0
        self.refused = 0
        self.last_counter = 0
        self._stop = clock.event()
        self._thread = clock.thread(self._run, "magnet-emulator")
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                data, addr = self._sock.recvfrom(MAX_DATAGRAM)
            except (BlockingIOError, InterruptedError):
                self._clock.wait(self._stop, POLL_S, fds=(self._sock,))
                continue
            except OSError:
                return
            self._requests_in.add_got(1)
            self.requests += 1
            if self.mute:
                continue
            if self.drop > 0:  # lost on the way: never reached the board
                self.drop -= 1
                continue
            req = verify(self._key, "MAGNET", data)
            if req is None or req[0] <= self.last_counter:
                self.refused += 1
                continue
            self.last_counter = req[0]
            self.on = req[1] == 1
            acks_out = self._clock.ledger(ack_ledger_key(addr[1]))  # a client on this clock
            acks_out.add_sent(1)
            try:
                self._sock.sendto(signed(self._key, "ACK", req[0], req[1]), addr)
            except OSError:
                acks_out.add_got(1)  # not sent: not in flight

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)
        self._requests_in.close()
        self._sock.close()
