"""Gray-box identification of Section III-B: Eq. (17) per expansion, then Eq. (18) across them.

Stage 1, :func:`fit_expansion`: at one expansion ``l``, every log is re-simulated from its
initial state with its own thrust inputs (:func:`.models.simulate`: all logs, and for the
Jacobian all perturbed parameter sets, in one batched simulation), and

    argmin_lambda  sum_t eps(t)^T W eps(t),   eps = v_experiment - v_simulated,   lo <= lambda <= hi

is solved with the trust-region-reflective method (``scipy.optimize.least_squares``,
``method="trf"``) in log-parameter space. Stage 2, :func:`regress`: a polynomial in ``l`` per
parameter (Eq. 18), coefficients highest order first as in Table II. :func:`identify` runs
both; :func:`validate` scores identified parameter functions on (held-out) logs.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np
from scipy.optimize import least_squares

from ..dynamics.drag import QuadraticDrag
from ..dynamics.params import HYDRO_NAMES, PAPER_PARAMS, TransBoatParams
from ..dynamics.thrusters import DEFAULT_THRUST_TIME_CONSTANT_S
from .grid import (
    LogGrid,
    channel_weights,
    grid_errors,
    layout,
    named_logs,
    pooled_scores,
    run_scores,
)
from .logs import MIN_SAMPLES, validate_log
from .models import DRAG_NAMES, ModelStructure, free_names, parameter_names, simulate, twin_of

__all__ = ["MIN_SAMPLES", "fit_expansion", "identify", "regress", "regress_drag", "validate"]

_FD_STEP = 1e-6  # forward-difference step, in log-parameter space and in m/s, rad/s
_NU0_RANGE = 0.5  # how far a fitted initial velocity may move from the logged one
#: Default bounds of the drag terms [kg/m], [kg m^2] (no paper value to scale from).
_DRAG_BOUNDS = {"X_uu": (0.5, 2000.0), "N_rr": (0.02, 200.0)}
_DIVERGED = 1e3  # velocity error [m/s, rad/s] standing in for a diverged simulation
_FIT_KWARGS = (
    "weights",
    "bounds",
    "fixed",
    "fit_initial_velocity",
    "thrust_time_constant_s",
)


_named = named_logs


@dataclass(frozen=True)
class _Batch(LogGrid):
    """All logs of one expansion laid out for one batched simulation (:func:`.grid.layout`),
    with the square roots of the channel weights ``sqrt_w (3,)``."""

    sqrt_w: np.ndarray = field(default_factory=lambda: np.ones(3))


def _prepare(cols: list[dict[str, np.ndarray]], weights: Any, names: Any = None) -> _Batch:
    grid = layout(cols, [str(i) for i in range(len(cols))] if names is None else names)
    sqrt_w = channel_weights(grid.target, weights)
    return _Batch(**{f.name: getattr(grid, f.name) for f in fields(LogGrid)}, sqrt_w=sqrt_w)


def _errors(nu: np.ndarray, b: _Batch) -> np.ndarray:
    """Unweighted errors ``(P, rows, 3)`` of the simulated ``nu (n_steps + 1, P, n_logs, 3)``."""
    return grid_errors(nu, b)


def _default_bounds(l: float) -> dict[str, tuple[float, float]]:
    """A tenth to twenty times the paper's value at ``l`` (wide: Table II's values are tied to
    the authors' force map; the lab's logs put the masses near 5 times them), the drag terms
    in :data:`_DRAG_BOUNDS`."""
    h = PAPER_PARAMS.hydro(l)
    box = {n: (0.1 * float(getattr(h, n)), 20.0 * float(getattr(h, n))) for n in HYDRO_NAMES}
    return box | _DRAG_BOUNDS


def _run_residuals(names: list[str], err: np.ndarray, b: _Batch) -> dict[str, dict[str, float]]:
    """Per log: RMS error of u, v [m/s], r [rad/s] and of the planar speed [m/s]."""
    return run_scores(err, dataclasses.replace(b, names=tuple(names)))


def fit_expansion(
    logs: Mapping[Any, Mapping[str, Any]] | Sequence[Mapping[str, Any]],
    l: float,
    symmetric: bool = True,
    weights: Any = None,
    bounds: Mapping[str, tuple[float, float]] | None = None,
    *,
    model: str | ModelStructure = ModelStructure.PAPER,
    fixed: Mapping[str, float] | None = None,
    fit_initial_velocity: bool = True,
    thrust_time_constant_s: float = DEFAULT_THRUST_TIME_CONSTANT_S,
) -> dict[str, Any]:
    """Solve Eq. (17) at one expansion ``l`` [m] from the logs taken there.

    Args:
        logs: a mapping (name -> log) or a sequence of logs with the columns of
            :data:`transboat_gym.sysid.manoeuvres.COLUMNS`, all taken at ``l``.
        symmetric: impose ``m1 = m2`` and ``Xu = Yv`` (the paper's assumption).
        weights: the diagonal of ``W`` for ``[u, v, r]`` errors; by default each channel is
            weighted by one over its mean square velocity, so that the three count alike.
        bounds: ``{name: (lo, hi)}`` in SI units for any of the free parameters; unnamed ones
            default to 0.1-20 times Table II's value at ``l`` (drag: 0.5-2000 kg/m,
            0.02-200 kg m^2). The search starts at the geometric middle of the bounds.
        model: ``"paper"`` (linear damping) or ``"rich"`` (+ quadratic drag ``X_uu = Y_vv``,
            ``N_rr`` and the thrust lag); see :mod:`.models`.
        fixed: ``{name: value}`` parameters held at a value instead of fitted (with
            ``symmetric``, fixing ``m1`` or ``Xu`` fixes its twin too).
        fit_initial_velocity: also fit each log's initial ``[u, v, r]`` (within
            +-0.5 m/s or rad/s of the logged one, where the search starts). Velocities derived
            from noisy poses are least certain at a log's first row, and a simulation started
            from a wrong one biases the masses; poses and inputs are taken as logged.
        thrust_time_constant_s: the rich model's thrust lag [s] (held, not fitted).

    Returns:
        The parameters by name (``m1, m2, m3, Xu, Yv, Nr`` [kg, kg, kg m^2, kg/s, kg/s,
        kg m^2/s], plus ``X_uu, N_rr`` [kg/m, kg m^2] for ``rich``), ``"residual"`` (the
        minimised ``sum_t eps^T W eps``), ``"runs"`` (per log: RMS errors ``rms_u, rms_v,
        rms_r, rms_speed`` and ``rows``) and ``"nfev"``.

    Raises:
        ValueError: for a bad log (naming it, and the column and row), bad bounds or weights.
    """
    model = ModelStructure.parse(model)
    l = float(PAPER_PARAMS.check_expansion(l, "l"))
    named = _named(logs)
    if not named:
        raise ValueError("fit_expansion needs at least one log")
    cols = [validate_log(log, name, l) for name, log in named]
    batch = _prepare(cols, weights)
    names = parameter_names(model)
    full = np.array([1.0] * len(names))
    held = {} if fixed is None else dict(fixed)
    unknown = sorted(set(held) - set(free_names(model, symmetric)))
    if unknown:
        raise ValueError(
            f"cannot fix {', '.join(unknown)}; valid ones are: "
            f"{', '.join(free_names(model, symmetric))}"
        )
    for name, value in held.items():
        if not (math.isfinite(float(value)) and float(value) >= 0.0):
            raise ValueError(f"fixed {name} must be a finite value >= 0, got {value!r}")
    free = tuple(n for n in free_names(model, symmetric) if n not in held)
    box = _default_bounds(l)
    if bounds is not None:
        bad = sorted(set(bounds) - set(free))
        if bad:
            raise ValueError(
                f"bounds for {', '.join(bad)} are not free parameters here; "
                f"valid ones are: {', '.join(free)}"
            )
        for name, pair in bounds.items():
            lo_b, hi_b = (float(x) for x in pair)
            if not 0.0 < lo_b < hi_b < math.inf:
                raise ValueError(f"bounds for {name} must satisfy 0 < lo < hi, got {pair}")
            box[name] = (lo_b, hi_b)
    lo = np.log([box[n][0] for n in free])
    hi = np.log([box[n][1] for n in free])
    # each parameter's value: a free one's column of exp(z), or a held one
    source = [twin_of(n, symmetric) for n in names]
    for i, src in enumerate(source):
        if src in held:
            full[i] = float(held[src])
    column = np.array([free.index(s) if s in free else -1 for s in source])
    moving = column >= 0
    n_free, n_logs = len(free), len(cols)
    nu0 = batch.q0[:, 3:].ravel()
    if fit_initial_velocity:
        lo = np.concatenate([lo, nu0 - _NU0_RANGE])
        hi = np.concatenate([hi, nu0 + _NU0_RANGE])
    tau = float(thrust_time_constant_s)
    if not (math.isfinite(tau) and tau >= 0.0):
        raise ValueError(f"thrust_time_constant_s must be >= 0 s, got {tau}")

    def velocities(z: np.ndarray, starts: np.ndarray) -> np.ndarray:
        """``z (P, n_free)`` log-parameters, ``starts (P, n_logs, 3)`` -> ``(P, rows, 3)``."""
        values = np.broadcast_to(full, (len(z), len(names))).copy()
        values[:, moving] = np.exp(z[:, column[moving]])
        q0 = np.array(np.broadcast_to(batch.q0, (len(z), n_logs, 6)))
        q0[..., 3:] = starts
        try:
            q = simulate(values, model, q0, batch.f, l, batch.dt, tau)
        except ValueError:
            # The explicit integrator diverged for some trial parameters (a stiff drag on a
            # light hull): a huge, finite error, so that the trust region shrinks away from them.
            return np.full((len(z), len(batch.target), 3), _DIVERGED)
        return _errors(q[..., 3:], batch)

    def start_of(z: np.ndarray) -> np.ndarray:
        return (z[n_free:] if fit_initial_velocity else nu0).reshape(n_logs, 3)

    cache: dict[bytes, np.ndarray] = {}

    def fun(z: np.ndarray) -> np.ndarray:
        res = (velocities(z[None, :n_free], start_of(z)[None])[0] * batch.sqrt_w).ravel()
        cache.clear()
        cache[z.tobytes()] = res
        return res

    def jac(z: np.ndarray) -> np.ndarray:
        # One simulation: the base point, each log-parameter perturbed, and (for the initial
        # velocities) each velocity component perturbed in every log at once: a log's start
        # moves only its own rows, so 3 sets give all 3 n_logs columns.
        p0, s0 = z[:n_free], start_of(z)
        zs = [p0] + [p0 + _FD_STEP * e for e in np.eye(n_free)]
        ss = [s0] * (n_free + 1)
        if fit_initial_velocity:
            for c in range(3):
                s = s0.copy()
                s[:, c] += _FD_STEP
                zs.append(p0)
                ss.append(s)
        out = velocities(np.array(zs), np.array(ss)) * batch.sqrt_w
        base = cache.get(z.tobytes())
        base = out[0].ravel() if base is None else base
        diff = (out[1:].reshape(len(zs) - 1, -1) - base) / _FD_STEP
        jmat = np.zeros((base.size, len(z)))
        jmat[:, :n_free] = diff[:n_free].T
        if fit_initial_velocity:
            rows3 = diff[n_free:].reshape(3, -1, 3)  # (component, rows, channel)
            for i in range(n_logs):
                a, b = batch.bounds[i], batch.bounds[i + 1]
                for c in range(3):
                    jmat[3 * a : 3 * b, n_free + 3 * i + c] = rows3[c, a:b].ravel()
        return jmat

    z0 = 0.5 * (lo + hi)
    if fit_initial_velocity:
        z0[n_free:] = nu0
    if not len(z0):  # everything held: only score the logs
        x = z0
        residual = fun(z0)
        nfev = 1
    else:
        sol = least_squares(
            fun,
            z0,
            jac=jac,
            bounds=(lo, hi),
            method="trf",
            x_scale=1.0,
            xtol=1e-12,
            ftol=1e-12,
            gtol=1e-12,
            max_nfev=200,
        )
        x, residual, nfev = sol.x, sol.fun, sol.nfev
    values = full.copy()
    values[moving] = np.exp(x[column[moving]])
    out: dict[str, Any] = {n: float(v) for n, v in zip(names, values, strict=True)}
    out["residual"] = float(np.dot(residual, residual))
    err = velocities(x[None, :n_free], start_of(x)[None])[0]
    out["runs"] = _run_residuals([n for n, _ in named], err, batch)
    out["nfev"] = int(nfev)
    return out


def _poly(points: Mapping[float, Mapping[str, Any]], names: Sequence[str], order: int) -> dict:
    if isinstance(order, bool) or int(order) != order or order < 0:
        raise ValueError(f"order must be a non-negative integer, got {order!r}")
    ls = np.array(sorted(float(k) for k in points))
    if len(ls) < order + 1:
        raise ValueError(f"a degree-{order} regression needs {order + 1} expansions, got {len(ls)}")
    by_l = {float(k): v for k, v in points.items()}
    coef = {}
    for name in names:
        missing = [x for x in ls if name not in by_l[x]]
        if missing:
            raise ValueError(f"the values at l = {missing[0]} m lack {name}")
        y = np.array([float(by_l[x][name]) for x in ls])
        coef[name] = np.polyfit(ls, y, int(order))
    return coef


def regress(points: Mapping[float, Mapping[str, float]], order: int = 2) -> TransBoatParams:
    """Fit Eq. (18), a polynomial of degree ``order`` in ``l`` per parameter, by least squares.

    ``points`` maps each expansion [m] to its stage-1 values (extra keys such as ``residual``
    are ignored). Coefficients are highest order first, as in Table II.
    """
    return TransBoatParams(**_poly(points, HYDRO_NAMES, order))


def regress_drag(points: Mapping[float, Mapping[str, float]], order: int = 2) -> QuadraticDrag:
    """Eq. (18) for the rich model's ``X_uu``, ``N_rr`` (a :class:`QuadraticDrag`)."""
    return QuadraticDrag(**_poly(points, DRAG_NAMES, order))


def identify(
    logs_by_l: Mapping[float, Any],
    order: int = 2,
    symmetric: bool = True,
    *,
    model: str | ModelStructure = ModelStructure.PAPER,
    **fit_kwargs: Any,
) -> tuple[TransBoatParams, dict[str, Any]]:
    """Both stages: :func:`fit_expansion` at each expansion, then :func:`regress`.

    ``logs_by_l`` maps expansion [m] to that expansion's logs (as :func:`fit_expansion` takes
    them; :func:`transboat_gym.sysid.manoeuvres.generate_set` makes this shape). ``fit_kwargs``
    (``weights``, ``bounds``, ``fixed``, ``fit_initial_velocity``, ``thrust_time_constant_s``)
    go to every :func:`fit_expansion`; ``fixed`` may also map a name to a function of ``l``.

    Returns ``(params, report)``; ``report["points"]`` holds the stage-1 values per expansion,
    ``report["regression_error"]`` the largest relative gap, per parameter, between the
    regressed function and those values, ``report["drag"]`` the regressed
    :class:`QuadraticDrag` (``rich``; else ``None``) and ``report["thrust_time_constant_s"]``.
    """
    model = ModelStructure.parse(model)
    unknown = sorted(set(fit_kwargs) - set(_FIT_KWARGS))
    if unknown:
        raise ValueError(
            f"unknown argument(s) {', '.join(unknown)}; valid ones are: {', '.join(_FIT_KWARGS)}"
        )
    fixed = fit_kwargs.pop("fixed", None) or {}
    points = {}
    for l, logs in logs_by_l.items():
        held = {n: float(v(l)) if callable(v) else float(v) for n, v in fixed.items()}
        points[float(l)] = fit_expansion(
            logs, l, symmetric=symmetric, model=model, fixed=held, **fit_kwargs
        )
    params = regress(points, order)
    drag = None
    if model is ModelStructure.RICH:
        try:
            drag = regress_drag(points, order)
        except ValueError as e:
            raise ValueError(f"the regressed drag is not physical: {e}") from None
    ls = np.array(sorted(points))
    h = params.hydro(ls)
    gaps = {
        n: float(np.max(np.abs(getattr(h, n) / [points[x][n] for x in ls] - 1.0)))
        for n in HYDRO_NAMES
    }
    if drag is not None:
        d = drag.at(ls)
        for j, n in ((0, "X_uu"), (2, "N_rr")):
            gaps[n] = float(np.max(np.abs(d[:, j] / [points[x][n] for x in ls] - 1.0)))
    report = {
        "model": model.value,
        "points": points,
        "order": int(order),
        "symmetric": bool(symmetric),
        "regression_error": gaps,
        "drag": drag,
        "thrust_time_constant_s": float(
            fit_kwargs.get("thrust_time_constant_s", DEFAULT_THRUST_TIME_CONSTANT_S)
        )
        if model is ModelStructure.RICH
        else 0.0,
    }
    return params, report


def validate(
    logs_by_l: Mapping[float, Any],
    params: TransBoatParams,
    drag: QuadraticDrag | None = None,
    thrust_time_constant_s: float = DEFAULT_THRUST_TIME_CONSTANT_S,
) -> dict[str, Any]:
    """Score parameter functions on logs they were not fitted on (held-out validation).

    Each log is simulated from its logged initial state with its logged thrust: with the
    paper's structure when ``drag`` is ``None``, else the rich one (the drag and the thrust
    lag). Returns ``{"runs": {name: residuals}, "rms_speed", "rms_u", "rms_v", "rms_r"}``:
    per log as in :func:`fit_expansion`'s ``runs`` (names prefixed ``"<l>/"``), and over all
    rows of all logs.
    """
    model = ModelStructure.PAPER if drag is None else ModelStructure.RICH
    runs: dict[str, dict[str, float]] = {}
    errs = []
    for l, logs in logs_by_l.items():
        l = float(params.check_expansion(l, "l"))
        named = _named(logs)
        cols = [validate_log(log, name, l) for name, log in named]
        batch = _prepare(cols, [1.0, 1.0, 1.0])
        h = params.hydro(l)
        values = [float(getattr(h, n)) for n in HYDRO_NAMES]
        if drag is not None:
            d = drag.at(l)
            values += [float(d[0]), float(d[2])]
        nu = simulate(
            np.array([values]), model, batch.q0, batch.f, l, batch.dt, thrust_time_constant_s
        )[..., 3:]
        err = _errors(nu, batch)[0]
        errs.append(err)
        for name, r in _run_residuals([n for n, _ in named], err, batch).items():
            runs[f"{l:g}/{name}"] = r
    return {"runs": runs, **pooled_scores(errs)}
