"""The wire protocol between the host and the boat's Arduino Mega boards.

Layout (``docs/hardware-protocol.md`` is the full specification, the firmware in ``firmware/``
implements the same): a frame is ``COBS(type u8 | seq u16 | body | crc u16) 0x00``, integers
little-endian, ``crc`` = CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF, not reflected, xorout 0;
check value ``crc16(b"123456789") == 0x29B1``) over ``type | seq | body``.

Host -> board: THRUST (4 pulse widths [us]), SERVO (4 angles [0.01 deg]), ARM, DISARM,
HEARTBEAT. Board -> host: TELEMETRY, the acknowledgement of every valid frame (echoed sequence
number, flags, applied outputs, time since the last valid frame, supply voltage, error count).

Errors: :func:`decode_frame` raises only :class:`FrameError` (a ``ValueError``);
:meth:`Decoder.feed` never raises on any input (it counts what it drops) and holds at most
:data:`MAX_ENCODED` bytes, so garbage can neither crash nor stall the reader.
"""

from __future__ import annotations

import enum
import struct
from dataclasses import dataclass

__all__ = [
    "MAX_ENCODED",
    "Arm",
    "Decoder",
    "Disarm",
    "Flags",
    "FrameError",
    "Heartbeat",
    "Message",
    "MsgType",
    "Servo",
    "Telemetry",
    "Thrust",
    "cobs_decode",
    "cobs_encode",
    "crc16",
    "decode_frame",
    "encode_frame",
]

#: Largest decoded frame (type + seq + body + crc) [bytes]; TELEMETRY is the longest (30).
MAX_FRAME = 32
#: Largest encoded frame without its delimiter [bytes] (COBS adds 1 byte per 254).
MAX_ENCODED = MAX_FRAME + 1


class FrameError(ValueError):
    """A frame that cannot be decoded: bad COBS, CRC, length or type. The message says which."""


class MsgType(enum.IntEnum):
    THRUST = 0x01
    SERVO = 0x02
    ARM = 0x03
    DISARM = 0x04
    HEARTBEAT = 0x05
    TELEMETRY = 0x81


class Flags(enum.IntFlag):
    """TELEMETRY status bits."""

    ARMED = 0x01  # outputs follow commands; else thrusters neutral, servos hold
    FAILSAFE = 0x02  # the link watchdog tripped since the last ARM (thrust neutral, disarmed)
    REJECTED = 0x04  # the acknowledged frame was well formed but refused (e.g. THRUST disarmed)
    CLAMPED = 0x08  # the acknowledged command was clamped to the allowed range
    WDT_RESET = 0x10  # the board last restarted from its hardware watchdog


# ---------------------------------------------------------------------- CRC and COBS
def _crc_table() -> tuple[int, ...]:
    table = []
    for b in range(256):
        c = b << 8
        for _ in range(8):
            c = ((c << 1) ^ 0x1021) if c & 0x8000 else (c << 1)
        table.append(c & 0xFFFF)
    return tuple(table)


_CRC_TABLE = _crc_table()


def crc16(data: bytes) -> int:
    """CRC-16/CCITT-FALSE of ``data`` (poly 0x1021, init 0xFFFF, no reflection, xorout 0)."""
    c = 0xFFFF
    for b in data:
        c = ((c << 8) & 0xFFFF) ^ _CRC_TABLE[((c >> 8) ^ b) & 0xFF]
    return c


def cobs_encode(data: bytes) -> bytes:
    """Consistent Overhead Byte Stuffing: ``data`` with no zero byte, one byte longer per 254."""
    out = bytearray([0])
    code_at, code = 0, 1
    for b in data:
        if b == 0:
            out[code_at] = code
            code_at, code = len(out), 1
            out.append(0)
        else:
            out.append(b)
            code += 1
            if code == 0xFF:
                out[code_at] = code
                code_at, code = len(out), 1
                out.append(0)
    out[code_at] = code
    return bytes(out)


def cobs_decode(data: bytes) -> bytes:
    """The inverse of :func:`cobs_encode`; :class:`FrameError` for a malformed block."""
    out = bytearray()
    i, n = 0, len(data)
    while i < n:
        code = data[i]
        if code == 0:
            raise FrameError("COBS: zero byte inside a frame")
        end = i + code
        if end > n:
            raise FrameError("COBS: block runs past the end of the frame")
        block = data[i + 1 : end]
        if 0 in block:
            raise FrameError("COBS: zero byte inside a frame")
        out += block
        i = end
        if code != 0xFF and i < n:
            out.append(0)
    return bytes(out)


# ---------------------------------------------------------------------- messages
@dataclass(frozen=True)
class Thrust:
    """Pulse widths of thrusters 1-4 [us] (the board clamps them, ``docs/hardware-protocol``)."""

    pulse_us: tuple[int, int, int, int]


@dataclass(frozen=True)
class Servo:
    """Angles of servos 1-4 [0.01 deg] (0..18000)."""

    angle_cdeg: tuple[int, int, int, int]


@dataclass(frozen=True)
class Arm:
    pass


@dataclass(frozen=True)
class Disarm:
    pass


@dataclass(frozen=True)
class Heartbeat:
    pass


@dataclass(frozen=True)
class Telemetry:
    """The board's acknowledgement of one valid frame.

    Attributes:
        ack_seq: the sequence number of the frame acknowledged.
        flags: :class:`Flags`.
        pulse_us: thruster pulse widths being output now [us].
        angle_cdeg: servo angles being output now [0.01 deg].
        since_valid_ms: time since the previous valid frame [ms] (saturates at 65535).
        supply_mv: supply voltage [mV].
        rx_errors: frames dropped by the board (COBS/CRC/length), wrapping at 65536.
    """

    ack_seq: int
    flags: Flags
    pulse_us: tuple[int, int, int, int]
    angle_cdeg: tuple[int, int, int, int]
    since_valid_ms: int
    supply_mv: int
    rx_errors: int

    @property
    def armed(self) -> bool:
        return bool(self.flags & Flags.ARMED)

    @property
    def failsafe(self) -> bool:
        return bool(self.flags & Flags.FAILSAFE)


Message = Thrust | Servo | Arm | Disarm | Heartbeat | Telemetry

_QUAD = struct.Struct("<4H")
_TELEM = struct.Struct("<HB4H4HHHH")
_HEAD = struct.Struct("<BH")
_BODY_SIZE = {
    MsgType.THRUST: _QUAD.size,
    MsgType.SERVO: _QUAD.size,
    MsgType.ARM: 0,
    MsgType.DISARM: 0,
    MsgType.HEARTBEAT: 0,
    MsgType.TELEMETRY: _TELEM.size,
}
_TYPE_OF = {
    Thrust: MsgType.THRUST,
    Servo: MsgType.SERVO,
    Arm: MsgType.ARM,
    Disarm: MsgType.DISARM,
    Heartbeat: MsgType.HEARTBEAT,
    Telemetry: MsgType.TELEMETRY,
}


def _u16s(values: tuple[int, ...], name: str) -> tuple[int, ...]:
    vals = tuple(int(v) for v in values)
    if len(vals) != 4 or not all(0 <= v <= 0xFFFF for v in vals):
        raise ValueError(f"{name} must be 4 integers in [0, 65535], got {values!r}")
    return vals


def _body(msg: Message) -> bytes:
    if isinstance(msg, Thrust):
        return _QUAD.pack(*_u16s(msg.pulse_us, "pulse_us"))
    if isinstance(msg, Servo):
        return _QUAD.pack(*_u16s(msg.angle_cdeg, "angle_cdeg"))
    if isinstance(msg, Telemetry):
        return _TELEM.pack(
            msg.ack_seq,
            int(msg.flags),
            *_u16s(msg.pulse_us, "pulse_us"),
            *_u16s(msg.angle_cdeg, "angle_cdeg"),
            min(int(msg.since_valid_ms), 0xFFFF),
            msg.supply_mv,
            msg.rx_errors & 0xFFFF,
        )
    return b""


def encode_frame(msg: Message, seq: int) -> bytes:
    """``msg`` with sequence number ``seq`` (0..65535) as wire bytes, delimiter included."""
    if type(msg) not in _TYPE_OF:
        valid = ", ".join(t.__name__ for t in _TYPE_OF)
        raise ValueError(f"cannot encode {msg!r}; valid message types are: {valid}")
    if not 0 <= int(seq) <= 0xFFFF:
        raise ValueError(f"seq must be in [0, 65535], got {seq!r}")
    raw = _HEAD.pack(_TYPE_OF[type(msg)], int(seq)) + _body(msg)
    raw += struct.pack("<H", crc16(raw))
    return cobs_encode(raw) + b"\x00"


def decode_frame(encoded: bytes) -> tuple[int, Message]:
    """``(seq, message)`` of one frame's COBS bytes (without the delimiter).

    Raises:
        FrameError: bad COBS, too short or long, CRC mismatch, unknown type, wrong body size.
    """
    if len(encoded) > MAX_ENCODED:
        raise FrameError(f"frame of {len(encoded)} bytes exceeds {MAX_ENCODED}")
    raw = cobs_decode(encoded)
    if len(raw) < _HEAD.size + 2:
        raise FrameError(f"frame of {len(raw)} bytes is shorter than a header and CRC (5)")
    (crc,) = struct.unpack_from("<H", raw, len(raw) - 2)
    if crc16(raw[:-2]) != crc:
        raise FrameError(f"CRC mismatch (got 0x{crc:04X}, computed 0x{crc16(raw[:-2]):04X})")
    code, seq = _HEAD.unpack_from(raw)
    try:
        kind = MsgType(code)
    except ValueError:
        raise FrameError(f"unknown message type 0x{code:02X}") from None
    body = raw[_HEAD.size : -2]
    if len(body) != _BODY_SIZE[kind]:
        raise FrameError(f"{kind.name} body must be {_BODY_SIZE[kind]} bytes, got {len(body)}")
    if kind is MsgType.THRUST:
        return seq, Thrust(_QUAD.unpack(body))
    if kind is MsgType.SERVO:
        return seq, Servo(_QUAD.unpack(body))
    if kind is MsgType.TELEMETRY:
        v = _TELEM.unpack(body)
        return seq, Telemetry(v[0], Flags(v[1] & 0x1F), v[2:6], v[6:10], v[10], v[11], v[12])
    return seq, {MsgType.ARM: Arm, MsgType.DISARM: Disarm, MsgType.HEARTBEAT: Heartbeat}[kind]()


class Decoder:
    """Splits a byte stream into frames. :meth:`feed` never raises and buffers at most
    :data:`MAX_ENCODED` bytes: an over-long run is dropped up to the next delimiter.

    ``errors`` counts the frames dropped; ``last_error`` says why the latest was.
    """

    def __init__(self) -> None:
        self._buf = bytearray()
        self._overflow = False
        self.errors = 0
        self.last_error = ""

    def feed(self, data: bytes) -> list[tuple[int, Message]]:
        out: list[tuple[int, Message]] = []
        for b in bytes(data):
            if b != 0:
                if len(self._buf) < MAX_ENCODED:
                    self._buf.append(b)
                else:
                    self._overflow = True
                continue
            if self._overflow:
                self.errors += 1
                self.last_error = f"frame longer than {MAX_ENCODED} bytes"
            elif self._buf:
                try:
                    out.append(decode_frame(bytes(self._buf)))
                except FrameError as e:
                    self.errors += 1
                    self.last_error = str(e)
            self._buf.clear()
            self._overflow = False
        return out
