"""Waves (opt-in, beyond the paper): sea states, their random realisation, the hull they act on.

A sea state (:class:`RegularWave`, :class:`JonswapSea`) is a description; :func:`realise` turns
it, with an explicit ``numpy.random.Generator``, into a :class:`WaveField`: a sum of linear
(Airy) components on water of finite depth,

    zeta(x, y, t) = sum_j a_j cos(omega_j t - k_j (x cos beta_j + y sin beta_j) + phi_j),

with ``omega_j^2 = g k_j tanh(k_j h)`` (the pool is 0.4 m deep). ``beta`` is the direction the
waves travel *towards*, in the inertial frame of ``eta`` (``x`` to ``y`` positive, like ``psi``).
Their loads on the boat (:func:`wave_loads`) are integrated over the waterplane of a :class:`Hull`
whose four outriggers sit at ``L = l + 0.4435``: first-order Froude-Krylov surge, sway and yaw
forces, the roll and pitch moments that drive :mod:`.attitude`, and the second-order mean drift.

Modelling choices, sources and defaults: ``docs/design/effects.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from ..validation import as_float_array, check_finite, check_in_range, check_last_axis
from .params import PAPER_PARAMS, TransBoatParams

__all__ = [
    "CALM",
    "GRAVITY",
    "HULL",
    "POOL_DEPTH_M",
    "POOL_MEAN_HEIGHT_M",
    "POOL_TURBULENT",
    "WATER_DENSITY",
    "Hull",
    "JonswapSea",
    "RegularWave",
    "WaveField",
    "WaveLoads",
    "jonswap_spectrum",
    "mean_drift",
    "oscillating_loads",
    "realise",
    "wave_elevation",
    "wave_forces",
    "wave_loads",
    "wavenumber",
]

GRAVITY = 9.80665  # m/s^2
WATER_DENSITY = 998.2  # kg/m^3, fresh water at 20 C (the pool)
POOL_DEPTH_M = 0.4  # the paper's pool: 6 m x 6 m x 0.4 m
#: The paper's wave field: "a frequency of approximately 1.5 Hz and an average height of 6.7 cm".
POOL_MEAN_HEIGHT_M = 0.067


def _scalar(
    value: Any,
    name: str,
    lo: float = -math.inf,
    hi: float = math.inf,
    unit: str = "",
    open_lo: bool = False,
) -> float:
    """``value`` as a finite float in ``[lo, hi]`` (``(lo, hi]`` with ``open_lo``), else a
    ``ValueError`` naming ``name`` and the allowed range."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None
    u = f" {unit}" if unit else ""
    if not math.isfinite(x):
        raise ValueError(f"{name} must be finite, got {x}{u}")
    if not (lo <= x <= hi) or (open_lo and x == lo):
        raise ValueError(f"{name} must lie in {'(' if open_lo else '['}{lo}, {hi}]{u}, got {x}{u}")
    return x


def _set_scalars(obj: Any, prefix: str, **spec: tuple[Any, ...]) -> None:
    """Check and store float fields of a frozen dataclass: ``name=(lo, hi, unit[, open_lo])``;
    a field that is ``None`` stays ``None`` (optional)."""
    for name, (lo, hi, unit, *open_lo) in spec.items():
        value = getattr(obj, name)
        if value is not None:
            x = _scalar(value, prefix + name, lo, hi, unit, bool(open_lo and open_lo[0]))
            object.__setattr__(obj, name, x)


def _depth(value: Any) -> float:
    """A water depth [m]: > 0, or ``math.inf`` for deep water."""
    if isinstance(value, (int, float)) and value == math.inf:
        return math.inf
    return _scalar(value, "depth_m", 0.0, math.inf, "m", open_lo=True)


def wavenumber(omega: Any, depth_m: float = POOL_DEPTH_M) -> np.ndarray:
    """Solve the dispersion relation ``omega^2 = g k tanh(k h)`` for ``k`` [rad/m].

    ``omega (...)`` [rad/s] >= 0; ``depth_m`` ``h`` > 0, ``math.inf`` for deep water. Newton's
    method from Eckart's (1952) explicit approximation, to machine precision. Same shape out.
    """
    w = as_float_array(omega, "omega")
    check_in_range(w, 0.0, math.inf, "omega", "rad/s")
    h = _depth(depth_m)
    k_deep = w * w / GRAVITY
    if math.isinf(h):
        return k_deep
    x = k_deep * h
    k = np.where(x > 0, k_deep / np.sqrt(np.tanh(np.where(x > 0, x, 1.0))), 0.0)
    for _ in range(30):
        th = np.tanh(k * h)
        f = GRAVITY * k * th - w * w
        df = GRAVITY * (th + k * h * (1.0 - th * th))
        dk = np.where(df > 0, f / np.where(df > 0, df, 1.0), 0.0)
        k = k - dk
        if np.all(np.abs(dk) <= 1e-14 * np.maximum(k, 1e-300)):
            break
    return k


# ---------------------------------------------------------------------------- sea states
@dataclass(frozen=True)
class RegularWave:
    """A long-crested regular (Airy) wave.

    Attributes:
        frequency_hz: wave frequency > 0 [Hz].
        height_m: crest-to-trough height ``H = 2 a`` >= 0 [m] (0 is calm water).
        direction_rad: direction of propagation in the inertial frame [rad].
        depth_m: water depth > 0 [m] (``math.inf``: deep water); default the pool's 0.4 m.
    """

    frequency_hz: float
    height_m: float
    direction_rad: float = 0.0
    depth_m: float = POOL_DEPTH_M

    def __post_init__(self) -> None:
        _set_scalars(
            self,
            "",
            frequency_hz=(0.0, math.inf, "Hz", True),
            height_m=(0.0, math.inf, "m"),
            direction_rad=(-math.inf, math.inf, "rad"),
        )
        object.__setattr__(self, "depth_m", _depth(self.depth_m))


@dataclass(frozen=True)
class JonswapSea:
    """An irregular sea with the JONSWAP spectrum (DNV-RP-C205, Sec. 3.5.5).

    Attributes:
        hs_m: significant wave height ``Hs = 4 sqrt(m0)`` >= 0 [m].
        peak_frequency_hz: spectral peak ``fp`` > 0 [Hz].
        gamma: peak enhancement factor in [1, 20] (1 is Pierson-Moskowitz; 3.3 the JONSWAP mean).
        direction_rad: mean direction of propagation in the inertial frame [rad].
        spreading_s: exponent ``s`` > 0 of the cos-2s spreading ``D(theta) ~ cos^(2s)(theta/2)``
            (Longuet-Higgins et al. 1963); ``None`` for long-crested waves.
        n_components: number of frequency components, 1-1000.
        band: ``(lo, hi)`` the discretised band as multiples of the peak frequency, 0 < lo < hi.
        depth_m: water depth > 0 [m] (``math.inf``: deep water); default the pool's 0.4 m.
    """

    hs_m: float
    peak_frequency_hz: float
    gamma: float = 3.3
    direction_rad: float = 0.0
    spreading_s: float | None = None
    n_components: int = 40
    band: tuple[float, float] = (0.6, 2.5)
    depth_m: float = POOL_DEPTH_M

    def __post_init__(self) -> None:
        _set_scalars(
            self,
            "",
            hs_m=(0.0, math.inf, "m"),
            peak_frequency_hz=(0.0, math.inf, "Hz", True),
            gamma=(1.0, 20.0, ""),
            direction_rad=(-math.inf, math.inf, "rad"),
            spreading_s=(0.0, 1e4, "", True),
        )
        object.__setattr__(self, "depth_m", _depth(self.depth_m))
        n = self.n_components
        if isinstance(n, bool) or int(n) != n or not 1 <= n <= 1000:
            raise ValueError(f"n_components must be an integer in [1, 1000], got {n!r}")
        object.__setattr__(self, "n_components", int(n))
        lo, hi = (float(b) for b in self.band)
        if not (0.0 < lo < hi < math.inf):
            raise ValueError(
                f"band must satisfy 0 < lo < hi (multiples of the peak frequency), got {self.band}"
            )
        object.__setattr__(self, "band", (lo, hi))


def jonswap_spectrum(omega: Any, hs_m: float, peak_omega: float, gamma: float = 3.3) -> np.ndarray:
    """JONSWAP ``S(omega)`` [m^2 s/rad] (DNV-RP-C205 Sec. 3.5.5, ``A_g = 1 - 0.287 ln gamma``).

    ``S = A_g 5/16 Hs^2 wp^4 w^-5 exp(-5/4 (w/wp)^-4) gamma^exp(-(w-wp)^2 / (2 sigma^2 wp^2))``,
    ``sigma = 0.07`` below and ``0.09`` above the peak. ``omega (...)`` > 0.
    """
    w = as_float_array(omega, "omega")
    check_in_range(w, 1e-12, math.inf, "omega", "rad/s")
    wp = float(peak_omega)
    sigma = np.where(w <= wp, 0.07, 0.09)
    pm = 5.0 / 16.0 * hs_m**2 * wp**4 * w**-5.0 * np.exp(-1.25 * (w / wp) ** -4.0)
    return (
        (1.0 - 0.287 * math.log(gamma))
        * pm
        * gamma ** np.exp(-0.5 * ((w - wp) / (sigma * wp)) ** 2)
    )


#: No waves (a zero-height wave: every load is exactly 0). ``PlantConfig(sea=None)`` skips waves.
CALM = RegularWave(frequency_hz=1.5, height_m=0.0)

#: The paper's pool (Sec. IV-C): peak 1.5 Hz; mean height 6.7 cm read as the mean of Rayleigh-
#: distributed heights, ``H_mean = sqrt(2 pi m0) = sqrt(2 pi)/4 Hs``, so ``Hs = 10.7 cm``.
POOL_TURBULENT = JonswapSea(
    hs_m=4.0 / math.sqrt(2.0 * math.pi) * POOL_MEAN_HEIGHT_M,
    peak_frequency_hz=1.5,
    gamma=3.3,
    direction_rad=0.0,
    spreading_s=5.0,
    n_components=40,
)


# ---------------------------------------------------------------------------- realisation
@dataclass(frozen=True, eq=False)
class WaveField:
    """One realisation: ``J`` components, each array of shape ``(..., J)`` (leading axes per boat).

    Attributes: ``amplitude_m`` [m], ``omega_rad_s`` [rad/s], ``wavenumber_rad_m`` [rad/m],
    ``direction_rad`` (of propagation, inertial) [rad], ``phase_rad`` [rad], ``depth_m`` [m].
    """

    amplitude_m: np.ndarray
    omega_rad_s: np.ndarray
    wavenumber_rad_m: np.ndarray
    direction_rad: np.ndarray
    phase_rad: np.ndarray
    depth_m: float = POOL_DEPTH_M

    def __post_init__(self) -> None:
        names = ("amplitude_m", "omega_rad_s", "wavenumber_rad_m", "direction_rad", "phase_rad")
        arrays = []
        for name in names:
            arr = np.array(as_float_array(getattr(self, name), f"field.{name}"), ndmin=1)
            check_finite(arr, f"field.{name}")
            arrays.append(arr)
        try:
            shape = np.broadcast_shapes(*(a.shape for a in arrays))
        except ValueError:
            raise ValueError(
                f"field arrays must broadcast, got shapes {[a.shape for a in arrays]}"
            ) from None
        for name, arr in zip(names, arrays, strict=True):
            arr = np.array(np.broadcast_to(arr, shape), dtype=np.float64)
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        check_in_range(self.amplitude_m, 0.0, math.inf, "field.amplitude_m", "m")
        check_in_range(self.wavenumber_rad_m, 0.0, math.inf, "field.wavenumber_rad_m", "rad/m")
        object.__setattr__(self, "depth_m", _depth(self.depth_m))

    @property
    def batch_shape(self) -> tuple[int, ...]:
        return self.amplitude_m.shape[:-1]

    @property
    def m0(self) -> np.ndarray:
        """Variance of the elevation ``sum a^2 / 2`` [m^2], shape ``batch_shape``."""
        return 0.5 * np.sum(self.amplitude_m**2, axis=-1)


def _spread_directions(
    rng: np.random.Generator, s: float, mean: float, size: tuple[int, ...]
) -> np.ndarray:
    """Draw directions from ``cos^(2s)((theta - mean)/2)`` by inverse CDF on a fine grid."""
    grid = np.linspace(-math.pi, math.pi, 4097)
    pdf = np.cos(0.5 * grid) ** (2.0 * s)
    cdf = np.concatenate([[0.0], np.cumsum(0.5 * (pdf[1:] + pdf[:-1]) * np.diff(grid))])
    return mean + np.interp(rng.uniform(0.0, cdf[-1], size), cdf, grid)


def realise(
    sea: RegularWave | JonswapSea, rng: np.random.Generator, n: int | None = None
) -> WaveField:
    """A random realisation of ``sea``: arrays ``(J,)``, or ``(n, J)`` (one sea per boat).

    Regular wave: ``a = H / 2`` and a uniform random phase. JONSWAP: the band ``[lo, hi] fp`` is cut
    into ``n_components`` equal bins; each component takes a uniformly random frequency inside its
    bin (so the record does not repeat after ``2 pi / d_omega``), amplitude
    ``a_j = sqrt(2 S(omega_j) d_omega)``, a uniform random phase, and, with spreading, a direction
    drawn from ``D(theta)``; the amplitudes are then scaled so that ``4 sqrt(m0) = Hs`` exactly.
    """
    if not isinstance(rng, np.random.Generator):
        raise ValueError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
    if n is not None and (isinstance(n, bool) or int(n) != n or n < 1):
        raise ValueError(f"n must be None or a positive integer, got {n!r}")
    lead = () if n is None else (int(n),)
    if isinstance(sea, RegularWave):
        omega = np.full((*lead, 1), 2.0 * math.pi * sea.frequency_hz)
        amp = np.full_like(omega, 0.5 * sea.height_m)
        direction = np.full_like(omega, sea.direction_rad)
        phase = rng.uniform(0.0, 2.0 * math.pi, omega.shape)
    elif isinstance(sea, JonswapSea):
        J = sea.n_components
        wp = 2.0 * math.pi * sea.peak_frequency_hz
        lo, hi = sea.band[0] * wp, sea.band[1] * wp
        dw = (hi - lo) / J
        omega = lo + (np.arange(J) + rng.uniform(0.0, 1.0, (*lead, J))) * dw
        amp = np.sqrt(2.0 * jonswap_spectrum(omega, 1.0, wp, sea.gamma) * dw)
        amp = amp * (sea.hs_m / (4.0 * np.sqrt(0.5 * np.sum(amp**2, axis=-1, keepdims=True))))
        phase = rng.uniform(0.0, 2.0 * math.pi, omega.shape)
        if sea.spreading_s is None:
            direction = np.full_like(omega, sea.direction_rad)
        else:
            direction = _spread_directions(rng, sea.spreading_s, sea.direction_rad, omega.shape)
    else:
        raise ValueError(f"sea must be a RegularWave or a JonswapSea, got {type(sea).__name__}")
    return WaveField(amp, omega, wavenumber(omega, sea.depth_m), direction, phase, sea.depth_m)


def wave_elevation(field: WaveField, t: Any, x: Any, y: Any) -> np.ndarray:
    """``zeta(x, y, t)`` [m] at inertial points; ``t``, ``x``, ``y`` [s, m, m] broadcast with
    ``field.batch_shape``; returns their broadcast shape."""
    _check_field(field)
    t, x, y = (
        np.asarray(as_float_array(v, n))[..., None] for v, n in ((t, "t"), (x, "x"), (y, "y"))
    )
    for v, n in ((t, "t"), (x, "x"), (y, "y")):
        check_finite(v, n)
    theta = (
        field.omega_rad_s * t
        - field.wavenumber_rad_m
        * (x * np.cos(field.direction_rad) + y * np.sin(field.direction_rad))
        + field.phase_rad
    )
    return np.sum(field.amplitude_m * np.cos(theta), axis=-1)


def _check_field(field: Any) -> None:
    if not isinstance(field, WaveField):
        raise ValueError(
            f"field must be a WaveField (from waves.realise), got {type(field).__name__}"
        )


# ---------------------------------------------------------------------------- the hull
@dataclass(frozen=True)
class Hull:
    """Waterplane and hydrostatics of the TransBoat as the waves see it (no drawing is published:
    dimensions chosen to match Table I, see ``docs/design/effects.md``).

    The waterplane is five wall-sided rectangles at one draft: a square main hull at the centre
    and four outriggers whose centres sit at ``L = l + 0.4435`` on the body axes (stern, starboard,
    bow, port: thrusters 1-4), so the span is ``2 (L + outrigger_radial_m / 2)`` = 1.2 m at
    ``l = 0`` and 2.2 m at ``l = 0.5`` m (Table I).

    Attributes:
        mass_kg: displacement (Table I: 42 kg) > 0.
        main_length_m, main_width_m: main hull waterplane along body x / y > 0 [m].
        outrigger_radial_m, outrigger_tangential_m: each outrigger's waterplane along / across
            its arm > 0 [m].
        cog_height_m: centre of gravity above the keel (``KG``) >= 0 [m].
        water_density_kg_m3: > 0 (fresh water, the pool).
        inertia_coefficient: scale on the horizontal Froude-Krylov loads (1: pure Froude-Krylov;
            a Morison-type ``C_M = 1 + C_A`` accounts for diffraction), in [0, 3].
        reflection_coefficient: ``R`` in the mean drift ``0.5 rho g a^2 B R^2``, in [0, 1]; ``None``
            for Ursell's (1947) fixed thin barrier of the hull's draft, ``R(k T)``.
    """

    mass_kg: float = 42.0
    main_length_m: float = 0.56
    main_width_m: float = 0.56
    outrigger_radial_m: float = 0.313
    outrigger_tangential_m: float = 0.25
    cog_height_m: float = 0.15
    water_density_kg_m3: float = WATER_DENSITY
    inertia_coefficient: float = 1.0
    reflection_coefficient: float | None = None

    def __post_init__(self) -> None:
        pos = (0.0, math.inf, "", True)
        _set_scalars(
            self,
            "hull.",
            mass_kg=(0.0, math.inf, "kg", True),
            main_length_m=pos,
            main_width_m=pos,
            outrigger_radial_m=pos,
            outrigger_tangential_m=pos,
            cog_height_m=(0.0, 10.0, "m"),
            water_density_kg_m3=pos,
            inertia_coefficient=(0.0, 3.0, ""),
            reflection_coefficient=(0.0, 1.0, ""),
        )

    @property
    def waterplane_area_m2(self) -> float:
        return (
            self.main_length_m * self.main_width_m
            + 4.0 * self.outrigger_radial_m * self.outrigger_tangential_m
        )

    @property
    def displacement_m3(self) -> float:
        return self.mass_kg / self.water_density_kg_m3

    @property
    def draft_m(self) -> float:
        """``T = volume / waterplane area`` [m]: wall-sided hulls, one draft for every ``l``."""
        return self.displacement_m3 / self.waterplane_area_m2

    def patches(self, L: Any) -> tuple[np.ndarray, np.ndarray]:
        """Rectangles of the waterplane: centres ``(..., 5, 2)`` [m] (body x, y) for lever arms
        ``L (...)`` [m], and sizes ``(5, 2)`` [m]; order main, stern, starboard, bow, port."""
        L = np.asarray(L, dtype=np.float64)[..., None]
        zero = np.zeros_like(L)
        cx = np.concatenate([zero, -L, zero, L, zero], axis=-1)
        cy = np.concatenate([zero, zero, L, zero, -L], axis=-1)
        r, t = self.outrigger_radial_m, self.outrigger_tangential_m
        sizes = np.array([[self.main_length_m, self.main_width_m], [r, t], [t, r], [r, t], [t, r]])
        return np.stack([cx, cy], axis=-1), sizes


#: The default hull (dimensions in ``docs/design/effects.md``).
HULL = Hull()


# ---------------------------------------------------------------------------- loads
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


def _depth_factors(k: np.ndarray, h: float, T: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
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


def _ursell_reflection(kT: np.ndarray) -> np.ndarray:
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
    _check_field(field)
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
    s_b, d0, d1 = _depth_factors(k, field.depth_m, T)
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
        R = _ursell_reflection(k * hull.draft_m)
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
