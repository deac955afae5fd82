"""Thruster force limits and an opt-in first-order thrust lag (effects beyond the paper model).

The paper's model applies the commanded force instantly and without bounds (``step`` takes any
``f``). Real thrusters saturate, with limits that differ per thruster and per direction (the
plateaus of the propulsion table, :mod:`.propulsion`), and their force follows a command with
a lag (rotor and water inertia, the ESC's ramp). This module gives both as pure functions on
explicit arrays:

* :class:`ThrusterLimits` - per-thruster ``[f_min, f_max]`` and :meth:`~ThrusterLimits.clip`;
* :class:`ThrusterDynamics` - ``tau_f df/dt = f_cmd - f``, advanced exactly over a step
  (:func:`first_order_lag`), returning the force at the end of the step and its mean over the
  step (what a zero-order-hold integrator should apply during the step).

Shapes: thruster axis last, ``(..., 4)`` [N] in the order of Eq. (6).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..validation import as_float_array, check_dt, check_finite, check_last_axis
from .propulsion import N_THRUSTERS, PropulsionMap

__all__ = [
    "DEFAULT_THRUST_TIME_CONSTANT_S",
    "ThrustCalibration",
    "ThrusterDynamics",
    "ThrusterLimits",
    "first_order_lag",
]

#: Default thrust time constant [s]: the middle of the 0.1-0.2 s usually quoted for small
#: ESC-driven brushless thrusters (see docs/design/propulsion.md). Not measured on this boat.
DEFAULT_THRUST_TIME_CONSTANT_S = 0.15

_F_LAYOUT = "[f1, f2, f3, f4] forces of thrusters 1-4 in N"


def _force_array(value: Any, name: str) -> np.ndarray:
    arr = as_float_array(value, name)
    check_last_axis(arr, N_THRUSTERS, name, _F_LAYOUT)
    check_finite(arr, name)
    return arr


def _frozen(arr: np.ndarray) -> np.ndarray:
    arr = np.array(arr, dtype=np.float64, copy=True)
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class ThrusterLimits:
    """Per-thruster force bounds ``f_min_N <= f <= f_max_N`` [N].

    Attributes:
        f_min_N: ``(..., 4)`` largest reverse force of each thruster (negative) [N].
        f_max_N: ``(..., 4)`` largest forward force (positive) [N]. Leading axes give limits
            per boat (e.g. a randomised fleet); they broadcast against the forces.

    The default, :meth:`default`, takes them from the shipped propulsion table's plateaus.
    """

    f_min_N: np.ndarray
    f_max_N: np.ndarray

    def __post_init__(self) -> None:
        lo = _force_array(self.f_min_N, "f_min_N")
        hi = _force_array(self.f_max_N, "f_max_N")
        try:
            np.broadcast_shapes(lo.shape, hi.shape)
        except ValueError:
            raise ValueError(f"f_min_N {lo.shape} and f_max_N {hi.shape} must broadcast") from None
        if not (lo < 0.0).all() or not (hi > 0.0).all():
            raise ValueError(
                "thruster limits must satisfy f_min_N < 0 < f_max_N for every thruster, got "
                f"f_min_N={lo.tolist()}, f_max_N={hi.tolist()}"
            )
        object.__setattr__(self, "f_min_N", _frozen(lo))
        object.__setattr__(self, "f_max_N", _frozen(hi))

    @classmethod
    def from_propulsion(cls, propulsion: PropulsionMap | None = None) -> ThrusterLimits:
        """The plateaus of a propulsion table (the shipped one by default)."""
        pm = PropulsionMap.default() if propulsion is None else propulsion
        return cls(f_min_N=pm.f_min_N, f_max_N=pm.f_max_N)

    @classmethod
    def default(cls) -> ThrusterLimits:
        """Limits of the shipped propulsion table (fitted to the lab's dynamometer data)."""
        return cls.from_propulsion(None)

    @classmethod
    def symmetric(cls, f_abs_N: Any) -> ThrusterLimits:
        """``-f_abs_N <= f <= f_abs_N`` for every thruster (a scalar or ``(..., 4)``)."""
        f = as_float_array(f_abs_N, "f_abs_N")
        if f.ndim == 0:
            f = np.full(N_THRUSTERS, float(f))
        return cls(f_min_N=-f, f_max_N=f)

    def clip(self, f: Any) -> np.ndarray:
        """Saturate ``f (..., 4)`` [N] thruster by thruster into ``[f_min_N, f_max_N]``.

        Returns a new array (the broadcast shape of ``f`` and the limits); ``f`` is untouched.
        NaN or a wrong shape raises rather than passing through.
        """
        arr = _force_array(f, "f")
        return np.clip(arr, self.f_min_N, self.f_max_N)

    def contains(self, f: Any) -> np.ndarray:
        """``(...)`` bool: whether every thruster's force of ``f (..., 4)`` is within limits."""
        arr = _force_array(f, "f")
        return ((arr >= self.f_min_N) & (arr <= self.f_max_N)).all(axis=-1)


@dataclass(frozen=True, eq=False)
class ThrustCalibration:
    """The in-water thrust of each thruster as a correction of its dynamometer force.

    A static dynamometer and a thruster pushing a moving hull differ (inflow, the hull's
    wake, the ESC's start-up near neutral), most near neutral, where the dynamometer table has
    its deadband. With ``f`` a thruster's dynamometer force (what the env's action and the
    propulsion table mean) and ``F = f_max_N`` (``f > 0``) or ``-f_min_N`` (``f < 0``) its
    plateau, the force in the water is

        g(f) = f (1 + k (1 - |f| / F)),      k = gains[i, 0] (f > 0) or gains[i, 1] (f < 0)

    exactly ``f`` at the plateau (the anchor: the force scale cannot be identified from motion,
    see ``docs/design/sysid.md``), ``(1 + k) f`` near neutral, continuous and strictly
    increasing on ``[f_min_N, f_max_N]`` for ``-1 < k < 1`` (``g'(f) >= 1 - |k|``). Beyond the
    plateau (unclipped forces) the correction is 0.

    Attributes:
        gains: ``(..., 4, 2)`` ``k`` per thruster ``[forward, reverse]``; leading axes give
            gains per boat. Zero everywhere is the dynamometer map.
        limits: the plateaus ``F`` (default the propulsion table's).
    """

    gains: Any
    limits: ThrusterLimits = field(default_factory=ThrusterLimits.default)

    def __post_init__(self) -> None:
        k = as_float_array(self.gains, "gains")
        if k.ndim < 2 or k.shape[-2:] != (N_THRUSTERS, 2):
            raise ValueError(
                f"gains must have shape (..., 4, 2): [forward, reverse] per thruster, got {k.shape}"
            )
        check_finite(k, "gains")
        if (np.abs(k) >= 1.0).any():
            raise ValueError(
                f"every gain must lie in (-1, 1) for the map to stay increasing, got "
                f"{k[np.abs(k) >= 1.0].tolist()}"
            )
        if not isinstance(self.limits, ThrusterLimits):
            raise ValueError(f"limits must be a ThrusterLimits, got {type(self.limits).__name__}")
        object.__setattr__(self, "gains", _frozen(k))

    @classmethod
    def identity(cls) -> ThrustCalibration:
        """The dynamometer map unchanged (all gains 0)."""
        return cls(gains=np.zeros((N_THRUSTERS, 2)))

    @property
    def is_identity(self) -> bool:
        return not np.any(self.gains)

    def apply(self, f: Any) -> np.ndarray:
        """In-water forces ``(..., 4)`` [N] of dynamometer forces ``f (..., 4)`` [N]."""
        arr = as_float_array(f, "f")
        check_last_axis(arr, N_THRUSTERS, "f", _F_LAYOUT)
        pos = arr > 0.0
        k = np.where(pos, self.gains[..., 0], self.gains[..., 1])
        ref = np.where(pos, self.limits.f_max_N, -self.limits.f_min_N)
        taper = np.clip(1.0 - np.abs(arr) / ref, 0.0, 1.0)
        return arr * (1.0 + k * taper)

    def to_dict(self) -> dict[str, Any]:
        return {"gains": self.gains.tolist()}

    @classmethod
    def from_dict(cls, data: Any) -> ThrustCalibration:
        if not isinstance(data, dict) or set(data) != {"gains"}:
            raise ValueError(
                f"a thrust calibration is {{'gains': [[k+, k-] x 4]}}, got {data!r:.200}"
            )
        return cls(gains=np.asarray(data["gains"], dtype=np.float64))


def first_order_lag(
    f_actual: Any, f_command: Any, dt: float, time_constant_s: Any
) -> tuple[np.ndarray, np.ndarray]:
    """Advance ``tau df/dt = f_command - f`` exactly over ``dt`` with the command held.

    With ``a = exp(-dt / tau)``:

        f(dt)   = f_c + (f_0 - f_c) a
        mean f  = f_c + (f_0 - f_c) (tau / dt) (1 - a)      (the average over the step)

    ``tau = 0`` means no lag (both equal ``f_c``). Inputs broadcast; nothing is modified.

    Args:
        f_actual: force at the start of the step, ``(..., 4)`` [N].
        f_command: commanded force held over the step, ``(..., 4)`` [N].
        dt: step [s], > 0.
        time_constant_s: ``tau`` [s], >= 0, a scalar or per thruster ``(..., 4)``.

    Returns:
        ``(f_new, f_mean)``: the force at the end of the step and its mean over the step.
    """
    f0 = _force_array(f_actual, "f_actual")
    fc = _force_array(f_command, "f_command")
    dt = check_dt(dt)
    tau = as_float_array(time_constant_s, "time_constant_s")
    check_finite(tau, "time_constant_s")
    if (tau < 0.0).any():
        raise ValueError(f"time_constant_s must be >= 0 s, got {tau.min()}")
    err = f0 - fc
    x = dt / np.where(tau > 0.0, tau, 1.0)
    decay = np.where(tau > 0.0, np.exp(-x), 0.0)
    # (tau/dt)(1 - a) via expm1 keeps full precision when dt << tau.
    mean_factor = np.where(tau > 0.0, -np.expm1(-x) / x, 0.0)
    return fc + err * decay, fc + err * mean_factor


@dataclass(frozen=True, eq=False)
class ThrusterDynamics:
    """Opt-in thruster model: commands saturated to the limits, then a first-order lag.

    Off in the paper model (which applies the commanded force instantly); the richer plant
    switches it on. The state (the actual force) is an explicit array the caller carries.

    Attributes:
        time_constant_s: ``tau`` [s], >= 0, scalar or per thruster ``(4,)``
            (default :data:`DEFAULT_THRUST_TIME_CONSTANT_S`; 0 disables the lag).
        limits: the bounds applied to the command, or ``None`` for none. The default is the
            propulsion table's plateaus (:meth:`ThrusterLimits.default`).
        calibration: the in-water thrust of a (clipped) command (:class:`ThrustCalibration`),
            or ``None``: the command's force is the force in the water.
    """

    time_constant_s: Any = DEFAULT_THRUST_TIME_CONSTANT_S
    limits: ThrusterLimits | None = field(default_factory=ThrusterLimits.default)
    calibration: ThrustCalibration | None = None

    def __post_init__(self) -> None:
        tau = as_float_array(self.time_constant_s, "time_constant_s")
        check_finite(tau, "time_constant_s")
        if (tau < 0.0).any():
            raise ValueError(f"time_constant_s must be >= 0 s, got {tau.min()}")
        if tau.ndim > 0:
            check_last_axis(
                tau, N_THRUSTERS, "time_constant_s", "one time constant per thruster in s"
            )
        object.__setattr__(self, "time_constant_s", _frozen(tau))
        if self.limits is not None and not isinstance(self.limits, ThrusterLimits):
            raise ValueError(
                f"limits must be a ThrusterLimits or None, got {type(self.limits).__name__}"
            )
        if self.calibration is not None and not isinstance(self.calibration, ThrustCalibration):
            raise ValueError(
                "calibration must be a ThrustCalibration or None, got "
                f"{type(self.calibration).__name__}"
            )

    def target(self, f_command: Any) -> np.ndarray:
        """The force ``(..., 4)`` [N] the thrusters tend to under ``f_command``: clipped to the
        limits, then through the calibration."""
        fc = _force_array(f_command, "f_command")
        fc = fc if self.limits is None else self.limits.clip(fc)
        return fc if self.calibration is None else self.calibration.apply(fc)

    def step(self, f_actual: Any, f_command: Any, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """``(f_new, f_mean)`` after ``dt`` [s] from ``f_actual`` toward the (clipped) command.

        Both ``(..., 4)`` [N]. ``f_mean`` is the exact average force over the step: feed it to a
        zero-order-hold integrator for the step, then carry ``f_new`` to the next one. The
        actual force is not clipped: it stays between its start value and :meth:`target`.
        """
        return first_order_lag(f_actual, self.target(f_command), dt, self.time_constant_s)
