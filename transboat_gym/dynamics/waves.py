"""Waves (opt-in, beyond the paper): sea states and their random realisation.

A sea state (:class:`RegularWave`, :class:`JonswapSea`) is a description; :func:`realise` turns
it, with an explicit ``numpy.random.Generator``, into a :class:`WaveField`: a sum of linear
(Airy) components on water of finite depth,

    zeta(x, y, t) = sum_j a_j cos(omega_j t - k_j (x cos beta_j + y sin beta_j) + phi_j),

with ``omega_j^2 = g k_j tanh(k_j h)`` (the pool is 0.4 m deep). ``beta`` is the direction the
waves travel *towards*, in the inertial frame of ``eta`` (``x`` to ``y`` positive, like ``psi``).
Their loads on the hull are in :mod:`.wave_loads`.

Modelling choices, sources and defaults: ``docs/design/effects.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..validation import as_float_array, check_finite, check_in_range
from .scalars import check_scalar, set_scalar_fields
from .water import GRAVITY, POOL_DEPTH_M

__all__ = [
    "CALM",
    "POOL_MEAN_HEIGHT_M",
    "POOL_TURBULENT",
    "JonswapSea",
    "RegularWave",
    "WaveField",
    "check_wave_field",
    "jonswap_spectrum",
    "realise",
    "wave_elevation",
    "wavenumber",
]

#: The paper's wave field: "a frequency of approximately 1.5 Hz and an average height of 6.7 cm".
POOL_MEAN_HEIGHT_M = 0.067


def _depth(value: Any) -> float:
    """A water depth [m]: > 0, or ``math.inf`` for deep water."""
    if isinstance(value, (int, float)) and value == math.inf:
        return math.inf
    return check_scalar(value, "depth_m", 0.0, math.inf, "m", open_lo=True)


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
        set_scalar_fields(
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
        set_scalar_fields(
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
    check_wave_field(field)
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


def check_wave_field(field: Any) -> None:
    """A ``ValueError`` unless ``field`` is a :class:`WaveField` (the check of every function
    that takes one)."""
    if not isinstance(field, WaveField):
        raise ValueError(
            f"field must be a WaveField (from waves.realise), got {type(field).__name__}"
        )
