"""The learned residual: it learns what the physics lacks, is nothing when zero, is bounded, and
its file round-trips exactly and refuses bad content."""

from __future__ import annotations

import json

import numpy as np
import pytest

from transboat_gym import labdata
from transboat_gym.dynamics.drag import QuadraticDrag
from transboat_gym.dynamics.identified import load_identified_plant, load_realistic_drag
from transboat_gym.dynamics.params import PAPER_PARAMS
from transboat_gym.sysid.fit import validate
from transboat_gym.sysid.manoeuvres import Manoeuvre, synthetic_log
from transboat_gym.sysid.models import ModelStructure, simulate
from transboat_gym.sysid.residual import (
    PhysicsBase,
    Residual,
    fit_residual,
    fit_residual_report,
    heading_mismatch_deg,
    residual_targets,
    simulate_residual,
    validate_residual,
)

#: The truth's drag, which the base below lacks entirely [kg/m, kg m^2].
TRUTH_DRAG = QuadraticDrag(X_uu=np.array([150.0]), N_rr=np.array([5.0]))
BASE = PhysicsBase(PAPER_PARAMS, drag=None)


def _logs(expansions, duration_s=12.0):
    """Noiseless 10 Hz takes of the truth (Table II + drag + lag) at ``expansions``."""
    return {
        float(l): {
            m.value: synthetic_log(PAPER_PARAMS, l, m, duration_s, rate_hz=10.0, drag=TRUTH_DRAG)
            for m in Manoeuvre
        }
        for l in expansions
    }


@pytest.fixture(scope="module")
def synthetic():
    train = _logs((0.0, 0.2, 0.4, 0.5))
    held = _logs((0.1, 0.3))
    res, report = fit_residual_report(train, BASE, seed=0, steps=600)
    return train, held, res, report


def test_residual_learns_the_drag_the_base_lacks_on_other_logs(synthetic):
    _, held, res, report = synthetic
    base = validate_residual(held, BASE, None)
    with_res = validate_residual(held, BASE, res)
    # the base (no quadratic drag) overshoots the truth's speeds by tenths of m/s
    assert base["rms_speed"] > 0.04 and base["rms_r"] > 0.1
    assert with_res["rms_speed"] < 0.2 * base["rms_speed"]
    assert with_res["rms_r"] < 0.2 * base["rms_r"]
    assert report["rows"] > 0 and report["best_step"] == report["history"][-1][0]


def test_targets_are_the_missing_acceleration():
    # With the truth's own drag as the base, nothing is missing: the targets vanish; without
    # it, they are the drag's deceleration -X_uu |u| u / m1 (to the step's first order).
    log = synthetic_log(PAPER_PARAMS, 0.2, "straight", 8.0, rate_hz=10.0, drag=TRUTH_DRAG)
    x, y = residual_targets(log, PhysicsBase(PAPER_PARAMS, TRUTH_DRAG), 0.2)
    assert np.abs(y).max() < 1e-9
    x, y = residual_targets(log, BASE, 0.2)
    u = x[:, 0]
    m1 = float(PAPER_PARAMS.hydro(0.2).m1)
    expect = -150.0 * np.abs(u) * u / m1
    assert np.abs(y[:, 0] - expect).max() < 0.1 * np.abs(expect).max()
    # longer horizons give the same acceleration where the motion is steady
    _, y10 = residual_targets(log, BASE, 0.2, horizon=10)
    assert np.allclose(y10[-5:, 0], y[-15:-10, 0], rtol=0.05)


def test_zero_residual_is_the_base_bit_for_bit():
    logs = _logs((0.0, 0.3), duration_s=6.0)
    drag = load_realistic_drag()
    base = PhysicsBase(PAPER_PARAMS, drag)
    zero = Residual.zero()
    assert validate_residual(logs, base, zero) == validate(logs, PAPER_PARAMS, drag)
    assert validate_residual(logs, base, None) == validate(logs, PAPER_PARAMS, drag)
    log = logs[0.3]["circle"]
    q0 = np.stack([[log[c][0] for c in ("x", "y", "psi", "u", "v", "r")]])
    f = np.stack([log[f"f{j}"] for j in range(1, 5)], axis=-1)[:, None]
    h, d = PAPER_PARAMS.hydro(0.3), drag.at(0.3)
    values = [float(getattr(h, n)) for n in ("m1", "m2", "m3", "Xu", "Yv", "Nr")]
    values += [float(d[0]), float(d[2])]
    ref = simulate(np.array([values]), ModelStructure.RICH, q0, f, 0.3, 0.1)[:, 0]
    got = simulate_residual(base, zero, q0, f, 0.3, 0.1)
    assert np.array_equal(got, ref)


def test_fit_is_deterministic_in_its_seed(synthetic):
    train = synthetic[0]
    a, b = (fit_residual(train, BASE, seed=0, steps=100) for _ in range(2))
    for x, y in zip(a.weights + a.biases, b.weights + b.biases, strict=True):
        assert np.array_equal(x, y)
    other = fit_residual(train, BASE, seed=1, steps=100)
    assert not np.array_equal(a.weights[0], other.weights[0])


def test_output_is_bounded_and_the_simulation_cannot_blow_up():
    rng = np.random.default_rng(3)
    big = Residual(
        input_mean=np.zeros(8),
        input_std=np.ones(8),
        output_bound=np.array([0.2, 0.1, 0.5]),
        weights=(rng.normal(0, 50, (8, 32)), rng.normal(0, 50, (32, 3))),
        biases=(rng.normal(0, 50, 32), rng.normal(0, 50, 3)),
    )
    nu = rng.normal(0, 100, (1000, 3))
    f = rng.normal(0, 100, (1000, 4))
    g = big(nu, f, rng.uniform(0, 0.5, 1000))
    assert np.all(np.abs(g) <= big.output_bound)
    q0 = np.zeros((2, 6))
    thrust = np.broadcast_to([0.0, 2.0, 0.0, 2.0], (3000, 2, 4))
    q = simulate_residual(
        PhysicsBase(PAPER_PARAMS, load_realistic_drag()), big, q0, thrust, 0.2, 0.1
    )
    # 300 s at full push of the worst residual: finite, and the drag holds the speed
    assert np.isfinite(q).all() and np.abs(q[..., 3:]).max() < 5.0


def test_save_load_round_trip_is_exact(synthetic, tmp_path):
    _, held, res, _ = synthetic
    path = res.to_json(tmp_path / "residual.json", notes={"trained_on": "synthetic"})
    back = Residual.from_json(path)
    for name in ("input_mean", "input_std", "output_bound"):
        assert np.array_equal(getattr(back, name), getattr(res, name))
    for a, b in zip(res.weights + res.biases, back.weights + back.biases, strict=True):
        assert np.array_equal(a, b)
    assert validate_residual(held, BASE, back) == validate_residual(held, BASE, res)
    assert json.loads(path.read_text())["_trained_on"] == "synthetic"


def _doc():
    return Residual.zero(hidden=(4,)).to_dict()


@pytest.mark.parametrize(
    ("edit", "match"),
    [
        (
            lambda d: d["layers"][0].update(weights=[[0.0] * 4] * 7),
            r"layer 0 weights must have "
            r"shape \(8, 4\), got \(7, 4\)",
        ),
        (
            lambda d: d["layers"][1].update(biases=[0.0, 0.0]),
            r"layer 1 biases must have shape "
            r"\(3,\), got \(2,\)",
        ),
        (lambda d: d.update(input_std=[1.0] * 7), r"input_std must have shape \(8,\)"),
        (
            lambda d: d["layers"][1]["weights"][2].__setitem__(1, float("nan")),
            r"layer 1 weights must be finite, got nan at index \(2, 1\)",
        ),
        (
            lambda d: d.update(output_bound=[1.0, float("inf"), 1.0]),
            r"output_bound must be "
            r"finite",
        ),
        (lambda d: d.update(output_bound=[1.0, 0.0, 1.0]), r"must be > 0"),
        (lambda d: d.update(format="something-else"), r"format must be 'transboat-residual'"),
        (lambda d: d.update(version=2), r"version must be an integer in \[1, 1\]"),
        (lambda d: d.update(extra=1), r"unknown residual key 'extra'; valid ones are"),
        (lambda d: d.pop("layers"), r"lacks key\(s\) layers"),
        (lambda d: d["layers"].pop(), r"layer 0 weights must have shape \(8, 3\)"),
        (
            lambda d: d["layers"][0].update(weights="abc"),
            r"layer 0 weights must be a \(nested\) list",
        ),
    ],
)
def test_bad_files_are_refused_with_a_clear_error(tmp_path, edit, match):
    doc = _doc()
    edit(doc)
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(doc))  # json writes NaN / Infinity, as a careless tool might
    with pytest.raises(ValueError, match=match) as err:
        Residual.from_json(path)
    assert str(path) in str(err.value)


def test_bad_arguments_are_refused():
    logs = _logs((0.0,), duration_s=4.0)
    with pytest.raises(ValueError, match="steps must be"):
        fit_residual(logs, BASE, steps=0)
    with pytest.raises(ValueError, match="seed must be an integer"):
        fit_residual(logs, BASE, seed=-1)
    with pytest.raises(ValueError, match="at least one training log"):
        fit_residual({}, BASE)
    with pytest.raises(ValueError, match="thrust_time_constant_s must be"):
        PhysicsBase(PAPER_PARAMS, thrust_time_constant_s=-0.1)
    bad_map = PhysicsBase(PAPER_PARAMS, force_map=lambda f: f[..., :3])
    with pytest.raises(ValueError, match="force_map must return finite forces"):
        validate_residual(logs, bad_map, None)


def test_where_the_base_misses_nothing_the_fit_returns_no_residual():
    # the base is the truth: on the validation logs (every 3rd by name: the straight runs)
    # no trained residual can beat it, and the zero residual wins
    truth = PhysicsBase(PAPER_PARAMS, TRUTH_DRAG)
    logs = _logs((0.0, 0.25, 0.5), duration_s=6.0)
    res, report = fit_residual_report(logs, truth, steps=200, validation_every=3)
    assert report["validation_logs"] == ["0/straight", "0.25/straight", "0.5/straight"]
    assert report["best_step"] == 0
    assert not any(np.any(w) for w in res.weights + res.biases)
    assert len(report["history"]) == 2  # scored at steps 100 and 200


def test_heading_screen_flags_a_take_whose_heading_is_turned():
    log = synthetic_log(PAPER_PARAMS, 0.2, "circle", 12.0, rate_hz=10.0, drag=TRUTH_DRAG)
    ok = heading_mismatch_deg(log)
    assert ok is not None and ok < 45.0
    turned = dict(log, u=-log["u"], v=-log["v"], psi=log["psi"] + np.pi)  # body frame reversed
    assert heading_mismatch_deg(turned) > 135.0
    spin = synthetic_log(PAPER_PARAMS, 0.2, "spin", 12.0, rate_hz=10.0, drag=TRUTH_DRAG)
    assert heading_mismatch_deg(spin) is None  # hardly moving: no direction to compare
    _, report = fit_residual_report({0.2: {"ok": log, "turned": turned}}, BASE, steps=10)
    assert list(report["excluded_logs"]) == ["0.2/turned"] and report["fit_logs"] == ["0.2/ok"]


def test_force_map_changes_the_thrust_the_base_applies():
    logs = _logs((0.2,), duration_s=6.0)
    doubled = PhysicsBase(PAPER_PARAMS, TRUTH_DRAG, force_map=lambda f: 2.0 * f)
    plain = PhysicsBase(PAPER_PARAMS, TRUTH_DRAG)
    assert validate_residual(logs, plain, None)["rms_speed"] < 1e-9
    # twice the thrust in the water: a faster boat than the (truth's) logs
    assert validate_residual(logs, doubled, None)["rms_speed"] > 0.03


@pytest.mark.slow
@pytest.mark.labdata
def test_on_the_lab_takes_the_residual_does_not_worsen_the_held_out_error(lab_data_dir):
    from transboat_gym.sysid.fit import identify
    from transboat_gym.sysid.labrun import by_expansion, lab_takes, split_takes

    train, held = split_takes(lab_takes(labdata.extract_lab_archive()))
    cache: dict = {}
    train_logs, held_logs = by_expansion(train, cache=cache), by_expansion(held, cache=cache)
    params, report = identify(train_logs, model="rich", fit_initial_velocity=False)
    rich = PhysicsBase(params, report["drag"])
    res, rep = fit_residual_report(train_logs, rich, seed=0)
    # the screen finds no take with a wrong heading since motive.unflip_heading takes the
    # solution most frames agree on (two l = 0.4 circles were read sideways before)
    assert not rep["excluded_logs"]
    before = validate_residual(held_logs, rich, None)
    after = validate_residual(held_logs, rich, res)
    # measured: yaw rate 0.051 -> 0.036 rad/s, speed 0.047 -> 0.036 m/s (docs/design/residual.md)
    assert after["rms_r"] < 0.8 * before["rms_r"]
    assert after["rms_speed"] <= 1.03 * before["rms_speed"]
    # on the shipped realistic plant (the boat identified as a whole) no residual beats the
    # physics on the validation takes, and the fit falls back to none
    plant = load_identified_plant()
    realistic = PhysicsBase(plant.params, plant.drag, plant.thrust_time_constant_s,
                            force_map=plant.calibration.apply, switched_on=True)  # fmt: skip
    res2, rep2 = fit_residual_report(train_logs, realistic, seed=0)
    if rep2["best_step"] == 0:
        assert not any(np.any(w) for w in res2.weights)
    after2 = validate_residual(held_logs, realistic, res2)
    before2 = validate_residual(held_logs, realistic, None)
    assert after2["rms_speed"] <= 1.03 * before2["rms_speed"]
    assert after2["rms_r"] <= 1.03 * before2["rms_r"]
