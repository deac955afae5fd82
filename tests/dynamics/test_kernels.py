"""The compiled kernels and the public ``step`` against the numpy reference, and their contracts.

Parity: every kernel (SoA, AoS, single boat, plant) equals ``fossen.step_reference`` to 1e-12
relative, the polynomial ``sincos`` equals numpy's to 1e-15 absolute. Contracts of the public
``step``: ``ValueError`` naming the argument, broadcasting, inputs untouched, float64 out.
Timing lives in ``benchmarks/bench_dynamics.py``. The kernels' own tests: they read the
module's private constants and numba dispatchers (``_P1``, ``_drive``) on purpose.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
from decimal import Decimal
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest

from transboat_gym.dynamics import (
    PAPER_PARAMS,
    TransBoatParams,
    api,
    fossen,
    kernels,
    step,
    step_plant,
    trig,
)

ROOT = Path(__file__).resolve().parents[2]
PI_110 = Decimal(
    "3.14159265358979323846264338327950288419716939937510582097494459230781640628620899862803"
    "482534211706798214808651"
)


def _states(rng: np.random.Generator, n: int, psi_max: float = 1e3) -> np.ndarray:
    """Random rows ``(n, 6)``: positions ~10 m, heading up to ``psi_max`` rad, speeds ~1."""
    q = rng.normal(size=(n, 6)) * [10.0, 10.0, 1.0, 1.0, 0.5, 0.8]
    q[:, 2] = rng.uniform(-psi_max, psi_max, n)
    return q


def _forces(rng: np.random.Generator, n: int) -> np.ndarray:
    return rng.uniform(-40.0, 40.0, (n, 4))


def _assert_close(got: np.ndarray, ref: np.ndarray, rtol: float = 1e-12) -> None:
    """Relative to each component's scale over the batch, so near-zero entries do not dominate."""
    assert got.shape == ref.shape
    scale = np.abs(ref).reshape(-1, 6).max(axis=0)
    err = np.abs(got - ref)
    worst = float((err / (rtol * (scale + np.abs(ref)))).max(initial=0.0))
    assert worst <= 1.0, f"error {worst:.3g} x the tolerance, max abs error {err.max():.3g}"


def _soa(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(a.T)


def _params_of_order(order: int, rng: np.random.Generator) -> TransBoatParams:
    """Table II with each function's coefficients refitted to a polynomial of ``order``."""
    grid = np.linspace(0.0, 0.5, 11)
    fields = {}
    for name in ("m1", "m2", "m3", "Xu", "Yv", "Nr"):
        values = np.polyval(getattr(PAPER_PARAMS, name), grid) * rng.uniform(0.9, 1.1)
        fields[name] = np.polyfit(grid, values, order)
    return TransBoatParams(**fields)


# ---------------------------------------------------------------------------- sincos
def test_pi_split_is_pi_over_two_and_exact_in_products() -> None:
    half_pi = Fraction(PI_110) / 2
    residual = half_pi - Fraction(trig._P1) - Fraction(trig._P2)
    assert abs(float(residual)) < 2e-25
    # 30 significant bits: k * _P1 is exact for |k| < 2^23
    mantissa = Fraction(trig._P1) * 2**29
    assert mantissa.denominator == 1
    assert trig._TWO_OVER_PI == float(1 / half_pi)


def test_sincos_matches_numpy_over_a_wide_range() -> None:
    rng = np.random.default_rng(1)
    k = np.arange(-6400.0, 6400.0)
    x = np.concatenate(
        [
            rng.uniform(-1e4, 1e4, 400_000),
            rng.uniform(-1.0, 1.0, 50_000),
            k * (np.pi / 2),  # the quadrant boundaries and their neighbours
            np.nextafter(k * (np.pi / 2), np.inf),
            (k + 0.5) * (np.pi / 2),
            [0.0, -0.0, 1e-300, -5e-324, np.pi / 4, -np.pi / 4],
        ]
    )
    s, c = trig.sincos_array(x)
    assert np.abs(s - np.sin(x)).max() < 1e-15
    assert np.abs(c - np.cos(x)).max() < 1e-15


def test_sincos_of_nan_and_inf_is_nan() -> None:
    s, c = trig.sincos_array(np.array([np.nan, np.inf, -np.inf]))
    assert np.isnan(s).all() and np.isnan(c).all()


# ---------------------------------------------------------------------------- kernels vs reference
@pytest.mark.parametrize("per_boat_l", [False, True])
def test_soa_kernel_matches_reference(per_boat_l: bool) -> None:
    rng = np.random.default_rng(2)
    n = 3 * kernels.BLOCK + 37  # full blocks and a partial one
    q, f = _states(rng, n), _forces(rng, n)
    l = rng.uniform(0.0, 0.5, n) if per_boat_l else np.array([0.31])
    coef, L0 = kernels.coefficients(PAPER_PARAMS)
    out = np.empty((6, n))
    bad = kernels.paper_step_soa(_soa(q), _soa(f), l, 0.05, coef, L0, out)
    assert bad == 0
    _assert_close(out.T, fossen.step_reference(q, f, l if per_boat_l else 0.31, 0.05))


@pytest.mark.parametrize("order", [0, 1, 2, 3])
def test_per_boat_params_of_any_order_match_reference(order: int) -> None:
    rng = np.random.default_rng(3 + order)
    n = 2 * kernels.BLOCK + 5
    params = _params_of_order(order, rng).randomize(rng, n, scale=0.2)
    q, f, l = _states(rng, n), _forces(rng, n), rng.uniform(0.0, 0.5, n)
    coef, L0 = kernels.coefficients(params)
    assert coef.shape == (n, 6, order + 1)
    out = np.empty((n, 6))
    kernels.paper_step_aos(q, f, l, 0.1, coef, L0, out)
    _assert_close(out, fossen.step_reference(q, f, l, 0.1, params))
    # and shared parameters of that order with one shared l
    shared = _params_of_order(order, rng)
    coef, L0 = kernels.coefficients(shared)
    kernels.paper_step_aos(q, f, np.array([0.2]), 0.1, coef, L0, out)
    _assert_close(out, fossen.step_reference(q, f, 0.2, 0.1, shared))


def test_soa_equals_aos_and_in_place() -> None:
    rng = np.random.default_rng(4)
    n = 2 * kernels.BLOCK + 11
    q, f, l = _states(rng, n), _forces(rng, n), rng.uniform(0.0, 0.5, n)
    coef, L0 = kernels.coefficients(PAPER_PARAMS)
    aos = np.empty((n, 6))
    kernels.paper_step_aos(q, f, l, 0.05, coef, L0, aos)
    soa = np.empty((6, n))
    kernels.paper_step_soa(_soa(q), _soa(f), l, 0.05, coef, L0, soa)
    assert np.array_equal(soa.T, aos)
    state = _soa(q)
    kernels.paper_step_soa(state, _soa(f), l, 0.05, coef, L0, state)  # out is q
    assert np.array_equal(state, soa)


def test_kernels_broadcast_a_shared_boat() -> None:
    rng = np.random.default_rng(5)
    n = kernels.BLOCK + 3
    q, f = _states(rng, 1), _forces(rng, n)
    coef, L0 = kernels.coefficients(PAPER_PARAMS)
    out = np.empty((6, n))
    kernels.paper_step_soa(_soa(q), _soa(f), np.array([0.1]), 0.05, coef, L0, out)
    full = np.empty((6, n))
    kernels.paper_step_soa(_soa(np.repeat(q, n, 0)), _soa(f), np.array([0.1]), 0.05, coef, L0, full)
    assert np.array_equal(out, full)
    rows = np.empty((n, 6))
    kernels.paper_step_aos(np.repeat(q, n, 0), f[:1], np.array([0.1]), 0.05, coef, L0, rows)
    assert np.array_equal(rows, np.repeat(rows[:1], n, 0))


def test_single_boat_path_equals_batched() -> None:
    rng = np.random.default_rng(6)
    n = 200
    q, f, l = _states(rng, n), _forces(rng, n), rng.uniform(0.0, 0.5, n)
    coef, L0 = kernels.coefficients(PAPER_PARAMS)
    batched = np.empty((n, 6))
    kernels.paper_step_aos(q, f, l, 0.05, coef, L0, batched)
    single = np.array(
        [kernels.paper_step_single(q[i], f[i], l[i], 0.05, coef[0], L0) for i in range(n)]
    )
    assert np.array_equal(single, batched)
    into = np.empty((n, 6))
    for i in range(n):
        assert not kernels.paper_step_single_into(q[i], f[i], l[i], 0.05, coef[0], L0, into[i])
    assert np.array_equal(into, batched)
    assert np.array_equal(step(q[7], f[7], float(l[7]), 0.05), batched[7])
    assert np.array_equal(step(q[8], f[8], float(l[8]), 0.05), batched[8])  # the fast path


def test_kernels_count_non_finite_boats() -> None:
    rng = np.random.default_rng(7)
    n = kernels.BLOCK + 9
    q, f = _states(rng, n), _forces(rng, n)
    q[3, 4] = np.nan
    f[kernels.BLOCK + 2, 1] = np.inf
    coef, L0 = kernels.coefficients(PAPER_PARAMS)
    out = np.empty((n, 6))
    assert kernels.paper_step_aos(q, f, np.array([0.1]), 0.05, coef, L0, out) == 2
    assert not np.isfinite(out[[3, kernels.BLOCK + 2]]).all(axis=1).any()
    assert np.isfinite(np.delete(out, [3, kernels.BLOCK + 2], 0)).all()


# ---------------------------------------------------------------------------- extended plant
def test_plant_kernel_matches_reference() -> None:
    rng = np.random.default_rng(8)
    n = kernels.BLOCK + 21
    q, f, l = _states(rng, n), _forces(rng, n), rng.uniform(0.0, 0.5, n)
    extra = {
        "tau_ext": rng.normal(size=(n, 3)) * 5.0,
        "current": rng.normal(size=(n, 2)) * 0.5,
        "quad_drag": rng.uniform(0.0, 20.0, (n, 3)),
    }
    ref = fossen.step_reference(q, f, l, 0.05, **extra)
    _assert_close(step_plant(q, f, l, 0.05, **extra), ref)
    coef, L0 = kernels.coefficients(PAPER_PARAMS)
    out = np.empty((6, n))
    soa = [_soa(a) for a in extra.values()]
    kernels.plant_step_soa(_soa(q), _soa(f), l, 0.05, coef, L0, *soa, out)
    _assert_close(out.T, ref)
    # each term alone, shared across boats
    for name, value in extra.items():
        one = {name: value[0]}
        _assert_close(step_plant(q, f, l, 0.05, **one), fossen.step_reference(q, f, l, 0.05, **one))


def test_plant_without_extras_is_the_paper_model() -> None:
    rng = np.random.default_rng(9)
    q, f = _states(rng, 50), _forces(rng, 50)
    assert np.array_equal(step_plant(q, f, 0.2, 0.05), step(q, f, 0.2, 0.05))
    zero = step_plant(
        q, f, 0.2, 0.05, tau_ext=np.zeros(3), current=np.zeros(2), quad_drag=np.zeros(3)
    )
    _assert_close(zero, step(q, f, 0.2, 0.05), rtol=1e-14)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"tau_ext": np.zeros(2)}, "tau_ext"),
        ({"current": [0.0, np.nan]}, "current"),
        ({"quad_drag": [1.0, -1.0, 0.0]}, "quad_drag"),
        ({"quad_drag": "drag"}, "quad_drag"),
    ],
)
def test_step_plant_rejects_bad_extras(kwargs: dict, name: str) -> None:
    with pytest.raises(ValueError, match=name):
        step_plant(np.zeros(6), np.zeros(4), 0.1, 0.05, **kwargs)


# ---------------------------------------------------------------------------- public step
@pytest.mark.parametrize("lead", [(), (1,), (5,), (3, 4)])
def test_step_on_leading_axes_matches_reference(lead: tuple[int, ...]) -> None:
    rng = np.random.default_rng(10)
    n = int(np.prod(lead))
    q = _states(rng, n).reshape(*lead, 6)
    f = _forces(rng, n).reshape(*lead, 4)
    l = rng.uniform(0.0, 0.5, lead) if lead else 0.25
    out = step(q, f, l, 0.05)
    assert out.shape == (*lead, 6) and out.dtype == np.float64
    _assert_close(out, fossen.step_reference(q, f, l, 0.05))


def test_step_broadcasts_q_f_l_and_params() -> None:
    rng = np.random.default_rng(11)
    params = PAPER_PARAMS.randomize(rng, 4)
    q, f, l = _states(rng, 1), _forces(rng, 4), rng.uniform(0.0, 0.5, (3, 1))
    out = step(q, f, l, 0.05, params)
    assert out.shape == (3, 4, 6)
    full = [np.broadcast_to(a, (3, 4, a.shape[-1])) for a in (q, f)]
    _assert_close(out, fossen.step_reference(*full, np.broadcast_to(l, (3, 4)), 0.05, params))
    _assert_close(step(q[0], f[2], l[1, 0], 0.05, params.select(2)), out[1, 2])
    assert step(np.zeros((0, 6)), np.zeros(4), 0.1, 0.05).shape == (0, 6)
    grid = PAPER_PARAMS.replace(m1=PAPER_PARAMS.m1 * rng.uniform(0.9, 1.1, (3, 4, 1)))
    q2 = _states(rng, 4)
    _assert_close(step(q2, f, 0.3, 0.05, grid), fossen.step_reference(q2, f, 0.3, 0.05, grid))


def test_step_leaves_inputs_untouched_and_accepts_odd_layouts() -> None:
    rng = np.random.default_rng(12)
    q, f, l = _states(rng, 300), _forces(rng, 300), rng.uniform(0.0, 0.5, 300)
    copies = [a.copy() for a in (q, f, l)]
    ref = fossen.step_reference(q, f, l, 0.05)
    out = step(q, f, l, 0.05)
    for a, b in zip((q, f, l), copies, strict=True):
        assert np.array_equal(a, b)
    assert out is not q and not np.shares_memory(out, q)
    frozen = q.copy()
    frozen.setflags(write=False)
    strided = np.asfortranarray(f)
    _assert_close(step(frozen, strided, l.tolist(), 0.05), ref)
    _assert_close(
        step(q.astype(np.float32), f, l, 0.05),
        fossen.step_reference(q.astype(np.float32), f, l, 0.05),
    )
    with_extra = step_plant(q, f, l, 0.05, tau_ext=np.ones(3))
    assert np.array_equal(q, copies[0]) and with_extra.shape == (300, 6)


BAD_INPUTS = [
    ({"q": [0, 0, np.nan, 0, 0, 0]}, "q must be finite"),
    ({"q": np.full((3, 6), np.inf)}, "q must be finite"),
    ({"f": [0, 0, 0, -np.inf]}, "f must be finite"),
    ({"q": np.zeros(5)}, r"q must have shape \(\.\.\., 6\)"),
    ({"q": 1.0}, r"q must have shape \(\.\.\., 6\)"),
    ({"f": np.zeros((2, 3))}, r"f must have shape \(\.\.\., 4\)"),
    ({"q": "boat"}, "q must be numeric"),
    ({"l": 0.6}, r"l must lie in \[0.0, 0.5\]"),
    ({"l": -0.1}, r"l must lie in \[0.0, 0.5\]"),
    ({"l": np.nan}, r"l must lie in \[0.0, 0.5\]"),
    ({"l": [0.1, 0.2, 0.7]}, r"l must lie in \[0.0, 0.5\]"),
    ({"dt": 0.0}, "dt must be a positive"),
    ({"dt": -0.1}, "dt must be a positive"),
    ({"dt": np.inf}, "dt must be a positive"),
    ({"dt": None}, "dt must be a positive"),
    ({"q": np.zeros((2, 6)), "f": np.zeros((3, 4))}, "leading shapes must broadcast"),
    ({"params": "paper"}, "params must be a TransBoatParams"),
    # several bad inputs: reported in the order of the plain checks (q, f, l, dt, shapes)
    ({"q": [np.nan] * 6, "l": 0.9, "dt": -1.0}, "q must be finite"),
    ({"f": [np.nan] * 4, "q": np.zeros((2, 6)), "l": np.zeros(3)}, "f must be finite"),
    ({"l": 0.9, "dt": -1.0}, "l must lie"),
]


@pytest.mark.parametrize(("bad", "message"), BAD_INPUTS)
def test_step_names_the_bad_argument(bad: dict, message: str) -> None:
    args = {"q": np.zeros((3, 6)), "f": np.ones((3, 4)), "l": 0.1, "dt": 0.05}
    args.update(bad)
    with pytest.raises(ValueError, match=message):
        step(**args)
    with pytest.raises(ValueError, match=message):
        step_plant(**args, tau_ext=np.zeros(3))


ONE_BOAT_INPUTS = [
    {},
    {"q": np.array([0.1, 0.2, np.nan, 0.0, 0.0, 0.0])},
    {"f": np.array([0.0, np.inf, 0.0, 0.0])},
    {"q": np.zeros(5)},
    {"f": np.zeros(5)},
    {"l": 0.6},
    {"l": math.nan},
    {"l": 0.5},
    {"l": np.float64(0.2)},
    {"dt": 0.0},
    {"dt": math.inf},
    {"dt": math.nan},
    {"dt": 1},
    {"q": np.zeros(6, dtype=np.float32)},
    {"q": np.zeros(12)[::2]},
    {"f": np.zeros(4, dtype=np.int64)},
    {"q": np.array([1.7e308, 0.0, 0.0, 1e308, 0.0, 0.0])},  # overflows: an error
    {"dt": 10.0},  # above the stability limit
    {"q": [0.1, 0.2, 0.3, 0.0, 0.0, 0.0]},
]


@pytest.mark.parametrize("bad", ONE_BOAT_INPUTS)
def test_one_boat_fast_path_is_the_checked_path(bad: dict) -> None:
    """``step`` on one boat with the previous call's parameters skips the lookups: the same
    numbers and the same errors as the path that does them (other parameters, equal values)."""
    args = {"q": np.array([0.3, -0.2, 1.0, 0.4, 0.1, -0.3]), "f": np.ones(4), "l": 0.2, "dt": 0.05}
    args.update(bad)
    other = PAPER_PARAMS.replace()
    results = []
    for params in (other, PAPER_PARAMS):
        step(np.zeros(6), np.zeros(4), 0.1, 0.05, PAPER_PARAMS)  # primes the fast path
        assert api._ONE_BOAT[0] is PAPER_PARAMS
        try:
            with np.errstate(all="ignore"):
                results.append(step(**args, params=params))
        except ValueError as exc:
            results.append(str(exc))
    slow, fast = results
    if isinstance(slow, str):
        assert fast == slow
    else:
        assert np.array_equal(fast, slow, equal_nan=True) and fast.shape == (6,)


def test_step_reports_an_overflow_the_reference_returns() -> None:
    """A state that overflows in one step is an error (issue 15), where the unchecked
    reference returns the inf."""
    q = np.array([1.7e308, 0.0, 0.0, 1e308, 0.0, 0.0])  # finite, but x overflows in one step
    with np.errstate(all="ignore"):
        ref = fossen.step_reference(q, np.zeros(4), 0.1, 0.05)
    assert not np.isfinite(ref[0])
    for qq in (q, q[None]):
        with np.errstate(all="ignore"), pytest.raises(ValueError, match="state is not finite"):
            step(qq, np.zeros(4), 0.1, 0.05)


# ---------------------------------------------------------------------------- build contracts
def test_every_kernel_is_disk_cached() -> None:
    for disp in (
        kernels._drive,
        kernels._drive_parallel,
        kernels.paper_step_single,
        kernels.paper_step_single_into,
    ):
        assert disp._cache.__class__.__name__ == "FunctionCache", disp


def test_importing_the_dynamics_does_not_import_numba() -> None:
    code = "import sys, transboat_gym, transboat_gym.dynamics; print('numba' in sys.modules)"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip() == "False"


@pytest.mark.slow
def test_parallel_kernel_equals_serial() -> None:
    rng = np.random.default_rng(13)
    n = 9 * kernels.BLOCK + 1
    q, f, l = _soa(_states(rng, n)), _soa(_forces(rng, n)), rng.uniform(0.0, 0.5, n)
    coef, L0 = kernels.coefficients(PAPER_PARAMS)
    serial, parallel = np.empty((6, n)), np.empty((6, n))
    kernels.paper_step_soa(q, f, l, 0.05, coef, L0, serial)
    assert kernels.paper_step_soa_parallel(q, f, l, 0.05, coef, L0, parallel) == 0
    assert np.array_equal(parallel, serial)


@pytest.mark.slow
def test_a_second_process_loads_the_compiled_kernels(tmp_path: Path) -> None:
    code = (
        "import numpy as np; from transboat_gym.dynamics import step, kernels;"
        "step(np.zeros((3, 6)), np.zeros(4), 0.1, 0.05); step(np.zeros(6), np.zeros(4), 0.1, 0.05);"
        "print(sum(kernels._drive.stats.cache_misses.values()),"
        " sum(kernels._drive.stats.cache_hits.values()))"
    )
    env = {**os.environ, "PYTHONPATH": str(ROOT), "NUMBA_CACHE_DIR": str(tmp_path)}
    runs = [
        subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)
        for _ in range(2)
    ]
    assert all(r.returncode == 0 for r in runs), runs[-1].stderr
    (miss1, hit1), (miss2, hit2) = (map(int, r.stdout.split()) for r in runs)
    assert (miss1, hit1) == (1, 0)
    assert (miss2, hit2) == (0, 1)
