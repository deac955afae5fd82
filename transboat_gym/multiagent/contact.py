"""Contact between the bodies of the batched core: boats as discs, blocks as rectangles.

Impulse-based, resolved after each control step on the stepped state (sequential impulses with
restitution, then a non-linear Gauss-Seidel position projection): Mirtich and Canny, "Impulse-
based simulation of rigid bodies" (1995) for the collision law, Catto, "Iterative dynamics with
temporal coherence" (GDC 2005) and Box2D's ``b2ContactSolver`` for the iteration and the
projection. A penalty spring stiff enough to stop a boat within centimetres is unstable held
over a 0.1 s step (``k dt^2 / m`` must stay below ~1, so ``k`` < ~600 N/m for a 6 kg block);
impulses are stable at any step and bound the interpenetration by the projection's ``slop``.
Choice, parameters and tests: ``docs/design/multiagent.md``.

Bodies are the lanes of the core's ``q (6, B)`` (boats first). ``owner[b]`` is the lane whose
velocity a contact on ``b`` changes (a carried block: its boat, whose coefficients hold the
combined body); ``inv (3, B)`` the owner's inverse diagonal mass ``1/m1, 1/m2, 1/m3`` in its
body frame (0 for a fixed body: a placed block, a boat docked to one). ``radius[b] > 0`` makes
``b`` a disc, ``0`` a rectangle of half sizes ``half (2,)``. An impulse ``J`` (pool frame) at
``p`` on owner ``o`` changes ``nu_o`` by ``diag(inv) R^T J`` and ``r_o`` by ``inv_3 (p - c_o)
x J``, so the pool-frame momentum ``R M nu`` of the pair is conserved exactly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

__all__ = ["ContactParams", "contact_scratch", "resolve_contacts"]

_MAX_PER_PAIR = 4
_SEPARATION_TOL_M = 1e-9


@dataclass(frozen=True)
class ContactParams:
    """Contact model (``docs/design/multiagent.md``).

    Attributes:
        restitution: normal restitution ``e`` in [0, 1] (1: elastic, no energy lost).
        slop_m: penetration left uncorrected by the projection (keeps resting contact quiet) [m].
        velocity_iterations, position_iterations: Gauss-Seidel sweeps.
    """

    restitution: float = 0.3
    slop_m: float = 0.005
    velocity_iterations: int = 8
    position_iterations: int = 4

    def __post_init__(self) -> None:
        if not 0.0 <= float(self.restitution) <= 1.0:
            raise ValueError(f"contact.restitution must lie in [0, 1], got {self.restitution!r}")
        if not 0.0 <= float(self.slop_m) < 0.05:
            raise ValueError(f"contact.slop_m must lie in [0, 0.05) m, got {self.slop_m!r}")
        for name in ("velocity_iterations", "position_iterations"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or not 1 <= v <= 100:
                raise ValueError(f"contact.{name} must be an integer in 1..100, got {v!r}")

    def pack(self, pool_half_m: float) -> np.ndarray:
        return np.array(
            [self.restitution, self.slop_m, self.velocity_iterations, self.position_iterations,
             pool_half_m],
            dtype=np.float64,
        )  # fmt: skip


@njit(cache=True, error_model="numpy", inline="always")
def _rect_point(cx, cy, c, s, hl, hw, px, py):
    """Point ``p`` against the rectangle at ``(cx, cy)``, yaw ``(cos, sin) = (c, s)``: ``(depth,
    nx, ny)``, ``n`` outward at the face nearest ``p``; depth <= 0 when outside."""
    ex, ey = c * (px - cx) + s * (py - cy), -s * (px - cx) + c * (py - cy)
    dx, dy = hl - abs(ex), hw - abs(ey)
    if dx < dy:
        sx = 1.0 if ex >= 0.0 else -1.0
        return dx if dy > 0.0 else min(dx, dy), c * sx, s * sx
    sy = 1.0 if ey >= 0.0 else -1.0
    return dy if dx > 0.0 else min(dx, dy), -s * sy, c * sy


@njit(cache=True, error_model="numpy", inline="always")
def _separated(cs, a, b, dx, dy, half):
    """Whether an axis of rectangle ``a`` or ``b`` (half sizes ``half``, centres ``(dx, dy)``
    apart) separates the two by more than ``_SEPARATION_TOL_M``. Then no corner of either lies
    inside the other, so :func:`_pair` would find no contact: a corner inside a rectangle
    projects inside its extent on every axis. The tolerance keeps the test conservative against
    the rounding of the corner tests (~1e-15 m at the pool's scale)."""
    ca, sa, cb, sb = cs[0, a], cs[1, a], cs[0, b], cs[1, b]
    cd, sd = abs(ca * cb + sa * sb), abs(sa * cb - ca * sb)  # |cos|, |sin| of the yaw difference
    hl, hw = half[0], half[1]
    # the two extents, summed, along either one's x and y axes
    reach_x = hl + cd * hl + sd * hw + _SEPARATION_TOL_M
    reach_y = hw + sd * hl + cd * hw + _SEPARATION_TOL_M
    if abs(ca * dx + sa * dy) > reach_x or abs(-sa * dx + ca * dy) > reach_y:
        return True
    return abs(cb * dx + sb * dy) > reach_x or abs(-sb * dx + cb * dy) > reach_y


@njit(cache=True, error_model="numpy")
def _pair(q, cs, a, b, radius, half, out, n0):
    """Contacts of bodies ``a`` and ``b`` appended to ``out (C, 5)`` rows ``[depth, nx, ny, px,
    py]`` (``n`` from ``a`` toward ``b``, ``p`` the contact point) from row ``n0``; returns the
    number appended."""
    ax, ay, bx, by = q[0, a], q[1, a], q[0, b], q[1, b]
    ra, rb = radius[a], radius[b]
    bound = math.hypot(half[0], half[1])
    reach = (ra if ra > 0.0 else bound) + (rb if rb > 0.0 else bound)
    dx, dy = bx - ax, by - ay
    d2 = dx * dx + dy * dy
    if d2 >= reach * reach:
        return 0
    if ra > 0.0 and rb > 0.0:  # disc-disc
        d = math.sqrt(d2)
        nx, ny = (dx / d, dy / d) if d > 1e-12 else (1.0, 0.0)
        out[n0, 0], out[n0, 1], out[n0, 2] = ra + rb - d, nx, ny
        out[n0, 3], out[n0, 4] = ax + nx * ra, ay + ny * ra
        return 1
    if ra > 0.0 or rb > 0.0:  # disc-rectangle
        disc, rect, sign = (a, b, 1.0) if ra > 0.0 else (b, a, -1.0)
        r = radius[disc]
        cx, cy = q[0, rect], q[1, rect]
        c, s = cs[0, rect], cs[1, rect]
        px, py = q[0, disc] - cx, q[1, disc] - cy
        ex, ey = c * px + s * py, -s * px + c * py
        kx, ky = min(max(ex, -half[0]), half[0]), min(max(ey, -half[1]), half[1])
        gx, gy = ex - kx, ey - ky
        g = math.sqrt(gx * gx + gy * gy)
        if g > 1e-12:  # centre outside: the nearest point of the rectangle
            if g >= r:
                return 0
            depth, lx, ly = r - g, gx / g, gy / g  # outward from the rectangle
        else:  # centre inside: out through the nearest face
            dpt, nx, ny = _rect_point(cx, cy, c, s, half[0], half[1], q[0, disc], q[1, disc])
            depth, lx, ly = dpt + r, c * nx + s * ny, -s * nx + c * ny
        nx, ny = c * lx - s * ly, s * lx + c * ly  # from the rectangle toward the disc
        out[n0, 0], out[n0, 1], out[n0, 2] = depth, -sign * nx, -sign * ny
        out[n0, 3], out[n0, 4] = cx + c * kx - s * ky, cy + s * kx + c * ky
        return 1
    # rectangle-rectangle: the corners of each inside the other (vertex-face contacts)
    n = 0
    for k in range(2):
        src, dst, sign = (a, b, 1.0) if k == 0 else (b, a, -1.0)
        c, s = cs[0, src], cs[1, src]
        for corner in range(4):
            hx = half[0] if corner & 1 else -half[0]
            hy = half[1] if corner & 2 else -half[1]
            px, py = q[0, src] + c * hx - s * hy, q[1, src] + s * hx + c * hy
            depth, nx, ny = _rect_point(
                q[0, dst], q[1, dst], cs[0, dst], cs[1, dst], half[0], half[1], px, py
            )  # fmt: skip
            if depth > 0.0 and n < _MAX_PER_PAIR:
                # n points out of dst toward src's corner: from a toward b is -n if src is a
                out[n0 + n, 0], out[n0 + n, 1], out[n0 + n, 2] = depth, -sign * nx, -sign * ny
                out[n0 + n, 3], out[n0 + n, 4] = px, py
                n += 1
    return n


@njit(cache=True, error_model="numpy", inline="always")
def _point_velocity(q, o, px, py):
    c, s = math.cos(q[2, o]), math.sin(q[2, o])
    u, v, r = q[3, o], q[4, o], q[5, o]
    return c * u - s * v - r * (py - q[1, o]), s * u + c * v + r * (px - q[0, o])


@njit(cache=True, error_model="numpy", inline="always")
def _inv_mass_along(q, inv, o, px, py, nx, ny):
    """``w = n_b^T diag(1/m1, 1/m2) n_b + ((p - c) x n)^2 / m3`` of owner ``o``."""
    c, s = math.cos(q[2, o]), math.sin(q[2, o])
    bx, by = c * nx + s * ny, -s * nx + c * ny
    arm = (px - q[0, o]) * ny - (py - q[1, o]) * nx
    return inv[0, o] * bx * bx + inv[1, o] * by * by + inv[2, o] * arm * arm


@njit(cache=True, error_model="numpy", inline="always")
def _apply(q, inv, o, px, py, jx, jy, pos):
    """Impulse ``J`` (pool frame) at ``p`` on owner ``o``: on ``nu`` (``pos=False``) or, as a
    displacement of the same form, on the pose (``pos=True``; a turn keeps the pool-frame
    momentum ``R M nu``, so that the projection conserves it too)."""
    c, s = math.cos(q[2, o]), math.sin(q[2, o])
    bx, by = c * jx + s * jy, -s * jx + c * jy
    dr = inv[2, o] * ((px - q[0, o]) * jy - (py - q[1, o]) * jx)
    du, dv = inv[0, o] * bx, inv[1, o] * by
    if pos:
        q[0, o] += c * du - s * dv
        q[1, o] += s * du + c * dv
        q[2, o] += dr
        if dr != 0.0:  # turned: the body-frame momentum turns back, the pool-frame one stays
            cr, sr = math.cos(dr), math.sin(dr)
            pu, pv = q[3, o] / inv[0, o], q[4, o] / inv[1, o]
            q[3, o] = inv[0, o] * (cr * pu + sr * pv)
            q[4, o] = inv[1, o] * (-sr * pu + cr * pv)
    else:
        q[3, o] += du
        q[4, o] += dv
        q[5, o] += dr


@njit(cache=True, error_model="numpy", inline="always")
def _normal_speed(q, cs, oa, ob, buf, r, nx, ny):
    """Relative speed of ``b`` to ``a`` at contact row ``r`` of ``buf`` (lever arms in columns
    8-11) along ``n`` (negative: closing)."""
    c, s = cs[0, oa], cs[1, oa]
    ua = c * q[3, oa] - s * q[4, oa] - q[5, oa] * buf[r, 9]
    va = s * q[3, oa] + c * q[4, oa] + q[5, oa] * buf[r, 8]
    c, s = cs[0, ob], cs[1, ob]
    ub = c * q[3, ob] - s * q[4, ob] - q[5, ob] * buf[r, 11]
    vb = s * q[3, ob] + c * q[4, ob] + q[5, ob] * buf[r, 10]
    return (ub - ua) * nx + (vb - va) * ny


@njit(cache=True, error_model="numpy", inline="always")
def _impulse(q, inv, cs, o, ax, ay, jx, jy):
    """:func:`_apply` on ``nu`` with the rotation and lever arm ``(ax, ay)`` given."""
    c, s = cs[0, o], cs[1, o]
    q[3, o] += inv[0, o] * (c * jx + s * jy)
    q[4, o] += inv[1, o] * (-s * jx + c * jy)
    q[5, o] += inv[2, o] * (ax * jy - ay * jx)


@njit(cache=True, error_model="numpy")
def _candidates(q, radius, half, owner, inv, margin, cand):
    """Pairs ``cand[:P, :2]`` whose bounding circles come within ``margin`` of each other, whose
    owners differ and are not both fixed (the broad phase, once per resolution: the projection
    moves bodies by less than the margin). Returns ``P``."""
    nb = q.shape[1]
    bound = math.hypot(half[0], half[1])
    n = 0
    for a in range(nb):
        oa = owner[a]
        if oa < 0:
            continue
        ra = (radius[a] if radius[a] > 0.0 else bound) + margin
        for b in range(a + 1, nb):
            ob = owner[b]
            if oa == ob or ob < 0 or (inv[0, oa] == 0.0 and inv[0, ob] == 0.0):
                continue
            reach = ra + (radius[b] if radius[b] > 0.0 else bound)
            dx, dy = q[0, b] - q[0, a], q[1, b] - q[1, a]
            if dx * dx + dy * dy < reach * reach:
                cand[n, 0], cand[n, 1] = a, b
                n += 1
    return n


@njit(cache=True, error_model="numpy")
def _collect(q, radius, half, cand, n_cand, cs, moved, buf):
    """The contacts of each candidate pair ``k`` with a body marked in ``moved (B,)``: their
    number into ``cand[k, 2]``, the rows (:func:`_pair`'s) into ``buf[4k : 4k + 4]``. The other
    pairs keep theirs (the same poses give the same contacts, bit for bit), which spares the
    projection's re-collections the pairs it did not move (most of a packed depot). The moved
    bodies' ``cs (2, B)`` are refreshed first, ``moved`` is cleared after. Returns the number of
    contacts of all pairs."""
    nb = q.shape[1]
    for b in range(nb):
        if moved[b] != 0.0:
            cs[0, b], cs[1, b] = math.cos(q[2, b]), math.sin(q[2, b])
    m = 0
    for k in range(n_cand):
        a, b = cand[k, 0], cand[k, 1]
        if moved[a] == 0.0 and moved[b] == 0.0:
            pass
        elif (
            not radius[a] > 0.0
            and not radius[b] > 0.0
            and _separated(cs, a, b, q[0, b] - q[0, a], q[1, b] - q[1, a], half)
        ):
            # most rectangle pairs of a packed depot: its gaps are under the broad phase's
            # reach (tested here, before the call: ~10x cheaper than inside it)
            cand[k, 2] = 0
        else:
            cand[k, 2] = _pair(q, cs, a, b, radius, half, buf, _MAX_PER_PAIR * k)
        m += cand[k, 2]
    for b in range(nb):
        moved[b] = 0.0
    return m


@njit(cache=True, error_model="numpy")
def _attached_frames(q, owner, rel):
    """Pose ``rel (3, B)`` of each attached body in its owner's frame."""
    for b in range(q.shape[1]):
        o = owner[b]
        if o < 0 or o == b:
            continue
        c, s = math.cos(q[2, o]), math.sin(q[2, o])
        dx, dy = q[0, b] - q[0, o], q[1, b] - q[1, o]
        rel[0, b], rel[1, b], rel[2, b] = c * dx + s * dy, -s * dx + c * dy, q[2, b] - q[2, o]


@njit(cache=True, error_model="numpy")
def _follow(q, owner, rel, moved):
    """Attached bodies rigid with their owners again: pose, and velocity in their own frame.
    Marks in ``moved (B,)`` those whose pose changed (also by rounding, on the first call)."""
    for b in range(q.shape[1]):
        o = owner[b]
        if o < 0 or o == b:
            continue
        c, s = math.cos(q[2, o]), math.sin(q[2, o])
        x = q[0, o] + c * rel[0, b] - s * rel[1, b]
        y = q[1, o] + s * rel[0, b] + c * rel[1, b]
        psi = q[2, o] + rel[2, b]
        if x != q[0, b] or y != q[1, b] or psi != q[2, b]:
            moved[b] = 1.0
        q[0, b], q[1, b], q[2, b] = x, y, psi
        vx, vy = _point_velocity(q, o, q[0, b], q[1, b])
        cb, sb = math.cos(q[2, b]), math.sin(q[2, b])
        q[3, b], q[4, b], q[5, b] = cb * vx + sb * vy, -sb * vx + cb * vy, q[5, o]


@njit(cache=True, error_model="numpy")
def _walls(q, radius, half, owner, inv, pool_half):
    """The pool wall, inelastic, on every free body (a disc, a rectangle's bounding circle):
    back inside, the velocity into the wall removed. Attached and fixed bodies are skipped."""
    bound = math.hypot(half[0], half[1])
    for b in range(q.shape[1]):
        if owner[b] != b or inv[0, b] == 0.0:
            continue
        lim = pool_half - (radius[b] if radius[b] > 0.0 else bound)
        c, s = math.cos(q[2, b]), math.sin(q[2, b])
        vx, vy = c * q[3, b] - s * q[4, b], s * q[3, b] + c * q[4, b]
        hit = False
        if abs(q[0, b]) > lim:
            q[0, b] = math.copysign(lim, q[0, b])
            if vx * q[0, b] > 0.0:
                vx = 0.0
            hit = True
        if abs(q[1, b]) > lim:
            q[1, b] = math.copysign(lim, q[1, b])
            if vy * q[1, b] > 0.0:
                vy = 0.0
            hit = True
        if hit:
            q[3, b], q[4, b] = c * vx + s * vy, -s * vx + c * vy


def contact_scratch(n_bodies: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The work arrays of :func:`resolve_contacts` for ``n_bodies`` bodies, made once by its
    caller so that a resolution allocates nothing: the candidate pairs ``cand (P, 3)`` int
    (``a, b``, their number of contacts), ``P = B (B - 1) / 2`` (+1); the contact rows ``buf
    (4 P, 12)``, 4 per pair (``depth, nx, ny, px, py``, then the velocity phase's ``bias, acc,
    w`` and the lever arms); the velocity phase's list ``rows (4 P, 3)`` int (row, owners); per
    body ``body (6, B)`` (the attached pose, cos/sin of the yaw, a moved flag)."""
    n_pairs = n_bodies * (n_bodies - 1) // 2 + 1
    return (
        np.zeros((n_pairs, 3), dtype=np.int64),
        np.zeros((_MAX_PER_PAIR * n_pairs, 12)),
        np.zeros((_MAX_PER_PAIR * n_pairs, 3), dtype=np.int64),
        np.zeros((6, n_bodies)),
    )


@njit(cache=True, error_model="numpy", inline="always")
def _mark(inv, o, moved):
    """A correction moved owner ``o`` unless it is fixed (a zero inverse mass moves nothing)."""
    if inv[0, o] != 0.0 or inv[1, o] != 0.0 or inv[2, o] != 0.0:
        moved[o] = 1.0


@njit(cache=True, error_model="numpy")
def resolve_contacts(q, radius, half, owner, inv, cp, n_boats, touched, boat_touched,
                     depth_before, cand, buf, rows, body):  # fmt: skip
    """Resolve the overlaps of ``q (6, B)`` in place (module docstring); ``cp`` is
    :meth:`ContactParams.pack`; the pool wall last (:func:`_walls`). ``touched (B,)`` counts
    each owner's contacts found before resolution, ``boat_touched (B,)`` those of them with
    another boat (an owner below ``n_boats``: its hull or the block it carries),
    ``depth_before`` receives the deepest one [m]. ``cand, buf, rows, body`` are the work
    arrays (:func:`contact_scratch`). Returns the deepest penetration left after the
    projection [m]."""
    e, slop = cp[0], cp[1]
    n_vel, n_pos = int(cp[2]), int(cp[3])
    touched[:] = 0
    boat_touched[:] = 0
    depth_before[0] = 0.0
    n_cand = _candidates(q, radius, half, owner, inv, 0.1, cand)
    if n_cand == 0:
        _walls(q, radius, half, owner, inv, cp[4])
        return 0.0
    rel, cs, moved = body[0:3], body[3:5], body[5]
    _attached_frames(q, owner, rel)
    moved[:] = 1.0
    _collect(q, radius, half, cand, n_cand, cs, moved, buf)
    # the velocity phase moves nothing: each contact's effective inverse mass ``w`` (column 7)
    # and lever arms (8-11: p - c of owner a, then of owner b) are computed once, with the
    # rotations ``cs`` of the collection; column 5 is the separating speed asked for, 6 the
    # accumulated impulse
    m = 0
    for k in range(n_cand):
        oa, ob = owner[cand[k, 0]], owner[cand[k, 1]]
        for r in range(_MAX_PER_PAIR * k, _MAX_PER_PAIR * k + cand[k, 2]):
            touched[oa] += 1
            touched[ob] += 1
            if oa < n_boats and ob < n_boats:
                boat_touched[oa] += 1
                boat_touched[ob] += 1
            depth_before[0] = max(depth_before[0], buf[r, 0])
            nx, ny, px, py = buf[r, 1], buf[r, 2], buf[r, 3], buf[r, 4]
            w = _inv_mass_along(q, inv, oa, px, py, nx, ny)
            buf[r, 7] = w + _inv_mass_along(q, inv, ob, px, py, nx, ny)
            buf[r, 8], buf[r, 9] = px - q[0, oa], py - q[1, oa]
            buf[r, 10], buf[r, 11] = px - q[0, ob], py - q[1, ob]
            vn = _normal_speed(q, cs, oa, ob, buf, r, nx, ny)
            buf[r, 5] = -e * vn if vn < 0.0 else 0.0
            buf[r, 6] = 0.0
            if not buf[r, 7] <= 0.0:  # the contacts the sweeps act on, listed once
                rows[m, 0], rows[m, 1], rows[m, 2] = r, oa, ob
                m += 1
    for _ in range(n_vel):
        # a sweep that changed no impulse leaves the velocities as they were, so every later
        # sweep would repeat it: stopping there gives the same result, bit for bit
        changed = False
        for t in range(m):
            r, oa, ob = rows[t, 0], rows[t, 1], rows[t, 2]
            nx, ny = buf[r, 1], buf[r, 2]
            vn = _normal_speed(q, cs, oa, ob, buf, r, nx, ny)
            lam = (buf[r, 5] - vn) / buf[r, 7]
            new = max(buf[r, 6] + lam, 0.0)  # contacts push, never pull
            lam, buf[r, 6] = new - buf[r, 6], new
            changed = changed or lam != 0.0
            _impulse(q, inv, cs, oa, buf[r, 8], buf[r, 9], -lam * nx, -lam * ny)
            _impulse(q, inv, cs, ob, buf[r, 10], buf[r, 11], lam * nx, lam * ny)
        if not changed:
            break
    worst = 0.0
    for it in range(n_pos + 1):
        if it > 0:
            _collect(q, radius, half, cand, n_cand, cs, moved, buf)
        worst = 0.0
        for k in range(n_cand):
            for r in range(_MAX_PER_PAIR * k, _MAX_PER_PAIR * k + cand[k, 2]):
                worst = max(worst, buf[r, 0])
        if it == n_pos or worst <= slop:
            break
        for k in range(n_cand):
            oa, ob = owner[cand[k, 0]], owner[cand[k, 1]]
            for r in range(_MAX_PER_PAIR * k, _MAX_PER_PAIR * k + cand[k, 2]):
                corr = buf[r, 0] - slop
                if corr <= 0.0:
                    continue
                nx, ny, px, py = buf[r, 1], buf[r, 2], buf[r, 3], buf[r, 4]
                w = _inv_mass_along(q, inv, oa, px, py, nx, ny)
                w += _inv_mass_along(q, inv, ob, px, py, nx, ny)
                if w <= 0.0:
                    continue
                lam = corr / w
                _apply(q, inv, oa, px, py, -lam * nx, -lam * ny, True)
                _apply(q, inv, ob, px, py, lam * nx, lam * ny, True)
                _mark(inv, oa, moved)
                _mark(inv, ob, moved)
        _follow(q, owner, rel, moved)
    _walls(q, radius, half, owner, inv, cp[4])
    _follow(q, owner, rel, moved)
    return worst
