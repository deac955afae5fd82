"""The wire protocol: CRC vectors, COBS, round trips (also over loop://), fuzzing the decoder.

The protocol's own tests: the fuzzing reads the decoder's private buffer (it stays bounded)."""

from __future__ import annotations

import time

import numpy as np
import pytest

from transboat_gym.backends.hardware import protocol as p


def test_crc16_ccitt_false_vectors():
    # the catalogue check value of CRC-16/CCITT-FALSE, and two more computed by hand-rolled
    # bitwise reference below
    assert p.crc16(b"123456789") == 0x29B1
    assert p.crc16(b"") == 0xFFFF

    def bitwise(data: bytes) -> int:
        c = 0xFFFF
        for b in data:
            c ^= b << 8
            for _ in range(8):
                c = ((c << 1) ^ 0x1021) & 0xFFFF if c & 0x8000 else (c << 1) & 0xFFFF
        return c

    rng = np.random.default_rng(1)
    for n in (1, 2, 7, 31, 200):
        data = rng.integers(0, 256, n, dtype=np.uint8).tobytes()
        assert p.crc16(data) == bitwise(data)
    assert p.crc16(b"A") == 0xB915


@pytest.mark.parametrize(
    "raw, enc",
    [
        (b"\x00", b"\x01\x01"),
        (b"\x00\x00", b"\x01\x01\x01"),
        (b"\x11\x22\x00\x33", b"\x03\x11\x22\x02\x33"),
        (b"\x11\x00\x00\x00", b"\x02\x11\x01\x01\x01"),
    ],
)
def test_cobs_vectors(raw, enc):
    assert p.cobs_encode(raw) == enc
    assert p.cobs_decode(enc) == raw


def test_cobs_long_blocks_round_trip():
    for data in (bytes(range(1, 255)), bytes(range(1, 256)) * 2, bytes(300)):
        enc = p.cobs_encode(data)
        assert 0 not in enc
        assert p.cobs_decode(enc) == data


MESSAGES = [
    p.Thrust((1500, 1100, 1900, 1234)),
    p.Servo((0, 9000, 18000, 4500)),
    p.Arm(),
    p.Disarm(),
    p.Heartbeat(),
    p.Telemetry(65535, p.Flags.ARMED | p.Flags.CLAMPED, (1500,) * 4, (0,) * 4, 250, 16200, 3),
]


@pytest.mark.parametrize("msg", MESSAGES, ids=lambda m: type(m).__name__)
def test_round_trip(msg):
    for seq in (0, 1, 0x1234, 0xFFFF):
        frame = p.encode_frame(msg, seq)
        assert frame.endswith(b"\x00") and 0 not in frame[:-1]
        assert p.decode_frame(frame[:-1]) == (seq, msg)
        assert p.Decoder().feed(frame) == [(seq, msg)]


def test_known_frame_bytes():
    # THRUST seq 7 [1500, 1600, 1400, 1500]: the firmware's tests decode these same bytes
    frame = p.encode_frame(p.Thrust((1500, 1600, 1400, 1500)), 7)
    assert frame.hex() == "0301070bdc0540067805dc0575c500"


def test_corrupted_frames_raise_frame_error_only():
    frame = bytearray(p.encode_frame(p.Thrust((1500,) * 4), 3)[:-1])
    for i in range(len(frame)):
        bad = bytearray(frame)
        bad[i] ^= 0x10
        if 0 in bad:
            continue
        with pytest.raises(p.FrameError):
            p.decode_frame(bytes(bad))
    with pytest.raises(p.FrameError, match="CRC"):
        raw = bytearray(p.cobs_decode(bytes(frame)))
        raw[3] ^= 1
        p.decode_frame(p.cobs_encode(bytes(raw)))
    with pytest.raises(p.FrameError, match="unknown message type"):
        raw = bytes([0x42, 0, 0])
        p.decode_frame(p.cobs_encode(raw + p.crc16(raw).to_bytes(2, "little")))


def test_bad_messages_are_value_errors():
    with pytest.raises(ValueError, match="4 integers"):
        p.encode_frame(p.Thrust((1500, 1500, 70000, 1500)), 1)
    with pytest.raises(ValueError, match="seq"):
        p.encode_frame(p.Arm(), 70000)
    with pytest.raises(ValueError, match="valid message types"):
        p.encode_frame("ARM", 1)  # type: ignore[arg-type]


@pytest.mark.timeout(20)
def test_fuzz_decoder_never_raises_or_stalls():
    rng = np.random.default_rng(20261214)
    dec = p.Decoder()
    good = p.encode_frame(p.Thrust((1600, 1400, 1500, 1500)), 42)
    found = 0
    for _ in range(3000):
        n = int(rng.integers(0, 200))
        # random bytes, biased toward zeros and frame-like fragments
        chunk = rng.integers(0, 256, n, dtype=np.uint8)
        chunk[rng.random(n) < 0.05] = 0
        data = chunk.tobytes()
        if rng.random() < 0.3:
            data += b"\x00" + good
        out = dec.feed(data)
        found += sum(1 for seq, m in out if seq == 42 and m == p.Thrust((1600, 1400, 1500, 1500)))
        assert len(dec._buf) <= p.MAX_ENCODED
    assert found > 500  # the good frames after garbage are recovered
    assert dec.errors > 0  # (a stalling decoder fails by the test's timeout, not a figure)
    # single-frame decoding of random bytes raises FrameError and nothing else
    for _ in range(3000):
        data = rng.integers(1, 256, int(rng.integers(0, 40)), dtype=np.uint8).tobytes()
        try:
            p.decode_frame(data)
        except p.FrameError:
            pass


@pytest.mark.timeout(10)
def test_link_over_loop_url():
    pytest.importorskip("serial", reason="needs the hw extra: pip install -e '.[hw]' (pyserial)")
    from transboat_gym.backends.hardware.link import BoardLink

    link = BoardLink("loop://", "loop")
    seq = link.send(p.Servo((1, 2, 3, 4)))
    got = []
    deadline = time.monotonic() + 2
    while not got and time.monotonic() < deadline:
        got = link.receive()
    assert got == [(seq, p.Servo((1, 2, 3, 4)))]
    link.close()
