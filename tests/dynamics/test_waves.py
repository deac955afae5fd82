"""Waves: the dispersion relation and the sea states' random realisation (their loads on the
hull: test_wave_loads.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from transboat_gym.dynamics.water import GRAVITY
from transboat_gym.dynamics.waves import (
    POOL_TURBULENT,
    JonswapSea,
    RegularWave,
    jonswap_spectrum,
    realise,
    wave_elevation,
    wavenumber,
)


def test_dispersion_relation_is_solved():
    omega = np.linspace(0.1, 40.0, 200)
    for h in (0.05, 0.4, 3.0):
        k = wavenumber(omega, h)
        np.testing.assert_allclose(GRAVITY * k * np.tanh(k * h), omega**2, rtol=1e-12)
    np.testing.assert_allclose(wavenumber(omega, math.inf), omega**2 / GRAVITY, rtol=0)
    # shallow limit: k -> omega / sqrt(g h)
    assert wavenumber(0.01, 0.4) == pytest.approx(0.01 / math.sqrt(GRAVITY * 0.4), rel=1e-4)


def test_pool_wavelength_at_1p5_hz_is_shorter_than_the_hull():
    wavelength = 2 * math.pi / wavenumber(2 * math.pi * 1.5, 0.4)
    assert 0.68 < wavelength < 0.71  # ~0.7 m, vs the 1.2-2.2 m boat


def test_pool_preset_follows_the_rayleigh_mapping():
    # mean of Rayleigh heights = sqrt(2 pi m0) = sqrt(2 pi) / 4 Hs
    assert math.sqrt(2 * math.pi) / 4 * POOL_TURBULENT.hs_m == pytest.approx(0.067)
    assert POOL_TURBULENT.peak_frequency_hz == 1.5


def test_jonswap_realisation_has_the_exact_hs_and_the_spectrum(rng):
    sea = JonswapSea(hs_m=0.1, peak_frequency_hz=1.5, n_components=200, band=(0.3, 6.0))
    field = realise(sea, rng, 3)
    assert field.amplitude_m.shape == (3, 200)
    np.testing.assert_allclose(4 * np.sqrt(field.m0), 0.1, rtol=1e-12)
    # the DNV normalisation already gives Hs to about 1 % before our rescaling
    w = np.linspace(0.3, 6.0, 20001) * 2 * math.pi * 1.5
    m0 = np.trapezoid(jonswap_spectrum(w, 0.1, 2 * math.pi * 1.5, 3.3), w)
    assert 4 * math.sqrt(m0) == pytest.approx(0.1, rel=0.02)
    # energy peaks near the peak frequency
    j = np.argmax(field.amplitude_m, axis=-1)
    np.testing.assert_allclose(field.omega_rad_s[np.arange(3), j] / (2 * math.pi), 1.5, rtol=0.1)


def test_elevation_variance_matches_m0(rng):
    field = realise(POOL_TURBULENT, rng)
    t = np.arange(0, 600, 0.05)
    zeta = wave_elevation(field, t, 0.0, 0.0)
    assert zeta.shape == t.shape
    assert np.var(zeta) == pytest.approx(float(field.m0), rel=0.1)


def test_spreading_draws_directions_around_the_mean(rng):
    sea = JonswapSea(0.1, 1.5, direction_rad=0.5, spreading_s=5.0, n_components=1000)
    d = realise(sea, rng).direction_rad - 0.5
    assert abs(np.mean(d)) < 0.05
    # cos-2s: circular std ~ sqrt(2 / (s + 1))
    assert np.std(d) == pytest.approx(math.sqrt(2 / 6), rel=0.15)


def test_same_seed_same_field():
    a = realise(POOL_TURBULENT, np.random.default_rng(3), 4)
    b = realise(POOL_TURBULENT, np.random.default_rng(3), 4)
    for name in ("amplitude_m", "omega_rad_s", "direction_rad", "phase_rad"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    c = realise(POOL_TURBULENT, np.random.default_rng(4), 4)
    assert not np.array_equal(a.phase_rad, c.phase_rad)


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (lambda: RegularWave(0.0, 0.05), r"frequency_hz must lie in \(0.0"),
        (lambda: RegularWave(1.5, -0.1), r"height_m must lie in \[0.0"),
        (lambda: RegularWave(1.5, 0.1, direction_rad=math.nan), "direction_rad must be finite"),
        (lambda: RegularWave(1.5, 0.1, depth_m=0.0), r"depth_m must lie in \(0.0"),
        (lambda: JonswapSea(0.1, 1.5, gamma=0.5), r"gamma must lie in \[1.0, 20.0\]"),
        (lambda: JonswapSea(0.1, 1.5, n_components=0), r"n_components must be an integer"),
        (lambda: JonswapSea(0.1, 1.5, band=(2.0, 1.0)), "band must satisfy"),
        (lambda: JonswapSea(0.1, 1.5, spreading_s=-1.0), r"spreading_s must lie in \(0.0"),
        (lambda: realise(POOL_TURBULENT, 42), "rng must be a numpy.random.Generator"),
        (lambda: realise("calm", np.random.default_rng()), "sea must be a RegularWave or"),
        (lambda: wavenumber(-1.0), r"omega must lie in \[0.0"),
    ],
)
def test_bad_input_raises(make, match):
    with pytest.raises(ValueError, match=match):
        make()
