"""The interface every backend implements: what the env sends the boat and what it gets back.

A backend owns one boat (simulated or real). The env decodes its normalised action into a
:class:`Command` in SI units, hands it to :meth:`Backend.apply`, and reads the boat back with
:meth:`Backend.observe`, which on hardware blocks until the next control tick (real-time pacing
at the control rate, :class:`Pacer`). The env does not know which backend it drives.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Protocol, runtime_checkable

import numpy as np

from ..validation import check_dt

if TYPE_CHECKING:
    from .hardware.clock import Clock

__all__ = ["Backend", "Command", "Observation", "Pacer"]


@dataclass(frozen=True)
class Command:
    """What the boat is told for one control step.

    Attributes:
        thrust_n: ``(4,)`` thruster forces [N], thrusters 1-4 (stern, starboard, bow, port).
        expansion_m: the expansion set-point [m] in [0, 0.5] (the servos follow it at their
            rate).
        magnet: the docking magnet on.
    """

    thrust_n: np.ndarray
    expansion_m: float = 0.0
    magnet: bool = False

    def __post_init__(self) -> None:
        f = np.asarray(self.thrust_n, dtype=np.float64).reshape(-1)
        if f.shape != (4,) or not np.isfinite(f).all():
            raise ValueError(f"thrust_n must be 4 finite forces [N], got {self.thrust_n!r}")
        if not (math.isfinite(self.expansion_m) and 0.0 <= self.expansion_m <= 0.5):
            raise ValueError(f"expansion_m must lie in [0, 0.5] m, got {self.expansion_m!r}")
        object.__setattr__(self, "thrust_n", f)


@dataclass(frozen=True)
class Observation:
    """The boat as the backend sees it after a step.

    Attributes:
        q: ``(6,)`` ``[x, y, psi, u, v, r]`` [m, m, rad, m/s, m/s, rad/s]: the true state in
            simulation, the motion-capture pose with filtered velocities on hardware.
        expansion_m: the expansion [m] (simulated, or the servos' applied set-point).
        thrust_n: ``(4,)`` the forces actually applied [N] (on hardware: the boards' applied
            pulse widths through the propulsion map, 0 N while in failsafe).
        time_s: time since :meth:`Backend.reset` [s].
        faults: active faults (empty when healthy); see ``hardware.safety.Fault``.
    """

    q: np.ndarray
    expansion_m: float
    thrust_n: np.ndarray
    time_s: float
    faults: tuple[str, ...] = field(default=())


@runtime_checkable
class Backend(Protocol):
    """One boat behind the env. ``dt`` is the control step [s]."""

    dt: float

    def reset(self, q0: np.ndarray, expansion_m: float) -> Observation:
        """Start an episode. Simulation puts the boat at ``q0 (6,)``; hardware cannot move it
        there and returns where it is (after checking the links, the pose and arming)."""
        ...

    def apply(self, command: Command) -> None:
        """Send one step's command (returns at once; the step runs until :meth:`observe`)."""
        ...

    def observe(self) -> Observation:
        """The boat at the end of the step; on hardware waits for the next control tick."""
        ...

    def close(self) -> None:
        """Release the boat (hardware: neutral thrust, disarm). Idempotent."""
        ...


class Pacer:
    """Ticks every ``dt / time_scale`` seconds of ``clock`` (default the real monotonic clock;
    a ``hardware.clock.VirtualClock`` in tests).

    ``time_scale`` > 1 runs faster than real time (the digital twin in tests); 1 on the boat.
    :meth:`wait` sleeps until the next tick and returns how late it was [s] (a tick missed
    entirely is skipped, not caught up, so one slow step does not make the next ones short).
    """

    def __init__(self, dt: float, time_scale: float = 1.0, clock: Clock | None = None) -> None:
        from .hardware.clock import REAL

        dt = check_dt(dt)
        self.clock: Clock = REAL if clock is None else clock
        if not (math.isfinite(time_scale) and time_scale > 0):
            raise ValueError(f"time_scale must be a positive factor, got {time_scale!r}")
        self.period = dt / time_scale
        self._next = self.clock.now() + self.period

    def restart(self) -> None:
        self._next = self.clock.now() + self.period

    def wait(self) -> float:
        now = self.clock.now()
        if now < self._next:
            self.clock.sleep(self._next - now)
            late = 0.0
        else:
            late = now - self._next
        missed = max(0, math.floor((self.clock.now() - self._next) / self.period))
        self._next += (1 + missed) * self.period
        return late
