"""Wave loads on the hull against independent references (brute-force quadrature, the analytic
drift, the long-wave limit)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad

from transboat_gym.dynamics import PAPER_PARAMS
from transboat_gym.dynamics.attitude import restoring_stiffness
from transboat_gym.dynamics.hull import HULL, Hull
from transboat_gym.dynamics.water import GRAVITY, POOL_DEPTH_M
from transboat_gym.dynamics.wave_loads import (
    depth_factors,
    mean_drift,
    oscillating_loads,
    ursell_reflection,
    wave_loads,
)
from transboat_gym.dynamics.waves import (
    CALM,
    POOL_TURBULENT,
    JonswapSea,
    WaveField,
    realise,
    wavenumber,
)


def regular_field(freq=1.5, height=0.067, direction=0.0, phase=0.0, depth=POOL_DEPTH_M):
    w = 2 * math.pi * freq
    return WaveField(height / 2, w, wavenumber(w, depth), direction, phase, depth)


def _brute_force(field, t, q, l, hull=HULL, n=120):
    """Midpoint-rule integration of the Froude-Krylov pressure over each rectangle."""
    centres, sizes = hull.patches(PAPER_PARAMS.lever_arm(l))
    T, h = hull.draft_m, field.depth_m
    rho_g = hull.water_density_kg_m3 * GRAVITY
    c, s = math.cos(q[2]), math.sin(q[2])
    out = np.zeros(5)
    for j in range(field.amplitude_m.shape[-1]):
        a, w, k, b, ph = (
            float(v[j])
            for v in (
                field.amplitude_m,
                field.omega_rad_s,
                field.wavenumber_rad_m,
                field.direction_rad,
                field.phase_rad,
            )
        )

        def P(z, k=k):
            return math.cosh(k * (z + h)) / math.cosh(k * h)

        d0 = quad(P, -T, 0)[0]
        d1 = quad(lambda z, P=P: z * P(z), -T, 0)[0]
        lever = hull.cog_height_m - T - d1 / d0
        for (cx, cy), (lx, ly) in zip(centres, sizes, strict=True):
            xs = cx + ((np.arange(n) + 0.5) / n - 0.5) * lx
            ys = cy + ((np.arange(n) + 0.5) / n - 0.5) * ly
            X, Y = np.meshgrid(xs, ys, indexing="ij")
            dA = lx * ly / n**2
            th = (
                w * t
                - k * (math.cos(b) * (q[0] + c * X - s * Y) + math.sin(b) * (q[1] + s * X + c * Y))
                + ph
            )
            zeta = a * np.cos(th)
            gx, gy = a * k * math.cos(b) * np.sin(th), a * k * math.sin(b) * np.sin(th)
            fx = -rho_g * d0 * (c * gx + s * gy) * dA
            fy = -rho_g * d0 * (-s * gx + c * gy) * dA
            out += [
                fx.sum(),
                fy.sum(),
                (X * fy - Y * fx).sum(),
                (-rho_g * P(-T) * Y * zeta * dA).sum() - lever * fy.sum(),
                (rho_g * P(-T) * X * zeta * dA).sum() + lever * fx.sum(),
            ]
    return out


@pytest.mark.parametrize("l", [0.0, 0.3, 0.5])
def test_first_order_loads_equal_brute_force_quadrature(rng, l):
    field = realise(JonswapSea(0.1, 1.5, spreading_s=3.0, n_components=4), rng)
    q = np.array([0.3, -0.2, 0.7, 0.0, 0.0, 0.0])
    tau, heel = oscillating_loads(field, 1.234, q, l)
    ref = _brute_force(field, 1.234, q, l)
    np.testing.assert_allclose(np.concatenate([tau, heel]), ref, rtol=2e-4, atol=1e-4)


def test_first_order_force_averages_to_zero_over_a_period():
    field = regular_field(direction=0.4)
    period = 1 / 1.5
    t = np.linspace(0, period, 400, endpoint=False)
    q = np.zeros((t.size, 6))
    tau, heel = oscillating_loads(field, t, q, 0.2)
    amplitude = np.abs(tau).max(axis=0)
    assert (amplitude[:2] > 1.0).all()  # a real force: newtons
    np.testing.assert_allclose(tau.mean(axis=0), 0.0, atol=1e-9 * amplitude.max())
    np.testing.assert_allclose(heel.mean(axis=0), 0.0, atol=1e-9 * np.abs(heel).max())


def test_hull_size_attenuates_the_force_differently_for_each_form():
    """The hull averages the wave over its waterplane: 1.2 and 2.2 m spans feel different forces."""
    field = regular_field(direction=math.pi / 4)
    t = np.linspace(0, 1 / 1.5, 200, endpoint=False)[:, None]
    amp = [np.abs(oscillating_loads(field, t, np.zeros(6), l)[0][..., 0]).max() for l in (0.0, 0.5)]
    # a point-sized hull of the same waterplane would feel the undiminished Froude-Krylov force
    k = float(field.wavenumber_rad_m[0])
    _, d0, _ = depth_factors(np.array(k), 0.4, HULL.draft_m)
    point = HULL.water_density_kg_m3 * GRAVITY * HULL.waterplane_area_m2 * d0 * k * 0.0335
    assert max(amp) < 0.6 * point * math.cos(math.pi / 4)
    assert abs(amp[0] - amp[1]) > 0.3 * max(amp)


def test_long_wave_roll_moment_is_stiffness_times_slope():
    """In long waves the Froude-Krylov moment is rho g V GM times the wave slope."""
    depth = math.inf
    for l in (0.0, 0.5):
        w = 0.3  # rad/s: wavelength ~ 680 m
        k = float(wavenumber(w, depth))
        a = 0.05
        field = WaveField(a, w, k, math.pi / 2, 0.0, depth)  # beam waves (travelling to +y)
        # at t = pi / (2 w) the surface at the origin is zeta = a sin(k y) ~ a k y: slope a k
        _, heel = oscillating_loads(field, math.pi / (2 * w), np.zeros(6), l)
        K = restoring_stiffness(l)[0]
        # starboard side up: the boat heels to port, phi = -slope
        assert heel[0] == pytest.approx(-K * a * k, rel=1e-3)


def test_mean_drift_matches_the_analytic_formula():
    a, R = 0.04, 0.7
    hull = Hull(reflection_coefficient=R)
    rho_g = hull.water_density_kg_m3 * GRAVITY
    field = regular_field(height=2 * a)
    for l in (0.0, 0.5):
        B = HULL.main_width_m + 2 * HULL.outrigger_radial_m  # head waves: no overlap, gaps open
        drift = mean_drift(field, np.zeros(6), l, hull)
        np.testing.assert_allclose(drift, [0.5 * rho_g * a**2 * B * R**2, 0.0, 0.0], atol=1e-12)
    # oblique waves on a rotated boat: along the propagation direction, no yaw moment
    field = regular_field(height=2 * a, direction=1.0)
    q = np.zeros((3, 6))
    q[:, 2] = [0.0, 0.3, -2.0]
    drift = mean_drift(field, q, 0.25, hull)
    rel = 1.0 - q[:, 2]
    np.testing.assert_allclose(
        np.arctan2(drift[:, 1], drift[:, 0]), np.angle(np.exp(1j * rel)), atol=1e-12
    )
    np.testing.assert_allclose(drift[:, 2], 0.0, atol=1e-12)


def test_ursell_reflection_limits():
    R = ursell_reflection(np.array([0.0, 1e-3, 0.5, 3.0, 30.0]))
    assert R[0] == 0.0 and R[1] < 1e-5
    assert np.all(np.diff(R) > 0) and R[-1] == pytest.approx(1.0, abs=1e-6)


def test_calm_sea_gives_exactly_zero_loads(rng):
    field = realise(CALM, rng, 2)
    loads = wave_loads(field, 3.0, np.ones((2, 6)), 0.1)
    for part in loads:
        assert np.array_equal(part, np.zeros_like(part))


def test_loads_broadcast_over_boats(rng):
    field = realise(POOL_TURBULENT, rng, 5)
    q = np.zeros((5, 6))
    q[:, 2] = np.linspace(0, 3, 5)
    l = np.linspace(0, 0.5, 5)
    batched = wave_loads(field, 2.0, q, l)
    for i in range(5):
        one = WaveField(
            field.amplitude_m[i],
            field.omega_rad_s[i],
            field.wavenumber_rad_m[i],
            field.direction_rad[i],
            field.phase_rad[i],
        )
        single = wave_loads(one, 2.0, q[i], l[i])
        for b, s in zip(batched, single, strict=True):
            np.testing.assert_allclose(b[i], s, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (lambda: wave_loads(regular_field(), 0.0, np.zeros(5), 0.1), r"q must have shape"),
        (lambda: wave_loads(regular_field(), 0.0, np.zeros(6), 0.7), r"l must lie in \[0.0, 0.5\]"),
        (lambda: wave_loads(regular_field(), np.nan, np.zeros(6), 0.1), "t must be finite"),
        (lambda: wave_loads(None, 0.0, np.zeros(6), 0.1), "field must be a WaveField"),
        (
            lambda: oscillating_loads(regular_field(depth=0.05), 0.0, np.zeros(6), 0.1),
            "must exceed the hull's draft",
        ),
    ],
)
def test_bad_input_raises(make, match):
    with pytest.raises(ValueError, match=match):
        make()
