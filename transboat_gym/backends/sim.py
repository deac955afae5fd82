"""The simulated boat behind the single-boat backend interface: the envs' own boat, stepped by
the envs' own code, with the boards' units in front of it.

:class:`SimBackend` holds a one-boat ``envs.boats.BoatBatch`` (free form, calm water; the paper
model in its fast kernel, or with ``fidelity="realistic"`` the boat identified on the lab's
takes) and advances it with ``BoatBatch.advance``: the same servo model
(``envs.actions.servo_expansion``) and the same physics as every simulated env. Each step the
commanded forces go through the boards' units and back (force -> pulse width -> force,
:mod:`transboat_gym.dynamics.propulsion`), so the simulation sees what the real ESCs would: the
deadband and the saturation plateaus. :meth:`SimBackend.apply_pulses` takes pulse widths
directly, which is how the digital twin drives it from the emulated boards' outputs.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..dynamics import mechanism, propulsion
from ..dynamics.params import TransBoatParams
from ..envs.boats import BoatBatch
from ..validation import check_dt
from .base import Command, Observation

__all__ = ["SimBackend"]


class SimBackend:
    """One simulated boat (RK4, forces held over ``dt``), no pacing.

    Args:
        dt: control step [s].
        params: the model's parameters (default: the fidelity's, Table II for ``"paper"``, the
            identified boat for ``"realistic"``).
        servo_rate_m_s: the expansion servo's rate [m/s].
        fidelity: ``"paper"`` (Eqs. 8-16 with Table II) or ``"realistic"`` (the identified boat:
            its masses and damping, in-water thrust calibration and lag; calm water, the true
            state: the caller adds any sensor).

    Attributes:
        boats: the one-boat ``BoatBatch`` it steps (its state: ``q (6, 1)``, ``l``, ``f``, ``t``).
        magnet: the last command's magnet.
    """

    def __init__(
        self,
        dt: float = 0.1,
        params: TransBoatParams | None = None,
        servo_rate_m_s: float = mechanism.DEFAULT_EXPANSION_RATE_M_S,
        fidelity: str = "paper",
    ) -> None:
        self.dt = check_dt(dt)
        self.boats = BoatBatch(
            1, form="free", dt=self.dt, params=params, servo_rate_m_s=servo_rate_m_s,
            fidelity=fidelity, sea_state="calm",
        )  # fmt: skip
        self.params: TransBoatParams = self.boats.params
        self.fidelity = self.boats.fidelity.value
        self._map = propulsion.PropulsionMap.default()
        self._idx = np.zeros(1, dtype=np.int64)
        self._rngs = [np.random.default_rng(0)]  # the kernel draws nothing
        self.magnet = False

    @property
    def q(self) -> np.ndarray:
        """``(6,)`` the state [m, m, rad, m/s, m/s, rad/s] (a view of the batch's)."""
        return self.boats.q[:, 0]

    @property
    def l(self) -> float:  # noqa: E743 (the paper's symbol for the expansion)
        """The expansion [m]."""
        return float(self.boats.l[0])

    @property
    def l_cmd(self) -> float:
        """The expansion set-point [m]."""
        return float(self.boats.l_cmd[0])

    @property
    def t(self) -> float:
        """Time since :meth:`reset` [s]."""
        return float(self.boats.t[0])

    @property
    def f(self) -> np.ndarray:
        """``(4,)`` the applied forces [N]."""
        return self.boats.f[:, 0].copy()

    def reset(self, q0: Any, expansion_m: float) -> Observation:
        q0 = np.asarray(q0, dtype=np.float64)
        if q0.shape != (6,) or not np.isfinite(q0).all():
            raise ValueError(f"q0 must be 6 finite numbers [x, y, psi, u, v, r], got {q0!r}")
        self.boats.reset_boats(self._idx, self._rngs, q0[None], np.array([float(expansion_m)]))
        return self.observe()

    def apply(self, command: Command) -> None:
        pulse = propulsion.command_to_pulse_us(
            self._map.force_to_command(command.thrust_n, clip=True)
        )
        self.apply_pulses(pulse, command.expansion_m, command.magnet)

    def apply_pulses(self, pulse_us: Any, expansion_m: float, magnet: bool = False) -> None:
        """Step the boat by ``dt`` under thruster pulse widths ``pulse_us (4,)`` [us] and the
        expansion set-point ``expansion_m`` [m] (the servo follows it at its rate)."""
        pulse = np.clip(np.asarray(pulse_us, dtype=np.float64), *self.pulse_limits_us)
        boats = self.boats
        boats.f[:, 0] = self._map.command_to_force(propulsion.pulse_us_to_command(pulse))
        boats.l_cmd[0] = float(expansion_m)
        self.magnet = bool(magnet)
        boats.advance(self._rngs)

    @property
    def pulse_limits_us(self) -> tuple[float, float]:
        """The pulse widths the propulsion table covers [us] (commands 36..154)."""
        lo, hi = self._map.command_range
        return (
            float(propulsion.command_to_pulse_us(lo)),
            float(propulsion.command_to_pulse_us(hi)),
        )

    def observe(self) -> Observation:
        return Observation(self.q.copy(), self.l, self.f, self.t)

    def close(self) -> None:
        pass
