"""Ziegler-Nichols tuning of the body-frame PIDs on the simulator (the paper's Table III method).

The classic closed-loop procedure, one axis at a time, as the paper did on the real boat:

1. integral and derivative action off, a proportional gain ``K_P`` on the tuned axis
   (longitudinal ``x``, lateral ``y`` or rotational ``psi``, body frame); the two other axes
   held by Table III's PIDs (:mod:`.pid`), through the same allocation ``E(L)^+`` and
   saturation;
2. a step of the setpoint on that axis from rest (``step``: m or rad);
3. ``K_P`` raised until the response oscillates without decaying: the ultimate gain ``K_u``
   (the smallest such gain of a log-spaced sweep, then refined by bisection); the ultimate
   period ``T_u`` is the mean period of the sustained oscillation (zero crossings of the error
   about its mean over the last half of the run);
4. the classic rules: ``K_P = 0.6 K_u``, ``T_i = T_u / 2``, ``T_d = T_u / 8``.

All candidate gains of a sweep are simulated as one batch of boats: the envs' own physics
(``transboat_gym.envs.boats.BoatBatch``, the boats of every TransBoat env without a task, so
``fidelity`` and ``sea_state`` apply), built here rather than read out of an env, with no
reference, walls or termination. The result is given
in Table III's reading (:class:`~baselines.pid.TableReading` ``STANDARD``: the ``K_I``, ``K_D``
columns are ``T_i``, ``T_d`` [s]) and as parallel :class:`~baselines.pid.PIDGains` terms.

On the paper model the loop's only phase lag beyond the mass-damper's is the 10 Hz zero-order
hold, so ``K_u`` is high and ``T_u`` short (the real boat adds thruster lag and delays);
``python -m baselines.tuning --form expanded`` prints the gains beside Table III's.
"""

from __future__ import annotations

import argparse
import enum
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from transboat_gym.validation import parse_enum, reject_unknown

from .pid import TABLE_III, pid_law, table_gains
from .policy import forces_to_actions

__all__ = ["AXES", "Axis", "ZieglerNichols", "main", "ziegler_nichols"]


class Axis(str, enum.Enum):
    """The loop being tuned (Table III's columns)."""

    LONGITUDINAL = "longitudinal"
    LATERAL = "lateral"
    ROTATIONAL = "rotational"


AXES: tuple[str, ...] = tuple(a.value for a in Axis)


@dataclass(frozen=True)
class ZieglerNichols:
    """The outcome of :func:`ziegler_nichols` for one axis.

    Attributes:
        axis, form: what was tuned.
        k_u: the ultimate gain [N/m or N m/rad]; t_u: the ultimate period [s].
        kp: ``0.6 K_u``; t_i: ``T_u / 2`` [s]; t_d: ``T_u / 8`` [s].
        oscillation_periods: periods [s] between successive upward zero crossings measured at
            ``K_u`` (their mean is ``t_u``).
        amplitude: half the peak-to-peak error over the last quarter of the run at ``K_u``.
    """

    axis: str
    form: str
    k_u: float
    t_u: float
    kp: float
    t_i: float
    t_d: float
    oscillation_periods: tuple[float, ...]
    amplitude: float

    @property
    def table_row(self) -> tuple[float, float, float]:
        """``(K_P, K_I, K_D)`` in Table III's (standard) reading: ``(K_P, T_i, T_d)``."""
        return (self.kp, self.t_i, self.t_d)

    @property
    def parallel(self) -> tuple[float, float, float]:
        """``(kp, ki, kd)`` of the parallel form ``kp e + ki int(e) + kd e_dot``."""
        return (self.kp, self.kp / self.t_i, self.kp * self.t_d)


#: the options of the boats (``BoatBatch``) a tuning passes on; ``form`` is its own argument
_BOAT_OPTIONS = ("sea_state", "fidelity", "dt", "params", "randomize", "attitude")


def _simulate(
    env_id: str, form: Any, axis: Axis, kps: np.ndarray, step: float, duration_s: float,
    seed: int, env_options: dict[str, Any],
) -> tuple[np.ndarray, float]:  # fmt: skip
    """Step responses ``(len(kps), T)`` of the tuned axis' error under P control, and ``dt``."""
    from transboat_gym.envs.boats import BoatBatch
    from transboat_gym.envs.registration import ENV_IDS

    if env_id not in ENV_IDS:
        raise ValueError(f"unknown env_id {env_id!r}; valid ones are: {', '.join(ENV_IDS)}")
    reject_unknown(env_options, _BOAT_OPTIONS, "boat option")
    n = len(kps)
    # the envs' own physics, the boats without a task (no reference, no walls, no termination)
    boats = BoatBatch(n, form=form, **env_options)
    if boats.form.free:
        raise ValueError("tune a fixed form (contracted, expanded or an expansion in m)")
    rngs = [np.random.default_rng([seed, i]) for i in range(n)]
    boats.reset_boats(np.arange(n), rngs, np.zeros((n, 6)))  # at rest at the origin
    params, dt = boats.params, float(boats.dt)
    j = list(Axis).index(axis)
    sp = np.zeros(3)
    sp[j] = step
    k = np.array(table_gains(boats.l, "standard", params.l_min_m, params.l_max_m))
    k[:, :, j] = 0.0
    k[:, 0, j] = kps
    integral = np.zeros((n, 3))
    f_pos, f_neg = np.array(boats.f_pos), np.array(boats.f_neg)
    steps = int(np.rint(duration_s / dt))
    out = np.zeros((n, steps))
    for t in range(steps):
        x, y, psi, u, v, r = boats.q
        c, s = np.cos(psi), np.sin(psi)
        dx, dy = sp[0] - x, sp[1] - y
        e = np.stack(
            [c * dx + s * dy, -s * dx + c * dy, np.arctan2(np.sin(sp[2] - psi),
                                                            np.cos(sp[2] - psi))],
            axis=-1,
        )  # fmt: skip
        e_dot = -np.stack([u, v, r], axis=-1)
        out[:, t] = e[:, j]
        f, integral = pid_law(e, e_dot, integral, k, params.lever_arm(boats.l), dt, f_pos, f_neg)
        a = np.zeros((n, boats.n_act))
        a[:, :4] = forces_to_actions(f, f_pos, f_neg)
        boats.apply(a, rngs)
    return out, dt


def _oscillation(e: np.ndarray, dt: float, step: float) -> tuple[bool, tuple[float, ...], float]:
    """Whether ``e (T,)`` ends in a sustained oscillation; its periods and amplitude."""
    T = len(e)
    late, mid = e[3 * T // 4 :], e[T // 2 : 3 * T // 4]
    amp_late = 0.5 * float(np.ptp(late))
    amp_mid = 0.5 * float(np.ptp(mid))
    tail = e[T // 2 :] - e[T // 2 :].mean()
    up = np.flatnonzero((tail[:-1] < 0.0) & (tail[1:] >= 0.0))
    # linear interpolation of each upward crossing
    tc = (up + tail[up] / (tail[up] - tail[up + 1])) * dt
    periods = tuple(float(p) for p in np.diff(tc))
    sustained = amp_late > 1e-3 * abs(step) and amp_late >= 0.9 * amp_mid and len(periods) >= 3
    return sustained, periods, amp_late


def ziegler_nichols(
    env_id: str = "TransBoat/Tracking-v0",
    form: Any = "contracted",
    axis: Axis | str = Axis.LONGITUDINAL,
    *,
    step: float | None = None,
    kp_range: tuple[float, float] = (1.0, 1e5),
    n_gains: int = 48,
    refine: int = 3,
    duration_s: float = 40.0,
    seed: int = 0,
    **env_options: Any,
) -> ZieglerNichols:
    """The Ziegler-Nichols closed-loop tuning of one axis on the simulator (module docstring).

    Args:
        env_id: a registered TransBoat env id (checked; every env's boats are the same
            ``BoatBatch``, built here with ``form`` and ``env_options``).
        form: ``"contracted"``, ``"expanded"`` or an expansion [m].
        axis: ``"longitudinal" | "lateral" | "rotational"`` (:class:`Axis`).
        step: the setpoint step [m, or rad for the rotational axis] (0.1 m, 0.2 rad).
        kp_range: the sweep's bounds of ``K_P``; n_gains: its log-spaced gains per pass;
        refine: bisection passes between the last decaying and the first sustained gain.
        duration_s: simulated time of each step response [s].
        seed: the boats' seed; env_options: the boats' options (``fidelity``, ``sea_state``,
            ``dt``, ``params``, ``randomize``, ``attitude``).

    Raises ``ValueError`` for a bad axis, or when no gain in ``kp_range`` oscillates.
    """
    axis = parse_enum(Axis, axis, "axis")
    if step is None:
        step = 0.2 if axis is Axis.ROTATIONAL else 0.1
    lo, hi = (float(x) for x in kp_range)
    if not (0.0 < lo < hi and math.isfinite(hi)):
        raise ValueError(f"kp_range must be 0 < low < high, got {kp_range!r}")
    if n_gains < 4 or refine < 0 or duration_s <= 0.0 or step == 0.0:
        raise ValueError("need n_gains >= 4, refine >= 0, duration_s > 0 and a non-zero step")
    grid = np.geomspace(lo, hi, n_gains)
    below = None
    for _ in range(refine + 1):
        resp, dt = _simulate(env_id, form, axis, grid, step, duration_s, seed, env_options)
        flags = [_oscillation(r, dt, step)[0] for r in resp]
        if not any(flags):
            if below is None:
                raise ValueError(
                    f"no K_P in [{lo:g}, {hi:g}] gives a sustained oscillation of the {axis.value} "
                    "axis; widen kp_range or lengthen duration_s"
                )
            break
        first = flags.index(True)
        k_u = float(grid[first])
        osc = _oscillation(resp[first], dt, step)
        below = float(grid[first - 1]) if first > 0 else below
        if below is None:
            break  # the lowest gain already oscillates: kp_range's low end is K_u's bound
        grid = np.linspace(below, k_u, n_gains)
    t_u = float(np.mean(osc[1]))
    return ZieglerNichols(
        axis=axis.value, form=str(form), k_u=k_u, t_u=t_u, kp=0.6 * k_u, t_i=t_u / 2,
        t_d=t_u / 8, oscillation_periods=osc[1], amplitude=osc[2],
    )  # fmt: skip


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m baselines.tuning``: tune the three axes of a form, print them by Table III."""
    ap = argparse.ArgumentParser(
        prog="python -m baselines.tuning", description=__doc__.split("\n")[0]
    )
    ap.add_argument("--env-id", default="TransBoat/Tracking-v0")
    ap.add_argument("--form", default="contracted", choices=("contracted", "expanded"))
    ap.add_argument("--fidelity", default="paper", choices=("paper", "realistic"))
    ap.add_argument("--duration", type=float, default=40.0, help="seconds per step response")
    args = ap.parse_args(argv)
    table = TABLE_III[args.form]
    print(f"Ziegler-Nichols on {args.env_id}, form {args.form}, fidelity {args.fidelity}")
    print(f"{'axis':<13}{'K_u':>10}{'T_u [s]':>9} | {'K_P':>9}{'K_I=T_i':>9}{'K_D=T_d':>9}"
          f" | {'Table III: K_P':>15}{'K_I':>6}{'K_D':>6}")  # fmt: skip
    for j, axis in enumerate(AXES):
        zn = ziegler_nichols(
            args.env_id, args.form, axis, duration_s=args.duration, fidelity=args.fidelity
        )
        kp, ti, td = zn.table_row
        print(f"{axis:<13}{zn.k_u:>10.1f}{zn.t_u:>9.3f} | {kp:>9.1f}{ti:>9.3f}{td:>9.3f}"
              f" | {table[0][j]:>15.1f}{table[1][j]:>6.1f}{table[2][j]:>6.1f}")  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
