"""The real boat: wire protocol, serial links, board emulator, Motive, magnet, safety, log,
digital twin. Needs the ``hw`` extra (pyserial, natnet)."""

from __future__ import annotations

from .backend import HardwareBackend
from .config import HardwareConfig, load_config
from .safety import Fault, HardwareFault

__all__ = ["Fault", "HardwareBackend", "HardwareConfig", "HardwareFault", "load_config"]
