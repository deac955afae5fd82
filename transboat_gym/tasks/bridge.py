"""The bridge-building task (the paper's Section V-D, Algorithm 1) as batched numba kernels
(each writes only the arrays its docstring names): release, assembly, reward terms, termination
and the observation, over the block's body model (:mod:`.blocks`), the bridge's geometry
(:mod:`.bridge_design`) and the kernels that pick a block up and carry it (:mod:`.pickup`, the
docking system's capture reused from :mod:`.docking`). The env classes (``envs/bridge.py``) only
wire these to spaces and seeding. Model, parameters and sources: ``docs/design/bridge.md``; the
geometry in those modules' docstrings.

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
from dataclasses import dataclass

import numpy as np
from numba import njit

from .bridge_design import (
    HALF_L,
    HALF_W,
    HULL_HALF0,
    L0,
    N_BLOCKS,
    PICK_PSI,
    PICK_X,
    PICK_Y,
    POOL_HALF,
    TOL_POS,
    TOL_YAW,
    wrap_half,
)
from .docking import ARM0, capture_ok
from .pickup import (
    capture,
    carried_block_drag,
    carry_pose,
    horner,
    keep_in_pool,
    magnet_wrench,
    pickup_geometry,
    set_carry_coefficients,
)

__all__ = [
    "BRIDGE_OBS",
    "BRIDGE_STATE",
    "BRIDGE_TERMS",
    "COLLISION",
    "EFFORT",
    "OBS_HIGH",
    "OBS_LOW",
    "PICKUP",
    "PLACEMENT",
    "PLACEMENT_ERROR",
    "PROGRESS",
    "WALL",
    "BridgeWeights",
    "bridge_forces",
    "bridge_observe",
    "bridge_reset",
    "bridge_transition",
    "thruster_power",
]

BRIDGE_OBS: tuple[str, ...] = (
    "target_x", "target_y", "sin_yaw", "cos_yaw", "u", "v", "r", "block_x", "block_y",
    "block_u", "block_v", "roll", "pitch", "carrying", "docked", "placed", "l", "magnet",
)  # fmt: skip
BRIDGE_TERMS: tuple[str, ...] = (
    "progress", "pickup", "placement", "placement_error", "effort", "collision", "wall",
)  # fmt: skip
#: Indices of the reward terms in ``terms (N, 7)`` and of their weights in
#: ``BridgeWeights.as_array()``, in ``BRIDGE_TERMS``' order.
PROGRESS, PICKUP, PLACEMENT, PLACEMENT_ERROR, EFFORT, COLLISION, WALL = range(len(BRIDGE_TERMS))

#: Bounds of the observation entries (clipped to them): the pool's diagonal is 8.5 m; the paper
#: model's fastest steady speeds are ~1.8 m/s and ~29 rad/s.
OBS_HIGH = np.array(
    [10, 10, 1, 1, 3, 3, 30, 10, 10, 3, 3, 1.5, 1.5, 1, 1, 1, 0.5, 1], dtype=np.float32
)
OBS_LOW = -OBS_HIGH.copy()
OBS_LOW[13:] = 0.0

#: Per-env task state, one record per env (``np.zeros(N, dtype=BRIDGE_STATE)``; the env core
#: holds one such array and reads its fields as views, ``state["carrying"]``):
#: ``active`` a block is left to fetch; ``carrying`` the magnet holds a block; ``held`` the
#: magnet holds the boat to the bridge; ``n_placed`` blocks attached (the next slot's index);
#: ``hold (3,)`` where a held boat is kept ``[x, y, psi]`` [m, m, rad]; ``energy`` the
#: thrusters' mechanical work so far [J]; ``d_last, key_last`` the progress term's last
#: distance [m] and target key (see ``_goal``); ``success`` every block is placed.
BRIDGE_STATE = np.dtype(
    [
        ("active", np.bool_),
        ("carrying", np.bool_),
        ("held", np.bool_),
        ("success", np.bool_),
        ("n_placed", np.int64),
        ("key_last", np.int64),
        ("d_last", np.float64),
        ("energy", np.float64),
        ("hold", np.float64, (3,)),
    ],
    align=True,
)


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
        """The weights ``(7,)`` in ``BRIDGE_TERMS``' order (indexed by ``PROGRESS`` ...)."""
        return np.array([getattr(self, k) for k in BRIDGE_TERMS], dtype=np.float64)


@njit(cache=True, error_model="numpy", inline="always")
def _goal(x, y, psi, u, v, r, phi, theta, l, i, qb, state, k, slots, P, D):
    """The current target: ``(key, dx, dy, yaw error, distance)``, ``(dx, dy)`` pool frame.

    ``key`` names it (``2k`` pick block ``k``, ``2k + 1`` carry it, ``2 n`` done), so that the
    progress term is not paid across a change of target."""
    if not state[i].active:
        return 2 * int(D[N_BLOCKS]), 0.0, 0.0, 0.0, 0.0
    if state[i].carrying:
        d = l + P[ARM0] + D[HALF_W]
        dx = slots[k, 0] - (x + math.cos(psi) * d)
        dy = slots[k, 1] - (y + math.sin(psi) * d)
        e = wrap_half(psi + 0.5 * math.pi - slots[k, 2])
        return 2 * k + 1, dx, dy, e, math.sqrt(dx * dx + dy * dy)
    g = pickup_geometry(x, y, psi, u, v, r, phi, theta, l, qb, i, P, D)
    dx, dy = g[9] - g[7], g[10] - g[8]
    return 2 * k, dx, dy, g[2], math.sqrt(dx * dx + dy * dy)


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
def bridge_forces(
    q, l, attitude, action, mag_col, qb, state, base, P, D, dt, tau, tau_b, closing0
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
    Reads ``state (N,)`` (``BRIDGE_STATE``: ``active, carrying, held``). Writes ``tau``,
    ``tau_b`` and ``closing0``; returns the number of boats with a non-zero force."""
    forced = 0
    for i in range(q.shape[1]):
        st = state[i]
        tau[0, i] = tau[1, i] = tau[2, i] = 0.0
        tau_b[0, i] = tau_b[1, i] = tau_b[2, i] = 0.0
        closing0[i] = 0.0
        if st.carrying:
            tau[0, i], tau[1, i], tau[2, i] = carried_block_drag(
                q[3, i], q[4, i], q[5, i], l[i], P, D
            )
            forced += 1
            continue
        if not st.active:
            continue
        psi = q[2, i]
        g = pickup_geometry(
            q[0, i], q[1, i], psi, q[3, i], q[4, i], q[5, i], attitude[i, 0], attitude[i, 1],
            l[i], qb, i, P, D,
        )  # fmt: skip
        gap, lat, e, a, hy, fx, fy = g[0], g[1], g[2], g[5], g[6], g[9], g[10]
        closing0[i] = g[3]
        if st.held or not action[i, mag_col] > 0.0 or math.cos(e) <= 0.0:
            continue
        w = magnet_wrench(
            psi, gap, lat, a, hy, fx, fy, horner(base, i, 0, l[i]), qb[0, i], qb[1, i],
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
    idx, q, l, attitude, qb, state, placed, place_err, coef, base, slots, P, D, terms, reward,
    terminated,
):  # fmt: skip
    """Task state of the envs ``idx`` after their boats were put at their start: the first
    block at the pickup point, at rest; nothing placed; the boats' own coefficients; the
    progress term's potential. Writes, in the rows of ``idx``: ``qb``; ``state`` (a
    ``BRIDGE_STATE`` record array; its fields ``active, carrying, held, n_placed, energy,
    d_last, key_last, success``); ``placed, place_err, coef`` (from ``base``), ``terms,
    reward, terminated``."""
    for i in idx:
        st = state[i]
        qb[0, i], qb[1, i], qb[2, i] = D[PICK_X], D[PICK_Y], D[PICK_PSI]
        qb[3, i] = qb[4, i] = qb[5, i] = 0.0
        st.active, st.carrying, st.held = True, False, False
        st.n_placed = 0
        placed[i, :, :] = 0.0
        place_err[i, :] = 0.0
        coef[i, :, :] = base[i, :, :]
        st.energy, reward[i], terminated[i], st.success = 0.0, 0.0, False, False
        terms[i, :] = 0.0
        key, _, _, _, dist = _goal(
            q[0, i], q[1, i], q[2, i], q[3, i], q[4, i], q[5, i], attitude[i, 0],
            attitude[i, 1], l[i], i, qb, state, 0, slots, P, D,
        )  # fmt: skip
        st.key_last, st.d_last = key, dist


@njit(cache=True, error_model="numpy")
def bridge_transition(
    q, l, attitude, f, action, closing0, n_thrust, mag_col, qb, state, placed, place_err, slots,
    coef, base, delta, P, D, weights, dt, terms, reward, terminated,
):  # fmt: skip
    """Hold, carry, release, capture, attachment, energy, reward terms and termination of ``N``
    envs after the boats (``q``) and the blocks (``qb``) were stepped.

    The magnet command of the step (``action[:, mag_col] > 0``) captures or lets go at its end;
    a capture needs the docking system's envelope at the end of the step and a slow approach
    (``closing0``, from :func:`bridge_forces`) at its start (``docking.capture_ok``).
    Writes ``q`` (a hold, a capture), ``qb`` (a carried, captured, walled or placed block, the
    next one), ``state`` (a ``BRIDGE_STATE`` record array: every field, ``active, carrying,
    held, n_placed, hold, energy`` [J], ``d_last, key_last, success``), ``placed,
    place_err``, ``coef`` (a block taken or let go: ``base`` plus or minus ``delta``), ``terms
    (N, 7)`` (indexed by ``PROGRESS`` ...), ``reward, terminated``. Returns bit flags: 1 if
    some boat's state was changed here, 2 if some boat's coefficients were."""
    flags = 0
    nb = int(D[N_BLOCKS])
    for i in range(q.shape[1]):
        st = state[i]
        hold = st.hold
        magnet_on = action[i, mag_col] > 0.0
        pick = place = perr = 0.0
        if st.held:  # docked to the bridge: thrusters (< 40 N) stay far below the 340 N hold
            q[0, i], q[1, i], q[2, i] = hold[0], hold[1], hold[2]
            q[3, i] = q[4, i] = q[5, i] = 0.0
            flags |= 1
            st.held = magnet_on
        if st.carrying:
            carry_pose(q, i, l[i], qb, P, D)
            if not magnet_on:  # let go: the block floats on with its velocity
                st.carrying = False
                set_carry_coefficients(coef, base, delta, i, False)
                flags |= 2
                pick = -weights[PICKUP]
        elif st.active and magnet_on and not st.held:
            g = pickup_geometry(
                q[0, i], q[1, i], q[2, i], q[3, i], q[4, i], q[5, i], attitude[i, 0],
                attitude[i, 1], l[i], qb, i, P, D,
            )  # fmt: skip
            if capture_ok(True, g[0], g[1], math.cos(g[2]), closing0[i], g[4], P):
                capture(q, i, l[i], qb, base, P, D)
                st.carrying = True
                set_carry_coefficients(coef, base, delta, i, True)
                flags |= 3
                pick = weights[PICKUP]
        if st.active and not st.carrying:
            keep_in_pool(qb, i, D)
        if st.active:  # the permanent magnets take hold only at the slot, within tolerance
            k = st.n_placed
            ex, ey = qb[0, i] - slots[k, 0], qb[1, i] - slots[k, 1]
            c, s = math.cos(slots[k, 2]), math.sin(slots[k, 2])
            along, across = c * ex + s * ey, -s * ex + c * ey
            yaw_err = wrap_half(qb[2, i] - slots[k, 2])
            if max(abs(along), abs(across)) <= D[TOL_POS] and abs(yaw_err) <= D[TOL_YAW]:
                # they pull the end faces together: the offset across the bridge and the yaw
                # error stay, the gap along it closes
                qb[0, i], qb[1, i] = qb[0, i] - along * c, qb[1, i] - along * s
                placed[i, k, 0], placed[i, k, 1], placed[i, k, 2] = qb[0, i], qb[1, i], qb[2, i]
                dist = abs(across)
                place_err[i, k] = dist
                st.n_placed = k + 1
                place, perr = weights[PLACEMENT], -weights[PLACEMENT_ERROR] * dist
                if pick < 0.0:  # let go into its slot: no drop
                    pick = 0.0
                if st.carrying:  # the boat stays docked to the block, now part of the bridge
                    st.carrying, st.held = False, True
                    set_carry_coefficients(coef, base, delta, i, False)
                    hold[0], hold[1], hold[2] = q[0, i], q[1, i], q[2, i]
                    q[3, i] = q[4, i] = q[5, i] = 0.0
                    flags |= 3
                if k + 1 < nb:  # the next block appears at the pickup point
                    qb[0, i], qb[1, i], qb[2, i] = D[PICK_X], D[PICK_Y], D[PICK_PSI]
                    qb[3, i] = qb[4, i] = qb[5, i] = 0.0
                else:
                    st.active = False
        u, v, r = q[3, i], q[4, i], q[5, i]
        st.energy += dt * thruster_power(f, i, u, v, r, l[i] + D[L0])
        key, _, _, _, dist = _goal(
            q[0, i], q[1, i], q[2, i], u, v, r, attitude[i, 0], attitude[i, 1], l[i], i, qb,
            state, st.n_placed, slots, P, D,
        )  # fmt: skip
        progress = weights[PROGRESS] * (st.d_last - dist) if key == st.key_last else 0.0
        st.key_last, st.d_last = key, dist
        effort = 0.0
        for a in range(n_thrust):
            effort += action[i, a] * action[i, a]
        radius = D[HULL_HALF0] + l[i]
        hit = False
        for j in range(st.n_placed):
            hit = hit or _overlaps(q[0, i], q[1, i], radius, placed[i, j, 0], placed[i, j, 1],
                                   placed[i, j, 2], D)  # fmt: skip
        if st.active and not st.carrying:
            hit = hit or _overlaps(q[0, i], q[1, i], radius, qb[0, i], qb[1, i], qb[2, i], D)
        reach = D[POOL_HALF] - radius
        wall = abs(q[0, i]) > reach or abs(q[1, i]) > reach
        if st.carrying:
            lim = D[POOL_HALF] - math.sqrt(D[HALF_L] ** 2 + D[HALF_W] ** 2)
            wall = wall or abs(qb[0, i]) > lim or abs(qb[1, i]) > lim
        terms[i, PROGRESS] = progress
        terms[i, PICKUP] = pick
        terms[i, PLACEMENT] = place
        terms[i, PLACEMENT_ERROR] = perr
        terms[i, EFFORT] = -weights[EFFORT] * effort / n_thrust
        terms[i, COLLISION] = -weights[COLLISION] if hit else 0.0
        terms[i, WALL] = -weights[WALL] if wall else 0.0
        total = 0.0
        for k in range(7):
            total += terms[i, k]
        reward[i] = total
        st.success = st.n_placed == nb
        terminated[i] = st.success or wall
    return flags


@njit(cache=True, error_model="numpy")
def bridge_observe(
    meas, l, attitude, action, mag_col, qb, state, slots, P, D, obs_low, obs_high, obs
):  # fmt: skip
    """Observation ``obs (N, O)`` from the measured boat state ``meas (6, N)`` and the blocks'
    true states (the pool's motion capture tracks them too), the entries of ``BRIDGE_OBS``
    clipped to ``obs_low/obs_high``, then the last action; ``state`` is the ``BRIDGE_STATE``
    record array (read). Writes ``obs`` only."""
    n_obs = len(obs_low)
    for i in range(meas.shape[1]):
        st = state[i]
        x, y, psi = meas[0, i], meas[1, i], meas[2, i]
        phi, theta = attitude[i, 0], attitude[i, 1]
        _, dx, dy, e, _ = _goal(
            x, y, psi, meas[3, i], meas[4, i], meas[5, i], phi, theta, l[i], i, qb, state,
            st.n_placed, slots, P, D,
        )  # fmt: skip
        c, s = math.cos(psi), math.sin(psi)
        obs[i, 0], obs[i, 1] = c * dx + s * dy, -s * dx + c * dy
        obs[i, 2], obs[i, 3] = math.sin(e), math.cos(e)
        obs[i, 4], obs[i, 5], obs[i, 6] = meas[3, i], meas[4, i], meas[5, i]
        bx = by = bu = bv = 0.0
        if st.active:
            bx, by = qb[0, i] - x, qb[1, i] - y
            cb, sb = math.cos(qb[2, i]), math.sin(qb[2, i])
            bu, bv = cb * qb[3, i] - sb * qb[4, i], sb * qb[3, i] + cb * qb[4, i]
        obs[i, 7], obs[i, 8] = c * bx + s * by, -s * bx + c * by
        obs[i, 9], obs[i, 10] = c * bu + s * bv, -s * bu + c * bv
        obs[i, 11], obs[i, 12] = phi, theta
        obs[i, 13] = 1.0 if st.carrying else 0.0
        obs[i, 14] = 1.0 if st.held else 0.0
        obs[i, 15] = st.n_placed / D[N_BLOCKS]
        obs[i, 16] = l[i]
        obs[i, 17] = 1.0 if action[i, mag_col] > 0.0 else 0.0
        for j in range(n_obs):  # documented: the observation is clipped to its bounds
            obs[i, j] = min(max(obs[i, j], obs_low[j]), obs_high[j])
        for a in range(action.shape[1]):
            obs[i, n_obs + a] = action[i, a]
