"""Safety in layers on the host: a sender thread at a fixed rate, watchdogs, a geofence, and
shutdown paths that always end with neutral thrust and disarmed boards.

The layers, from the ESC outward (``docs/design/hardware.md`` has the timing):

1. the board (firmware or emulator): pulses clamped to 1100-1900 us; 250 ms without a valid
   frame -> neutral, disarmed, FAILSAFE; the AVR watchdog resets a hung board, which boots
   disarmed at neutral. Never "no signal": the ESCs always see a pulse.
2. :class:`Supervisor`, a thread sending the set-point at ``rate_hz`` (50 Hz) whatever the
   policy does, and tripping on: ``step()`` not called within ``step_timeout_s``; a stale or
   lost pose; the boat outside the geofence; no telemetry within ``link_timeout_s``; a link
   error; a board reporting FAILSAFE or disarmed while it should be armed; low supply.
   A trip latches a :class:`Fault`; from then on every sender tick gives the thruster board
   THRUST 1500 us and every board DISARM (a disarmed board rejects any other thrust, so a
   stray command cannot restart the thrusters), while the servos keep their last angle (the
   hull holds its form: DISARM leaves the servo outputs as they are) and the magnet holds its
   state (the host does not touch it). ``reset()`` re-arms. Once a board has acknowledged the
   DISARM (its telemetry reports disarmed, the thrusters at neutral) or its link is dead, the
   sender stops writing to it: a faulted sender keeps its period and sends nothing it does not
   owe.
   An exception inside the sender thread itself is a fault too (``sender``): neutral, DISARM,
   and every later ``step()`` (and ``reset()``: the thread is gone) raises it.
3. the backend raises :class:`HardwareFault` (what, when, why) on the next step, and
   ``close()``, the context manager, SIGINT and ``atexit`` all send neutral and DISARM
   (SIGINT by setting :attr:`Supervisor.interrupted`, which the sender acts on at its next
   tick: a signal handler must take no lock the interrupted thread may hold).
"""

from __future__ import annotations

import enum
import math
import threading
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from ...tasks.references import POOL_HALF_SIZE_M
from .clock import REAL, Clock
from .emulator import NEUTRAL_US, SERVO_RANGE_CDEG
from .link import BoardLink, LinkError
from .protocol import Arm, Disarm, Heartbeat, Servo, Telemetry, Thrust

__all__ = ["Fault", "Geofence", "HardwareFault", "Supervisor"]


class Fault(str, enum.Enum):
    LINK = "link"  # a port failed or a board stopped acknowledging
    BOARD_FAILSAFE = "board_failsafe"  # a board left the armed state by itself
    STEP_TIMEOUT = "step_timeout"  # the policy stopped calling step()
    POSE_STALE = "pose_stale"
    TRACKING_LOST = "tracking_lost"
    GEOFENCE = "geofence"
    LOW_SUPPLY = "low_supply"
    MAGNET = "magnet"
    SENDER = "sender"  # the sender thread raised: it is gone, the boat cannot be re-armed
    STOPPED = "stopped"  # close(), SIGINT or atexit


class HardwareFault(RuntimeError):
    """The boat was stopped (neutral thrust). ``fault`` is the first :class:`Fault`."""

    def __init__(self, fault: Fault, detail: str, t: float) -> None:
        self.fault, self.detail, self.t = fault, detail, t
        super().__init__(
            f"hardware fault {fault.value!r} at t = {t:.3f} s: {detail}; thrusters set to "
            "neutral (servos and magnet hold); call reset() to re-arm or close()"
        )


@dataclass(frozen=True)
class Geofence:
    """The boat's centre must stay ``margin_m`` inside the square pool of half-size
    ``half_size_m`` (default the 6 m x 6 m pool, 0.6 m = the contracted half-length)."""

    half_size_m: float = POOL_HALF_SIZE_M
    margin_m: float = 0.6

    def check(self, x: float, y: float) -> str | None:
        lim = self.half_size_m - self.margin_m
        if abs(x) > lim or abs(y) > lim or not (math.isfinite(x) and math.isfinite(y)):
            return f"boat centre at ({x:.2f}, {y:.2f}) m is outside +-{lim:.2f} m"
        return None


#: The pulse widths :meth:`Supervisor.command` takes [us] (the widest ``thrust_range_us`` a
#: config may set; the boards clamp to their own range).
PULSE_LIMITS_US = (1000, 2000)


def _check_outputs(name: str, values: Sequence[object], lo: int, hi: int, unit: str) -> tuple:
    """Four integers in ``[lo, hi]``, else a ValueError naming ``name`` and the limits."""
    try:
        vals = tuple(values)
    except TypeError:
        vals = ()
    ok = len(vals) == 4
    out = []
    for v in vals if ok else ():
        try:
            iv = int(v)  # type: ignore[call-overload]
        except (TypeError, ValueError, OverflowError):
            ok = False
            break
        if iv != v or not lo <= iv <= hi:
            ok = False
            break
        out.append(iv)
    if not ok:
        raise ValueError(f"{name} must be 4 integers in [{lo}, {hi}] {unit}, got {values!r}")
    return tuple(out)


class Supervisor:
    """The sender thread. ``links``: ``{"thrusters": link, "servos": link}`` (may be one link).

    ``pose_fault()`` returns ``(fault name, detail)`` or ``None``; ``pose()`` the latest
    ``(x, y)`` or ``None``. ``log(kind, **fields)`` records every frame and trip. ``clock``:
    the time of the timeouts and the sender's period (default the real monotonic clock).
    """

    def __init__(
        self,
        thrusters: BoardLink,
        servos: BoardLink,
        *,
        rate_hz: float = 50.0,
        step_timeout_s: float = 0.3,
        link_timeout_s: float = 0.15,
        min_supply_v: float = 0.0,
        geofence: Geofence | None = None,
        pose_fault: Callable[[], tuple[str, str] | None] = lambda: None,
        pose: Callable[[], tuple[float, float] | None] = lambda: None,
        log: Callable[..., None] = lambda kind, **f: None,
        clock: Clock = REAL,
    ) -> None:
        self._clock = clock
        self.thrusters, self.servos = thrusters, servos
        self.links = [thrusters] if servos is thrusters else [thrusters, servos]
        self.period = 1.0 / rate_hz
        self.step_timeout_s = step_timeout_s
        self.link_timeout_s = link_timeout_s
        self.min_supply_mv = 1000.0 * min_supply_v
        self.geofence = geofence
        self._pose_fault, self._pose, self._log = pose_fault, pose, log
        self._lock = threading.RLock()
        self.pulse_us = (NEUTRAL_US,) * 4
        self.angle_cdeg: tuple[int, ...] | None = None
        self.armed = False
        self.fault: HardwareFault | None = None
        self.telemetry: dict[str, Telemetry] = {}
        self._last_rx = {link.name: clock.now() for link in self.links}
        self._last_step = clock.now()
        self._stop = threading.Event()
        self._wake = clock.event()
        self.t0 = clock.now()
        self.t_trip: float | None = None
        self.cycles = 0  # sender ticks completed
        self.interrupted = False  # set by a signal handler (lock-free); acted on next tick
        self._interrupt_seen = False
        self._owed: set[str] = set()  # boards still owed neutral + DISARM after a fault
        self._dead: set[str] = set()  # links that failed since the last arm()
        self.sender_error: HardwareFault | None = None  # the sender thread's death, for good
        self._thread = clock.thread(self._run, "boat-sender")
        self._thread.start()

    # ------------------------------------------------------------------ from the backend
    def command(self, pulse_us: tuple[int, ...], angle_cdeg: tuple[int, ...]) -> None:
        """A new set-point (one control step); sent at once and then at the fixed rate.

        ``pulse_us``: 4 thruster pulse widths in :data:`PULSE_LIMITS_US` [us]; ``angle_cdeg``:
        4 servo angles in 0-18000 [0.01 deg]. Anything else is a ValueError here, in the
        caller, not in the sender thread."""
        pulses = _check_outputs("pulse_us", pulse_us, *PULSE_LIMITS_US, "us")
        angles = _check_outputs("angle_cdeg", angle_cdeg, *SERVO_RANGE_CDEG, "(0.01 deg)")
        with self._lock:
            self._raise_if_faulted()
            self.pulse_us = pulses
            self.angle_cdeg = angles
            self._last_step = self._clock.now()
        self._wake.set()

    def stepped(self) -> None:
        """The policy is alive (called by reset/observe)."""
        with self._lock:
            self._last_step = self._clock.now()

    def _raise_if_faulted(self) -> None:
        if self.fault is not None:
            raise self.fault
        if self.sender_error is not None:
            raise self.sender_error

    def arm(self, timeout_s: float = 1.0) -> None:
        """Clear a latched fault, ARM every board and wait until each reports armed (a dead
        sender thread cannot be cleared: its fault raises)."""
        with self._lock:
            if self.sender_error is not None or not self._thread.is_alive():
                raise self.sender_error or HardwareFault(
                    Fault.SENDER, "the sender thread is not running", self._clock.now() - self.t0
                )
            self.armed = False
            self.fault = None
            self.t_trip = None
            self.pulse_us = (NEUTRAL_US,) * 4
            self.telemetry.clear()
            self._dead.clear()
            self._owed.clear()
            cycles = self.cycles
        clock = self._clock
        deadline = clock.now() + timeout_s
        # a tick that read the faulted state may still send DISARM: let it finish before ARM
        while self.cycles < cycles + 2 and clock.now() < deadline:
            clock.sleep(0.002)
        while clock.now() < deadline:
            for link in self.links:
                self._send(link, Arm())
            clock.sleep(0.03)
            with self._lock:
                if self.fault is not None:
                    raise self.fault
                if self.sender_error is not None:
                    raise self.sender_error
                if all(
                    (t := self.telemetry.get(link.name)) is not None and t.armed
                    for link in self.links
                ):
                    now = clock.now()
                    self._last_step = now
                    self._last_rx = {link.name: now for link in self.links}
                    self.armed = True
                    return
        raise HardwareFault(
            Fault.LINK,
            f"boards {', '.join(k.name for k in self.links)} did not report armed within "
            f"{timeout_s} s",
            clock.now() - self.t0,
        )

    def trip(self, fault: Fault, detail: str) -> None:
        """Latch ``fault`` (the first one wins) and send neutral thrust now.

        Only the first trip wakes the sender: a dead link trips again on every tick, and a
        wake each time would make the sender spin instead of keeping its period."""
        with self._lock:
            first = self.fault is None
            if first:
                self.t_trip = self._clock.now()
                self.fault = HardwareFault(fault, detail, self.t_trip - self.t0)
                self._owed = {link.name for link in self.links}
                self._log("fault", fault=fault.value, detail=detail)
            self.pulse_us = (NEUTRAL_US,) * 4
            self.armed = False
        if first:
            self._wake.set()

    def stop(self, timeout_s: float = 1.0) -> None:
        """Neutral thrust and DISARM to every board, then end the thread. Idempotent."""
        if self._stop.is_set():
            return
        self.trip(Fault.STOPPED, "closed")
        self._stop.set()
        self._wake.set()
        # at once from this thread, and again once the sender has ended (its last tick may
        # have read the set-point before the trip)
        self._send_neutral_disarm()
        self._thread.join(timeout=timeout_s)
        with self._lock:
            self.armed = False
            self.telemetry.clear()
        self._send_neutral_disarm()
        self._confirm_disarmed(timeout_s=0.1)

    def _confirm_disarmed(self, timeout_s: float) -> bool:
        """Read (and log) the boards' acknowledgements until each reports disarmed."""
        deadline = self._clock.now() + timeout_s
        while self._clock.now() < deadline:
            for link in self.links:
                self._receive(link)  # a dead link raises at once: the sleep below paces it
            with self._lock:
                if all(
                    (t := self.telemetry.get(link.name)) is not None and not t.armed
                    for link in self.links
                ):
                    return True
            self._clock.sleep(0.001)
        return False

    def _send_neutral_disarm(self) -> None:
        for link in self.links:
            msgs = (Thrust((NEUTRAL_US,) * 4), Disarm()) if link is self.thrusters else (Disarm(),)
            for msg in msgs:
                try:
                    seq = link.send(msg)
                except LinkError:
                    continue  # the board's own watchdog sets neutral within 250 ms
                fields = {"pulse_us": list(msg.pulse_us)} if isinstance(msg, Thrust) else {}
                self._log("tx", board=link.name, seq=seq, msg=type(msg).__name__, **fields)

    # ------------------------------------------------------------------ the thread
    def _send(self, link: BoardLink, msg: Any) -> None:
        try:
            seq = link.send(msg)
        except LinkError as e:
            self._dead.add(link.name)
            self.trip(Fault.LINK, str(e))
            return
        fields = {"pulse_us": list(msg.pulse_us)} if isinstance(msg, Thrust) else {}
        if isinstance(msg, Servo):
            fields = {"angle_cdeg": list(msg.angle_cdeg)}
        self._log("tx", board=link.name, seq=seq, msg=type(msg).__name__, **fields)

    def _receive(self, link: BoardLink) -> None:
        try:
            frames = link.receive()
        except LinkError as e:
            self._dead.add(link.name)
            self.trip(Fault.LINK, str(e))
            return
        for _, msg in frames:
            if not isinstance(msg, Telemetry):
                continue
            now = self._clock.now()
            with self._lock:
                self.telemetry[link.name] = msg
                self._last_rx[link.name] = now
                if (
                    self.fault is not None
                    and not msg.armed
                    and (link is not self.thrusters or msg.pulse_us == (NEUTRAL_US,) * 4)
                ):
                    self._owed.discard(link.name)  # it acknowledged: nothing more owed
            self._log(
                "rx", board=link.name, ack=msg.ack_seq, flags=int(msg.flags),
                pulse_us=list(msg.pulse_us), angle_cdeg=list(msg.angle_cdeg),
                since_ms=msg.since_valid_ms, supply_mv=msg.supply_mv, rx_errors=msg.rx_errors,
            )  # fmt: skip
            if self.armed and self.fault is None and (msg.failsafe or not msg.armed):
                self.trip(Fault.BOARD_FAILSAFE, f"{link.name} reports flags {msg.flags!r}")
            if self.min_supply_mv and msg.supply_mv < self.min_supply_mv:
                self.trip(Fault.LOW_SUPPLY, f"{link.name} supply {msg.supply_mv} mV")

    def _checks(self, now: float) -> None:
        if not self.armed or self.fault is not None:
            return
        if now - self._last_step > self.step_timeout_s:
            self.trip(
                Fault.STEP_TIMEOUT,
                f"step() not called for {now - self._last_step:.3f} s "
                f"(limit {self.step_timeout_s} s)",
            )
            return
        pf = self._pose_fault()
        if pf is not None:
            self.trip(Fault(pf[0]), pf[1])
            return
        if self.geofence is not None:
            p = self._pose()
            if p is not None and (why := self.geofence.check(*p)) is not None:
                self.trip(Fault.GEOFENCE, why)
                return
        for link in self.links:
            age = now - self._last_rx[link.name]
            if age > self.link_timeout_s:
                self.trip(
                    Fault.LINK,
                    f"{link.name} ({link.url}): no telemetry for {age:.3f} s "
                    f"(limit {self.link_timeout_s} s)",
                )
                return

    def _run(self) -> None:
        try:
            self._loop()
        except BaseException as e:  # the sender's death is a fault, never silent
            detail = f"the sender thread raised {type(e).__name__}: {e}"
            self.trip(Fault.SENDER, detail)
            with self._lock:
                if self.fault is not None and self.fault.fault is Fault.SENDER:
                    self.sender_error = self.fault
                else:
                    self.sender_error = HardwareFault(
                        Fault.SENDER, detail, self._clock.now() - self.t0
                    )
                self.armed = False
            try:
                self._send_neutral_disarm()
            except BaseException:  # the boards' own 250 ms watchdog is the last layer
                pass

    def _loop(self) -> None:
        clock = self._clock
        next_t = clock.now()
        while not self._stop.is_set():
            clock.wait(self._wake, max(0.0, next_t - clock.now()))
            self._wake.clear()
            if self._stop.is_set():
                break
            now = clock.now()
            if now >= next_t:
                next_t = max(next_t + self.period, now)
            if self.interrupted and not self._interrupt_seen:
                self._interrupt_seen = True
                self._log("sigint")
                self.trip(Fault.STOPPED, "SIGINT (Ctrl-C)")
            self._checks(now)
            with self._lock:
                armed, pulses, angles = self.armed, self.pulse_us, self.angle_cdeg
                faulted = self.fault is not None
                owed = set(self._owed)
            for link in self.links:
                if faulted:  # neutral first, then DISARM (servos and magnet hold)
                    if link.name not in owed or link.name in self._dead:
                        continue  # acknowledged (or unreachable): nothing more to send
                    if link is self.thrusters:
                        self._send(link, Thrust((NEUTRAL_US,) * 4))
                    self._send(link, Disarm())
                    continue
                if not armed:
                    self._send(link, Heartbeat())
                    continue
                if link is self.thrusters:
                    self._send(link, Thrust(pulses))
                if link is self.servos and angles is not None:
                    self._send(link, Servo(angles))
            for link in self.links:
                if not (faulted and link.name in self._dead):
                    self._receive(link)
            self.cycles += 1
