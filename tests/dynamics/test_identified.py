"""The identified plant: the thrust calibration, the shipped file, and the realistic plant."""

import json

import gymnasium as gym
import numpy as np
import pytest

import transboat_gym  # noqa: F401  (registers the envs)
from transboat_gym.dynamics import PAPER_PARAMS, PlantConfig, plant_reset, plant_step
from transboat_gym.dynamics.identified import (
    IdentifiedPlant,
    identified_plant_path,
    load_identified_plant,
)
from transboat_gym.dynamics.params import load_params
from transboat_gym.dynamics.thrusters import ThrustCalibration, ThrusterDynamics, ThrusterLimits

PLANT = load_identified_plant()
LIMITS = ThrusterLimits.default()


# ---------------------------------------------------------------------------- calibration
def test_calibration_is_exact_at_the_plateaus_and_scaled_near_neutral():
    gains = np.array([[0.5, 0.2], [0.0, -0.3], [0.9, 0.1], [0.25, 0.25]])
    cal = ThrustCalibration(gains=gains)
    np.testing.assert_allclose(cal.apply(LIMITS.f_max_N), LIMITS.f_max_N, rtol=0, atol=1e-12)
    np.testing.assert_allclose(cal.apply(LIMITS.f_min_N), LIMITS.f_min_N, rtol=0, atol=1e-12)
    small = np.full(4, 1e-6)
    np.testing.assert_allclose(cal.apply(small) / small, 1.0 + gains[:, 0], rtol=1e-5)
    np.testing.assert_allclose(cal.apply(-small) / -small, 1.0 + gains[:, 1], rtol=1e-5)
    # f (1 + k (1 - |f| / F)) at a point in between
    f = np.array([5.0, 5.0, -5.0, 0.0])
    ref = np.array([LIMITS.f_max_N[0], LIMITS.f_max_N[1], -LIMITS.f_min_N[2], 1.0])
    k = np.array([0.5, 0.0, 0.1, 0.25])
    np.testing.assert_allclose(cal.apply(f), f * (1 + k * (1 - np.abs(f) / ref)), rtol=1e-12)
    assert ThrustCalibration.identity().is_identity and not cal.is_identity


def test_calibration_is_increasing_and_stays_within_the_limits():
    cal = ThrustCalibration(gains=np.full((4, 2), 0.95))
    f = np.linspace(LIMITS.f_min_N, LIMITS.f_max_N, 2001)
    g = cal.apply(f)
    assert (np.diff(g, axis=0) > 0).all()
    assert (g <= LIMITS.f_max_N + 1e-12).all() and (g >= LIMITS.f_min_N - 1e-12).all()


def test_calibration_per_boat_broadcasts():
    gains = np.stack([np.zeros((4, 2)), np.full((4, 2), 0.5)])
    f = np.full((2, 4), 3.0)
    out = ThrustCalibration(gains=gains).apply(f)
    np.testing.assert_array_equal(out[0], f[0])
    assert (out[1] > f[1]).all()


@pytest.mark.parametrize(
    "gains, match",
    [
        (np.zeros(4), r"shape \(\.\.\., 4, 2\)"),
        (np.full((4, 2), 1.0), r"in \(-1, 1\)"),
        (np.full((4, 2), np.nan), "gains"),
    ],
)
def test_calibration_rejects_bad_gains(gains, match):
    with pytest.raises(ValueError, match=match):
        ThrustCalibration(gains=gains)


def test_thruster_target_clips_then_calibrates():
    cal = ThrustCalibration(gains=np.full((4, 2), 0.5))
    thr = ThrusterDynamics(calibration=cal)
    np.testing.assert_allclose(thr.target([100.0, 1.0, -100.0, 0.0])[[0, 2]],
                               [LIMITS.f_max_N[0], LIMITS.f_min_N[2]])  # fmt: skip
    assert thr.target([0.0, 1.0, 0.0, 0.0])[1] > 1.0
    with pytest.raises(ValueError, match="calibration must be a ThrustCalibration"):
        ThrusterDynamics(calibration=np.zeros((4, 2)))


# ---------------------------------------------------------------------------- the shipped file
def test_shipped_plant_loads_with_its_bootstrap():
    assert PLANT.bootstrap, "the shipped plant carries bootstrap draws"
    assert 0.0 < PLANT.thrust_time_constant_s < 1.0
    h = PLANT.params.hydro(np.linspace(0, 0.5, 11))
    assert (np.asarray(h.m1) > 42.0).all()  # above the boat's own 42 kg (Table I)
    assert np.array_equal(h.m1, h.m2) and np.array_equal(h.Xu, h.Yv)
    masses = [float(b.params.hydro(0.0).m1) for b in PLANT.bootstrap]
    assert len(set(masses)) == len(masses)  # the draws differ
    doc = json.loads(identified_plant_path().read_text())
    assert doc["_held_out_rms"]["n_takes"] > 40


def test_plant_round_trips_through_its_dict():
    back = IdentifiedPlant.from_dict(json.loads(json.dumps(PLANT.to_dict())))
    assert back.params.to_dict() == PLANT.params.to_dict()
    assert back.drag.to_dict() == PLANT.drag.to_dict()
    np.testing.assert_array_equal(back.calibration.gains, PLANT.calibration.gains)
    assert back.thrust_time_constant_s == PLANT.thrust_time_constant_s
    assert len(back.bootstrap) == len(PLANT.bootstrap)


@pytest.mark.parametrize(
    "change, match",
    [
        ({"format": "something-else"}, "not an identified plant file"),
        ({"version": 2}, "not an identified plant file"),
        ({"colour": "red"}, "unknown identified plant key 'colour'"),
        ({"thrust_time_constant_s": "fast"}, "thrust_time_constant_s must be a number"),
        ({"thrust_time_constant_s": -1.0}, r"must be a finite value >= 0 s"),
        ({"calibration": {"gains": [[2.0, 0.0]] * 4}}, r"the plant: .*in \(-1, 1\)"),
        ({"bootstrap": [{"params": {}, "drag": {}}]}, r"bootstrap\[0\] lacks 'calibration'"),
        ({"bootstrap": "many"}, "bootstrap must be a list"),
    ],
)
def test_bad_plant_files_are_refused_with_the_reason(tmp_path, change, match):
    doc = PLANT.to_dict() | change
    path = tmp_path / "plant.json"
    path.write_text(json.dumps(doc))
    with pytest.raises(ValueError, match=match):
        IdentifiedPlant.from_json(path)


def test_a_corrupt_plant_file_names_the_file(tmp_path):
    path = tmp_path / "plant.json"
    path.write_text('{"format": ')
    with pytest.raises(ValueError, match=r"plant\.json"):
        IdentifiedPlant.from_json(path)


def test_draw_needs_a_generator_and_draws():
    with pytest.raises(ValueError, match=r"numpy\.random\.Generator"):
        PLANT.draw(0)
    empty = IdentifiedPlant(PLANT.boat, 0.1)
    with pytest.raises(ValueError, match="no bootstrap draws"):
        empty.draw(np.random.default_rng(0))
    assert PLANT.draw(np.random.default_rng(0)) in PLANT.bootstrap


# ---------------------------------------------------------------------------- the plant
def test_realistic_plant_is_the_identified_boat_and_paper_stays_table_ii():
    cfg = PlantConfig.realistic()
    assert cfg.params is PLANT.params and cfg.drag is PLANT.drag
    assert cfg.thrusters.calibration is PLANT.calibration
    assert float(cfg.thrusters.time_constant_s) == PLANT.thrust_time_constant_s
    assert PlantConfig.paper().params is PAPER_PARAMS
    with pytest.raises(ValueError, match="parameter file identified does not exist"):
        load_params("identified")  # an env option (envs.boats.resolve_params), not a file


def test_calibrated_plant_fast_equals_numpy_loop():
    cfg = PlantConfig.realistic(sea=None, sensor=None)
    rng = np.random.default_rng(0)
    q0 = np.zeros((3, 6))
    fc = np.array([[5.0, 10.0, -3.0, 0.0], [-8.0, 2.0, 2.0, 8.0], [18.0, 18.0, -18.0, -18.0]])
    s_fast = plant_reset(cfg, np.random.default_rng(1), q0, 0.2)
    s_slow = s_fast
    for _ in range(15):
        s_fast, _ = plant_step(cfg, s_fast, fc, 0.2, 0.1, rng)
        s_slow, _ = plant_step(cfg, s_slow, fc, 0.2, 0.1, rng, fast=False)
    np.testing.assert_allclose(s_fast.q, s_slow.q, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(s_fast.thrust, s_slow.thrust, rtol=1e-12, atol=1e-12)


# ---------------------------------------------------------------------------- the envs
def _q_after(env, steps=30, action=0.6, seed=0):
    env.reset(seed=seed)
    for _ in range(steps):
        _, _, _, _, info = env.step(np.full(env.action_space.shape, action, dtype=np.float32))
    return np.array(info["q"])


def test_realistic_env_uses_the_identified_boat_unless_params_are_given():
    env = gym.make("TransBoat/Tracking-v0", fidelity="realistic")
    spec = env.get_wrapper_attr("boat_spec")
    assert spec.params.to_dict() == PLANT.params.to_dict()
    env.close()
    env = gym.make("TransBoat/Tracking-v0", fidelity="realistic", params="paper")
    assert env.get_wrapper_attr("boat_spec").params.to_dict() == PAPER_PARAMS.to_dict()
    env.close()
    env = gym.make("TransBoat/Tracking-v0")
    assert env.get_wrapper_attr("boat_spec").params.to_dict() == PAPER_PARAMS.to_dict()
    env.close()


def test_randomize_identified_draws_a_boat_per_episode_from_the_bootstrap():
    env = gym.make("TransBoat/Tracking-v0", fidelity="realistic", randomize="identified",
                   sea_state="calm")  # fmt: skip
    fixed = gym.make("TransBoat/Tracking-v0", fidelity="realistic", sea_state="calm")
    a, b = _q_after(env, seed=0), _q_after(env, seed=0)
    np.testing.assert_array_equal(a, b)  # the draw is the seed's
    runs = {tuple(np.round(_q_after(env, seed=s), 9)) for s in range(6)}
    assert len(runs) > 1  # different seeds, different boats
    assert not np.array_equal(a, _q_after(fixed, seed=0))
    env.close()
    fixed.close()


def test_randomize_identified_needs_the_realistic_fidelity():
    with pytest.raises(ValueError, match=r"randomize='identified' .* fidelity='realistic'"):
        gym.make("TransBoat/Tracking-v0", randomize="identified")


@pytest.mark.slow
@pytest.mark.labdata
def test_shipped_plant_is_what_the_tool_regenerates(monkeypatch):
    """``tools/identify_plant.py --check`` byte for byte; the held-out scores it records."""
    import importlib.util
    import sys
    from pathlib import Path

    from transboat_gym import labdata

    if labdata.find_lab_data() is None:
        pytest.skip(
            "real TransBoat data not found: set TRANSBOAT_LAB_DATA or place "
            "shared/data/transboat-lab beside the checkout"
        )
    tool_path = Path(__file__).resolve().parents[2] / "tools" / "identify_plant.py"
    spec = importlib.util.spec_from_file_location("identify_plant", tool_path)
    tool = importlib.util.module_from_spec(spec)
    monkeypatch.setitem(sys.modules, "identify_plant", tool)
    spec.loader.exec_module(tool)
    doc = tool.identify(log=lambda line: None)
    assert json.dumps(doc, indent=2) + "\n" == identified_plant_path().read_text()
    # on the 47 takes it was not fitted on (docs/design/sysid.md): 0.036 m/s, 0.041 rad/s
    assert doc["_held_out_rms"]["n_takes"] == 47
    assert doc["_held_out_rms"]["speed_m_s"] < 0.045 and doc["_held_out_rms"]["r_rad_s"] < 0.05
