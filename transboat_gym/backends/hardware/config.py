"""``boat.yaml``: where the boards, Motive and the magnet are, and the safety limits.

Every section and key is checked: an unknown one is a ``ValueError`` listing the valid ones,
and every value for its type, range and unit (a string where a number belongs, a negative
margin, a NaN, a timeout past its safe maximum are errors naming ``section.key`` and the file).
``boat.example.yaml`` at the repository root documents each key. YAML needs PyYAML; a JSON
file (a subset of YAML) is read without it.

Safe maxima of the timeouts (the boat moves at up to about 0.5 m/s; the geofence margin is
0.6 m, so a second of open loop stays inside the pool):

* ``safety.step_timeout_s`` <= 1 s: the longest the thrusters hold a command no policy renewed;
* ``safety.link_timeout_s`` <= 0.25 s: the host notices a silent board no later than the
  board's own 250 ms link watchdog does, and at least 2 sender periods;
* ``safety.sender_rate_hz`` in [10, 200] Hz: a frame at least every 100 ms (well inside that
  watchdog); at most what 115200 baud carries with the telemetry answers;
* ``mocap.stale_s`` <= 0.5 s, ``mocap.connect_timeout_s`` <= 30 s, ``thrusters.reset_wait_s``
  <= 10 s, ``magnet.timeout_s`` <= 1 s per try and ``magnet.retries`` <= 10;
* the magnet gives up first: its tries (``timeout_s * (retries + 1)``) take at most two
  thirds of the step timeout, so a dead magnet is a ``magnet`` fault, not a ``step_timeout``.
"""

from __future__ import annotations

import json
import os
import re
from collections.abc import Mapping
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

from ...validation import check_number, read_text_file
from .mocap import MocapConfig

__all__ = [
    "MAGNET_KEY_ENV",
    "BoardConfig",
    "HardwareConfig",
    "MagnetConfig",
    "SafetyConfig",
    "check_magnet_budget",
    "load_config",
]

MAGNET_KEY_ENV = "TRANSBOAT_MAGNET_KEY"
MIN_KEY_CHARS = 16
POOL_HALF_SIZE_M = 3.0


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
    try:
        return cls(**data)
    except ValueError as e:  # the class names the key; the section is ours to add
        raise ValueError(f"{section}.{e}") from None


def _text(value: Any, name: str, *, none: bool = False) -> None:
    if value is None and none:
        return
    if not isinstance(value, str) or not value:
        allowed = "a non-empty string" + (" or null" if none else "")
        raise ValueError(f"{name} must be {allowed}, got {value!r} ({type(value).__name__})")


def _optional(value: Any, name: str, lo: float, hi: float, unit: str) -> float | None:
    return None if value is None else check_number(value, name, lo, hi, unit, lo_open=True)


@dataclass(frozen=True)
class BoardConfig:
    url: str = "/dev/ttyACM0"
    baudrate: int = 115200
    reset_wait_s: float | None = None  # longest wait for the boot telemetry; None: 3 s for a
    # device path (DTR reset), 0 (no wait) otherwise

    def __post_init__(self) -> None:
        _text(self.url, "url")
        object.__setattr__(
            self, "baudrate", check_number(self.baudrate, "baudrate", 300, 2_000_000, "Bd",
                                           integer=True)
        )  # fmt: skip
        if self.reset_wait_s is not None:
            wait = check_number(self.reset_wait_s, "reset_wait_s", 0.0, 10.0, "s")
            object.__setattr__(self, "reset_wait_s", wait)


@dataclass(frozen=True)
class MagnetConfig:
    host: str = "192.168.4.1"
    port: int = 4210
    timeout_s: float = 0.05  # per try [s]
    retries: int = 3  # tries = retries + 1
    key: str | None = None  # the HMAC key; None: read from the environment variable key_env
    key_env: str = MAGNET_KEY_ENV

    def __post_init__(self) -> None:
        _text(self.host, "host")
        set_ = object.__setattr__
        set_(self, "port", check_number(self.port, "port", 1, 65535, integer=True))
        set_(self, "timeout_s", check_number(self.timeout_s, "timeout_s", 0.0, 1.0, "s",
                                             lo_open=True))  # fmt: skip
        set_(self, "retries", check_number(self.retries, "retries", 0, 10, integer=True))
        _text(self.key, "key", none=True)
        if self.key is not None and len(self.key) < MIN_KEY_CHARS:
            raise ValueError(
                f"key must have at least {MIN_KEY_CHARS} characters, got {len(self.key)}"
            )
        if not isinstance(self.key_env, str) or not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*",
                                                                 self.key_env):  # fmt: skip
            raise ValueError(f"key_env must be an environment variable name, got {self.key_env!r}")

    @property
    def budget_s(self) -> float:
        """The longest :meth:`MagnetClient.set` takes before it gives up [s]."""
        return self.timeout_s * (self.retries + 1)

    def secret(self) -> bytes:
        """The HMAC-SHA256 key: ``key``, else the environment variable ``key_env``; a
        ``ValueError`` saying where to put one if neither is set (or it is too short)."""
        key = self.key if self.key is not None else os.environ.get(self.key_env)
        if not key or len(key) < MIN_KEY_CHARS:
            got = "none" if not key else f"{len(key)} characters"
            raise ValueError(
                f"magnet: commands are authenticated and no usable key was given ({got}): set "
                f"magnet.key in the boat config or the environment variable {self.key_env} to "
                f"at least {MIN_KEY_CHARS} characters (the ESP8266's key; see "
                "docs/hardware-protocol.md)"
            )
        return key.encode("utf-8")


@dataclass(frozen=True)
class SafetyConfig:
    sender_rate_hz: float = 50.0
    step_timeout_s: float | None = None  # None: 3 control periods (scaled), at least 0.1 s
    link_timeout_s: float = 0.15
    geofence_margin_m: float = 0.6
    min_supply_v: float = 0.0
    thrust_range_us: tuple[int, int] = (1100, 1900)

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        rate = check_number(self.sender_rate_hz, "sender_rate_hz", 10.0, 200.0, "Hz")
        set_(self, "sender_rate_hz", rate)
        set_(self, "step_timeout_s", _optional(self.step_timeout_s, "step_timeout_s", 0, 1, "s"))
        link = check_number(self.link_timeout_s, "link_timeout_s", 2.0 / rate, 0.25, "s")
        set_(self, "link_timeout_s", link)
        margin = check_number(
            self.geofence_margin_m, "geofence_margin_m", 0.0, POOL_HALF_SIZE_M - 0.5, "m"
        )
        set_(self, "geofence_margin_m", margin)
        set_(self, "min_supply_v", check_number(self.min_supply_v, "min_supply_v", 0, 30, "V"))
        rng = self.thrust_range_us
        ok = isinstance(rng, (tuple, list)) and len(rng) == 2
        ok = ok and all(isinstance(v, int) and not isinstance(v, bool) for v in rng)
        if not (ok and 1000 <= rng[0] < 1500 < rng[1] <= 2000):
            raise ValueError(
                f"thrust_range_us must be two integers [lo, hi] us with "
                f"1000 <= lo < 1500 < hi <= 2000, got {rng!r}"
            )
        set_(self, "thrust_range_us", (int(rng[0]), int(rng[1])))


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

    def __post_init__(self) -> None:
        if not isinstance(self.env, Mapping):
            raise ValueError(f"env must be a mapping of gym.make options, got {self.env!r}")
        deg = self.servo_deg
        if not (isinstance(deg, (tuple, list)) and len(deg) == 2):
            raise ValueError(f"servo_deg must be two angles [at l = 0, at l = 0.5 m], got {deg!r}")
        d0, d1 = (check_number(d, "servo_deg", 0.0, 180.0, "deg") for d in deg)
        if d0 == d1:
            raise ValueError(f"servo_deg must be two different angles, got {deg!r}")
        object.__setattr__(self, "servo_deg", (d0, d1))
        _text(self.log, "log", none=True)
        ts = check_number(self.time_scale, "time_scale", 0.0, 100.0, lo_open=True)
        object.__setattr__(self, "time_scale", ts)
        if self.magnet is not None and self.safety.step_timeout_s is not None:
            check_magnet_budget(self.magnet, self.safety.step_timeout_s)

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any]) -> HardwareConfig:
        if not isinstance(data, Mapping):
            raise ValueError(f"boat config must be a mapping, got {type(data).__name__}")
        valid = [f.name for f in fields(cls)]
        unknown = sorted(set(data) - set(valid))
        if unknown:
            raise ValueError(f"boat config: unknown key(s) {unknown}; valid ones are: {valid}")
        d = dict(data)
        env = d.get("env") or {}
        if not isinstance(env, Mapping):
            raise ValueError(f"env must be a mapping of gym.make options, got {env!r}")
        return cls(
            env=dict(env),
            thrusters=_build(BoardConfig, d.get("thrusters"), "thrusters"),
            servos=None if d.get("servos") is None else _build(BoardConfig, d["servos"], "servos"),
            mocap=_build(MocapConfig, d.get("mocap"), "mocap"),
            magnet=None if d.get("magnet") is None else _build(MagnetConfig, d["magnet"], "magnet"),
            safety=_build(SafetyConfig, _tuples(d.get("safety")), "safety"),
            servo_deg=d.get("servo_deg", (0.0, 180.0)),
            log=d.get("log", cls.log),
            time_scale=d.get("time_scale", 1.0),
        )

    def replace(self, **changes: Any) -> HardwareConfig:
        return replace(self, **changes)


def check_magnet_budget(magnet: MagnetConfig, step_timeout_s: float) -> None:
    """Require the magnet to give up (``timeout_s * (retries + 1)``) within two thirds of the
    step timeout [s], so that a dead magnet is reported as the ``magnet`` fault."""
    if magnet.budget_s > 2.0 / 3.0 * step_timeout_s + 1e-9:
        raise ValueError(
            f"magnet: timeout_s * (retries + 1) = {magnet.timeout_s} s * {magnet.retries + 1} = "
            f"{magnet.budget_s:.3g} s must be at most 2/3 of safety.step_timeout_s "
            f"({step_timeout_s:.3g} s), so that a dead magnet is a magnet fault and not a step "
            "timeout; shorten magnet.timeout_s or magnet.retries, or lengthen the step timeout"
        )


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
        raise ValueError(f"boat config {path}: {str(e).removeprefix('boat config: ')}") from None
