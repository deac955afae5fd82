"""The NMPC's optimal control problem (Section III-C) transcribed by multiple shooting with RK4.

Over ``N`` steps of ``dt`` the problem is

    min   sum_{k=0}^{N-1} [eps_q(k)^T Q eps_q(k) + eps_u(k)^T H eps_u(k)] + eps_q(N)^T Q_N eps_q(N)
    s.t.  q(0) = q_0,   q(k+1) = RK4(q(k), u(k), l, dt),
          q_min <= q(k) <= q_max  (k >= 1),   u_min <= u(k) <= u_max,

with ``eps_q(k) = q(k) - q_ref(k)`` (the reference state at time ``t + k dt``, time-varying) and
``eps_u(k) = u(k) - u(k-1)``, where ``u(-1)`` is the input applied at the previous control step
(so the first move is penalised too). ``u`` are the four thruster forces [N]; the bounds are the
thrusters' measured plateaus; the state bounds keep the hull inside the pool. The paper's
weights are the defaults (:data:`PAPER_WEIGHTS`; an optional ``u(k)^T R u(k)``, zero there, is
the one addition, see :class:`Weights`). Stage ``k = 0`` is a constant in the state
term (``q(0)`` is fixed) and is kept for the paper's sum to read as written.

Decision vector ``w``, interleaved for a banded KKT matrix and in the stage order that
structure-exploiting QP solvers (HPIPM) expect:
``[q(0), u(0), q(1), u(1), ..., q(N-1), u(N-1), q(N)]`` (``10 N + 6`` entries). ``q(0)`` is a
variable fixed to the measurement by equal bounds ("lifted" initial value), so a warm start from
the previous solution stays meaningful when the measurement moves. Constraints: the ``N``
shooting gaps ``RK4(q(k), u(k)) - q(k+1) = 0``, 6 each. Parameter vector
``p = [q_ref(0..N) (6 (N + 1)), u(-1) (4), l (1)]``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from transboat_gym.dynamics.params import TransBoatParams
from transboat_gym.validation import check_dt

from .model import require_casadi, rk4_step

__all__ = ["NU", "NX", "PAPER_WEIGHTS", "Transcription", "Weights", "transcribe"]

NX, NU = 6, 4


@dataclass(frozen=True)
class Weights:
    """Diagonals of the cost's weighting matrices (Section III-C).

    ``Q (6,)`` on ``[x, y, psi, u, v, r]`` errors [1/m^2, 1/m^2, 1/rad^2, s^2/m^2, s^2/m^2,
    s^2/rad^2], ``H (4,)`` on thruster force changes [1/N^2], ``Q_N (6,)`` terminal.

    ``R (4,)`` [1/N^2] adds ``u(k)^T R u(k)`` to each stage; it is not in the paper and is zero
    by default. Without it the cost does not see the thrust along the null space of ``E(L)``
    (``f ~ (1, -1, -1, 1)``, four thrusters pushing against each other, no net force): whatever
    of it the first, saturated moves leave is then held by ``H`` for the rest of the run, which
    inflates the control effort (``docs/design/baselines.md``). A small ``R`` removes it.
    """

    Q: tuple[float, ...] = (8000.0, 8000.0, 4000.0, 0.01, 0.01, 0.01)
    H: tuple[float, ...] = (0.01, 0.01, 0.01, 0.01)
    Q_N: tuple[float, ...] = (8000.0, 8000.0, 4000.0, 0.01, 0.01, 0.01)
    R: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        for name, size in (("Q", NX), ("H", NU), ("Q_N", NX), ("R", NU)):
            arr = np.asarray(getattr(self, name), dtype=np.float64)
            if arr.shape != (size,) or not np.isfinite(arr).all() or (arr < 0).any():
                raise ValueError(
                    f"weights.{name} must be {size} finite, non-negative numbers (a diagonal), "
                    f"got {getattr(self, name)!r}"
                )
            object.__setattr__(self, name, tuple(float(x) for x in arr))
        if min(self.H) <= 0:
            raise ValueError(f"weights.H must be positive definite (all > 0), got {self.H}")


#: ``Q = Q_N = diag(8000, 8000, 4000, 0.01, 0.01, 0.01)``, ``H = diag(0.01, 0.01, 0.01, 0.01)``.
PAPER_WEIGHTS = Weights()


@dataclass(frozen=True, eq=False)
class Transcription:
    """The NLP ``min_w f(w, p) s.t. g(w, p) = 0, lbw <= w <= ubw`` and its layout.

    ``nlp`` is the ``{"x", "p", "f", "g"}`` dict ``casadi.nlpsol`` takes, with
    ``f = J / cost_scale`` (``cost_scale`` the largest weight, so the solvers' absolute
    tolerances act on a cost of order one). ``xi (N+1, 6)`` and ``ui (N, 4)`` index the states
    and inputs in ``w``. All equality constraints (``ng`` of them) have zero bounds.
    """

    horizon: int
    dt: float
    weights: Weights
    cost_scale: float
    nlp: dict[str, Any] = field(repr=False)
    xi: np.ndarray = field(repr=False)
    ui: np.ndarray = field(repr=False)

    @property
    def nw(self) -> int:
        return (NX + NU) * self.horizon + NX

    @property
    def ng(self) -> int:
        return NX * self.horizon

    @property
    def np_(self) -> int:
        return NX * (self.horizon + 1) + NU + 1

    # ------------------------------------------------------------------ packing
    def parameters(self, ref: np.ndarray, u_prev: np.ndarray, l: float) -> np.ndarray:
        """``p`` from ``ref (N+1, 6)``, ``u_prev (4,)`` [N] and ``l`` [m]."""
        return np.concatenate([np.ravel(ref), u_prev, [l]])

    def bounds(
        self,
        q0: np.ndarray,
        q_lo: np.ndarray,
        q_hi: np.ndarray,
        u_lo: np.ndarray,
        u_hi: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray]:
        """``(lbw, ubw)``: ``q(0)`` fixed to the measurement ``q0 (6,)``, state bounds on
        ``q(1..N)``, input bounds on every ``u(k)``."""
        lbw = np.full(self.nw, -np.inf)
        ubw = np.full(self.nw, np.inf)
        lbw[self.xi[0]] = q0
        ubw[self.xi[0]] = q0
        lbw[self.xi[1:]] = q_lo
        ubw[self.xi[1:]] = q_hi
        lbw[self.ui] = u_lo
        ubw[self.ui] = u_hi
        return lbw, ubw

    def unpack(self, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(q (N+1, 6), u (N, 4))`` from a decision vector."""
        w = np.asarray(w, dtype=np.float64).ravel()
        return w[self.xi], w[self.ui]

    def pack(self, q: np.ndarray, u: np.ndarray) -> np.ndarray:
        """The decision vector of a state trajectory ``(N+1, 6)`` and inputs ``(N, 4)``."""
        w = np.empty(self.nw)
        w[self.xi] = q
        w[self.ui] = u
        return w

    def shift(self, w: np.ndarray, steps: int = 1) -> np.ndarray:
        """The warm start for the next control step: the plan advanced by ``steps`` nodes, the
        last node and input repeated."""
        q, u = self.unpack(w)
        k = min(max(int(steps), 0), self.horizon)
        q = np.concatenate([q[k:], np.repeat(q[-1:], k, axis=0)])
        u = np.concatenate([u[k:], np.repeat(u[-1:], k, axis=0)])
        return self.pack(q, u)

    def shift_duals(self, lam: np.ndarray, steps: int = 1) -> np.ndarray:
        """Constraint multipliers shifted like :meth:`shift` (one block of 6 per interval)."""
        lam = np.asarray(lam, dtype=np.float64).reshape(self.horizon, NX)
        k = min(max(int(steps), 0), self.horizon)
        return np.concatenate([lam[k:], np.repeat(lam[-1:], k, axis=0)]).ravel()


def transcribe(
    params: TransBoatParams,
    horizon: int = 20,
    dt: float = 0.1,
    weights: Weights = PAPER_WEIGHTS,
) -> Transcription:
    """Build the multiple-shooting NLP of the module docstring for one boat's ``params``.

    Args:
        params: the prediction model's parameter functions (one boat, Table II by default).
        horizon: ``N``, the number of shooting intervals (>= 1).
        dt: the shooting interval [s] (one RK4 step each).
        weights: the cost's diagonals.
    """
    ca = require_casadi()
    if isinstance(horizon, bool) or int(horizon) != horizon or horizon < 1:
        raise ValueError(f"horizon must be a positive integer, got {horizon!r}")
    horizon = int(horizon)
    dt = check_dt(dt)
    if not isinstance(weights, Weights):
        raise ValueError(f"weights must be a baselines.nmpc.Weights, got {type(weights).__name__}")

    n = horizon
    ref = ca.SX.sym("ref", NX, n + 1)  # column k is q_ref(k); packed row-major by parameters()
    u_prev = ca.SX.sym("u_prev", NU)
    l = ca.SX.sym("l")
    # ref is a (6, N+1) matrix whose column-major vector equals the row-major (N+1, 6) ravel
    p = ca.vertcat(ca.vec(ref), u_prev, l)

    q_sym = ca.SX.sym("q", NX)
    f_sym = ca.SX.sym("f", NU)
    F = ca.Function("F", [q_sym, f_sym, l], [rk4_step(q_sym, f_sym, l, dt, params)])

    Q = ca.DM(weights.Q)
    QN = ca.DM(weights.Q_N)
    H = ca.DM(weights.H)
    R = ca.DM(weights.R)
    use_r = any(weights.R)

    w, g = [], []
    xi = np.zeros((n + 1, NX), dtype=np.int64)
    ui = np.zeros((n, NU), dtype=np.int64)
    J: Any = 0
    offset = 0
    qk = ca.SX.sym("q_0", NX)
    w.append(qk)
    xi[0] = np.arange(offset, offset + NX)
    offset += NX
    u_last: Any = u_prev
    for k in range(n):
        uk = ca.SX.sym(f"u_{k}", NU)
        w.append(uk)
        ui[k] = np.arange(offset, offset + NU)
        offset += NU
        e = qk - ref[:, k]
        du = uk - u_last
        J = J + ca.dot(Q * e, e) + ca.dot(H * du, du)
        if use_r:
            J = J + ca.dot(R * uk, uk)
        q_next = F(qk, uk, l)
        qk = ca.SX.sym(f"q_{k + 1}", NX)
        w.append(qk)
        xi[k + 1] = np.arange(offset, offset + NX)
        offset += NX
        g.append(q_next - qk)
        u_last = uk
    e = qk - ref[:, n]
    J = J + ca.dot(QN * e, e)

    scale = max(*weights.Q, *weights.Q_N, *weights.H, *weights.R)
    nlp = {"x": ca.vertcat(*w), "p": p, "f": J / scale, "g": ca.vertcat(*g)}
    for arr in (xi, ui):
        arr.setflags(write=False)
    return Transcription(horizon=n, dt=dt, weights=weights, cost_scale=scale, nlp=nlp, xi=xi, ui=ui)
