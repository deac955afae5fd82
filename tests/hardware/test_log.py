"""The run log is never appended to: each run gets a file of its own (issue 15)."""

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


def _generous(cfg: dict) -> dict:
    """Limits no loaded machine reaches: this test is about the files, not timing."""
    cfg.update(safety={"step_timeout_s": 1.0, "link_timeout_s": 0.25})
    cfg["mocap"] = {**cfg["mocap"], "stale_s": 0.5}
    return cfg


def test_two_backends_started_in_the_same_second_write_two_logs(tmp_path):
    need_hw_extra()
    from transboat_gym.backends.base import Command
    from transboat_gym.backends.hardware import HardwareBackend
    from transboat_gym.backends.hardware.twin import DigitalTwin

    template = str(tmp_path / "boat-{time}.jsonl")
    with DigitalTwin(time_scale=2.0) as a, DigitalTwin(time_scale=2.0) as b:
        backends = [HardwareBackend(_generous(t.config(log=template))) for t in (a, b)]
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
