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
import time
from typing import Any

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
    ) -> None:
        import serial  # the hw extra

        self.url, self.name = url, name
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
            except (serial.SerialException, OSError):
                pass

    def _first_telemetry(self, deadline: float) -> Telemetry | None:
        while time.monotonic() < deadline:
            for _, msg in self.receive():
                if isinstance(msg, Telemetry):
                    return msg
        return None

    def _await_boot(self, timeout_s: float) -> None:
        t0 = time.monotonic()
        tel = self._first_telemetry(t0 + timeout_s)
        if tel is None:  # not reset (no DTR): a running board answers a probe
            self.send(Heartbeat())
            tel = self._first_telemetry(time.monotonic() + PROBE_S)
        self.boot_s = time.monotonic() - t0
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
            try:
                self._port.write(encode_frame(msg, seq))
            except (serial.SerialException, OSError) as e:
                raise LinkError(f"{self.name} ({self.url}): write failed ({e})") from None
        return seq

    def write_raw(self, data: bytes) -> None:
        """Bytes as they are (fault injection in tests)."""
        import serial

        try:
            self._port.write(data)
        except (serial.SerialException, OSError) as e:
            raise LinkError(f"{self.name} ({self.url}): write failed ({e})") from None

    def receive(self) -> list[tuple[int, Message]]:
        """Frames that arrived (waits up to the read timeout for the first byte)."""
        import serial

        try:
            n = self._port.in_waiting
            data = self._port.read(max(1, n))
        except (serial.SerialException, OSError, TypeError) as e:
            raise LinkError(f"{self.name} ({self.url}): read failed ({e})") from None
        return self.decoder.feed(data) if data else []

    def close(self) -> None:
        try:
            self._port.close()
        except Exception:  # closing a dead port must not mask the fault being handled
            pass
