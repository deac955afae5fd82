"""Whole-model identification: the hull at every expansion and one in-water thrust calibration.

The realistic plant's structure (:mod:`transboat_gym.dynamics.plant` with drag and thrusters
on) is identified as a whole on the lab's takes: per expansion ``l`` the masses ``m1 = m2``,
``m3``, the linear damping ``Xu = Yv``, ``Nr`` and the quadratic drag ``X_uu = Y_vv``,
``N_rr`` (six per expansion, Eq. 17 with a richer structure), and, shared by all expansions
(the thrusters do not change with the hull), a per-thruster, per-direction correction of the
dynamometer map in the water (:class:`~transboat_gym.dynamics.thrusters.ThrustCalibration`):
eight gains. All are fitted in one least-squares problem over every take; the hull values are
then regressed over ``l`` (Eq. 18).

Why jointly: a calibration fitted per expansion would trade against that expansion's damping;
one map for all six expansions is pinned by the commands' spread (6-19 N per thruster, both
directions) at each of them. Why anchored: Eqs. (8)-(16) with quadratic drag are homogeneous
of degree one in ``(M, D, D_q, f)``, so the force scale cannot be identified from motion alone;
the calibration is 1 at each thruster's plateau (the dynamometer is taken as right at full
thrust) and the masses it implies are checked against the boat's 42 kg (Table I).

The thrust lag does not enter these fits: every take's commands are constant and the thrusters
are running when the take starts, so a first-order lag started at the command has no effect
(its sensitivity is exactly zero). :func:`lag_profile` measures what the takes say about it
under the other hypothesis (thrusters switched on at the take's first frame).

The Jacobian is a forward difference in one batched simulation per expansion: the base point,
each hull parameter perturbed at every expansion at once (a parameter of ``l`` moves only the
takes at ``l``), and each calibration gain: ``1 + 6 + 8`` parameter sets.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.optimize import least_squares

from ..dynamics.drag import QuadraticDrag
from ..dynamics.params import HYDRO_NAMES, PAPER_PARAMS, TransBoatParams
from ..dynamics.thrusters import ThrustCalibration, ThrusterDynamics, ThrusterLimits
from .grid import (
    LogGrid,
    channel_weights,
    grid_errors,
    layout,
    named_logs,
    pooled_scores,
    run_scores,
)
from .logs import validate_log
from .models import simulate_lagged

__all__ = [
    "HULL_NAMES",
    "HULL_START",
    "WholeFit",
    "fit_whole",
    "lag_profile",
    "simulate_whole",
    "validate_whole",
]

#: The free hull parameters at each expansion (symmetric hull: ``m2 = m1``, ``Yv = Xu``,
#: ``Y_vv = X_uu``) [kg, kg m^2, kg/s, kg m^2/s, kg/m, kg m^2].
HULL_NAMES: tuple[str, ...] = ("m1", "m3", "Xu", "Nr", "X_uu", "N_rr")
#: The same without the symmetry of the masses and linear damping (``Y_vv = X_uu`` kept).
HULL_NAMES_ASYMMETRIC: tuple[str, ...] = ("m1", "m2", "m3", "Xu", "Yv", "Nr", "X_uu", "N_rr")
#: Where the search starts at every expansion (the order of magnitude of the earlier free fits).
HULL_START: dict[str, float] = {
    "m1": 60.0, "m2": 60.0, "m3": 12.0, "Xu": 15.0, "Yv": 15.0, "Nr": 3.0, "X_uu": 100.0,
    "N_rr": 5.0,
}  # fmt: skip
#: Search bounds of the hull parameters, SI units (wide; log space).
HULL_BOUNDS: dict[str, tuple[float, float]] = {
    "m1": (5.0, 1000.0), "m2": (5.0, 1000.0), "m3": (0.5, 200.0), "Xu": (0.01, 500.0),
    "Yv": (0.01, 500.0), "Nr": (1e-3, 100.0),
    "X_uu": (0.5, 2000.0), "N_rr": (0.02, 200.0),
}  # fmt: skip
#: Bounds of a calibration gain (``ThrustCalibration`` needs ``-1 < k < 1`` to stay monotone).
GAIN_BOUNDS: tuple[float, float] = (-0.9, 0.95)
_FD_STEP = 1e-6
_DIVERGED = 1e3


def _values(hull: Mapping[str, Any]) -> np.ndarray:
    """``(..., 8)`` ``[m1, m2, m3, Xu, Yv, Nr, X_uu, N_rr]`` from hull values (``m2``, ``Yv``
    default to their twins ``m1``, ``Xu``)."""
    get = {n: np.asarray(hull[n], dtype=np.float64) for n in hull}
    get.setdefault("m2", get["m1"])
    get.setdefault("Yv", get["Xu"])
    order = ("m1", "m2", "m3", "Xu", "Yv", "Nr", "X_uu", "N_rr")
    return np.stack(np.broadcast_arrays(*(get[n] for n in order)), axis=-1)


def simulate_whole(
    values: np.ndarray,
    gains: np.ndarray,
    q0: np.ndarray,
    f: np.ndarray,
    l: float,
    dt: float,
    thrust_time_constant_s: float = 0.0,
    switched_on: bool = False,
    limits: ThrusterLimits | None = None,
) -> np.ndarray:
    """States of ``P`` parameter sets on ``n_logs`` logs, the realistic plant's structure.

    Args:
        values: ``(P, 8)`` ``[m1, m2, m3, Xu, Yv, Nr, X_uu, N_rr]`` at ``l``, SI units.
        gains: ``(P, 4, 2)`` calibration gains (:class:`ThrustCalibration`'s ``gains``).
        q0: ``(n_logs, 6)`` or ``(P, n_logs, 6)`` initial states.
        f: ``(n_steps, n_logs, 4)`` logged (dynamometer) thrust [N], held over each step.
        l: expansion [m]; dt: step [s].
        thrust_time_constant_s: the lag [s] (0: none).
        switched_on: the thrusters start at zero force at the first row (else at the
            first row's command: running, as in the lab's takes).
        limits: the saturation (default: the propulsion table's plateaus).

    Returns:
        ``q (n_steps + 1, P, n_logs, 6)``.
    """
    p = values.shape[0]
    n_steps, n_logs = f.shape[:2]
    lim = ThrusterLimits.default() if limits is None else limits
    thrusters = ThrusterDynamics(  # the realistic plant's command -> in-water target
        limits=lim, calibration=ThrustCalibration(gains=gains.reshape(p, 1, 4, 2), limits=lim)
    )
    hydro = {n: values[:, i].reshape(p, 1, 1) for i, n in enumerate(HYDRO_NAMES)}
    params = TransBoatParams(**hydro)
    quad = np.stack([values[:, 6], values[:, 6], values[:, 7]], axis=-1).reshape(p, 1, 3)
    # (n_steps, P, n_logs, 4) in-water commands
    cmd = thrusters.target(np.broadcast_to(f[:, None], (n_steps, p, n_logs, 4)))
    thrust0 = np.zeros_like(cmd[0]) if switched_on else cmd[0]
    q = np.broadcast_to(q0, (p, n_logs, 6))
    return simulate_lagged(q, cmd, thrust0, l, dt, params, quad, thrust_time_constant_s)


@dataclass(frozen=True)
class _Expansion:
    l: float
    grid: LogGrid
    sqrt_w: np.ndarray  # (3,) square roots of the channel weights


def _layout(logs_by_l: Mapping[float, Any], weights: Any) -> list[_Expansion]:
    out = []
    for l, logs in sorted(logs_by_l.items()):
        l = float(PAPER_PARAMS.check_expansion(l, "l"))
        named = named_logs(logs)
        if not named:
            raise ValueError(f"no log at l = {l} m")
        cols = [validate_log(log, name, l) for name, log in named]
        grid = layout(cols, [n for n, _ in named])
        out.append(_Expansion(l, grid, channel_weights(grid.target, weights)))
    if not out:
        raise ValueError("fit_whole needs logs at one expansion at least")
    return out


@dataclass(frozen=True)
class WholeFit:
    """The result of :func:`fit_whole`.

    Attributes:
        points: ``{l: {name: value}}`` the hull values per expansion (``HULL_NAMES`` plus the
            twins ``m2``, ``Yv``), stage 1.
        params: Eq. (18) over ``points`` (a :class:`TransBoatParams`).
        drag: Eq. (18) of the quadratic drag (a :class:`QuadraticDrag`).
        calibration: the shared :class:`ThrustCalibration`.
        runs: per log ``"<l>/<name>"``: RMS errors as :func:`.fit.fit_expansion` gives them.
        residual: the minimised weighted sum of squares; nfev: solver evaluations.
        thrust_time_constant_s: the lag [s] (fitted with ``fit_lag``, else 0);
        switched_on: whether the takes were simulated with the thrusters starting at 0.
    """

    points: dict[float, dict[str, float]]
    params: TransBoatParams
    drag: QuadraticDrag
    calibration: ThrustCalibration
    runs: dict[str, dict[str, float]]
    residual: float
    nfev: int
    thrust_time_constant_s: float = 0.0
    switched_on: bool = False


def fit_whole(
    logs_by_l: Mapping[float, Any],
    order: int = 2,
    *,
    weights: Any = None,
    calibrate: bool = True,
    start: Mapping[float, Mapping[str, float]] | None = None,
    max_nfev: int = 60,
    symmetric: bool = True,
    gains_start: Any = None,
    fit_lag: bool = False,
    lag_start_s: float = 0.15,
    take_weight: str = "rows",
    progress: Callable[[str], None] | None = None,
) -> WholeFit:
    """Identify the hull at every expansion and one thrust calibration, jointly.

    Args:
        logs_by_l: expansion [m] -> that expansion's logs (mapping name -> log, or a sequence).
        order: degree of the Eq. (18) regression.
        weights: ``[W_u, W_v, W_r]``; default per expansion one over each channel's mean
            square velocity (as :func:`.fit.fit_expansion`).
        calibrate: fit the eight calibration gains (else they stay 0: the dynamometer map).
        start: per expansion, starting hull values (default :data:`HULL_START` everywhere).
        gains_start: ``(4, 2)`` starting calibration gains (default 0).
        fit_lag: also fit the thrust lag ``tau`` [s] (in 0.01-1 s, from ``lag_start_s``), with
            the thrusters switched on at each take's first frame (else: running, no lag).
        take_weight: ``"rows"`` (every sample counts alike: long takes weigh more) or
            ``"equal"`` (every take's samples are scaled so that each take counts alike).
        max_nfev: most solver iterations.
        progress: called with a line after each Jacobian (the cost so far).

    The thrust lag is held at 0 (it has no effect on takes with constant commands and
    running thrusters; see the module docstring).
    """
    exps = _layout(logs_by_l, weights)
    names = HULL_NAMES if symmetric else HULL_NAMES_ASYMMETRIC
    n_e, n_h = len(exps), len(names)
    n_g = 8 if calibrate else 0
    if take_weight not in ("rows", "equal"):
        raise ValueError(f"take_weight must be 'rows' or 'equal', got {take_weight!r}")
    row_w = []
    for e in exps:
        n_rows = np.diff(e.grid.bounds)
        per = np.ones(len(n_rows)) if take_weight == "rows" else np.sqrt(n_rows.mean() / n_rows)
        row_w.append(np.repeat(per, n_rows)[:, None])
    n_t = 1 if fit_lag else 0
    lo = np.concatenate(
        [np.log([HULL_BOUNDS[n][0] for n in names])] * n_e + [np.full(n_g, GAIN_BOUNDS[0])]
    )
    hi = np.concatenate(
        [np.log([HULL_BOUNDS[n][1] for n in names])] * n_e + [np.full(n_g, GAIN_BOUNDS[1])]
    )
    z0 = np.concatenate(
        [
            np.log([(start or {}).get(e.l, HULL_START).get(n, HULL_START[n]) for n in names])
            for e in exps
        ]
        + [np.zeros(n_g) if gains_start is None or not calibrate
           else np.asarray(gains_start, dtype=np.float64).ravel()]
        + [np.log([lag_start_s])] * n_t
    )  # fmt: skip
    lo = np.concatenate([lo, np.log([0.01])] * n_t or [lo])
    hi = np.concatenate([hi, np.log([1.0])] * n_t or [hi])
    z0 = np.clip(z0, lo + 1e-9, hi - 1e-9)

    def unpack(z: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
        hull = np.exp(z[: n_e * n_h].reshape(n_e, n_h))
        k = n_e * n_h
        gains = z[k : k + n_g].reshape(4, 2) if calibrate else np.zeros((4, 2))
        tau = float(np.exp(z[-1])) if fit_lag else 0.0
        return hull, gains, tau

    def residuals(sets: list[tuple[np.ndarray, np.ndarray, float]]) -> np.ndarray:
        """``(P, rows)`` weighted errors of parameter sets ``[(hull (n_e, 6), gains, tau)]``."""
        out = []
        by_tau: dict[float, list[int]] = {}
        for j, st in enumerate(sets):
            by_tau.setdefault(st[2], []).append(j)
        for i, e in enumerate(exps):
            err = np.empty((len(sets), len(e.grid.target), 3))
            for tau, js in by_tau.items():
                vals = _values({n: np.array([sets[j][0][i, c] for j in js]) for c, n in
                                enumerate(names)})  # fmt: skip
                gains = np.stack([sets[j][1] for j in js])
                try:
                    q = simulate_whole(vals, gains, e.grid.q0, e.grid.f, e.l, e.grid.dt,
                                       tau, switched_on=fit_lag)  # fmt: skip
                    err[js] = grid_errors(q[..., 3:], e.grid) * e.sqrt_w * row_w[i]
                except ValueError:
                    err[js] = _DIVERGED
            out.append(err.reshape(len(sets), -1))
        return np.concatenate(out, axis=1)

    cache: dict[bytes, np.ndarray] = {}
    calls = {"jac": 0}

    def fun(z: np.ndarray) -> np.ndarray:
        res = residuals([unpack(z)])[0]
        cache.clear()
        cache[z.tobytes()] = res
        return res

    def jac(z: np.ndarray) -> np.ndarray:
        hull, gains, tau = unpack(z)
        sets = [(hull, gains, tau)]
        for j in range(n_h):
            h = hull.copy()
            h[:, j] *= math.exp(_FD_STEP)
            sets.append((h, gains, tau))
        for j in range(n_g):
            g = gains.copy()
            g.flat[j] += _FD_STEP
            sets.append((hull, g, tau))
        if fit_lag:
            sets.append((hull, gains, tau * math.exp(_FD_STEP)))
        out = residuals(sets)
        base = cache.get(z.tobytes(), out[0])
        diff = (out[1:] - base) / _FD_STEP
        jm = np.zeros((base.size, len(z)))
        col0 = 0
        for i, e in enumerate(exps):
            rows = 3 * len(e.grid.target)
            for j in range(n_h):
                jm[col0 : col0 + rows, i * n_h + j] = diff[j, col0 : col0 + rows]
            col0 += rows
        for j in range(n_g + n_t):
            jm[:, n_e * n_h + j] = diff[n_h + j]
        calls["jac"] += 1
        if progress is not None:
            progress(f"iteration {calls['jac']}: cost {0.5 * float(base @ base):.6g}")
        return jm

    sol = least_squares(
        fun, z0, jac=jac, bounds=(lo, hi), method="trf", x_scale=1.0,
        xtol=1e-10, ftol=1e-10, gtol=1e-10, max_nfev=int(max_nfev),
    )  # fmt: skip
    hull, gains, tau = unpack(sol.x)
    points = {}
    for i, e in enumerate(exps):
        v = {n: float(hull[i, j]) for j, n in enumerate(names)}
        v.setdefault("m2", v["m1"])
        v.setdefault("Yv", v["Xu"])
        points[e.l] = v
    params, drag = _regress(points, order)
    cal = ThrustCalibration(gains=gains)
    runs: dict[str, dict[str, float]] = {}
    for e in exps:
        q = simulate_whole(_values(points[e.l])[None], gains[None], e.grid.q0, e.grid.f,
                           e.l, e.grid.dt, tau, switched_on=fit_lag)  # fmt: skip
        err = grid_errors(q[..., 3:], e.grid)[0]
        for name, r in run_scores(err, e.grid).items():
            runs[f"{e.l:g}/{name}"] = r
    return WholeFit(points, params, drag, cal, runs, float(sol.fun @ sol.fun), int(sol.nfev),
                    tau, bool(fit_lag))  # fmt: skip


def _regress(
    points: Mapping[float, Mapping[str, float]], order: int
) -> tuple[TransBoatParams, QuadraticDrag]:
    """Eq. (18) per parameter; a polynomial that would leave a parameter negative somewhere in
    the range (a drag term fitted near zero at some expansions) is refitted with a lower degree,
    down to a constant (the mean), so that every function stays physical."""
    ls = np.array(sorted(points))
    grid = np.linspace(PAPER_PARAMS.l_min_m, PAPER_PARAMS.l_max_m, 51)
    coef: dict[str, np.ndarray] = {}
    for name in (*HYDRO_NAMES, "X_uu", "N_rr"):
        y = np.array([points[x][name] for x in ls])
        for deg in range(min(order, len(ls) - 1), -1, -1):
            c = np.polyfit(ls, y, deg)
            if (np.polyval(c, grid) > 0.0).all():
                break
        coef[name] = np.concatenate([np.zeros(order - len(c) + 1), c])
    params = TransBoatParams(**{n: coef[n] for n in HYDRO_NAMES})
    return params, QuadraticDrag(X_uu=coef["X_uu"], N_rr=coef["N_rr"])


def validate_whole(
    logs_by_l: Mapping[float, Any],
    params: TransBoatParams,
    drag: QuadraticDrag,
    calibration: ThrustCalibration | None,
    thrust_time_constant_s: float = 0.0,
    return_states: bool = False,
    switched_on: bool = False,
) -> dict[str, Any]:
    """Open-loop scores on (held-out) logs, as :func:`.fit.validate` reports them.

    With ``return_states``, also ``"states"``: per log the simulated ``t, u, v, r`` at the
    log's own times (for overlays)."""
    gains = np.zeros((4, 2)) if calibration is None else np.asarray(calibration.gains)
    runs: dict[str, dict[str, float]] = {}
    states: dict[str, dict[str, np.ndarray]] = {}
    errs = []
    for e in _layout(logs_by_l, [1.0, 1.0, 1.0]):
        h, d = params.hydro(e.l), drag.at(e.l)
        vals = np.array([[float(getattr(h, n)) for n in HYDRO_NAMES] + [float(d[0]), float(d[2])]])
        q = simulate_whole(vals, gains.reshape(1, 4, 2), e.grid.q0, e.grid.f, e.l, e.grid.dt,
                           thrust_time_constant_s, switched_on=switched_on)  # fmt: skip
        err = grid_errors(q[..., 3:], e.grid)[0]
        errs.append(err)
        for name, r in run_scores(err, e.grid).items():
            runs[f"{e.l:g}/{name}"] = r
        if return_states:
            for i, name in enumerate(e.grid.names):
                a, b = e.grid.bounds[i], e.grid.bounds[i + 1]
                sim = np.concatenate([e.grid.q0[i : i + 1, 3:], (e.grid.target - err)[a:b]])
                t = np.concatenate([[0.0], (e.grid.idx[i] + e.grid.frac[i]) * e.grid.dt])
                states[f"{e.l:g}/{name}"] = {"t": t, "u": sim[:, 0], "v": sim[:, 1],
                                             "r": sim[:, 2]}  # fmt: skip
    out: dict[str, Any] = {"runs": runs, **pooled_scores(errs)}
    if return_states:
        out["states"] = states
    return out


def lag_profile(
    logs_by_l: Mapping[float, Any],
    fit: WholeFit,
    taus: Sequence[float] = (0.0, 0.05, 0.1, 0.15, 0.25, 0.4, 0.6),
    window_s: float = 3.0,
) -> dict[str, Any]:
    """What the takes say about the thrust lag: the weighted cost of the first ``window_s``
    of every take, the identified hull and calibration held, for each ``tau`` [s], with the
    thrusters switched on at the take's first frame (``"switched_on"``) and running
    (``"running"``; constant, so the lag is invisible). Returns the costs per ``tau``.
    """
    out: dict[str, Any] = {"taus": [float(t) for t in taus], "switched_on": [], "running": []}
    gains = np.asarray(fit.calibration.gains).reshape(1, 4, 2)
    for mode in ("switched_on", "running"):
        for tau in taus:
            cost = 0.0
            for e in _layout(logs_by_l, None):
                vals = _values(fit.points[e.l])[None]
                q = simulate_whole(vals, gains, e.grid.q0, e.grid.f, e.l, e.grid.dt,
                                   float(tau), switched_on=mode == "switched_on")  # fmt: skip
                err = grid_errors(q[..., 3:], e.grid)[0] * e.sqrt_w
                keep = np.concatenate([np.asarray(k) * e.grid.dt < window_s for k in e.grid.idx])
                cost += float(np.sum(err[keep] ** 2))
            out[mode].append(cost)
    return out
