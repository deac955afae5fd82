"""The compiled plant step (``composed.composed_step``) equals ``plant_step``'s numpy loop.

Parity: from random states (positions, headings up to 10 rad, speeds, thrust, roll and pitch,
times up to 100 s), several control steps of the compiled path and of ``fast=False`` agree to
1e-12 relative (per component, against its scale over the batch) in ``q``, thrust, attitude and
the measurement, for every effect alone and together, shared and per-boat parameters, a free
expansion, ``tau_ext``, one boat, 37 boats and more than one block of them. The numpy pieces are
made to raise during the compiled runs, so those runs cannot pass by falling back. Then: the
layouts the kernel does not take fall back and give the numpy loop's result, the errors are the
numpy loop's own, and the envs on the compiled path equal the envs on the numpy loop.
The kernel's own tests: one round-trips the plant constants through the private
``kernels._constants`` (``_replace`` is the ``NamedTuple``'s public copy method).
"""

from __future__ import annotations

import contextlib
import functools
import math
from collections.abc import Callable, Iterator

import gymnasium as gym
import numpy as np
import pytest

import transboat_gym  # noqa: F401 - registers the ids
from transboat_gym.dynamics import PAPER_PARAMS, plant
from transboat_gym.dynamics.attitude import AttitudeParams
from transboat_gym.dynamics.current import Current
from transboat_gym.dynamics.drag import QuadraticDrag
from transboat_gym.dynamics.hull import Hull
from transboat_gym.dynamics.identified import load_realistic_drag
from transboat_gym.dynamics.plant import PlantConfig, PlantState, plant_reset, plant_step
from transboat_gym.dynamics.thrusters import ThrusterDynamics, ThrusterLimits
from transboat_gym.dynamics.waves import JonswapSea, RegularWave, realise

RTOL = 1e-12
STEPS = 6

# The numpy pieces of the sub-step loop; none may run on the compiled path.
_NUMPY_PIECES = ("oscillating_loads", "mean_drift", "step_plant", "attitude_step", "thrust_heel")


@contextlib.contextmanager
def numpy_forbidden(monkeypatch: pytest.MonkeyPatch) -> Iterator[None]:
    def trap(*args: object, **kwargs: object) -> None:
        raise AssertionError("the numpy loop ran where the compiled path should have")

    with monkeypatch.context() as m:
        for name in _NUMPY_PIECES:
            m.setattr(plant, name, trap)
        m.setattr(ThrusterDynamics, "step", trap)
        yield


def _per_boat(n: int, rng: np.random.Generator) -> PlantConfig:
    """Parameters, drag and thruster limits all per boat (domain randomisation)."""
    drag = load_realistic_drag()
    scale = rng.uniform(0.7, 1.3, (n, 1))
    return PlantConfig.realistic(
        params=PAPER_PARAMS.randomize(rng, n, 0.2),
        drag=QuadraticDrag(X_uu=drag.X_uu * scale, N_rr=drag.N_rr * scale[::-1]),
        thrusters=ThrusterDynamics(
            limits=ThrusterLimits(-rng.uniform(4.0, 12.0, (n, 4)), rng.uniform(4.0, 12.0, (n, 4)))
        ),
        sensor=None,
    )


def _current() -> Current:
    return Current((0.08, -0.05), ((0.01, 0.02), (-0.015, 0.005)), 0.4, 7.0)


CASES: dict[str, Callable[[int, np.random.Generator], PlantConfig]] = {
    # the paper's model alone through the kernel (no effect, sub-steps)
    "paper_substeps": lambda n, rng: PlantConfig(substeps=4),
    "realistic_calm": lambda n, rng: PlantConfig.realistic(sea=None),
    "turbulent": lambda n, rng: PlantConfig.realistic(),
    "turbulent_current": lambda n, rng: PlantConfig.realistic(current=_current(), sensor=None),
    "current_only": lambda n, rng: PlantConfig(current=_current(), substeps=3),
    "regular_wave": lambda n, rng: PlantConfig(
        sea=RegularWave(1.5, 0.06, direction_rad=0.7), attitude=AttitudeParams(), substeps=5
    ),
    # three chunks of components, deep water, a fixed reflection coefficient, C_M != 1
    "long_deep_sea": lambda n, rng: PlantConfig.realistic(
        sea=JonswapSea(0.08, 1.2, spreading_s=2.0, n_components=150, depth_m=math.inf),
        hull=Hull(reflection_coefficient=0.5, inertia_coefficient=1.4),
        sensor=None,
    ),
    "attitude_only": lambda n, rng: PlantConfig(attitude=AttitudeParams()),
    "lag_per_thruster_no_limits": lambda n, rng: PlantConfig.realistic(
        thrusters=ThrusterDynamics(time_constant_s=(0.1, 0.3, 0.0, 0.05), limits=None),
        sensor=None,
    ),
    "per_boat": _per_boat,
}


def _random_state(config: PlantConfig, rng: np.random.Generator, n: int, l: np.ndarray):
    q0 = rng.normal(size=(n, 6)) * [3.0, 3.0, 1.0, 0.3, 0.3, 0.5]
    q0[:, 2] = rng.uniform(-10.0, 10.0, n)
    state = plant_reset(config, rng, q0, l)
    return state._replace(
        time=rng.uniform(0.0, 100.0, n),
        thrust=rng.uniform(-8.0, 8.0, (n, 4)),
        attitude=rng.normal(0.0, [0.03, 0.2, 0.03, 0.2], (n, 4)),
    )


def _assert_close(got: np.ndarray, ref: np.ndarray, what: str) -> None:
    """Relative to each column's scale over the leading axes (steps and boats), so entries
    passing near zero do not dominate."""
    assert got.shape == ref.shape, what
    ref2 = ref.reshape(-1, ref.shape[-1])
    scale = np.abs(ref2).max(axis=0) + 1e-300
    err = np.abs(got.reshape(ref2.shape) - ref2)
    worst = float((err / (RTOL * (scale + np.abs(ref2)))).max(initial=0.0))
    assert worst <= 1.0, f"{what}: error {worst:.3g} x the tolerance, max abs {err.max():.3g}"


def _run(config, state, steps, fast, seed, free_l, with_tau):
    """``steps`` control steps; forces, expansions, tau_ext and the sensor's draws are seeded."""
    rng = np.random.default_rng(seed)
    n = state.q.shape[0]
    l = np.full(n, 0.25)
    out = []
    for _ in range(steps):
        f = rng.uniform(-30.0, 30.0, (n, 4))  # beyond the limits: the clip matters
        if free_l:
            l = rng.uniform(0.0, 0.5, n)
        tau = rng.normal(0.0, 3.0, (n, 3)) if with_tau else None
        state, meas = plant_step(config, state, f, l, 0.1, rng, tau, fast=fast)
        out.append((state, meas))
    return out


def _assert_runs_equal(fast_run, ref_run) -> None:
    """Every step of two runs, each quantity against its scale over the whole run."""
    assert len(fast_run) == len(ref_run)

    def stack(run, get):
        return np.stack([get(s, m) for s, m in run])

    for name, get in (
        ("q", lambda s, m: s.q),
        ("thrust", lambda s, m: s.thrust),
        ("attitude", lambda s, m: s.attitude),
        ("measured q", lambda s, m: m.q),
        ("measured attitude", lambda s, m: m.attitude),
    ):
        _assert_close(stack(fast_run, get), stack(ref_run, get), name)
    for get in (lambda s, m: s.time, lambda s, m: m.valid):
        assert np.array_equal(stack(fast_run, get), stack(ref_run, get))


@pytest.mark.parametrize("n", [1, 37])
@pytest.mark.parametrize("case", sorted(CASES))
def test_compiled_plant_equals_the_numpy_loop(case, n, monkeypatch):
    rng = np.random.default_rng(7)
    config = CASES[case](n, rng)
    state = _random_state(config, rng, n, np.full(n, 0.25))
    free_l, with_tau = case in ("turbulent", "per_boat", "attitude_only"), case != "current_only"
    with numpy_forbidden(monkeypatch):
        fast = _run(config, state, STEPS, True, 11, free_l, with_tau)
    ref = _run(config, state, STEPS, False, 11, free_l, with_tau)
    _assert_runs_equal(fast, ref)
    # the state moved (a frozen state would pass the comparison trivially)
    assert not np.allclose(fast[-1][0].q, state.q)
    if config.attitude is not None:
        assert not np.allclose(fast[-1][0].attitude, state.attitude)


def test_several_blocks_of_boats_and_a_shared_sea(monkeypatch):
    """More boats than one kernel block (128), and one wave field shared by all boats."""
    rng = np.random.default_rng(3)
    n = 300
    config = PlantConfig.realistic(sensor=None)
    state = _random_state(config, rng, n, rng.uniform(0.0, 0.5, n))
    shared = state._replace(waves=realise(config.sea, rng))
    for start in (state, shared):
        with numpy_forbidden(monkeypatch):
            fast = _run(config, start, 3, True, 5, True, True)
        _assert_runs_equal(fast, _run(config, start, 3, False, 5, True, True))


def test_scalar_expansion_and_a_single_tau_row(monkeypatch):
    rng = np.random.default_rng(4)
    config = PlantConfig.realistic(sensor=None)
    state = _random_state(config, rng, 5, np.full(5, 0.4))
    f, tau = rng.uniform(-9.0, 9.0, (5, 4)), np.array([1.0, -2.0, 0.5])
    with numpy_forbidden(monkeypatch):
        a, _ = plant_step(config, state, f, 0.4, 0.1, rng, tau)
    b, _ = plant_step(config, state, f, 0.4, 0.1, rng, tau, fast=False)
    _assert_close(a.q, b.q, "q")
    _assert_close(a.attitude, b.attitude, "attitude")


def test_the_plant_constants_cross_into_the_kernel_unchanged():
    """``constants_array`` flattens the named tuple, the kernel's ``_constants`` rebuilds it."""
    from transboat_gym.dynamics import composed

    current = Current(velocity_mps=(0.1, -0.05), shear_per_s=[[0.01, 0.02], [0.03, 0.04]])
    for att, cur in ((None, None), (AttitudeParams(), current)):
        hc = composed.plant_constants(Hull(cog_height_m=0.1), att, cur)
        flat = composed.constants_array(hc)
        assert flat.shape == (43,) and flat.dtype == np.float64
        back = composed._constants(flat)
        assert type(back) is composed.PlantConstants and back == hc


def test_the_step_leaves_its_inputs_untouched(rng):
    config = PlantConfig.realistic()
    state = _random_state(config, rng, 4, np.full(4, 0.1))
    f = rng.uniform(-5.0, 5.0, (4, 4))
    before = [np.copy(x) for x in (state.q, state.time, state.thrust, state.attitude, f)]
    plant_step(config, state, f, 0.1, 0.1, rng)
    after = (state.q, state.time, state.thrust, state.attitude, f)
    for x, y in zip(before, after, strict=True):
        assert np.array_equal(x, y)


def test_layouts_the_kernel_does_not_take_fall_back_to_the_numpy_loop(monkeypatch):
    """Per-boat thruster time constants: the numpy loop runs (bit for bit its result)."""
    rng = np.random.default_rng(5)
    n = 3
    config = PlantConfig.realistic(
        thrusters=ThrusterDynamics(time_constant_s=rng.uniform(0.05, 0.3, (n, 4))), sensor=None
    )
    state = _random_state(config, rng, n, np.full(n, 0.2))
    calls = []
    original = plant.oscillating_loads

    def spy(*args, **kwargs):
        calls.append(1)
        return original(*args, **kwargs)

    monkeypatch.setattr(plant, "oscillating_loads", spy)
    a = _run(config, state, 2, True, 1, False, False)
    assert calls  # the numpy loop ran
    b = _run(config, state, 2, False, 1, False, False)
    for (sa, _), (sb, _) in zip(a, b, strict=True):
        assert np.array_equal(sa.q, sb.q) and np.array_equal(sa.attitude, sb.attitude)


def _error(call: Callable[[bool], object]) -> str:
    with pytest.raises(ValueError) as info:
        call(True)
    with pytest.raises(ValueError) as ref:
        call(False)
    assert str(info.value) == str(ref.value)
    return str(info.value)


def test_errors_are_the_numpy_loops():
    rng = np.random.default_rng(6)
    config = PlantConfig.realistic(sensor=None)
    state = _random_state(config, rng, 2, np.full(2, 0.2))
    f = np.zeros((2, 4))

    def step(fast, cfg=config, st=state, f=f, l=0.2, tau=None):
        return plant_step(cfg, st, f, l, 0.1, np.random.default_rng(0), tau, fast=fast)

    bad_f = f.copy()
    bad_f[1, 2] = np.nan
    assert "f_cmd must be finite" in _error(functools.partial(step, f=bad_f))
    bad_tau = np.zeros((2, 3))
    bad_tau[0, 1] = np.inf
    assert "tau_ext must be finite" in _error(functools.partial(step, tau=bad_tau))
    bad_q = state.q.copy()
    bad_q[0, 0] = np.nan
    assert "q must be finite" in _error(functools.partial(step, st=state._replace(q=bad_q)))
    # GM <= 0: the roll stiffness is negative
    top_heavy = config.replace(hull=Hull(cog_height_m=2.0))
    st = _random_state(top_heavy, rng, 2, np.full(2, 0.2))
    assert "GM <= 0" in _error(functools.partial(step, cfg=top_heavy, st=st))
    # a drag identified on a narrower range than the parameters' rejects l outside it
    narrow = config.replace(drag=QuadraticDrag(X_uu=[50.0], N_rr=[3.0], l_max_m=0.3))
    assert "l must lie in [0.0, 0.3]" in _error(functools.partial(step, cfg=narrow, l=0.4))


def test_state_not_from_this_config_raises():
    rng = np.random.default_rng(8)
    config = PlantConfig.realistic()
    state = plant_reset(config.replace(sea=None), rng, np.zeros((1, 6)), 0.0)
    with pytest.raises(ValueError, match="state does not match config"):
        plant_step(config, state, np.zeros((1, 4)), 0.0, 0.1, rng)
    assert isinstance(state, PlantState)


@contextlib.contextmanager
def _numpy_plant() -> Iterator[None]:
    original = plant.plant_step
    plant.plant_step = functools.partial(original, fast=False)
    try:
        yield
    finally:
        plant.plant_step = original


def _env_run(make: Callable[[], gym.Env], actions: np.ndarray) -> list[np.ndarray]:
    env = make()
    obs, _ = env.reset(seed=3)
    out = [obs]
    for a in actions:
        obs, *_ = env.step(a)
        out.append(obs)
    env.close()
    return out


@pytest.mark.parametrize("form", ["contracted", "free"])
def test_the_tracking_env_on_the_compiled_plant_equals_it_on_the_numpy_loop(form):
    kw = {"sea_state": "turbulent", "fidelity": "realistic", "form": form, "randomize": 0.1}
    make = functools.partial(gym.make, "TransBoat/Tracking-v0", **kw)
    n_act = 5 if form == "free" else 4
    actions = np.random.default_rng(1).uniform(-1.0, 1.0, (25, n_act)).astype(np.float32)
    fast = _env_run(make, actions)
    with _numpy_plant():
        ref = _env_run(make, actions)
    for k, (a, b) in enumerate(zip(fast, ref, strict=True)):
        np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-9, err_msg=f"step {k}")
    assert not np.allclose(fast[0], fast[-1])
