"""The hardware path's one source of time: the real monotonic clock, or a virtual one for tests.

Every component of the hardware path (the pacer, the sender thread, the board emulator, the
digital twin, the fake Motive, the backend) reads and waits through a :class:`Clock` given to
its constructor (default :data:`REAL`). Three calls cover what they do: :meth:`Clock.now`
[s], :meth:`Clock.sleep`, and :meth:`Clock.wait` (until an event is set, one of some file
descriptors is readable, or a timeout passes).

:class:`VirtualClock` makes the tests independent of the machine's speed. Its time stands still
while any *participant* thread (one started by :meth:`Clock.thread`, or a thread inside
``with clock:``) is running; when every participant is blocked in :meth:`~Clock.wait` (none of
them ready: event clear, descriptors not readable, deadline not reached), time jumps to the
earliest deadline of the waiters. A slow NMPC solve or a loaded machine takes no virtual time.

Bytes in flight: a pty hands written bytes to its reader through a kernel work queue, so they
may become readable some real time after ``write()`` returned. A :class:`Ledger` counts the
bytes of one direction (written, read, and readable now); time does not advance while a
ledger has bytes neither read nor readable, so no deadline passes while a frame is still on
its way. The fake Motive and the NatNet client count frames the same way.

Why it cannot deadlock: time advances as soon as every participant is blocked with a finite
deadline, after at most ``settle_timeout_s`` of real time waiting for bytes in flight (a frame
the kernel dropped cannot stop the clock). A participant inside a blocking call that is not
the clock's (a socket with its own timeout, ``Thread.join``) is running: time waits for it,
and that call ends in real time by its own timeout. Every wait in the hardware path has a
finite timeout.
"""

from __future__ import annotations

import fcntl
import math
import os
import select
import struct
import termios
import threading
import time
from collections.abc import Callable, Sequence
from typing import Any, Protocol

__all__ = ["REAL", "Clock", "Ledger", "RealClock", "VirtualClock", "readable_bytes"]

#: Real-time slice [s] a virtual waiter polls at when nothing wakes it (events of plain
#: ``threading.Event`` objects, a ledger settling): a bound on latency, not on correctness.
_SLICE_S = 0.02
_SETTLE_POLL_S = 0.0002


def readable_bytes(fd: int) -> int:
    """Bytes readable now on ``fd`` (``FIONREAD``); a closed descriptor counts as drained."""
    if fd < 0:
        return 1 << 62
    try:
        buf = fcntl.ioctl(fd, termios.FIONREAD, b"\0\0\0\0")
    except OSError:
        return 1 << 62
    return int(struct.unpack("i", buf)[0])


def _readable(fds: Sequence[Any]) -> bool:
    if not fds:
        return False
    try:
        r, _, _ = select.select(list(fds), [], [], 0)
    except (OSError, ValueError):  # a closed descriptor: let the caller's read fail
        return True
    return bool(r)


class Ledger:
    """Bytes (or frames) of one direction of one channel: ``sent`` by the writer, ``got`` by
    the reader, and ``visible()`` ready to read now. Settled when ``got + visible() >= sent``."""

    def __init__(self, clock: VirtualClock | None, visible: Callable[[], int] | None) -> None:
        self._clock = clock
        self._visible = visible
        self._lock = threading.Lock()
        self.sent = 0
        self.got = 0
        self.closed = False

    def add_sent(self, n: int) -> None:
        with self._lock:
            self.sent += n

    def add_got(self, n: int) -> None:
        with self._lock:
            self.got += n
        if self._clock is not None and n:
            self._clock.poke()

    def resync(self) -> None:
        """Count everything sent so far as read (the reader's side flushed its buffer, as
        opening a serial port does)."""
        with self._lock:
            self.got = max(self.got, self.sent)

    def close(self) -> None:
        """The reader is gone: nothing more is waited for."""
        self.closed = True
        if self._clock is not None:
            self._clock.poke()

    def settled(self) -> bool:
        with self._lock:
            sent, got = self.sent, self.got
        if got >= sent or self.closed:
            return True
        return self._visible is not None and got + self._visible() >= sent


_NO_LEDGER = Ledger(None, None)


class Clock(Protocol):
    """Time for the hardware path [s]."""

    def now(self) -> float:
        """Seconds on a monotonic scale (the origin is arbitrary)."""
        ...

    def sleep(self, seconds: float) -> None:
        """Block ``seconds`` (<= 0: return at once)."""
        ...

    def wait(
        self, event: threading.Event | None, timeout_s: float, fds: Sequence[Any] = ()
    ) -> bool:
        """Block until ``event`` is set or one of ``fds`` is readable (True) or ``timeout_s``
        passes (False)."""
        ...

    def event(self) -> threading.Event:
        """A ``threading.Event`` whose ``set()`` wakes this clock's waiters at once."""
        ...

    def thread(self, target: Callable[[], None], name: str) -> threading.Thread:
        """A daemon thread (not started) that takes part in this clock's time."""
        ...

    def ledger(self, key: str, visible: Callable[[], int] | None = None) -> Ledger:
        """The in-flight count of channel ``key`` (created with ``visible`` by the reader's
        side; a clock that needs none returns a ledger that is always settled)."""
        ...


class RealClock:
    """``time.monotonic`` and real waits."""

    def now(self) -> float:
        return time.monotonic()

    def sleep(self, seconds: float) -> None:
        if seconds > 0:
            time.sleep(seconds)

    def wait(
        self, event: threading.Event | None, timeout_s: float, fds: Sequence[Any] = ()
    ) -> bool:
        if not fds:
            if event is not None:
                return event.wait(max(0.0, timeout_s))
            self.sleep(timeout_s)
            return False
        deadline = time.monotonic() + max(0.0, timeout_s)
        # an Event cannot be selected on: with one, poll it every 5 ms; without, one select
        slice_s = math.inf if event is None else 0.005
        while True:
            if event is not None and event.is_set():
                return True
            left = deadline - time.monotonic()
            try:
                r, _, _ = select.select(list(fds), [], [], max(0.0, min(left, slice_s)))
            except (OSError, ValueError):
                return True
            if r:
                return True
            if left <= 0:
                return False

    def event(self) -> threading.Event:
        return threading.Event()

    def thread(self, target: Callable[[], None], name: str) -> threading.Thread:
        return threading.Thread(target=target, name=name, daemon=True)

    def ledger(self, key: str, visible: Callable[[], int] | None = None) -> Ledger:
        return _NO_LEDGER


#: The default clock of every hardware component.
REAL = RealClock()


class _Waiter:
    __slots__ = ("deadline", "event", "fds", "pipe")

    def __init__(
        self, deadline: float, event: threading.Event | None, fds: tuple[Any, ...], pipe: int
    ) -> None:
        self.deadline, self.event, self.fds, self.pipe = deadline, event, fds, pipe


class _ClockEvent(threading.Event):
    def __init__(self, clock: VirtualClock) -> None:
        super().__init__()
        self._clock = clock

    def set(self) -> None:
        super().set()
        self._clock.poke()


class VirtualClock:
    """Simulated time that advances only when every participant waits (see the module doc).

    Use ``with VirtualClock() as clock:`` in the test's thread (which then takes part);
    components given ``clock`` start their threads through :meth:`thread`.

    Args:
        start_s: the initial time [s].
        settle_timeout_s: the longest real wait for bytes in flight before time advances
            anyway [s] (counted in :attr:`settle_timeouts`).
    """

    def __init__(self, start_s: float = 0.0, settle_timeout_s: float = 1.0) -> None:
        if not math.isfinite(start_s):
            raise ValueError(f"start_s must be a finite time [s], got {start_s!r}")
        self._now = float(start_s)
        self.settle_timeout_s = float(settle_timeout_s)
        self._lock = threading.Lock()
        self._participants: set[threading.Thread] = set()
        self._waiters: dict[threading.Thread, _Waiter] = {}
        self._ledgers: dict[str, Ledger] = {}
        self._pipes = threading.local()
        self._unsettled_since: float | None = None
        self.advances = 0
        self.settle_timeouts = 0

    # ------------------------------------------------------------------ participants
    def __enter__(self) -> VirtualClock:
        with self._lock:
            self._participants.add(threading.current_thread())
        return self

    def __exit__(self, *exc: object) -> None:
        self._leave(threading.current_thread())

    def _leave(self, t: threading.Thread) -> None:
        with self._lock:
            self._participants.discard(t)
        self.poke()

    def thread(self, target: Callable[[], None], name: str) -> threading.Thread:
        def run() -> None:
            try:
                target()
            finally:
                self._leave(th)
                pipe = getattr(self._pipes, "fds", None)
                if pipe is not None:
                    for fd in pipe:
                        os.close(fd)

        th = threading.Thread(target=run, name=name, daemon=True)
        with self._lock:
            self._participants.add(th)  # before start: time waits for its first wait
        return th

    # ------------------------------------------------------------------ time
    def now(self) -> float:
        with self._lock:
            return self._now

    def sleep(self, seconds: float) -> None:
        self.wait(None, seconds)

    def event(self) -> threading.Event:
        return _ClockEvent(self)

    def ledger(self, key: str, visible: Callable[[], int] | None = None) -> Ledger:
        with self._lock:
            led = self._ledgers.get(key)
            if led is None or (led.closed and visible is not None):  # a new reader on the key
                if visible is None:
                    return _NO_LEDGER  # no reader side registered: nothing to wait for
                led = self._ledgers[key] = Ledger(self, visible)
            return led

    def drop_ledger(self, key: str) -> None:
        """Forget channel ``key`` (its reader is gone)."""
        with self._lock:
            self._ledgers.pop(key, None)

    def poke(self) -> None:
        """Wake every waiter to look again (an event was set, a ledger moved)."""
        with self._lock:
            pipes = [w.pipe for w in self._waiters.values()]
        for fd in pipes:
            try:
                os.write(fd, b"x")
            except OSError:
                pass

    def _pipe(self) -> tuple[int, int]:
        fds = getattr(self._pipes, "fds", None)
        if fds is None:
            r, w = os.pipe()
            os.set_blocking(r, False)
            os.set_blocking(w, False)
            fds = self._pipes.fds = (r, w)
        return fds

    def _ready(self, w: _Waiter) -> bool | None:
        """True: event or descriptor; False: deadline passed; None: still blocked."""
        if w.event is not None and w.event.is_set():
            return True
        if _readable(w.fds):
            return True
        if self._now >= w.deadline:
            return False
        return None

    def _try_advance(self) -> float:
        """Advance to the earliest deadline if every participant is blocked; returns how long
        [s, real] the caller should wait before looking again. Holds the lock."""
        for p in self._participants:
            w = self._waiters.get(p)
            if w is None or self._ready(w) is not None:
                return _SLICE_S  # someone runs: it will wait again, and look then
        unsettled = [led for led in self._ledgers.values() if not led.settled()]
        if unsettled:
            t = time.monotonic()
            if self._unsettled_since is None:
                self._unsettled_since = t
            if t - self._unsettled_since < self.settle_timeout_s:
                return _SETTLE_POLL_S
            self.settle_timeouts += 1
            for led in unsettled:  # bytes lost for good (a flushed buffer): count them once
                led.resync()
        self._unsettled_since = None
        deadline = min((w.deadline for w in self._waiters.values()), default=math.inf)
        if not math.isfinite(deadline) or deadline <= self._now:
            return _SLICE_S
        self._now = deadline
        self.advances += 1
        for w in self._waiters.values():
            try:
                os.write(w.pipe, b"x")
            except OSError:
                pass
        return 0.0

    def wait(
        self, event: threading.Event | None, timeout_s: float, fds: Sequence[Any] = ()
    ) -> bool:
        me = threading.current_thread()
        r_fd, w_fd = self._pipe()
        with self._lock:
            t = max(0.0, float(timeout_s))
            w = _Waiter(self._now + t if math.isfinite(t) else math.inf, event, tuple(fds), w_fd)
            self._waiters[me] = w
        try:
            while True:
                with self._lock:
                    got = self._ready(w)
                    if got is None:
                        slice_s = self._try_advance()
                        got = self._ready(w)
                    if got is not None:
                        return got
                try:
                    select.select([r_fd, *w.fds], [], [], slice_s)
                except (OSError, ValueError):
                    pass  # a closed descriptor: _ready reports it next time round
                try:
                    os.read(r_fd, 4096)
                except BlockingIOError:
                    pass
        finally:
            with self._lock:
                del self._waiters[me]
