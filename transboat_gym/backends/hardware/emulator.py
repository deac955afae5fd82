"""A Python emulator of the boat's board firmware, speaking the wire protocol over a pty.

It behaves as ``firmware/transboat.c`` does (and the same tests hold both): boots disarmed with
the thrusters at 1500 us and the servos at their boot angle; ARM enables the outputs; THRUST
pulse widths are clamped to ``thrust_range_us`` (1100-1900 us), SERVO angles to 0-180 deg;
every valid frame is acknowledged by TELEMETRY; 250 ms without a valid frame while armed sets the
thrusters to neutral, disarms and raises the FAILSAFE flag (servos hold). Corrupt frames are
dropped and counted.

The host opens :attr:`BoardEmulator.port` (the pty's slave path) with ``serial_for_url``, as it
would ``/dev/ttyACM0``: a real serial line (termios, kernel buffers), not a mock. Faults for
 :meth:`pull_cable` (the master side closes: reads fail as an unplugged USB port does),
:meth:`inject` (garbage toward the host), ``corrupt_tx`` (flip a bit in every telemetry).
"""

from __future__ import annotations

import os
import threading
import tty

from .clock import REAL, Clock, readable_bytes
from .protocol import (
    Arm,
    Decoder,
    Disarm,
    Flags,
    Servo,
    Telemetry,
    Thrust,
    encode_frame,
)

__all__ = ["NEUTRAL_US", "THRUST_RANGE_US", "WATCHDOG_S", "BoardEmulator"]

NEUTRAL_US = 1500
#: The thruster pulse range the boards allow [us] (the propulsion table spans 1200-1856 us).
THRUST_RANGE_US = (1100, 1900)
SERVO_RANGE_CDEG = (0, 18000)
#: Link watchdog: armed and no valid frame for this long -> neutral, disarmed, FAILSAFE [s].
WATCHDOG_S = 0.25


class BoardEmulator:
    """One emulated board on a fresh pty. Use as a context manager or call :meth:`close`.

    ``history`` records ``(clock.now(), pulse_us)`` whenever the thruster outputs change.
    ``clock``: the board's time (default the real monotonic clock; a ``VirtualClock`` in tests,
    with the pty's bytes in flight counted in its ledgers).
    """

    def __init__(
        self,
        *,
        supply_mv: int = 16000,
        boot_angle_cdeg: int = 0,
        watchdog_s: float = WATCHDOG_S,
        thrust_range_us: tuple[int, int] = THRUST_RANGE_US,
        clock: Clock = REAL,
    ) -> None:
        self._clock = clock
        self.supply_mv = supply_mv
        self.watchdog_s = watchdog_s
        self.thrust_range = thrust_range_us
        self.pulse_us = (NEUTRAL_US,) * 4
        self.angle_cdeg = (int(boot_angle_cdeg),) * 4
        self.armed = False
        self.failsafe = False
        self.rx_errors = 0
        self._dropped = 0  # well-formed frames of a type the board does not take
        self.frames = 0
        self.corrupt_tx = False
        self.mute = False
        self._boot_at: float | None = clock.now()  # announce at once
        self.history: list[tuple[float, tuple[int, ...]]] = [(clock.now(), self.pulse_us)]
        self._decoder = Decoder()
        self._last_valid = clock.now()
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._wake = clock.event()  # close() and dtr_reset() end the current wait
        self._master, self._slave = os.openpty()
        tty.setraw(self._slave)
        os.set_blocking(self._master, False)
        self.port = os.ttyname(self._slave)
        # bytes toward the board count as arrived once readable on the master side, bytes
        # toward the host once readable on the slave side (the host's end of the same tty)
        self._rx = clock.ledger(f"{self.port}>board", lambda: readable_bytes(self._master))
        self._tx = clock.ledger(f"{self.port}>host", lambda: readable_bytes(self._slave))
        self._thread = clock.thread(self._run, "board-emulator")
        self._thread.start()

    # ------------------------------------------------------------------ board logic
    def _set_pulses(self, pulses: tuple[int, ...]) -> None:
        if pulses != self.pulse_us:
            self.pulse_us = pulses
            self.history.append((self._clock.now(), pulses))

    def _handle(self, seq: int, msg: object, now: float) -> Telemetry | None:
        if isinstance(msg, Telemetry):  # not a host message: dropped and counted, as the
            self._dropped += 1  # firmware does (its type check admits 0x01..0x05 only)
            self.rx_errors = self._decoder.errors + self._dropped
            return None
        since_ms = int((now - self._last_valid) * 1000)
        self._last_valid = now
        flags = Flags(0)
        if isinstance(msg, Arm):
            self.armed, self.failsafe = True, False
        elif isinstance(msg, Disarm):
            self.armed = False
            self._set_pulses((NEUTRAL_US,) * 4)
        elif isinstance(msg, Thrust):
            lo, hi = self.thrust_range
            clamped = tuple(min(max(p, lo), hi) for p in msg.pulse_us)
            if clamped != tuple(msg.pulse_us):
                flags |= Flags.CLAMPED
            if self.armed:
                self._set_pulses(clamped)
            elif any(p != NEUTRAL_US for p in msg.pulse_us):
                flags |= Flags.REJECTED
        elif isinstance(msg, Servo):
            lo, hi = SERVO_RANGE_CDEG
            clamped = tuple(min(max(a, lo), hi) for a in msg.angle_cdeg)
            if clamped != tuple(msg.angle_cdeg):
                flags |= Flags.CLAMPED
            if self.armed:
                self.angle_cdeg = clamped
            else:
                flags |= Flags.REJECTED
        return self._telemetry(seq, flags, since_ms)

    def _telemetry(self, seq: int, flags: Flags, since_ms: int) -> Telemetry:
        if self.armed:
            flags |= Flags.ARMED
        if self.failsafe:
            flags |= Flags.FAILSAFE
        return Telemetry(
            seq, flags, self.pulse_us, self.angle_cdeg, since_ms, self.supply_mv, self.rx_errors
        )

    def dtr_reset(self, boot_s: float = 0.2) -> None:
        """Reboot as a Mega does when its port is opened: disarmed at neutral (servos keep
        their angle), deaf for ``boot_s`` (the bootloader), then the boot announcement."""
        with self._lock:
            self.armed = self.failsafe = False
            self._set_pulses((NEUTRAL_US,) * 4)
            self._boot_at = self._clock.now() + boot_s
        self._wake.set()

    def _watchdog(self, now: float) -> None:
        if self.armed and now - self._last_valid > self.watchdog_s:
            self.armed = False
            self.failsafe = True
            self._set_pulses((NEUTRAL_US,) * 4)

    def _next_wait(self, now: float) -> float:
        """Until the next thing the board does by itself (its boot announcement, its watchdog
        firing, 1 ms after the limit as the firmware's 2 ms poll sees it), at most 50 ms [s]."""
        t = 0.05
        if self._boot_at is not None:
            t = min(t, self._boot_at - now)
        elif self.armed:
            t = min(t, self._last_valid + self.watchdog_s + 0.001 - now)
        return max(t, 0.0)

    def _run(self) -> None:
        clock = self._clock
        while not self._stop.is_set():
            with self._lock:
                wait_s = self._next_wait(clock.now())
            master = self._master
            try:
                ready = clock.wait(self._wake, wait_s, fds=(master,) if master >= 0 else ())
                self._wake.clear()
                data = os.read(master, 512) if ready and master >= 0 else b""
            except BlockingIOError:
                data = b""
            except (OSError, ValueError):  # cable pulled: the board keeps its own watchdog
                data = b""
                clock.sleep(0.002)
            if data:
                self._rx.add_got(len(data))
            now = clock.now()
            with self._lock:
                if self._boot_at is not None:
                    if now < self._boot_at:
                        continue  # the bootloader: what arrives is lost
                    self._boot_at = None
                    self._last_valid = now
                    if not self.mute:
                        self._send(encode_frame(self._telemetry(0, Flags(0), 0), 0))
                if data:
                    frames = self._decoder.feed(data)
                    self.rx_errors = self._decoder.errors + self._dropped
                    if self.mute:
                        frames = []
                    for seq, msg in frames:
                        self.frames += 1
                        reply = self._handle(seq, msg, clock.now())
                        if reply is not None:
                            self._send(encode_frame(reply, seq))
                self._watchdog(now)

    def _send(self, frame: bytes) -> None:
        if self.corrupt_tx:
            frame = frame[:2] + bytes([frame[2] ^ 0x40]) + frame[3:]
        self._write(frame)

    def _write(self, data: bytes) -> None:
        # counted before the write: once written the host may read (and count) it at once
        self._tx.add_sent(len(data))
        written = 0
        try:
            written = os.write(self._master, data)
        except (BlockingIOError, OSError):
            pass  # host not reading: a UART would overrun too
        if written < len(data):
            self._tx.add_got(len(data) - written)  # never sent: not in flight

    # ------------------------------------------------------------------ faults for tests
    def inject(self, data: bytes) -> None:
        """Send raw bytes toward the host."""
        self._write(data)

    def pull_cable(self) -> None:
        """Close the line as an unplugged USB port would (the host's reads and writes fail);
        the board itself keeps running, so its watchdog sets neutral."""
        with self._lock:
            for fd in (self._slave, self._master):
                try:
                    os.close(fd)
                except OSError:
                    pass
            self._master = self._slave = -1

    def time_to_neutral(self, since: float) -> float | None:
        """Seconds from ``since`` (monotonic) until the thrusters were last set all neutral,
        or ``None`` if they are not neutral now."""
        if self.pulse_us != (NEUTRAL_US,) * 4:
            return None
        t_neutral = self.history[-1][0]
        return max(0.0, t_neutral - since)

    def close(self) -> None:
        self._stop.set()
        self._wake.set()
        self._thread.join(timeout=2.0)
        if self._master >= 0:
            self.pull_cable()

    def __enter__(self) -> BoardEmulator:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
