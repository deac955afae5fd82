"""One serial link to a board, through ``serial.serial_for_url``: ``/dev/ttyACM0``, a pty path,
``socket://host:port`` and ``loop://`` are interchangeable.

Opening a Mega's USB port pulses DTR, which resets the board into its bootloader for about
1.5 s; frames sent then are lost. The firmware announces itself when it starts with one
unsolicited TELEMETRY (``ack_seq`` 0, disarmed, neutral), so for a device path the link waits
for that first telemetry, at most ``reset_wait_s`` (3 s by default), instead of sleeping a
fixed time; whatever the bootloader printed is dropped by the decoder. If no announcement comes
(a board whose DTR reset is disabled keeps running and says nothing), one HEARTBEAT probe must
be answered within :data:`PROBE_S`, else :class:`LinkError`. Nothing is sent before that, so
no byte reaches the bootloader. For other URLs (``socket://``, ``loop://``, an emulator's
pty: no DTR) the link does not wait. Every read and write has a timeout; a failure of the port
is a :class:`LinkError` naming it.
"""

from __future__ import annotations

import threading
from typing import Any

from .clock import REAL, Clock
from .protocol import Decoder, Heartbeat, Message, Telemetry, encode_frame

__all__ = ["DEFAULT_BAUDRATE", "MEGA_RESET_WAIT_S", "PROBE_S", "BoardLink", "LinkError"]

DEFAULT_BAUDRATE = 115200
#: Longest wait for the firmware's boot announcement after a DTR reset [s] (the Mega's
#: bootloader takes about 1.5 s, then the firmware sends its first telemetry at once).
MEGA_RESET_WAIT_S = 3.0
#: How long a board that did not announce itself has to answer one HEARTBEAT [s].
PROBE_S = 0.3


class LinkError(RuntimeError):
    """The serial link failed (port gone, write timed out); the message names the link."""


class BoardLink:
    """Frames to and from one board.

    Args:
        url: anything ``serial.serial_for_url`` opens.
        name: the board's name in messages and logs.
        baudrate: [baud].
        timeout_s: read timeout [s]; write_timeout_s: write timeout [s].
        reset_wait_s: longest wait for the board's first telemetry after opening [s];
            ``None``: :data:`MEGA_RESET_WAIT_S` for a device path, 0 (no wait) for a URL with a
            scheme (``socket://``, ``loop://``) or a pty of an emulator (``/dev/pts/``).

    ``clock``: the time of the waits (default real; a ``VirtualClock`` in tests, for which
    the link counts its bytes in the clock's ledgers of the pty, see ``clock.Ledger``).

    ``boot_telemetry`` is the board's first telemetry (``None`` when the link did not wait) and
    ``boot_s`` how long the wait took [s].
    """

    def __init__(
        self,
        url: str,
        name: str = "board",
        *,
        baudrate: int = DEFAULT_BAUDRATE,
        timeout_s: float = 0.005,
        write_timeout_s: float = 0.1,
        reset_wait_s: float | None = None,
        clock: Clock = REAL,
    ) -> None:
        import serial  # the hw extra

        self.url, self.name = url, name
        self._clock = clock
        self._timeout_s = float(timeout_s)
        self._tx = clock.ledger(f"{url}>board")  # what we write, until the board can read it
        self._rx = clock.ledger(f"{url}>host")  # what the board wrote, until we read it
        self._seq = 0
        # re-entrant: the SIGINT handler sends neutral from the main thread, which may be
        # interrupted inside send()
        self._lock = threading.RLock()
        self.decoder = Decoder()
        try:
            self._port: Any = serial.serial_for_url(
                url, baudrate=baudrate, timeout=timeout_s, write_timeout=write_timeout_s
            )
        except (serial.SerialException, OSError, ValueError) as e:
            raise LinkError(f"{name}: cannot open {url!r} ({e})") from None
        self._rx.resync()  # opening the port flushed what the board had sent before
        fd = getattr(self._port, "fd", None)
        self._fd: int | None = fd if isinstance(fd, int) else None
        if reset_wait_s is None:
            reset_wait_s = (
                0.0 if ("://" in url or url.startswith("/dev/pts/")) else MEGA_RESET_WAIT_S
            )
        self.boot_telemetry: Telemetry | None = None
        self.boot_s = 0.0
        if reset_wait_s > 0:
            try:
                self._await_boot(reset_wait_s)
            except BaseException:
                self.close()
                raise
        else:
            try:
                self._port.reset_input_buffer()
                self._rx.resync()
            except (serial.SerialException, OSError, TypeError):
                pass

    def _first_telemetry(self, deadline: float) -> Telemetry | None:
        while self._clock.now() < deadline:
            for _, msg in self.receive():
                if isinstance(msg, Telemetry):
                    return msg
        return None

    def _await_boot(self, timeout_s: float) -> None:
        t0 = self._clock.now()
        tel = self._first_telemetry(t0 + timeout_s)
        if tel is None:  # not reset (no DTR): a running board answers a probe
            self.send(Heartbeat())
            tel = self._first_telemetry(self._clock.now() + PROBE_S)
        self.boot_s = self._clock.now() - t0
        if tel is None:
            raise LinkError(
                f"{self.name} ({self.url}): no telemetry within {timeout_s} s of opening (the "
                f"DTR reset) nor an answer to a HEARTBEAT within {PROBE_S} s; is the firmware "
                "flashed and the baud rate right?"
            )
        self.boot_telemetry = tel

    def send(self, msg: Message) -> int:
        """Send ``msg``; returns its sequence number. :class:`LinkError` on failure/timeout."""
        import serial

        with self._lock:
            self._seq = (self._seq + 1) & 0xFFFF
            seq = self._seq
            frame = encode_frame(msg, seq)
            self._tx.add_sent(len(frame))
            try:
                self._port.write(frame)
            except (serial.SerialException, OSError) as e:
                raise LinkError(f"{self.name} ({self.url}): write failed ({e})") from None
        return seq

    def write_raw(self, data: bytes) -> None:
        """Bytes as they are (fault injection in tests)."""
        import serial

        self._tx.add_sent(len(data))
        try:
            self._port.write(data)
        except (serial.SerialException, OSError) as e:
            raise LinkError(f"{self.name} ({self.url}): write failed ({e})") from None

    def receive(self) -> list[tuple[int, Message]]:
        """Frames that arrived (waits up to the read timeout for the first byte, on the clock)."""
        import serial

        try:
            n = self._port.in_waiting
            if self._fd is None:  # no descriptor (loop://): the port's own read timeout
                data = self._port.read(max(1, n))
            else:
                if n == 0 and self._clock.wait(None, self._timeout_s, fds=(self._fd,)):
                    # readable: data, or a dead line, whose read then fails as it should
                    n = max(1, self._port.in_waiting)
                data = self._port.read(n) if n else b""
        except (serial.SerialException, OSError, TypeError, ValueError) as e:
            raise LinkError(f"{self.name} ({self.url}): read failed ({e})") from None
        self._rx.add_got(len(data))
        return self.decoder.feed(data) if data else []

    def close(self) -> None:
        try:
            self._port.close()
        except Exception:  # closing a dead port must not mask the fault being handled
            pass
