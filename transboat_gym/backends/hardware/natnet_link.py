"""The NatNet sockets to Motive: bound to the configured interface, open only to the Motive PC.

What :class:`NatNetLink` does that the ``natnet`` package's client does not (it binds its data
socket to ``0.0.0.0``, takes a frame from any host and lets one malformed packet end its
receive threads):

* both sockets bind to ``mocap.local`` (the multicast data socket to the group, joined on that
  interface), never to every interface;
* a datagram is taken only from the Motive PC, ``mocap.server``, from its command or data port
  (Motive sends from those); any other is dropped and counted as ``foreign``;
* a packet whose header disagrees with its length, one that does not parse, or a frame before
  the server's description is dropped and counted as ``malformed``; an exception raised by the
  frame handler is counted as ``errors``; the receive thread goes on in every case.

The packets are parsed by the ``natnet`` package (``ServerInfo``, ``DataFrame``); NatNet 3.x
over UDP, one packet per datagram: ``message_id u16 | size u16 | body``.

Time: ``clock`` (:mod:`.clock`, default the real monotonic clock) times the connect's resends,
its deadline and the unicast keep-alives, and runs the receive thread. On a
:class:`~.clock.VirtualClock` the datagrams in flight are counted, each direction by its
reader: the link keeps ``natnet:<its command port>`` (every datagram from Motive's addresses,
which a :class:`~.mocap.FakeMotive` on that clock counts as it sends), the fake server keeps
``natnet-req:<its command port>`` (the link's requests), so virtual time never passes a
datagram on its way.
"""

from __future__ import annotations

import socket
import struct
from collections.abc import Callable
from typing import Any

from .clock import REAL, Clock

__all__ = ["NatNetLink", "frames_ledger_key", "requests_ledger_key"]

NAT_CONNECT, NAT_SERVERINFO, NAT_FRAMEOFDATA, NAT_KEEPALIVE = 0, 1, 7, 10
KEEPALIVE_S = 0.1  # unicast: Motive forgets a client that stops sending
POLL_S = 0.1  # the receive thread checks for close() this often
MAX_DATAGRAM = 65535


def frames_ledger_key(client_port: int) -> str:
    """The in-flight count of Motive's datagrams to the link whose command socket is on
    ``client_port``."""
    return f"natnet:{int(client_port)}"


def requests_ledger_key(server_port: int) -> str:
    """The in-flight count of the requests to a fake Motive on command port ``server_port``."""
    return f"natnet-req:{int(server_port)}"


class NatNetLink:
    """Connect to Motive (``NAT_CONNECT`` -> ``NAT_SERVERINFO`` within ``connect_timeout_s``,
    else ``TimeoutError``) and call ``on_frame(frame)`` for each parsed ``DataFrame`` from the
    receive thread. ``config``: a :class:`~.mocap.MocapConfig`. :attr:`counts`: datagrams
    dropped by kind (``foreign``, ``malformed``, ``errors``). ``clock``: the time of the
    connect, the keep-alives and the receive thread's waits."""

    def __init__(self, config: Any, on_frame: Callable[[Any], None], clock: Clock = REAL) -> None:
        from natnet.data_frame import DataFrame  # the hw extra
        from natnet.packet_buffer import PacketBuffer
        from natnet.server_info import ServerInfo

        self._parsers = (DataFrame, PacketBuffer, ServerInfo)
        self.config = config
        self._clock = clock
        self._on_frame = on_frame
        self._server = (config.server, config.command_port)
        self._sources = {(config.server, config.command_port), (config.server, config.data_port)}
        self.counts = {"foreign": 0, "malformed": 0, "errors": 0}
        self.server_info: Any = None
        self._sockets: list[socket.socket] = []
        self._stop = clock.event()
        self._thread: Any = None
        self._frames_in = clock.ledger("", None)  # none until the command socket is bound
        try:
            self._cmd = self._socket(config.local, 0)
            self._frames_in = clock.ledger(frames_ledger_key(self._cmd.getsockname()[1]), _none)
            if config.multicast is None:
                self._data = self._socket(config.local, 0)
            else:
                self._data = self._socket(config.multicast, config.data_port)
                group = socket.inet_aton(config.multicast) + socket.inet_aton(config.local)
                self._data.setsockopt(socket.IPPROTO_IP, socket.IP_ADD_MEMBERSHIP, group)
            self._connect(config.connect_timeout_s)
        except BaseException:
            self._frames_in.close()
            self._close_sockets()
            raise
        self._thread = clock.thread(self._run, "natnet-receive")
        self._thread.start()

    def _socket(self, addr: str, port: int) -> socket.socket:
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM, socket.IPPROTO_UDP)
        self._sockets.append(s)
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # several clients, one group
        s.bind((addr, port))
        s.setblocking(False)
        return s

    @property
    def local_addresses(self) -> list[tuple[str, int]]:
        """Where the sockets are bound: ``[command, data]`` as ``(address, port)``."""
        return [s.getsockname() for s in (self._cmd, self._data)]

    def _send(self, message_id: int, text: str = "") -> None:
        body = text.encode() + b"\0"
        out = self._clock.ledger(requests_ledger_key(self._server[1]))  # a fake Motive's
        out.add_sent(1)
        try:
            self._cmd.sendto(struct.pack("<HH", message_id, len(body)) + body, self._server)
        except OSError:
            out.add_got(1)  # not sent: not in flight
            # a network that is down shows as no frames: the pose_stale fault

    def _connect(self, timeout_s: float) -> None:
        deadline = self._clock.now() + timeout_s
        while self.server_info is None:
            left = deadline - self._clock.now()
            if left <= 0:
                raise TimeoutError(f"no NAT_SERVERINFO within {timeout_s} s")
            self._send(NAT_CONNECT, "Ping")  # again every KEEPALIVE_S: a lost one is no matter
            self._poll(min(left, KEEPALIVE_S))

    def _poll(self, timeout_s: float) -> None:
        """Wait up to ``timeout_s`` (or until :meth:`close`) for datagrams and handle every one
        that is there."""
        socks = (self._cmd, self._data)
        if any(s.fileno() < 0 for s in socks):  # closed under us
            self._stop.set()
            return
        self._clock.wait(self._stop, timeout_s, fds=socks)
        for s in socks:
            while True:
                try:
                    data, addr = s.recvfrom(MAX_DATAGRAM)
                except (BlockingIOError, InterruptedError):
                    break
                except OSError:  # an ICMP error from an earlier send; the socket lives on
                    break
                self._datagram(data, addr)

    def _datagram(self, data: bytes, addr: tuple[str, int]) -> None:
        if (addr[0], addr[1]) not in self._sources:
            self.counts["foreign"] += 1
            return
        self._frames_in.add_got(1)  # from Motive, whatever it holds: no longer in flight
        DataFrame, PacketBuffer, ServerInfo = self._parsers
        if len(data) < 4 or struct.unpack_from("<H", data, 2)[0] != len(data) - 4:
            self.counts["malformed"] += 1
            return
        message_id = struct.unpack_from("<H", data)[0]
        buf = PacketBuffer(data)
        buf.pointer = 4
        try:
            if message_id == NAT_SERVERINFO:
                info = ServerInfo.read_from_buffer(buf, None)
                self.server_info = info
                return
            if message_id != NAT_FRAMEOFDATA:
                return  # model definitions, responses: not needed for one rigid body
            if self.server_info is None:
                raise ValueError("a frame before the server's description")
            frame = DataFrame.read_from_buffer(buf, self.server_info.nat_net_protocol_version)
        except Exception:  # struct.error, UnicodeDecodeError, ...: whatever garbage raises
            self.counts["malformed"] += 1
            return
        try:
            self._on_frame(frame)
        except Exception:
            self.counts["errors"] += 1

    def _run(self) -> None:
        clock, unicast = self._clock, self.config.multicast is None
        next_keepalive = clock.now()
        while not self._stop.is_set():
            wait_s = POLL_S
            if unicast:
                if clock.now() >= next_keepalive:
                    self._send(NAT_KEEPALIVE)
                    next_keepalive = clock.now() + KEEPALIVE_S
                wait_s = min(wait_s, max(0.0, next_keepalive - clock.now()))
            self._poll(wait_s)

    def _close_sockets(self) -> None:
        for s in self._sockets:
            s.close()

    def close(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
        self._frames_in.close()  # datagrams still coming are no longer waited for
        self._close_sockets()


def _none() -> int:
    """Datagrams readable that the ledger may count as arrived: none (each is counted when
    read, a UDP socket has no byte count of whole datagrams)."""
    return 0
