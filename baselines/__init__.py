"""Baseline controllers of transboat-gym, as SB3-style policies (:mod:`.policy`).

* :class:`PID` - the paper's three body-frame PIDs with Table III's gains (:mod:`.pid`);
* :class:`NMPC` - the paper's NMPC (:mod:`.nmpc`; needs ``pip install "transboat-gym[nmpc]"``);
* :class:`DockingPlanner`, :class:`BridgePlanner` - the docking sequence and Algorithm 1 over a
  setpoint-driven NMPC (the default; ``controller="pid"`` for the PID) (:mod:`.planners`; the
  driver in :mod:`.setpoint`, Algorithm 1's mode machine in :mod:`.algorithm1`);
* :class:`FleetPlanner` - Algorithm 1 for every boat of a ``construction_v0`` fleet, with
  assignment, turns and reserved water (:mod:`.fleet`);
* :mod:`.tuning` - Ziegler-Nichols on the simulator.

All are built from an env (``PID(env, **options)``) and implement
``predict(observation, state=None, episode_start=None, deterministic=False)``, so SB3's
``evaluate_policy`` runs them like trained agents. ``baselines.NMPC`` is imported lazily: this
package, the PID and the planners with ``controller="pid"`` work without CasADi.
"""

from __future__ import annotations

from typing import Any

from .fleet import FleetPlanner
from .pid import PID, PIDGains, Saturation, TableReading
from .planners import BridgePlanner, DockingPlanner
from .policy import BatchController, ControllerObservation, Policy, controller_spec

__all__ = [
    "NMPC",
    "PID",
    "BatchController",
    "BridgePlanner",
    "ControllerObservation",
    "DockingPlanner",
    "FleetPlanner",
    "PIDGains",
    "Policy",
    "Saturation",
    "TableReading",
    "controller_spec",
]


def __getattr__(name: str) -> Any:
    if name == "NMPC":
        from .nmpc import NMPC

        return NMPC
    raise AttributeError(f"module 'baselines' has no attribute {name!r}")
