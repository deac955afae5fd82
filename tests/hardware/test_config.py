"""``boat.example.yaml`` at the repository root is a complete config ``load_config`` accepts."""

from __future__ import annotations

from dataclasses import fields
from pathlib import Path

import pytest

from transboat_gym.backends.hardware.config import HardwareConfig, load_config

EXAMPLE = Path(__file__).resolve().parents[2] / "boat.example.yaml"


def test_the_example_config_loads_and_names_every_key():
    pytest.importorskip("yaml", reason="reading YAML needs PyYAML")
    import yaml

    cfg = load_config(EXAMPLE)
    assert cfg.thrusters.url == "/dev/ttyACM0" and cfg.servos.url == "/dev/ttyACM1"
    assert cfg.safety.thrust_range_us == (1100, 1900) and cfg.safety.min_supply_v == 14.0
    assert cfg.magnet.port == 4210 and cfg.mocap.multicast == "239.255.42.99"
    assert cfg.time_scale == 1.0 and cfg.log.endswith("{time}.jsonl")
    raw = yaml.safe_load(EXAMPLE.read_text())
    assert set(raw) == {f.name for f in fields(HardwareConfig)}  # complete: every section
    sections = {"thrusters": cfg.thrusters, "servos": cfg.servos, "mocap": cfg.mocap}
    sections.update(magnet=cfg.magnet, safety=cfg.safety)
    for section, obj in sections.items():
        assert set(raw[section]) == {f.name for f in fields(obj)}, section
