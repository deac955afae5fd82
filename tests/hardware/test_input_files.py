"""Files a user names to the hardware path, not text or not objects (issue 15): the boat
config and a log to replay. Nothing here opens a link or waits."""

from __future__ import annotations

import json

import numpy as np
import pytest

from transboat_gym.backends import ReplayBackend
from transboat_gym.backends.hardware.config import load_config
from transboat_gym.backends.hardware.log import RunLog

pytestmark = pytest.mark.timeout(30)


def test_a_binary_boat_config_names_the_file_and_byte(tmp_path):
    path = tmp_path / "boat.yaml"
    path.write_bytes(b"thrusters:\n  url: /dev/\xfftty\n")
    with pytest.raises(ValueError, match=r"boat\.yaml is not UTF-8 text \(byte 0xff at line 2"):
        load_config(path)


def _recorded(tmp_path):
    path = tmp_path / "run.jsonl"
    log = RunLog(path, dt=0.5)
    for k in range(4):
        log.sample(np.array([0.1 * k, 0, 0, 0, 0, 0]), np.zeros(4), 0.0, t_run=0.5 * k)
    log.close()
    return path


def test_a_binary_replay_log_names_the_file_and_byte(tmp_path):
    path = _recorded(tmp_path)
    lines = path.read_bytes().split(b"\n")
    lines[2] = lines[2].replace(b'"x"', b'"\xff"')
    path.write_bytes(b"\n".join(lines))
    with pytest.raises(ValueError, match=r"run\.jsonl is not UTF-8 text \(byte 0xff at line 3"):
        ReplayBackend(path)


def test_a_replay_line_that_is_not_an_object_is_named(tmp_path):
    path = _recorded(tmp_path)
    lines = path.read_text().splitlines()
    lines[2] = json.dumps(7)
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(ValueError, match=r"run\.jsonl: line 3 is not a JSON object"):
        ReplayBackend(path)
