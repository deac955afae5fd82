"""``transboat_gym.validation``: the shared checks accept what is valid and name what is not."""

from __future__ import annotations

import numpy as np
import pytest

from transboat_gym import validation as v


def test_check_dt_returns_a_float_and_names_the_argument():
    assert v.check_dt(np.float64(0.1)) == 0.1 and type(v.check_dt(1)) is float
    for bad in (0, -0.1, float("nan"), float("inf")):
        with pytest.raises(ValueError, match="period must be a positive number of seconds"):
            v.check_dt(bad, "period")
    with pytest.raises(ValueError, match="dt must be a positive number of seconds, got 'x'"):
        v.check_dt("x")


def test_positive_integers_are_ints_not_bools_or_floats():
    assert v.is_positive_int(1) and v.is_positive_int(np.int64(3))
    assert not any(v.is_positive_int(x) for x in (0, -1, True, 2.0, "2", None))
    assert v.check_positive_int(np.int32(4), "horizon") == 4
    with pytest.raises(ValueError, match=r"horizon must be a positive integer, got 2\.5"):
        v.check_positive_int(2.5, "horizon")


def test_check_positive_names_the_unit_and_the_kind():
    assert v.check_positive("2", "speed_mps", "m/s") == 2.0
    assert v.check_positive(3.0, "num_envs", "envs", integer=True) == 3
    with pytest.raises(ValueError, match=r"num_envs must be a positive integer \(envs\)"):
        v.check_positive(2.5, "num_envs", "envs", integer=True)
    with pytest.raises(ValueError, match=r"speed_mps must be a positive number \(m/s\)"):
        v.check_positive(-1, "speed_mps", "m/s")


def test_reject_unknown_lists_the_valid_names():
    v.reject_unknown({"a": 1}, ("a", "b"), "option")
    with pytest.raises(ValueError, match="unknown option 'c'; valid ones are: a, b"):
        v.reject_unknown({"c": 1}, ("b", "a"), "option")


def test_parse_enum_takes_a_member_or_its_value_and_lists_the_valid_ones():
    import enum

    from transboat_gym.validation import parse_enum

    class Colour(str, enum.Enum):
        RED = "red"
        BLUE = "blue"

    assert parse_enum(Colour, "red", "colour") is Colour.RED
    assert parse_enum(Colour, Colour.BLUE, "colour") is Colour.BLUE
    with pytest.raises(ValueError, match=r"unknown colour 'green'; valid ones are: red, blue"):
        parse_enum(Colour, "green", "colour")
