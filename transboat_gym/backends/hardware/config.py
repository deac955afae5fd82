"""``boat.yaml``: where the boards, Motive and the magnet are, and the safety limits.

Every section and key is checked: an unknown one is a ``ValueError`` listing the valid ones.
``boat.example.yaml`` at the repository root documents each key. YAML needs PyYAML; a JSON
file (a subset of YAML) is read without it.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

from ...validation import read_text_file
from .mocap import MocapConfig

__all__ = ["BoardConfig", "HardwareConfig", "MagnetConfig", "SafetyConfig", "load_config"]


def _build(cls: Any, data: Any, section: str) -> Any:
    if data is None:
        return cls()
    if not isinstance(data, Mapping):
        raise ValueError(f"boat config: {section} must be a mapping, got {data!r}")
    valid = [f.name for f in fields(cls)]
    unknown = sorted(set(data) - set(valid))
    if unknown:
        raise ValueError(
            f"boat config: unknown key(s) {unknown} in {section}; valid ones are: "
            f"{', '.join(valid)}"
        )
    return cls(**data)


@dataclass(frozen=True)
class BoardConfig:
    url: str = "/dev/ttyACM0"
    baudrate: int = 115200
    reset_wait_s: float | None = None  # longest wait for the boot telemetry; None: 3 s for a
    # device path (DTR reset), 0 (no wait) otherwise


@dataclass(frozen=True)
class MagnetConfig:
    host: str = "192.168.4.1"
    port: int = 4210
    timeout_s: float = 0.05
    retries: int = 3


@dataclass(frozen=True)
class SafetyConfig:
    sender_rate_hz: float = 50.0
    step_timeout_s: float | None = None  # None: 3 control periods (scaled), at least 0.1 s
    link_timeout_s: float = 0.15
    geofence_margin_m: float = 0.6
    min_supply_v: float = 0.0
    thrust_range_us: tuple[int, int] = (1100, 1900)

    def __post_init__(self) -> None:
        lo, hi = self.thrust_range_us
        if not 1000 <= lo < 1500 < hi <= 2000:
            raise ValueError(
                f"safety.thrust_range_us must satisfy 1000 <= lo < 1500 < hi <= 2000, "
                f"got {self.thrust_range_us!r}"
            )
        object.__setattr__(self, "thrust_range_us", (int(lo), int(hi)))


@dataclass(frozen=True)
class HardwareConfig:
    """The whole ``boat.yaml``. ``env``: options for ``gym.make`` (form, trajectory, ...)."""

    env: Mapping[str, Any] = field(default_factory=dict)
    thrusters: BoardConfig = field(default_factory=BoardConfig)
    servos: BoardConfig | None = None  # None: the thruster board drives the servos too
    mocap: MocapConfig = field(default_factory=MocapConfig)
    magnet: MagnetConfig | None = None  # None: no magnet (tracking)
    safety: SafetyConfig = field(default_factory=SafetyConfig)
    servo_deg: tuple[float, float] = (0.0, 180.0)  # servo angle at l = 0 and l = 0.5 m
    log: str | None = "runs/boat-{time}.jsonl"
    time_scale: float = 1.0

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any]) -> HardwareConfig:
        if not isinstance(data, Mapping):
            raise ValueError(f"boat config must be a mapping, got {type(data).__name__}")
        valid = [f.name for f in fields(cls)]
        unknown = sorted(set(data) - set(valid))
        if unknown:
            raise ValueError(f"boat config: unknown key(s) {unknown}; valid ones are: {valid}")
        d = dict(data)
        out = cls(
            env=dict(d.get("env") or {}),
            thrusters=_build(BoardConfig, d.get("thrusters"), "thrusters"),
            servos=None if d.get("servos") is None else _build(BoardConfig, d["servos"], "servos"),
            mocap=_build(MocapConfig, d.get("mocap"), "mocap"),
            magnet=None if d.get("magnet") is None else _build(MagnetConfig, d["magnet"], "magnet"),
            safety=_build(SafetyConfig, _tuples(d.get("safety")), "safety"),
            servo_deg=tuple(d.get("servo_deg", (0.0, 180.0))),  # type: ignore[arg-type]
            log=d.get("log", cls.log),
            time_scale=float(d.get("time_scale", 1.0)),
        )
        if not out.time_scale > 0:
            raise ValueError(f"boat config: time_scale must be > 0, got {out.time_scale}")
        return out

    def replace(self, **changes: Any) -> HardwareConfig:
        return replace(self, **changes)


def _tuples(section: Any) -> Any:
    if isinstance(section, Mapping) and isinstance(section.get("thrust_range_us"), list):
        return {**section, "thrust_range_us": tuple(section["thrust_range_us"])}
    return section


def load_config(
    config: str | os.PathLike[str] | Mapping[str, Any] | HardwareConfig,
) -> HardwareConfig:
    """A :class:`HardwareConfig` from a YAML/JSON path, a mapping, or one already built."""
    if isinstance(config, HardwareConfig):
        return config
    if isinstance(config, Mapping):
        return HardwareConfig.from_mapping(config)
    path = Path(config)
    if not path.is_file():
        raise ValueError(f"boat config {path}: no such file")
    text = read_text_file(path, "boat config", "a YAML or JSON boat config")
    try:
        import yaml
    except ImportError:
        try:
            data = json.loads(text)
        except json.JSONDecodeError:
            raise ValueError(
                f"boat config {path}: reading YAML needs PyYAML (pip install pyyaml), "
                "or write the file as JSON"
            ) from None
    else:
        try:
            data = yaml.safe_load(text)
        except yaml.YAMLError as e:
            raise ValueError(f"boat config {path}: not valid YAML ({e})") from None
    try:
        return HardwareConfig.from_mapping(data or {})
    except (TypeError, ValueError) as e:
        raise ValueError(f"boat config {path}: {e}") from None
