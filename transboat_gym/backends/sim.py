"""The simulated boat behind the backend interface: the paper's model, the propulsion map and the
expansion servo, with no hidden physics of its own.

Each step the commanded forces go through the boards' units and back (force -> pulse width ->
force, :mod:`transboat_gym.dynamics.propulsion`), so the simulation sees what the real ESCs
would: the deadband and the saturation plateaus. :meth:`SimBackend.apply_pulses` takes pulse
widths directly, which is how the digital twin drives it from the emulated boards' outputs.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..dynamics import api, mechanism, propulsion
from ..dynamics.params import PAPER_PARAMS, TransBoatParams
from ..validation import check_dt
from .base import Command, Observation

__all__ = ["SimBackend"]


class SimBackend:
    """One boat of the paper model (RK4, forces held over ``dt``), no pacing.

    Args:
        dt: control step [s].
        params: the model's parameters (Table II by default).
        servo_rate_m_s: the expansion servo's rate [m/s].
    """

    def __init__(
        self,
        dt: float = 0.1,
        params: TransBoatParams = PAPER_PARAMS,
        servo_rate_m_s: float = mechanism.DEFAULT_EXPANSION_RATE_M_S,
    ) -> None:
        self.dt = check_dt(dt)
        self.params = params
        self.servo_rate = float(servo_rate_m_s)
        self._map = propulsion.PropulsionMap.default()
        self.q = np.zeros(6)
        self.l = 0.0
        self.l_cmd = 0.0
        self.t = 0.0
        self.f = np.zeros(4)
        self.magnet = False

    def reset(self, q0: Any, expansion_m: float) -> Observation:
        q0 = np.asarray(q0, dtype=np.float64)
        if q0.shape != (6,) or not np.isfinite(q0).all():
            raise ValueError(f"q0 must be 6 finite numbers [x, y, psi, u, v, r], got {q0!r}")
        self.q = q0.copy()
        self.l = self.l_cmd = float(expansion_m)
        self.t = 0.0
        self.f = np.zeros(4)
        return self.observe()

    def apply(self, command: Command) -> None:
        pulse = propulsion.command_to_pulse_us(
            self._map.force_to_command(command.thrust_n, clip=True)
        )
        self.apply_pulses(pulse, command.expansion_m, command.magnet)

    def apply_pulses(self, pulse_us: Any, expansion_m: float, magnet: bool = False) -> None:
        """Step the boat by ``dt`` under thruster pulse widths ``pulse_us (4,)`` [us]."""
        pulse = np.clip(np.asarray(pulse_us, dtype=np.float64), *self.pulse_limits_us)
        self.f = self._map.command_to_force(propulsion.pulse_us_to_command(pulse))
        self.l_cmd = float(expansion_m)
        self.magnet = bool(magnet)
        l_new = float(mechanism.rate_limit(self.l, self.l_cmd, self.dt, self.servo_rate))
        l_mid = 0.5 * (self.l + l_new)  # the servo moves during the step: its mean expansion
        self.q = api.step(self.q, self.f, l_mid, self.dt, self.params)
        self.l = l_new
        self.t += self.dt

    @property
    def pulse_limits_us(self) -> tuple[float, float]:
        """The pulse widths the propulsion table covers [us] (commands 36..154)."""
        lo, hi = self._map.command_range
        return (
            float(propulsion.command_to_pulse_us(lo)),
            float(propulsion.command_to_pulse_us(hi)),
        )

    def observe(self) -> Observation:
        return Observation(self.q.copy(), self.l, self.f.copy(), self.t)

    def close(self) -> None:
        pass
