"""``boat.example.yaml`` at the repository root is a complete config ``load_config`` accepts."""

from __future__ import annotations

import json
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


def _write(tmp_path, data):
    path = tmp_path / "boat.json"
    path.write_text(json.dumps(data))
    return path


BAD = [
    ({"safety": {"geofence_margin_m": -0.5}}, "safety.geofence_margin_m"),
    ({"safety": {"geofence_margin_m": "0.6"}}, "safety.geofence_margin_m"),
    ({"safety": {"step_timeout_s": 1e9}}, "safety.step_timeout_s"),
    ({"safety": {"step_timeout_s": "0.3"}}, "safety.step_timeout_s"),
    ({"safety": {"sender_rate_hz": 0}}, "safety.sender_rate_hz"),
    ({"safety": {"sender_rate_hz": -50}}, "safety.sender_rate_hz"),
    ({"safety": {"sender_rate_hz": "fast"}}, "safety.sender_rate_hz"),
    ({"safety": {"link_timeout_s": 1e9}}, "safety.link_timeout_s"),
    ({"safety": {"link_timeout_s": float("nan")}}, "safety.link_timeout_s"),
    ({"safety": {"min_supply_v": -1}}, "safety.min_supply_v"),
    ({"safety": {"thrust_range_us": ["1100", "1900"]}}, "safety.thrust_range_us"),
    ({"safety": {"thrust_range_us": 1500}}, "safety.thrust_range_us"),
    ({"thrusters": {"baudrate": "115200"}}, "thrusters.baudrate"),
    ({"thrusters": {"url": 7}}, "thrusters.url"),
    ({"servos": {"reset_wait_s": -1}}, "servos.reset_wait_s"),
    ({"magnet": {"timeout_s": 0}}, "magnet.timeout_s"),
    ({"magnet": {"retries": 2.5}}, "magnet.retries"),
    ({"magnet": {"retries": True}}, "magnet.retries"),
    ({"magnet": {"port": 70000}}, "magnet.port"),
    ({"mocap": {"stale_s": 1e9}}, "mocap.stale_s"),
    ({"mocap": {"data_port": 0}}, "mocap.data_port"),
    ({"mocap": {"local": "0.0.0.0x"}}, "mocap.local"),
    ({"mocap": {"multicast": "10.0.0.1"}}, "mocap.multicast"),
    ({"mocap": {"alpha": "0.5"}}, "mocap.alpha"),
    ({"servo_deg": [0, 700]}, "servo_deg"),
    ({"servo_deg": "0 180"}, "servo_deg"),
    ({"time_scale": "fast"}, "time_scale"),
    ({"log": 5}, "log"),
]


@pytest.mark.parametrize(("data", "key"), BAD, ids=[k + "=" + repr(d) for d, k in BAD])
def test_a_bad_value_is_an_error_naming_the_key_and_the_file(tmp_path, data, key):
    path = _write(tmp_path, data)
    with pytest.raises(ValueError) as info:
        load_config(path)
    msg = str(info.value)
    assert str(path) in msg and key in msg, msg
    assert "got" in msg and ("must" in msg or "allowed" in msg), msg  # the value and the rule


def test_good_values_of_every_kind_still_load(tmp_path):
    data = {
        "safety": {"sender_rate_hz": 100, "step_timeout_s": 0.5, "geofence_margin_m": 0.0},
        "magnet": {"timeout_s": 0.02, "retries": 2},
        "mocap": {"multicast": None, "stale_s": 0.2},
        "thrusters": {"reset_wait_s": 0},
        "servo_deg": [10, 170.5],
    }
    cfg = load_config(_write(tmp_path, data))
    assert cfg.safety.sender_rate_hz == 100.0 and cfg.safety.step_timeout_s == 0.5
    assert cfg.magnet.retries == 2 and cfg.servo_deg == (10.0, 170.5)


def test_the_magnet_must_give_up_inside_the_step_timeout(tmp_path):
    data = {"safety": {"step_timeout_s": 0.3}, "magnet": {"timeout_s": 0.1, "retries": 3}}
    with pytest.raises(ValueError, match=r"magnet.*0\.4 s.*safety\.step_timeout_s") as info:
        load_config(_write(tmp_path, data))
    assert str(tmp_path / "boat.json") in str(info.value)
