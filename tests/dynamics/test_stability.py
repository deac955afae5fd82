"""The RK4 step's stability limit and the error of a step that diverged (issue 15, "Numbers
that blow up are errors, not results")."""

from __future__ import annotations

import numpy as np
import pytest

from transboat_gym.dynamics import PAPER_PARAMS, fossen, step, step_plant
from transboat_gym.dynamics.identified import load_realistic_drag

#: stiff but valid parameters: m = 0.001 kg, Xu = 100 kg/s (D/M = 1e5 1/s)
STIFF = {"m1": [0.001], "m2": [0.001], "Xu": [100.0], "Yv": [100.0]}


def _limit(**kw):
    from transboat_gym.dynamics.stability import stability_limit

    return stability_limit(PAPER_PARAMS, **kw)


def test_the_limit_is_where_rk4_starts_to_grow():
    """Coasting in surge at ``l = 0.5`` (the fastest mode of Table II): the speed decays just
    below the limit and grows just above it (the unchecked reference step)."""
    lim = _limit()
    assert lim.axis == "surge" and lim.l_m == 0.5
    assert lim.dt_max_s == pytest.approx(3.071, abs=1e-3)
    q0 = np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0])
    for dt, grows in ((0.999 * lim.dt_max_s, False), (1.001 * lim.dt_max_s, True)):
        q = q0
        for _ in range(2000):
            q = fossen.step_reference(q, np.zeros(4), 0.5, dt)
        assert bool(abs(q[3]) > 1.0) is grows


def test_randomisation_and_drag_shorten_the_limit():
    base = _limit().dt_max_s
    assert _limit(scale=0.5).dt_max_s == pytest.approx(base / 3.0)
    drag = _limit(drag=load_realistic_drag(), force_max_n=80.0)
    assert drag.dt_max_s < base and drag.damping > drag.mass * 2.785 / base


@pytest.mark.parametrize("dt", [10.0, 3.1, 1e6])
@pytest.mark.parametrize("batched", [False, True])
def test_step_rejects_a_dt_above_the_stability_limit(dt, batched):
    """``dynamics.step`` with ``dt = 10 s`` returned ``x = 1e15 m`` after five steps, with a
    huge ``dt`` an inf/NaN state; now a ``ValueError`` naming the limit and the mode."""
    q, f = (np.zeros((2, 6)), np.ones((2, 4))) if batched else (np.zeros(6), np.ones(4))
    with pytest.raises(ValueError, match=r"dt = .* exceeds the stability limit .* 3\.071 s.*surge"):
        step(q, f, 0.0, dt)
    with pytest.raises(ValueError, match="exceeds the stability limit"):
        step_plant(q, f, 0.0, dt, tau_ext=np.zeros(3))
    step(q, f, 0.0, 3.0)  # below the limit: fine


def test_step_rejects_stiff_parameters_at_the_default_dt():
    """Parameters that pass their own validation but are stiff (m = 0.001, Xu = 100) gave a NaN
    state; the limit (2.8e-5 s) is named."""
    stiff = PAPER_PARAMS.replace(**STIFF)
    with pytest.raises(ValueError, match=r"stability limit of the RK4 step, 2\.785e-05 s"):
        step(np.zeros(6), np.ones(4), 0.1, 0.1, stiff)
    assert np.isfinite(step(np.zeros(6), np.ones(4), 0.1, 2e-5, stiff)).all()


@pytest.mark.parametrize("batched", [False, True])
def test_a_non_finite_result_from_finite_input_is_an_error(batched):
    """A huge force gave an inf state silently; now a NonFiniteStateError (a ValueError)."""
    f = np.full((3, 4) if batched else 4, 1e308)
    q = np.zeros((3, 6) if batched else 6)
    with np.errstate(all="ignore"), pytest.raises(ValueError, match="new state is not finite") as e:
        step(q, f, 0.0, 0.1)
    assert e.type.__name__ == "NonFiniteStateError"
    with np.errstate(all="ignore"), pytest.raises(ValueError, match="new state is not finite"):
        step_plant(q, f, 0.0, 0.1, quad_drag=np.zeros(3))


@pytest.mark.parametrize("scale", [0.99, 0.51, -0.1, float("nan"), "x", {"m1": 0.9}])
def test_randomize_draws_only_within_the_physical_range(scale):
    """``randomize(scale=0.99)`` drew boats 100 times lighter; the scale is now at most 0.5
    (masses and damping within a factor 2), named in the error."""
    with pytest.raises(ValueError, match=r"must be a relative scale, a number in \[0, 0\.5\]"):
        PAPER_PARAMS.randomize(np.random.default_rng(0), 4, scale)
    boats = PAPER_PARAMS.randomize(np.random.default_rng(0), 64, 0.5)
    assert (boats.m1[:, -1] >= 0.5 * PAPER_PARAMS.m1[-1]).all()
