"""Shared pieces of the hardware tests: nothing here needs the real boat (that is the
``hardware`` marker, deselected in CI). Every blocking call has a timeout."""

from __future__ import annotations

import time

import pytest


def need_hw_extra() -> None:
    """Skip the calling module without the ``hw`` extra (pyserial, natnet)."""
    pytest.importorskip("serial", reason="needs the hw extra: pip install -e '.[hw]' (pyserial)")
    pytest.importorskip("natnet", reason="needs the hw extra: pip install -e '.[hw]' (natnet)")


def wait_for(pred, timeout_s: float, period_s: float = 0.005) -> bool:
    """Poll ``pred()`` until true or ``timeout_s`` passes; returns the last value."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if pred():
            return True
        time.sleep(period_s)
    return bool(pred())
