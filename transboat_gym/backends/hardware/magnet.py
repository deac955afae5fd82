"""The docking magnet behind the ESP8266, over UDP: on/off with acknowledgement and retry.

Request ``MAGNET <seq> <0|1>`` (ASCII, one datagram); the ESP8266 switches and answers
``ACK <seq> <0|1>`` with the state it now holds. A request not acknowledged within
``timeout_s`` is sent again, up to ``retries`` times; then :class:`MagnetError`. Stale or
foreign answers (another ``seq``) are ignored. :class:`MagnetEmulator` is that ESP8266 on
127.0.0.1 for tests (``drop`` loses the next requests, ``mute`` all of them).
"""

from __future__ import annotations

import socket
import threading

__all__ = ["MagnetClient", "MagnetEmulator", "MagnetError"]


class MagnetError(RuntimeError):
    """The magnet did not acknowledge; the message says how often it was asked."""


class MagnetClient:
    def __init__(self, host: str, port: int, *, timeout_s: float = 0.05, retries: int = 3) -> None:
        self.addr = (host, int(port))
        self.timeout_s, self.retries = float(timeout_s), int(retries)
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._sock.settimeout(self.timeout_s)
        self._seq = 0
        self.state: bool | None = None
        self.attempts = 0

    def set(self, on: bool) -> int:
        """Switch the magnet; returns the attempts it took. :class:`MagnetError` if none was
        acknowledged."""
        self._seq = (self._seq + 1) % 65536
        want = f"{int(bool(on))}"
        msg = f"MAGNET {self._seq} {want}".encode()
        for attempt in range(1, self.retries + 2):
            self.attempts += 1
            try:
                self._sock.sendto(msg, self.addr)
            except OSError as e:
                raise MagnetError(f"magnet at {self.addr}: send failed ({e})") from None
            if self._wait_ack(want):
                self.state = bool(on)
                return attempt
        raise MagnetError(
            f"magnet at {self.addr[0]}:{self.addr[1]} did not acknowledge "
            f"{'on' if on else 'off'} after {self.retries + 1} tries of {self.timeout_s} s"
        )

    def _wait_ack(self, want: str) -> bool:
        while True:
            try:
                data, _ = self._sock.recvfrom(256)
            except TimeoutError:
                return False
            except OSError:
                return False
            parts = data.decode("ascii", "replace").split()
            if len(parts) == 3 and parts[0] == "ACK" and parts[1] == str(self._seq):
                return parts[2] == want

    def close(self) -> None:
        self._sock.close()


class MagnetEmulator:
    """The ESP8266's UDP service on ``127.0.0.1:<port>``."""

    def __init__(self) -> None:
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._sock.bind(("127.0.0.1", 0))
        self._sock.settimeout(0.05)
        self.port = self._sock.getsockname()[1]
        self.on = False
        self.drop = 0
        self.mute = False
        self.requests = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="magnet-emulator", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                data, addr = self._sock.recvfrom(256)
            except TimeoutError:
                continue
            except OSError:
                return
            self.requests += 1
            parts = data.decode("ascii", "replace").split()
            if len(parts) != 3 or parts[0] != "MAGNET" or parts[2] not in ("0", "1"):
                continue
            if self.mute:
                continue
            if self.drop > 0:
                self.drop -= 1
                continue
            self.on = parts[2] == "1"
            self._sock.sendto(f"ACK {parts[1]} {parts[2]}".encode(), addr)

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)
        self._sock.close()
