"""The composed plant: the paper preset is the paper's step, each effect does what it says."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from transboat_gym import dynamics as dyn
from transboat_gym.dynamics import PAPER_PARAMS
from transboat_gym.dynamics.current import Current
from transboat_gym.dynamics.hull import HULL, Hull
from transboat_gym.dynamics.plant import PlantConfig, PlantState, plant_reset, plant_step
from transboat_gym.dynamics.water import GRAVITY
from transboat_gym.dynamics.waves import CALM, RegularWave


def run(config, q0, f, l, steps, seed=0, dt=0.1):
    rng = np.random.default_rng(seed)
    state = plant_reset(config, rng, q0, l)
    out = []
    for _ in range(steps):
        state, meas = plant_step(config, state, f, l, dt, rng)
        out.append((state, meas))
    return out


def test_paper_preset_is_bit_identical_to_dynamics_step(rng):
    n = 12
    q = np.zeros((n, 6))
    q[:, 3:] = rng.normal(0, 0.3, (n, 3))
    l = rng.uniform(0, 0.5, n)
    config = PlantConfig.paper()
    assert config.is_paper
    state = plant_reset(config, rng, q, l)
    ref = q.copy()
    for _ in range(50):
        f = rng.uniform(-15, 15, (n, 4))
        state, meas = plant_step(config, state, f, l, 0.1, rng)
        ref = dyn.step(ref, f, l, 0.1)
        assert np.array_equal(state.q, ref)
        assert np.array_equal(meas.q, ref) and meas.valid.all()
    np.testing.assert_allclose(state.time, 5.0)


@pytest.mark.parametrize("sea", [None, CALM])
def test_zero_thrust_boat_in_calm_water_stays_still(sea):
    config = PlantConfig.realistic(sea=sea, sensor=None)
    out = run(config, np.zeros((3, 6)), np.zeros((3, 4)), [0.0, 0.2, 0.5], 100)
    state = out[-1][0]
    assert np.array_equal(state.q, np.zeros((3, 6)))
    assert np.array_equal(state.attitude, np.zeros((3, 4)))


def test_with_current_only_the_boat_drifts_to_the_current_velocity():
    config = PlantConfig.realistic(sea=None, sensor=None, current=Current((0.08, 0.05)))
    q0 = np.zeros((2, 6))
    q0[:, 2] = [0.0, 1.0]
    state = run(config, q0, np.zeros((2, 4)), 0.3, 900)[-1][0]
    psi = state.q[:, 2]
    vx = np.cos(psi) * state.q[:, 3] - np.sin(psi) * state.q[:, 4]
    vy = np.sin(psi) * state.q[:, 3] + np.cos(psi) * state.q[:, 4]
    np.testing.assert_allclose(vx, 0.08, atol=1e-6)
    np.testing.assert_allclose(vy, 0.05, atol=1e-6)


def test_with_waves_only_the_boat_drifts_along_the_waves_at_the_analytic_force():
    """Mean drift 0.5 rho g a^2 B R^2 against the linear damping: mean speed F / Xu."""
    a, R, l = 0.02, 0.6, 0.0
    hull = Hull(reflection_coefficient=R)
    config = PlantConfig(sea=RegularWave(1.5, 2 * a, direction_rad=0.0), hull=hull, substeps=5)
    out = run(config, np.zeros((1, 6)), np.zeros((1, 4)), l, 900)
    q = np.array([s.q[0] for s, _ in out])
    B = HULL.main_width_m + 2 * HULL.outrigger_radial_m
    F = 0.5 * hull.water_density_kg_m3 * GRAVITY * a**2 * B * R**2
    # average over the last 30 s (45 wave periods): the first-order motion averages out
    u_mean = q[-300:, 3].mean()
    assert u_mean == pytest.approx(F / PAPER_PARAMS.hydro(l).Xu, rel=0.03)
    assert np.abs(q[:, 1]).max() < 1e-9 and np.abs(q[:, 2]).max() < 1e-9  # head waves: no sway, yaw
    assert q[:, 3].std() > 0.05 * u_mean  # and the first-order oscillation is there


def test_same_seed_same_run_different_seed_different_run():
    config = PlantConfig.realistic()
    q0 = np.zeros((3, 6))
    f = np.full((3, 4), 2.0)
    a = run(config, q0, f, 0.1, 20, seed=4)
    b = run(config, q0, f, 0.1, 20, seed=4)
    c = run(config, q0, f, 0.1, 20, seed=5)
    for (sa, ma), (sb, mb) in zip(a, b, strict=True):
        assert np.array_equal(sa.q, sb.q) and np.array_equal(ma.q, mb.q)
        assert np.array_equal(sa.attitude, sb.attitude)
    assert not np.array_equal(a[-1][0].q, c[-1][0].q)


def test_realistic_plant_runs_and_rolls():
    config = PlantConfig.realistic()
    out = run(config, np.zeros((4, 6)), np.zeros((4, 4)), [0.0, 0.0, 0.5, 0.5], 150)
    state, meas = out[-1]
    assert np.isfinite(state.q).all()
    roll = np.array([m.attitude[:, 0] for _, m in out[50:]])
    assert 0.1 < np.degrees(roll.std()) < 10
    assert meas.q.shape == (4, 6) and meas.attitude.shape == (4, 2)
    # the mocap noise is there but small
    assert 0 < np.abs(meas.q[:, :2] - state.q[:, :2]).max() < 0.01


def test_thrust_lag_and_limits_reach_the_command():
    config = PlantConfig.realistic(sea=None, sensor=None)
    cmd = np.array([[5.0, 50.0, -5.0, 0.0]])
    out = run(config, np.zeros((1, 6)), cmd, 0.0, 60)  # 6 s: 22 lag time constants
    first, last = out[0][0].thrust[0], out[-1][0].thrust[0]
    target = config.thrusters.target(cmd)[0]  # clipped, then the in-water calibration
    assert 0 < first[0] < target[0]  # lagging after one step
    np.testing.assert_allclose(last, target, atol=1e-4)
    assert last[1] == pytest.approx(config.thrusters.limits.f_max_N[1], abs=1e-4)  # saturated
    # the calibration is exact at the plateau and stronger than the dynamometer near neutral
    assert abs(target[0]) > 5.0 and abs(target[2]) > 5.0


def test_substeps_converge_in_waves():
    sea = RegularWave(1.5, 0.05, direction_rad=0.7)
    q0 = np.zeros((1, 6))
    a = run(PlantConfig(sea=sea, substeps=10), q0, np.zeros((1, 4)), 0.2, 30)[-1][0].q
    b = run(PlantConfig(sea=sea, substeps=20), q0, np.zeros((1, 4)), 0.2, 30)[-1][0].q
    c = run(PlantConfig(sea=sea, substeps=2), q0, np.zeros((1, 4)), 0.2, 30)[-1][0].q
    assert np.abs(a - b).max() < 0.2 * np.abs(c - b).max()


def test_step_leaves_the_state_untouched(rng):
    config = PlantConfig.realistic()
    state = plant_reset(config, rng, np.zeros((2, 6)), 0.0)
    copies = [np.copy(x) for x in (state.q, state.time, state.thrust, state.attitude)]
    plant_step(config, state, np.ones((2, 4)), 0.0, 0.1, rng)
    for before, after in zip(
        copies, (state.q, state.time, state.thrust, state.attitude), strict=True
    ):
        assert np.array_equal(before, after)


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda c, s, r: plant_step(c, s, np.zeros((2, 3)), 0.0, 0.1, r), r"f_cmd must have shape"),
        (lambda c, s, r: plant_step(c, s, np.zeros((3, 4)), 0.0, 0.1, r), "f_cmd has 3 boats"),
        (
            lambda c, s, r: plant_step(c, s, np.zeros((2, 4)), [0.1, 0.2, 0.3], 0.1, r),
            r"l must be a scalar or",
        ),
        (
            lambda c, s, r: plant_step(c, s, np.zeros((2, 4)), 0.6, 0.1, r),
            r"l must lie in \[0.0, 0.5\]",
        ),
        (lambda c, s, r: plant_step(c, s, np.zeros((2, 4)), 0.0, -0.1, r), "dt must be a positive"),
        (lambda c, s, r: plant_step(c, s, np.zeros((2, 4)), 0.0, 0.1, 7), "rng must be a numpy"),
        (
            lambda c, s, r: plant_step(c, s.q, np.zeros((2, 4)), 0.0, 0.1, r),
            "state must be a PlantState",
        ),
        (
            lambda c, s, r: plant_step(PlantConfig.paper(), s, np.zeros((2, 4)), 0.0, 0.1, r),
            "state does not match config",
        ),
        (lambda c, s, r: plant_reset(c, r, np.zeros(6), 0.0), r"q0 must have shape \(N, 6\)"),
        (
            lambda c, s, r: PlantConfig(sea="calm"),
            "config.sea must be a RegularWave or JonswapSea or None",
        ),
        (lambda c, s, r: PlantConfig(params=None), "config.params must be a TransBoatParams, got"),
        (
            lambda c, s, r: PlantConfig(substeps=0),
            r"config.substeps must be an integer in \[1, 1000\]",
        ),
        (lambda c, s, r: PlantConfig.realistic(waves=None), "unknown plant config field 'waves'"),
    ],
)
def test_bad_input_raises(call, match):
    rng = np.random.default_rng(0)
    config = PlantConfig.realistic()
    state = plant_reset(config, rng, np.zeros((2, 6)), 0.0)
    assert isinstance(state, PlantState)
    with pytest.raises(ValueError, match=match):
        call(config, state, rng)


def test_pool_wave_height_statistics_are_the_papers():
    """The realised POOL_TURBULENT sea: zero-crossing heights average ~6.7 cm at ~1.5 Hz."""
    from transboat_gym.dynamics.waves import POOL_TURBULENT, realise, wave_elevation

    field = realise(POOL_TURBULENT, np.random.default_rng(2))
    t = np.arange(0, 900, 0.01)
    z = wave_elevation(field, t, 0.0, 0.0)
    up = np.flatnonzero((z[:-1] < 0) & (z[1:] >= 0))
    heights = [z[i:j].max() - z[i:j].min() for i, j in itertools.pairwise(up)]
    assert np.mean(heights) == pytest.approx(0.067, rel=0.1)
    # peak at 1.5 Hz; the JONSWAP tail puts the mean up-crossing frequency at ~1.2 fp
    assert 1.6 < len(up) / 900 < 1.95
    assert math.isclose(4 * math.sqrt(float(field.m0)), POOL_TURBULENT.hs_m)
