"""The deployable mechanism, Eqs. (1)-(5): servo angle ``theta1`` <-> expansion ``l``.

Each outrigger hull rides on a double-decked scissor-like element driven by one servo. In the
mechanism frame the joints are (Eq. 1)

    P_i = ( sum_{j<=i} l_j cos th_j ,  sum_{j<=i} l_j sin th_j + yP0 ),   i = 0..4,

with the constraints of Eq. (2): ``yP1 = l1 sin th1 + yP0 = -l2 sin th2`` (``P2`` on the
axis), ``yP3 = l3 sin th3 = yP4 - l4 sin th4`` and ``th3 = -th2``. Solving them for ``th2``
and ``th4`` gives Eq. (3):

    Theta2(th1) = -arcsin( (l1 sin th1 + yP0) / l2 )
    Theta4(th1) =  arcsin( yP4/l4 - l3 (l1 sin th1 + yP0) / (l2 l4) )

(the printed Eq. (3) has ``+yP0/l2`` where the constraints give ``-l3 yP0/(l2 l4)``; the two
agree only for ``yP0 = 0``; this module implements the form that satisfies Eq. (2), see
``docs/design/mechanism.md``), then Eq. (4), ``x_P4 = l1 cos th1 + (l2 + l3) cos Theta2 +
l4 cos Theta4``, and Eq. (5), ``l = x_P4 - min x_P4``.

The servo's usable range is ``[theta1_expanded_rad, theta1_contracted_rad]``: ``l`` is the
full stroke (0.5 m) at the first end and 0 at the second, strictly monotone in between. The
inverse, :meth:`ScissorMechanism.servo_angle`, looks up a precomputed table as the paper
does and refines the entry by Newton's method to machine precision.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.optimize import brentq

from ..validation import as_float_array, check_dt, check_finite, check_in_range

__all__ = [
    "CONTRACTED_BOAT_LENGTH_M",
    "CONTRACTED_HALF_LENGTH_M",
    "DEFAULT_EXPANSION_RATE_M_S",
    "EXPANSION_RANGE_M",
    "ScissorMechanism",
    "boat_half_length",
    "boat_length",
    "rate_limit",
]

#: The expansion range of every outrigger [m] (Table I: 1.2 m -> 2.2 m overall).
EXPANSION_RANGE_M: tuple[float, float] = (0.0, 0.5)
#: Overall length (and beam) of the contracted boat [m], Table I.
CONTRACTED_BOAT_LENGTH_M = 1.2
#: Half of it [m]: from the contracted boat's centre to an outrigger's outer end, on a body axis.
CONTRACTED_HALF_LENGTH_M = 0.5 * CONTRACTED_BOAT_LENGTH_M
#: Default limit on ``|dl/dt|`` [m/s]: a full 0.5 m stroke in 5 s, slow enough for the
#: paper's quasi-static treatment of the shape change (docs/design/mechanism.md).
DEFAULT_EXPANSION_RATE_M_S = 0.1

_NEWTON_ITERATIONS = 6


def boat_length(l: Any) -> np.ndarray:
    """Overall length of the boat [m] at expansion ``l`` [m] in [0, 0.5]: ``1.2 + 2 l``
    (two opposite outriggers each move out by ``l``)."""
    arr = as_float_array(l, "l")
    check_in_range(arr, *EXPANSION_RANGE_M, "l", "m")
    return CONTRACTED_BOAT_LENGTH_M + 2.0 * arr


def boat_half_length(l: Any) -> Any:
    """Half the overall length (and beam) of the boat [m] at expansion ``l`` [m]: ``0.6 + l``,
    from its centre to an outrigger's outer end (the reach the pool's walls and the contacts
    see). ``l`` a float or an array, not range-checked (hot paths call it); same shape out."""
    return CONTRACTED_HALF_LENGTH_M + l


def rate_limit(
    l_current: Any,
    l_command: Any,
    dt: float,
    max_rate_m_s: Any = DEFAULT_EXPANSION_RATE_M_S,
) -> np.ndarray:
    """Move the expansion from ``l_current`` toward ``l_command`` by at most ``max_rate_m_s dt``.

    A pure function (no servo state): the servo tracks its set-point at a bounded speed, so the
    hull morphs quasi-statically. Reaches the command exactly once it is within one step.

    Args:
        l_current, l_command: expansions [m] in [0, 0.5], broadcastable shapes.
        dt: step [s], > 0.
        max_rate_m_s: the largest ``|dl/dt|`` [m/s], > 0 (scalar or broadcastable).

    Returns:
        The expansion after the step [m], the broadcast shape of the inputs.
    """
    cur = as_float_array(l_current, "l_current")
    cmd = as_float_array(l_command, "l_command")
    check_in_range(cur, *EXPANSION_RANGE_M, "l_current", "m")
    check_in_range(cmd, *EXPANSION_RANGE_M, "l_command", "m")
    dt = check_dt(dt)
    rate = as_float_array(max_rate_m_s, "max_rate_m_s")
    check_finite(rate, "max_rate_m_s")
    if not (rate > 0.0).all():
        raise ValueError(f"max_rate_m_s must be > 0 m/s, got {rate.min()}")
    delta = cmd - cur
    reach = rate * dt
    return np.where(np.abs(delta) <= reach, cmd, cur + np.sign(delta) * reach)


@dataclass(frozen=True, eq=False)
class ScissorMechanism:
    """Kinematics of one deployable mechanism, Eqs. (1)-(5).

    Attributes:
        l1_m .. l4_m: rod lengths [m] (``l1`` is the servo crank).
        y_p0_m, y_p4_m: heights of the servo pivot ``P0`` and of the outrigger joint ``P4``
            above the mechanism's axis [m] (design parameters of Eq. 2).
        theta1_expanded_rad: servo angle of the fully expanded mechanism, in [0, pi/2).
        stroke_m: the expansion span (0.5 m); the contracted servo angle is solved so that
            ``x_P4`` falls by exactly this much between the two ends.
        table_size: points of the precomputed ``theta1 -> l`` table.

    Derived (computed at construction): ``theta1_contracted_rad``, ``x_p4_min_m`` (the
    ``underline x_P4`` of Eq. 5) and the table. The construction rejects geometries whose
    arcsin arguments leave [-1, 1] or whose ``l(theta1)`` is not strictly monotone on the range.

    The defaults are the design of ``docs/design/mechanism.md``: a symmetric element
    (``l1 = l4 = 0.15``, ``l2 = l3 = 0.20``, ``yP0 = yP4 = 0.04`` m) whose usable range
    is 0 to about 79.8 degrees.
    """

    l1_m: float = 0.15
    l2_m: float = 0.20
    l3_m: float = 0.20
    l4_m: float = 0.15
    y_p0_m: float = 0.04
    y_p4_m: float = 0.04
    theta1_expanded_rad: float = 0.0
    stroke_m: float = EXPANSION_RANGE_M[1]
    table_size: int = 2049
    theta1_contracted_rad: float = field(init=False)
    x_p4_min_m: float = field(init=False)
    _table_theta: np.ndarray = field(init=False, repr=False)
    _table_l: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        for name in (
            "l1_m",
            "l2_m",
            "l3_m",
            "l4_m",
            "y_p0_m",
            "y_p4_m",
            "theta1_expanded_rad",
            "stroke_m",
        ):
            value = float(getattr(self, name))
            if not math.isfinite(value):
                raise ValueError(f"mechanism {name} must be finite, got {value}")
            object.__setattr__(self, name, value)
        for name in ("l1_m", "l2_m", "l3_m", "l4_m", "stroke_m"):
            if getattr(self, name) <= 0.0:
                raise ValueError(f"mechanism {name} must be > 0 m, got {getattr(self, name)}")
        if int(self.table_size) != self.table_size or self.table_size < 16:
            raise ValueError(
                f"mechanism table_size must be an integer >= 16, got {self.table_size!r}"
            )
        object.__setattr__(self, "table_size", int(self.table_size))
        th_e = self.theta1_expanded_rad
        if not 0.0 <= th_e < math.pi / 2:
            raise ValueError(f"theta1_expanded_rad must lie in [0, pi/2) rad, got {th_e}")
        th_lim = self._theta1_limit()
        span = lambda th: self._x_p4(th_e) - self._x_p4(th) - self.stroke_m  # noqa: E731
        if span(th_lim) < 0.0:
            raise ValueError(
                f"this geometry cannot expand by {self.stroke_m} m: x_P4 falls by only "
                f"{self._x_p4(th_e) - self._x_p4(th_lim):.6g} m before an arcsin argument "
                f"reaches +-1 or theta1 reaches pi/2 (at theta1 = {th_lim:.6g} rad)"
            )
        th_c = brentq(span, th_e, th_lim, xtol=1e-15, rtol=4 * np.finfo(float).eps)
        object.__setattr__(self, "theta1_contracted_rad", float(th_c))
        theta = np.linspace(th_e, th_c, self.table_size)
        if not (self._dx_dtheta(theta) < 0.0).all():
            raise ValueError(
                "this geometry's x_P4 is not strictly decreasing in theta1 over the usable range "
                f"[{th_e:.6g}, {th_c:.6g}] rad, so theta1 <-> l is not one-to-one"
            )
        x_min = float(self._x_p4(th_c))
        object.__setattr__(self, "x_p4_min_m", x_min)
        table_l = self._x_p4(theta) - x_min
        table_l[-1] = 0.0
        for name, arr in (("_table_theta", theta), ("_table_l", table_l)):
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    # ------------------------------------------------------------------ geometry
    def _arg2(self, theta1: Any) -> np.ndarray:
        return (self.l1_m * np.sin(theta1) + self.y_p0_m) / self.l2_m

    def _arg4(self, theta1: Any) -> np.ndarray:
        return self.y_p4_m / self.l4_m - self.l3_m * (self.l1_m * np.sin(theta1) + self.y_p0_m) / (
            self.l2_m * self.l4_m
        )

    def _theta1_limit(self) -> float:
        """Largest theta1 (<= pi/2) up to which both arcsin arguments stay in [-1, 1].

        Both are affine in ``u = sin theta1``, which rises on [0, pi/2], so each bound is a
        bound on ``u``.
        """
        l1, l2, l3, l4, y0, y4 = (
            self.l1_m,
            self.l2_m,
            self.l3_m,
            self.l4_m,
            self.y_p0_m,
            self.y_p4_m,
        )
        k = l3 / (l2 * l4)
        # s2 in [-1, 1] <=> w = l1 u + y0 in [-l2, l2];
        # s4 in [-1, 1] <=> w in [(y4/l4 - 1)/k, (y4/l4 + 1)/k]
        w_lo = max(-l2, (y4 / l4 - 1.0) / k)
        w_hi = min(l2, (y4 / l4 + 1.0) / k)
        u_lo, u_hi = (w_lo - y0) / l1, (w_hi - y0) / l1
        u_e = math.sin(self.theta1_expanded_rad)
        if not u_lo <= u_e <= u_hi:
            raise ValueError(
                "an arcsin argument of Eq. (3) is outside [-1, 1] already at theta1_expanded_rad "
                f"= {self.theta1_expanded_rad}: check the rod lengths and heights"
            )
        return math.asin(min(1.0, u_hi))

    def theta2(self, theta1: Any) -> np.ndarray:
        """``Theta2(theta1)`` of Eq. (3) [rad]; ``theta3 = -theta2``."""
        return -np.arcsin(self._arg2(theta1))

    def theta4(self, theta1: Any) -> np.ndarray:
        """``Theta4(theta1)`` [rad], the solution of Eq. (2) (see the module note on Eq. 3)."""
        return np.arcsin(self._arg4(theta1))

    def _x_p4(self, theta1: Any) -> np.ndarray:
        c2 = np.sqrt(np.maximum(0.0, 1.0 - self._arg2(theta1) ** 2))
        c4 = np.sqrt(np.maximum(0.0, 1.0 - self._arg4(theta1) ** 2))
        return self.l1_m * np.cos(theta1) + (self.l2_m + self.l3_m) * c2 + self.l4_m * c4

    def _dx_dtheta(self, theta1: Any) -> np.ndarray:
        s2, s4 = self._arg2(theta1), self._arg4(theta1)
        c2, c4 = np.sqrt(1.0 - s2**2), np.sqrt(1.0 - s4**2)
        dw = self.l1_m * np.cos(theta1)  # d(l1 sin th1 + yP0)/d th1
        # d cos(Theta) = -sin(Theta) dTheta, with dTheta2 = -dw/(l2 c2), dTheta4 = -l3 dw/(l2 l4 c4)
        return (
            -self.l1_m * np.sin(theta1)
            - (self.l2_m + self.l3_m) * s2 * dw / (self.l2_m * c2)
            + s4 * self.l3_m * dw / (self.l2_m * c4)
        )

    def _check_theta1(self, theta1: Any) -> np.ndarray:
        arr = as_float_array(theta1, "theta1")
        check_in_range(arr, self.theta1_expanded_rad, self.theta1_contracted_rad, "theta1", "rad")
        return arr

    def x_p4(self, theta1: Any) -> np.ndarray:
        """Eq. (4): ``x_P4`` [m] at servo angle ``theta1`` [rad] (any shape, usable range)."""
        return self._x_p4(self._check_theta1(theta1))

    def joints(self, theta1: Any) -> np.ndarray:
        """Eq. (1): the joints ``P0 .. P4`` in the mechanism plane, ``(..., 5, 2)`` [m]
        (``x``, ``y``; ``z = 0``), for ``theta1`` of shape ``(...)`` [rad]."""
        th1 = self._check_theta1(theta1)
        th2 = self.theta2(th1)
        th = np.stack([th1, th2, -th2, self.theta4(th1)], axis=-1)
        rods = np.array([self.l1_m, self.l2_m, self.l3_m, self.l4_m])
        steps = np.stack([rods * np.cos(th), rods * np.sin(th)], axis=-1)  # (..., 4, 2)
        p0 = np.zeros((*th1.shape, 1, 2))
        p0[..., 0, 1] = self.y_p0_m
        return np.concatenate([p0, p0 + np.cumsum(steps, axis=-2)], axis=-2)

    # ------------------------------------------------------------------ expansion
    def expansion(self, theta1: Any) -> np.ndarray:
        """Eq. (5): ``l = x_P4(theta1) - min x_P4`` [m], in [0, stroke_m], for ``theta1`` [rad]
        in ``[theta1_expanded_rad, theta1_contracted_rad]`` (any shape)."""
        expansion = self._x_p4(self._check_theta1(theta1)) - self.x_p4_min_m
        # The contracted angle is solved to ~1e-16 rad, so l at the ends may be off by an ulp.
        return np.clip(expansion, 0.0, self.stroke_m)

    def dl_dtheta1(self, theta1: Any) -> np.ndarray:
        """``dl/dtheta1`` [m/rad] (negative: the servo contracts the element as it turns)."""
        return self._dx_dtheta(self._check_theta1(theta1))

    def servo_angle(self, l: Any) -> np.ndarray:
        """The inverse of :meth:`expansion`: ``theta1`` [rad] for expansion ``l`` [m] in
        ``[0, stroke_m]`` (any shape). Table look-up, then Newton steps on Eq. (5)."""
        arr = as_float_array(l, "l")
        check_in_range(arr, 0.0, self.stroke_m, "l", "m")
        lo, hi = self.theta1_expanded_rad, self.theta1_contracted_rad
        # The table's l falls with theta1; np.interp wants it rising.
        theta = np.interp(arr, self._table_l[::-1], self._table_theta[::-1])
        target = arr + self.x_p4_min_m
        for _ in range(_NEWTON_ITERATIONS):
            theta = np.clip(theta - (self._x_p4(theta) - target) / self._dx_dtheta(theta), lo, hi)
        return theta

    @property
    def theta1_range_rad(self) -> tuple[float, float]:
        """The servo's usable range ``(expanded, contracted)`` [rad]."""
        return self.theta1_expanded_rad, self.theta1_contracted_rad
