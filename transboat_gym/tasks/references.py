"""Time-parameterised references for trajectory tracking (the paper's Section IV-B).

The paper tracks a circle, a square and an hourglass (two triangles touching at a vertex) in a
6 m x 6 m pool. Their sizes and speed are not printed; the defaults here fit them in the pool with
a 1.5 m margin (a 3 m square, a 1.5 m radius circle, an hourglass 3 m wide and 3 m tall) and run
them at 0.15 m/s, a quarter of the contracted boat's top speed (Table I), so that both forms can
follow them with thrust to spare. Everything is a parameter.

A reference is a closed or open curve ``p(s)`` traversed at constant speed, ``s = speed * t``,
with a constant heading (the boat is omnidirectional; the paper's NMPC regulates the heading
to its target while translating). ``state(t)`` gives the full reference state
``[x, y, psi, u, v, r]`` with the velocity expressed in the body frame at the reference heading,
which is what the NMPC's ``q_0`` target takes.

Pool frame: origin at the pool's centre, ``x`` and ``y`` in metres, ``[-3, 3]`` each.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..validation import as_float_array, check_finite

__all__ = [
    "POOL_HALF_SIZE_M",
    "REFERENCE_NAMES",
    "Reference",
    "circle",
    "hourglass",
    "make_reference",
    "random_smooth",
    "square",
    "waypoints",
]

POOL_HALF_SIZE_M = 3.0
REFERENCE_NAMES = ("circle", "square", "hourglass", "random")
DEFAULT_SPEED_MPS = 0.15


@dataclass(frozen=True, eq=False)
class Reference:
    """A polyline ``points (K, 2)`` [m] traversed at ``speed_mps`` with heading ``heading_rad``.

    ``closed`` joins the last point to the first and repeats the lap; an open path holds its end
    point once reached. A circle is a dense polyline (its chord error at the default 720 points
    and 1.5 m radius is 14 um), which keeps one evaluation path for every shape.
    """

    points: np.ndarray
    speed_mps: float = DEFAULT_SPEED_MPS
    heading_rad: float = 0.0
    closed: bool = True
    name: str = "waypoints"

    def __post_init__(self) -> None:
        pts = as_float_array(self.points, "points")
        if pts.ndim != 2 or pts.shape[1] != 2 or pts.shape[0] < 2:
            raise ValueError(f"points must have shape (K >= 2, 2) in m, got {pts.shape}")
        check_finite(pts, "points")
        seg = np.diff(np.vstack([pts, pts[:1]]) if self.closed else pts, axis=0)
        lengths = np.hypot(seg[:, 0], seg[:, 1])
        if (lengths <= 0).any():
            raise ValueError("points must not repeat consecutively (zero-length segment)")
        if not (np.isfinite(self.speed_mps) and self.speed_mps > 0):
            raise ValueError(f"speed_mps must be > 0 m/s, got {self.speed_mps}")
        if not np.isfinite(self.heading_rad):
            raise ValueError(f"heading_rad must be finite, got {self.heading_rad}")
        pts = pts.copy()
        pts.setflags(write=False)
        object.__setattr__(self, "points", pts)
        object.__setattr__(self, "_seg", seg)
        object.__setattr__(self, "_cum", np.concatenate([[0.0], np.cumsum(lengths)]))

    @property
    def length_m(self) -> float:
        """Length of one lap (closed) or of the path (open) [m]."""
        return float(self._cum[-1])

    @property
    def period_s(self) -> float:
        """Time for one lap or for the whole open path [s]."""
        return self.length_m / self.speed_mps

    def _locate(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        s = np.asarray(t, dtype=np.float64) * self.speed_mps
        if self.closed:
            s = np.mod(s, self.length_m)
        moving = (s < self.length_m) | self.closed
        s = np.clip(s, 0.0, self.length_m)
        i = np.clip(np.searchsorted(self._cum, s, side="right") - 1, 0, len(self._seg) - 1)
        frac = (s - self._cum[i]) / (self._cum[i + 1] - self._cum[i])
        return i, frac, moving

    def position(self, t: Any) -> np.ndarray:
        """Reference position at time ``t`` [s] (scalar or array), shape ``t.shape + (2,)`` [m]."""
        i, frac, _ = self._locate(t)
        return self.points[i] + frac[..., None] * self._seg[i]

    def velocity(self, t: Any) -> np.ndarray:
        """Reference velocity in the pool frame, ``t.shape + (2,)`` [m/s] (0 after an open end)."""
        i, _, moving = self._locate(t)
        direction = self._seg[i] / np.hypot(self._seg[i, 0], self._seg[i, 1])[..., None]
        return direction * (self.speed_mps * moving)[..., None]

    def state(self, t: Any) -> np.ndarray:
        """Full reference state ``t.shape + (6,)`` = ``[x, y, psi, u, v, r]``.

        ``u, v`` are the reference velocity in the body frame at the reference heading; ``r = 0``.
        """
        p = self.position(t)
        vw = self.velocity(t)
        c, s = np.cos(self.heading_rad), np.sin(self.heading_rad)
        out = np.zeros((*p.shape[:-1], 6))
        out[..., :2] = p
        out[..., 2] = self.heading_rad
        out[..., 3] = c * vw[..., 0] + s * vw[..., 1]
        out[..., 4] = -s * vw[..., 0] + c * vw[..., 1]
        return out

    def sample(self, dt: float, n: int) -> np.ndarray:
        """States at ``t = 0, dt, ..., (n-1) dt``, shape ``(n, 6)``: a table an env can index."""
        return self.state(np.arange(int(n)) * float(dt))


def circle(
    radius_m: float = 1.5, center: tuple[float, float] = (0.0, 0.0), n_points: int = 720, **kw: Any
) -> Reference:
    """The paper's circular trajectory, counter-clockwise from its eastmost point."""
    if not radius_m > 0:
        raise ValueError(f"radius_m must be > 0 m, got {radius_m}")
    a = np.linspace(0.0, 2 * np.pi, int(n_points), endpoint=False)
    pts = np.c_[center[0] + radius_m * np.cos(a), center[1] + radius_m * np.sin(a)]
    return Reference(pts, name="circle", **kw)


def square(side_m: float = 3.0, center: tuple[float, float] = (0.0, 0.0), **kw: Any) -> Reference:
    """The paper's square trajectory, counter-clockwise from its south-west corner."""
    if not side_m > 0:
        raise ValueError(f"side_m must be > 0 m, got {side_m}")
    h = side_m / 2
    pts = np.array([[-h, -h], [h, -h], [h, h], [-h, h]]) + np.asarray(center)
    return Reference(pts, name="square", **kw)


def hourglass(
    width_m: float = 3.0, height_m: float = 3.0, center: tuple[float, float] = (0.0, 0.0), **kw: Any
) -> Reference:
    """Two triangles touching at a vertex (the paper's hourglass), as one closed path.

    The path runs bottom-left -> bottom-right -> centre -> top-left -> top-right -> centre ->
    back to the start, so the two triangles share the centre vertex.
    """
    if not (width_m > 0 and height_m > 0):
        raise ValueError(f"width_m and height_m must be > 0 m, got {width_m}, {height_m}")
    w, h = width_m / 2, height_m / 2
    pts = np.array([[-w, -h], [w, -h], [0.0, 0.0], [-w, h], [w, h], [0.0, 0.0]]) + np.asarray(
        center
    )
    return Reference(pts, name="hourglass", **kw)


def waypoints(points: Any, closed: bool = False, **kw: Any) -> Reference:
    """A user path through ``points (K, 2)`` [m], open by default."""
    return Reference(as_float_array(points, "points"), closed=closed, name="waypoints", **kw)


def random_smooth(
    rng: np.random.Generator,
    n_harmonics: int = 3,
    max_radius_m: float = 2.0,
    n_points: int = 400,
    **kw: Any,
) -> Reference:
    """A random smooth closed path for training: a star-shaped curve ``r(a) = r0 + sum_k ...``.

    The radius is a random Fourier series in the polar angle with amplitudes that fall as
    ``1/k^2`` (so curvature stays bounded), scaled to stay within ``[0.4, max_radius_m]`` so the
    path lies
    inside the pool with a 1 m margin at the default; its start angle and direction are random.
    """
    if not isinstance(rng, np.random.Generator):
        raise ValueError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
    a = np.linspace(0.0, 2 * np.pi, int(n_points), endpoint=False)
    r0 = rng.uniform(0.6 * max_radius_m, 0.8 * max_radius_m)
    dev = np.zeros_like(a)
    for k in range(1, int(n_harmonics) + 1):
        amp = rng.uniform(0.0, 0.35 * max_radius_m) / k**2
        dev += amp * np.cos(k * a + rng.uniform(0, 2 * np.pi))
    # shrink the wiggle (never clip it, which would put corners in the path) to fit the bounds
    room = min((max_radius_m - r0) / max(dev.max(), 1e-12), (r0 - 0.4) / max(-dev.min(), 1e-12))
    radius = r0 + min(1.0, room) * dev
    a = a + rng.uniform(0, 2 * np.pi)
    sign = rng.choice([-1.0, 1.0])
    pts = np.c_[radius * np.cos(sign * a), radius * np.sin(sign * a)]
    return Reference(pts, name="random", **kw)


def make_reference(spec: Any, rng: np.random.Generator | None = None, **kw: Any) -> Reference:
    """Resolve the ``trajectory=`` option: a name in ``REFERENCE_NAMES``, a ``Reference``,
    or a waypoint array ``(K, 2)``."""
    if isinstance(spec, Reference):
        return spec
    if isinstance(spec, str):
        builders = {"circle": circle, "square": square, "hourglass": hourglass}
        if spec in builders:
            return builders[spec](**kw)
        if spec == "random":
            if rng is None:
                raise ValueError("trajectory='random' needs an rng (numpy.random.Generator)")
            return random_smooth(rng, **kw)
        raise ValueError(
            f"unknown trajectory {spec!r}; valid ones are: {', '.join(REFERENCE_NAMES)} "
            "or a (K, 2) waypoint array"
        )
    return waypoints(spec, **kw)
