"""Fitting the residual on training logs only: n-step targets, Adam, open-loop early stopping.

Targets (:func:`residual_targets`). From every row ``k`` of a log the base runs ``horizon``
steps (10 by default, 1 s at the lab's 10 Hz) from the *logged* state ``q_k`` with the thrust
it would apply (the lag run along the log's own commands; the steps are the log's own, 11/12,
1 or 13/12 of 0.1 s where the 120 Hz frames were decimated; a horizon over a gap of more than
1.5 median steps is skipped), and the target ``y_k`` is the constant acceleration that, added
over those steps, lands the base on the logged ``nu_{k+horizon}`` (to first order, through the
rollout's sensitivity to it):

    S_k y_k = nu_{k+horizon, logged} - nu_{k+horizon, base}      [m/s^2, m/s^2, rad/s^2]

the acceleration the base misses, as :func:`.model.simulate_residual` adds it. Inputs are
``[nu_k, f_mean_k, l]``. One step (``horizon=1``) is teacher forcing; ten average the
finite-difference noise of the logged velocities away and include the damping's answer to
the correction (chosen by 5-fold cross-validation on the lab's training takes, docs).

Screen. A log whose mean body velocity points more than 90 deg away from its mean thrust
(:func:`heading_mismatch_deg`) has a wrong recorded heading and would teach the residual that
the boat goes backwards under forward thrust; it is left out (and named in the report).

Training. At each expansion every ``validation_every``-th log by name is set aside as a
validation log: both parts are *training* logs, a caller's held-out logs never enter. The
network is fitted to the other logs' targets by minibatch Adam on the mean squared error
(each channel divided by its target's standard deviation) plus ``weight_decay`` times the
squared weights; every ``eval_every`` steps it is scored open loop on the validation logs
(:func:`.model.validate_residual`: ``(rms_speed / base's + rms_r / base's) / 2``), and the best
one wins, the zero residual (the base alone, score 1) included, so the fit falls back to
"no residual" where none helps on the validation logs (measured: on Table II's masses it does).
The output bound ``a_max`` is twice the 99th percentile of ``|y|`` per channel. Everything is
numpy, float64, seeded (initial weights, minibatch order): the same inputs give the same bits.
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from ...dynamics.api import step_plant
from ...validation import check_number, check_positive_int
from ..grid import named_logs
from ..logs import validate_log
from .model import N_INPUTS, PhysicsBase, Residual, validate_residual

__all__ = ["fit_residual", "fit_residual_report", "heading_mismatch_deg", "residual_targets"]

_Q = ("x", "y", "psi", "u", "v", "r")
_BOUND_QUANTILE = 0.99  # a_max = _BOUND_FACTOR x this quantile of |y| on the fitting rows
_BOUND_FACTOR = 2.0
_PROBE = 1e-3  # [m/s^2, rad/s^2]: the constant residual the sensitivity is probed with
_MIN_SPEED, _MIN_PUSH = 0.08, 0.5  # [m/s], [N]: below these a take's direction is moot
_MAX_ANGLE_DEG = 90.0
_MAX_STEP = 1.5  # a row pair further apart than this many median steps (a gap) is no target


def residual_targets(
    log: Mapping[str, Any],
    base: PhysicsBase,
    l: float,
    name: str = "log",
    horizon: int = 1,
) -> tuple[np.ndarray, np.ndarray]:
    """``(x (n, 8), y (n, 3))``: the residual's inputs and targets along one log (see the
    module docstring), SI units; one per row ``k`` that starts ``horizon`` steps of at most
    1.5 median steps each.

    The base runs ``horizon`` steps from the logged ``q_k`` (the logged thrust through its lag)
    with a constant residual ``g`` added, and ``y_k`` is the ``g`` that lands on the logged
    ``nu_{k+horizon}``, to first order: ``S y = nu_log - nu_base``, ``S`` the sensitivity of
    the final velocity to ``g`` (finite differences, three extra rollouts in the same batch).
    ``horizon = 1`` is the one-step target, ``S ~ h I``; longer horizons average the
    differentiation noise away and include the damping's response to ``g``.
    """
    horizon = check_positive_int(horizon, "horizon")
    cols = validate_log(log, name, l)
    steps = np.diff(cols["t"])
    dt = float(np.median(steps))
    f = base.in_water(np.stack([cols[f"f{j}"] for j in range(1, 5)], axis=-1))
    f_mean = np.empty((len(steps), 4))
    thrust = np.zeros_like(f[0]) if base.switched_on else f[0].copy()
    for k, h in enumerate(steps):
        decay, mean_factor = base.lag_constants(float(h))
        err = thrust - f[k]
        f_mean[k] = f[k] + err * mean_factor
        thrust = f[k] + err * decay
    q = np.stack([cols[c] for c in _Q], axis=-1)
    ok = np.convolve((steps <= _MAX_STEP * dt).astype(float), np.ones(horizon), "valid")
    start = np.flatnonzero(ok > horizon - 0.5)  # every step of the horizon a regular one
    params, quad, masses = base.at(l)
    hs = np.round(steps, 9)  # decimated frames: a few distinct steps (11/12, 1, 13/12 dt)
    # rollout 0: the base; 1-3: plus _PROBE m/s^2 (rad/s^2) on u, v, r
    tau = np.zeros((4, len(start), 3))
    for j in range(3):
        tau[j + 1, :, j] = _PROBE * masses[j]
    qs = np.broadcast_to(q[start], (4, len(start), 6)).copy()
    for j in range(horizon):
        rows = start + j
        for hv in np.unique(hs[rows]):
            sel = hs[rows] == hv
            qs[:, sel] = step_plant(
                qs[:, sel],
                f_mean[rows[sel]],
                l,
                float(hv),
                params,
                quad_drag=quad,
                tau_ext=tau[:, sel],
            )
    sens = (qs[1:, :, 3:] - qs[:1, :, 3:]).transpose(1, 2, 0) / _PROBE  # (n, final, probe)
    miss = q[start + horizon, 3:] - qs[0, :, 3:]
    y = np.linalg.solve(sens, miss[..., None])[..., 0]
    x = np.concatenate([q[start, 3:], f_mean[start], np.full((len(start), 1), float(l))], -1)
    return x, y


def heading_mismatch_deg(log: Mapping[str, Any], name: str = "log") -> float | None:
    """The angle [deg] between a log's mean body velocity and its mean thrust direction over
    its second half, or ``None`` where either is too small to say (below 0.08 m/s or 0.5 N:
    spins, idling). A boat under way goes roughly where it pushes (a circle's drift angle is
    tens of degrees); more than 90 deg means the recorded heading is off for the whole take
    (a rigid body defined turned in Motive; :func:`..motive.unflip_heading` only removes jumps
    within a take). Two of the lab's 150 takes show it (``docs/design/residual.md``)."""
    cols = validate_log(log, name)
    half = slice(len(cols["t"]) // 2, None)
    u, v = float(np.mean(cols["u"][half])), float(np.mean(cols["v"][half]))
    fx = float(np.mean(cols["f2"][half] + cols["f4"][half]))
    fy = float(np.mean(cols["f1"][half] + cols["f3"][half]))
    if math.hypot(u, v) < _MIN_SPEED or math.hypot(fx, fy) < _MIN_PUSH:
        return None
    ang = math.degrees(math.atan2(v, u) - math.atan2(fy, fx))
    return abs((ang + 180.0) % 360.0 - 180.0)


def _split(
    logs_by_l: Mapping[float, Any], every: int
) -> tuple[dict[float, dict[str, Any]], dict[float, dict[str, Any]]]:
    """``(fit, validation)``: at each expansion, the ``every``-th log by name (the 5th, 10th,
    ... for 5; the lab's names sort by motion and direction, so this spreads over both) is a
    validation log; ``every = 0``: none."""
    fit: dict[float, dict[str, Any]] = {}
    val: dict[float, dict[str, Any]] = {}
    for l, logs in sorted(logs_by_l.items()):
        for i, (name, log) in enumerate(sorted(named_logs(logs), key=lambda kv: kv[0])):
            is_val = every > 0 and i % every == every - 1
            (val if is_val else fit).setdefault(float(l), {})[name] = log
    return fit, val


def _init(sizes: tuple[int, ...], rng: np.random.Generator) -> list[np.ndarray]:
    """Glorot-uniform weights (the last layer a tenth of that), zero biases, interleaved."""
    out = []
    for i, (a, b) in enumerate(itertools.pairwise(sizes)):
        lim = math.sqrt(6.0 / (a + b)) * (0.1 if i == len(sizes) - 2 else 1.0)
        out += [rng.uniform(-lim, lim, (a, b)), np.zeros(b)]
    return out


def _mm(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    # einsum, not BLAS: for these small products a threaded BLAS on a shared machine spends
    # 10-500x longer spinning than computing (measured: 8 ms vs 0.7 ms for 1024 x 32 x 32)
    return np.einsum("ni,ij->nj", a, b)


def _loss_and_grad(
    theta: list[np.ndarray],
    xn: np.ndarray,
    y: np.ndarray,
    bound: np.ndarray,
    sigma: np.ndarray,
    weight_decay: float,
) -> tuple[float, list[np.ndarray]]:
    """Mean of ``sum_c ((g_c - y_c) / sigma_c)^2`` plus ``weight_decay * sum W^2``, and its
    gradient (backpropagation through the tanh layers and the bounded output)."""
    ws, bs = theta[0::2], theta[1::2]
    acts = [xn]
    for w, b in zip(ws[:-1], bs[:-1], strict=True):
        acts.append(np.tanh(_mm(acts[-1], w) + b))
    s = np.tanh(_mm(acts[-1], ws[-1]) + bs[-1])
    r = (bound * s - y) / sigma
    n = len(y)
    loss = float(np.sum(r * r) / n + weight_decay * sum(np.sum(w * w) for w in ws))
    delta = (2.0 / n) * r * bound / sigma * (1.0 - s * s)
    grads: list[np.ndarray] = []
    for i in range(len(ws) - 1, -1, -1):
        gw = np.einsum("ni,nj->ij", acts[i], delta) + 2.0 * weight_decay * ws[i]
        grads = [gw, delta.sum(axis=0), *grads]
        if i:
            delta = np.einsum("nj,ij->ni", delta, ws[i]) * (1.0 - acts[i] * acts[i])
    return loss, grads


def fit_residual_report(
    train_logs_by_l: Mapping[float, Any],
    base: PhysicsBase,
    seed: int = 0,
    *,
    hidden: tuple[int, ...] = (32, 32),
    steps: int = 1500,
    batch_size: int = 1024,
    horizon: int = 10,
    screen: bool = True,
    learning_rate: float = 3e-3,
    weight_decay: float = 1e-2,
    validation_every: int = 5,
    eval_every: int = 100,
    log: Callable[[str], None] | None = None,
) -> tuple[Residual, dict[str, Any]]:
    """:func:`fit_residual` and its report.

    Options: ``hidden`` layer widths; ``steps`` Adam steps on minibatches of ``batch_size``
    rows (a seeded shuffle per pass); ``horizon`` of the targets (:func:`residual_targets`);
    ``screen``: leave out logs whose heading disagrees with their thrust by more than 90 deg
    (:func:`heading_mismatch_deg`); ``learning_rate``, ``weight_decay``;
    ``validation_every``: every so many training logs of each expansion (by name) are kept
    out of the targets and scored open loop every ``eval_every`` steps; the best is returned
    (the zero residual competes), or the last without validation logs.

    The report: ``rows`` (targets fitted), ``fit_logs``, ``excluded_logs`` (name -> angle
    [deg]), ``validation_logs`` (names
    ``"<l>/<name>"``), ``best_step`` (0: the zero residual won), ``history`` (``(step, loss,
    validation score)``), ``base_validation`` and ``validation`` (open-loop scores of the base
    and of the chosen residual on the validation logs), ``seconds``.
    """
    t0 = time.perf_counter()
    say = log or (lambda s: None)
    seed = check_number(seed, "seed", 0, 2**63 - 1, integer=True)
    steps = check_positive_int(steps, "steps")
    batch_size = check_positive_int(batch_size, "batch_size")
    eval_every = check_positive_int(eval_every, "eval_every")
    lr = check_number(learning_rate, "learning_rate", 0.0, 1.0, lo_open=True)
    wd = check_number(weight_decay, "weight_decay", 0.0, 1.0)
    every = check_number(validation_every, "validation_every", 0, 10**6, integer=True)
    sizes = (N_INPUTS, *(check_positive_int(h, "hidden width") for h in hidden), 3)
    rng = np.random.default_rng(seed)
    excluded: dict[str, float] = {}
    kept: dict[float, dict[str, Any]] = {}
    for l, logs in train_logs_by_l.items():
        for name, lg in named_logs(logs):
            ang = heading_mismatch_deg(lg, name) if screen else None
            if ang is not None and ang > _MAX_ANGLE_DEG:
                excluded[f"{float(l):g}/{name}"] = ang
            else:
                kept.setdefault(float(l), {})[name] = lg
    fit_logs, val_logs = _split(kept, every)
    pairs = [
        residual_targets(lg, base, l, name, horizon)
        for l, logs in fit_logs.items()
        for name, lg in logs.items()
    ]
    if not pairs:
        raise ValueError("fit_residual needs at least one training log")
    x = np.concatenate([p[0] for p in pairs])
    y = np.concatenate([p[1] for p in pairs])
    mean, std = x.mean(axis=0), x.std(axis=0)
    std = np.where(std > 1e-9, std, 1.0)  # a constant input (one expansion) stays at 0
    sigma = np.maximum(y.std(axis=0), 1e-9)
    bound = np.maximum(_BOUND_FACTOR * np.quantile(np.abs(y), _BOUND_QUANTILE, axis=0), 1e-6)

    def residual_of(theta: list[np.ndarray]) -> Residual:
        return Residual(mean, std, bound, tuple(theta[0::2]), tuple(theta[1::2]))

    ref = validate_residual(val_logs, base, None) if val_logs else {}

    def score(res: Residual) -> tuple[float, dict[str, Any]]:
        v = validate_residual(val_logs, base, res)
        # relative to the base's errors (a base without error: any residual scores above 1)
        sp = v["rms_speed"] / max(ref["rms_speed"], 1e-12)
        return 0.5 * (sp + v["rms_r"] / max(ref["rms_r"], 1e-12)), v

    zero = Residual.zero(tuple(sizes[1:-1]), mean, std, bound)
    # without validation logs the last step wins; with them the best score (the base's is 1)
    best: tuple[float, int, Residual, dict[str, Any]] = (1.0, 0, zero, ref)
    theta = _init(sizes, rng)
    m = [np.zeros_like(p) for p in theta]
    v2 = [np.zeros_like(p) for p in theta]
    b1, b2, eps = 0.9, 0.999, 1e-8
    history = []
    xn = (x - mean) / std
    order = np.empty(0, dtype=np.int64)
    for step in range(1, steps + 1):
        if len(order) < batch_size:
            order = np.concatenate([order, rng.permutation(len(y))])
        idx, order = order[:batch_size], order[batch_size:]
        loss, grads = _loss_and_grad(theta, xn[idx], y[idx], bound, sigma, wd)
        for i, g in enumerate(grads):
            m[i] = b1 * m[i] + (1 - b1) * g
            v2[i] = b2 * v2[i] + (1 - b2) * g * g
            upd = lr * (m[i] / (1 - b1**step)) / (np.sqrt(v2[i] / (1 - b2**step)) + eps)
            theta[i] = theta[i] - upd
        if step % eval_every and step != steps:
            continue
        res = residual_of(theta)
        s, v = score(res) if val_logs else (math.nan, {})
        if not val_logs or s < best[0]:
            best = (s, step, res, v)
        history.append((step, loss, s))
        say(f"step {step}: minibatch loss {loss:.4f}, validation score {s:.4f}")
    report = {
        "rows": len(y),
        "fit_logs": [f"{l:g}/{n}" for l, logs in fit_logs.items() for n in logs],
        "excluded_logs": excluded,
        "validation_logs": [f"{l:g}/{n}" for l, logs in val_logs.items() for n in logs],
        "best_step": best[1],
        "history": history,
        "base_validation": {k: w for k, w in ref.items() if k != "runs"},
        "validation": {k: w for k, w in best[3].items() if k != "runs"},
        "seconds": time.perf_counter() - t0,
    }
    return best[2], report


def fit_residual(
    train_logs_by_l: Mapping[float, Any], base: PhysicsBase, seed: int = 0, **options: Any
) -> Residual:
    """A :class:`Residual` fitted on ``train_logs_by_l`` (``{l: {name: log}}``, training logs
    only) on top of ``base``; ``options`` as :func:`fit_residual_report`'s. Deterministic in
    ``seed``."""
    return fit_residual_report(train_logs_by_l, base, seed, **options)[0]
