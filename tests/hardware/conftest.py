"""Shared pieces of the hardware tests: nothing here needs the real boat (that is the
``hardware`` marker, deselected in CI). Every blocking call has a timeout.

Timing is checked on a :class:`VirtualClock` (the ``clock`` fixture): the emulator, the twin,
the backend and the test's thread share one simulated time that moves only while all of them
wait, so an assertion on when something happened holds on a loaded machine. Real-time
figures are ``benchmarks/bench_hardware.py``'s."""

from __future__ import annotations

import time

import pytest

from transboat_gym.backends.hardware.clock import VirtualClock


def need_hw_extra() -> None:
    """Skip the calling module without the ``hw`` extra (pyserial, natnet)."""
    pytest.importorskip("serial", reason="needs the hw extra: pip install -e '.[hw]' (pyserial)")
    pytest.importorskip("natnet", reason="needs the hw extra: pip install -e '.[hw]' (natnet)")


@pytest.fixture
def clock():
    """A virtual clock the test's thread takes part in (components get it as ``clock=``)."""
    with VirtualClock() as c:
        yield c


def wait_for(pred, timeout_s: float, period_s: float = 0.005, clock=None) -> bool:
    """Poll ``pred()`` until true or ``timeout_s`` passes on ``clock`` (default real time);
    returns the last value."""
    if clock is None:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if pred():
                return True
            time.sleep(period_s)
        return bool(pred())
    deadline = clock.now() + timeout_s
    while clock.now() < deadline:
        if pred():
            return True
        clock.sleep(period_s)
    return bool(pred())
