"""Table I through the env: the paper plant's figures are its linear model's closed form, the
realistic plant's come out of the env, and the paper comparison carries them."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from scipy.optimize import linprog

from transboat_bench import paper, schema, summary, table_i, tasks
from transboat_bench.suites import Suite, SuiteTask
from transboat_gym.dynamics.allocation import body_forces
from transboat_gym.dynamics.params import PAPER_PARAMS
from transboat_gym.dynamics.propulsion import PropulsionMap

L_OF = {"contracted": 0.0, "expanded": 0.5}


@pytest.fixture(scope="module")
def measured():
    """Every fidelity and form, once (about a second)."""
    return table_i.table_i()


def by(measured, fidelity, form):
    (m,) = [m for m in measured if m["fidelity"] == fidelity and m["form"] == form]
    return m


def decoded(action, f_max, f_min):
    """The forces [N] the env's scale gives ``action`` (``envs.actions``: ``+-1`` full thrust)."""
    a = np.asarray(action)
    return np.where(a >= 0, a * f_max, -a * f_min)


def largest_pure_moment_lever(f_max, f_min):
    """max |f3 + f4 - f1 - f2| over the thrusters' box with no net surge or sway force (Eq. 6), by
    linear programming: the yaw moment is this times the lever arm."""
    c = np.array([1.0, 1.0, -1.0, -1.0])  # minimise -(f3 + f4 - f1 - f2)
    a_eq = np.array([[0.0, 1.0, 0.0, 1.0], [1.0, 0.0, 1.0, 0.0]])
    bounds = list(zip(f_min, f_max, strict=True))
    best = 0.0
    for sign in (1.0, -1.0):
        res = linprog(sign * c, A_eq=a_eq, b_eq=[0.0, 0.0], bounds=bounds)
        assert res.success
        best = max(best, -res.fun)
    return best


@pytest.mark.parametrize("form", ["contracted", "expanded"])
def test_the_paper_plant_gives_its_linear_models_steady_state(measured, form):
    pmap = PropulsionMap.default()
    f_max, f_min = np.asarray(pmap.f_max_N), np.asarray(pmap.f_min_N)
    l = L_OF[form]
    hydro = PAPER_PARAMS.hydro(l)
    m = by(measured, "paper", form)
    assert m["expansion_m"] == l and m["speed_steady"] and m["yaw_steady"]
    # surge: F = f2_max + f4_max against X_u(l)
    u = (f_max[1] + f_max[3]) / float(hydro.Xu)
    assert m["max_speed_mps"] == pytest.approx(u, rel=5e-3)
    # yaw: the largest pure moment against N_r(l)
    lever = l + PAPER_PARAMS.thruster_offset_m
    r = lever * largest_pure_moment_lever(f_max, f_min) / float(hydro.Nr)
    assert m["max_yaw_rate_deg_s"] == pytest.approx(math.degrees(r), rel=5e-3)
    # a 90 % point on the way, within the run
    assert 0 < m["time_to_90_s"] < m["speed_time_s"] and m["distance_to_90_m"] > 0


def test_the_held_actions_are_a_straight_full_thrust_and_a_pure_moment():
    env = gym.make("TransBoat/Tracking-v0", fidelity="paper")
    spec = env.get_wrapper_attr("boat_spec")
    env.close()
    surge = table_i.straight_surge_action(spec)
    assert surge[1] == surge[3] == 1.0  # thrusters 2 and 4 at their forward limit
    tau = body_forces(decoded(surge, spec.f_pos, -spec.f_neg), 0.4435)
    assert tau[0] == pytest.approx(spec.f_pos[1] + spec.f_pos[3])
    assert tau[1:] == pytest.approx([0.0, 0.0], abs=1e-12)
    yaw = table_i.pure_yaw_action(spec)
    f = decoded(yaw, spec.f_pos, -spec.f_neg)
    tau = body_forces(f, 1.0)
    assert tau[:2] == pytest.approx([0.0, 0.0], abs=1e-12)
    assert abs(tau[2]) == pytest.approx(largest_pure_moment_lever(spec.f_pos, -spec.f_neg))
    assert np.abs(yaw).max() == 1.0 and (np.abs(yaw) <= 1.0).all()


def test_the_realistic_plant_is_measured_through_the_env(measured):
    env = gym.make("TransBoat/Tracking-v0", fidelity="realistic", sea_state="calm")
    spec = env.get_wrapper_attr("boat_spec")
    env.close()
    for form in ("contracted", "expanded"):
        m = by(measured, "realistic", form)
        for key in ("max_speed_mps", "max_yaw_rate_deg_s", "distance_to_90_m", "time_to_90_s"):
            assert math.isfinite(m[key]) and m[key] > 0, key
        # the actions were decoded with this env's own bounds
        assert m["surge_thrust_n"][1] == pytest.approx(spec.f_pos[1])
        assert m["surge_thrust_n"][3] == pytest.approx(spec.f_pos[3])
        for run in ("surge", "yaw"):
            f = decoded(m[f"{run}_action"], spec.f_pos, -spec.f_neg)
            assert m[f"{run}_thrust_n"] == pytest.approx(f.tolist())
    # the expanded boat is slower and turns slower (Table I; any plant with more drag)
    c, e = by(measured, "realistic", "contracted"), by(measured, "realistic", "expanded")
    assert e["max_speed_mps"] < c["max_speed_mps"]
    assert e["max_yaw_rate_deg_s"] < c["max_yaw_rate_deg_s"]
    # and it is not the paper plant
    assert c["max_speed_mps"] != pytest.approx(by(measured, "paper", "contracted")["max_speed_mps"])


def test_a_run_that_cannot_settle_says_so():
    m = table_i.measure_table_i("paper", "contracted", max_time_s=3.0)
    assert not m["speed_steady"] and m["speed_time_s"] == pytest.approx(3.0)
    with pytest.raises(ValueError, match="max_time_s must be a number in"):
        table_i.measure_table_i("paper", "contracted", max_time_s=0)
    with pytest.raises(ValueError, match="unknown fidelity"):
        table_i.measure_table_i("exact", "contracted")


def test_the_paper_comparison_carries_table_i(measured):
    suite = Suite("t", (SuiteTask("docking", "docking", ("nmpc",), ("contracted",), ("calm",),
                                  (0,)),))  # fmt: skip
    entries = {e["quantity"]: e for e in paper.compare(suite, [], measured)["entries"]}
    for fidelity in table_i.FIDELITIES:
        for form, speed, steering in (("contracted", 0.6, 139.8), ("expanded", 0.4, 60.16)):
            m = by(measured, fidelity, form)
            e = entries[f"Table I max speed, {form}, fidelity {fidelity}"]
            assert (e["paper"], e["unit"]) == (speed, "m/s")
            assert e["sim"] == pytest.approx(m["max_speed_mps"], abs=1e-4)
            assert e["difference"] == pytest.approx(e["sim"] - speed, abs=1e-4)
            assert "steady after" in e["note"]
            e = entries[f"Table I max steering speed, {form}, fidelity {fidelity}"]
            assert (e["paper"], e["unit"]) == (steering, "deg/s")
            assert e["sim"] == pytest.approx(m["max_yaw_rate_deg_s"], abs=1e-4)
    # without measurements the comparison is as before
    assert not any(q.startswith("Table I") for q in
                   (e["quantity"] for e in paper.compare(suite, [])["entries"]))  # fmt: skip
    out = summary.build_summary(suite, [], measured)
    schema.validate_summary(out)
    assert out["table_i"] == measured
    assert "table_i" not in summary.build_summary(suite, [])


def test_only_suites_of_the_paper_experiments_measure_it():
    assert tasks.get("fleet").paper_experiment is False
    assert all(tasks.get(k).paper_experiment for k in ("tracking", "docking", "bridge"))
