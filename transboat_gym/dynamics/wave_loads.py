"""Wave loads (opt-in, beyond the paper): the forces and moments of a sea on the hull.

A :class:`~.waves.WaveField` (the sea's realisation) acts on the waterplane of a
:class:`~.hull.Hull` whose four outriggers sit at ``L = l + 0.4435``: first-order
Froude-Krylov surge, sway and yaw forces (:func:`oscillating_loads`), the roll and pitch moments
that drive :mod:`.attitude`, and the second-order mean drift (:func:`mean_drift`);
:func:`wave_loads` gives all of them, :func:`wave_forces` the planar total (``tau_ext``).

Modelling choices, sources and defaults: ``docs/design/effects.md``.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np

from ..validation import as_float_array, check_finite, check_last_axis
from .hull import HULL, Hull
from .params import PAPER_PARAMS, TransBoatParams
from .water import GRAVITY
from .waves import WaveField, check_wave_field

__all__ = [
    "WaveLoads",
    "depth_factors",
    "mean_drift",
    "oscillating_loads",
    "ursell_reflection",
    "wave_forces",
    "wave_loads",
]


class WaveLoads(NamedTuple):
    """Wave loads on each boat in the body frame (leading shape: the broadcast batch).

    Attributes:
        first_order: ``(..., 3)`` [N, N, N m] oscillating Froude-Krylov surge, sway, yaw.
        drift: ``(..., 3)`` [N, N, N m] second-order mean drift (sum over components).
        heel: ``(..., 2)`` [N m] roll and pitch exciting moments about the centre of gravity
            (roll positive starboard down, pitch positive bow up), for :mod:`.attitude`.
    """

    first_order: np.ndarray
    drift: np.ndarray
    heel: np.ndarray


def _sinc_pair(u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``sin(u)/u`` and its derivative ``(u cos u - sin u)/u^2``, with their series near 0."""
    small = np.abs(u) < 1e-3
    us = np.where(small, 1.0, u)
    sn, cs = np.sin(us), np.cos(us)
    u2 = u * u
    S = np.where(small, 1.0 - u2 / 6.0, sn / us)
    dS = np.where(small, u * (u2 / 30.0 - 1.0 / 3.0), (us * cs - sn) / (us * us))
    return S, dS


def depth_factors(k: np.ndarray, h: float, T: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Linear theory's pressure decay ``P(z) = cosh k(z+h) / cosh kh`` over a hull of draft ``T``.

    Returns ``P(-T)`` (the bottom's Smith factor), ``d0 = int_{-T}^0 P dz`` [m] and
    ``d1 = int_{-T}^0 z P dz`` [m^2], written with decaying exponentials so that deep water
    (``h = inf``) and large ``k h`` stay finite.
    """
    e2h = np.zeros_like(k) if math.isinf(h) else np.exp(-2.0 * k * h)
    eb = np.zeros_like(k) if math.isinf(h) else np.exp(-2.0 * k * (h - T))
    den = 1.0 + e2h
    eT = np.exp(-k * T)
    tiny = k * T < 1e-6
    ks = np.where(tiny, 1.0, k)
    s_b = eT * (1.0 + eb) / den
    d0 = np.where(tiny, T, ((1.0 - eT) + eT * eb - e2h) / (ks * den))
    d1 = -1.0 / ks**2 + eT * (T / ks + 1.0 / ks**2) - e2h / ks**2 - eT * eb * (T / ks - 1.0 / ks**2)
    d1 = np.where(tiny, -0.5 * T * T, d1 / den)
    return s_b, d0, d1


def ursell_reflection(kT: np.ndarray) -> np.ndarray:
    """Reflection coefficient of a fixed thin vertical barrier of draft ``T`` in deep water,
    ``R = pi I1(kT) / sqrt(pi^2 I1(kT)^2 + K1(kT)^2)`` (Ursell 1947), with scaled Bessels."""
    from scipy.special import i1e, k1e

    x = np.maximum(kT, 0.0)
    i, kk = i1e(x), k1e(np.where(x > 0, x, 1.0)) * np.exp(-2.0 * x)
    return np.where(x > 0, math.pi * i / np.sqrt((math.pi * i) ** 2 + kk**2), 0.0)


def _shadow(
    centres: np.ndarray, sizes: np.ndarray, rel: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Width [m] and centroid [m] of the waterplane's projection across waves travelling at
    ``rel`` (body frame): the union of the five rectangles' intervals on ``n = (-sin, cos)``."""
    sn, cn = np.sin(rel)[..., None], np.cos(rel)[..., None]
    mid = -centres[..., None, :, 0] * sn + centres[..., None, :, 1] * cn
    half = 0.5 * (np.abs(sizes[:, 0] * sn) + np.abs(sizes[:, 1] * cn))
    lo, hi = np.broadcast_arrays(mid - half, mid + half)
    order = np.argsort(lo, axis=-1)
    lo, hi = np.take_along_axis(lo, order, -1), np.take_along_axis(hi, order, -1)
    reach = np.concatenate(
        [np.full_like(hi[..., :1], -np.inf), np.maximum.accumulate(hi, axis=-1)[..., :-1]], axis=-1
    )
    start = np.maximum(lo, reach)
    seg = np.clip(hi - start, 0.0, None)
    width = seg.sum(axis=-1)
    centroid = (seg * 0.5 * (start + hi)).sum(axis=-1) / np.where(width > 0, width, 1.0)
    return width, centroid


def _waterplane_transforms(
    hull: Hull, kx: np.ndarray, ky: np.ndarray, L: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``int e^(-i k.s) dA``, and the imaginary parts of ``int x e^(-i k.s) dA``, ``int y ...``
    over the five rectangles (body coordinates ``s``), for wave vectors ``(kx, ky)`` [rad/m].

    For one rectangle of sides ``lx, ly`` at ``c`` they are ``A e^(-i k.c) Sx Sy`` and
    ``A e^(-i k.c) Sy (c_x Sx + i lx/2 Sx')`` with ``S = sin(u)/u`` at ``u = k_x lx / 2`` etc.;
    the outriggers come in pairs at ``+-L``, so the sums are real (respectively imaginary).
    """
    m, w = hull.main_length_m, hull.main_width_m
    r, t, Ao = (
        hull.outrigger_radial_m,
        hull.outrigger_tangential_m,
        hull.outrigger_radial_m * hull.outrigger_tangential_m,
    )
    Am = m * w
    sxm, dxm = _sinc_pair(0.5 * m * kx)
    sym, dym = _sinc_pair(0.5 * w * ky)
    sxr, dxr = _sinc_pair(0.5 * r * kx)
    syr, dyr = _sinc_pair(0.5 * r * ky)
    sxt, dxt = _sinc_pair(0.5 * t * kx)
    syt, dyt = _sinc_pair(0.5 * t * ky)
    cx, sx = np.cos(kx * L), np.sin(kx * L)  # bow / stern pair on the x axis
    cy, sy = np.cos(ky * L), np.sin(ky * L)  # starboard / port pair on the y axis
    I0 = Am * sxm * sym + 2.0 * Ao * (sxr * syt * cx + sxt * syr * cy)
    Ixi = Am * sym * 0.5 * m * dxm + Ao * (
        syt * (r * dxr * cx - 2.0 * L * sxr * sx) + syr * t * dxt * cy
    )
    Iyi = Am * sxm * 0.5 * w * dym + Ao * (
        sxt * (r * dyr * cy - 2.0 * L * syr * sy) + sxr * t * dyt * cx
    )
    return I0, Ixi, Iyi


def _check_loads_args(
    field: Any, q: Any, l: Any, hull: Any, params: TransBoatParams
) -> tuple[np.ndarray, np.ndarray]:
    check_wave_field(field)
    if not isinstance(hull, Hull):
        raise ValueError(f"hull must be a Hull, got {type(hull).__name__}")
    if field.depth_m <= hull.draft_m:
        raise ValueError(
            f"field.depth_m = {field.depth_m} m must exceed the hull's draft {hull.draft_m:.4f} m"
        )
    q = as_float_array(q, "q")
    check_last_axis(q, 6, "q", "[x, y, psi, u, v, r] in [m, m, rad, m/s, m/s, rad/s]")
    check_finite(q, "q")
    return q, params.lever_arm(params.check_expansion(l, "l"))


def oscillating_loads(
    field: WaveField,
    t: Any,
    q: Any,
    l: Any,
    hull: Hull = HULL,
    params: TransBoatParams = PAPER_PARAMS,
) -> tuple[np.ndarray, np.ndarray]:
    """First-order (linear Froude-Krylov) wave loads: ``(tau (..., 3), heel (..., 2))``.

    The incident wave's pressure ``p = rho g zeta P(z)`` on the wall-sided hulls, integrated
    analytically over each rectangle, so that a hull long compared with the wavelength averages
    the wave out by ``sinc(k_x l_x / 2) sinc(k_y l_y / 2)``:

    * ``tau`` [N, N, N m] body frame: surge, sway ``-C_M rho g d0 int grad(zeta) dA``;
      yaw ``-C_M rho g d0 int (x d_y - y d_x) zeta dA``;
    * ``heel`` [N m], roll (starboard down) and pitch (bow up) about the centre of gravity: the
      bottom pressure ``rho g P(-T) int (-y, x) zeta dA`` plus the moment of the horizontal load,
      whose centre of pressure lies ``-d1/d0`` below the waterline; in long waves the two sum to
      ``rho g V GM`` times the wave slope (the boat follows the surface).

    Args:
        field: the realisation (:func:`realise`); its batch shape broadcasts with the boats'.
        t: time [s], scalar or per boat. q: ``(..., 6)`` [m, m, rad, m/s, m/s, rad/s].
        l: expansion [m] in the range of ``params``. hull, params: geometry and ``L(l)``.
    """
    q, L = _check_loads_args(field, q, l, hull, params)
    t = as_float_array(t, "t")
    check_finite(t, "t")
    a, w, k = field.amplitude_m, field.omega_rad_s, field.wavenumber_rad_m
    beta = field.direction_rad
    rel = beta - q[..., 2, None]
    kx, ky = k * np.cos(rel), k * np.sin(rel)
    theta = (
        w * t[..., None]
        + field.phase_rad
        - k * (np.cos(beta) * q[..., 0, None] + np.sin(beta) * q[..., 1, None])
    )
    a_cos, a_sin = a * np.cos(theta), a * np.sin(theta)
    I0, Ixi, Iyi = _waterplane_transforms(hull, kx, ky, L[..., None])
    T = hull.draft_m
    rho_g = hull.water_density_kg_m3 * GRAVITY
    s_b, d0, d1 = depth_factors(k, field.depth_m, T)
    horiz = -rho_g * hull.inertia_coefficient * d0
    X = horiz * kx * I0 * a_sin
    Y = horiz * ky * I0 * a_sin
    N = horiz * (ky * Ixi - kx * Iyi) * a_cos
    lever = (hull.cog_height_m - T) - d1 / d0  # below G, of each component's horizontal load
    K = rho_g * s_b * Iyi * a_sin - lever * Y
    M = -rho_g * s_b * Ixi * a_sin + lever * X
    tau = np.stack([X.sum(-1), Y.sum(-1), N.sum(-1)], axis=-1)
    return tau, np.stack([K.sum(-1), M.sum(-1)], axis=-1)


def mean_drift(
    field: WaveField, q: Any, l: Any, hull: Hull = HULL, params: TransBoatParams = PAPER_PARAMS
) -> np.ndarray:
    """Second-order mean wave drift ``(..., 3)`` [N, N, N m], body frame.

    Per component (Maruo 1960; Longuet-Higgins 1977, for a body reflecting a fraction ``R`` of
    the wave amplitude): ``0.5 rho g a^2 B R^2`` along its direction of propagation, with ``B``
    the width of the waterplane's shadow across it (the gaps between the hulls let waves
    through) and ``R`` the hull's reflection coefficient. It acts at the shadow's centroid,
    which is the centre of the point-symmetric TransBoat, so its yaw moment vanishes. Depends on
    the heading, not on time or position; the slowly varying (difference-frequency) part is
    left out.
    """
    q, L = _check_loads_args(field, q, l, hull, params)
    a, k = field.amplitude_m, field.wavenumber_rad_m
    rel = field.direction_rad - q[..., 2, None]
    centres, sizes = hull.patches(L)
    width, centroid = _shadow(centres, sizes, rel)
    if hull.reflection_coefficient is None:
        R = ursell_reflection(k * hull.draft_m)
    else:
        R = hull.reflection_coefficient
    Fd = 0.5 * hull.water_density_kg_m3 * GRAVITY * a * a * width * R * R
    return np.stack(
        [(Fd * np.cos(rel)).sum(-1), (Fd * np.sin(rel)).sum(-1), -(Fd * centroid).sum(-1)], axis=-1
    )


def wave_loads(
    field: WaveField,
    t: Any,
    q: Any,
    l: Any,
    hull: Hull = HULL,
    params: TransBoatParams = PAPER_PARAMS,
) -> WaveLoads:
    """All wave loads at once: :func:`oscillating_loads` and :func:`mean_drift`."""
    tau, heel = oscillating_loads(field, t, q, l, hull, params)
    return WaveLoads(tau, mean_drift(field, q, l, hull, params), heel)


def wave_forces(
    field: WaveField,
    t: Any,
    q: Any,
    l: Any,
    hull: Hull = HULL,
    params: TransBoatParams = PAPER_PARAMS,
) -> np.ndarray:
    """Total planar wave force ``(..., 3)`` [N, N, N m], first order + mean drift (``tau_ext``)."""
    loads = wave_loads(field, t, q, l, hull, params)
    return loads.first_order + loads.drift
