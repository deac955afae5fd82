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
