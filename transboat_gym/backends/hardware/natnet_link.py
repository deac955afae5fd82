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
"""

from __future__ import annotations

import select
import socket
import struct
import threading
import time
from collections.abc import Callable
from typing import Any

__all__ = ["NatNetLink"]

NAT_CONNECT, NAT_SERVERINFO, NAT_FRAMEOFDATA, NAT_KEEPALIVE = 0, 1, 7, 10
KEEPALIVE_S = 0.1  # unicast: Motive forgets a client that stops sending
POLL_S = 0.1  # the receive thread checks for close() this often
MAX_DATAGRAM = 65535


class NatNetLink:
    """Connect to Motive (``NAT_CONNECT`` -> ``NAT_SERVERINFO`` within ``connect_timeout_s``,
    else ``TimeoutError``) and call ``on_frame(frame)`` for each parsed ``DataFrame`` from the
    receive thread. ``config``: a :class:`~.mocap.MocapConfig`. :attr:`counts`: datagrams
    dropped by kind (``foreign``, ``malformed``, ``errors``)."""

    def __init__(self, config: Any, on_frame: Callable[[Any], None]) -> None:
        from natnet.data_frame import DataFrame  # the hw extra
        from natnet.packet_buffer import PacketBuffer
        from natnet.server_info import ServerInfo

        self._parsers = (DataFrame, PacketBuffer, ServerInfo)
        self.config = config
        self._on_frame = on_frame
        self._server = (config.server, config.command_port)
        self._sources = {(config.server, config.command_port), (config.server, config.data_port)}
        self.counts = {"foreign": 0, "malformed": 0, "errors": 0}
        self.server_info: Any = None
        self._sockets: list[socket.socket] = []
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        try:
            self._cmd = self._socket(config.local, 0)
            if config.multicast is None:
                self._data = self._socket(config.local, 0)
            else:
                self._data = self._socket(config.multicast, config.data_port)
                group = socket.inet_aton(config.multicast) + socket.inet_aton(config.local)
                self._data.setsockopt(socket.IPPROTO_IP, socket.IP_ADD_MEMBERSHIP, group)
            self._connect(config.connect_timeout_s)
        except BaseException:
            self._close_sockets()
            raise
        self._thread = threading.Thread(target=self._run, name="natnet-receive", daemon=True)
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
        try:
            self._cmd.sendto(struct.pack("<HH", message_id, len(body)) + body, self._server)
        except OSError:
            pass  # a network that is down shows as no frames: the pose_stale fault

    def _connect(self, timeout_s: float) -> None:
        deadline = time.monotonic() + timeout_s
        while self.server_info is None:
            left = deadline - time.monotonic()
            if left <= 0:
                raise TimeoutError(f"no NAT_SERVERINFO within {timeout_s} s")
            self._send(NAT_CONNECT, "Ping")  # again every KEEPALIVE_S: a lost one is no matter
            self._poll(min(left, KEEPALIVE_S))

    def _poll(self, timeout_s: float) -> None:
        """Wait up to ``timeout_s`` for datagrams and handle every one that is there."""
        try:
            ready, _, _ = select.select([self._cmd, self._data], [], [], timeout_s)
        except (OSError, ValueError):  # closed under us
            self._stop.set()
            return
        for s in ready:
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
        next_keepalive = time.monotonic()
        while not self._stop.is_set():
            if self.config.multicast is None and time.monotonic() >= next_keepalive:
                self._send(NAT_KEEPALIVE)
                next_keepalive = time.monotonic() + KEEPALIVE_S
            self._poll(POLL_S)

    def _close_sockets(self) -> None:
        for s in self._sockets:
            s.close()

    def close(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
        self._close_sockets()
