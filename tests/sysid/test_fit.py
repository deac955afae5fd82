"""Round trips of the identification (Section III-B) on synthetic takes with known parameters."""

from __future__ import annotations

import numpy as np
import pytest

from transboat_gym.dynamics.drag import QuadraticDrag
from transboat_gym.dynamics.params import HYDRO_NAMES, PAPER_PARAMS
from transboat_gym.sysid import (
    fit_expansion,
    generate_set,
    identify,
    regress,
    synthetic_log,
    validate,
)

# Deliberately not Table II, so that a fit that merely returns its start cannot pass.
_FACTORS = {"m1": 1.3, "m2": 1.3, "m3": 0.8, "Xu": 0.8, "Yv": 0.8, "Nr": 1.3}
TRUTH = PAPER_PARAMS.replace(**{n: getattr(PAPER_PARAMS, n) * _FACTORS[n] for n in HYDRO_NAMES})
EXPANSIONS = np.linspace(0.0, 0.5, 6)
GRID = np.linspace(0.0, 0.5, 51)


def _worst_relative_error(params) -> dict[str, float]:
    got, want = params.hydro(GRID), TRUTH.hydro(GRID)
    return {n: float(np.max(np.abs(getattr(got, n) / getattr(want, n) - 1.0))) for n in HYDRO_NAMES}


def test_noiseless_round_trip_recovers_the_parameter_functions():
    params, report = identify(generate_set(TRUTH, EXPANSIONS, rate_hz=30.0))
    err = _worst_relative_error(params)
    assert max(err.values()) < 1e-3, err
    assert params.m1.shape == (3,)
    assert sorted(report["points"]) == pytest.approx(list(EXPANSIONS))


def _noisy_round_trip(seed: int) -> dict[str, float]:
    # Mocap-like pose noise (1 mm, 0.5 deg) at 120 Hz; u, v, r are the Savitzky-Golay estimates
    # from the noisy poses (manoeuvres.estimate_velocities), not the true velocities.
    rng = np.random.default_rng(seed)
    logs = generate_set(TRUTH, EXPANSIONS, rng, noise=(1e-3, np.deg2rad(0.5)))
    params, _ = identify(logs)
    return _worst_relative_error(params)


def test_noisy_round_trip_within_three_percent():
    err = _noisy_round_trip(1)
    assert max(err.values()) < 0.03, err


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 2, 3, 4])
def test_noisy_round_trip_within_three_percent_on_other_seeds(seed):
    err = _noisy_round_trip(seed)
    assert max(err.values()) < 0.03, err


# m1 != m2 and Xu != Yv: only the asymmetric fit can recover these.
_ASYM = {"m1": 1.3, "m2": 1.1, "m3": 0.8, "Xu": 0.8, "Yv": 1.25, "Nr": 1.3}
ASYMMETRIC = PAPER_PARAMS.replace(**{n: getattr(PAPER_PARAMS, n) * _ASYM[n] for n in HYDRO_NAMES})


def test_asymmetric_fit_recovers_asymmetric_parameters():
    l = 0.2
    logs = generate_set(ASYMMETRIC, [l])[l]
    got = fit_expansion(logs, l, symmetric=False)
    want = ASYMMETRIC.hydro(l)
    for n in HYDRO_NAMES:
        assert got[n] == pytest.approx(float(getattr(want, n)), rel=1e-3), n
    assert got["m1"] / got["m2"] == pytest.approx(1.3 / 1.1, rel=1e-3)
    # the symmetric fit cannot: it must tie the twins, and miss
    sym = fit_expansion(logs, l, symmetric=True)
    assert sym["m1"] == sym["m2"]
    assert abs(sym["Yv"] / float(want.Yv) - 1.0) > 0.05


DRAG = QuadraticDrag(X_uu=[-100.0, 150.0, 40.0], N_rr=[30.0, 10.0, 2.0])


def test_rich_round_trip_recovers_masses_damping_and_drag():
    # 30 Hz keeps it quick; generator and fit share the step, so the round trip is exact.
    logs = generate_set(TRUTH, [0.0, 0.25, 0.5], rate_hz=30.0, drag=DRAG)
    params, report = identify(logs, model="rich")
    grid = np.linspace(0.0, 0.5, 11)
    for n in HYDRO_NAMES:
        np.testing.assert_allclose(
            getattr(params.hydro(grid), n), getattr(TRUTH.hydro(grid), n), rtol=1e-3, err_msg=n
        )
    np.testing.assert_allclose(report["drag"].at(grid), DRAG.at(grid), rtol=1e-3)
    assert report["thrust_time_constant_s"] == 0.15
    # held-out validation on fresh takes of the same boat is ~0; the paper model misses them
    fresh = generate_set(TRUTH, [0.1], rate_hz=30.0, duration_s=5.0, drag=DRAG)
    assert validate(fresh, params, report["drag"])["rms_speed"] < 1e-6
    assert validate(fresh, TRUTH)["rms_speed"] > 1e-2


def test_fixed_parameters_are_held():
    l = 0.25
    logs = generate_set(TRUTH, [l], rate_hz=30.0, drag=DRAG)[l]
    h = TRUTH.hydro(l)
    held = {n: float(getattr(h, n)) for n in ("m1", "m3", "Xu", "Nr")}
    got = fit_expansion(logs, l, model="rich", fixed=held)
    assert got["m1"] == got["m2"] == held["m1"] and got["Nr"] == held["Nr"]
    assert got["X_uu"] == pytest.approx(float(DRAG.at(l)[0]), rel=1e-4)
    with pytest.raises(ValueError, match="cannot fix X_uu"):
        fit_expansion(logs, l, model="paper", fixed={"X_uu": 1.0})


def test_symmetric_option_keeps_twins_equal():
    logs = generate_set(TRUTH, [0.3])[0.3]
    sym = fit_expansion(logs, 0.3, symmetric=True)
    assert sym["m1"] == sym["m2"] and sym["Xu"] == sym["Yv"]


def test_regress_returns_table_ii_order():
    points = {
        l: {n: float(getattr(PAPER_PARAMS.hydro(l), n)) for n in HYDRO_NAMES} for l in EXPANSIONS
    }
    params = regress(points, order=2)
    for n in HYDRO_NAMES:
        np.testing.assert_allclose(getattr(params, n), getattr(PAPER_PARAMS, n), rtol=1e-8)
    with pytest.raises(ValueError, match="needs 3 expansions"):
        regress(dict(list(points.items())[:2]))


def _log():
    return synthetic_log(TRUTH, 0.1, "straight", 1.0)


@pytest.mark.parametrize(
    ("spoil", "match"),
    [
        (lambda g: g.pop("r"), "log 0 lacks column.* r"),
        (lambda g: g["t"].__setitem__(5, g["t"][3]), "time is not increasing at row 5"),
        (lambda g: g["u"].__setitem__(7, np.nan), "column u is not finite .* at row 7"),
        (lambda g: [g.__setitem__(k, v[:4]) for k, v in list(g.items())], "too short: 4 rows"),
    ],
)
def test_bad_logs_raise_naming_the_problem(spoil, match):
    log = _log()
    spoil(log)
    with pytest.raises(ValueError, match=match):
        fit_expansion([log], 0.1)


def test_residuals_per_run_are_reported():
    logs = generate_set(TRUTH, [0.3])[0.3]
    got = fit_expansion(logs, 0.3)
    assert set(got["runs"]) == {"straight", "circle", "spin"}
    assert all(r["rms_speed"] < 1e-6 and r["rows"] == 960 for r in got["runs"].values())


def test_bad_arguments_raise():
    with pytest.raises(ValueError, match="valid ones are: 'straight', 'circle', 'spin'"):
        synthetic_log(TRUTH, 0.1, "zigzag", 1.0)
    with pytest.raises(ValueError, match=r"column l is 0\.1 m"):
        fit_expansion([_log()], 0.2)
    with pytest.raises(ValueError, match="not free parameters"):
        fit_expansion([_log()], 0.1, bounds={"m2": (1.0, 2.0)})
    with pytest.raises(ValueError, match=r"unknown model structure 'linear'.*'paper', 'rich'"):
        fit_expansion([_log()], 0.1, model="linear")
    with pytest.raises(ValueError, match="unknown argument"):
        identify({0.1: [_log()]}, order=0, window=3)
