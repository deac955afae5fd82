"""The docking task as batched numba kernels (each writes only the arrays its docstring names):
the dock's geometry (R1, R2), the magnet's pull, the damper's capture envelope, contact, reward
terms, termination and the observation. The env classes (``envs/docking.py``) only wire these to
spaces and seeding. Modelling choices and their sources: ``docs/design/docking.md``.

Geometry (pool frame, ``z`` down, ``y`` to starboard). The dock's face sits at ``dock_x_m,
dock_y_m`` with outward normal ``n`` at angle ``dock_heading_rad`` and tangent ``t = (-n_y,
n_x)``. The boat's interface (its switchable magnet) is on the bow outrigger, at body
``(a, h sin phi)`` with the arm ``a = L + interface_offset_m``, ``L = l + 0.4435`` (Eq. 6), so it
moves with the expansion; roll ``phi`` shifts it sideways by ``h = interface_height_m``, pitch
``theta`` lifts it by ``a sin theta``. Docked pose ``R2``: heading ``dock_heading + pi``, centre
``face + a n``; ``R1`` lies ``prep_distance_m`` (0.4 m, the paper) further out along ``n``.

Observation (float32; ``DOCKING_OBS`` lists the entries, then the last action):

=====  ======================  ================================================  ==========
idx    name                    meaning                                           unit
=====  ======================  ================================================  ==========
0-1    ``target_x, target_y``  R1 (phase 0) or R2 (phases 1-2) minus the          m
                               boat's position, body frame
2      ``gap``                 interface to the dock face along ``n``             m
3      ``lateral``             interface to the face centre along ``t``           m
4-5    ``sin/cos_yaw``         yaw of the boat relative to the docked heading     -
6      ``closing``             interface speed toward the face                    m/s
7-9    ``u, v, r``             body velocities (measured)                         m/s, rad/s
10-11  ``roll, pitch``         ``phi, theta`` (0 in calm water, paper fidelity)   rad
12     ``l``                   expansion                                          m
13     ``magnet``              1 when the magnet is on                            -
14-16  ``phase0..2``           one-hot: to R1, to R2, docked                      -
17-    ``a*``                  the action just applied (normalised, clipped)      -
=====  ======================  ================================================  ==========

Reward: the sum of ``DOCKING_TERMS`` (each in ``info["reward_terms"]``). ``progress`` and
``alignment`` are differences of a potential (Ng et al., 1999), so they cannot be farmed and do
not reward ending the episode early: ``progress = w (d_prev - d)`` with the distance to go
``d = |p - R1| + 0.4`` in phase 0 and ``|p - R2|`` after (it never rises when R1 is reached,
by the triangle inequality), ``alignment = w ((1 - cos e)_prev - (1 - cos e))`` for the yaw error
``e``; ``effort = -w mean(a_thrust^2)``; ``time = -w`` per step; ``bounce = -w`` per new contact
outside the envelope; ``wall = -w`` when the hull touches the pool wall; ``success = +w`` on
capture.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np
from numba import njit

__all__ = [
    "ALIGNMENT",
    "BOUNCE",
    "DOCKING_OBS",
    "DOCKING_STATE",
    "DOCKING_TERMS",
    "EFFORT",
    "PROGRESS",
    "SUCCESS",
    "TIME",
    "WALL",
    "DockingParams",
    "DockingWeights",
    "capture_ok",
    "docking_observe",
    "docking_reset",
    "docking_transition",
    "magnet_pull",
    "magnet_wrench",
    "sample_start",
    "waypoints",
]

DOCKING_OBS: tuple[str, ...] = (
    "target_x", "target_y", "gap", "lateral", "sin_yaw", "cos_yaw", "closing", "u", "v", "r",
    "roll", "pitch", "l", "magnet", "phase0", "phase1", "phase2",
)  # fmt: skip
DOCKING_TERMS: tuple[str, ...] = (
    "progress", "alignment", "effort", "time", "bounce", "wall", "success",
)  # fmt: skip
#: Indices of the reward terms in ``terms (N, 7)`` and of their weights in
#: ``DockingWeights.as_array()``, in ``DOCKING_TERMS``' order.
PROGRESS, ALIGNMENT, EFFORT, TIME, BOUNCE, WALL, SUCCESS = range(len(DOCKING_TERMS))

#: Bounds of the observation entries (clipped to them): the pool's diagonal is 8.5 m; the paper
#: model's fastest steady speeds are ~1.8 m/s and ~29 rad/s.
OBS_HIGH = np.array(
    [10, 10, 10, 10, 1, 1, 3, 3, 3, 30, 1.5, 1.5, 0.5, 1, 1, 1, 1], dtype=np.float32
)
OBS_LOW = -OBS_HIGH.copy()
OBS_LOW[12:] = 0.0

#: Per-env task state, one record per env (``np.zeros(N, dtype=DOCKING_STATE)``; the env core
#: holds one such array and reads its fields as views, ``state["docked"]``): ``docked`` the
#: damper captured the boat; ``touching`` the hull touches the dock; ``phase`` 0 to R1, 1 to
#: R2, 2 docked; ``retries`` contacts begun; ``hold (3,)`` the docked pose ``[x, y, psi]`` [m,
#: m, rad]; ``potential (2,)`` the reward's last distance to go [m] and ``1 - cos`` of the yaw
#: error.
DOCKING_STATE = np.dtype(
    [
        ("docked", np.bool_),
        ("touching", np.bool_),
        ("phase", np.int64),
        ("retries", np.int64),
        ("hold", np.float64, (3,)),
        ("potential", np.float64, (2,)),
    ],
    align=True,
)

# Layout of the packed parameter array the kernels take (DockingParams.pack).
(DOCK_X, DOCK_Y, DOCK_PSI, NX, NY, ARM0, HEIGHT, TIP0, PREP, CAP_GAP, CAP_LAT, COS_CAP_YAW,
 FACE, CAP_SPEED, F_LONG, F_LAT, RANGE, G0, PULL_CAP, RESTITUTION, CONTACT_W, R1_RADIUS,
 COS_R1_YAW) = range(23)  # fmt: skip
_N_PACKED = 23


@dataclass(frozen=True)
class DockingParams:
    """The dock, the docking system and the task's geometry (defaults and sources in
    ``docs/design/docking.md``; the paper's numbers are marked "paper").

    Attributes:
        dock_x_m, dock_y_m: centre of the dock's face, pool frame [m].
        dock_heading_rad: direction of the face's outward normal (toward the pool) [rad].
        interface_offset_m: the magnet face's distance ahead of the thruster at ``L`` [m].
        interface_height_m: height of the magnet above the roll axis [m] (roll shifts it
            sideways by ``h sin phi``).
        prep_distance_m: R1's distance from R2 along the normal (paper: 0.4 m).
        capture_gap_m: longitudinal travel of the damper (paper: 4 cm).
        capture_lateral_m: lateral travel of the damper (paper: 2.5 cm).
        capture_yaw_rad: half the damper's twist (paper: about 90 deg in all -> 45 deg).
        face_half_height_m: vertical misalignment the magnet faces tolerate [m].
        capture_speed_mps: the fastest closing speed the damper absorbs [m/s].
        dock_magnet: the dock's magnet is on too (paper: 570 N / 150 N instead of 340 N / 67 N).
        attraction_range_m: distance from the face centre within which the magnet pulls [m].
        attraction_length_m: ``g0`` of the pull ``F_hold / (1 + (d / g0)^2)`` [m].
        pull_cap_n: the most the pull applies over a control step [N] (the last centimetre's
            snap is the capture event, not integrated; see the design notes).
        restitution: fraction of the normal speed kept by a bounce, in [0, 1].
        contact_half_width_m: half the lateral overlap of an outrigger and the dock's housing [m].
        r1_radius_m, r1_yaw_rad: how close to R1 (position, yaw) counts as reaching it.
        start_margin_m: the start's clearance from the pool wall [m].
        start_min_distance_m: the start's least distance from R1 [m].
        start_heading_range_rad: the start heading is the docked one +- this (pi: any).
    """

    dock_x_m: float = 2.6
    dock_y_m: float = 0.0
    dock_heading_rad: float = math.pi
    interface_offset_m: float = 0.22
    interface_height_m: float = 0.1
    prep_distance_m: float = 0.4
    capture_gap_m: float = 0.04
    capture_lateral_m: float = 0.025
    capture_yaw_rad: float = math.pi / 4
    face_half_height_m: float = 0.025
    capture_speed_mps: float = 0.15
    dock_magnet: bool = False
    attraction_range_m: float = 0.06
    attraction_length_m: float = 0.005
    pull_cap_n: float = 20.0
    restitution: float = 0.3
    contact_half_width_m: float = 0.2
    r1_radius_m: float = 0.1
    r1_yaw_rad: float = 0.35
    start_margin_m: float = 0.2
    start_min_distance_m: float = 1.0
    start_heading_range_rad: float = math.pi

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name == "dock_magnet":
                if not isinstance(value, (bool, np.bool_)):
                    raise ValueError(f"docking.dock_magnet must be a bool, got {value!r}")
                continue
            try:
                x = float(value)
            except (TypeError, ValueError):
                raise ValueError(f"docking.{f.name} must be a number, got {value!r}") from None
            lo = -math.inf if f.name in ("dock_x_m", "dock_y_m", "dock_heading_rad") else 0.0
            if not (math.isfinite(x) and x >= lo):
                raise ValueError(f"docking.{f.name} must be finite and >= {lo}, got {value!r}")
            object.__setattr__(self, f.name, x)
        if self.restitution > 1.0:
            raise ValueError(f"docking.restitution must lie in [0, 1], got {self.restitution}")
        if self.attraction_length_m <= 0.0:
            raise ValueError("docking.attraction_length_m must be > 0")

    @property
    def hold_force_n(self) -> tuple[float, float]:
        """Holding strength (longitudinal, lateral) [N]: one magnet on a ferromagnetic face
        (340, 67) or both magnets on (570, 150), as measured in the paper."""
        return (570.0, 150.0) if self.dock_magnet else (340.0, 67.0)

    def pack(self, thruster_offset_m: float, tip_offset_m: float) -> np.ndarray:
        """The float array the kernels take; ``thruster_offset_m`` is ``L0`` of ``L = l + L0``,
        ``tip_offset_m`` how far an outrigger's tip lies beyond its thruster [m]."""
        p = np.zeros(_N_PACKED)
        p[DOCK_X], p[DOCK_Y], p[DOCK_PSI] = self.dock_x_m, self.dock_y_m, self.dock_heading_rad
        p[NX], p[NY] = math.cos(self.dock_heading_rad), math.sin(self.dock_heading_rad)
        p[ARM0] = thruster_offset_m + self.interface_offset_m
        p[HEIGHT], p[PREP] = self.interface_height_m, self.prep_distance_m
        p[TIP0] = thruster_offset_m + tip_offset_m
        p[CAP_GAP], p[CAP_LAT] = self.capture_gap_m, self.capture_lateral_m
        # |e| <= limit as cos e >= cos(limit): no atan2 on the hot path (limits in [0, pi])
        p[COS_CAP_YAW] = math.cos(min(self.capture_yaw_rad, math.pi))
        p[FACE], p[CAP_SPEED] = self.face_half_height_m, self.capture_speed_mps
        p[F_LONG], p[F_LAT] = self.hold_force_n
        p[RANGE], p[G0] = self.attraction_range_m, self.attraction_length_m
        p[PULL_CAP] = self.pull_cap_n
        p[RESTITUTION], p[CONTACT_W] = self.restitution, self.contact_half_width_m
        p[R1_RADIUS], p[COS_R1_YAW] = self.r1_radius_m, math.cos(min(self.r1_yaw_rad, math.pi))
        return p


@dataclass(frozen=True)
class DockingWeights:
    """Reward weights."""

    progress: float = 10.0  # per m of distance to go
    alignment: float = 2.0  # per unit of (1 - cos yaw error)
    effort: float = 0.01  # per step at full thrust on every thruster
    time: float = 0.01  # per step (30 over the default 3000 steps)
    bounce: float = 1.0  # per contact outside the capture envelope
    wall: float = 20.0
    success: float = 50.0

    def as_array(self) -> np.ndarray:
        return np.array([getattr(self, k) for k in DOCKING_TERMS])


def waypoints(l: float, params: DockingParams, thruster_offset_m: float) -> np.ndarray:
    """R1 and R2 ``(2, 3)`` ``[x, y, psi]`` [m, m, rad] for expansion ``l`` [m]."""
    p = params.pack(thruster_offset_m, 0.0)
    out = np.zeros((2, 3))
    for k in range(2):
        out[k, 0], out[k, 1], out[k, 2] = _target(l, k, p)
    return out


def sample_start(
    rng: np.random.Generator,
    l: float,
    params: DockingParams,
    thruster_offset_m: float,
    pool_half_m: float,
    hull_half_m: float,
) -> np.ndarray:
    """R0 ``[x, y, psi]``: uniform over the pool where the hull (half-size ``hull_half_m + l``)
    clears the wall by ``start_margin_m``, at least ``start_min_distance_m`` from R1 and farther
    from the dock's face than R1 (rejection sampling); the heading uniform within
    ``start_heading_range_rad`` of the docked one. Two draws per try, then one."""
    r1 = waypoints(l, params, thruster_offset_m)[0]
    n = np.array([math.cos(params.dock_heading_rad), math.sin(params.dock_heading_rad)])
    face = np.array([params.dock_x_m, params.dock_y_m])
    r1_depth = (r1[:2] - face) @ n
    half = pool_half_m - hull_half_m - l - params.start_margin_m
    if half <= 0.0:
        raise ValueError("docking.start_margin_m leaves no room in the pool for the start")
    for _ in range(10_000):
        p = rng.uniform(-half, half, 2)
        if np.hypot(*(p - r1[:2])) >= params.start_min_distance_m and (p - face) @ n > r1_depth:
            psi = r1[2] + rng.uniform(-1.0, 1.0) * params.start_heading_range_rad
            return np.array([p[0], p[1], math.atan2(math.sin(psi), math.cos(psi))])
    raise ValueError(
        "no start satisfies docking.start_min_distance_m and start_margin_m in this pool"
    )


@njit(cache=True, error_model="numpy", inline="always")
def _target(l, phase, P):
    """The pose of R1 (``phase == 0``) or R2 for expansion ``l``."""
    d = l + P[ARM0] + (P[PREP] if phase == 0 else 0.0)
    return P[DOCK_X] + d * P[NX], P[DOCK_Y] + d * P[NY], P[DOCK_PSI] + math.pi


@njit(cache=True, error_model="numpy", inline="always")
def _interface(x, y, c, s, u, v, r, sin_phi, sin_theta, l, P):
    """The interface w.r.t. the face for a boat at ``x, y`` [m] with heading cosine and sine
    ``c, s``, velocities ``u, v, r`` and the sines of roll and pitch: gap, lateral offset [m],
    cos and sin of the yaw error ``e = psi - (dock_heading + pi)``, closing speed [m/s],
    vertical offset [m], and its body-frame position ``(a, h sin phi)`` [m]."""
    nx, ny = P[NX], P[NY]
    a = l + P[ARM0]
    hy = P[HEIGHT] * sin_phi
    rx, ry = c * a - s * hy, s * a + c * hy  # interface relative to the centre, pool frame
    dx, dy = x + rx - P[DOCK_X], y + ry - P[DOCK_Y]
    vx, vy = c * u - s * v - r * ry, s * u + c * v + r * rx
    return (
        dx * nx + dy * ny,
        -dx * ny + dy * nx,
        -(c * nx + s * ny),
        c * ny - s * nx,
        -(vx * nx + vy * ny),
        a * sin_theta,
        a,
        hy,
    )


@njit(cache=True, error_model="numpy")
def magnet_pull(gap, lat, P):
    """The magnet's pull on the interface in the dock frame ``(F_n, F_t)`` [N] (negative: toward
    the face, toward its centre) within ``attraction_range_m`` of the face centre, 0 outside.

    ``F = min(F_long / (1 + (d / g0)^2), pull_cap_n)`` toward the face, ``d`` the distance to the
    face centre (``gap < 0`` counts as 0); the self-centring shear
    ``F_t = -(F_lat / F_long) F clip(lat / capture_lateral_m, -1, 1)`` vanishes when centred.
    """
    g = max(gap, 0.0)
    d2 = g * g + lat * lat
    if d2 > P[RANGE] * P[RANGE]:
        return 0.0, 0.0
    f = min(P[F_LONG] / (1.0 + d2 / (P[G0] * P[G0])), P[PULL_CAP])
    centre = min(max(lat / P[CAP_LAT], -1.0), 1.0)
    return -f, -f * (P[F_LAT] / P[F_LONG]) * centre


@njit(cache=True, error_model="numpy")
def capture_ok(magnet_on, gap, lat, cos_e, closing, z, P):
    """True when the magnet is on and the interface is inside the damper's envelope: gap within
    its longitudinal travel, lateral offset within its lateral travel, yaw error ``e`` within
    its twist (given as ``cos e``), vertical offset within the face, closing speed at most
    ``capture_speed_mps``."""
    return (
        magnet_on
        and gap <= P[CAP_GAP]
        and abs(lat) <= P[CAP_LAT]
        and cos_e >= P[COS_CAP_YAW]
        and abs(z) <= P[FACE]
        and closing <= P[CAP_SPEED]
    )


@njit(cache=True, error_model="numpy")
def magnet_wrench(q, l, attitude, action, mag_col, docked, P, tau, closing0):
    """The magnet's pull on each boat as a body-frame force ``tau (3, N)`` [N, N, N m] (the
    moment from the interface's lever arm), from the state before the step; zero where the
    magnet is off (``action[i, mag_col] <= 0``), the boat is docked (held rigidly) or the
    interface faces away. Also writes the interface's closing speed before the step,
    ``closing0 (N,)`` [m/s] (the approach speed the damper has to absorb). Returns the number
    of boats with a non-zero pull."""
    pulled = 0
    for i in range(q.shape[1]):
        tau[0, i] = tau[1, i] = tau[2, i] = 0.0
        c, s = math.cos(q[2, i]), math.sin(q[2, i])
        gap, lat, ce, _, closing, _, a, hy = _interface(
            q[0, i], q[1, i], c, s, q[3, i], q[4, i], q[5, i], math.sin(attitude[i, 0]), 0.0,
            l[i], P,
        )  # fmt: skip
        closing0[i] = closing
        if docked[i] or not action[i, mag_col] > 0.0 or ce <= 0.0:
            continue
        fn, ft = magnet_pull(gap, lat, P)
        if fn == 0.0:
            continue
        nx, ny = P[NX], P[NY]
        fx, fy = fn * nx - ft * ny, fn * ny + ft * nx
        X, Y = c * fx + s * fy, -s * fx + c * fy
        tau[0, i], tau[1, i], tau[2, i] = X, Y, a * Y - hy * X
        pulled += 1
    return pulled


@njit(cache=True, error_model="numpy", inline="always")
def _potential(x, y, c, s, l, phase, P):
    """Distance to go [m] and ``1 - cos e`` of the yaw error, from the true pose (``c, s`` the
    cosine and sine of its heading)."""
    tx, ty, _ = _target(l, 0 if phase == 0 else 1, P)
    d = math.sqrt((tx - x) ** 2 + (ty - y) ** 2) + (P[PREP] if phase == 0 else 0.0)
    return d, 1.0 + c * P[NX] + s * P[NY]


@njit(cache=True, error_model="numpy")
def docking_reset(idx, q, l, P, state, terms, reward, term):
    """Task state of the envs ``idx`` after their boats were put at their start: phase 0,
    nothing docked or touching, the progress potentials of ``q``. Writes, in the rows of
    ``idx``: ``state`` (a ``DOCKING_STATE`` record array; its fields ``phase, docked, retries,
    touching, potential``), ``terms, reward, term``."""
    phase, docked, retries = state.phase, state.docked, state.retries
    touching, potential = state.touching, state.potential
    for i in idx:
        phase[i] = 0
        retries[i] = 0
        docked[i] = touching[i] = term[i] = False
        reward[i] = 0.0
        terms[i, :] = 0.0
        c, s = math.cos(q[2, i]), math.sin(q[2, i])
        potential[i, 0], potential[i, 1] = _potential(q[0, i], q[1, i], c, s, l[i], 0, P)


@njit(cache=True, error_model="numpy", inline="always")
def _bounce(q, i, c, s, l, hy, P):
    """Push boat ``i`` (heading cosine and sine ``c, s``) out of the dock's housing and reverse
    its normal speed (restitution); the hull touches through its four outrigger tips (the
    bow's is the interface). Returns whether it was in contact."""
    nx, ny = P[NX], P[NY]
    a, tip = l + P[ARM0], l + P[TIP0]
    deepest = 0.0
    hit = False
    for j in range(4):
        bx = a if j == 0 else (-tip if j == 1 else 0.0)
        by = hy if j == 0 else (0.0 if j == 1 else (tip if j == 2 else -tip))
        dx = q[0, i] + c * bx - s * by - P[DOCK_X]
        dy = q[1, i] + s * bx + c * by - P[DOCK_Y]
        gap, lat = dx * nx + dy * ny, -dx * ny + dy * nx
        if gap <= 0.0 and abs(lat) <= P[CONTACT_W] and (not hit or gap < deepest):
            deepest, hit = gap, True
    if hit:
        q[0, i] -= deepest * nx
        q[1, i] -= deepest * ny
        vx, vy = c * q[3, i] - s * q[4, i], s * q[3, i] + c * q[4, i]
        vn = vx * nx + vy * ny
        if vn < 0.0:
            vx -= (1.0 + P[RESTITUTION]) * vn * nx
            vy -= (1.0 + P[RESTITUTION]) * vn * ny
            q[3, i], q[4, i] = c * vx + s * vy, -s * vx + c * vy
    return hit


@njit(cache=True, error_model="numpy")
def docking_transition(
    q, l, attitude, action, closing0, n_thrust, mag_col, P, weights, pool_half, hull_half0,
    state, terms, reward, terminated,
):  # fmt: skip
    """Capture, contact, hold, phase, reward terms and termination of ``N`` envs after a step.

    ``q (6, N)`` true state, modified in place where a boat is captured (its faces pulled
    together, at rest), bounces off the dock, or is held docked; ``closing0 (N,)`` the closing
    speed before the step (from :func:`magnet_wrench`); ``state (N,)`` a ``DOCKING_STATE``
    record array (its ``hold`` the docked poses).
    Capture needs the envelope at the end of the step and a slow approach at its start (the
    magnet's own snap over the last centimetres is what the damper is built to take).
    Writes ``q``, ``state``'s fields ``phase, docked, retries, touching, hold, potential``,
    ``terms (N, 7)`` (indexed by ``PROGRESS`` ...), ``reward`` and ``terminated``; returns the
    number of boats whose state was changed here.
    """
    phase, docked, retries = state.phase, state.docked, state.retries
    touching, hold, potential = state.touching, state.hold, state.potential
    changed = 0
    for i in range(q.shape[1]):
        terms[i, :] = 0.0
        if docked[i]:  # a rigid hold: thrusters (< 40 N) and pool waves stay far below it
            q[0, i], q[1, i], q[2, i] = hold[i, 0], hold[i, 1], hold[i, 2]
            q[3, i] = q[4, i] = q[5, i] = 0.0
            reward[i], terminated[i] = 0.0, True
            changed += 1
            continue
        c, s = math.cos(q[2, i]), math.sin(q[2, i])
        gap, lat, ce, _, _, z, _, hy = _interface(
            q[0, i], q[1, i], c, s, q[3, i], q[4, i], q[5, i], math.sin(attitude[i, 0]),
            math.sin(attitude[i, 1]), l[i], P,
        )  # fmt: skip
        captured = capture_ok(action[i, mag_col] > 0.0, gap, lat, ce, closing0[i], z, P)
        new_contact = False
        if captured:
            q[0, i] -= gap * P[NX]
            q[1, i] -= gap * P[NY]
            q[3, i] = q[4, i] = q[5, i] = 0.0
            hold[i, 0], hold[i, 1], hold[i, 2] = q[0, i], q[1, i], q[2, i]
            docked[i], phase[i] = True, 2
            changed += 1
        else:
            hit = _bounce(q, i, c, s, l[i], hy, P)
            new_contact = hit and not touching[i]
            touching[i] = hit
            if hit:
                changed += 1
            if new_contact:
                retries[i] += 1
            if phase[i] == 0 and ce >= P[COS_R1_YAW]:
                tx, ty, _ = _target(l[i], 0, P)
                if (tx - q[0, i]) ** 2 + (ty - q[1, i]) ** 2 <= P[R1_RADIUS] ** 2:
                    phase[i] = 1
        d, mis = _potential(q[0, i], q[1, i], c, s, l[i], phase[i], P)
        effort = 0.0
        for a in range(n_thrust):
            effort += action[i, a] * action[i, a]
        reach = pool_half - (hull_half0 + l[i])
        wall = abs(q[0, i]) > reach or abs(q[1, i]) > reach
        terms[i, PROGRESS] = weights[PROGRESS] * (potential[i, 0] - d)
        terms[i, ALIGNMENT] = weights[ALIGNMENT] * (potential[i, 1] - mis)
        terms[i, EFFORT] = -weights[EFFORT] * effort / n_thrust
        terms[i, TIME] = -weights[TIME]
        terms[i, BOUNCE] = -weights[BOUNCE] if new_contact else 0.0
        terms[i, WALL] = -weights[WALL] if wall else 0.0
        terms[i, SUCCESS] = weights[SUCCESS] if captured else 0.0
        potential[i, 0], potential[i, 1] = d, mis
        total = 0.0
        for k in range(7):
            total += terms[i, k]
        reward[i] = total
        terminated[i] = captured or wall
    return changed


@njit(cache=True, error_model="numpy")
def docking_observe(
    meas, q, l, attitude, action, mag_col, phase, P, obs_low, obs_high, obs, geom
):  # fmt: skip
    """Observation ``obs (N, O)`` from the measured state ``meas (6, N)``, and the interface's
    geometry from the true state ``q`` into ``geom (N, 6)``: gap, lateral offset [m], cos and
    sin of the yaw error, closing speed [m/s], vertical offset [m]."""
    n_obs = len(obs_low)
    for i in range(q.shape[1]):
        phi, theta = attitude[i, 0], attitude[i, 1]
        sp, st = math.sin(phi), math.sin(theta)
        c, s = math.cos(q[2, i]), math.sin(q[2, i])
        g = _interface(q[0, i], q[1, i], c, s, q[3, i], q[4, i], q[5, i], sp, st, l[i], P)
        for k in range(6):
            geom[i, k] = g[k]
        m = g
        same = True
        for k in range(6):
            same = same and meas[k, i] == q[k, i]
        x, y = meas[0, i], meas[1, i]
        if not same:  # a sensor: the agent sees the measured geometry
            c, s = math.cos(meas[2, i]), math.sin(meas[2, i])
            m = _interface(x, y, c, s, meas[3, i], meas[4, i], meas[5, i], sp, st, l[i], P)
        tx, ty, _ = _target(l[i], 0 if phase[i] == 0 else 1, P)
        obs[i, 0] = c * (tx - x) + s * (ty - y)
        obs[i, 1] = -s * (tx - x) + c * (ty - y)
        obs[i, 2], obs[i, 3], obs[i, 4], obs[i, 5], obs[i, 6] = m[0], m[1], m[3], m[2], m[4]
        obs[i, 7], obs[i, 8], obs[i, 9] = meas[3, i], meas[4, i], meas[5, i]
        obs[i, 10], obs[i, 11], obs[i, 12] = phi, theta, l[i]
        obs[i, 13] = 1.0 if action[i, mag_col] > 0.0 else 0.0
        for k in range(3):
            obs[i, 14 + k] = 1.0 if phase[i] == k else 0.0
        for j in range(n_obs):  # documented: the observation is clipped to its bounds
            obs[i, j] = min(max(obs[i, j], obs_low[j]), obs_high[j])
        for a in range(action.shape[1]):
            obs[i, n_obs + a] = action[i, a]
