"""Test manoeuvres for the identification of Section III-B: synthetic takes and velocity estimates.

The lab identifies the model from three kinds of take, each under constant thrust (the paper's
"straight-line running, circling, and spinning movements"):

* ``straight``: thrusters 2 and 4 (the surge pair) push forward equally;
* ``circle``: 2 and 4 push forward unequally, so the boat surges, turns and (through the
  Coriolis coupling of Eq. 12) slips sideways;
* ``spin``: 1 and 2 push one way and 3 and 4 the other, a pure yaw moment.

A log is a ``dict`` of 1-D float arrays of one length, SI units: ``t`` [s], ``x, y`` [m],
``psi`` [rad], ``u, v`` [m/s], ``r`` [rad/s], ``f1 .. f4`` [N], ``l`` [m] (see :data:`COLUMNS`).
Motion capture records poses only, so :func:`estimate_velocities` derives ``u, v, r`` from them
with a Savitzky-Golay differentiator; noisy synthetic logs carry those estimates, like real ones.
"""

from __future__ import annotations

import enum
from collections.abc import Iterable

import numpy as np
from scipy.signal import savgol_filter

from ..dynamics.api import step
from ..dynamics.drag import QuadraticDrag
from ..dynamics.params import HYDRO_NAMES, TransBoatParams
from ..dynamics.thrusters import DEFAULT_THRUST_TIME_CONSTANT_S

__all__ = [
    "COLUMNS",
    "Manoeuvre",
    "estimate_velocities",
    "generate_set",
    "synthetic_log",
]

#: The columns every log has, in this order.
COLUMNS: tuple[str, ...] = ("t", "x", "y", "psi", "u", "v", "r", "f1", "f2", "f3", "f4", "l")


class Manoeuvre(str, enum.Enum):
    """The three kinds of identification take."""

    STRAIGHT = "straight"
    CIRCLE = "circle"
    SPIN = "spin"

    @classmethod
    def parse(cls, value: str | Manoeuvre) -> Manoeuvre:
        try:
            return cls(value)
        except ValueError:
            valid = ", ".join(repr(m.value) for m in cls)
            raise ValueError(f"unknown manoeuvre {value!r}; valid ones are: {valid}") from None


#: Constant thrust ``[f1, f2, f3, f4]`` [N] of each take, inside the thrusters' range.
THRUST_PATTERNS_N: dict[Manoeuvre, tuple[float, float, float, float]] = {
    Manoeuvre.STRAIGHT: (0.0, 2.0, 0.0, 2.0),
    Manoeuvre.CIRCLE: (0.0, 2.0, 0.0, 0.8),
    Manoeuvre.SPIN: (0.8, 0.8, -0.8, -0.8),
}


def estimate_velocities(
    log: dict[str, np.ndarray], window_s: float = 0.25, polyorder: int = 2
) -> dict[str, np.ndarray]:
    """Body velocities ``u, v, r`` from the poses of a log, by Savitzky-Golay differentiation.

    ``x, y`` and the unwrapped ``psi`` are each fitted, in a sliding window of ``window_s``
    seconds (an odd number of samples, at least ``polyorder + 2``), by a polynomial of degree
    ``polyorder`` whose derivative at the centre is the rate; the ends use the fit of the
    first/last full window. Where frames are missing (steps off the median step by more than
    1 %), the poses are first interpolated linearly onto a uniform grid of the median step,
    smoothed there, and the rates read back at the log's own times.
    The inertial rates are rotated into the body frame with the smoothed heading,
    ``nu = R(psi)^T eta_dot`` (Eq. 8). Returns a new log; the input is not modified.
    """
    t = np.asarray(log["t"], dtype=np.float64)
    steps = np.diff(t)
    dt = float(np.median(steps))
    n = max(round(window_s / dt) | 1, polyorder + 2 | 1)
    if n > len(t):
        raise ValueError(f"log of {len(t)} samples is shorter than the {n}-sample window")
    poses = [np.asarray(log[k], dtype=np.float64) for k in ("x", "y")]
    poses.append(np.unwrap(np.asarray(log["psi"], dtype=np.float64)))
    uniform = bool(np.all(np.abs(steps - dt) <= 0.01 * dt))
    grid = t if uniform else t[0] + dt * np.arange(round((t[-1] - t[0]) / dt) + 1)
    if not uniform:  # dropped frames: smooth on a uniform grid, read back at the log's times
        poses = [np.interp(grid, t, a) for a in poses]

    def sg(a: np.ndarray, deriv: int) -> np.ndarray:
        out = savgol_filter(a, n, polyorder, deriv=deriv, delta=dt, mode="interp")
        return out if uniform else np.interp(t, grid, out)

    xd, yd = sg(poses[0], 1), sg(poses[1], 1)
    ps = sg(poses[2], 0)
    c, s = np.cos(ps), np.sin(ps)
    out = {k: np.array(v, dtype=np.float64) for k, v in log.items()}
    out["u"] = c * xd + s * yd
    out["v"] = -s * xd + c * yd
    out["r"] = sg(poses[2], 1)
    return out


def synthetic_log(
    params: TransBoatParams,
    l: float,
    kind: str | Manoeuvre,
    duration_s: float,
    rate_hz: float = 120.0,
    rng: np.random.Generator | None = None,
    noise: tuple[float, float] | None = None,
    *,
    drag: QuadraticDrag | None = None,
    thrust_time_constant_s: float = DEFAULT_THRUST_TIME_CONSTANT_S,
) -> dict[str, np.ndarray]:
    """One take simulated with :func:`transboat_gym.dynamics.step` from rest at the origin.

    With ``drag``, the take is simulated with the rich structure instead
    (:mod:`.models`: + quadratic drag, thrust lag ``thrust_time_constant_s``), and its first
    row logs zero thrust: the thrusters are switched on at ``t = 0`` and their lag shows.

    Args:
        params: the model to generate with; l: expansion [m]; kind: ``"straight"``,
            ``"circle"`` or ``"spin"`` (thrust in :data:`THRUST_PATTERNS_N`).
        duration_s: length [s]; rate_hz: sample rate [Hz] (the lab's motion capture: 120).
        noise: ``(pos_std_m, yaw_std_rad)`` white Gaussian noise on ``x, y`` and ``psi``, or
            ``None`` for the exact states. With noise, ``u, v, r`` are not the true velocities
            but :func:`estimate_velocities` of the noisy poses, as for a real take.
        rng: the generator the noise is drawn from (required with ``noise``).

    Returns:
        A log with the columns of :data:`COLUMNS`, ``round(duration_s * rate_hz) + 1`` rows.
    """
    kind = Manoeuvre.parse(kind)
    if not (np.isfinite(duration_s) and duration_s > 0):
        raise ValueError(f"duration_s must be > 0 s, got {duration_s}")
    if not (np.isfinite(rate_hz) and rate_hz > 0):
        raise ValueError(f"rate_hz must be > 0 Hz, got {rate_hz}")
    l = float(params.check_expansion(l, "l"))
    n = round(duration_s * rate_hz) + 1
    dt = 1.0 / rate_hz
    f = np.array(THRUST_PATTERNS_N[kind])
    forces = np.broadcast_to(f, (n, 4)).copy()
    if drag is None:
        q = np.zeros((n, 6))
        for k in range(1, n):
            q[k] = step(q[k - 1], f, l, dt, params)
    else:
        from .models import ModelStructure, simulate  # models imports this module's neighbours

        forces[0] = 0.0
        h, d = params.hydro(l), drag.at(l)
        values = np.array([[*(float(getattr(h, n)) for n in HYDRO_NAMES), d[0], d[2]]])
        q = simulate(
            values,
            ModelStructure.RICH,
            np.zeros((1, 6)),
            forces[:-1, None],
            l,
            dt,
            thrust_time_constant_s,
        )[:, 0, 0]
    log = {"t": np.arange(n) * dt}
    for i, name in enumerate(("x", "y", "psi", "u", "v", "r")):
        log[name] = q[:, i].copy()
    for i in range(4):
        log[f"f{i + 1}"] = forces[:, i].copy()
    log["l"] = np.full(n, l)
    if noise is not None:
        if not isinstance(rng, np.random.Generator):
            raise ValueError("noise needs rng, a numpy.random.Generator")
        pos_std, yaw_std = (float(s) for s in noise)
        if not (pos_std >= 0 and yaw_std >= 0):
            raise ValueError(f"noise standard deviations must be >= 0, got {noise}")
        log["x"] = log["x"] + rng.normal(0.0, pos_std, n)
        log["y"] = log["y"] + rng.normal(0.0, pos_std, n)
        log["psi"] = log["psi"] + rng.normal(0.0, yaw_std, n)
        log = estimate_velocities(log)
    return log


def generate_set(
    params: TransBoatParams,
    expansions: Iterable[float],
    rng: np.random.Generator | None = None,
    *,
    duration_s: float = 8.0,
    rate_hz: float = 120.0,
    noise: tuple[float, float] | None = None,
    drag: QuadraticDrag | None = None,
) -> dict[float, dict[str, dict[str, np.ndarray]]]:
    """The three takes at each expansion: ``{l: {"straight": log, "circle": log, "spin": log}}``,
    the input :func:`transboat_gym.sysid.fit.identify` takes (``drag``: the rich structure)."""
    return {
        float(l): {
            m.value: synthetic_log(
                params, l, m, duration_s, rate_hz, rng=rng, noise=noise, drag=drag
            )
            for m in Manoeuvre
        }
        for l in expansions
    }
