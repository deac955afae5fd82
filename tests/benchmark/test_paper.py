"""The paper comparison computes each simulated number the way the paper states its own."""

from __future__ import annotations

import pytest

from transboat_bench import paper, suites


def stat(mean):
    return {"mean": mean, "iqm": mean, "ci95": [mean, mean], "n": 1}


def row(task, policy, form, sea, **metrics):
    return {"task": task, "policy": policy, "form": form, "sea": sea, "episodes": 1,
            "metrics": {k: stat(v) for k, v in metrics.items()}}  # fmt: skip


SUITE = suites.Suite(
    "t",
    (
        suites.SuiteTask("docking", "docking", ("nmpc",), ("contracted", "expanded"), suites.SEAS,
                         (0,)),
        suites.SuiteTask("tracking-circle", "tracking", ("nmpc", "pid"), ("contracted",),
                         ("calm",), (0,), (("trajectory", "circle"),)),
    ),
)  # fmt: skip
ROWS = [
    row("docking", "nmpc", "contracted", "calm", success_rate=0.9, roll_amp_deg=2.0,
        pitch_amp_deg=1.0),
    row("docking", "nmpc", "expanded", "calm", success_rate=1.0, roll_amp_deg=1.5,
        pitch_amp_deg=0.25),
    row("docking", "nmpc", "contracted", "turbulent", success_rate=0.5, time_s=140.0),
    row("docking", "nmpc", "expanded", "turbulent", success_rate=0.75, time_s=90.0),
    row("tracking-circle", "nmpc", "contracted", "calm", mae_m=0.002, effort=10.0),
    row("tracking-circle", "pid", "contracted", "calm", mae_m=0.001, effort=20.0),
]  # fmt: skip


@pytest.fixture(scope="module")
def entries():
    return {e["quantity"]: e for e in paper.compare(SUITE, ROWS)["entries"]}


def test_success_rates_and_times_against_the_paper(entries):
    e = entries["docking success, calm, contracted"]
    assert (e["paper"], e["sim"], e["difference"]) == (90.0, 90.0, 0.0)
    e = entries["docking success, turbulent, expanded"]
    assert (e["sim"], e["difference"]) == (75.0, -15.0)
    e = entries["docking time, turbulent, contracted"]
    assert (e["paper"], e["sim"], e["difference"]) == (135.0, 140.0, 5.0)


def test_oscillation_reduction_is_one_minus_the_amplitude_ratio(entries):
    roll = entries["roll oscillation reduction contracted -> expanded, docking, calm"]
    assert roll["sim"] == pytest.approx(25.0) and roll["paper"] == 24.2
    pitch = entries["pitch oscillation reduction contracted -> expanded, docking, calm"]
    assert pitch["sim"] == pytest.approx(75.0)
    missing = entries["roll oscillation reduction contracted -> expanded, docking, turbulent"]
    assert missing["sim"] is None and missing["note"] == "not in this suite"


def test_qualitative_findings_become_verdicts(entries):
    e = entries["tracking circle: the more accurate controller"]
    assert e["paper"] == "PID better" and e["difference"] == "agrees"
    assert e["sim"].startswith("PID better")
    e = entries["tracking: total control effort, NMPC vs PID"]
    assert e["difference"] == "agrees"  # 10 < 20
    assert entries["tracking square: the more accurate controller"]["sim"] is None
