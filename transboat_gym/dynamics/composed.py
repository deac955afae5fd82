"""One control step of the composed plant (``plant.plant_step``) for many boats, in numba.

``plant.plant_step`` (thrust lag, waves, current, quadratic drag, roll and pitch, ``substeps``
sub-steps per control step) runs compiled: :func:`composed_step` does every sub-step of every
boat in one call; :func:`plant_constants` with :func:`constants_array`, and
:func:`pack_components`, form its inputs once per config and per wave realisation. The numpy
loop in ``plant.py`` stays the readable definition (``plant_step(..., fast=False)``);
``tests/dynamics/test_plant_fast.py`` holds the two equal. Layout, accuracy, measured speeds:
``docs/design/kernels.md``, "The composed plant".

Boats go through in blocks of :data:`.kernels.BLOCK` lanes, in a work buffer that begins as
:mod:`.kernels`' (so that its ``hydro`` and ``plant_block``, the plant RK4, run on it
unchanged) and goes on with this module's rows; numba inlines them (and :func:`.trig.sincos`)
into this module's cache entries, which :mod:`transboat_gym.kernel_cache` keys on those files.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from .jit import INLINE, OPTS
from .kernels import (
    BLOCK,
    ROW_CUR,
    ROW_DQ,
    ROW_F,
    ROW_L,
    ROW_OUT,
    ROW_Q,
    ROW_TAU,
    ROWS,
    gather,
    hydro,
    plant_block,
    scatter,
)
from .trig import sincos

__all__ = [
    "CHUNK",
    "WAVE_PACK_ROWS",
    "PlantConstants",
    "composed_step",
    "constants_array",
    "pack_components",
    "plant_constants",
]

# The numpy formulas of thrusters.py, wave_loads.py, attitude.py and current.py written out per
# boat. Boats go through in blocks of BLOCK lanes as in kernels.py; the work buffer is the one of
# kernels._drive (so that kernels.hydro and kernels.plant_block run on it unchanged) followed
# by the rows below. Lane loops (thrusters, current, RK4, roll and pitch)
# vectorise over boats; the wave loads vectorise over one boat's components instead, in chunks
# of CHUNK lanes, so that a single boat in a 40-component sea is as fast per boat as a fleet.

#: Wave components per chunk of the per-boat component loop.
CHUNK = 64
_THR = ROWS * BLOCK  # actual thrust (4 rows)
_FC = _THR + 4 * BLOCK  # command clipped to the limits (4)
_ATT = _FC + 4 * BLOCK  # [phi, p, theta, q] (4)
_TIME = _ATT + 4 * BLOCK  # time at the start of the control step (1)
_DRIFT = _TIME + BLOCK  # mean wave drift (3)
_TEXT = _DRIFT + 3 * BLOCK  # the caller's tau_ext (3)
_HEEL = _TEXT + 3 * BLOCK  # wave roll and pitch moments of the sub-step (2)
_OSC = _HEEL + 2 * BLOCK  # per axis (roll, pitch) 7 rows: K, s, wd, w^2, exp(-s h), cos, sin
_RES = _OSC + 14 * BLOCK  # CHUNK-lane rows: the per-component results (5)
_TMP = _RES + 5 * CHUNK  # and the intermediates between the passes of the component loop (20)
_PLANT_WORK = _TMP + 20 * CHUNK

#: Rows of the wave pack that :func:`composed_step` takes (:func:`pack_components`), per
#: component: the realisation, then what wave_loads.py derives from it once per field and hull
#: (``horiz`` is ``-rho g C_M d0``, ``rho_g_sb`` is ``rho g P(-T)``, ``lever`` is
#: ``(KG - T) - d1/d0``, ``drift_scale`` is ``0.5 rho g a^2``, ``reflection`` is ``R``).
WAVE_PACK_ROWS = (
    "amplitude_m", "omega_rad_s", "wavenumber_rad_m", "phase_rad", "direction_rad",
    "cos_direction", "sin_direction", "horiz", "rho_g_sb", "lever", "drift_scale", "reflection",
)  # fmt: skip


class PlantConstants(NamedTuple):
    """The scalars :func:`composed_step` reads of the hull, roll and pitch and the current
    (``hc``, from :func:`plant_constants`): each the sub-expression attitude.py, wave_loads.py and
    current.py form of them, formed the same way. It crosses into :func:`composed_step` as the
    flat array :func:`constants_array` makes of it (numba types a tuple argument in Python, ~5 us
    a call for this one; an array's type is read in ~0.1 us), and :func:`_constants` rebuilds
    it inside, where its fields are struct members, as cheap to read as the array's entries.

    Attributes (SI units; ``Hull`` lengths ``main_length``, ``main_width``, ``radial``,
    ``tangential`` [m] and their halves ``half_*``):
        main_area, outrigger_area: waterplane areas [m^2]. rho_g: ``rho g`` [N/m^3].
        v_gm: ``V (KB - KG)`` [m^4]. mc_k2: ``m_c k^2`` [kg m^2] of the central mass.
        outrigger_mass: ``m_o`` [kg]. radial2_12, tangential2_6: ``r^2/12``, ``2 t^2/12`` [m^2].
        one_plus_added: ``1 +`` added-inertia ratio. zeta, sqrt_1_zeta2: damping ratio and
        ``sqrt(1 - zeta^2)``. heel_lever: thrust heel lever [m].
        area, own_roll, own_pitch: per waterplane rectangle (``hull.patches``' order), its area
        [m^2] and its own second moments about the roll and pitch axes [m^4].
        current_vx, current_vy: uniform current [m/s]; shear_xx .. shear_yy: its gradient
        [1/s]; modulation, modulation_period: its relative modulation and period [s].
    """

    half_main_length: float
    half_main_width: float
    half_radial: float
    half_tangential: float
    main_length: float
    main_width: float
    radial: float
    tangential: float
    main_area: float
    outrigger_area: float
    rho_g: float
    v_gm: float
    mc_k2: float
    outrigger_mass: float
    radial2_12: float
    tangential2_6: float
    one_plus_added: float
    zeta: float
    sqrt_1_zeta2: float
    heel_lever: float
    area: tuple[float, float, float, float, float]
    own_roll: tuple[float, float, float, float, float]
    own_pitch: tuple[float, float, float, float, float]
    current_vx: float
    current_vy: float
    shear_xx: float
    shear_xy: float
    shear_yx: float
    shear_yy: float
    modulation: float
    modulation_period: float


_TWO_PI = 2.0 * math.pi
_SIXTH, _THIRTIETH, _THIRD = 1.0 / 6.0, 1.0 / 30.0, 1.0 / 3.0


def plant_constants(hull, attitude, current) -> PlantConstants:
    """The :class:`PlantConstants` of :func:`composed_step` from a ``hull.Hull``, an
    ``attitude.AttitudeParams`` (or ``None``) and a ``current.Current`` (or ``None``).

    Each entry is the sub-expression attitude.py and wave_loads.py form from these scalars, formed
    the same way (so that the kernel's arithmetic is theirs). ``attitude`` is not checked here.
    """
    from .water import GRAVITY  # numpy-only module; kept out of this module's import

    m, w = hull.main_length_m, hull.main_width_m
    r, t = hull.outrigger_radial_m, hull.outrigger_tangential_m
    T, V = hull.draft_m, hull.displacement_m3
    _, sizes = hull.patches(0.0)
    area = sizes[:, 0] * sizes[:, 1]
    own = area * sizes[:, ::-1].T ** 2 / 12.0  # as attitude._waterplane_inertia
    att = attitude
    m_o = 0.0 if att is None else att.outrigger_mass_kg
    zeta = 0.0 if att is None else att.damping_ratio
    values = {
        "half_main_length": 0.5 * m, "half_main_width": 0.5 * w,
        "half_radial": 0.5 * r, "half_tangential": 0.5 * t,
        "main_length": m, "main_width": w, "radial": r, "tangential": t,
        "main_area": m * w, "outrigger_area": r * t,
        "rho_g": hull.water_density_kg_m3 * GRAVITY,
        "v_gm": V * (0.5 * T - hull.cog_height_m),
        "mc_k2": 0.0 if att is None else (hull.mass_kg - 4.0 * m_o) * att.main_gyradius_m**2,
        "outrigger_mass": m_o,
        "radial2_12": r * r / 12.0,
        "tangential2_6": 2.0 * t * t / 12.0,
        "one_plus_added": 1.0 if att is None else 1.0 + att.added_inertia_ratio,
        "zeta": zeta,
        "sqrt_1_zeta2": math.sqrt(1.0 - zeta * zeta),
        "heel_lever": 0.0 if att is None else att.thrust_heel_lever_m,
    }  # fmt: skip
    if current is not None:
        (values["current_vx"], values["current_vy"]) = current.velocity_mps
        g = current.shear_per_s
        values.update(shear_xx=g[0, 0], shear_xy=g[0, 1], shear_yx=g[1, 0], shear_yy=g[1, 1])
        values.update(modulation=current.modulation, modulation_period=current.modulation_period_s)
    else:
        values.update(modulation_period=1.0)
    rows = {"area": area, "own_roll": own[0], "own_pitch": own[1]}
    return PlantConstants(
        **{
            name: tuple(float(x) for x in rows[name])
            if name in rows
            else float(values.get(name, 0.0))
            for name in PlantConstants._fields
        }
    )


def constants_array(hc: PlantConstants) -> np.ndarray:
    """``hc`` as the float64 vector :func:`composed_step` takes: its fields in order, each
    5-tuple expanded in place (:func:`_constants` reads it back)."""
    flat: list[float] = []
    for value in hc:
        flat.extend(value if isinstance(value, tuple) else (value,))
    return np.array(flat, dtype=np.float64)


@njit(**INLINE)
def _constants(a):
    """:func:`constants_array`'s vector back as a :class:`PlantConstants` (inside the kernel)."""
    return PlantConstants(
        a[0], a[1], a[2], a[3], a[4], a[5], a[6], a[7], a[8], a[9],
        a[10], a[11], a[12], a[13], a[14], a[15], a[16], a[17], a[18], a[19],
        (a[20], a[21], a[22], a[23], a[24]),
        (a[25], a[26], a[27], a[28], a[29]),
        (a[30], a[31], a[32], a[33], a[34]),
        a[35], a[36], a[37], a[38], a[39], a[40], a[41], a[42],
    )  # fmt: skip


def pack_components(rows) -> np.ndarray:
    """The wave pack of :func:`composed_step` from the :data:`WAVE_PACK_ROWS` arrays, each
    ``(W, J)``: ``(W, ceil(J / CHUNK), 12, CHUNK)``, zero-padded. Chunk by chunk the rows then
    lie at compile-time distances, so the component loops read them in place, vectorised."""
    rows = np.broadcast_arrays(*rows)
    W, J = rows[0].shape
    nch = max(1, -(-J // CHUNK))
    pack = np.zeros((W, 12, nch * CHUNK))
    for r, row in enumerate(rows):
        pack[:, r, :J] = row
    return np.ascontiguousarray(pack.reshape(W, 12, nch, CHUNK).transpose(0, 2, 1, 3))


@njit(**INLINE)
def _sinc_pair(u, inv):
    """``sin(u)/u`` and ``(u cos u - sin u)/u^2`` with their series near 0 (wave_loads._sinc_pair),
    given ``inv = 1/u``. Divisions are multiplications by reciprocals here (a vector division
    costs ~10 multiplications): an ulp or two from numpy's quotients."""
    small = abs(u) < 1e-3
    us = 1.0 if small else u
    iu = 1.0 if small else inv
    sn, cs = sincos(us)
    u2 = u * u
    S = (1.0 - u2 * _SIXTH) if small else sn * iu
    dS = (u * (u2 * _THIRTIETH - _THIRD)) if small else (us * cs - sn) * (iu * iu)
    return S, dS


# The component loop in three passes over L1-resident rows, each vectorised over components.
# They run as fast as one fused loop (measured; both are bound by the FP work of the nine
# sincos per component, ~37 vector operations each) and read more easily. Rows of _TMP: 0-3
# kx, ky, a cos(theta), a sin(theta); 4-11 the x-direction factors (sinc and its derivative of
# the main hull's, the radial and the tangential sides, then sin and cos of kx L); 12-19 the
# same along y.
@njit(**INLINE)
def _wave_phases(src, o, nj, x, y, sp, cp, t, w):
    """Pass 1: the wave vector in the body frame and the amplitude's phase at the boat.
    ``cos(beta - psi)`` and ``sin(beta - psi)`` come from the difference formulas with
    ``(sin psi, cos psi) = (sp, cp)`` (one ``sincos`` per boat, not per component; within an
    ulp or two of numpy's)."""
    o = np.uint64(o)
    for j in range(np.uint64(nj)):
        a, om, k = src[o + j], src[o + CHUNK + j], src[o + 2 * CHUNK + j]
        ph, cb, sb = src[o + 3 * CHUNK + j], src[o + 5 * CHUNK + j], src[o + 6 * CHUNK + j]
        c, s = cb * cp + sb * sp, sb * cp - cb * sp  # cos, sin of beta - psi
        st, ct = sincos(om * t + ph - k * (cb * x + sb * y))
        w[_TMP + j], w[_TMP + CHUNK + j] = k * c, k * s
        w[_TMP + 2 * CHUNK + j], w[_TMP + 3 * CHUNK + j] = a * ct, a * st


@njit(**INLINE)
def _waterplane_factors(nj, L, hc, w):
    """Passes 2 and 3: the factors of wave_loads._waterplane_transforms along x, then along y.
    ``1/(c kx)`` as ``(1/c)(1/kx)``: one division per direction, not three."""
    hm, hw, hr, ht = hc.half_main_length, hc.half_main_width, hc.half_radial, hc.half_tangential
    ihm, ihw, ihr, iht = 1.0 / hm, 1.0 / hw, 1.0 / hr, 1.0 / ht
    for j in range(nj):
        kx = w[_TMP + j]
        ix = 1.0 / kx
        w[_TMP + 4 * CHUNK + j], w[_TMP + 5 * CHUNK + j] = _sinc_pair(hm * kx, ihm * ix)
        w[_TMP + 6 * CHUNK + j], w[_TMP + 7 * CHUNK + j] = _sinc_pair(hr * kx, ihr * ix)
        w[_TMP + 8 * CHUNK + j], w[_TMP + 9 * CHUNK + j] = _sinc_pair(ht * kx, iht * ix)
        w[_TMP + 10 * CHUNK + j], w[_TMP + 11 * CHUNK + j] = sincos(kx * L)
    for j in range(nj):
        ky = w[_TMP + CHUNK + j]
        iy = 1.0 / ky
        w[_TMP + 12 * CHUNK + j], w[_TMP + 13 * CHUNK + j] = _sinc_pair(hw * ky, ihw * iy)
        w[_TMP + 14 * CHUNK + j], w[_TMP + 15 * CHUNK + j] = _sinc_pair(hr * ky, ihr * iy)
        w[_TMP + 16 * CHUNK + j], w[_TMP + 17 * CHUNK + j] = _sinc_pair(ht * ky, iht * iy)
        w[_TMP + 18 * CHUNK + j], w[_TMP + 19 * CHUNK + j] = sincos(ky * L)


@njit(**INLINE)
def _froude_krylov(src, o, nj, L, hc, w):
    """Pass 4: wave_loads._waterplane_transforms from the factors, then the loads X, Y, N, K, M of
    wave_loads.oscillating_loads per component into the result rows."""
    m, wm, r, tt = hc.main_length, hc.main_width, hc.radial, hc.tangential
    Am, Ao = hc.main_area, hc.outrigger_area
    o = np.uint64(o)
    for j in range(np.uint64(nj)):
        kx, ky = w[_TMP + j], w[_TMP + CHUNK + j]
        a_cos, a_sin = w[_TMP + 2 * CHUNK + j], w[_TMP + 3 * CHUNK + j]
        sxm, dxm = w[_TMP + 4 * CHUNK + j], w[_TMP + 5 * CHUNK + j]
        sxr, dxr = w[_TMP + 6 * CHUNK + j], w[_TMP + 7 * CHUNK + j]
        sxt, dxt = w[_TMP + 8 * CHUNK + j], w[_TMP + 9 * CHUNK + j]
        sx, cx = w[_TMP + 10 * CHUNK + j], w[_TMP + 11 * CHUNK + j]
        sym, dym = w[_TMP + 12 * CHUNK + j], w[_TMP + 13 * CHUNK + j]
        syr, dyr = w[_TMP + 14 * CHUNK + j], w[_TMP + 15 * CHUNK + j]
        syt, dyt = w[_TMP + 16 * CHUNK + j], w[_TMP + 17 * CHUNK + j]
        sy, cy = w[_TMP + 18 * CHUNK + j], w[_TMP + 19 * CHUNK + j]
        horiz, rsb = src[o + 7 * CHUNK + j], src[o + 8 * CHUNK + j]
        lever = src[o + 9 * CHUNK + j]
        I0 = Am * sxm * sym + 2.0 * Ao * (sxr * syt * cx + sxt * syr * cy)
        Ixi = Am * sym * 0.5 * m * dxm + Ao * (
            syt * (r * dxr * cx - 2.0 * L * sxr * sx) + syr * tt * dxt * cy
        )
        Iyi = Am * sxm * 0.5 * wm * dym + Ao * (
            sxt * (r * dyr * cy - 2.0 * L * syr * sy) + sxr * tt * dyt * cx
        )
        X = horiz * kx * I0 * a_sin
        Y = horiz * ky * I0 * a_sin
        w[_RES + 0 * CHUNK + j] = X
        w[_RES + 1 * CHUNK + j] = Y
        w[_RES + 2 * CHUNK + j] = horiz * (ky * Ixi - kx * Iyi) * a_cos
        w[_RES + 3 * CHUNK + j] = rsb * Iyi * a_sin - lever * Y
        w[_RES + 4 * CHUNK + j] = -rsb * Ixi * a_sin + lever * X


@njit(**OPTS)
def _chunk_sum(w, off, n):
    """``sum(w[off : off + n])`` with eight partial sums (numpy's pairwise summation of a
    short row uses eight too; the orders differ, the rounding by a few ulps)."""
    if n < 8:
        acc = 0.0
        for j in range(n):
            acc += w[off + j]
        return acc
    r0, r1, r2, r3 = w[off], w[off + 1], w[off + 2], w[off + 3]
    r4, r5, r6, r7 = w[off + 4], w[off + 5], w[off + 6], w[off + 7]
    full = n - n % 8
    for i in range(8, full, 8):
        r0 += w[off + i]
        r1 += w[off + i + 1]
        r2 += w[off + i + 2]
        r3 += w[off + i + 3]
        r4 += w[off + i + 4]
        r5 += w[off + i + 5]
        r6 += w[off + i + 6]
        r7 += w[off + i + 7]
    acc = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    for i in range(full, n):
        acc += w[off + i]
    return acc


@njit(**INLINE)
def _result_sums(w, nj):
    """The five result rows summed over ``nj`` lanes, two interleaved partial sums each (ten
    independent chains: the sums are latency-bound otherwise)."""
    x0 = x1 = y0 = y1 = n0 = n1 = k0 = k1 = m0 = m1 = 0.0
    full = nj - nj % 2
    for j in range(0, full, 2):
        x0, x1 = x0 + w[_RES + j], x1 + w[_RES + j + 1]
        y0, y1 = y0 + w[_RES + CHUNK + j], y1 + w[_RES + CHUNK + j + 1]
        n0, n1 = n0 + w[_RES + 2 * CHUNK + j], n1 + w[_RES + 2 * CHUNK + j + 1]
        k0, k1 = k0 + w[_RES + 3 * CHUNK + j], k1 + w[_RES + 3 * CHUNK + j + 1]
        m0, m1 = m0 + w[_RES + 4 * CHUNK + j], m1 + w[_RES + 4 * CHUNK + j + 1]
    if full < nj:
        x0, y0 = x0 + w[_RES + full], y0 + w[_RES + CHUNK + full]
        n0, k0 = n0 + w[_RES + 2 * CHUNK + full], k0 + w[_RES + 3 * CHUNK + full]
        m0 = m0 + w[_RES + 4 * CHUNK + full]
    return x0 + x1, y0 + y1, n0 + n1, k0 + k1, m0 + m1


@njit(**INLINE)
def _boat_wave_loads(flat, nch, nc, pb, x, y, psi, t, L, hc, w):
    """``(X, Y, N, K, M)`` of wave_loads.oscillating_loads for one boat, summed over components:
    ``nc`` of them in the ``nch`` chunks of pack block ``pb`` (``flat`` is the pack, flat)."""
    sp, cp = sincos(psi)
    X = Y = N = K = M = 0.0
    for c in range(nch):
        o, nj = (pb * nch + c) * 12 * CHUNK, min(CHUNK, nc - c * CHUNK)
        _wave_phases(flat, o, nj, x, y, sp, cp, t, w)
        _waterplane_factors(nj, L, hc, w)
        _froude_krylov(flat, o, nj, L, hc, w)
        dX, dY, dN, dK, dM = _result_sums(w, nj)
        X, Y, N, K, M = X + dX, Y + dY, N + dN, K + dK, M + dM
    return X, Y, N, K, M


@njit(**INLINE)
def _order(la, ha, lb, hb):
    """Intervals ``(la, ha)``, ``(lb, hb)`` ordered by their lower ends (a comparator)."""
    swap = lb < la
    return (lb if swap else la), (hb if swap else ha), (la if swap else lb), (ha if swap else hb)


@njit(**INLINE)
def _union_step(lo, hi, reach, width, moment):
    """One sorted interval of wave_loads._shadow's union: its uncovered part and that part's
    moment."""
    start = max(lo, reach)
    seg = max(hi - start, 0.0)
    return max(reach, hi), width + seg, moment + seg * 0.5 * (start + hi)


@njit(**OPTS)
def _component_drift(src, o, nj, sp, cp, L, hc, w):
    """wave_loads.mean_drift per component (the pack chunk at ``src[o:]``) for one boat at heading
    ``psi`` (``sp, cp = sin psi, cos psi``; the angles to the waves by the difference formulas,
    as in :func:`_wave_phases`) and lever arm ``L``: the union of the five rectangles'
    projections across the waves (sorted by their lower ends, here by a branch-free sorting
    network), ``0.5 rho g a^2 B R^2`` at the shadow's centroid. Writes the surge, sway and yaw
    terms to the first three result rows."""
    m, wm, r, t = hc.main_length, hc.main_width, hc.radial, hc.tangential
    o = np.uint64(o)
    for j in range(np.uint64(nj)):
        cb, sb = src[o + 5 * CHUNK + j], src[o + 6 * CHUNK + j]
        sn, cn = sb * cp - cb * sp, cb * cp + sb * sp  # sin, cos of beta - psi
        # hull.patches' order: main, stern (-L, 0), starboard (0, L), bow (L, 0), port (0, -L);
        # the centres' projections on (-sin, cos) without the terms that are exactly 0
        mid0, half0 = 0.0, 0.5 * (abs(m * sn) + abs(wm * cn))
        mid1, half1 = L * sn, 0.5 * (abs(r * sn) + abs(t * cn))
        mid2, half2 = L * cn, 0.5 * (abs(t * sn) + abs(r * cn))
        mid3, half3 = -L * sn, half1
        mid4, half4 = -L * cn, half2
        l0, h0, l1, h1 = mid0 - half0, mid0 + half0, mid1 - half1, mid1 + half1
        l2, h2, l3, h3 = mid2 - half2, mid2 + half2, mid3 - half3, mid3 + half3
        l4, h4 = mid4 - half4, mid4 + half4
        l0, h0, l3, h3 = _order(l0, h0, l3, h3)
        l1, h1, l4, h4 = _order(l1, h1, l4, h4)
        l0, h0, l2, h2 = _order(l0, h0, l2, h2)
        l1, h1, l3, h3 = _order(l1, h1, l3, h3)
        l0, h0, l1, h1 = _order(l0, h0, l1, h1)
        l2, h2, l4, h4 = _order(l2, h2, l4, h4)
        l1, h1, l2, h2 = _order(l1, h1, l2, h2)
        l3, h3, l4, h4 = _order(l3, h3, l4, h4)
        l2, h2, l3, h3 = _order(l2, h2, l3, h3)
        reach, width, moment = _union_step(l0, h0, -np.inf, 0.0, 0.0)
        reach, width, moment = _union_step(l1, h1, reach, width, moment)
        reach, width, moment = _union_step(l2, h2, reach, width, moment)
        reach, width, moment = _union_step(l3, h3, reach, width, moment)
        reach, width, moment = _union_step(l4, h4, reach, width, moment)
        centroid = moment / (width if width > 0.0 else 1.0)
        R = src[o + 11 * CHUNK + j]
        Fd = src[o + 10 * CHUNK + j] * width * R * R
        w[_RES + j] = Fd * cn
        w[_RES + CHUNK + j] = Fd * sn
        w[_RES + 2 * CHUNK + j] = Fd * centroid


@njit(**INLINE)
def _boat_drift(flat, nch, nc, pb, psi, L, hc, w):
    """``(X, Y, N)`` of wave_loads.mean_drift for one boat, summed over components."""
    sp, cp = sincos(psi)
    X = Y = N = 0.0
    for c in range(nch):
        nj = min(CHUNK, nc - c * CHUNK)
        _component_drift(flat, (pb * nch + c) * 12 * CHUNK, nj, sp, cp, L, hc, w)
        X += _chunk_sum(w, _RES, nj)
        Y += _chunk_sum(w, _RES + CHUNK, nj)
        N += _chunk_sum(w, _RES + 2 * CHUNK, nj)
    return X, Y, -N


@njit(**OPTS)
def _oscillators(w, nb, h, hc):
    """The exact-step constants of roll and pitch per lane (attitude.attitude_step's ``K``,
    ``s``, ``wd``, ``w^2``, ``exp(-s h)``, ``cos(wd h)``, ``sin(wd h)``). Returns 1 if some
    boat has ``K <= 0`` (the numpy path raises there), else 0."""
    bad = 0
    for j in range(nb):
        L = w[ROW_L + j]
        roll = pitch = 0.0
        for i in range(5):  # attitude._waterplane_inertia, centres (0, 0), (-L, 0), (0, L), ...
            ci_x = -L if i == 1 else (L if i == 3 else 0.0)
            ci_y = L if i == 2 else (-L if i == 4 else 0.0)
            roll += hc.area[i] * (ci_y * ci_y) + hc.own_roll[i]
            pitch += hc.area[i] * (ci_x * ci_x) + hc.own_pitch[i]
        inertia = hc.one_plus_added * (
            hc.mc_k2 + hc.outrigger_mass * (2.0 * (L * L + hc.radial2_12) + hc.tangential2_6)
        )
        for axis in range(2):
            K = hc.rho_g * ((roll if axis == 0 else pitch) + hc.v_gm)
            if not K > 0.0:
                bad = 1
            wn = math.sqrt(K / inertia)
            s, wd = hc.zeta * wn, wn * hc.sqrt_1_zeta2
            sn, c = sincos(wd * h)
            o = _OSC + axis * 7 * BLOCK + j
            w[o], w[o + BLOCK], w[o + 2 * BLOCK], w[o + 3 * BLOCK] = K, s, wd, wn * wn
            w[o + 4 * BLOCK], w[o + 5 * BLOCK], w[o + 6 * BLOCK] = math.exp(-s * h), c, sn
    return bad


@njit(**OPTS)
def _thrust_lag(w, nb, dec, mf):
    """thrusters.first_order_lag over a sub-step: the actual force moves to its end value, the
    mean over the sub-step goes to the force rows the RK4 block reads."""
    for k in range(4):
        dk, mk = dec[k], mf[k]
        for j in range(nb):
            fc = w[_FC + k * BLOCK + j]
            err = w[_THR + k * BLOCK + j] - fc
            w[_THR + k * BLOCK + j] = fc + err * dk
            w[ROW_F + k * BLOCK + j] = fc + err * mk


@njit(**OPTS)
def _current_rows(w, nb, tm, hc):
    """current.current_velocity at the lanes' positions and time ``time + tm``."""
    vx0, vy0, gxx, gxy = hc.current_vx, hc.current_vy, hc.shear_xx, hc.shear_xy
    gyx, gyy, mod, per = hc.shear_yx, hc.shear_yy, hc.modulation, hc.modulation_period
    for j in range(nb):
        x, y = w[ROW_Q + j], w[ROW_Q + BLOCK + j]
        vx = vx0 + (x * gxx + y * gxy)
        vy = vy0 + (x * gyx + y * gyy)
        if mod != 0.0:
            fac = 1.0 + mod * sincos(_TWO_PI * (w[_TIME + j] + tm) / per)[0]
            vx, vy = vx * fac, vy * fac
        w[ROW_CUR + j], w[ROW_CUR + BLOCK + j] = vx, vy


@njit(**OPTS)
def _attitude_rows(w, nb, hc):
    """attitude.attitude_step under the wave heel plus attitude.thrust_heel of the mean force."""
    lev = hc.heel_lever
    for j in range(nb):
        f1, f2 = w[ROW_F + j], w[ROW_F + BLOCK + j]
        f3, f4 = w[ROW_F + 2 * BLOCK + j], w[ROW_F + 3 * BLOCK + j]
        moments = (w[_HEEL + j] + -lev * (f1 + f3), w[_HEEL + BLOCK + j] + lev * (f2 + f4))
        for axis in range(2):
            o = _OSC + axis * 7 * BLOCK + j
            K, s, wd, w2 = w[o], w[o + BLOCK], w[o + 2 * BLOCK], w[o + 3 * BLOCK]
            decay, c, sn = w[o + 4 * BLOCK], w[o + 5 * BLOCK], w[o + 6 * BLOCK]
            ia = _ATT + 2 * axis * BLOCK + j
            angle, rate = w[ia], w[ia + BLOCK]
            ss = moments[axis] / K
            e0 = angle - ss
            e = decay * (e0 * c + (rate + s * e0) * sn / wd)
            w[ia + BLOCK] = decay * (rate * c - (s * rate + w2 * e0) * sn / wd)
            w[ia] = e + ss


@njit(**OPTS)
def _horner_lane(coef, b, x):
    acc = 0.0
    for k in range(coef.shape[1]):
        acc = acc * x + coef[b, k]
    return acc


@njit(**OPTS)
def _composed_drive(
    q, time, thrust, att, f_cmd, l, h, substeps, coef, L0, tau_ext, f_min, f_max, tconst,
    drag_x, drag_n, pack, ncomp, hc_array, has_waves, has_att, has_current,
    q_out, thrust_out, att_out,
):  # fmt: skip
    hc = _constants(hc_array)
    n = q_out.shape[0]
    w = np.empty(_PLANT_WORK)
    wq, wf = w[ROW_Q:ROW_F].reshape((6, BLOCK)), w[ROW_F:ROW_L].reshape((4, BLOCK))
    dec, mf = np.empty(4), np.empty(4)
    for k in range(4):  # thrusters.first_order_lag's decay and mean factor over h
        tau = tconst[k]
        x = h / (tau if tau > 0.0 else 1.0)
        dec[k] = math.exp(-x) if tau > 0.0 else 0.0
        mf[k] = -math.expm1(-x) / x if tau > 0.0 else 0.0
    flat, nch = pack.reshape(-1), pack.shape[1]
    status = 0
    for blk in range((n + BLOCK - 1) // BLOCK):
        s0 = blk * BLOCK
        nb = min(BLOCK, n - s0)
        hydro(coef, l, L0, s0, nb, w)
        gather(q, True, s0, nb, w[ROW_Q:ROW_F])
        gather(thrust, True, s0, nb, w[_THR:_FC])
        gather(att, True, s0, nb, w[_ATT:_TIME])
        gather(tau_ext, True, s0, nb, w[_TEXT:_HEEL])
        gather(f_cmd, True, s0, nb, w[_FC:_ATT])
        for k in range(4):  # thrusters.ThrusterLimits.clip
            for j in range(nb):
                lim = s0 + j if f_min.shape[0] > 1 else 0
                fc = max(w[_FC + k * BLOCK + j], f_min[lim, k])
                w[_FC + k * BLOCK + j] = min(fc, f_max[lim, k])
        for j in range(nb):
            w[_TIME + j] = time[s0 + j]
            lj = l[s0 + j] if l.shape[0] > 1 else l[0]
            dq = _horner_lane(drag_x, s0 + j if drag_x.shape[0] > 1 else 0, lj)
            w[ROW_DQ + j], w[ROW_DQ + BLOCK + j] = dq, dq
            w[ROW_DQ + 2 * BLOCK + j] = _horner_lane(
                drag_n, s0 + j if drag_n.shape[0] > 1 else 0, lj
            )
            w[ROW_CUR + j] = w[ROW_CUR + BLOCK + j] = 0.0
            w[_HEEL + j] = w[_HEEL + BLOCK + j] = 0.0
        if has_att and _oscillators(w, nb, h, hc):
            status |= 2
        if has_waves:  # the mean drift, once per control step at the starting heading
            for j in range(nb):
                pb = s0 + j if pack.shape[0] > 1 else 0
                d = _boat_drift(flat, nch, ncomp, pb, w[ROW_Q + 2 * BLOCK + j], w[ROW_L + j], hc, w)
                w[_DRIFT + j], w[_DRIFT + BLOCK + j], w[_DRIFT + 2 * BLOCK + j] = d
        for i in range(substeps):
            tm = (i + 0.5) * h
            _thrust_lag(w, nb, dec, mf)
            if has_waves:
                for j in range(nb):
                    pb = s0 + j if pack.shape[0] > 1 else 0
                    x, y, psi = w[ROW_Q + j], w[ROW_Q + BLOCK + j], w[ROW_Q + 2 * BLOCK + j]
                    X, Y, N, K, M = _boat_wave_loads(
                        flat, nch, ncomp, pb, x, y, psi, w[_TIME + j] + tm, w[ROW_L + j], hc, w
                    )
                    for k, load in enumerate((X, Y, N)):
                        o = k * BLOCK + j
                        w[ROW_TAU + o] = load + w[_DRIFT + o] + w[_TEXT + o]
                    w[_HEEL + j], w[_HEEL + BLOCK + j] = K, M
            else:
                for k in range(3):
                    for j in range(nb):
                        w[ROW_TAU + k * BLOCK + j] = w[_TEXT + k * BLOCK + j]
            if has_current:
                _current_rows(w, nb, tm, hc)
            plant_block(wq, 0, wf, 0, w, nb, h)
            for k in range(6):
                for j in range(nb):
                    w[ROW_Q + k * BLOCK + j] = w[ROW_OUT + k * BLOCK + j]
            if has_att:
                _attitude_rows(w, nb, hc)
        scatter(w, True, s0, nb, q_out)
        for j in range(nb):
            t = 0.0
            for k in range(4):
                thrust_out[s0 + j, k] = w[_THR + k * BLOCK + j]
                att_out[s0 + j, k] = w[_ATT + k * BLOCK + j]
                t += w[_THR + k * BLOCK + j] + w[_ATT + k * BLOCK + j]
            for k in range(6):
                t += w[ROW_OUT + k * BLOCK + j]
            if (t - t) != 0.0:
                status |= 1
    return status


def composed_step(
    q, time, thrust, att, f_cmd, l, h, substeps, coef, L0, tau_ext, f_min, f_max, tconst,
    drag_x, drag_n, pack, ncomp, hc, has_waves, has_att, has_current,
    q_out, thrust_out, att_out,
) -> int:  # fmt: skip
    """One control step of the composed plant (``plant.plant_step``) for ``N`` boats.

    ``substeps`` sub-steps of ``h`` [s]; in each, as plant.py: the thrust lag, the wave loads
    at the sub-step's midpoint time and its starting pose (plus the mean drift, evaluated once
    at the start), the current, one RK4 step (``kernels.plant_block``), roll and pitch.

    Args (rows, boat axis first, ``N | 1`` broadcasts one boat's row):
        q: ``(N, 6)``; time: ``(N,)`` [s]; thrust: ``(N, 4)`` actual force [N]; att:
            ``(N, 4)`` ``[phi, p, theta, q]``; f_cmd: ``(N, 4)`` command [N]; l: ``(N | 1,)``.
        coef, L0: as :func:`.kernels.paper_step_soa`. tau_ext: ``(N | 1, 3)`` (zeros for none).
        f_min, f_max: ``(N | 1, 4)`` limits (``-inf``/``inf`` for none); tconst: ``(4,)`` time
            constants [s] (zeros: no lag).
        drag_x, drag_n: ``(N | 1, K)`` polynomials of ``X_uu = Y_vv`` and ``N_rr`` in ``l``
            (``zeros((1, 1))``: no quadratic drag).
        pack, ncomp: :func:`pack_components` of the ``ncomp`` wave components (``J``), ``N | 1``
            rows (unread without waves).
        hc: ``constants_array(plant_constants(...))``. has_waves, has_att, has_current: which
            effects are on.
        q_out, thrust_out, att_out: ``(N, 6)``, ``(N, 4)``, ``(N, 4)``, written.

    All arrays float64 and C-contiguous, nothing checked. Returns 0, or a bit set: 1 if a new
    state, thrust or attitude is not finite, 2 if a boat's roll or pitch stiffness is ``<= 0``
    (in both cases the numpy path raises or returns what it returns: the caller reruns it).
    """
    return _composed_drive(
        q, time, thrust, att, f_cmd, l, h, substeps, coef, L0, tau_ext, f_min, f_max, tconst,
        drag_x, drag_n, pack, ncomp, hc, has_waves, has_att, has_current,
        q_out, thrust_out, att_out,
    )  # fmt: skip
