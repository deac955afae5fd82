"""The virtual clock: time moves only when every participant waits, in deadline order, and
bytes in flight hold it; the real clock's waits."""

from __future__ import annotations

import os
import threading
import time

import pytest

from transboat_gym.backends.hardware.clock import REAL, VirtualClock, readable_bytes

pytestmark = pytest.mark.timeout(20)


def test_sleep_advances_to_the_deadline_at_once_in_real_time():
    with VirtualClock() as clock:
        clock.sleep(3600.0)  # an hour of virtual time: no real wait
        assert clock.now() == 3600.0
        assert clock.advances == 1


def test_time_stands_still_while_a_participant_runs():
    with VirtualClock() as clock:
        seen: list[float] = []
        busy = threading.Event()

        def sleeper() -> None:
            clock.sleep(0.5)
            seen.append(clock.now())

        t = clock.thread(sleeper, "sleeper")
        t.start()
        # this thread takes part and does not wait on the clock: the sleeper cannot wake
        busy.wait(0.2)
        assert seen == [] and clock.now() == 0.0
        clock.sleep(1.0)  # now both wait: 0.5 first, then 1.0
        t.join(5)
        assert seen == [0.5] and clock.now() == 1.0


def test_waiters_wake_in_deadline_order_whatever_the_start_order():
    with VirtualClock() as clock:
        order: list[tuple[str, float]] = []
        lock = threading.Lock()

        def make(name: str, s: float):
            def run() -> None:
                for _ in range(3):
                    clock.sleep(s)
                    with lock:
                        order.append((name, clock.now()))

            return clock.thread(run, name)

        threads = [make("slow", 0.3), make("fast", 0.1)]
        for t in threads:
            t.start()
        clock.sleep(1.0)
        for t in threads:
            t.join(5)
    times = [t for _, t in order]
    assert times == sorted(times)
    assert [n for n, t in order if n == "fast"] == ["fast"] * 3
    assert [round(t, 9) for n, t in order if n == "fast"] == [0.1, 0.2, 0.3]
    assert [round(t, 9) for n, t in order if n == "slow"] == [0.3, 0.6, 0.9]


def test_an_event_set_by_a_participant_wakes_its_waiter_without_advancing():
    with VirtualClock() as clock:
        ev = clock.event()
        got: list[tuple[bool, float]] = []

        def waiter() -> None:
            got.append((clock.wait(ev, 10.0), clock.now()))

        t = clock.thread(waiter, "waiter")
        t.start()
        clock.sleep(0.25)
        ev.set()
        t.join(5)
        assert got == [(True, 0.25)]


def test_readable_descriptor_wakes_and_bytes_in_flight_hold_time():
    r, w = os.pipe()
    try:
        with VirtualClock() as clock:
            led = clock.ledger("pipe", visible=lambda: readable_bytes(r))
            woke: list[float] = []

            def reader() -> None:
                assert clock.wait(None, 5.0, fds=[r])
                woke.append(clock.now())
                led.add_got(len(os.read(r, 100)))

            t = clock.thread(reader, "reader")
            t.start()
            clock.sleep(0.1)
            led.add_sent(3)  # counted before the write: in flight until readable
            os.write(w, b"abc")
            clock.sleep(0.0)
            t.join(5)
            assert woke == [0.1] and led.settled()
            assert clock.settle_timeouts == 0
    finally:
        os.close(r)
        os.close(w)


def test_unsettled_ledger_gives_up_after_the_settle_timeout():
    with VirtualClock(settle_timeout_s=0.05) as clock:
        led = clock.ledger("lost", visible=lambda: 0)
        led.add_sent(1)  # a byte that never arrives
        clock.sleep(1.0)
        assert clock.now() == 1.0 and clock.settle_timeouts == 1
        clock.sleep(1.0)  # the lost byte was written off: no second wait
        assert clock.now() == 2.0 and clock.settle_timeouts == 1


def test_a_non_participant_does_not_hold_time():
    with VirtualClock() as clock:
        stop = threading.Event()

        def outsider() -> None:  # a plain thread (a library's receiver) spinning
            while not stop.is_set():
                time.sleep(0.001)

        t = threading.Thread(target=outsider, daemon=True)
        t.start()
        clock.sleep(2.0)
        stop.set()
        t.join(5)
        assert clock.now() == 2.0


def test_real_clock_waits_for_event_fd_or_timeout():
    ev = threading.Event()
    ev.set()
    assert REAL.wait(ev, 5.0) is True
    r, w = os.pipe()
    try:
        os.write(w, b"x")
        assert REAL.wait(None, 5.0, fds=[r]) is True
        os.read(r, 1)
        assert REAL.wait(threading.Event(), 0.0, fds=[r]) is False
    finally:
        os.close(r)
        os.close(w)
    assert REAL.ledger("anything").settled()
