"""How long a step the explicit RK4 integration of Eqs. (8)-(16) can take, and what a step
that diverged is.

The model's fastest modes are its damped velocities: linearised about rest, each of ``u``,
``v``, ``r`` decays at the rate ``lambda_i = D_ii(l) / M_ii(l)`` [1/s] (Eqs. 11, 13). Classical
RK4 is stable on the negative real axis for ``h lambda <= 2.785`` (:data:`RK4_REAL_LIMIT`), so a
step ``h`` above ``2.785 / max_i,l lambda_i`` makes the state grow without bound: ``dt = 10 s``
gives ``x = 1e15 m`` after five steps, stiff parameters (``m = 0.001 kg``, ``Xu = 100 kg/s``) a
NaN. Quadratic drag ``D_q |nu| nu`` adds the velocity-dependent rate ``2 D_q |nu| / M``; it is
bounded here at the speed the thrusters can reach against the damping (:func:`terminal_speeds`).
The Coriolis coupling is skew (it moves energy between the axes, never adds it) and is left out.

:func:`stability_limit` evaluates the limit over the expansion range (and over a
randomisation's range of factors); :func:`check_stable_dt` is the check the envs run at
construction and ``dynamics.step`` on every call, and :class:`NonFiniteStateError` the error
of a step whose new state is not finite in spite of it.
"""

from __future__ import annotations

import math
import weakref
from typing import Any, NamedTuple

import numpy as np

from .params import TransBoatParams

__all__ = [
    "RK4_REAL_LIMIT",
    "NonFiniteStateError",
    "StabilityLimit",
    "check_stable_coefficients",
    "check_stable_dt",
    "stability_limit",
    "terminal_speeds",
]

#: ``|z|`` where classical RK4's stability region meets the negative real axis: the root of
#: ``|1 + z + z^2/2 + z^3/6 + z^4/24| = 1``.
RK4_REAL_LIMIT = 2.785293563405282

_AXES = ("surge", "sway", "yaw")
_MASS = ("m1", "m2", "m3")
_DAMP = ("Xu", "Yv", "Nr")
_GRID = 51  # as TransBoatParams checks positivity: the same l grid


class NonFiniteStateError(ValueError):
    """A step produced a NaN or inf state from finite inputs: the integration diverged.

    Raised by ``dynamics.step``/``step_plant`` and by every env's ``step`` (the single envs, the
    native vector env, ``construction_v0``); the state is then invalid and the env must be
    reset."""


class StabilityLimit(NamedTuple):
    """The largest stable RK4 step and the mode that sets it.

    Attributes:
        dt_max_s: ``RK4_REAL_LIMIT / rate_1_s`` [s].
        axis: ``"surge"``, ``"sway"`` or ``"yaw"``, the fastest mode.
        l_m: the expansion [m] where it is fastest.
        mass: its ``M_ii`` [kg or kg m^2] there (the smallest a randomisation can draw).
        damping: its effective ``D_ii`` [kg/s or kg m^2/s] there (the largest; with quadratic
            drag ``D_ii + 2 D_q,ii |nu_i|max``).
        rate_1_s: ``damping / mass`` [1/s].
    """

    dt_max_s: float
    axis: str
    l_m: float
    mass: float
    damping: float
    rate_1_s: float

    def describe(self) -> str:
        """The mode in words, for error messages."""
        unit = ("kg", "kg/s") if self.axis != "yaw" else ("kg m^2", "kg m^2/s")
        return (
            f"{self.axis} at l = {self.l_m:.3g} m: D/M = {self.damping:.4g} {unit[1]} / "
            f"{self.mass:.4g} {unit[0]} = {self.rate_1_s:.4g} 1/s, limit = "
            f"{RK4_REAL_LIMIT:.4g} M/D = {self.dt_max_s:.4g} s"
        )


def terminal_speeds(damping: np.ndarray, quad: np.ndarray, force: np.ndarray | float) -> np.ndarray:
    """The speed where ``force = damping |nu| + quad nu^2`` [m/s or rad/s]: the fastest steady
    motion ``force`` [N or N m] can drive against the damping (``quad = 0``: force / damping)."""
    damping, quad = np.asarray(damping, dtype=np.float64), np.asarray(quad, dtype=np.float64)
    force = np.asarray(force, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        root = 2.0 * force / (damping + np.sqrt(damping * damping + 4.0 * quad * force))
    return np.where(np.isfinite(root), root, np.inf)


def stability_limit(
    params: TransBoatParams,
    *,
    scale: float = 0.0,
    drag: Any = None,
    force_max_n: float | None = None,
) -> StabilityLimit:
    """The largest stable RK4 step of the model with ``params`` over its expansion range.

    Args:
        params: the parameter functions; a batch (per-boat) is covered boat by boat.
        scale: a randomisation's relative scale (``TransBoatParams.randomize``): masses may be
            drawn ``1 - scale`` times, damping ``1 + scale`` times the nominal.
        drag: a ``dynamics.drag.QuadraticDrag`` (``None``: none); its rate is taken at the
            terminal speed under ``force_max_n``.
        force_max_n: the largest force the thrusters give together [N] (the yaw moment's bound
            is ``L_max`` times it); needed with ``drag``.
    """
    grid = np.linspace(params.l_min_m, params.l_max_m, _GRID)
    lanes = grid.reshape((_GRID,) + (1,) * len(params.batch_shape))
    h = params.hydro(lanes)
    full = (_GRID, *params.batch_shape)
    lo, hi = 1.0 - scale, 1.0 + scale
    masses, damps = [], []
    for i in range(3):
        mass = np.asarray(getattr(h, _MASS[i])) * lo
        damp = np.asarray(getattr(h, _DAMP[i])) * hi
        if drag is not None:
            if force_max_n is None:
                raise ValueError("stability_limit with drag= needs force_max_n")
            dl = np.clip(lanes, drag.l_min_m, drag.l_max_m)
            quad = np.asarray(drag.at(dl)[..., 0 if i < 2 else 2])
            lever = params.lever_arm(params.l_max_m) if i == 2 else 1.0
            nominal = np.asarray(getattr(h, _DAMP[i])) * lo
            speed = terminal_speeds(nominal, quad, force_max_n * lever)
            damp = damp + 2.0 * quad * speed
        mass, damp = np.broadcast_to(mass, full), np.broadcast_to(damp, full)
        masses.append(mass)
        damps.append(damp)
    return _fastest(grid, masses, damps)


def _fastest(grid: np.ndarray, masses: list[np.ndarray], damps: list[np.ndarray]) -> StabilityLimit:
    """The limit of the fastest mode; ``masses[i], damps[i] (grid, ...)`` of axis ``i``."""
    rate = np.stack([d / m for m, d in zip(masses, damps, strict=True)])  # (3, grid, ...)
    worst = np.unravel_index(int(np.argmax(rate)), rate.shape)
    r = float(rate[worst])
    return StabilityLimit(
        dt_max_s=RK4_REAL_LIMIT / r if r > 0 else math.inf,
        axis=_AXES[worst[0]],
        l_m=float(grid[worst[1]]),
        mass=float(masses[worst[0]][worst[1:]]),
        damping=float(damps[worst[0]][worst[1:]]),
        rate_1_s=r,
    )


_CACHE: weakref.WeakKeyDictionary[TransBoatParams, StabilityLimit] = weakref.WeakKeyDictionary()


def paper_limit(params: TransBoatParams) -> StabilityLimit:
    """:func:`stability_limit` of ``params`` alone (no randomisation, no drag), cached per
    (frozen) parameter object: what ``dynamics.step`` checks ``dt`` against."""
    limit = _CACHE.get(params)
    if limit is None:
        limit = _CACHE[params] = stability_limit(params)
    return limit


def check_stable_dt(
    dt: float,
    params: TransBoatParams,
    *,
    name: str = "dt",
    substeps: int = 1,
    scale: float = 0.0,
    drag: Any = None,
    force_max_n: float | None = None,
    what: str = "these parameters",
) -> StabilityLimit:
    """``ValueError`` naming ``name``, the limit and the mode that sets it if ``dt / substeps``
    [s] exceeds :func:`stability_limit` (same keywords) of ``params`` (``what`` says whose they
    are); else the limit."""
    if scale == 0.0 and drag is None:
        limit = paper_limit(params)
    else:
        limit = stability_limit(params, scale=scale, drag=drag, force_max_n=force_max_n)
    h = dt / substeps
    if h > limit.dt_max_s:
        per = "" if substeps == 1 else f" (sub-step {h:.4g} s = dt / {substeps})"
        rnd = "" if scale == 0.0 else f" with randomize = {scale:g}"
        drg = "" if drag is None else " and quadratic drag at full-thrust speed"
        raise ValueError(
            f"{name} = {dt:g} s{per} exceeds the stability limit of the RK4 step, "
            f"{limit.dt_max_s * substeps:.4g} s, for {what}{rnd}{drg} "
            f"({limit.describe()}); use a smaller {name} or less stiff parameters "
            "(larger masses, smaller damping)"
        )
    return limit


def check_stable_coefficients(
    dt: float, coef: np.ndarray, params: TransBoatParams, what: str, scale: float = 0.0
) -> StabilityLimit:
    """:func:`check_stable_dt` for the kernels' coefficients ``coef (6, K)`` of one body (a
    boat carrying a block, a block alone; masses > 0, damping >= 0) over ``params``' expansion
    range: a ``ValueError`` naming ``what``, the limit and the mode, else the limit."""
    grid = np.linspace(params.l_min_m, params.l_max_m, _GRID)
    values = [np.polyval(coef[j], grid) for j in range(6)]
    lo, hi = 1.0 - scale, 1.0 + scale
    limit = _fastest(grid, [v * lo for v in values[:3]], [v * hi for v in values[3:]])
    if dt > limit.dt_max_s:
        rnd = "" if scale == 0.0 else f" with randomize = {scale:g}"
        raise ValueError(
            f"dt = {dt:g} s exceeds the stability limit of the RK4 step, {limit.dt_max_s:.4g} s, "
            f"for {what}{rnd} ({limit.describe()}); use a smaller dt or a less stiff body"
        )
    return limit
