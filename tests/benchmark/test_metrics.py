"""Per-episode metrics on known signals."""

from __future__ import annotations

import math

import numpy as np
import pytest

from transboat_bench import metrics


def test_tracking_errors_leave_out_the_first_ten_seconds():
    dt = 0.1
    err = np.concatenate([np.full(100, 5.0), np.linspace(0.0, 2.0, 201)])
    mae, mx = metrics.tracking_errors(err, dt)
    assert mae == pytest.approx(1.0) and mx == pytest.approx(2.0)


def test_tracking_errors_of_a_short_run_keep_the_last_sample():
    assert metrics.tracking_errors(np.array([3.0, 1.0]), 0.1) == (1.0, 1.0)


def test_control_effort_is_the_sum_of_squared_forces_times_dt():
    f = np.tile([1.0, 2.0, 0.0, -2.0], (50, 1))  # f^T f = 9 N^2 for 5 s
    assert metrics.control_effort(f, 0.1) == pytest.approx(45.0)


def test_oscillation_amplitude_of_a_sinusoid_about_a_bias_is_its_amplitude():
    t = np.arange(0, 60, 0.01)
    roll = math.radians(0.3) + math.radians(2.0) * np.sin(2 * np.pi * 1.5 * t)
    assert metrics.oscillation_amplitude_deg(roll) == pytest.approx(2.0, rel=1e-3)
    assert math.isnan(metrics.oscillation_amplitude_deg(np.array([0.1])))


def test_the_contract_names_come_first():
    contract = ["mae_m", "max_err_m", "effort", "success_rate", "time_s", "roll_amp_deg",
                "pitch_amp_deg", "blocks_placed", "placement_err_m"]  # fmt: skip
    assert list(metrics.METRICS)[: len(contract)] == contract


# ------------------------------------------------------------------ failed episodes (issue 15)
def _first_row_specs():
    from transboat_bench import suite_file, suites

    suite = suite_file.get_suite("paper")
    specs = suites.expand(suite)
    first = [s for s in specs if s.row_key == specs[0].row_key]
    assert len(first) >= 2 and first[0].kind == "tracking"
    return suite, first


@pytest.mark.parametrize(
    ("values", "why"),
    [
        ({"mae_m": 5966.0, "max_err_m": 6000.0}, r"mae_m = 5966 m is above the physically"),
        ({"mae_m": 2.4e12, "max_err_m": 2.4e12}, r"mae_m = 2\.4e\+12 m is above"),
        ({"mae_m": math.inf, "max_err_m": 1.0}, r"mae_m = inf is not finite"),
        ({"mae_m": math.nan, "max_err_m": 1.0}, r"mae_m = nan is not finite"),
        ({"effort": math.inf}, r"effort = inf is not finite"),
    ],
)
def test_impossible_or_non_finite_metrics_are_failures(values, why):
    """The benchmark reported MAE = 5966 m or 2.4e12 m as a valid result."""
    reasons = metrics.failures(
        {"effort": 3.0, **values}, error_limit=metrics.error_limit_m(), peak_speed_mps=0.3
    )
    assert any(__import__("re").search(why, r) for r in reasons), reasons


def test_valid_metrics_and_a_physical_speed_are_no_failure():
    ok = {"mae_m": 0.05, "max_err_m": 0.2, "effort": 300.0, "time_s": math.nan}
    assert metrics.failures(ok, error_limit=metrics.error_limit_m(), peak_speed_mps=1.9) == []
    assert 2.0 < metrics.SPEED_LIMIT_MPS < 10.0  # full thrust gives about 2 m/s
    too_fast = metrics.failures(ok, peak_speed_mps=1.1e8)
    assert len(too_fast) == 1 and "above what the thrusters can give" in too_fast[0]


def test_a_failed_episode_is_marked_left_out_of_the_aggregates_and_counted():
    """An impossible or non-finite result is a failed episode's line (``records.is_failed``,
    as one past its time limit): the summary leaves it out of the rows and names it."""
    from transboat_bench import records, schema, summary

    suite, specs = _first_row_specs()
    good = {"mae_m": 0.02, "max_err_m": 0.05, "effort": 10.0}
    recs = [records.record(s, 10, False, dict(good), 0.0, {}) for s in specs[1:]]
    assert not any(records.is_failed(r) for r in recs)
    bad = records.record(
        specs[0], 10, False, {**good, "mae_m": 2.4e12}, 0.0, {"t": [0.1]},
        invalid=metrics.failures({"mae_m": 2.4e12}, error_limit=metrics.error_limit_m()),
    )  # fmt: skip
    assert records.is_failed(bad) and "mae_m = 2.4e+12 m is above" in bad["error"]
    assert specs[0].id in bad["error"] and specs[0].policy in bad["error"]
    assert bad["metrics"]["mae_m"] == 2.4e12 and bad["trace"]  # kept, for a look
    inf = records.record(specs[0], 10, False, {**good, "effort": math.inf}, 0.0, {})
    assert records.is_failed(inf) and "effort = inf is not finite" in inf["error"]
    out = summary.build_summary(suite, [bad, *recs])
    schema.validate_summary(out)
    row = out["rows"][0]
    assert row["episodes"] == len(specs) - 1
    assert row["metrics"]["mae_m"]["mean"] == pytest.approx(0.02)
    assert sum("not a measurement" in note for note in out["notes"]) == 1  # counted, named
