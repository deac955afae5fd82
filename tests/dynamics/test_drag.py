"""Quadratic drag: dissipation, the analytic steady speed, the shipped identification."""

from __future__ import annotations

import json

import numpy as np
import pytest

from transboat_gym.dynamics import PAPER_PARAMS, fossen, step_plant
from transboat_gym.dynamics.drag import QuadraticDrag
from transboat_gym.dynamics.identified import load_realistic_drag

#: A drag of the size the lab's takes gave with Table II's masses held (before issue 16): the
#: steady-speed tests need one that dominates Table II's linear damping.
DRAG = QuadraticDrag(X_uu=[-577.137, 700.766, 88.7249], N_rr=[116.489, 14.7356, 3.07105])


def test_the_realistic_drag_is_the_identified_plants():
    from transboat_gym.dynamics.identified import load_identified_plant

    assert load_realistic_drag() is load_identified_plant().drag


def test_shipped_coefficients_are_positive_and_symmetric():
    d = DRAG.at(np.linspace(0, 0.5, 51))
    assert d.shape == (51, 3)
    assert (d > 0).all()
    np.testing.assert_array_equal(d[:, 0], d[:, 1])  # X_uu = Y_vv


@pytest.mark.parametrize("l", [0.0, 0.25, 0.5])
def test_kinetic_energy_never_rises_without_thrust(rng, l):
    q = np.zeros((64, 6))
    q[:, 2] = rng.uniform(-np.pi, np.pi, 64)
    q[:, 3:5] = rng.uniform(-0.8, 0.8, (64, 2))
    q[:, 5] = rng.uniform(-2.5, 2.5, 64)
    h = PAPER_PARAMS.hydro(l)
    quad = DRAG.at(l)
    energy = fossen.kinetic_energy(q, h)
    start = energy.max()
    for _ in range(200):
        q = step_plant(q, np.zeros(4), l, 0.1, quad_drag=quad)
        new = fossen.kinetic_energy(q, h)
        assert (new <= energy + 1e-12).all()
        energy = new
    assert energy.max() < 1e-3 * start


def analytic_speed(F, linear, quad):
    return (-linear + np.sqrt(linear**2 + 4 * quad * F)) / (2 * quad)


@pytest.mark.parametrize("l", [0.0, 0.5])
@pytest.mark.parametrize("axis", ["surge", "sway", "yaw"])
def test_steady_speed_is_the_root_of_linear_plus_quadratic(l, axis):
    h = PAPER_PARAMS.hydro(l)
    quad = DRAG.at(l)
    F = 20.0
    f = {
        "surge": [0.0, F / 2, 0.0, F / 2],
        "sway": [F / 2, 0.0, F / 2, 0.0],
        "yaw": [-F / 4, -F / 4, F / 4, F / 4],
    }[axis]
    q = np.zeros(6)
    for _ in range(1500):
        q = step_plant(q, f, l, 0.1, quad_drag=quad)
    if axis == "yaw":
        N = F * PAPER_PARAMS.lever_arm(l)
        assert q[5] == pytest.approx(analytic_speed(N, h.Nr, quad[2]), rel=1e-9)
    else:
        i = 3 if axis == "surge" else 4
        assert q[i] == pytest.approx(analytic_speed(F, h.Xu, quad[0]), rel=1e-9)
        # and much slower than the paper's linear F / Xu
        assert q[i] < 0.5 * F / h.Xu


def test_json_round_trip_and_unknown_keys(tmp_path):
    path = tmp_path / "drag.json"
    path.write_text(json.dumps(DRAG.to_dict() | {"_note": "ignored"}))
    back = QuadraticDrag.from_json(path)
    np.testing.assert_array_equal(back.X_uu, DRAG.X_uu)
    np.testing.assert_array_equal(back.N_rr, DRAG.N_rr)
    with pytest.raises(ValueError, match="unknown drag field 'Y_vv'"):
        QuadraticDrag.from_dict(DRAG.to_dict() | {"Y_vv": [1.0]})
    with pytest.raises(ValueError, match="drag lacks N_rr"):
        QuadraticDrag.from_dict({"X_uu": [1.0]})


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"X_uu": [-1.0], "N_rr": [1.0]}, r"drag.X_uu must be >= 0 kg/m for every l"),
        ({"X_uu": [1.0], "N_rr": [-10.0, 1.0]}, r"drag.N_rr must be >= 0 kg m\^2"),
        ({"X_uu": [np.nan], "N_rr": [1.0]}, "drag.X_uu must be finite"),
        ({"X_uu": [1.0], "N_rr": [1.0], "l_max_m": -1.0}, "drag range must satisfy"),
    ],
)
def test_bad_drag_raises(kwargs, match):
    with pytest.raises(ValueError, match=match):
        QuadraticDrag(**kwargs)


def test_at_rejects_out_of_range_expansion():
    with pytest.raises(ValueError, match=r"l must lie in \[0.0, 0.5\] m"):
        DRAG.at(0.6)
