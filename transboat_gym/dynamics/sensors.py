"""A motion-capture-like state sensor (opt-in, beyond the paper): noise, latency, dropouts.

The paper's boat is tracked by OptiTrack ("millimeter-precision positions"), its velocities
estimated from the poses. The sensor returns the state ``q (N, 6)`` as the controller would see
it:

* the true state of ``latency_steps`` control steps ago (a ring buffer carried explicitly in
  :class:`SensorState`; the first measurements repeat the initial state);
* plus independent Gaussian noise: ``position_std_m`` on ``x, y``, ``yaw_std_rad`` on ``psi``
  (not wrapped, like the state), ``velocity_std_mps`` on ``u, v``, ``yaw_rate_std_rad_s`` on ``r``;
* with probability ``dropout_probability`` per boat and step no frame arrives: the previous
  measurement is repeated and ``valid`` is ``False``.

Every draw comes from the ``numpy.random.Generator`` passed in, the same number of draws every
step whatever the outcome, so a seed reproduces a run exactly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from ..validation import as_float_array, check_finite, check_last_axis

__all__ = ["MocapSensor", "SensorState", "sensor_measure", "sensor_reset"]

_Q_LAYOUT = "[x, y, psi, u, v, r] in [m, m, rad, m/s, m/s, rad/s]"


@dataclass(frozen=True)
class MocapSensor:
    """Noise, latency and dropouts of the state measurement.

    Attributes:
        position_std_m: std of ``x, y`` noise [m] >= 0 (default 1 mm: OptiTrack in a pool).
        yaw_std_rad: std of ``psi`` noise [rad] >= 0 (default 0.5 deg).
        velocity_std_mps: std of ``u, v`` noise [m/s] >= 0 (velocities differentiated from
            filtered poses; default 1 cm/s).
        yaw_rate_std_rad_s: std of ``r`` noise [rad/s] >= 0 (default 0.02 rad/s).
        latency_steps: delay in whole control steps, 0-1000.
        dropout_probability: chance per boat and step that no frame arrives, in [0, 1).
    """

    position_std_m: float = 1e-3
    yaw_std_rad: float = math.radians(0.5)
    velocity_std_mps: float = 0.01
    yaw_rate_std_rad_s: float = 0.02
    latency_steps: int = 0
    dropout_probability: float = 0.0

    def __post_init__(self) -> None:
        for name in ("position_std_m", "yaw_std_rad", "velocity_std_mps", "yaw_rate_std_rad_s"):
            v = float(getattr(self, name))
            if not (math.isfinite(v) and v >= 0.0):
                raise ValueError(f"sensor.{name} must be a finite number >= 0, got {v}")
            object.__setattr__(self, name, v)
        k = self.latency_steps
        if isinstance(k, bool) or int(k) != k or not 0 <= k <= 1000:
            raise ValueError(f"sensor.latency_steps must be an integer in [0, 1000], got {k!r}")
        object.__setattr__(self, "latency_steps", int(k))
        p = float(self.dropout_probability)
        if not 0.0 <= p < 1.0:
            raise ValueError(f"sensor.dropout_probability must lie in [0, 1), got {p}")
        object.__setattr__(self, "dropout_probability", p)

    @property
    def std(self) -> np.ndarray:
        """Noise std of each entry of ``q``, ``(6,)``."""
        p, y, v, r = (
            self.position_std_m,
            self.yaw_std_rad,
            self.velocity_std_mps,
            self.yaw_rate_std_rad_s,
        )
        return np.array([p, p, y, v, v, r])


class SensorState(NamedTuple):
    """What the sensor carries between steps (never modified in place).

    Attributes:
        buffer: ``(N, latency_steps, 6)`` true states of the last steps, oldest at ``head``.
        head: index of the oldest entry (the ring buffer's read/write position).
        last: ``(N, 6)`` the last delivered measurement (repeated on a dropout).
    """

    buffer: np.ndarray
    head: int
    last: np.ndarray


def _check_q(q: Any, name: str) -> np.ndarray:
    q = as_float_array(q, name)
    check_last_axis(q, 6, name, _Q_LAYOUT)
    if q.ndim != 2:
        raise ValueError(f"{name} must have shape (N, 6) = {_Q_LAYOUT}, got shape {q.shape}")
    check_finite(q, name)
    return q


def sensor_reset(sensor: MocapSensor, q0: Any) -> SensorState:
    """A sensor whose history is the initial state ``q0 (N, 6)`` (no noise in ``last``)."""
    if not isinstance(sensor, MocapSensor):
        raise ValueError(f"sensor must be a MocapSensor, got {type(sensor).__name__}")
    q0 = _check_q(q0, "q0")
    buffer = np.repeat(q0[:, None, :], sensor.latency_steps, axis=1)
    return SensorState(buffer, 0, q0.copy())


def sensor_measure(
    sensor: MocapSensor,
    state: SensorState,
    q: Any,
    rng: np.random.Generator | None,
    *,
    draws: tuple[np.ndarray, np.ndarray] | None = None,
) -> tuple[SensorState, np.ndarray, np.ndarray]:
    """Push the true state ``q (N, 6)``, return ``(new_state, measurement (N, 6), valid (N,))``.

    Draws ``N x 6`` standard normals then ``N`` uniforms in [0, 1) from ``rng``, every call; or
    takes them from ``draws = (normals (N, 6), uniforms (N,))`` (then ``rng`` may be ``None``),
    which lets each boat's draws come from a generator of its own.
    """
    q = _check_q(q, "q")
    if draws is None:
        if not isinstance(rng, np.random.Generator):
            raise ValueError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
        normals, uniforms = rng.standard_normal(q.shape), rng.random(q.shape[0])
    else:
        normals, uniforms = (np.asarray(d, dtype=np.float64) for d in draws)
        if normals.shape != q.shape or uniforms.shape != q.shape[:1]:
            raise ValueError(
                f"draws must be (normals {q.shape}, uniforms {q.shape[:1]}), "
                f"got {normals.shape} and {uniforms.shape}"
            )
    if q.shape[0] != state.last.shape[0]:
        raise ValueError(f"q has {q.shape[0]} boats, the sensor state {state.last.shape[0]}")
    k = sensor.latency_steps
    if k:
        delayed = state.buffer[:, state.head]
        buffer = state.buffer.copy()
        buffer[:, state.head] = q
        head = (state.head + 1) % k
    else:
        delayed, buffer, head = q, state.buffer, 0
    noisy = delayed + normals * sensor.std
    valid = uniforms >= sensor.dropout_probability
    out = np.where(valid[:, None], noisy, state.last)
    return SensorState(buffer, head, out), out, valid
