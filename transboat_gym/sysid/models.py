"""The two model structures the identification fits, and their batched simulation.

* ``paper``: Eqs. (8)-(16) with linear damping only (Eq. 13) and the logged thrust applied
  instantly: six parameters ``m1, m2, m3, Xu, Yv, Nr`` per expansion (four with the hull's
  symmetry ``m1 = m2``, ``Xu = Yv``). This is :func:`transboat_gym.dynamics.step`.
* ``rich``: the composed plant's structure (:mod:`transboat_gym.dynamics.plant` with the drag
  and thruster effects on): the paper's model plus quadratic drag ``X_uu = Y_vv``, ``N_rr``
  (:class:`transboat_gym.dynamics.drag.QuadraticDrag`, integrated by
  :func:`transboat_gym.dynamics.step_plant`), and each logged thrust taken as the *command* of
  a thruster that saturates at the propulsion table's plateaus and follows the command with the
  first-order lag of :mod:`transboat_gym.dynamics.thrusters` (``tau`` fixed, default 0.15 s),
  its mean over each step applied. The actual force starts at the log's first command: the
  lab's takes begin with the boat under way, thrusters running; a log that records the
  switch-on starts with a row of zero thrust, and the lag follows from there. Parameters
  identified with it plug into
  :class:`transboat_gym.dynamics.PlantConfig` (``params``, ``drag``, ``thrusters``) unchanged.

The simulation runs ``P`` parameter sets on ``n_logs`` logs at once (one batched kernel call per
time step), which is how :mod:`.fit` evaluates a finite-difference Jacobian in one pass.
"""

from __future__ import annotations

import enum
import math

import numpy as np

from ..dynamics.api import step, step_plant
from ..dynamics.params import HYDRO_NAMES, TransBoatParams
from ..dynamics.thrusters import DEFAULT_THRUST_TIME_CONSTANT_S, ThrusterLimits

__all__ = [
    "DRAG_NAMES",
    "ModelStructure",
    "free_names",
    "parameter_names",
    "simulate",
    "simulate_lagged",
    "twin_of",
]

#: The quadratic drag coefficients of the rich model [kg/m, kg m^2] (``Y_vv = X_uu``).
DRAG_NAMES: tuple[str, ...] = ("X_uu", "N_rr")


class ModelStructure(str, enum.Enum):
    """Which model the logs are fitted with (see the module docstring)."""

    PAPER = "paper"
    RICH = "rich"

    @classmethod
    def parse(cls, value: str | ModelStructure) -> ModelStructure:
        try:
            return cls(value)
        except ValueError:
            valid = ", ".join(repr(m.value) for m in cls)
            raise ValueError(
                f"unknown model structure {value!r}; valid ones are: {valid}"
            ) from None


def parameter_names(model: ModelStructure) -> tuple[str, ...]:
    """Every parameter of a structure, in the order of the ``values`` rows of :func:`simulate`."""
    return HYDRO_NAMES + (DRAG_NAMES if model is ModelStructure.RICH else ())


def twin_of(name: str, symmetric: bool) -> str:
    """The free parameter ``name`` takes its value from (``m2 -> m1``, ``Yv -> Xu`` if
    ``symmetric``; itself otherwise)."""
    if not symmetric:
        return name
    return {"m2": "m1", "Yv": "Xu"}.get(name, name)


def free_names(model: ModelStructure, symmetric: bool) -> tuple[str, ...]:
    """The parameters a fit may move (before any are held fixed)."""
    return tuple(n for n in parameter_names(model) if twin_of(n, symmetric) == n)


def simulate(
    values: np.ndarray,
    model: ModelStructure,
    q0: np.ndarray,
    f: np.ndarray,
    l: float,
    dt: float,
    thrust_time_constant_s: float = DEFAULT_THRUST_TIME_CONSTANT_S,
) -> np.ndarray:
    """Body velocities of ``P`` parameter sets on ``n_logs`` logs.

    Args:
        values: ``(P, len(parameter_names(model)))`` constant-in-``l`` parameters, SI units.
        q0: ``(P, n_logs, 6)`` or ``(n_logs, 6)`` initial states [m, m, rad, m/s, m/s, rad/s].
        f: ``(n_steps, n_logs, 4)`` logged thrust [N] held over each step (zero-order hold).
        l: the expansion [m]; dt: the step [s].
        thrust_time_constant_s: the rich model's thrust lag ``tau`` [s] (0: none).

    Returns:
        The states ``q (n_steps + 1, P, n_logs, 6)`` [m, m, rad, m/s, m/s, rad/s], ``q[0]``
        the initial one.
    """
    p = values.shape[0]
    n_steps, n_logs = f.shape[:2]
    hydro = {n: values[:, i].reshape(p, 1, 1) for i, n in enumerate(HYDRO_NAMES)}
    params = TransBoatParams(**hydro)
    q = np.array(np.broadcast_to(q0, (p, n_logs, 6)), dtype=np.float64)
    out = np.empty((n_steps + 1, p, n_logs, 6))
    out[0] = q
    if model is ModelStructure.PAPER:
        fk = np.empty((p, n_logs, 4))
        for k in range(n_steps):
            fk[...] = f[k]
            q = step(q, fk, l, dt, params)
            out[k + 1] = q
        return out
    x_uu, n_rr = values[:, 6], values[:, 7]
    quad = np.stack([x_uu, x_uu, n_rr], axis=-1).reshape(p, 1, 3)
    cmd = np.broadcast_to(ThrusterLimits.default().clip(f)[:, None], (n_steps, p, n_logs, 4))
    return simulate_lagged(q, cmd, cmd[0], l, dt, params, quad, thrust_time_constant_s)


def simulate_lagged(
    q0: np.ndarray,
    cmd: np.ndarray,
    thrust0: np.ndarray,
    l: float,
    dt: float,
    params: TransBoatParams,
    quad: np.ndarray,
    thrust_time_constant_s: float,
) -> np.ndarray:
    """Integrate ``step_plant`` under thrust commands ``cmd (n_steps, ..., 4)`` [N] followed by
    a first-order lag from ``thrust0`` (the mean force over each step applied, the plant's
    ``first_order_lag`` arithmetic with its constants formed once): ``q (n_steps + 1, ...,
    6)`` from ``q0``. The rich structure's loop (and ``sysid.whole``'s)."""
    tau = float(thrust_time_constant_s)
    if tau > 0.0:
        x = dt / tau
        decay, mean_factor = math.exp(-x), -math.expm1(-x) / x
    else:
        decay = mean_factor = 0.0
    q = np.array(q0, dtype=np.float64)
    out = np.empty((len(cmd) + 1, *q.shape))
    out[0] = q
    thrust = np.array(thrust0, dtype=np.float64)
    for k in range(len(cmd)):
        err = thrust - cmd[k]
        f_mean = cmd[k] + err * mean_factor
        thrust = cmd[k] + err * decay
        q = step_plant(q, f_mean, l, dt, params, quad_drag=quad)
        out[k + 1] = q
    return out
