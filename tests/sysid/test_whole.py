"""Whole-model identification (sysid.whole): hull per expansion, one calibration, the lag."""

import numpy as np
import pytest

from transboat_gym.dynamics.thrusters import ThrustCalibration
from transboat_gym.sysid import labrun, whole

EXPANSIONS = (0.0, 0.25, 0.5)
GAINS = np.array([[0.4, 0.3], [0.2, 0.5], [0.6, 0.1], [0.3, 0.4]])
TAU = 0.2
#: constant thrust patterns like the lab's (straight both ways on both axes at two levels,
#: circles both ways, spins both ways) [N]
PATTERNS = [
    (0, 6, 0, 6), (0, 14, 0, 14), (0, -5, 0, -5), (0, -13, 0, -13),
    (6, 0, 6, 0), (14, 0, 14, 0), (-5, 0, -5, 0), (-13, 0, -13, 0),
    (0, 11, 0, 8.5), (0, 8.5, 0, 11), (10, 11, -10, -9), (-5, -5, 6, 6),
]  # fmt: skip


def truth(l):
    return {"m1": 80 + 40 * l, "m3": 15 + 30 * l, "Xu": 40 + 60 * l, "Nr": 2 + 4 * l,
            "X_uu": 20.0 + 10 * l, "N_rr": 4 + 80 * l}  # fmt: skip


def synthetic_logs(seconds=15.0, dt=0.1):
    """``{l: {name: log}}`` simulated with the truth (thrusters switched on at the start)."""
    n = round(seconds / dt)
    out = {}
    for l in EXPANSIONS:
        f = np.array(PATTERNS, dtype=np.float64)
        q0 = np.zeros((len(f), 6))
        q0[:, 3] = 0.05
        q = whole.simulate_whole(
            whole._values(truth(l))[None], GAINS[None], q0, np.broadcast_to(f, (n, *f.shape)),
            l, dt, TAU, switched_on=True,
        )[:, 0]  # fmt: skip
        t = np.arange(n + 1) * dt
        logs = {}
        for i, pat in enumerate(PATTERNS):
            log = {c: q[:, i, j] for j, c in enumerate(("x", "y", "psi", "u", "v", "r"))}
            log |= {f"f{k + 1}": np.full(n + 1, float(pat[k])) for k in range(4)}
            logs[f"take{i:02d}"] = log | {"t": t, "l": np.full(n + 1, l)}
        out[l] = logs
    return out


LOGS = synthetic_logs()


def test_noiseless_logs_give_back_the_hull_the_calibration_and_the_lag():
    fit = whole.fit_whole(LOGS, fit_lag=True, max_nfev=60)
    for l in EXPANSIONS:
        for name, value in truth(l).items():
            assert fit.points[l][name] == pytest.approx(value, rel=2e-3), (l, name)
    np.testing.assert_allclose(fit.calibration.gains, GAINS, atol=2e-3)
    assert fit.thrust_time_constant_s == pytest.approx(TAU, rel=1e-2)
    assert max(r["rms_speed"] for r in fit.runs.values()) < 1e-4
    # Eq. (18) through the three points is exact for the linear truth
    h = fit.params.hydro(0.1)
    assert float(h.m1) == pytest.approx(truth(0.1)["m1"], rel=1e-2)


def test_without_calibration_the_fit_is_worse_and_the_map_stays_the_dynamometers():
    fit = whole.fit_whole(LOGS, calibrate=False, max_nfev=15)
    assert fit.calibration.is_identity
    assert max(r["rms_speed"] for r in fit.runs.values()) > 1e-3


def test_validate_whole_scores_the_truth_at_zero_and_returns_the_states():
    fit = whole.fit_whole(LOGS, fit_lag=True, max_nfev=60)
    val = whole.validate_whole(LOGS, fit.params, fit.drag, fit.calibration,
                               fit.thrust_time_constant_s, return_states=True,
                               switched_on=True)  # fmt: skip
    assert val["rms_speed"] < 1e-3 and val["rms_r"] < 1e-3
    state = val["states"]["0.25/take01"]
    np.testing.assert_allclose(state["u"], LOGS[0.25]["take01"]["u"], atol=2e-3)
    assert len(state["t"]) == len(LOGS[0.25]["take01"]["t"])


def test_lag_profile_is_flat_for_running_thrusters_and_lowest_near_the_truth():
    fit = whole.fit_whole(LOGS, fit_lag=True, max_nfev=60)
    prof = whole.lag_profile(LOGS, fit, taus=(0.0, 0.1, 0.2, 0.4))
    assert len(set(prof["running"])) == 1  # constant commands: the lag is invisible
    assert int(np.argmin(prof["switched_on"])) == 2


def test_regression_keeps_every_function_physical():
    points = {
        l: truth(l) | {"X_uu": x, "m2": 1.0, "Yv": 1.0}
        for l, x in zip(
            (0.0, 0.1, 0.2, 0.3, 0.4, 0.5), (20.0, 0.5, 0.5, 0.5, 0.5, 30.0), strict=True
        )
    }
    points = {l: v | {"m2": v["m1"], "Yv": v["Xu"]} for l, v in points.items()}  # fmt: skip
    _, drag = whole._regress(points, 2)
    assert (drag.at(np.linspace(0, 0.5, 51))[:, 0] >= 0).all()


def test_straight_runs_steady_speed_and_rise_time():
    t = np.arange(0, 20.0, 0.1)
    speed = 0.1 + 0.4 * (1 - np.exp(-t / 2.0))
    log = {"t": t, "u": speed, "v": np.zeros_like(t)}
    rows = labrun.straight_runs({0.0: {"StraightLine/Forward/x.csv": log}}, None)
    (row,) = rows
    assert row["real_speed"] == pytest.approx(0.1 + 0.4 * (1 - np.exp(-17.5 / 2)), abs=2e-3)
    # 90 % of the rise: t = -2 ln(0.1) = 4.6 s
    assert row["real_rise_s"] == pytest.approx(4.6, abs=0.11)
    assert row["sim_speed"] is None


def test_bad_arguments_are_refused():
    with pytest.raises(ValueError, match="take_weight must be 'rows' or 'equal'"):
        whole.fit_whole(LOGS, take_weight="some")
    with pytest.raises(ValueError, match="needs logs"):
        whole.fit_whole({})


def test_calibration_object_of_the_fit_is_a_valid_map():
    assert isinstance(whole.fit_whole(LOGS, max_nfev=3).calibration, ThrustCalibration)
