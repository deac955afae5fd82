"""Solving the transcribed NMPC problem: CasADi's SQP with the ``qrqp`` QP solver, warm-started.

The default (:attr:`SolverKind.SQP_QRQP`) is ``casadi.nlpsol("sqpmethod")`` with the exact
Hessian and ``qpsol="qrqp"`` (CasADi's own sparse active-set QP solver), started from the
previous control step's solution shifted by one node, multipliers included. From that start the
SQP meets its tolerances after one QP: on each of the paper's trajectories, in both forms, 999
of 1000 closed-loop steps take one iteration (the cold first step three). At ``N = 20`` that is
~0.9 ms a step against ~3-5 ms for IPOPT, at the same optimum (a test holds the two equal;
``docs/design/baselines.md`` has the measurements).

Robustness: the SQP is capped at ``max_iter`` iterations (3) and each QP at 50 active-set
iterations, so a hard step fails fast; it is then retried with IPOPT from the same start
(``fallback``), and only if that fails too is the step reported as failed
(:attr:`Solution.success` False). The hard case met so far is degenerate: a state bound active
along the whole horizon (the reference beyond the pool's wall), where the paper's tiny input
weight ``H`` leaves the QPs nearly singular and the active set cycles; there a step costs ~40 ms
(the failed SQP and IPOPT's 15-20 iterations).

Also available: ``"sqp-osqp"`` (the same SQP with OSQP, an ADMM QP solver: 5x slower here, with
a long tail) and ``"ipopt"`` (interior point, warm-started).

One :class:`NMPCSolver` is built per transcription and reused for every call and every env: the
expansion ``l`` is a parameter of the problem, so every form shares it. :func:`get_solver`
caches them by (parameters, horizon, dt, weights, solver settings), so building a second
controller on the same boat costs nothing.
"""

from __future__ import annotations

import enum
import math
import time
import weakref
from dataclasses import dataclass
from typing import Any

import numpy as np

from transboat_gym.dynamics.params import TransBoatParams
from transboat_gym.validation import parse_enum

from .model import require_casadi
from .transcription import PAPER_WEIGHTS, Transcription, Weights, transcribe

__all__ = ["NMPCSolver", "Solution", "SolverKind", "get_solver"]


class SolverKind(str, enum.Enum):
    """The NLP solver setups on offer."""

    SQP_QRQP = "sqp-qrqp"
    SQP_OSQP = "sqp-osqp"
    IPOPT = "ipopt"


def parse_solver(value: Any, name: str = "solver") -> SolverKind:
    return parse_enum(SolverKind, value, name)


@dataclass(frozen=True)
class Solution:
    """One solve: the decision vector ``w``, constraint multipliers ``lam_g``, how it went.

    ``solver`` is the setup that produced ``w`` (the fallback's, if it ran); ``iterations`` the
    SQP or IPOPT iterations of that setup; ``time_s`` the wall time of the whole call [s],
    fallback included.
    """

    w: np.ndarray
    lam_g: np.ndarray
    success: bool
    status: str
    solver: SolverKind
    iterations: int
    time_s: float
    cost: float


_QP_MAX_ITER = 50


def _build(kind: SolverKind, tr: Transcription, max_iter: int, tol: float) -> Any:
    ca = require_casadi()
    quiet = {"print_time": False, "error_on_fail": False}
    if kind is SolverKind.IPOPT:
        opts = {
            **quiet,
            "ipopt.print_level": 0,
            "ipopt.sb": "yes",
            "ipopt.tol": tol,
            "ipopt.max_iter": max(int(max_iter), 100),
            "ipopt.warm_start_init_point": "yes",
            "ipopt.mu_init": 1e-4,  # a warm start sits near the optimum: start mu small
        }
        return ca.nlpsol("nmpc_ipopt", "ipopt", tr.nlp, opts)
    if kind is SolverKind.SQP_QRQP:
        qp_opts = {
            "print_iter": False,
            "print_header": False,
            "print_info": False,
            "error_on_fail": False,
            # a tracking QP from a warm start needs few active-set changes; one that needs more
            # than this is a hard (degenerate) case better left to the fallback at once
            "max_iter": _QP_MAX_ITER,
        }
        qpsol = "qrqp"
    else:
        qp_opts = {
            "osqp": {"verbose": False, "eps_abs": 1e-8, "eps_rel": 1e-8, "polish": True},
            "warm_start_primal": True,
            "warm_start_dual": True,
            "error_on_fail": False,
        }
        qpsol = "osqp"
    opts = {
        **quiet,
        "qpsol": qpsol,
        "qpsol_options": qp_opts,
        "max_iter": int(max_iter),
        "tol_pr": tol,
        "tol_du": tol,
        "print_header": False,
        "print_iteration": False,
        "print_status": False,
    }
    return ca.nlpsol(f"nmpc_{kind.value.replace('-', '_')}", "sqpmethod", tr.nlp, opts)


class NMPCSolver:
    """A built NLP solver for one :class:`~.transcription.Transcription`, with its fallback.

    Args:
        transcription: the problem.
        kind: the primary setup (:class:`SolverKind`).
        max_iter: iteration cap of the primary setup per call (SQP iterations; IPOPT gets at
            least 100).
        fallback: the setup retried when the primary fails (``None``: no retry).
        tol: primal and dual tolerance of the SQP (IPOPT's ``tol``).
    """

    def __init__(
        self,
        transcription: Transcription,
        kind: SolverKind | str = SolverKind.SQP_QRQP,
        max_iter: int = 3,
        fallback: SolverKind | str | None = SolverKind.IPOPT,
        tol: float = 1e-6,
    ) -> None:
        self.tr = transcription
        self.kind = parse_solver(kind)
        self.fallback = None if fallback is None else parse_solver(fallback, "fallback")
        if self.fallback is self.kind:
            self.fallback = None
        if isinstance(max_iter, bool) or int(max_iter) != max_iter or max_iter < 1:
            raise ValueError(f"max_iter must be a positive integer, got {max_iter!r}")
        tol = float(tol)
        if not (math.isfinite(tol) and tol > 0):
            raise ValueError(f"tol must be a positive number, got {tol!r}")
        self.max_iter = int(max_iter)
        self.tol = tol
        self._primary = _build(self.kind, transcription, self.max_iter, tol)
        self._fallback = None  # built on first need (IPOPT's setup costs ~50 ms)

    def _call(self, fn: Any, kind: SolverKind, args: dict[str, Any]) -> Solution:
        out = fn(**args)
        stats = fn.stats()
        w = np.asarray(out["x"], dtype=np.float64).ravel()
        lam = np.asarray(out["lam_g"], dtype=np.float64).ravel()
        cost = float(out["f"]) * self.tr.cost_scale
        ok = bool(stats.get("success", False)) and np.isfinite(w).all() and math.isfinite(cost)
        return Solution(
            w=w,
            lam_g=lam,
            success=ok,
            status=str(stats.get("return_status", "unknown")),
            solver=kind,
            iterations=int(stats.get("iter_count", -1)),
            time_s=0.0,
            cost=cost,
        )

    def solve(
        self,
        p: np.ndarray,
        lbw: np.ndarray,
        ubw: np.ndarray,
        w0: np.ndarray,
        lam_g0: np.ndarray | None = None,
    ) -> Solution:
        """Solve from the start ``w0`` (and multipliers ``lam_g0``) for parameters ``p`` and
        variable bounds ``lbw, ubw``; never raises on a failed solve (see ``success``)."""
        t0 = time.perf_counter()
        args: dict[str, Any] = {"x0": w0, "p": p, "lbx": lbw, "ubx": ubw, "lbg": 0.0, "ubg": 0.0}
        if lam_g0 is not None:
            args["lam_g0"] = lam_g0
        sol = self._call(self._primary, self.kind, args)
        if not sol.success and self.fallback is not None:
            if self._fallback is None:
                self._fallback = _build(self.fallback, self.tr, 200, min(self.tol, 1e-8))
            retry = self._call(self._fallback, self.fallback, args)
            if retry.success or not np.isfinite(sol.w).all():
                sol = retry
        return Solution(**{**sol.__dict__, "time_s": time.perf_counter() - t0})


_CACHE: weakref.WeakKeyDictionary[TransBoatParams, dict[tuple[Any, ...], NMPCSolver]] = (
    weakref.WeakKeyDictionary()
)


def get_solver(
    params: TransBoatParams,
    horizon: int = 20,
    dt: float = 0.1,
    weights: Weights = PAPER_WEIGHTS,
    kind: SolverKind | str = SolverKind.SQP_QRQP,
    max_iter: int = 3,
    fallback: SolverKind | str | None = SolverKind.IPOPT,
    tol: float = 1e-6,
) -> NMPCSolver:
    """The :class:`NMPCSolver` of these settings, built on first request and cached (per
    parameter object, dropped with it)."""
    kind = parse_solver(kind)
    fb = None if fallback is None else parse_solver(fallback, "fallback")
    if not isinstance(params, TransBoatParams):
        raise ValueError(f"params must be a TransBoatParams, got {type(params).__name__}")
    key = (horizon, dt, weights, kind, max_iter, fb, tol)
    per_params = _CACHE.setdefault(params, {})
    try:
        solver = per_params.get(key)
    except TypeError:  # an unhashable option: let the checks below name it
        solver, key = None, None
    if solver is None:
        solver = NMPCSolver(transcribe(params, horizon, dt, weights), kind, max_iter, fb, tol)
        if key is not None:
            per_params[key] = solver
    return solver
