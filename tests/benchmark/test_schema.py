"""The hand-written validator accepts the contract and rejects what breaks it."""

from __future__ import annotations

import copy

import pytest

from transboat_bench import schema

STAT = {"mean": 1.0, "iqm": 1.0, "ci95": [0.5, 1.5], "n": 3}
GOOD = {
    "format": "transboat-bench/summary/1",
    "suite": "quick",
    "config": "abc",
    "notes": [],
    "rows": [
        {
            "task": "docking",
            "policy": "nmpc",
            "form": "expanded",
            "sea": "calm",
            "episodes": 3,
            "metrics": {
                "success_rate": STAT,
                "time_s": {"mean": None, "iqm": None, "ci95": [None, None]},
            },
        }
    ],
    "paper": {
        "source": "paper",
        "policy": "nmpc",
        "entries": [
            {"quantity": "q", "unit": "%", "paper": 90.0, "sim": None, "difference": None},
            {
                "quantity": "v",
                "unit": "-",
                "paper": "NMPC better",
                "sim": "PID better",
                "difference": "differs",
                "note": "n",
            },
        ],
    },
}


def test_a_good_summary_validates():
    schema.validate_summary(GOOD)


@pytest.mark.parametrize(
    ("path", "value", "message"),
    [
        (("rows", 0, "episodes"), 2.5, "expected integer"),
        (("rows", 0, "metrics", "success_rate", "ci95"), [1.0], "at least 2"),
        (("rows", 0, "metrics", "success_rate", "mean"), "high", "expected number"),
        (("format",), "v2", "is not one of"),
        (("paper", "entries", 0, "paper"), None, "expected number or string"),
    ],
)
def test_a_broken_summary_is_rejected_with_its_place(path, value, message):
    bad = copy.deepcopy(GOOD)
    node = bad
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    with pytest.raises(ValueError, match=message):
        schema.validate_summary(bad)


def test_unknown_metric_names_and_missing_keys_are_rejected():
    bad = copy.deepcopy(GOOD)
    bad["rows"][0]["metrics"]["speed"] = STAT
    with pytest.raises(ValueError, match="not one of"):
        schema.validate_summary(bad)
    bad = copy.deepcopy(GOOD)
    del bad["rows"][0]["sea"]
    with pytest.raises(ValueError, match=r"\$\.rows\[0\]: missing key 'sea'"):
        schema.validate_summary(bad)
