"""Parameter files a user names: a directory, binary bytes or a byte-order mark (issue 15)."""

from __future__ import annotations

import gymnasium as gym
import pytest

import transboat_gym  # noqa: F401 - registers the env ids
from transboat_gym.dynamics import PAPER_PARAMS, TransBoatParams, load_params


def test_params_a_directory_names_the_path_and_what_is_expected(tmp_path):
    for load in (load_params, TransBoatParams.from_json):
        with pytest.raises(
            ValueError,
            match=(
                rf"parameter file {tmp_path} is a "
                rf"directory; expected a JSON file"
            ),
        ):
            load(tmp_path)


def test_the_env_option_params_a_directory_is_the_same_clear_error(tmp_path):
    with pytest.raises(ValueError, match=rf"parameter file {tmp_path} is a directory"):
        gym.make("TransBoat/Tracking-v0", params=str(tmp_path))


def test_a_binary_parameter_file_names_the_file_line_and_byte(tmp_path):
    path = tmp_path / "boat.json"
    path.write_bytes(b'{"m1": [1.0],\n "m2": \xff\xfe}\n')
    with pytest.raises(
        ValueError,
        match=(
            r"boat\.json is not UTF-8 text \(byte 0xff at line 2"
            r", column 8, byte offset 21\); expected a JSON file"
        ),
    ) as e:
        load_params(path)
    assert str(path) in str(e.value)


def test_a_json_syntax_error_names_the_file_and_line(tmp_path):
    path = tmp_path / "boat.json"
    path.write_text('{"m1": [1.0],\n "m2": }\n')
    with pytest.raises(ValueError, match=r"boat\.json is not valid JSON: .*line 2 column 8"):
        load_params(path)


def test_a_byte_order_mark_is_accepted(tmp_path):
    path = tmp_path / "boat.json"
    PAPER_PARAMS.to_json(path)
    path.write_bytes(b"\xef\xbb\xbf" + path.read_bytes())
    assert load_params(path).to_dict() == PAPER_PARAMS.to_dict()
