"""One serial link to a board, through ``serial.serial_for_url``: ``/dev/ttyACM0``, a pty path,
``socket://host:port`` and ``loop://`` are interchangeable.

Opening a Mega's USB port pulses DTR, which resets the board into its bootloader for about
1.5 s; frames sent then are lost. For a device path the link waits ``reset_wait_s`` (2 s by
default) and flushes what the bootloader printed; for other URLs (no DTR) it does not wait.
Every read and write has a timeout; a failure of the port is a :class:`LinkError` naming it.
"""

from __future__ import annotations

import threading
import time
from typing import Any

from .protocol import Decoder, Message, encode_frame

__all__ = ["DEFAULT_BAUDRATE", "BoardLink", "LinkError"]

DEFAULT_BAUDRATE = 115200
#: Bootloader time of an ATmega2560 after a DTR reset, with margin [s].
MEGA_RESET_WAIT_S = 2.0


class LinkError(RuntimeError):
    """The serial link failed (port gone, write timed out); the message names the link."""


class BoardLink:
    """Frames to and from one board.

    Args:
        url: anything ``serial.serial_for_url`` opens.
        name: the board's name in messages and logs.
        baudrate: [baud].
        timeout_s: read timeout [s]; write_timeout_s: write timeout [s].
        reset_wait_s: wait after opening [s]; ``None``: 2 s for a device path, 0 for a URL
            with a scheme (``socket://``, ``loop://``) or a pty of an emulator (``/dev/pts/``).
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
        self._lock = threading.Lock()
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
        if reset_wait_s > 0:
            time.sleep(reset_wait_s)
        try:
            self._port.reset_input_buffer()
        except (serial.SerialException, OSError):
            pass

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
