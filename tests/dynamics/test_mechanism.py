"""The scissor mechanism, Eqs. (1)-(5), the boat length and the expansion rate limit."""

from __future__ import annotations

import math

import numpy as np
import pytest

from transboat_gym.dynamics.mechanism import (
    DEFAULT_EXPANSION_RATE_M_S,
    ScissorMechanism,
    boat_length,
    rate_limit,
)

MECH = ScissorMechanism()
# A lopsided element (no symmetry to hide an error in Theta4) that still spans 0.5 m.
ASYM = ScissorMechanism(l1_m=0.16, l2_m=0.19, l3_m=0.17, l4_m=0.16, y_p0_m=0.03, y_p4_m=0.05)


def _grid(m: ScissorMechanism, n: int = 2001) -> np.ndarray:
    return np.linspace(*m.theta1_range_rad, n)


# ---------------------------------------------------------------------- Eqs. (1)-(5)
@pytest.mark.parametrize("mech", [MECH, ASYM], ids=["default", "asymmetric"])
def test_constraints_of_eq2_hold_at_every_angle(mech):
    th1 = _grid(mech)
    P = mech.joints(th1)
    th2 = mech.theta2(th1)
    th4 = mech.theta4(th1)
    rods = np.diff(P, axis=-2)
    np.testing.assert_allclose(
        np.linalg.norm(rods, axis=-1),
        np.broadcast_to([mech.l1_m, mech.l2_m, mech.l3_m, mech.l4_m], rods.shape[:-1]),
        atol=1e-15,
    )
    np.testing.assert_allclose(P[:, 0], np.broadcast_to([0.0, mech.y_p0_m], (th1.size, 2)), atol=0)
    # y_P1 = l1 sin th1 + yP0 = -l2 sin th2
    np.testing.assert_allclose(P[:, 1, 1], mech.l1_m * np.sin(th1) + mech.y_p0_m, atol=1e-15)
    np.testing.assert_allclose(P[:, 1, 1], -mech.l2_m * np.sin(th2), atol=1e-15)
    # y_P3 = l3 sin th3 = -l4 sin th4 + yP4, with th3 = -th2
    np.testing.assert_allclose(P[:, 3, 1], mech.l3_m * np.sin(-th2), atol=1e-15)
    np.testing.assert_allclose(P[:, 3, 1], -mech.l4_m * np.sin(th4) + mech.y_p4_m, atol=1e-15)
    np.testing.assert_allclose(np.arctan2(rods[:, 2, 1], rods[:, 2, 0]), -th2, atol=1e-14)
    np.testing.assert_allclose(P[:, 4, 1], mech.y_p4_m, atol=1e-15)
    # Eq. (4) is the x of the last joint
    np.testing.assert_allclose(mech.x_p4(th1), P[:, 4, 0], atol=1e-15)


def test_printed_eq3_theta4_would_break_eq2():
    """docs/design/mechanism.md: the printed +yP0/l2 term puts P4 off its line y = yP4 for the
    chosen yP0 != 0, so the constraint test above can tell the two forms apart."""
    m = MECH
    th1 = _grid(m, 11)
    printed = np.arcsin(
        -m.l1_m * m.l3_m / (m.l2_m * m.l4_m) * np.sin(th1) + m.y_p0_m / m.l2_m + m.y_p4_m / m.l4_m
    )
    y_p4_printed = m.l3_m * np.sin(-m.theta2(th1)) + m.l4_m * np.sin(printed)
    assert np.abs(y_p4_printed - m.y_p4_m).min() > 0.01
    np.testing.assert_allclose(m.theta4(th1), -th1, atol=1e-15)  # the symmetric element


@pytest.mark.parametrize("mech", [MECH, ASYM], ids=["default", "asymmetric"])
def test_expansion_spans_the_stroke_monotonically(mech):
    lo, hi = mech.theta1_range_rad
    assert lo == 0.0
    assert 0.0 < hi < math.pi / 2
    assert mech.expansion(lo) == pytest.approx(0.5, abs=1e-12)
    assert mech.expansion(hi) == 0.0
    ls = mech.expansion(_grid(mech, 20001))
    assert (np.diff(ls) < 0).all()
    assert ls.min() >= 0.0 and ls.max() <= 0.5
    assert mech.x_p4_min_m == pytest.approx(float(mech.x_p4(hi)), abs=0)


def test_default_design_numbers():
    """The geometry documented in docs/design/mechanism.md."""
    assert math.degrees(MECH.theta1_contracted_rad) == pytest.approx(79.761, abs=1e-3)
    assert MECH.x_p4_min_m == pytest.approx(0.19192, abs=1e-5)
    assert float(MECH.x_p4(0.0)) == pytest.approx(0.69192, abs=1e-5)
    # Eq. (3)'s arcsine argument keeps a margin from 1: theta2 = -arcsin(arg) with arg < 0.95
    assert -float(MECH.theta2(MECH.theta1_contracted_rad)) < math.asin(0.95)


@pytest.mark.parametrize("mech", [MECH, ASYM], ids=["default", "asymmetric"])
def test_servo_angle_round_trips(mech):
    th = _grid(mech, 50001)
    np.testing.assert_allclose(mech.servo_angle(mech.expansion(th)), th, rtol=0, atol=1e-9)
    ls = np.linspace(0.0, 0.5, 50001)
    np.testing.assert_allclose(mech.expansion(mech.servo_angle(ls)), ls, rtol=0, atol=1e-12)
    assert mech.servo_angle(0.5) == pytest.approx(mech.theta1_expanded_rad, abs=1e-9)
    assert mech.servo_angle(0.0) == pytest.approx(mech.theta1_contracted_rad, abs=1e-9)


def test_a_coarse_table_is_refined_to_the_same_answer():
    coarse = ScissorMechanism(table_size=16)
    ls = np.linspace(0.0, 0.5, 1001)
    np.testing.assert_allclose(coarse.servo_angle(ls), MECH.servo_angle(ls), rtol=0, atol=1e-12)


def test_dl_dtheta1_matches_finite_differences():
    th = _grid(MECH, 101)[1:-1]
    h = 1e-6
    fd = (MECH.expansion(th + h) - MECH.expansion(th - h)) / (2 * h)
    np.testing.assert_allclose(MECH.dl_dtheta1(th), fd, rtol=1e-6)
    assert (MECH.dl_dtheta1(_grid(MECH)) < 0).all()


def test_shapes_and_purity():
    th = np.full((3, 2), 0.4)
    assert MECH.expansion(th).shape == (3, 2)
    assert MECH.joints(th).shape == (3, 2, 5, 2)
    assert MECH.servo_angle(np.full((4, 1), 0.2)).shape == (4, 1)
    with pytest.raises(AttributeError):
        MECH.l1_m = 0.2  # type: ignore[misc]


# ---------------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: MECH.expansion(-0.01), r"theta1 must lie in \[0.0, 1.39"),
        (
            lambda: MECH.expansion(MECH.theta1_contracted_rad + 1e-6),
            r"theta1 must lie in \[0.0, 1.39.*rad",
        ),
        (lambda: MECH.expansion(np.nan), "theta1 must lie in"),
        (lambda: MECH.joints(math.pi / 2), "theta1 must lie in"),
        (lambda: MECH.servo_angle(0.5001), r"l must lie in \[0.0, 0.5\] m"),
        (lambda: MECH.servo_angle([0.1, -1e-9]), r"l must lie in \[0.0, 0.5\] m"),
        (lambda: MECH.servo_angle(np.nan), "l must lie in"),
        (lambda: boat_length(0.6), r"l must lie in \[0.0, 0.5\] m"),
    ],
)
def test_bad_input_raises(call, match):
    with pytest.raises(ValueError, match=match):
        call()


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"l2_m": -0.2}, "l2_m must be > 0"),
        ({"y_p0_m": np.nan}, "y_p0_m must be finite"),
        ({"y_p0_m": 0.3}, "arcsin argument of Eq. \\(3\\) is outside"),
        ({"l1_m": 0.05, "l4_m": 0.05}, "cannot expand by 0.5 m"),
        ({"theta1_expanded_rad": math.pi / 2}, r"theta1_expanded_rad must lie in \[0, pi/2\)"),
        ({"l1_m": 0.2, "l4_m": 0.2, "y_p0_m": -0.03, "y_p4_m": -0.03}, "not strictly decreasing"),
        ({"table_size": 4}, "table_size must be an integer >= 16"),
    ],
)
def test_bad_geometry_raises(kwargs, match):
    with pytest.raises(ValueError, match=match):
        ScissorMechanism(**kwargs)


# ---------------------------------------------------------------------- length and rate
def test_boat_length_table_i():
    np.testing.assert_allclose(boat_length([0.0, 0.25, 0.5]), [1.2, 1.7, 2.2])


def test_rate_limit_moves_at_the_bounded_rate():
    dt = 0.1
    lm, steps = 0.0, 0
    while lm < 0.5:
        nxt = rate_limit(lm, 0.5, dt)
        assert nxt - lm <= DEFAULT_EXPANSION_RATE_M_S * dt + 1e-15
        lm, steps = float(nxt), steps + 1
    assert lm == 0.5 and steps == round(0.5 / (DEFAULT_EXPANSION_RATE_M_S * dt))
    assert rate_limit(0.3, 0.31, dt) == 0.31
    assert rate_limit(0.3, 0.0, dt, max_rate_m_s=0.5) == pytest.approx(0.25)
    out = rate_limit(
        np.array([0.0, 0.5, 0.2]),
        np.array([0.5, 0.0, 0.2]),
        1.0,
        max_rate_m_s=np.array([0.1, 0.2, 0.3]),
    )
    np.testing.assert_allclose(out, [0.1, 0.3, 0.2])


@pytest.mark.parametrize(
    ("args", "match"),
    [
        ((0.0, 0.6, 0.1), r"l_command must lie in \[0.0, 0.5\] m"),
        ((-0.1, 0.2, 0.1), r"l_current must lie in \[0.0, 0.5\] m"),
        ((0.0, 0.2, 0.0), "dt must be a positive"),
        ((0.0, 0.2, 0.1, 0.0), "max_rate_m_s must be > 0"),
        ((0.0, np.nan, 0.1), "l_command must lie in"),
    ],
)
def test_rate_limit_bad_input(args, match):
    with pytest.raises(ValueError, match=match):
        rate_limit(*args)
