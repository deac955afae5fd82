"""A boat and a block, as numba kernels shared by ``Bridge-v0`` (:mod:`.bridge`) and the fleet
(``multiagent/kernels.py``): the boat's interface against the block's docking face, the magnet's
pull between them, the plastic capture, the carried block rigid with its boat (pose, drag, the
boat's coefficients with the block's added), the pool wall for a free block. The capture
envelope and the magnet's force law are the docking system's (:mod:`.docking`). Model and
sources: ``docs/design/bridge.md``.

Geometry (pool frame, ``z`` down, ``y`` to starboard; the block as in :mod:`.blocks`). The
boat's interface sits on the bow outrigger at ``a = l + L0 + interface_offset_m`` (``P[ARM0]``,
as in :mod:`.docking`). Carried, the block is held self-centred on the interface: centre at body
``(d, 0)``, ``d = a + W/2``, yaw ``psi + pi/2``.

Arguments common to the kernels: ``q, qb (6, N)`` the boats' and the blocks' states ``[x, y,
psi, u, v, r]`` [m, m, rad, m/s, m/s, rad/s] (structure of arrays, column ``i`` the env); ``P``
the docking system's packed array (``DockingParams.pack``); ``D`` the bridge's
(:func:`.bridge_design.pack`). A kernel writes only the arguments its docstring says it writes.
Numba caches a kernel keyed on its own file only: the kernels of :mod:`.bridge` and
``multiagent/kernels.py`` inline these, so touch those files after editing this one.
"""

from __future__ import annotations

import math

from numba import njit

from .bridge_design import HALF_L, HALF_W, M11, M22, M66, NRR, POOL_HALF, XUU, YVV
from .docking import ARM0, HEIGHT, magnet_pull

__all__ = [
    "capture",
    "carried_block_drag",
    "carry_pose",
    "face_centre",
    "horner",
    "interface_point",
    "keep_in_pool",
    "magnet_wrench",
    "pickup_geometry",
    "set_carry_coefficients",
]


@njit(cache=True, error_model="numpy", inline="always")
def _wrap(a):
    return math.atan2(math.sin(a), math.cos(a))


@njit(cache=True, error_model="numpy", inline="always")
def face_centre(bx, by, bpsi, D):
    """The docking face of the block at ``(bx, by, bpsi)`` [m, m, rad]: its centre ``(fx, fy)``
    [m] and outward normal ``(nx, ny)``, pool frame: ``(fx, fy, nx, ny)``."""
    nx, ny = -math.sin(bpsi), math.cos(bpsi)
    return bx + D[HALF_W] * nx, by + D[HALF_W] * ny, nx, ny


@njit(cache=True, error_model="numpy", inline="always")
def interface_point(x, y, psi, phi, l, P):
    """The boat's interface at ``(x, y, psi)`` [m, m, rad] with roll ``phi`` [rad] and
    expansion ``l`` [m]: ``(ix, iy, rx, ry, a, hy)``, its pool-frame position and offset from
    the boat's centre [m], the arm ``a = l + P[ARM0]`` and the roll's lateral shift ``hy`` [m]."""
    c, s = math.cos(psi), math.sin(psi)
    a = l + P[ARM0]
    hy = P[HEIGHT] * math.sin(phi)
    rx, ry = c * a - s * hy, s * a + c * hy
    return x + rx, y + ry, rx, ry, a, hy


@njit(cache=True, error_model="numpy", inline="always")
def pickup_geometry(x, y, psi, u, v, r, phi, theta, l, qb, i, P, D):
    """The interface of the boat at ``(x, y, psi, u, v, r)`` (roll ``phi``, pitch ``theta``
    [rad], expansion ``l`` [m]) against the docking face of block ``qb[:, i]``.

    Returns ``(gap, lat, e, closing, dz, a, hy, ix, iy, fx, fy)``: the gap along the face's
    normal and the lateral offset [m], the yaw error [rad] (0 facing the face), the closing
    speed [m/s] and the vertical offset [m] (the quantities of ``docking.capture_ok``), the arm
    ``a`` and the roll shift ``hy`` [m], the interface and the face centre (pool frame) [m]."""
    pb = qb[2, i]
    fx, fy, nx, ny = face_centre(qb[0, i], qb[1, i], pb, D)
    c, s = math.cos(psi), math.sin(psi)
    ix, iy, rx, ry, a, hy = interface_point(x, y, psi, phi, l, P)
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
def carry_pose(q, i, l, qb, P, D):
    """The carried block, rigid with boat ``i`` of expansion ``l`` [m]: writes its pose and
    velocity ``qb[:, i]`` from the boat's ``q[:, i]``."""
    d = l + P[ARM0] + D[HALF_W]
    c, s = math.cos(q[2, i]), math.sin(q[2, i])
    qb[0, i], qb[1, i] = q[0, i] + c * d, q[1, i] + s * d
    qb[2, i] = _wrap(q[2, i] + 0.5 * math.pi)
    # body frame of the block: its x is the boat's y, its y the boat's -x
    qb[3, i], qb[4, i], qb[5, i] = q[4, i] + q[5, i] * d, -q[3, i], q[5, i]


@njit(cache=True, error_model="numpy", inline="always")
def set_carry_coefficients(coef, base, delta, i, carrying):
    """Writes boat ``i``'s Eq. (18) coefficients ``coef[i] (6, K)``: its own ``base[i]``, plus
    the carried block's ``delta (6, K)`` (:func:`.blocks.carry_delta`) when ``carrying``."""
    for a in range(coef.shape[1]):
        for k in range(coef.shape[2]):
            coef[i, a, k] = base[i, a, k] + (delta[a, k] if carrying else 0.0)


@njit(cache=True, error_model="numpy", inline="always")
def horner(coef, i, a, l):
    """Row ``a`` of the Eq. (18) polynomials ``coef (N, 6, K)`` (highest order first) of boat
    ``i`` at the expansion ``l`` [m] (``a``: 0-2 the masses ``m1, m2, m3``, 3-5 ``X_u, Y_v,
    N_r``)."""
    acc = coef[i, a, 0]
    for k in range(1, coef.shape[2]):
        acc = acc * l + coef[i, a, k]
    return acc


@njit(cache=True, error_model="numpy", inline="always")
def capture(q, i, l, qb, base, P, D):
    """Plastic capture: boat and block continue as one body with the generalised momentum of
    both (in the combined body's diagonal mass, the boat's from ``base (N, 6, K)``), the block
    self-centred on the interface. Writes the boat's velocity ``q[3:6, i]`` and the block's
    state ``qb[:, i]`` (:func:`carry_pose`)."""
    d = l + P[ARM0] + D[HALF_W]
    m1, m2, m3 = horner(base, i, 0, l), horner(base, i, 1, l), horner(base, i, 2, l)
    c, s = math.cos(q[2, i]), math.sin(q[2, i])
    cb, sb = math.cos(qb[2, i]), math.sin(qb[2, i])
    vx, vy = cb * qb[3, i] - sb * qb[4, i], sb * qb[3, i] + cb * qb[4, i]
    U, V = c * vx + s * vy, -s * vx + c * vy  # the block's velocity in the boat's frame
    q[3, i] = (m1 * q[3, i] + D[M22] * U) / (m1 + D[M22])
    q[4, i] = (m2 * q[4, i] + D[M11] * V) / (m2 + D[M11])
    h = m3 * q[5, i] + D[M66] * qb[5, i] + d * D[M11] * V
    q[5, i] = h / (m3 + D[M66] + D[M11] * d * d)
    carry_pose(q, i, l, qb, P, D)


@njit(cache=True, error_model="numpy", inline="always")
def keep_in_pool(qb, i, D):
    """A free block meets the pool wall inelastically (its bounding circle): writes
    ``qb[:, i]`` (position clamped, the velocity into the wall zeroed) where it hits it."""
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


@njit(cache=True, error_model="numpy")
def carried_block_drag(u, v, r, l, P, D):
    """A carried block's quadratic drag, taken at its centre ``l + ARM0 + HALF_W`` ahead of the
    boat's (it rides across the bow), as body-frame forces on the boat ``(X, Y, N)`` [N, N, N m]
    from the boat's ``u, v, r`` [m/s, m/s, rad/s] and expansion ``l`` [m]. Writes nothing."""
    d = l + P[ARM0] + D[HALF_W]
    uk, vk, rk = v + r * d, -u, r
    fxk, fyk = -D[XUU] * abs(uk) * uk, -D[YVV] * abs(vk) * vk
    return -fyk, fxk, -D[NRR] * abs(rk) * rk + d * fxk


@njit(cache=True, error_model="numpy")
def magnet_wrench(psi, gap, lat, a, hy, fx, fy, mb, xb, yb, pb, P, D, dt):
    """The magnet's pull between a boat's interface and a block's face over one step of ``dt``
    [s], capped at ``2 mu d / dt^2`` (``mu`` the reduced mass from the boat's ``m1`` ``mb`` [kg]
    and the block's, ``d`` the distance). ``psi``: the boat's heading [rad]; ``gap, lat, a, hy,
    fx, fy``: :func:`pickup_geometry`'s; ``xb, yb, pb``: the block's pose [m, m, rad].

    Returns ``(pulled, X, Y, N, Xb, Yb, Nb)``: 1.0 when there is a pull, the body-frame wrench
    on the boat and the opposite one on the block (at the face's contact point) [N, N, N m].
    Writes nothing."""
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
