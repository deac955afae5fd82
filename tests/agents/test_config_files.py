"""Hyperparameter files that are not text or not the expected mapping (issue 15)."""

from __future__ import annotations

import pytest

pytest.importorskip("stable_baselines3")
pytest.importorskip("yaml")

from agents.algos import algo_class
from agents.config import load_config

TRACK = "TransBoat/Tracking-v0"


def test_a_binary_hyperparameter_file_names_the_file_and_byte(tmp_path):
    f = tmp_path / "ppo.yml"
    f.write_bytes(b"TransBoat/Tracking-v0:\n  n_envs: \xff\n")
    with pytest.raises(
        ValueError,
        match=(
            r"ppo\.yml is not UTF-8 text \(byte 0xff"
            r" at line 2, column 11, byte offset 33\)"
        ),
    ):
        load_config(TRACK, "ppo", algo_class("ppo"), f)


def test_an_entry_that_is_not_a_mapping_is_named(tmp_path):
    f = tmp_path / "ppo.yml"
    f.write_text("TransBoat/Tracking-v0: [1, 2]\n")
    with pytest.raises(
        ValueError,
        match=(
            r"ppo\.yml \[TransBoat/Tracking-v0\]: expec"
            r"ted a mapping of hyperparameters, got list"
        ),
    ):
        load_config(TRACK, "ppo", algo_class("ppo"), f)
