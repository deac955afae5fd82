"""Roll and pitch: hydrostatics, the exact oscillator step, and the expanded form's stability."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from transboat_gym.dynamics import attitude as att_mod
from transboat_gym.dynamics.attitude import (
    AttitudeParams,
    attitude_step,
    natural_frequency,
    restoring_stiffness,
    roll_pitch_inertia,
    thrust_heel,
)
from transboat_gym.dynamics.hull import HULL, Hull
from transboat_gym.dynamics.wave_loads import oscillating_loads
from transboat_gym.dynamics.waves import POOL_TURBULENT, realise

ATT = AttitudeParams()


def test_restoring_is_rho_g_waterplane_inertia_plus_volume_term():
    """K = rho g (sum A_i y_i^2 + own inertias + V (KB - KG)), worked out by hand at l = 0."""
    h = HULL
    L = 0.4435
    Ao = h.outrigger_radial_m * h.outrigger_tangential_m
    I_wp = (
        h.main_width_m**3 * h.main_length_m / 12
        + 2 * Ao * (L**2 + h.outrigger_radial_m**2 / 12)
        + 2 * Ao * h.outrigger_tangential_m**2 / 12
    )
    K = (
        h.water_density_kg_m3
        * 9.80665
        * (I_wp + h.displacement_m3 * (h.draft_m / 2 - h.cog_height_m))
    )
    np.testing.assert_allclose(restoring_stiffness(0.0), [K, K], rtol=1e-12)


def test_restoring_and_inertia_grow_with_expansion():
    l = np.linspace(0, 0.5, 11)
    K = restoring_stiffness(l)[:, 0]
    I = roll_pitch_inertia(ATT, l)[:, 0]
    assert np.all(np.diff(K) > 0) and np.all(np.diff(I) > 0)
    # the outriggers' A L^2 dominates: K roughly quadruples from 1.2 m to 2.2 m
    assert 3.0 < K[-1] / K[0] < 5.0
    # stiffness grows faster than inertia: the expanded form is stiffer per unit inertia
    assert natural_frequency(ATT, 0.5)[0] > natural_frequency(ATT, 0.0)[0]


def test_free_decay_matches_the_analytic_damped_frequency():
    zeta = 0.08
    p = AttitudeParams(damping_ratio=zeta)
    for l in (0.0, 0.5):
        wn = natural_frequency(p, l)[0]
        wd = wn * math.sqrt(1 - zeta**2)
        x = np.array([0.05, 0.0, -0.02, 0.1])
        dt = 0.001
        phi = []
        for _ in range(4000):
            x = attitude_step(p, x, np.zeros(2), l, dt)
            phi.append(x[0])
        phi = np.array(phi)
        up = np.flatnonzero((phi[:-1] < 0) & (phi[1:] >= 0))
        period = np.mean(np.diff(up)) * dt
        assert 2 * math.pi / period == pytest.approx(wd, rel=2e-3)
        # logarithmic decrement over one period: exp(-zeta wn T)
        peaks = [phi[a:b].max() for a, b in itertools.pairwise(up)]
        assert peaks[1] / peaks[0] == pytest.approx(math.exp(-zeta * wn * period), rel=1e-3)


def test_forced_step_is_exact_against_solve_ivp(rng):
    l = 0.3
    K = restoring_stiffness(l)[0]
    I = roll_pitch_inertia(ATT, l)[0]
    b = 2 * ATT.damping_ratio * math.sqrt(K * I)
    x0 = rng.normal(0, 0.05, 4)
    moment = np.array([3.0, -1.5])
    dt = 0.37
    out = attitude_step(ATT, x0, moment, l, dt)
    for axis in (0, 1):
        sol = solve_ivp(
            lambda t, y, m=moment[axis]: [y[1], (m - b * y[1] - K * y[0]) / I],
            (0, dt),
            x0[2 * axis : 2 * axis + 2],
            rtol=1e-12,
            atol=1e-14,
        )
        np.testing.assert_allclose(
            out[2 * axis : 2 * axis + 2], sol.y[:, -1], rtol=1e-8, atol=1e-12
        )
    # two half steps equal one full step (it is an exact solution, not an approximation)
    half = attitude_step(ATT, attitude_step(ATT, x0, moment, l, dt / 2), moment, l, dt / 2)
    np.testing.assert_allclose(half, out, rtol=1e-12, atol=1e-15)


def test_static_heel_under_constant_moment():
    x = np.zeros(4)
    for _ in range(200):
        x = attitude_step(ATT, x, [2.0, -1.0], 0.1, 0.1)
    K = restoring_stiffness(0.1)[0]
    np.testing.assert_allclose(x, [2.0 / K, 0.0, -1.0 / K, 0.0], atol=1e-9)


def test_thrust_heel_signs():
    m = thrust_heel(ATT, [5.0, 0.0, 5.0, 0.0])  # sway to starboard, pushed below the hull
    assert m[0] < 0 and m[1] == 0  # rolls to port
    m = thrust_heel(ATT, [0.0, 5.0, 0.0, 5.0])  # surge
    assert m[0] == 0 and m[1] > 0  # bow up
    assert np.array_equal(
        thrust_heel(AttitudeParams(thrust_heel_lever_m=0.0), np.ones(4)), np.zeros(2)
    )


def _oscillation(l, seconds=30.0, n=16, dt=0.02):
    rng = np.random.default_rng(11)
    field = realise(POOL_TURBULENT, rng, n)
    q = np.zeros((n, 6))
    q[:, 2] = rng.uniform(-math.pi, math.pi, n)
    x = np.zeros((n, 4))
    samples = []
    for i in range(int(seconds / dt)):
        _, heel = oscillating_loads(field, (i + 0.5) * dt, q, l)
        x = attitude_step(ATT, x, heel, l, dt)
        if i * dt > 10.0:
            samples.append(x[:, 0::2])
    return np.std(samples, axis=0).mean(axis=0)


def test_expanded_form_rolls_and_pitches_less_in_the_pool_waves():
    contracted, expanded = _oscillation(0.0), _oscillation(0.5)
    reduction = 1 - expanded / contracted
    # the paper measures 32.6 % (roll) and 36.1 % (pitch) in turbulent water; this model gives
    # more (~55-60 %, see docs/design/effects.md). The test holds the direction and magnitude.
    assert np.all(reduction > 0.2) and np.all(reduction < 0.8)
    assert np.all(np.degrees(contracted) > 0.5) and np.all(np.degrees(contracted) < 10)


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (
            lambda: AttitudeParams(damping_ratio=1.0),
            r"attitude.damping_ratio must lie in \[0.0, 0.999\]",
        ),
        (
            lambda: AttitudeParams(added_inertia_ratio=-0.1),
            r"attitude.added_inertia_ratio must lie",
        ),
        (
            lambda: roll_pitch_inertia(AttitudeParams(outrigger_mass_kg=11.0), 0.0),
            "outrigger_mass_kg must be <",
        ),
        (lambda: restoring_stiffness(0.0, Hull(cog_height_m=2.0)), "leaves GM <= 0"),
        (
            lambda: attitude_step(ATT, np.zeros(3), np.zeros(2), 0.0, 0.1),
            r"x must have shape \(\.\.\., 4\)",
        ),
        (lambda: attitude_step(ATT, np.zeros(4), np.zeros(3), 0.0, 0.1), r"moment must have shape"),
        (lambda: attitude_step(ATT, np.zeros(4), np.zeros(2), 0.0, 0.0), r"dt must lie in \(0.0"),
        (
            lambda: attitude_step(ATT, np.zeros(4), np.zeros(2), 0.9, 0.1),
            r"l must lie in \[0.0, 0.5\]",
        ),
        (lambda: att_mod.thrust_heel(ATT, [np.nan, 0, 0, 0]), "f must be finite"),
    ],
)
def test_bad_input_raises(make, match):
    with pytest.raises(ValueError, match=match):
        make()
