"""Fast batched RK4 step of the paper model (Eqs. 6, 8-16) and of the richer plant, in numba.

The arithmetic is that of :func:`.fossen.step_reference` (tests hold the two equal to 1e-12
relative; they agree to ~2e-15), rearranged for speed: boats go through in blocks of
:data:`BLOCK` lanes of one flat work buffer whose rows sit at compile-time offsets, so that LLVM
proves them disjoint and vectorises the loop (even when ``out`` is ``q``); ``sin``/``cos`` come
from a branch-free polynomial (:func:`.trig.sincos`), as libm calls do not vectorise; the masses
are divided out once per step, not once per RK stage. ``docs/design/kernels.md`` has the layout,
the error of ``sincos``, the caching, the threading and measured speeds.

Entry points (none checks its inputs; ``dynamics.step`` is the checked one):

* :func:`paper_step_soa` - the envs' kernel: state ``(6, N)``, forces ``(4, N)``, written into a
  preallocated ``out`` (may be ``q``); :func:`paper_step_soa_parallel` is the same over numba's
  threads (opt-in).
* :func:`paper_step_aos` - the same on rows ``(N, 6)`` / ``(N, 4)`` (used by ``dynamics.step``).
* :func:`plant_step_soa`, :func:`plant_step_aos` - with ``tau_ext``, ``current``, ``quad_drag``.
* :func:`paper_step_single` - one boat, the lowest-latency path (a jitted function);
  :func:`paper_step_single_into` the same into a given ``out`` (used by ``dynamics.step``).
* :func:`coefficients` - a ``TransBoatParams`` as the ``(coef, L0)`` pair the kernels take.

One control step of the composed plant (thrust lag, waves, current, drag, roll and pitch) is
:mod:`.composed`, which runs this module's block machinery (``hydro``, ``plant_block``, the
work buffer's rows) on a longer buffer.

The batched entry points are thin Python functions over one compiled loop, :func:`_drive`, so
all layouts and both models cost one compilation (~3-6 s on first use, then loaded from numba's
disk cache in ~0.3 s); the call costs ~1.5 us. Broadcasting: every per-boat input has a boat
axis of length ``N`` or ``1`` (shared); ``N`` is taken from ``out``. All arrays float64,
C-contiguous and writeable (numba compiles a new version for each other layout or a read-only
array). Each batched kernel returns the number of boats whose new state is not finite (0
normally), which costs ~2% to count.

numba compiles a jitted callee into its caller's disk-cache entry but keys that entry on the
caller's file alone; :mod:`transboat_gym.kernel_cache` (run at ``import transboat_gym``) keys
it on every package file this module imports as well, and removes entries whose sources changed
(``docs/design/kernels.md``, "Caching and compile time").
"""

from __future__ import annotations

import weakref

import numba
import numpy as np
from numba import njit, prange

from .jit import INLINE, OPTS
from .params import TransBoatParams
from .trig import sincos

__all__ = [
    "BLOCK",
    "ROWS",
    "ROW_CUR",
    "ROW_DQ",
    "ROW_F",
    "ROW_H",
    "ROW_L",
    "ROW_OUT",
    "ROW_Q",
    "ROW_TAU",
    "cached_coefficients",
    "coefficients",
    "gather",
    "hydro",
    "paper_step_aos",
    "paper_step_single",
    "paper_step_single_into",
    "paper_step_soa",
    "paper_step_soa_parallel",
    "plant_block",
    "plant_step_aos",
    "plant_step_soa",
    "scatter",
]


# ---------------------------------------------------------------------------- one boat, Eq. (14)
# Eq. (9) divided through by M: u_dot = X/m1 + (m2/m1) v r - (Xu/m1) u, and so on. The per-boat
# ratios are formed once per step (not once per RK stage), saving a quarter of the rates' work;
# it moves the result by a few ulps against fossen.nu_dot's (X + m2 v r - Xu u) / m1.
@njit(**INLINE)
def _scaled(m1, m2, m3, Xu, Yv, Nr):
    """``(1/m1, 1/m2, 1/m3, m2/m1, Xu/m1, m1/m2, Yv/m2, (m2 - m1)/m3, Nr/m3)``."""
    i1, i2, i3 = 1.0 / m1, 1.0 / m2, 1.0 / m3
    return i1, i2, i3, m2 * i1, Xu * i1, m1 * i2, Yv * i2, (m2 - m1) * i3, Nr * i3


@njit(**INLINE)
def _paper_rates(psi, u, v, r, p):
    """``(x_dot, y_dot, u_dot, v_dot, r_dot)`` of Eqs. (8)-(9); ``psi_dot = r``.

    ``p = (X/m1, Y/m2, N/m3, m2/m1, Xu/m1, m1/m2, Yv/m2, (m2 - m1)/m3, Nr/m3)``.
    """
    X, Y, N, a1, b1, a2, b2, a3, b3 = p
    s, c = sincos(psi)
    return (
        c * u - s * v,
        s * u + c * v,
        X + a1 * v * r - b1 * u,
        Y - a2 * u * r - b2 * v,
        N - a3 * u * v - b3 * r,
    )


@njit(**INLINE)
def _plant_rates(psi, u, v, r, p):
    """:func:`_paper_rates` plus current ``(Vx, Vy)`` and drag ``(X_uu/m1, Y_vv/m2, N_rr/m3)``."""
    X, Y, N, a1, b1, a2, b2, a3, b3, Vx, Vy, dx, dy, dn = p
    s, c = sincos(psi)
    ur = u - (c * Vx + s * Vy)  # nu_r = nu - R(psi)^T [Vx, Vy, 0]; kinematics keep nu
    vr = v - (-s * Vx + c * Vy)
    return (
        c * u - s * v,
        s * u + c * v,
        X + a1 * vr * r - b1 * ur - dx * abs(ur) * ur,
        Y - a2 * ur * r - b2 * vr - dy * abs(vr) * vr,
        N - a3 * ur * vr - b3 * r - dn * abs(r) * r,
    )


def _make_rk4(rates):
    """Classical RK4 of ``rates`` with ``p`` (forces, parameters) held over ``dt``.

    Built per model rather than taking ``rates`` as an argument: numba cannot cache a function
    that passes a function object. Inlined by numba (a call left in a loop stops the
    vectoriser); ``sincos`` is small enough for LLVM to inline.
    """

    @njit(**INLINE)
    def rk4(x, y, psi, u, v, r, p, dt):
        h = 0.5 * dt
        ax, ay, au, av, ar = rates(psi, u, v, r, p)
        r2 = r + h * ar  # x and y do not enter the rates: only psi, u, v, r are staged
        bx, by, bu, bv, br = rates(psi + h * r, u + h * au, v + h * av, r2, p)
        r3 = r + h * br
        cx, cy, cu, cv, cr = rates(psi + h * r2, u + h * bu, v + h * bv, r3, p)
        r4 = r + dt * cr
        dx, dy, du, dv, dr = rates(psi + dt * r3, u + dt * cu, v + dt * cv, r4, p)
        w = dt / 6.0
        return (
            x + w * (ax + 2.0 * bx + 2.0 * cx + dx),
            y + w * (ay + 2.0 * by + 2.0 * cy + dy),
            psi + w * (r + 2.0 * r2 + 2.0 * r3 + r4),
            u + w * (au + 2.0 * bu + 2.0 * cu + du),
            v + w * (av + 2.0 * bv + 2.0 * cv + dv),
            r + w * (ar + 2.0 * br + 2.0 * cr + dr),
        )

    return rk4


_paper_rk4 = _make_rk4(_paper_rates)
_plant_rk4 = _make_rk4(_plant_rates)


# ---------------------------------------------------------------------------- block machinery
#: Boats per block: the work buffer (34 rows of BLOCK float64, 34 KiB) stays in L1.
BLOCK = 128
# Row offsets in the work buffer. Being compile-time constants is what lets LLVM prove the rows
# disjoint and vectorise: a loop over rows of distinct runtime arrays is not vectorised.
# Public, with ROWS, gather, scatter, hydro and plant_block: composed.py's buffer extends this.
ROW_Q, ROW_F, ROW_L = 0, 6 * BLOCK, 10 * BLOCK  # gathered q (6), f (4) if not read in place; L
ROW_H = 11 * BLOCK  # m1, m2, m3, Xu, Yv, Nr (Horner), then the 9 rows of _scaled
ROW_TAU, ROW_CUR, ROW_DQ = 20 * BLOCK, 23 * BLOCK, 25 * BLOCK  # plant: tau_ext 3, current 2, D_q 3
ROW_OUT = 28 * BLOCK  # the new q (6 rows)
ROWS = 34


# Loops below index from 0 (views) or with unsigned offsets, so that numba's negative-index
# wraparound folds away: a select left in an address stops the vectoriser.
@njit(**OPTS)
def gather(src, aos, s0, nb, dst):
    """Boats ``s0 .. s0 + nb`` of ``src`` into lanes ``0 .. nb`` of the rows of ``dst``.

    ``src`` is ``(., rows)`` if ``aos`` else ``(rows, .)``; a single boat is broadcast.
    """
    nrows = src.shape[1] if aos else src.shape[0]
    if (src.shape[0] if aos else src.shape[1]) == 1:
        for k in range(nrows):
            val = src[0, k] if aos else src[k, 0]
            for j in range(nb):
                dst[k * BLOCK + j] = val
    elif aos:
        blk = src[s0 : s0 + nb]
        for k in range(nrows):
            for j in range(nb):
                dst[k * BLOCK + j] = blk[j, k]
    else:
        for k in range(nrows):
            row = src[k, s0 : s0 + nb]
            for j in range(nb):
                dst[k * BLOCK + j] = row[j]


@njit(**OPTS)
def scatter(w, aos, s0, nb, out):
    """The new state, lanes ``0 .. nb``, into boats ``s0 ..`` of ``out``."""
    if aos:
        blk = out[s0 : s0 + nb]
        for j in range(nb):
            for k in range(6):
                blk[j, k] = w[ROW_OUT + k * BLOCK + j]
    else:
        for k in range(6):
            row = out[k, s0 : s0 + nb]
            for j in range(nb):
                row[j] = w[ROW_OUT + k * BLOCK + j]


@njit(**OPTS)
def hydro(coef, l, L0, s0, nb, w):
    """Eq. (18) by Horner, ``coef (P, 6, K)`` with ``P`` in {1, N}, ``l (1 | N,)``; then _scaled."""
    if l.shape[0] == 1:
        for j in range(nb):
            w[ROW_L + j] = l[0]
    else:
        ls = l[s0 : s0 + nb]
        for j in range(nb):
            w[ROW_L + j] = ls[j]
    for a in range(6):
        row = w[ROW_H + a * BLOCK : ROW_H + (a + 1) * BLOCK]
        if coef.shape[0] == 1:
            c0 = coef[0, a, 0]
            for j in range(nb):
                row[j] = c0
            for k in range(1, coef.shape[2]):
                ck = coef[0, a, k]
                for j in range(nb):
                    row[j] = row[j] * w[ROW_L + j] + ck
        else:  # one polynomial per boat: strided loads, still one vector loop per power
            cs = coef[s0 : s0 + nb]
            for j in range(nb):
                row[j] = cs[j, a, 0]
            for k in range(1, coef.shape[2]):
                for j in range(nb):
                    row[j] = row[j] * w[ROW_L + j] + cs[j, a, k]
    for j in range(nb):
        i1, i2, i3, a1, b1, a2, b2, a3, b3 = _scaled(
            w[ROW_H + j],
            w[ROW_H + BLOCK + j],
            w[ROW_H + 2 * BLOCK + j],
            w[ROW_H + 3 * BLOCK + j],
            w[ROW_H + 4 * BLOCK + j],
            w[ROW_H + 5 * BLOCK + j],
        )
        w[ROW_H + j], w[ROW_H + BLOCK + j], w[ROW_H + 2 * BLOCK + j] = i1, i2, i3
        w[ROW_H + 3 * BLOCK + j], w[ROW_H + 4 * BLOCK + j], w[ROW_H + 5 * BLOCK + j] = a1, b1, a2
        w[ROW_H + 6 * BLOCK + j], w[ROW_H + 7 * BLOCK + j], w[ROW_H + 8 * BLOCK + j] = b2, a3, b3
        w[ROW_L + j] = w[ROW_L + j] + L0


@njit(**INLINE)
def _forces(f, k, w, j):
    """``tau = E(L) f`` (Eq. 6) of boat ``k`` of ``f (4, .)``, lane ``j``; and the scaled rows."""
    f1, f2, f3, f4 = f[0, k], f[1, k], f[2, k], f[3, k]
    return (
        f2 + f4,
        f1 + f3,
        w[ROW_L + j] * (f3 + f4 - f1 - f2),
        w[ROW_H + j],
        w[ROW_H + BLOCK + j],
        w[ROW_H + 2 * BLOCK + j],
    )


@njit(**INLINE)
def _params(X, Y, N, w, j):
    """``p`` of :func:`_paper_rates` for lane ``j`` from the body force ``tau = (X, Y, N)``."""
    return (
        X * w[ROW_H + j],
        Y * w[ROW_H + BLOCK + j],
        N * w[ROW_H + 2 * BLOCK + j],
        w[ROW_H + 3 * BLOCK + j],
        w[ROW_H + 4 * BLOCK + j],
        w[ROW_H + 5 * BLOCK + j],
        w[ROW_H + 6 * BLOCK + j],
        w[ROW_H + 7 * BLOCK + j],
        w[ROW_H + 8 * BLOCK + j],
    )


@njit(**INLINE)
def _store(w, j, new):
    """The new state into lane ``j`` of the ``ROW_OUT`` rows; 1 if it is not finite, else 0."""
    x, y, psi, u, v, r = new
    w[ROW_OUT + j], w[ROW_OUT + BLOCK + j], w[ROW_OUT + 2 * BLOCK + j] = x, y, psi
    w[ROW_OUT + 3 * BLOCK + j], w[ROW_OUT + 4 * BLOCK + j], w[ROW_OUT + 5 * BLOCK + j] = u, v, r
    t = x + y + psi + u + v + r  # non-finite if any entry is (or, harmlessly, on overflow)
    return (t - t) != 0.0


@njit(**OPTS)
def _paper_block(q, q0, f, f0, w, nb, dt):
    """One RK4 step of lanes ``0 .. nb``: boats ``q0 ..`` of ``q (6, .)``, ``f0 ..`` of ``f``.

    ``q``/``f`` are the caller's SoA arrays or views of the work buffer. Writes the new state
    to the ``ROW_OUT`` rows and returns how many boats became non-finite.
    """
    bad = 0
    q0, f0 = np.uint64(q0), np.uint64(f0)
    for j in range(np.uint64(nb)):
        i = q0 + j
        X, Y, N, _, _, _ = _forces(f, f0 + j, w, j)
        p = _params(X, Y, N, w, j)
        new = _paper_rk4(q[0, i], q[1, i], q[2, i], q[3, i], q[4, i], q[5, i], p, dt)
        bad += _store(w, j, new)
    return bad


@njit(**OPTS)
def plant_block(q, q0, f, f0, w, nb, dt):
    """:func:`_paper_block` with ``tau_ext``, ``current`` and ``quad_drag`` from their rows."""
    bad = 0
    q0, f0 = np.uint64(q0), np.uint64(f0)
    for j in range(np.uint64(nb)):
        i = q0 + j
        X, Y, N, i1, i2, i3 = _forces(f, f0 + j, w, j)
        X, Y, N = X + w[ROW_TAU + j], Y + w[ROW_TAU + BLOCK + j], N + w[ROW_TAU + 2 * BLOCK + j]
        p = (
            *_params(X, Y, N, w, j),
            w[ROW_CUR + j],
            w[ROW_CUR + BLOCK + j],
            w[ROW_DQ + j] * i1,
            w[ROW_DQ + BLOCK + j] * i2,
            w[ROW_DQ + 2 * BLOCK + j] * i3,
        )
        new = _plant_rk4(q[0, i], q[1, i], q[2, i], q[3, i], q[4, i], q[5, i], p, dt)
        bad += _store(w, j, new)
    return bad


@njit(**OPTS)
def _drive(q, f, l, dt, coef, L0, tau_ext, current, quad_drag, out, aos, plant, b0, b1):
    """Blocks ``b0 .. b1`` of a batched step: the one compiled loop behind every batched kernel.

    ``aos`` selects rows ``(N, 6)`` over columns ``(6, N)`` for ``q, f, out`` and the extras;
    ``plant`` adds the extras (otherwise unread). Returns the number of non-finite new states.
    """
    n = out.shape[0] if aos else out.shape[1]
    w = np.empty(ROWS * BLOCK)
    wq, wf = w[ROW_Q:ROW_F], w[ROW_F:ROW_L]
    wt, wc, wd = w[ROW_TAU:ROW_CUR], w[ROW_CUR:ROW_DQ], w[ROW_DQ:ROW_OUT]
    # SoA inputs with a column per boat are read in place; rows and shared boats are gathered
    q_direct = not aos and q.shape[1] == n
    f_direct = not aos and f.shape[1] == n
    shared = coef.shape[0] == 1 and l.shape[0] == 1
    bad = 0
    # No constant arguments in the calls below: numba compiles a separate version of a callee
    # for each constant it is passed, which doubled the compile time.
    for b in range(b0, b1):
        s0 = b * BLOCK
        nb = min(BLOCK, n - s0)
        if not shared or b == b0:  # shared: the same hydrodynamic rows for every block
            hydro(coef, l, L0, s0, BLOCK if shared else nb, w)
        qs, q0 = q, s0
        if not q_direct:
            gather(q, aos, s0, nb, wq)
            qs, q0 = wq.reshape((6, BLOCK)), 0
        fs, f0 = f, s0
        if not f_direct:
            gather(f, aos, s0, nb, wf)
            fs, f0 = wf.reshape((4, BLOCK)), 0
        if plant:
            gather(tau_ext, aos, s0, nb, wt)
            gather(current, aos, s0, nb, wc)
            gather(quad_drag, aos, s0, nb, wd)
            bad += plant_block(qs, q0, fs, f0, w, nb, dt)
        else:
            bad += _paper_block(qs, q0, fs, f0, w, nb, dt)
        scatter(w, aos, s0, nb, out)
    return bad


def _nblocks(n: int) -> int:
    return (n + BLOCK - 1) // BLOCK


# ---------------------------------------------------------------------------- entry points
def paper_step_soa(q, f, l, dt, coef, L0, out) -> int:
    """One RK4 step of the paper model for ``N`` boats in structure-of-arrays layout.

    Args:
        q: state ``(6, N | 1)``, rows ``[x, y, psi, u, v, r]`` [m, m, rad, m/s, m/s, rad/s].
        f: thruster forces ``(4, N | 1)`` [N].
        l: expansion ``(N | 1,)`` [m] (not range-checked here).
        dt: step [s].
        coef: the polynomials of Eq. (18), ``(N | 1, 6, K)``: ``coef[n, i, k]`` is the
            coefficient of ``l^(K-1-k)`` of ``HYDRO_NAMES[i]`` for boat ``n`` (highest order
            first), as :func:`coefficients` gives them.
        L0: thruster offset [m], ``L = l + L0``.
        out: ``(6, N)``, written; may be ``q`` itself (in-place update).

    All arrays float64, C-contiguous, nothing checked. Returns the number of boats whose new
    state has a NaN or inf (0 normally).
    """
    return _drive(q, f, l, dt, coef, L0, f, f, f, out, False, False, 0, _nblocks(out.shape[1]))


def paper_step_aos(q, f, l, dt, coef, L0, out) -> int:
    """:func:`paper_step_soa` on rows: ``q (N | 1, 6)``, ``f (N | 1, 4)``, ``out (N, 6)``."""
    return _drive(q, f, l, dt, coef, L0, f, f, f, out, True, False, 0, _nblocks(out.shape[0]))


def plant_step_soa(q, f, l, dt, coef, L0, tau_ext, current, quad_drag, out) -> int:
    """:func:`paper_step_soa` plus the richer plant's terms, as in :func:`.fossen.qdot`.

    ``tau_ext (3, N | 1)`` body-frame force [N, N, N m] added to ``E(L) f``; ``current
    (2, N | 1)`` the water's inertial velocity [m/s]; ``quad_drag (3, N | 1)`` ``[X_uu, Y_vv,
    N_rr]`` [kg/m, kg/m, kg m^2]. Zeros give the paper model.
    """
    n = out.shape[1]
    return _drive(
        q, f, l, dt, coef, L0, tau_ext, current, quad_drag, out, False, True, 0, _nblocks(n)
    )


def plant_step_aos(q, f, l, dt, coef, L0, tau_ext, current, quad_drag, out) -> int:
    """:func:`plant_step_soa` on rows: extras ``(N | 1, 3)``, ``(N | 1, 2)``, ``(N | 1, 3)``."""
    n = out.shape[0]
    return _drive(
        q, f, l, dt, coef, L0, tau_ext, current, quad_drag, out, True, True, 0, _nblocks(n)
    )


def paper_step_soa_parallel(q, f, l, dt, coef, L0, out) -> int:
    """:func:`paper_step_soa` split over ``numba.get_num_threads()`` threads (opt-in).

    Pays above ~4096 boats. Compiled on its first call (~10 s, then cached). Uses numba's
    threading layer, which can oversubscribe or clash with another pool in the same process
    (torch's OpenMP): keep to the single-thread kernel there.
    """
    nblk = _nblocks(out.shape[1])
    return _drive_parallel(q, f, l, dt, coef, L0, out, max(1, min(numba.get_num_threads(), nblk)))


@njit(parallel=True, **OPTS)
def _drive_parallel(q, f, l, dt, coef, L0, out, nch):
    nblk = (out.shape[1] + BLOCK - 1) // BLOCK
    bad = 0
    for t in prange(nch):
        b0, b1 = t * nblk // nch, (t + 1) * nblk // nch
        bad += _drive(q, f, l, dt, coef, L0, f, f, f, out, False, False, b0, b1)
    return bad


@njit(**INLINE)
def _single_rk4(q, f, l, dt, coef, L0):
    """The new state of one boat as six floats: Eq. (18) by Horner, Eq. (6), then the RK4."""
    h = np.empty(6)
    for a in range(6):
        acc = coef[a, 0]
        for k in range(1, coef.shape[1]):
            acc = acc * l + coef[a, k]
        h[a] = acc
    i1, i2, i3, a1, b1, a2, b2, a3, b3 = _scaled(h[0], h[1], h[2], h[3], h[4], h[5])
    f1, f2, f3, f4 = f[0], f[1], f[2], f[3]
    X, Y, N = f2 + f4, f1 + f3, (l + L0) * (f3 + f4 - f1 - f2)
    p = (X * i1, Y * i2, N * i3, a1, b1, a2, b2, a3, b3)
    return _paper_rk4(q[0], q[1], q[2], q[3], q[4], q[5], p, dt)


@njit(**OPTS)
def paper_step_single(q, f, l, dt, coef, L0):
    """One boat, lowest latency: ``q (6,)``, ``f (4,)``, ``l`` float, ``coef (6, K)``.

    ``coef = coefficients(params)[0][0]`` for shared parameters.

    Returns the new state ``(6,)``, the same numbers as the batched kernels.
    """
    out = np.empty(6)
    out[0], out[1], out[2], out[3], out[4], out[5] = _single_rk4(q, f, l, dt, coef, L0)
    return out


@njit(**OPTS)
def paper_step_single_into(q, f, l, dt, coef, L0, out):
    """:func:`paper_step_single` written into ``out (6,)``; returns True if the new state is not
    finite (or, harmlessly, overflows when summed), else False. Faster than returning the array
    (no array to box, and the finiteness comes with it): ``dynamics.step``'s one-boat path."""
    x, y, psi, u, v, r = _single_rk4(q, f, l, dt, coef, L0)
    out[0], out[1], out[2], out[3], out[4], out[5] = x, y, psi, u, v, r
    t = x + y + psi + u + v + r
    return (t - t) != 0.0


# ---------------------------------------------------------------------------- parameters
_CACHE: weakref.WeakKeyDictionary[TransBoatParams, tuple] = weakref.WeakKeyDictionary()
_LAST: list = [None, None]  # the last parameters looked up, and their entry: the common case


def cached_coefficients(params: TransBoatParams) -> tuple[np.ndarray, float, tuple[int, ...]]:
    """``(coef, L0, batch_shape)`` of ``params``: :func:`coefficients` and the parameters'
    ``batch_shape``, computed once per (frozen) object and shared (never write to ``coef``)."""
    if _LAST[0] is params:
        return _LAST[1]
    entry = _CACHE.get(params)
    if entry is None:
        mat = params.coefficient_matrix()  # batch_shape + (6, K)
        coef = np.ascontiguousarray(mat.reshape(-1, *mat.shape[-2:]))
        entry = (coef, params.thruster_offset_m, params.batch_shape)
        _CACHE[params] = entry
    _LAST[0], _LAST[1] = params, entry
    return entry


def coefficients(params: TransBoatParams) -> tuple[np.ndarray, float]:
    """``(coef, L0)`` for the kernels: ``coef (P, 6, K)`` C-contiguous, ``P = prod(batch_shape)``.

    Cached per parameter object (they are frozen): the array is shared, never write to it.
    """
    coef, L0, _ = cached_coefficients(params)
    return coef, L0
