"""Against a real board on the boat (the ``hardware`` marker: CI deselects it with
``-m "not hardware"``; everything else under tests/hardware runs on emulators, the twin or
simavr). Opt in by naming the board's port: ``TRANSBOAT_BOARD=/dev/ttyACM0 python -m pytest
-m hardware tests/hardware/test_real_board.py``. The test never arms the board: it sends
HEARTBEAT and DISARM only, so the thrusters stay at neutral."""

from __future__ import annotations

import os
import time

import pytest

from transboat_gym.backends.hardware import protocol as p

from .conftest import need_hw_extra

pytestmark = [pytest.mark.hardware, pytest.mark.timeout(30)]
PORT = os.environ.get("TRANSBOAT_BOARD")


@pytest.mark.skipif(not PORT, reason="set TRANSBOAT_BOARD to a board's serial port")
def test_a_real_board_announces_itself_and_answers_disarmed_at_neutral():
    need_hw_extra()
    from transboat_gym.backends.hardware.link import BoardLink

    link = BoardLink(PORT, "board")  # a device path: waits for the boot announcement
    try:
        assert link.boot_telemetry is not None
        got: dict[int, p.Telemetry] = {}
        for msg in (p.Heartbeat(), p.Disarm()):
            seq = link.send(msg)
            deadline = time.monotonic() + 2.0  # a bound against hanging, not a measurement
            while seq not in got and time.monotonic() < deadline:
                got.update((s, m) for s, m in link.receive() if isinstance(m, p.Telemetry))
            assert seq in got, f"{PORT} did not acknowledge {type(msg).__name__}"
            t = got[seq]
            assert not t.armed and t.pulse_us == (1500,) * 4, t
    finally:
        link.close()
