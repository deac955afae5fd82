"""The bridge-building task (the paper's Section V-D, Algorithm 1) as pure batched kernels: the
building block as a floating body, the bridge's design, pickup (the docking system's capture,
reused from :mod:`.docking`), carrying, release, assembly, reward terms, termination and the
observation. The env classes (``envs/bridge.py``) only wire these to spaces and seeding. Model,
parameters and sources: ``docs/design/bridge.md``.

Geometry (pool frame, ``z`` down, ``y`` to starboard). A block is an ``L x W`` box, its body
``x`` along its length; its docking face (the ferromagnetic plate) is the long side at body
``+W/2 y``, outward normal ``n = (-sin psi_b, cos psi_b)``. The boat's interface sits on the bow
outrigger at ``a = l + L0 + interface_offset_m`` (as in :mod:`.docking`). Carried, the block is
held self-centred on the interface: centre at body ``(d, 0)``, ``d = a + W/2``, yaw
``psi + pi/2``. Slot ``k`` of the bridge has its centre ``(k + 1/2) L`` along the bridge's
heading from its origin and the block's yaw equal to that heading (a block fits either way
round: yaw errors are taken modulo ``pi``).

Observation (float32; ``BRIDGE_OBS`` lists the entries, then the last action):

=====  ======================  ================================================  ==========
idx    name                    meaning                                           unit
=====  ======================  ================================================  ==========
0-1    ``target_x, target_y``  picking: the block's face centre minus the         m
                               interface; carrying: the slot's centre minus the
                               block's; body frame (0 when the bridge is done)
2-3    ``sin/cos_yaw``         heading minus the heading the target asks for      -
                               (carrying: modulo ``pi``)
4-6    ``u, v, r``             body velocities (measured)                         m/s, rad/s
7-8    ``block_x, block_y``    the active block's centre minus the boat's, body   m
9-10   ``block_u, block_v``    the active block's velocity, boat's body frame     m/s
11-12  ``roll, pitch``         ``phi, theta`` (0 in calm water, paper fidelity)   rad
13     ``carrying``            1 while a block is on the magnet                   -
14     ``docked``              1 while the magnet holds the boat to the bridge    -
15     ``placed``              blocks placed / ``n_blocks``                       -
16     ``l``                   expansion                                          m
17     ``magnet``              1 when the magnet is on                            -
18-    ``a*``                  the action just applied (normalised, clipped)      -
=====  ======================  ================================================  ==========

Reward: the sum of ``BRIDGE_TERMS`` (each in ``info["reward_terms"]``): ``progress = w (d_prev
- d)`` with ``d`` the distance in rows 0-1 (from the true state), a potential difference (Ng et
al., 1999), 0 on the step the target changes; ``pickup = +w`` on a capture and ``-w`` when a
block is let go anywhere but in its slot (so re-picking cannot be farmed); ``placement = +w``
when a block attaches; ``placement_error = -w e`` with ``e`` its distance from its slot once
attached (its offset across the bridge: the magnets close the gap) [m]; ``effort = -w
mean(a_thrust^2)``; ``collision = -w`` per step the hull overlaps a block other than the
carried one; ``wall = -w`` when the hull (or the carried block) touches the pool wall.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np
from numba import njit

from ..dynamics.drag import load_realistic_drag
from ..dynamics.hull import HULL
from ..dynamics.mechanism import boat_length
from ..dynamics.params import PAPER_PARAMS
from ..dynamics.water import WATER_DENSITY
from .docking import ARM0, HEIGHT, capture_ok, magnet_pull

__all__ = [
    "BOAT_DRAG_COEFFICIENT",
    "BOAT_LINEAR_DAMPING_PER_AREA",
    "BRIDGE_OBS",
    "BRIDGE_TERMS",
    "BlockParams",
    "BridgeDesign",
    "BridgeWeights",
    "bridge_forces",
    "bridge_observe",
    "bridge_reset",
    "bridge_transition",
    "carried_block_drag",
    "carry_delta",
    "magnet_wrench",
    "pack",
    "thruster_power",
]

BRIDGE_OBS: tuple[str, ...] = (
    "target_x", "target_y", "sin_yaw", "cos_yaw", "u", "v", "r", "block_x", "block_y",
    "block_u", "block_v", "roll", "pitch", "carrying", "docked", "placed", "l", "magnet",
)  # fmt: skip
BRIDGE_TERMS: tuple[str, ...] = (
    "progress", "pickup", "placement", "placement_error", "effort", "collision", "wall",
)  # fmt: skip

#: Bounds of the observation entries (clipped to them): the pool's diagonal is 8.5 m; the paper
#: model's fastest steady speeds are ~1.8 m/s and ~29 rad/s.
OBS_HIGH = np.array(
    [10, 10, 1, 1, 3, 3, 30, 10, 10, 3, 3, 1.5, 1.5, 1, 1, 1, 0.5, 1], dtype=np.float32
)
OBS_LOW = -OBS_HIGH.copy()
OBS_LOW[13:] = 0.0


def _boat_reference() -> tuple[float, float]:
    """The contracted boat's linear damping per wetted area [kg/(s m^2)] (Table II's ``X_u``
    over the wetted area of ``hull.HULL`` at its draft) and the drag coefficient its identified
    quadratic drag implies on its submerged frontal area (``dynamics.drag``, 1.2 m x draft)."""
    h = HULL
    area = h.main_length_m * h.main_width_m + 4 * h.outrigger_radial_m * h.outrigger_tangential_m
    draft = h.mass_kg / (h.water_density_kg_m3 * area)
    perimeter = 2 * (h.main_length_m + h.main_width_m) + 8 * (
        h.outrigger_radial_m + h.outrigger_tangential_m
    )
    wetted = area + perimeter * draft
    xu = float(PAPER_PARAMS.hydro(0.0).Xu)
    x_uu = float(load_realistic_drag().at(0.0)[0])
    frontal = float(boat_length(0.0)) * draft
    return xu / wetted, 2.0 * x_uu / (h.water_density_kg_m3 * frontal)


#: ~18.3 kg/(s m^2) and ~1.63: the boat's identified damping, carried over to the blocks.
BOAT_LINEAR_DAMPING_PER_AREA, BOAT_DRAG_COEFFICIENT = _boat_reference()


def _check_fields(obj: object, prefix: str, positive: tuple[str, ...]) -> None:
    for f in fields(obj):  # type: ignore[arg-type]
        value = getattr(obj, f.name)
        if f.name == "n_blocks":
            continue
        try:
            x = float(value)
        except (TypeError, ValueError):
            raise ValueError(f"{prefix}.{f.name} must be a number, got {value!r}") from None
        if not math.isfinite(x):
            raise ValueError(f"{prefix}.{f.name} must be finite, got {value!r}")
        if f.name in positive and x <= 0.0:
            raise ValueError(f"{prefix}.{f.name} must be > 0, got {value!r}")
        object.__setattr__(obj, f.name, x)


@dataclass(frozen=True)
class BlockParams:
    """A building block: a passive floating box (defaults and sources in
    ``docs/design/bridge.md``).

    Attributes:
        length_m, width_m, height_m: the box, along body x (the bridge) / y / z [m].
        foam_density_kg_m3: its buoyancy material (EVA, 160 kg/m^3 like the boat: paper).
        hardware_kg: ferromagnetic plate, permanent magnets and their mounts [kg] (estimate).
        linear_damping_kg_s_m2: linear damping per wetted area (the boat's, Table II).
        drag_coefficient: of the quadratic drag on the submerged frontal areas (the boat's).
        water_density_kg_m3: the pool's fresh water.
    """

    length_m: float = 0.5
    width_m: float = 0.4
    height_m: float = 0.15
    foam_density_kg_m3: float = 160.0
    hardware_kg: float = 1.2
    linear_damping_kg_s_m2: float = BOAT_LINEAR_DAMPING_PER_AREA
    drag_coefficient: float = BOAT_DRAG_COEFFICIENT
    water_density_kg_m3: float = WATER_DENSITY

    def __post_init__(self) -> None:
        positive = ("length_m", "width_m", "height_m", "foam_density_kg_m3", "water_density_kg_m3")
        _check_fields(self, "block", positive)
        for name in ("hardware_kg", "linear_damping_kg_s_m2", "drag_coefficient"):
            if getattr(self, name) < 0.0:
                raise ValueError(f"block.{name} must be >= 0, got {getattr(self, name)!r}")
        if self.draft_m >= self.height_m:
            raise ValueError(
                f"block sinks: its draft {self.draft_m:.3f} m reaches its height "
                f"{self.height_m} m (lighter hardware_kg or a bigger box)"
            )

    @property
    def mass_kg(self) -> float:
        return self.foam_density_kg_m3 * self.length_m * self.width_m * self.height_m + (
            self.hardware_kg
        )

    @property
    def draft_m(self) -> float:
        """Wall-sided box in equilibrium: ``m / (rho L W)`` [m]."""
        return self.mass_kg / (self.water_density_kg_m3 * self.length_m * self.width_m)

    def hydro(self) -> tuple[float, float, float, float, float, float]:
        """``(m11, m22, m66, X_u, Y_v, N_r)`` of the block in its body frame, Eq. (9)'s form.

        Rigid body plus added mass; the added mass of a wall-sided section of draft ``T`` moving
        sideways is taken as ``rho pi T^2 / 2`` per unit length (a plate of depth ``T`` at the
        free surface, high-frequency limit), integrated over the side facing the motion.
        Damping: wetted area times ``linear_damping_kg_s_m2``; yaw as a surface spread like the
        bottom, ``N_r = X_u (L^2 + W^2) / 12``.
        """
        L, W, T = self.length_m, self.width_m, self.draft_m
        m = self.mass_kg
        k = self.water_density_kg_m3 * math.pi * T * T / 2.0
        xu = self.linear_damping_kg_s_m2 * (L * W + 2.0 * (L + W) * T)
        return (
            m + k * W,
            m + k * L,
            m * (L * L + W * W) / 12.0 + k * L**3 / 12.0,
            xu,
            xu,
            xu * (L * L + W * W) / 12.0,
        )

    def quadratic(self) -> tuple[float, float, float]:
        """``(X_|u|u, Y_|v|v, N_|r|r)`` [kg/m, kg/m, kg m^2]: ``rho C_D A / 2`` on the frontal
        area ``W T`` (surge) / ``L T`` (sway); yaw by strips, ``rho C_D T (L^4 + W^4) / 64``."""
        L, W, T = self.length_m, self.width_m, self.draft_m
        q = 0.5 * self.water_density_kg_m3 * self.drag_coefficient
        return q * W * T, q * L * T, q * T * (L**4 + W**4) / 32.0

    def coefficients(self) -> np.ndarray:
        """The block as the kernels' ``coef (1, 6, 1)``: constant ``m1 .. Nr``."""
        return np.array(self.hydro(), dtype=np.float64).reshape(1, 6, 1)


@dataclass(frozen=True)
class BridgeDesign:
    """The bridge, the pickup point and the start (pool frame; defaults in
    ``docs/design/bridge.md``).

    Attributes:
        n_blocks: blocks in the bridge (paper: 6), placed in slot order.
        origin_x_m, origin_y_m: the bridge's anchored end (its abutment) [m].
        heading_rad: the direction the bridge grows in [rad].
        pickup_x_m, pickup_y_m, pickup_heading_rad: where each next block appears, its yaw.
        attach_tolerance_m: largest offset of a block's centre from its slot, along the bridge
            (the gap to its neighbour) and across it, at which its permanent magnets take hold;
            they then close the gap, the offset across stays [m].
        attach_tolerance_rad: largest yaw error (modulo ``pi``) at which they take hold [rad].
        start_x_m, start_y_m, start_heading_rad: the boat's start pose.
        start_noise_m, start_noise_rad: half-widths of the uniform start noise.
    """

    n_blocks: int = 6
    origin_x_m: float = 2.0
    origin_y_m: float = -1.5
    heading_rad: float = math.pi / 2
    pickup_x_m: float = -2.0
    pickup_y_m: float = 0.0
    pickup_heading_rad: float = -math.pi / 2
    attach_tolerance_m: float = 0.04
    attach_tolerance_rad: float = math.radians(10.0)
    start_x_m: float = 0.0
    start_y_m: float = 0.0
    start_heading_rad: float = math.pi
    start_noise_m: float = 0.25
    start_noise_rad: float = 0.2

    def __post_init__(self) -> None:
        n = self.n_blocks
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
            raise ValueError(f"n_blocks must be a positive integer, got {n!r}")
        object.__setattr__(self, "n_blocks", int(n))
        _check_fields(self, "design", ("attach_tolerance_m", "attach_tolerance_rad"))
        for name in ("start_noise_m", "start_noise_rad"):
            if getattr(self, name) < 0.0:
                raise ValueError(f"design.{name} must be >= 0, got {getattr(self, name)!r}")

    def slots(self, block: BlockParams) -> np.ndarray:
        """Design poses ``(n_blocks, 3)`` ``[x, y, psi]`` of the blocks [m, m, rad]."""
        k = (np.arange(self.n_blocks) + 0.5) * block.length_m
        c, s = math.cos(self.heading_rad), math.sin(self.heading_rad)
        return np.stack(
            [self.origin_x_m + k * c, self.origin_y_m + k * s, np.full(k.shape, self.heading_rad)],
            axis=1,
        )

    def check_fits(self, block: BlockParams, pool_half_m: float) -> None:
        """A ``ValueError`` unless every slot and the pickup block lie inside the pool."""
        half = 0.5 * math.hypot(block.length_m, block.width_m)
        for k, (x, y, _) in enumerate(self.slots(block)):
            if max(abs(x), abs(y)) + half > pool_half_m:
                raise ValueError(
                    f"a bridge of n_blocks={self.n_blocks} leaves the pool at slot {k} "
                    f"({x:.2f}, {y:.2f}) m; the pool spans +-{pool_half_m} m: fewer blocks or "
                    "another design.origin_* / heading_rad"
                )
        if max(abs(self.pickup_x_m), abs(self.pickup_y_m)) + half > pool_half_m:
            raise ValueError("design.pickup_* puts the pickup block outside the pool")


@dataclass(frozen=True)
class BridgeWeights:
    """Reward weights."""

    progress: float = 10.0  # per m of distance to the current target
    pickup: float = 10.0  # per capture (and minus per block let go outside its slot)
    placement: float = 50.0  # per block attached
    placement_error: float = 250.0  # per m of the attached block's distance from its slot
    effort: float = 0.01  # per step at full thrust on every thruster
    collision: float = 0.5  # per step the hull overlaps a block
    wall: float = 20.0

    def as_array(self) -> np.ndarray:
        return np.array([getattr(self, k) for k in BRIDGE_TERMS], dtype=np.float64)


# Layout of the packed array ``D`` the kernels take (:func:`pack`).
(PICK_X, PICK_Y, PICK_PSI, TOL_POS, TOL_YAW, HALF_L, HALF_W, M11, M22, M66, XUU, YVV, NRR,
 POOL_HALF, HULL_HALF0, L0, N_BLOCKS) = range(17)  # fmt: skip


def pack(
    design: BridgeDesign,
    block: BlockParams,
    pool_half_m: float,
    hull_half0_m: float,
    thruster_offset_m: float,
) -> np.ndarray:
    """The float array ``D`` the kernels take (the docking system's is ``DockingParams.pack``)."""
    m11, m22, m66, _, _, _ = block.hydro()
    xuu, yvv, nrr = block.quadratic()
    return np.array(
        [design.pickup_x_m, design.pickup_y_m, design.pickup_heading_rad,
         design.attach_tolerance_m, design.attach_tolerance_rad, block.length_m / 2,
         block.width_m / 2, m11, m22, m66, xuu, yvv, nrr, pool_half_m, hull_half0_m,
         thruster_offset_m, design.n_blocks],
        dtype=np.float64,
    )  # fmt: skip


def carry_delta(block: BlockParams, carry_offset0_m: float, n_coef: int) -> np.ndarray:
    """What a carried block adds to the boat's Eq. (18) polynomials, ``(6, n_coef)`` (highest
    order first), with the block at body ``(d, 0)``, ``d = l + carry_offset0_m``, turned by
    ``pi/2`` (its x along the boat's y).

    The combined rigid body about the boat's centre: the block's surge/sway masses swap axes,
    yaw gains the parallel-axis terms ``m11 d^2`` and ``X_u d^2`` (polynomials in ``l``).
    The sway-yaw coupling ``m11 d`` is dropped: the model's ``M`` is diagonal (Eq. 10).
    """
    if n_coef < 3:
        raise ValueError("carry_delta needs quadratic polynomials (n_coef >= 3)")
    m11, m22, m66, xu, yv, nr = block.hydro()
    d0 = carry_offset0_m
    delta = np.zeros((6, n_coef))
    delta[0, -1], delta[1, -1] = m22, m11
    delta[2, -3:] = m11, 2.0 * m11 * d0, m66 + m11 * d0 * d0
    delta[3, -1], delta[4, -1] = yv, xu
    delta[5, -3:] = xu, 2.0 * xu * d0, nr + xu * d0 * d0
    return delta


# ---------------------------------------------------------------------------- geometry
@njit(cache=True, error_model="numpy", inline="always")
def _wrap(a):
    return math.atan2(math.sin(a), math.cos(a))


@njit(cache=True, error_model="numpy", inline="always")
def _wrap_half(a):
    """``a`` modulo ``pi`` into ``[-pi/2, pi/2]``."""
    return a - math.pi * math.floor(a / math.pi + 0.5)


@njit(cache=True, error_model="numpy", inline="always")
def _pickup(x, y, psi, u, v, r, phi, theta, l, qb, i, P, D):
    """The boat's interface w.r.t. block ``i``'s docking face: gap, lateral offset [m], yaw error
    [rad], closing speed [m/s], vertical offset [m] (the quantities of ``docking.capture_ok``),
    the arm ``a``, the roll shift ``hy``, the interface and the face centre (pool frame)."""
    pb = qb[2, i]
    nx, ny = -math.sin(pb), math.cos(pb)
    fx, fy = qb[0, i] + D[HALF_W] * nx, qb[1, i] + D[HALF_W] * ny
    c, s = math.cos(psi), math.sin(psi)
    a = l + P[ARM0]
    hy = P[HEIGHT] * math.sin(phi)
    rx, ry = c * a - s * hy, s * a + c * hy
    ix, iy = x + rx, y + ry
    dx, dy = ix - fx, iy - fy
    gap = dx * nx + dy * ny
    lat = -dx * ny + dy * nx
    e = _wrap(psi - pb + 0.5 * math.pi)  # docked: facing the face, psi = pb - pi/2
    cb, sb = math.cos(pb), math.sin(pb)
    wx, wy = D[HALF_W] * nx, D[HALF_W] * ny  # the face centre's velocity (block frame motion)
    vfx = cb * qb[3, i] - sb * qb[4, i] - qb[5, i] * wy
    vfy = sb * qb[3, i] + cb * qb[4, i] + qb[5, i] * wx
    vix, viy = c * u - s * v - r * ry, s * u + c * v + r * rx
    closing = -((vix - vfx) * nx + (viy - vfy) * ny)
    return gap, lat, e, closing, a * math.sin(theta), a, hy, ix, iy, fx, fy


@njit(cache=True, error_model="numpy", inline="always")
def _goal(x, y, psi, u, v, r, phi, theta, l, i, qb, active, carrying, k, slots, P, D):
    """The current target: ``(key, dx, dy, yaw error, distance)``, ``(dx, dy)`` pool frame.

    ``key`` names it (``2k`` pick block ``k``, ``2k + 1`` carry it, ``2 n`` done), so that the
    progress term is not paid across a change of target."""
    if not active[i]:
        return 2 * int(D[N_BLOCKS]), 0.0, 0.0, 0.0, 0.0
    if carrying[i]:
        d = l + P[ARM0] + D[HALF_W]
        dx = slots[k, 0] - (x + math.cos(psi) * d)
        dy = slots[k, 1] - (y + math.sin(psi) * d)
        e = _wrap_half(psi + 0.5 * math.pi - slots[k, 2])
        return 2 * k + 1, dx, dy, e, math.sqrt(dx * dx + dy * dy)
    g = _pickup(x, y, psi, u, v, r, phi, theta, l, qb, i, P, D)
    dx, dy = g[9] - g[7], g[10] - g[8]
    return 2 * k, dx, dy, g[2], math.sqrt(dx * dx + dy * dy)


@njit(cache=True, error_model="numpy", inline="always")
def _carry_pose(q, i, l, qb, P, D):
    """The carried block, rigid with boat ``i``: pose and velocity from the boat's."""
    d = l + P[ARM0] + D[HALF_W]
    c, s = math.cos(q[2, i]), math.sin(q[2, i])
    qb[0, i], qb[1, i] = q[0, i] + c * d, q[1, i] + s * d
    qb[2, i] = _wrap(q[2, i] + 0.5 * math.pi)
    # body frame of the block: its x is the boat's y, its y the boat's -x
    qb[3, i], qb[4, i], qb[5, i] = q[4, i] + q[5, i] * d, -q[3, i], q[5, i]


@njit(cache=True, error_model="numpy", inline="always")
def _set_coef(coef, base, delta, i, carrying):
    for a in range(coef.shape[1]):
        for k in range(coef.shape[2]):
            coef[i, a, k] = base[i, a, k] + (delta[a, k] if carrying else 0.0)


@njit(cache=True, error_model="numpy", inline="always")
def _horner(coef, i, a, l):
    acc = coef[i, a, 0]
    for k in range(1, coef.shape[2]):
        acc = acc * l + coef[i, a, k]
    return acc


@njit(cache=True, error_model="numpy", inline="always")
def _capture(q, i, l, qb, base, P, D):
    """Plastic capture: boat and block continue as one body with the generalised momentum of
    both (in the combined body's diagonal mass), the block self-centred on the interface."""
    d = l + P[ARM0] + D[HALF_W]
    m1, m2, m3 = _horner(base, i, 0, l), _horner(base, i, 1, l), _horner(base, i, 2, l)
    c, s = math.cos(q[2, i]), math.sin(q[2, i])
    cb, sb = math.cos(qb[2, i]), math.sin(qb[2, i])
    vx, vy = cb * qb[3, i] - sb * qb[4, i], sb * qb[3, i] + cb * qb[4, i]
    U, V = c * vx + s * vy, -s * vx + c * vy  # the block's velocity in the boat's frame
    q[3, i] = (m1 * q[3, i] + D[M22] * U) / (m1 + D[M22])
    q[4, i] = (m2 * q[4, i] + D[M11] * V) / (m2 + D[M11])
    h = m3 * q[5, i] + D[M66] * qb[5, i] + d * D[M11] * V
    q[5, i] = h / (m3 + D[M66] + D[M11] * d * d)
    _carry_pose(q, i, l, qb, P, D)


@njit(cache=True, error_model="numpy", inline="always")
def _keep_in_pool(qb, i, D):
    """A free block meets the pool wall inelastically (its bounding circle)."""
    lim = D[POOL_HALF] - math.sqrt(D[HALF_L] ** 2 + D[HALF_W] ** 2)
    cb, sb = math.cos(qb[2, i]), math.sin(qb[2, i])
    vx, vy = cb * qb[3, i] - sb * qb[4, i], sb * qb[3, i] + cb * qb[4, i]
    hit = False
    if abs(qb[0, i]) > lim:
        qb[0, i] = math.copysign(lim, qb[0, i])
        vx, hit = 0.0, True
    if abs(qb[1, i]) > lim:
        qb[1, i] = math.copysign(lim, qb[1, i])
        vy, hit = 0.0, True
    if hit:
        qb[3, i], qb[4, i] = cb * vx + sb * vy, -sb * vx + cb * vy


@njit(cache=True, error_model="numpy", inline="always")
def _overlaps(cx, cy, radius, bx, by, bpsi, D):
    """Whether a disc overlaps the block rectangle at ``(bx, by, bpsi)``."""
    c, s = math.cos(bpsi), math.sin(bpsi)
    ex, ey = c * (cx - bx) + s * (cy - by), -s * (cx - bx) + c * (cy - by)
    px = min(max(ex, -D[HALF_L]), D[HALF_L])
    py = min(max(ey, -D[HALF_W]), D[HALF_W])
    return (ex - px) ** 2 + (ey - py) ** 2 < radius * radius


# ---------------------------------------------------------------------------- kernels
@njit(cache=True, error_model="numpy")
def thruster_power(f, i, u, v, r, L):
    """Mechanical power of boat ``i``'s thrusters [W], ``sum |f_k u_k|`` with ``u_k`` the speed
    of thruster ``k``'s mounting point along its force (1, 3: body y at -+L; 2, 4: body x at
    +-L), ``f (4, N)`` [N], ``L = l + 0.4435`` [m]. Shared by the single and the fleet bridge."""
    return (
        abs(f[0, i] * (v - r * L)) + abs(f[1, i] * (u - r * L))
        + abs(f[2, i] * (v + r * L)) + abs(f[3, i] * (u + r * L))
    )  # fmt: skip


@njit(cache=True, error_model="numpy")
def carried_block_drag(u, v, r, l, P, D):
    """A carried block's quadratic drag, taken at its centre ``l + ARM0 + HALF_W`` ahead of the
    boat's (it rides across the bow), as body-frame forces on the boat ``(X, Y, N)`` [N, N, N m]
    from the boat's ``u, v, r``. Shared by the single and the fleet bridge."""
    d = l + P[ARM0] + D[HALF_W]
    uk, vk, rk = v + r * d, -u, r
    fxk, fyk = -D[XUU] * abs(uk) * uk, -D[YVV] * abs(vk) * vk
    return -fyk, fxk, -D[NRR] * abs(rk) * rk + d * fxk


@njit(cache=True, error_model="numpy")
def magnet_wrench(psi, gap, lat, a, hy, fx, fy, mb, xb, yb, pb, P, D, dt):
    """The magnet's pull between a boat's interface and a block's face over one step, capped at
    ``2 mu d / dt^2`` (``mu`` the reduced mass from the boat's ``m1`` ``mb`` and the block's,
    ``d`` the distance). ``gap, lat, a, hy, fx, fy``: ``_pickup``'s geometry; ``xb, yb, pb``:
    the block's pose. Returns ``(pulled, X, Y, N, Xb, Yb, Nb)``: 1.0 when there is a pull, the
    body-frame wrench on the boat and the opposite one on the block (at the face's contact
    point). Shared by the single and the fleet bridge."""
    fn, ft = magnet_pull(gap, lat, P)
    if fn == 0.0 and ft == 0.0:
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    cap = 2.0 * mb * D[M11] / (mb + D[M11]) * math.sqrt(max(gap, 0.0) ** 2 + lat * lat)
    cap /= dt * dt
    f = math.sqrt(fn * fn + ft * ft)
    if f > cap:
        fn, ft = fn * cap / f, ft * cap / f
    nx, ny = -math.sin(pb), math.cos(pb)
    Fx, Fy = fn * nx - ft * ny, fn * ny + ft * nx  # on the interface, pool frame
    c, s = math.cos(psi), math.sin(psi)
    X, Y = c * Fx + s * Fy, -s * Fx + c * Fy
    cx, cy = fx - lat * ny - xb, fy + lat * nx - yb  # where it acts on the face
    cb, sb = math.cos(pb), math.sin(pb)
    Xb, Yb = -(cb * Fx + sb * Fy), -(-sb * Fx + cb * Fy)
    return 1.0, X, Y, a * Y - hy * X, Xb, Yb, -(cx * Fy - cy * Fx)


@njit(cache=True, error_model="numpy")
def bridge_forces(
    q, l, attitude, action, mag_col, qb, active, carrying, held, base, P, D, dt, tau, tau_b,
    closing0,
):  # fmt: skip
    """Body-frame forces over the coming step, from the state before it: on the boats ``tau
    (3, N)`` and on the active blocks ``tau_b (3, N)`` [N, N, N m]; and the interface's closing
    speed on the block's face before the step, ``closing0 (N,)`` [m/s] (what the damper has to
    absorb, as in ``docking.docking_transition``).

    Picking, with the magnet on: its pull (``docking.magnet_pull``) on the boat's interface
    and the opposite force on the block's face, at most ``2 mu d / dt^2`` (``mu`` the reduced
    mass, ``d`` the distance): held over the step, a stronger pull would carry the faces
    through each other, as no contact force stops them. Carrying: the block's quadratic drag,
    taken at its centre (its linear damping and inertia are in the boat's coefficients).
    Returns the number of boats with a non-zero force."""
    forced = 0
    for i in range(q.shape[1]):
        tau[0, i] = tau[1, i] = tau[2, i] = 0.0
        tau_b[0, i] = tau_b[1, i] = tau_b[2, i] = 0.0
        closing0[i] = 0.0
        if carrying[i]:
            tau[0, i], tau[1, i], tau[2, i] = carried_block_drag(
                q[3, i], q[4, i], q[5, i], l[i], P, D
            )
            forced += 1
            continue
        if not active[i]:
            continue
        psi = q[2, i]
        g = _pickup(
            q[0, i], q[1, i], psi, q[3, i], q[4, i], q[5, i], attitude[i, 0], attitude[i, 1],
            l[i], qb, i, P, D,
        )  # fmt: skip
        gap, lat, e, a, hy, fx, fy = g[0], g[1], g[2], g[5], g[6], g[9], g[10]
        closing0[i] = g[3]
        if held[i] or not action[i, mag_col] > 0.0 or math.cos(e) <= 0.0:
            continue
        w = magnet_wrench(
            psi, gap, lat, a, hy, fx, fy, _horner(base, i, 0, l[i]), qb[0, i], qb[1, i],
            qb[2, i], P, D, dt,
        )  # fmt: skip
        if w[0] == 0.0:
            continue
        tau[0, i], tau[1, i], tau[2, i] = w[1], w[2], w[3]
        tau_b[0, i], tau_b[1, i], tau_b[2, i] = w[4], w[5], w[6]
        forced += 1
    return forced


@njit(cache=True, error_model="numpy")
def bridge_reset(
    idx, q, l, attitude, qb, active, carrying, held, n_placed, placed, place_err, coef, base,
    slots, P, D, energy, d_last, key_last, terms, reward, terminated, success,
):  # fmt: skip
    """Task state of the envs ``idx`` after their boats were put at their start: the first
    block at the pickup point, at rest; nothing placed; the boats' own coefficients."""
    for i in idx:
        qb[0, i], qb[1, i], qb[2, i] = D[PICK_X], D[PICK_Y], D[PICK_PSI]
        qb[3, i] = qb[4, i] = qb[5, i] = 0.0
        active[i], carrying[i], held[i] = True, False, False
        n_placed[i] = 0
        placed[i, :, :] = 0.0
        place_err[i, :] = 0.0
        coef[i, :, :] = base[i, :, :]
        energy[i], reward[i], terminated[i], success[i] = 0.0, 0.0, False, False
        terms[i, :] = 0.0
        key, _, _, _, dist = _goal(
            q[0, i], q[1, i], q[2, i], q[3, i], q[4, i], q[5, i], attitude[i, 0],
            attitude[i, 1], l[i], i, qb, active, carrying, 0, slots, P, D,
        )  # fmt: skip
        key_last[i], d_last[i] = key, dist


@njit(cache=True, error_model="numpy")
def bridge_transition(
    q, l, attitude, f, action, closing0, n_thrust, mag_col, qb, active, carrying, held, hold,
    n_placed,
    placed, place_err, slots, coef, base, delta, P, D, weights, dt, energy, d_last, key_last,
    terms, reward, terminated, success,
):  # fmt: skip
    """Hold, carry, release, capture, attachment, energy, reward terms and termination of ``N``
    envs after the boats (``q``) and the blocks (``qb``) were stepped.

    The magnet command of the step (``action[:, mag_col] > 0``) captures or lets go at its end;
    a capture needs the docking system's envelope at the end of the step and a slow approach
    (``closing0``, from :func:`bridge_forces`) at its start (``docking.capture_ok``).
    ``q`` and ``qb`` are modified in place (a hold, a capture, a carried block). Returns bit
    flags: 1 if some boat's state was changed here, 2 if some boat's coefficients were."""
    flags = 0
    nb = int(D[N_BLOCKS])
    for i in range(q.shape[1]):
        magnet_on = action[i, mag_col] > 0.0
        pick = place = perr = 0.0
        if held[i]:  # docked to the bridge: thrusters (< 40 N) stay far below the 340 N hold
            q[0, i], q[1, i], q[2, i] = hold[0, i], hold[1, i], hold[2, i]
            q[3, i] = q[4, i] = q[5, i] = 0.0
            flags |= 1
            held[i] = magnet_on
        if carrying[i]:
            _carry_pose(q, i, l[i], qb, P, D)
            if not magnet_on:  # let go: the block floats on with its velocity
                carrying[i] = False
                _set_coef(coef, base, delta, i, False)
                flags |= 2
                pick = -weights[1]
        elif active[i] and magnet_on and not held[i]:
            g = _pickup(
                q[0, i], q[1, i], q[2, i], q[3, i], q[4, i], q[5, i], attitude[i, 0],
                attitude[i, 1], l[i], qb, i, P, D,
            )  # fmt: skip
            if capture_ok(True, g[0], g[1], math.cos(g[2]), closing0[i], g[4], P):
                _capture(q, i, l[i], qb, base, P, D)
                carrying[i] = True
                _set_coef(coef, base, delta, i, True)
                flags |= 3
                pick = weights[1]
        if active[i] and not carrying[i]:
            _keep_in_pool(qb, i, D)
        if active[i]:  # the permanent magnets take hold only at the slot, within tolerance
            k = n_placed[i]
            ex, ey = qb[0, i] - slots[k, 0], qb[1, i] - slots[k, 1]
            c, s = math.cos(slots[k, 2]), math.sin(slots[k, 2])
            along, across = c * ex + s * ey, -s * ex + c * ey
            yaw_err = _wrap_half(qb[2, i] - slots[k, 2])
            if max(abs(along), abs(across)) <= D[TOL_POS] and abs(yaw_err) <= D[TOL_YAW]:
                # they pull the end faces together: the offset across the bridge and the yaw
                # error stay, the gap along it closes
                qb[0, i], qb[1, i] = qb[0, i] - along * c, qb[1, i] - along * s
                placed[i, k, 0], placed[i, k, 1], placed[i, k, 2] = qb[0, i], qb[1, i], qb[2, i]
                dist = abs(across)
                place_err[i, k] = dist
                n_placed[i] = k + 1
                place, perr = weights[2], -weights[3] * dist
                if pick < 0.0:  # let go into its slot: no drop
                    pick = 0.0
                if carrying[i]:  # the boat stays docked to the block, now part of the bridge
                    carrying[i], held[i] = False, True
                    _set_coef(coef, base, delta, i, False)
                    hold[0, i], hold[1, i], hold[2, i] = q[0, i], q[1, i], q[2, i]
                    q[3, i] = q[4, i] = q[5, i] = 0.0
                    flags |= 3
                if k + 1 < nb:  # the next block appears at the pickup point
                    qb[0, i], qb[1, i], qb[2, i] = D[PICK_X], D[PICK_Y], D[PICK_PSI]
                    qb[3, i] = qb[4, i] = qb[5, i] = 0.0
                else:
                    active[i] = False
        u, v, r = q[3, i], q[4, i], q[5, i]
        energy[i] += dt * thruster_power(f, i, u, v, r, l[i] + D[L0])
        key, _, _, _, dist = _goal(
            q[0, i], q[1, i], q[2, i], u, v, r, attitude[i, 0], attitude[i, 1], l[i], i, qb,
            active, carrying, n_placed[i], slots, P, D,
        )  # fmt: skip
        progress = weights[0] * (d_last[i] - dist) if key == key_last[i] else 0.0
        key_last[i], d_last[i] = key, dist
        effort = 0.0
        for a in range(n_thrust):
            effort += action[i, a] * action[i, a]
        radius = D[HULL_HALF0] + l[i]
        hit = False
        for j in range(n_placed[i]):
            hit = hit or _overlaps(q[0, i], q[1, i], radius, placed[i, j, 0], placed[i, j, 1],
                                   placed[i, j, 2], D)  # fmt: skip
        if active[i] and not carrying[i]:
            hit = hit or _overlaps(q[0, i], q[1, i], radius, qb[0, i], qb[1, i], qb[2, i], D)
        reach = D[POOL_HALF] - radius
        wall = abs(q[0, i]) > reach or abs(q[1, i]) > reach
        if carrying[i]:
            lim = D[POOL_HALF] - math.sqrt(D[HALF_L] ** 2 + D[HALF_W] ** 2)
            wall = wall or abs(qb[0, i]) > lim or abs(qb[1, i]) > lim
        terms[i, 0] = progress
        terms[i, 1] = pick
        terms[i, 2] = place
        terms[i, 3] = perr
        terms[i, 4] = -weights[4] * effort / n_thrust
        terms[i, 5] = -weights[5] if hit else 0.0
        terms[i, 6] = -weights[6] if wall else 0.0
        total = 0.0
        for k in range(7):
            total += terms[i, k]
        reward[i] = total
        success[i] = n_placed[i] == nb
        terminated[i] = success[i] or wall
    return flags


@njit(cache=True, error_model="numpy")
def bridge_observe(
    meas, l, attitude, action, mag_col, qb, active, carrying, held, n_placed, slots, P, D,
    obs_low, obs_high, obs,
):  # fmt: skip
    """Observation ``obs (N, O)`` from the measured boat state ``meas (6, N)`` and the blocks'
    true states (the pool's motion capture tracks them too)."""
    n_obs = len(obs_low)
    for i in range(meas.shape[1]):
        x, y, psi = meas[0, i], meas[1, i], meas[2, i]
        phi, theta = attitude[i, 0], attitude[i, 1]
        _, dx, dy, e, _ = _goal(
            x, y, psi, meas[3, i], meas[4, i], meas[5, i], phi, theta, l[i], i, qb, active,
            carrying, n_placed[i], slots, P, D,
        )  # fmt: skip
        c, s = math.cos(psi), math.sin(psi)
        obs[i, 0], obs[i, 1] = c * dx + s * dy, -s * dx + c * dy
        obs[i, 2], obs[i, 3] = math.sin(e), math.cos(e)
        obs[i, 4], obs[i, 5], obs[i, 6] = meas[3, i], meas[4, i], meas[5, i]
        bx = by = bu = bv = 0.0
        if active[i]:
            bx, by = qb[0, i] - x, qb[1, i] - y
            cb, sb = math.cos(qb[2, i]), math.sin(qb[2, i])
            bu, bv = cb * qb[3, i] - sb * qb[4, i], sb * qb[3, i] + cb * qb[4, i]
        obs[i, 7], obs[i, 8] = c * bx + s * by, -s * bx + c * by
        obs[i, 9], obs[i, 10] = c * bu + s * bv, -s * bu + c * bv
        obs[i, 11], obs[i, 12] = phi, theta
        obs[i, 13] = 1.0 if carrying[i] else 0.0
        obs[i, 14] = 1.0 if held[i] else 0.0
        obs[i, 15] = n_placed[i] / D[N_BLOCKS]
        obs[i, 16] = l[i]
        obs[i, 17] = 1.0 if action[i, mag_col] > 0.0 else 0.0
        for j in range(n_obs):  # documented: the observation is clipped to its bounds
            obs[i, j] = min(max(obs[i, j], obs_low[j]), obs_high[j])
        for a in range(action.shape[1]):
            obs[i, n_obs + a] = action[i, a]
