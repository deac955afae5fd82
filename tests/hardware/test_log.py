"""The run log is never appended to: each run gets a file of its own; its times are its
clock's; its reader names a binary file and skips a torn last line (issue 15). Backends on the
virtual clock (``conftest.clock``)."""

from __future__ import annotations

import threading

import numpy as np
import pytest

from transboat_gym.backends.hardware.log import RunLog, events_path, read_events, read_samples
from transboat_gym.sysid.logs import read_log

from .conftest import need_hw_extra

pytestmark = pytest.mark.timeout(60)


def _run(log: RunLog, n: int = 12) -> None:
    for k in range(n):
        log.sample(np.array([0.01 * k, 0, 0, 0.1, 0, 0]), [0.0, 1.0, 0.0, 1.0], 0.0)
        log.event("tx", seq=k)
    log.close()


def test_a_fixed_log_path_already_taken_gets_a_new_name_and_the_old_file_stays(tmp_path):
    path = tmp_path / "boat.jsonl"
    first = RunLog(path, dt=0.1)
    _run(first)
    before = path.read_bytes()
    second = RunLog(path, dt=0.1)  # a second run with the same fixed `log:` path
    _run(second, 14)
    assert first.path == path and second.path != path
    assert second.path.name == "boat-2.jsonl" and events_path(second.path).is_file()
    assert path.read_bytes() == before  # nothing appended to the first run
    assert len(read_samples(path)) == 12 and len(read_samples(second.path)) == 14
    assert len(read_events(path)) == 12 and len(read_events(second.path)) == 14
    for p in (path, second.path):  # each one a valid log: time never restarts mid-file
        assert len(read_log(p)["t"]) == len(read_samples(p))


def test_an_orphan_events_file_is_not_appended_to_either(tmp_path):
    path = tmp_path / "boat.jsonl"
    events_path(path).write_text('{"t": 5.0, "kind": "tx"}\n')
    log = RunLog(path)
    _run(log)
    assert log.path.name == "boat-2.jsonl" and not path.exists()
    assert len(events_path(path).read_text().splitlines()) == 1


def test_runs_opening_the_same_name_at_once_get_one_file_each(tmp_path):
    path = tmp_path / "boat-20260101-120000.jsonl"  # {time} has a resolution of 1 s
    logs: list[RunLog] = []
    lock = threading.Lock()
    go = threading.Barrier(6, timeout=30)

    def open_one():
        go.wait()
        log = RunLog(path, dt=0.1)
        with lock:
            logs.append(log)

    threads = [threading.Thread(target=open_one) for _ in range(6)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=30)
    assert len(logs) == 6 and len({log.path for log in logs}) == 6
    for log in logs:
        _run(log)
        assert len(read_log(log.path)["t"]) == 12
        heads = [line for line in log.path.read_text().splitlines() if '"format"' in line]
        assert len(heads) == 1


def test_two_backends_started_in_the_same_second_write_two_logs(tmp_path, clock):
    need_hw_extra()
    from transboat_gym.backends.base import Command
    from transboat_gym.backends.hardware import HardwareBackend
    from transboat_gym.backends.hardware.twin import DigitalTwin

    template = str(tmp_path / "boat-{time}.jsonl")
    with DigitalTwin(clock=clock) as a, DigitalTwin(clock=clock) as b:  # the default limits
        backends = [HardwareBackend(t.config(log=template), clock=clock) for t in (a, b)]
        try:
            for be in backends:
                be.reset()
            for _ in range(11):  # sysid needs 10 rows
                for be in backends:
                    be.apply(Command(np.zeros(4), 0.0))
                    be.observe()
        finally:
            for be in backends:
                be.close()
    paths = [be.log.path for be in backends]
    assert paths[0] != paths[1] and all(p.parent == tmp_path for p in paths)
    for p in paths:
        samples = read_samples(p)
        assert len(samples) == 12 and samples[0].get("reset") is True
        assert len(read_log(p)["t"]) == 12


def _refuse(token: str) -> None:
    raise AssertionError(f"{token} in the log")


def test_a_non_finite_number_is_logged_as_null_never_as_a_nan_token(tmp_path):
    import json

    log = RunLog(tmp_path / "run.jsonl")
    log.sample(np.array([np.nan, 0, 0, np.inf, 0, 0]), [0.0, -np.inf, 0.0, 0.0], 0.0)
    log.event("pose", q=np.array([np.nan, 1.0]))
    log.close()
    for p in (log.path, events_path(log.path)):
        text = p.read_text()
        assert "NaN" not in text and "Infinity" not in text
        for line in text.splitlines():  # strict JSON
            json.loads(line, parse_constant=_refuse)
    rec = read_samples(log.path)[0]
    assert rec["x"] is None and rec["u"] is None and rec["f"][1] is None


def test_the_log_stamps_the_time_of_its_clock(tmp_path):
    from transboat_gym.backends.hardware.clock import VirtualClock

    with VirtualClock(start_s=1000.0) as clock:
        log = RunLog(tmp_path / "run.jsonl", clock=clock)
        for k in range(3):
            clock.sleep(0.25)
            log.sample(np.zeros(6), np.zeros(4), 0.0)
            log.event("tx", seq=k)
        log.close()
    assert [r["t"] for r in read_samples(log.path)] == [0.25, 0.5, 0.75]
    assert [r["t"] for r in read_events(log.path)] == [0.25, 0.5, 0.75]


def test_a_virtual_clock_run_logs_virtual_times(tmp_path, clock):
    """The backend hands its clock to its log: one sample per control period of 0.1 s."""
    need_hw_extra()
    from transboat_gym.backends.base import Command
    from transboat_gym.backends.hardware import HardwareBackend
    from transboat_gym.backends.hardware.twin import DigitalTwin

    with DigitalTwin(clock=clock) as twin:
        with HardwareBackend(twin.config(log=tmp_path / "run.jsonl"), clock=clock) as be:
            be.reset()
            for _ in range(5):
                be.apply(Command(np.zeros(4), 0.0))
                be.observe()
    t = np.array([r["t"] for r in read_samples(be.log.path)])
    assert np.allclose(np.diff(t), 0.1, atol=1e-9)  # the pacer's ticks, exactly


def test_a_binary_log_is_an_error_naming_the_file(tmp_path):
    path = tmp_path / "run.jsonl"
    path.write_bytes(b'{"t": 0.0}\n\xff\xfe\x00garbage\n')
    with pytest.raises(ValueError, match=r"run log .*run\.jsonl is not UTF-8 text .*line 2"):
        read_samples(path)
    with pytest.raises(ValueError, match=r"run log .*run\.events\.jsonl does not exist"):
        read_events(path)


def test_a_torn_last_line_is_skipped_and_a_bad_line_before_it_is_an_error(tmp_path):
    log = RunLog(tmp_path / "run.jsonl")
    _run(log, 3)
    with open(log.path, "ab") as fh:
        fh.write(b'{"t": 9.0, "x": 0.')  # the crash tore the last line
    assert len(read_samples(log.path)) == 3
    with open(log.path, "ab") as fh:
        fh.write(b"\n{}\n")  # now it is a line in the middle
    with pytest.raises(ValueError, match=r"run\.jsonl: line 5 is not JSON"):
        read_samples(log.path)
