"""The construction task as batched numba kernels over one lane array ``q (6, K + M)``: boats in
lanes ``0 .. K-1``, blocks in lanes ``K .. K+M-1``.

The single-boat bridge task's pieces (``tasks.pickup``: the interface against a block's face,
the magnet's wrench, capture, the carried block's pose and drag, the wall;
``tasks.bridge_design``: the packed array ``D``; ``tasks.docking``: the capture envelope) are
called here on one boat lane and one block lane (numpy views of one column), so the rules are
those of ``Bridge-v0``. What is new: any boat may take any free block (one boat per block), slots
are filled in row order (``pred``), the placement terms are the team's, and the observation
lists the nearest boats and blocks.

Their functions are inlined here, which numba's cache key (this file alone) does not see:
:mod:`transboat_gym.kernel_cache` keys the cache on every file this one imports.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..tasks.bridge import (
    COLLISION,
    EFFORT,
    PICKUP,
    PLACEMENT,
    PLACEMENT_ERROR,
    PROGRESS,
    WALL,
    thruster_power,
)
from ..tasks.bridge_design import (
    HALF_L,
    HALF_W,
    HULL_HALF0,
    L0,
    N_BLOCKS,
    POOL_HALF,
    TOL_POS,
    TOL_YAW,
    wrap_half,
)
from ..tasks.docking import capture_ok
from ..tasks.pickup import (
    capture,
    carried_block_drag,
    carry_pose,
    face_centre,
    horner,
    interface_point,
    keep_in_pool,
    magnet_wrench,
    pickup_geometry,
    set_carry_coefficients,
)

__all__ = [
    "BLOCK_STATE",
    "BOAT_STATE",
    "N_TERMS",
    "TERMS",
    "TERM_COLLISION",
    "TERM_EFFORT",
    "TERM_PICKUP",
    "TERM_PLACEMENT",
    "TERM_PLACEMENT_ERROR",
    "TERM_PROGRESS",
    "TERM_WALL",
    "construction_forces",
    "construction_observe",
    "construction_transition",
    "init_progress",
    "settle",
]  # fmt: skip

#: Reward terms: the team's (the same for every boat) then the boat's own.
TERMS: tuple[str, ...] = (
    "placement", "placement_error", "progress", "pickup", "effort", "collision", "wall",
)  # fmt: skip
N_TERMS = len(TERMS)
#: Indices of the terms in ``terms (K, N_TERMS)`` (the weights keep ``BridgeWeights``' order:
#: ``tasks.bridge.PROGRESS`` ...).
(TERM_PLACEMENT, TERM_PLACEMENT_ERROR, TERM_PROGRESS, TERM_PICKUP, TERM_EFFORT, TERM_COLLISION,
 TERM_WALL) = range(N_TERMS)  # fmt: skip
#: Per-boat task state, one record per boat (``np.zeros(K, dtype=BOAT_STATE)``; the core reads
#: its fields as views): ``carried`` the block's index on its magnet (-1: none); ``held`` docked
#: to a placed block; ``alive`` still in the episode; ``wall_hit`` touched the wall this step;
#: ``pick`` the free block whose face it is working on (-1: none) and ``closing0`` its closing
#: speed on it at the step's start [m/s] (``construction_forces``); ``key_last, d_last`` the
#: progress term's last target and distance [m]; ``energy`` the thrusters' work [J]; ``hold
#: (3,)`` where a docked boat is kept ``[x, y, psi]`` [m, m, rad].
BOAT_STATE = np.dtype(
    [
        ("held", np.bool_),
        ("alive", np.bool_),
        ("wall_hit", np.bool_),
        ("carried", np.int64),
        ("pick", np.int64),
        ("key_last", np.int64),
        ("closing0", np.float64),
        ("d_last", np.float64),
        ("energy", np.float64),
        ("hold", np.float64, (3,)),
    ],
    align=True,
)
#: Per-block task state, one record per block (``np.zeros(M, dtype=BLOCK_STATE)``):
#: ``carrier`` the boat carrying it (-1: none); ``slot_of`` its slot once placed (-1: not);
#: ``place_err`` its distance from the slot [m]; ``place_pose (3,)`` where it is fixed ``[x, y,
#: psi]`` [m, m, rad].
BLOCK_STATE = np.dtype(
    [
        ("carrier", np.int64),
        ("slot_of", np.int64),
        ("place_err", np.float64),
        ("place_pose", np.float64, (3,)),
    ],
    align=True,
)
_N_BOAT_FEATURES = 8  # present, dx, dy, sin dpsi, cos dpsi, du, dv, l
_N_BLOCK_FEATURES = 7  # present, dx, dy, sin dpsi, cos dpsi, carried, placed


@njit(cache=True, error_model="numpy", inline="always")
def _free_faces(q, K, carrier, slot_of, D, faces):
    """Writes the docking-face centres ``faces (2, M)`` (pool frame) of the free blocks: once
    per kernel call, not once per boat and block; ``tasks.pickup.face_centre``, as
    ``pickup_geometry`` takes it, so the nearest block is the one it gives, bit for bit."""
    for j in range(faces.shape[1]):
        if carrier[j] >= 0 or slot_of[j] >= 0:
            continue
        b = K + j
        faces[0, j], faces[1, j], _, _ = face_centre(q[0, b], q[1, b], q[2, b], D)


@njit(cache=True, error_model="numpy", inline="always")
def _nearest_free(q, i, l, carrier, slot_of, faces, P):
    """The free block whose face centre (``faces``, :func:`_free_faces`) is nearest boat
    ``i``'s interface (``tasks.pickup.interface_point`` at zero roll; -1: none)."""
    ix, iy, _, _, _, _ = interface_point(q[0, i], q[1, i], q[2, i], 0.0, l[i], P)
    best, bj = 1e300, -1
    for j in range(faces.shape[1]):
        if carrier[j] >= 0 or slot_of[j] >= 0:
            continue
        d = (faces[0, j] - ix) ** 2 + (faces[1, j] - iy) ** 2
        if d < best:
            best, bj = d, j
    return bj


@njit(cache=True, error_model="numpy", inline="always")
def _fillable(filled, pred, out):
    """The fillable slots (free, their predecessor placed) into ``out``, in index order;
    returns their number. A few at a time (rows grow from their anchored end), so the nearest
    one is searched among these instead of among all slots."""
    n = 0
    for k in range(filled.shape[0]):
        if filled[k] >= 0 or (pred[k] >= 0 and filled[pred[k]] < 0):
            continue
        out[n] = k
        n += 1
    return n


@njit(cache=True, error_model="numpy", inline="always")
def _open_slot(x, y, fillable, n_fillable, slots):
    """The slot of ``fillable[:n_fillable]`` (:func:`_fillable`) nearest ``(x, y)`` (-1:
    none; the lowest index on a tie)."""
    best, bk = 1e300, -1
    for t in range(n_fillable):
        k = fillable[t]
        d = (slots[k, 0] - x) ** 2 + (slots[k, 1] - y) ** 2
        if d < best:
            best, bk = d, k
    return bk


@njit(cache=True, error_model="numpy", inline="always")
def _target(q, i, K, M, l, carried, carrier, slot_of, faces, fillable, n_fillable, slots, P,
            D):  # fmt: skip
    """Boat ``i``'s target ``(key, dx, dy, yaw error, distance, block)``, ``(dx, dy)`` pool
    frame: the nearest free block's face (picking; ``faces`` from :func:`_free_faces`) or the
    nearest fillable slot (carrying; ``fillable`` from :func:`_fillable`); ``key`` names it, so
    that progress is not paid across a change of target."""
    j = carried[i]
    if j >= 0:
        k = _open_slot(q[0, K + j], q[1, K + j], fillable, n_fillable, slots)
        if k < 0:
            return -1, 0.0, 0.0, 0.0, 0.0, j
        dx, dy = slots[k, 0] - q[0, K + j], slots[k, 1] - q[1, K + j]
        e = wrap_half(q[2, i] + 0.5 * math.pi - slots[k, 2])
        return 2 * (M * j + k) + 1, dx, dy, e, math.sqrt(dx * dx + dy * dy), j
    j = _nearest_free(q, i, l, carrier, slot_of, faces, P)
    if j < 0:
        return -1, 0.0, 0.0, 0.0, 0.0, -1
    g = pickup_geometry(q[0, i], q[1, i], q[2, i], q[3, i], q[4, i], q[5, i], 0.0, 0.0, l[i],
                        q, K + j, P, D)  # fmt: skip
    dx, dy = g[9] - g[7], g[10] - g[8]
    return 2 * j, dx, dy, g[2], math.sqrt(dx * dx + dy * dy), j


@njit(cache=True, error_model="numpy")
def init_progress(q, l, K, boats, blocks, filled, pred, slots, P, D):
    """The progress term's potential at a reset: writes each boat's target and its distance to
    it [m] (``boats``' fields ``key_last, d_last``; ``boats (K,)`` a ``BOAT_STATE`` and
    ``blocks (M,)`` a ``BLOCK_STATE`` record array)."""
    carried, key, dist = boats.carried, boats.key_last, boats.d_last
    carrier, slot_of = blocks.carrier, blocks.slot_of
    M = q.shape[1] - K
    faces, fillable = np.empty((2, M)), np.empty(M, dtype=np.int64)
    _free_faces(q, K, carrier, slot_of, D, faces)
    n_fillable = _fillable(filled, pred, fillable)
    for i in range(K):
        g = _target(q, i, K, M, l, carried, carrier, slot_of, faces, fillable, n_fillable, slots,
                    P, D)  # fmt: skip
        key[i], dist[i] = g[0], g[4]


@njit(cache=True, error_model="numpy")
def construction_forces(q, l, action, mag_col, K, boats, blocks, base, P, D, dt, tau):
    """Body-frame forces ``tau (3, K + M)`` over the coming step, from the state before it (as
    ``tasks.bridge.bridge_forces``): the magnet's pull between a boat's interface and the face
    of the free block nearest it (``pick (K,)``, -1 if none), capped at ``2 mu d / dt^2``; a
    carried block's quadratic drag on its boat. ``closing0 (K,)``: the interface's closing speed
    on that face before the step. ``boats (K,)``: a ``BOAT_STATE``, ``blocks (M,)`` a
    ``BLOCK_STATE`` record array. Writes ``tau`` and ``boats``' fields ``closing0`` and
    ``pick``; returns the number of bodies with a force."""
    carried, held, alive = boats.carried, boats.held, boats.alive
    closing0, pick = boats.closing0, boats.pick
    carrier, slot_of = blocks.carrier, blocks.slot_of
    M = q.shape[1] - K
    tau[:, :] = 0.0
    forced = 0
    faces = np.empty((2, M))
    _free_faces(q, K, carrier, slot_of, D, faces)
    for i in range(K):
        closing0[i] = 0.0
        pick[i] = -1
        if carried[i] >= 0:
            tau[0, i], tau[1, i], tau[2, i] = carried_block_drag(
                q[3, i], q[4, i], q[5, i], l[i], P, D
            )
            forced += 1
            continue
        if not alive[i] or held[i]:
            continue
        j = _nearest_free(q, i, l, carrier, slot_of, faces, P)
        pick[i] = j
        if j < 0:
            continue
        b = K + j
        psi = q[2, i]
        g = pickup_geometry(q[0, i], q[1, i], psi, q[3, i], q[4, i], q[5, i], 0.0, 0.0, l[i], q,
                            b, P, D)  # fmt: skip
        gap, lat, e, a, hy, fx, fy = g[0], g[1], g[2], g[5], g[6], g[9], g[10]
        closing0[i] = g[3]
        if not action[i, mag_col] > 0.0 or math.cos(e) <= 0.0:
            continue
        w = magnet_wrench(
            psi, gap, lat, a, hy, fx, fy, horner(base, i, 0, l[i]), q[0, b], q[1, b], q[2, b],
            P, D, dt,
        )  # fmt: skip
        if w[0] == 0.0:
            continue
        tau[0, i] += w[1]
        tau[1, i] += w[2]
        tau[2, i] += w[3]
        tau[0, b] += w[4]
        tau[1, b] += w[5]
        tau[2, b] += w[6]
        forced += 2
    return forced


@njit(cache=True, error_model="numpy")
def settle(q, l, K, boats, blocks, coef, P, D, owner, inv):
    """After the physics step: fixed bodies back at their poses (a placed block, a boat docked
    to one), carried blocks rigid with their boats; the contact solver's ``owner (K + M,)`` and
    inverse masses ``inv (3, K + M)`` (0 for a fixed body). Reads ``boats (K,)`` (a
    ``BOAT_STATE``) and ``blocks (M,)`` (a ``BLOCK_STATE`` record array). Writes ``q`` (those
    bodies), ``owner`` and ``inv``."""
    carried, held, hold = boats.carried, boats.held, boats.hold
    slot_of, place_pose = blocks.slot_of, blocks.place_pose
    B = q.shape[1]
    for b in range(B):
        owner[b] = b
        fixed = False
        if b < K:
            if held[b]:
                q[0, b], q[1, b], q[2, b] = hold[b, 0], hold[b, 1], hold[b, 2]
                q[3, b] = q[4, b] = q[5, b] = 0.0
                fixed = True
            lb = l[b]
        else:
            j = b - K
            if slot_of[j] >= 0:
                q[0, b], q[1, b], q[2, b] = place_pose[j, 0], place_pose[j, 1], place_pose[j, 2]
                q[3, b] = q[4, b] = q[5, b] = 0.0
                fixed = True
            lb = 0.0
        for a in range(3):
            inv[a, b] = 0.0 if fixed else 1.0 / horner(coef, b, a, lb)
    for i in range(K):
        j = carried[i]
        if j >= 0:
            carry_pose(q[:, i : i + 1], 0, l[i], q[:, K + j : K + j + 1], P, D)
            owner[K + j] = i


@njit(cache=True, error_model="numpy")
def construction_transition(
    q, l, f, action, mag_col, K, touched, boats, blocks, filled, pred, slots, coef, base, delta,
    P, D, weights, dt, terms, reward,
):  # fmt: skip
    """Release, capture, attachment, energy, reward terms ``terms (K, N_TERMS)`` and
    ``reward (K,)``, and ``wall_hit (K,)``, after the step and the contacts. The magnet command
    of the step captures or lets go at its end (``tasks.bridge.bridge_transition``'s rules).
    Writes ``q`` (a capture, a walled or placed block, a boat docked to it); ``boats (K,)`` (a
    ``BOAT_STATE`` record array; its fields ``carried, held, hold, energy`` [J], ``d_last,
    key_last, wall_hit``); ``blocks (M,)`` (a ``BLOCK_STATE``; its fields ``carrier, slot_of,
    place_pose, place_err``); ``filled``, ``coef`` (a block taken or let go), ``terms``
    (indexed by ``TERM_PLACEMENT`` ...) and ``reward``; returns the number of filled slots."""
    carried, held, hold, alive = boats.carried, boats.held, boats.hold, boats.alive
    closing0, pick, wall_hit = boats.closing0, boats.pick, boats.wall_hit
    energy, d_last, key_last = boats.energy, boats.d_last, boats.key_last
    carrier, slot_of = blocks.carrier, blocks.slot_of
    place_pose, place_err = blocks.place_pose, blocks.place_err
    M = q.shape[1] - K
    for i in range(K):
        terms[i, :] = 0.0
    for i in range(K):
        magnet_on = action[i, mag_col] > 0.0 and alive[i]
        if held[i]:
            held[i] = magnet_on
        j = carried[i]
        if j >= 0 and not magnet_on:  # let go: the block floats on with its velocity
            carried[i], carrier[j] = -1, -1
            set_carry_coefficients(coef, base, delta, i, False)
            terms[i, TERM_PICKUP] = -weights[PICKUP]
        elif j < 0 and magnet_on and not held[i] and pick[i] >= 0 and carrier[pick[i]] < 0:
            b = K + pick[i]
            g = pickup_geometry(q[0, i], q[1, i], q[2, i], q[3, i], q[4, i], q[5, i], 0.0, 0.0,
                                l[i], q, b, P, D)  # fmt: skip
            if capture_ok(True, g[0], g[1], math.cos(g[2]), closing0[i], g[4], P):
                capture(q[:, i : i + 1], 0, l[i], q[:, b : b + 1], base[i : i + 1], P, D)
                carried[i], carrier[pick[i]] = pick[i], i
                set_carry_coefficients(coef, base, delta, i, True)
                terms[i, TERM_PICKUP] = weights[PICKUP]
    team_place = team_err = 0.0
    n_filled = 0
    fillable = np.empty(M, dtype=np.int64)
    n_fillable = _fillable(filled, pred, fillable)
    for j in range(M):
        b = K + j
        if slot_of[j] >= 0:
            n_filled += 1
            continue
        if carrier[j] < 0:
            keep_in_pool(q[:, b : b + 1], 0, D)
        k = _open_slot(q[0, b], q[1, b], fillable, n_fillable, slots)
        if k < 0:
            continue
        ex, ey = q[0, b] - slots[k, 0], q[1, b] - slots[k, 1]
        c, s = math.cos(slots[k, 2]), math.sin(slots[k, 2])
        along, across = c * ex + s * ey, -s * ex + c * ey
        if max(abs(along), abs(across)) > D[TOL_POS]:
            continue
        if abs(wrap_half(q[2, b] - slots[k, 2])) > D[TOL_YAW]:
            continue
        # the permanent magnets close the gap along the row; the offset across it stays
        q[0, b], q[1, b] = q[0, b] - along * c, q[1, b] - along * s
        q[3, b] = q[4, b] = q[5, b] = 0.0
        place_pose[j, 0], place_pose[j, 1], place_pose[j, 2] = q[0, b], q[1, b], q[2, b]
        slot_of[j], filled[k] = k, j
        n_fillable = _fillable(filled, pred, fillable)
        place_err[j] = abs(across)
        n_filled += 1
        team_place += weights[PLACEMENT]
        team_err -= weights[PLACEMENT_ERROR] * abs(across)
        i = carrier[j]
        if i >= 0:  # the boat stays docked to the block, now part of the structure
            carrier[j], carried[i], held[i] = -1, -1, True
            set_carry_coefficients(coef, base, delta, i, False)
            hold[i, 0], hold[i, 1], hold[i, 2] = q[0, i], q[1, i], q[2, i]
            q[3, i] = q[4, i] = q[5, i] = 0.0
            if terms[i, TERM_PICKUP] < 0.0:  # let go into its slot: no drop
                terms[i, TERM_PICKUP] = 0.0
    n_thrust = 4
    faces = np.empty((2, M))
    _free_faces(q, K, carrier, slot_of, D, faces)
    for i in range(K):
        energy[i] += dt * thruster_power(f, i, q[3, i], q[4, i], q[5, i], l[i] + D[L0])
        key, _, _, _, dist, _ = _target(q, i, K, M, l, carried, carrier, slot_of, faces,
                                        fillable, n_fillable, slots, P, D)  # fmt: skip
        progress = (
            weights[PROGRESS] * (d_last[i] - dist) if key == key_last[i] and key >= 0 else 0.0
        )
        key_last[i], d_last[i] = key, dist
        effort = 0.0
        for a in range(n_thrust):
            effort += action[i, a] * action[i, a]
        radius = D[HULL_HALF0] + l[i]
        reach = D[POOL_HALF] - radius
        wall = max(abs(q[0, i]), abs(q[1, i])) >= reach - 1e-9  # the contacts clamp to it
        j = carried[i]
        if j >= 0:
            lim = D[POOL_HALF] - math.sqrt(D[HALF_L] ** 2 + D[HALF_W] ** 2)
            wall = wall or abs(q[0, K + j]) > lim or abs(q[1, K + j]) > lim
        wall_hit[i] = wall and alive[i]
        terms[i, TERM_PLACEMENT] = team_place
        terms[i, TERM_PLACEMENT_ERROR] = team_err
        terms[i, TERM_PROGRESS] = progress if alive[i] else 0.0
        terms[i, TERM_EFFORT] = -weights[EFFORT] * effort / n_thrust
        terms[i, TERM_COLLISION] = -weights[COLLISION] if touched[i] > 0 and alive[i] else 0.0
        terms[i, TERM_WALL] = -weights[WALL] if wall_hit[i] else 0.0
        total = 0.0
        for k in range(terms.shape[1]):
            total += terms[i, k]
        reward[i] = total
    return n_filled


@njit(cache=True, error_model="numpy")
def construction_observe(
    q, l, action, mag_col, K, boats, blocks, filled, pred, slots, P, D, obs_low, obs_high,
    n_boats_obs, n_blocks_obs, obs,
):  # fmt: skip
    """Observation ``obs (K, O)``: ``tasks.bridge``'s 18 entries (the target, velocities, the
    target block, flags), the last action, then the nearest ``n_boats_obs`` other boats and
    ``n_blocks_obs`` blocks (``_N_BOAT_FEATURES`` / ``_N_BLOCK_FEATURES`` each, zero-padded,
    entry 0 says present). All clipped to ``obs_low/obs_high``. Reads ``boats (K,)`` (a
    ``BOAT_STATE``) and ``blocks (M,)`` (a ``BLOCK_STATE`` record array). Writes ``obs`` only."""
    carried, held = boats.carried, boats.held
    carrier, slot_of = blocks.carrier, blocks.slot_of
    M = q.shape[1] - K
    n_act = action.shape[1]
    B = q.shape[1]
    faces, fillable = np.empty((2, M)), np.empty(M, dtype=np.int64)
    _free_faces(q, K, carrier, slot_of, D, faces)
    n_fillable = _fillable(filled, pred, fillable)
    dist = np.empty(B)
    n_list = max(n_boats_obs, n_blocks_obs, 1)
    near, near_d = np.empty(n_list, dtype=np.int64), np.empty(n_list)
    for i in range(K):
        x, y, psi = q[0, i], q[1, i], q[2, i]
        _, dx, dy, e, _, j = _target(q, i, K, M, l, carried, carrier, slot_of, faces, fillable,
                                     n_fillable, slots, P, D)  # fmt: skip
        c, s = math.cos(psi), math.sin(psi)
        obs[i, :] = 0.0
        obs[i, 0], obs[i, 1] = c * dx + s * dy, -s * dx + c * dy
        obs[i, 2], obs[i, 3] = math.sin(e), math.cos(e)
        obs[i, 4], obs[i, 5], obs[i, 6] = q[3, i], q[4, i], q[5, i]
        if j >= 0:
            b = K + j
            bx, by = q[0, b] - x, q[1, b] - y
            cb, sb = math.cos(q[2, b]), math.sin(q[2, b])
            bu, bv = cb * q[3, b] - sb * q[4, b], sb * q[3, b] + cb * q[4, b]
            obs[i, 7], obs[i, 8] = c * bx + s * by, -s * bx + c * by
            obs[i, 9], obs[i, 10] = c * bu + s * bv, -s * bu + c * bv
        obs[i, 13] = 1.0 if carried[i] >= 0 else 0.0
        obs[i, 14] = 1.0 if held[i] else 0.0
        n_filled = 0
        for k in range(M):
            n_filled += filled[k] >= 0
        obs[i, 15] = n_filled / D[N_BLOCKS]
        obs[i, 16] = l[i]
        obs[i, 17] = 1.0 if action[i, mag_col] > 0.0 else 0.0
        col = 18
        for a in range(n_act):
            obs[i, col + a] = action[i, a]
        col += n_act
        # the nearest others, in order of (distance, lane): one pass per kind, each lane
        # inserted into the short sorted list ``near`` (K + M <= 40: cheaper than a sort)
        vx, vy = c * q[3, i] - s * q[4, i], s * q[3, i] + c * q[4, i]
        for b in range(B):
            dist[b] = (q[0, b] - x) ** 2 + (q[1, b] - y) ** 2
        for kind in range(2):
            lo, hi = (0, K) if kind == 0 else (K, B)
            n_want = n_boats_obs if kind == 0 else n_blocks_obs
            width = _N_BOAT_FEATURES if kind == 0 else _N_BLOCK_FEATURES
            n_near = 0
            for b in range(lo, hi):
                if n_want == 0 or b == i or (b >= K and carrier[b - K] == i):
                    continue
                d = dist[b]
                if not d < 1e300 or (n_near == n_want and not d < near_d[n_want - 1]):
                    continue  # (also a NaN: never listed)
                t = min(n_near, n_want - 1)  # the last place, or the farthest one's
                while t > 0 and d < near_d[t - 1]:  # after those as near: lower lanes first
                    near_d[t], near[t] = near_d[t - 1], near[t - 1]
                    t -= 1
                near_d[t], near[t] = d, b
                n_near = min(n_near + 1, n_want)
            for slot in range(n_near):
                bb = near[slot]
                base_col = col + slot * width
                ox, oy = q[0, bb] - x, q[1, bb] - y
                obs[i, base_col] = 1.0
                obs[i, base_col + 1], obs[i, base_col + 2] = c * ox + s * oy, -s * ox + c * oy
                obs[i, base_col + 3] = math.sin(q[2, bb] - psi)
                obs[i, base_col + 4] = math.cos(q[2, bb] - psi)
                if kind == 0:
                    cb, sb = math.cos(q[2, bb]), math.sin(q[2, bb])
                    wx = cb * q[3, bb] - sb * q[4, bb] - vx
                    wy = sb * q[3, bb] + cb * q[4, bb] - vy
                    obs[i, base_col + 5] = c * wx + s * wy
                    obs[i, base_col + 6] = -s * wx + c * wy
                    obs[i, base_col + 7] = l[bb]
                else:
                    obs[i, base_col + 5] = 1.0 if carrier[bb - K] >= 0 else 0.0
                    obs[i, base_col + 6] = 1.0 if slot_of[bb - K] >= 0 else 0.0
            col += n_want * width
        for k in range(obs.shape[1]):  # documented: the observation is clipped to its bounds
            obs[i, k] = min(max(obs[i, k], obs_low[k]), obs_high[k])
