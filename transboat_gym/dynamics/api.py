"""The public, checked entry points to the model: :func:`step` and :func:`step_plant`.

Both take rows (``q (..., 6)``), check them, and run the compiled kernels of :mod:`.kernels`
(the numba import and compilation happen at the first call, not at import). The checks are
arranged to cost little: shapes, ``l`` and ``dt`` are checked up front, but the NaN/inf check
of ``q`` and ``f`` is done on the output (a NaN or inf anywhere in them makes the new state
non-finite), and only then are the inputs searched to name the argument. The errors, and the
order in which several would be reported, are those of the plain checks. One boat given as
float64 arrays, ``l`` and ``dt`` as floats and the parameters of the previous one-boat call
(the common case: a controller's model, a test) is checked by a few comparisons and stepped in
~1 us, 0.6 us of it the compiled call (``benchmarks/bench_dynamics.py``).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..validation import as_float_array, check_dt, check_finite, check_last_axis
from .params import PAPER_PARAMS, TransBoatParams
from .stability import NonFiniteStateError, check_stable_dt, paper_limit

__all__ = ["load_kernels", "step", "step_plant"]

_Q_LAYOUT = "[x, y, psi, u, v, r] in [m, m, rad, m/s, m/s, rad/s]"
_F_LAYOUT = "[f1, f2, f3, f4] thruster forces in N"
_EXTRAS = (
    ("tau_ext", 3, "[X, Y, N] in [N, N, N m]"),
    ("current", 2, "[Vx, Vy] in m/s, inertial frame"),
    ("quad_drag", 3, "[X_uu, Y_vv, N_rr] in [kg/m, kg/m, kg m^2]"),
)
_ZERO = {3: np.zeros((1, 3)), 2: np.zeros((1, 2))}

_kernels: Any = None
_F64 = np.dtype(np.float64)
_NDARRAY, _empty = np.ndarray, np.empty  # module constants: fewer lookups
#: What the last one-boat :func:`step` with shared parameters took from them, so that the next
#: with the same object skips every lookup:
#: ``[params, coef (6, K), L0, l_min_m, l_max_m, kernels.paper_step_single_into, dt_max_s]``.
_ONE_BOAT: list[Any] = [None, None, 0.0, 0.0, 0.0, None, 0.0]


def load_kernels() -> Any:
    """The compiled kernels, :mod:`.kernels`, imported on first use (numba's import alone takes
    ~0.3 s, so :mod:`transboat_gym.dynamics` does not import it); the module afterwards."""
    global _kernels
    if _kernels is None:
        from . import kernels

        _kernels = kernels
    return _kernels


def _check_expansion(l: Any, params: TransBoatParams) -> np.ndarray | float:
    """``l`` as a float (scalar input) or array, or the ``ValueError`` of ``check_expansion``."""
    if type(l) is float and params.l_min_m <= l <= params.l_max_m:
        return l
    return params.check_expansion(l, "l")


def _batch_shape(*shapes: tuple[int, ...]) -> tuple[int, ...] | None:
    """Broadcast of leading shapes, with the common cases (all equal or empty) done cheaply."""
    full = [s for s in shapes if s]
    if all(s == full[0] for s in full[1:]):
        return full[0] if full else ()
    try:
        return np.broadcast_shapes(*shapes)
    except ValueError:
        return None


def _plain(arr: np.ndarray) -> np.ndarray:
    """``arr`` if C-contiguous, aligned and writeable, else a copy that is.

    Numba compiles a new specialisation (seconds) for each array layout and read-only flag it
    meets; the kernels never write their inputs.
    """
    if arr.flags.carray:  # C-contiguous, aligned and writeable
        return arr
    return np.array(arr, order="C")


def _rows(arr: np.ndarray, batch: tuple[int, ...], n: int) -> np.ndarray:
    """``arr (..., w)`` as the kernels' ``(n | 1, w)`` rows, a view where possible."""
    lead, w = arr.shape[:-1], arr.shape[-1]
    if lead == batch:
        return _plain(arr.reshape(n, w))
    if math.prod(lead) == 1:
        return _plain(arr.reshape(1, w))
    return np.broadcast_to(arr, (*batch, w)).reshape(n, w)  # a copy


def _lanes(l: np.ndarray | float, batch: tuple[int, ...], n: int) -> np.ndarray:
    """``l`` as the kernels' ``(n | 1,)`` array."""
    if type(l) is float:
        return np.array([l])
    if l.shape == batch:
        return _plain(l.reshape(n))
    if l.size == 1:
        return _plain(l.reshape(1))
    return np.broadcast_to(l, batch).reshape(n)  # a copy


def _coef(params: TransBoatParams, batch: tuple[int, ...], n: int) -> tuple[np.ndarray, float]:
    """The kernels' ``(coef (n | 1, 6, K), L0)`` for a batch of shape ``batch``."""
    coef, L0, pb = load_kernels().cached_coefficients(params)
    if pb != batch and coef.shape[0] != 1:
        six_k = coef.shape[1:]
        coef = np.broadcast_to(coef.reshape(*pb, *six_k), (*batch, *six_k)).reshape(n, *six_k)
    return coef, L0


def _prepare(
    q: Any, f: Any, l: Any, dt: Any, params: TransBoatParams
) -> tuple[np.ndarray, np.ndarray, np.ndarray | float, float]:
    """The up-front checks; on a failure, first the finiteness checks that precede it."""
    if not isinstance(params, TransBoatParams):
        raise ValueError(f"params must be a TransBoatParams, got {type(params).__name__}")
    q = as_float_array(q, "q")
    f = as_float_array(f, "f")
    check_last_axis(q, 6, "q", _Q_LAYOUT)
    check_last_axis(f, 4, "f", _F_LAYOUT)
    try:
        l = _check_expansion(l, params)
        dt = check_dt(dt)
        check_stable_dt(dt, params)
    except ValueError:
        _check_finite_inputs(q, f)
        raise
    return q, f, l, dt


def _check_finite_inputs(q: np.ndarray, f: np.ndarray) -> None:
    check_finite(q, "q")
    check_finite(f, "f")


def _check_result(
    out: np.ndarray, q: np.ndarray, f: np.ndarray, dt: float, params: TransBoatParams
) -> None:
    """After a kernel reported a non-finite result: the inputs' error if one of them is not
    finite, else a :class:`NonFiniteStateError` if ``out`` is not (a finite ``out`` was a
    harmless overflow of the kernel's check sum)."""
    _check_finite_inputs(q, f)
    if np.isfinite(out).all():
        return
    q, f = np.asarray(q), np.asarray(f)
    raise NonFiniteStateError(
        f"the new state is not finite: the RK4 step diverged (dt = {dt:g} s, largest |f| = "
        f"{float(np.abs(f).max(initial=0.0)):.4g} N, largest |q| = "
        f"{float(np.abs(q).max(initial=0.0)):.4g}); dt's stability limit for these "
        f"parameters is {paper_limit(params).dt_max_s:.4g} s, and forces and velocities must "
        "stay physical (the thruster limits are about 20 N)"
    )


def _broadcast_error(shapes: dict[str, tuple[int, ...]], q: np.ndarray, f: np.ndarray) -> None:
    _check_finite_inputs(q, f)
    listed = ", ".join(f"{name} {shape}" for name, shape in shapes.items())
    raise ValueError(f"leading shapes must broadcast: {listed}")


def step(q: Any, f: Any, l: Any, dt: float, params: TransBoatParams = PAPER_PARAMS) -> np.ndarray:
    """Advance the paper's model exactly (Eqs. 6, 8-16; no extra effects) by one RK4 step.

    Args:
        q: state ``(..., 6)`` = ``[x, y, psi, u, v, r]`` [m, m, rad, m/s, m/s, rad/s].
        f: thruster forces ``(..., 4)`` [N], held constant over the step (no limits applied:
            the paper model takes any force; saturation belongs to the thruster model).
        l: expansion [m], scalar or ``(...)``, in ``[params.l_min_m, params.l_max_m]`` (0-0.5 m).
        dt: step [s], > 0.
        params: the parameter functions (Table II by default); per-boat batches broadcast.

    Returns:
        The new state, shape = broadcast of the leading shapes of ``q``, ``f``, ``l``, ``params``
        plus ``(6,)``. Inputs are never modified. Equal to
        :func:`.fossen.step_reference` to ~1e-15 relative (the kernels' rounding differs).

    Raises:
        ValueError: naming the argument, for a wrong shape, a NaN/inf entry, ``l`` out of range,
            a non-positive ``dt`` or one above the RK4 stability limit of ``params``
            (``dynamics.stability``; about 3.07 s for Table II).
        NonFiniteStateError: (a ``ValueError``) the new state is not finite although the inputs
            are (a force or velocity far beyond the physical, e.g. ``1e308 N``).
    """
    one = _ONE_BOAT
    if (  # the one-boat fast path: exactly what the checks below let through to the same call
        params is one[0]
        and type(q) is _NDARRAY
        and type(f) is _NDARRAY
        and type(l) is float
        and type(dt) is float
        and one[3] <= l <= one[4]
        and 0.0 < dt <= one[6]
        and q.shape == (6,)
        and f.shape == (4,)
        and q.dtype is _F64
        and f.dtype is _F64
        and q.flags.carray  # C-contiguous, aligned and writeable: what _plain passes through
        and f.flags.carray
    ):
        out = _empty(6)
        if one[5](q, f, l, dt, one[1], one[2], out):
            _check_result(out, q, f, dt, params)  # NaN or inf somewhere (or a harmless overflow)
        return out
    q, f, l, dt = _prepare(q, f, l, dt, params)
    lshape = np.shape(l)
    coef, L0, pshape = load_kernels().cached_coefficients(params)
    if q.ndim == 1 and f.ndim == 1 and not lshape and not pshape:
        out, kernel = np.empty(6), _kernels.paper_step_single_into
        if kernel(_plain(q), _plain(f), float(l), dt, coef[0], L0, out):
            _check_result(out, q, f, dt, params)  # NaN or inf somewhere (or a harmless overflow)
        _ONE_BOAT[:] = (
            params, coef[0], L0, params.l_min_m, params.l_max_m, kernel,
            paper_limit(params).dt_max_s,
        )  # fmt: skip
        return out
    shapes = {"q": q.shape[:-1], "f": f.shape[:-1], "l": lshape, "params": pshape}
    batch = _batch_shape(*shapes.values())
    if batch is None:
        _broadcast_error(shapes, q, f)
    n = math.prod(batch)
    out = np.empty((*batch, 6))
    if n == 0:
        _check_finite_inputs(q, f)
        return out
    coef, L0 = _coef(params, batch, n)
    bad = _kernels.paper_step_aos(
        _rows(q, batch, n), _rows(f, batch, n), _lanes(l, batch, n), dt, coef, L0, out.reshape(n, 6)
    )
    if bad:
        _check_result(out, q, f, dt, params)
    return out


def step_plant(
    q: Any,
    f: Any,
    l: Any,
    dt: float,
    params: TransBoatParams = PAPER_PARAMS,
    *,
    tau_ext: Any = None,
    current: Any = None,
    quad_drag: Any = None,
) -> np.ndarray:
    """:func:`step` with the opt-in terms of the richer plant, held constant over ``dt``.

    Args (beyond :func:`step`'s):
        tau_ext: body-frame generalised force ``(..., 3)`` [N, N, N m] added to ``E(L) f``
            (waves, contact, magnet).
        current: water velocity in the inertial frame ``(..., 2)`` [m/s].
        quad_drag: quadratic damping ``(..., 3)`` ``[X_uu, Y_vv, N_rr]`` [kg/m, kg/m, kg m^2], >= 0.

    With all three ``None`` this is exactly :func:`step`. Same semantics as
    :func:`transboat_gym.dynamics.fossen.step_reference`; the output's leading shape also
    broadcasts over the extras' leading shapes.
    """
    if tau_ext is None and current is None and quad_drag is None:
        return step(q, f, l, dt, params)
    q, f, l, dt = _prepare(q, f, l, dt, params)
    pshape = load_kernels().cached_coefficients(params)[2]
    shapes = {"q": q.shape[:-1], "f": f.shape[:-1], "l": np.shape(l), "params": pshape}
    if _batch_shape(*shapes.values()) is None:
        _broadcast_error(shapes, q, f)
    extra: dict[str, np.ndarray] = {}
    try:
        for (name, size, layout), value in zip(_EXTRAS, (tau_ext, current, quad_drag), strict=True):
            if value is None:
                continue
            arr = as_float_array(value, name)
            check_last_axis(arr, size, name, layout)
            check_finite(arr, name)
            extra[name] = arr
        if "quad_drag" in extra and (extra["quad_drag"] < 0).any():
            raise ValueError("quad_drag must be >= 0 (a drag, not a thrust)")
    except ValueError:
        _check_finite_inputs(q, f)
        raise
    shapes.update({name: arr.shape[:-1] for name, arr in extra.items()})
    batch = _batch_shape(*shapes.values())
    if batch is None:
        _broadcast_error(shapes, q, f)
    n = math.prod(batch)
    out = np.empty((*batch, 6))
    if n == 0:
        _check_finite_inputs(q, f)
        return out
    coef, L0 = _coef(params, batch, n)
    ext = [
        _rows(extra[name], batch, n) if name in extra else _ZERO[size] for name, size, _ in _EXTRAS
    ]
    q2, f2, l2 = _rows(q, batch, n), _rows(f, batch, n), _lanes(l, batch, n)
    if load_kernels().plant_step_aos(q2, f2, l2, dt, coef, L0, *ext, out.reshape(n, 6)):
        _check_result(out, q, f, dt, params)
    return out
