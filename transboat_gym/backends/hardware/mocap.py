"""The boat's pose from OptiTrack Motive over NatNet (:class:`~.natnet_link.NatNetLink`, with
the ``natnet`` package's parsers), and a fake Motive server on 127.0.0.1 for tests.

Frames: Motive streams the rigid body's position and quaternion in its Y-up frame; the
conversion to our z-down pool frame is :func:`transboat_gym.sysid.motive.planar_state`, the one
the identification tool uses on the lab's recordings (``x, y`` = Motive ``X, Z``; the heading of
the body's local ``+Z`` axis from ``X`` toward ``Z``). Velocities come from an alpha-beta filter
on ``x, y`` and the unwrapped heading, rotated into the body frame (Eq. 8).

Faults: no valid frame for ``stale_s`` (a frozen stream or a dead network) is ``pose_stale``; a
frame whose rigid body has ``tracking_valid`` false is ``tracking_lost``. A frame whose pose is
not finite or impossible (a coordinate beyond 100 m, a quaternion far from unit norm) is
dropped and counted (:meth:`MocapClient.stats`): the last good pose stands, and only its age
matters, so one bad frame never poisons the filter and a stream of them is ``pose_stale``.

:class:`FakeMotive` speaks enough NatNet 3.1 (``NAT_CONNECT`` -> ``NAT_SERVERINFO``, then
``NAT_FRAMEOFDATA`` with one rigid body) for the ``natnet`` parsers: unicast, to the address
the client's connect and keep-alives come from, from its command port. On a virtual clock it
counts what it sends and receives in the link's ledgers (:mod:`.natnet_link`); a test sending
to the client from the server's socket goes through :meth:`FakeMotive.send_raw`, which counts.
"""

from __future__ import annotations

import ipaddress
import math
import socket
import struct
import threading
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ...sysid.motive import planar_state
from ...validation import check_number
from .clock import REAL, Clock
from .natnet_link import frames_ledger_key, requests_ledger_key

__all__ = ["FakeMotive", "MocapClient", "MocapConfig", "PoseFilter", "pose_to_motive"]

NAT_CONNECT, NAT_SERVERINFO, NAT_FRAMEOFDATA = 0, 1, 7
_PROTOCOL = (3, 1, 0, 0)


@dataclass(frozen=True)
class MocapConfig:
    """Where Motive is. ``multicast=None`` selects unicast."""

    server: str = "127.0.0.1"
    local: str = "127.0.0.1"
    multicast: str | None = "239.255.42.99"
    command_port: int = 1510
    data_port: int = 1511
    rigid_body_id: int = 1
    stale_s: float = 0.1
    connect_timeout_s: float = 3.0
    alpha: float = 0.5
    beta: float = 0.1
    time_scale: float = 1.0  # > 1 only in the digital twin: the pose's clock runs this much faster

    def __post_init__(self) -> None:
        _address(self.server, "server")
        _address(self.local, "local")
        if self.multicast is not None and not _address(self.multicast, "multicast").is_multicast:
            raise ValueError(
                f"multicast must be a multicast group (224.0.0.0/4) or null for unicast, "
                f"got {self.multicast!r}"
            )
        set_ = object.__setattr__
        for name in ("command_port", "data_port"):
            set_(self, name, check_number(getattr(self, name), name, 1, 65535, integer=True))
        set_(self, "rigid_body_id", check_number(self.rigid_body_id, "rigid_body_id", 0,
                                                 2**31 - 1, integer=True))  # fmt: skip
        set_(self, "stale_s", check_number(self.stale_s, "stale_s", 0, 0.5, "s", lo_open=True))
        wait = check_number(self.connect_timeout_s, "connect_timeout_s", 0, 30, "s", lo_open=True)
        set_(self, "connect_timeout_s", wait)
        set_(self, "alpha", check_number(self.alpha, "alpha", 0, 1, lo_open=True))
        set_(self, "beta", check_number(self.beta, "beta", 0, 2))
        ts = check_number(self.time_scale, "time_scale", 0, 100, lo_open=True)
        set_(self, "time_scale", ts)


def _address(value: object, name: str) -> ipaddress.IPv4Address:
    try:
        return ipaddress.IPv4Address(value)  # type: ignore[arg-type]
    except (ipaddress.AddressValueError, ValueError, TypeError):
        msg = f"{name} must be an IPv4 address such as 192.168.1.10, got {value!r}"
        raise ValueError(msg) from None


class PoseFilter:
    """Alpha-beta filter on ``[x, y, psi]`` (psi unwrapped); :meth:`update` returns
    ``q (6,)`` with the body-frame velocities."""

    def __init__(self, alpha: float = 0.5, beta: float = 0.1) -> None:
        if not (0 < alpha <= 1 and 0 <= beta <= 2):
            raise ValueError(f"need 0 < alpha <= 1 and 0 <= beta <= 2, got {alpha}, {beta}")
        self.alpha, self.beta = alpha, beta
        self._x: np.ndarray | None = None
        self._v = np.zeros(3)
        self._t = 0.0

    def update(self, t: float, eta: np.ndarray) -> np.ndarray:
        eta = np.asarray(eta, dtype=np.float64).copy()
        if self._x is None:
            self._x, self._t = eta, t
        else:
            eta[2] = self._x[2] + (eta[2] - self._x[2] + math.pi) % (2 * math.pi) - math.pi
            dt = t - self._t
            if dt > 0:
                pred = self._x + self._v * dt
                res = eta - pred
                self._x = pred + self.alpha * res
                self._v = self._v + self.beta * res / dt
                self._t = t
        c, s = math.cos(self._x[2]), math.sin(self._x[2])
        xd, yd, r = self._v
        return np.array([*self._x, c * xd + s * yd, -s * xd + c * yd, r])


def pose_to_motive(x: float, y: float, psi: float) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """Our ``(x, y, psi)`` as Motive's position ``(X, Y, Z)`` and quaternion ``(qx, qy, qz, qw)``
    of a level rigid body (the inverse of ``planar_state``: a rotation about Motive's ``-Y``
    by ``psi - pi/2`` takes the body's ``+Z`` to heading ``psi``)."""
    # planar_state: heading = atan2(1 - 2(qx^2 + qy^2), 2(qx qz + qw qy)); for a rotation
    # about Y by angle a: qy = sin(a/2), qw = cos(a/2) -> heading = atan2(cos a, sin a) = pi/2 - a
    a = math.pi / 2 - psi
    return (x, 0.0, y), (0.0, math.sin(a / 2), 0.0, math.cos(a / 2))


class MocapClient:
    """Latest pose of one rigid body. ``on_pose(t, q)`` is called for each valid frame."""

    def __init__(
        self,
        config: MocapConfig,
        on_pose: Callable[[float, np.ndarray], None] | None = None,
        clock: Clock = REAL,
    ) -> None:
        from .natnet_link import NatNetLink

        self._clock = clock
        self.config = config
        self._filter = PoseFilter(config.alpha, config.beta)
        self._lock = threading.Lock()
        self._on_pose = on_pose
        self.q: np.ndarray | None = None
        self.t_valid = -math.inf
        self.tracking_valid = True
        self.frames = 0
        self.bad_poses = 0  # frames of our body with a non-finite or impossible pose: dropped
        try:
            self._link = NatNetLink(config, self._frame, clock=clock)
        except TimeoutError:
            raise TimeoutError(
                f"no NatNet server answered at {config.server}:{config.command_port} within "
                f"{config.connect_timeout_s} s (is Motive streaming?)"
            ) from None

    @property
    def local_addresses(self) -> list[tuple[str, int]]:
        """Where the NatNet sockets are bound: ``[command, data]``."""
        return self._link.local_addresses

    def stats(self) -> dict[str, int]:
        """Frame counts: ``frames`` (of our rigid body), ``bad_poses`` (non-finite or
        impossible, dropped), and the datagrams dropped by the link: ``foreign`` (not from
        Motive), ``malformed`` (did not parse), ``errors`` (the handler raised)."""
        with self._lock:
            counts = {"frames": self.frames, "bad_poses": self.bad_poses}
        return {**counts, **self._link.counts}

    def _frame(self, frame: object) -> None:
        now = self._clock.now()
        for rb in getattr(frame, "rigid_bodies", None) or ():
            if rb.id_num != self.config.rigid_body_id:
                continue
            with self._lock:
                self.frames += 1
                valid = rb.tracking_valid is not False
                if valid and not _plausible(rb.pos, rb.rot):
                    self.bad_poses += 1  # the last good pose stands; its age trips pose_stale
                    return
                self.tracking_valid = valid
                if not valid:
                    return
                raw = np.array([[now, *rb.rot, *rb.pos]])
                _, eta = planar_state(raw)
                self.q = self._filter.update(now * self.config.time_scale, eta[0])
                self.t_valid = now
                q = self.q.copy()
            if self._on_pose is not None:
                self._on_pose(now, q)

    def fault(self, now: float | None = None) -> tuple[str, str] | None:
        """``(fault, detail)`` or ``None``: ``tracking_lost`` or ``pose_stale``."""
        now = self._clock.now() if now is None else now
        with self._lock:
            if not self.tracking_valid:
                return (
                    "tracking_lost",
                    f"Motive reports rigid body {self.config.rigid_body_id} lost",
                )
            age = now - self.t_valid
        if age > self.config.stale_s:
            what = "no pose yet" if math.isinf(age) else f"last valid pose {age:.3f} s ago"
            return "pose_stale", f"{what} (limit {self.config.stale_s} s)"
        return None

    def latest(self) -> np.ndarray | None:
        with self._lock:
            return None if self.q is None else self.q.copy()

    def close(self) -> None:
        self._link.close()


MAX_POSITION_M = 100.0  # far beyond any capture volume: a larger coordinate is garbage


def _plausible(pos: object, rot: object) -> bool:
    """A position of 3 finite coordinates within ``MAX_POSITION_M`` and a finite quaternion of
    4 components with a norm near 1 (Motive sends unit quaternions)."""
    try:
        p = [float(a) for a in pos]  # type: ignore[attr-defined]
        r = [float(a) for a in rot]  # type: ignore[attr-defined]
    except (TypeError, ValueError):
        return False
    if len(p) != 3 or len(r) != 4 or not all(map(math.isfinite, p + r)):
        return False
    norm = math.sqrt(sum(a * a for a in r))
    return max(map(abs, p)) <= MAX_POSITION_M and abs(norm - 1.0) < 0.1


class FakeMotive:
    """A NatNet 3.1 server on ``127.0.0.1``: streams ``pose_fn() -> (x, y, psi)`` at ``rate_hz``.

    ``frozen`` stops the stream (a hung Motive); ``tracking_valid = False`` flags the body lost.
    """

    def __init__(
        self,
        pose_fn: Callable[[], tuple[float, float, float]],
        rate_hz: float = 120.0,
        rigid_body_id: int = 1,
        clock: Clock = REAL,
    ) -> None:
        self._clock = clock
        self.pose_fn = pose_fn
        self.period = 1.0 / rate_hz
        self.rigid_body_id = rigid_body_id
        self.frozen = False
        self.tracking_valid = True
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._sock.bind(("127.0.0.1", 0))
        self._sock.settimeout(0.0)
        self.command_port = self._sock.getsockname()[1]
        # the client's requests until this server read them (time waits for them in flight)
        self._requests_in = clock.ledger(requests_ledger_key(self.command_port), _none)
        self._client: tuple[str, int] | None = None
        self._frame = 0
        self._stop = clock.event()
        self._thread = clock.thread(self._run, "fake-motive")
        self._thread.start()

    def config(self, **overrides: object) -> MocapConfig:
        """The client configuration that reaches this server (unicast)."""
        return MocapConfig(
            server="127.0.0.1", local="127.0.0.1", multicast=None,
            command_port=self.command_port, rigid_body_id=self.rigid_body_id, **overrides,
        )  # fmt: skip

    @staticmethod
    def _packet(message_id: int, body: bytes) -> bytes:
        return struct.pack("<HH", message_id, len(body)) + body

    def _server_info(self) -> bytes:
        name = b"FakeMotive".ljust(256, b"\0")
        return self._packet(NAT_SERVERINFO, name + bytes([3, 1, 0, 0]) + bytes(_PROTOCOL))

    def _data_frame(self, x: float, y: float, psi: float) -> bytes:
        pos, rot = pose_to_motive(x, y, psi)
        self._frame += 1
        body = struct.pack("<III", self._frame, 0, 0)  # frame number, marker sets, unlabeled
        body += struct.pack("<I", 1)  # one rigid body
        body += struct.pack("<I3f4ffH", self.rigid_body_id, *pos, *rot, 0.0005,
                            1 if self.tracking_valid else 0)  # fmt: skip
        body += struct.pack("<III", 0, 0, 0)  # skeletons, labeled markers, force plates
        body += struct.pack("<I", 0)  # devices
        body += struct.pack("<IIdQQQH", 0, 0, self._clock.now(), 0, 0, 0, 0)  # suffix
        return self._packet(NAT_FRAMEOFDATA, body)

    @property
    def client(self) -> tuple[str, int] | None:
        """The client's address the frames go to (``None`` before it connected)."""
        return self._client

    def frame_bytes(self, x: float, y: float, psi: float) -> bytes:
        """The next ``NAT_FRAMEOFDATA`` packet for this pose (what the stream sends)."""
        return self._data_frame(x, y, psi)

    def send_raw(self, data: bytes) -> None:
        """Send ``data`` to the client from this server's socket (tests: garbled packets)."""
        if self._client is not None:
            self._send(data, self._client)

    def _send(self, data: bytes, addr: tuple[str, int]) -> None:
        """One datagram to the client, counted in flight until its link read it."""
        out = self._clock.ledger(frames_ledger_key(addr[1]))  # a NatNetLink on this clock
        out.add_sent(1)
        try:
            self._sock.sendto(data, addr)
        except OSError:
            out.add_got(1)  # not sent: not in flight
            raise

    def _run(self) -> None:
        next_t = self._clock.now()
        while not self._stop.is_set():
            while True:
                try:
                    data, addr = self._sock.recvfrom(2048)
                except (BlockingIOError, OSError):
                    break
                self._requests_in.add_got(1)
                if len(data) >= 4 and struct.unpack_from("<H", data)[0] == NAT_CONNECT:
                    self._client = addr
                    try:
                        self._send(self._server_info(), addr)
                    except OSError:
                        pass  # lost: the client asks again
                elif self._client is None:
                    self._client = addr
            now = self._clock.now()
            if now >= next_t:
                next_t += self.period
                if next_t < now:
                    next_t = now + self.period
                if self._client is not None and not self.frozen:
                    try:
                        self._send(self._data_frame(*self.pose_fn()), self._client)
                    except OSError:
                        pass  # lost, as a datagram may be
            wait_s = max(0.0, next_t - self._clock.now())  # a request wakes it sooner
            self._clock.wait(self._stop, wait_s, fds=(self._sock,))

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)
        self._requests_in.close()
        self._sock.close()


def _none() -> int:
    """Datagrams readable that count as arrived: none (each is counted when read)."""
    return 0
