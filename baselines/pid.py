"""The paper's PID baseline: three independent PIDs in the body frame (Section IV-B, Table III).

Each control step, from the tracking observation alone (``transboat_gym.tasks.tracking``):

* errors to the current reference point in the body frame, ``e = [e_x, e_y, e_psi]``
  (``err_x``, ``err_y`` and ``atan2(sin_epsi, cos_epsi)``) [m, m, rad];
* their rates, ``e_dot = [u_ref - u, v_ref - v, -r]`` (the references have ``r_ref = 0``;
  the frame's own rotation, ``-r S e``, is left out as is usual for body-frame PIDs);
* the integrals ``I += e dt``, clamped (below);
* the generalised force ``tau = kp e + ki I + kd e_dot`` [N, N, N m] (longitudinal ``X``,
  lateral ``Y``, rotational ``N``), plus, with ``feedforward=True``, the damping that holds the
  reference velocity, ``D(l) [u_ref, v_ref, 0]`` (Eq. 13);
* thruster forces ``f = E(L)^+ tau`` (:func:`transboat_gym.dynamics.allocate`, the
  pseudo-inverse of Eq. 6), saturated to each thruster's limits, then normalised into the env's
  action (:func:`baselines.policy.forces_to_actions`).

Gains: Table III's for the contracted (``l = 0``) and expanded (``l = 0.5 m``) forms, as parallel
SI gains, interpolated linearly in ``l`` in between (the form ``0.25`` gets their mean; in the free
form the gains follow the observed ``l`` step by step). The paper tuned them by Ziegler-Nichols
on the real boat and prints no units; by default its ``K_I`` and ``K_D`` are read as the
integral and derivative times of the standard form (``ki = K_P / K_I``, ``kd = K_P K_D``), the
reading under which the table is a Ziegler-Nichols tuning; :class:`TableReading` gives the
evidence and the literal alternative (``table_reading="parallel"``), and
``docs/design/baselines.md`` the step responses of both.

Anti-windup by clamping (conditional integration): an axis' integral is frozen on any step where
the saturated thrust does not deliver that axis' commanded force and the error would drive it
further into saturation.

Memory: the integrals, ``state (N, 3)`` [m s, m s, rad s], zeroed where ``episode_start``.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import Any

import numpy as np

from transboat_gym.dynamics.allocation import allocate, body_forces
from transboat_gym.tasks.tracking import TRACKING_OBS
from transboat_gym.validation import parse_enum

from .policy import BatchController, check_options, controller_spec, forces_to_actions

__all__ = [
    "CONTRACTED_GAINS",
    "EXPANDED_GAINS",
    "PID",
    "TABLE_III",
    "PIDGains",
    "Saturation",
    "TableReading",
    "form_gains",
    "pid_law",
    "saturate",
    "table_gains",
]

_I_ERR = (TRACKING_OBS.index("err_x"), TRACKING_OBS.index("err_y"))
_I_SIN, _I_COS = TRACKING_OBS.index("sin_epsi"), TRACKING_OBS.index("cos_epsi")
_I_NU = tuple(TRACKING_OBS.index(k) for k in ("u", "v", "r"))
_I_REF = (TRACKING_OBS.index("uref"), TRACKING_OBS.index("vref"))
_I_L = TRACKING_OBS.index("l")


@dataclass(frozen=True)
class PIDGains:
    """Parallel-form gains of the three loops, each ``(longitudinal, lateral, rotational)``:
    ``tau = kp e + ki int(e) + kd e_dot``, ``kp`` [N/m, N/m, N m/rad], ``ki`` [N/(m s), ...],
    ``kd`` [N s/m, ...]."""

    kp: tuple[float, float, float]
    ki: tuple[float, float, float]
    kd: tuple[float, float, float]

    def __post_init__(self) -> None:
        for name in ("kp", "ki", "kd"):
            arr = np.asarray(getattr(self, name), dtype=np.float64)
            if arr.shape != (3,) or not np.isfinite(arr).all() or (arr < 0).any():
                raise ValueError(
                    f"gains.{name} must be 3 finite, non-negative numbers (longitudinal, lateral, "
                    f"rotational), got {getattr(self, name)!r}"
                )
            object.__setattr__(self, name, tuple(float(x) for x in arr))

    def as_array(self) -> np.ndarray:
        """``(3, 3)``: rows ``kp, ki, kd``, columns longitudinal, lateral, rotational."""
        return np.array([self.kp, self.ki, self.kd])


#: Table III as printed, ``(K_P, K_I, K_D)`` per form, columns longitudinal, lateral, rotational.
TABLE_III: dict[str, tuple[tuple[float, float, float], ...]] = {
    "contracted": ((349.0, 349.0, 67.0), (1.4, 1.5, 1.6), (0.9, 1.0, 1.1)),
    "expanded": ((433.0, 349.0, 107.0), (1.4, 1.6, 1.5), (0.9, 1.1, 1.0)),
}


class TableReading(str, enum.Enum):
    """How Table III's ``K_I`` and ``K_D`` columns are read (the paper gives no units).

    ``STANDARD`` (default): as the integral and derivative times ``T_i``, ``T_d`` [s] of the
    standard (ISA) form ``tau = K_P (e + int(e) / T_i + T_d e_dot)``, so ``ki = K_P / K_I``,
    ``kd = K_P K_D``. Ziegler-Nichols rules are stated in this form, and in all six columns
    ``K_I / K_D`` is 1.45-1.56, the ``T_i / T_d = 1.5`` of Ziegler-Nichols' "some overshoot" and
    "no overshoot" rules (``T_i = T_u / 2``, ``T_d = T_u / 3``).
    ``PARALLEL``: literally, ``ki = K_I``, ``kd = K_D`` in SI. On the paper model at 10 Hz this
    leaves the yaw loop marginally stable (``K_D`` is tiny beside ``M``): a sustained
    oscillation; ``docs/design/baselines.md`` has both step responses.
    """

    STANDARD = "standard"
    PARALLEL = "parallel"


def form_gains(form: str, reading: TableReading | str = TableReading.STANDARD) -> PIDGains:
    """Table III's gains of ``form`` (``"contracted"`` or ``"expanded"``) as parallel gains."""
    reading = parse_enum(TableReading, reading, "table_reading")
    if form not in TABLE_III:
        raise ValueError(f"unknown form {form!r}; valid ones are: {', '.join(TABLE_III)}")
    kp, k_i, k_d = (np.array(row) for row in TABLE_III[form])
    if reading is TableReading.STANDARD:
        return PIDGains(kp=tuple(kp), ki=tuple(kp / k_i), kd=tuple(kp * k_d))
    return PIDGains(kp=tuple(kp), ki=tuple(k_i), kd=tuple(k_d))


#: Table III, contracted form, read as :attr:`TableReading.STANDARD`.
CONTRACTED_GAINS = form_gains("contracted")
#: Table III, expanded form, read as :attr:`TableReading.STANDARD`.
EXPANDED_GAINS = form_gains("expanded")


def table_gains(
    l: Any,
    reading: TableReading | str = TableReading.STANDARD,
    l_min: float = 0.0,
    l_max: float = 0.5,
) -> np.ndarray:
    """Table III's gains at expansion ``l`` [m]: each form's parallel gains, linear in ``l``
    between the contracted (``l_min``) and the expanded (``l_max``) form.

    Returns ``(..., 3, 3)`` (rows ``kp, ki, kd``); ``l`` is clipped to ``[l_min, l_max]``.
    """
    s = (np.clip(np.asarray(l, dtype=np.float64), l_min, l_max) - l_min) / (l_max - l_min)
    c = form_gains("contracted", reading).as_array()
    e = form_gains("expanded", reading).as_array()
    return c + s[..., None, None] * (e - c)


class Saturation(str, enum.Enum):
    """How allocated forces beyond a thruster's limits are brought back."""

    CLIP = "clip"  # each thruster clipped to its own limits (the direction of tau may change)
    SCALE = "scale"  # all four scaled by one factor (tau keeps its direction, shrinks)


_OPTIONS = ("gains", "table_reading", "feedforward", "saturation", "expansion_m")


def saturate(
    f: np.ndarray, f_pos: np.ndarray, f_neg: np.ndarray, saturation: Saturation
) -> np.ndarray:
    """Thruster forces ``f (..., 4)`` [N] brought inside ``[-f_neg, f_pos]``
    (:class:`Saturation`)."""
    lo, hi = -f_neg, f_pos
    if saturation is Saturation.CLIP:
        return np.clip(f, lo, hi)
    ratio = np.maximum(np.where(f >= 0.0, f / hi, f / lo), 0.0)
    scale = np.maximum(ratio.max(axis=-1, keepdims=True), 1.0)
    return f / scale


def pid_law(
    e: np.ndarray,
    e_dot: np.ndarray,
    integral: np.ndarray,
    k: np.ndarray,
    L: np.ndarray,
    dt: float,
    f_pos: np.ndarray,
    f_neg: np.ndarray,
    saturation: Saturation = Saturation.CLIP,
    tau_ff: np.ndarray | None = None,
    integrate: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """One step of the three body-frame PIDs, shared by :class:`PID` and the planners
    (``baselines.planners``), which feed it the error to a moving setpoint.

    Args:
        e, e_dot: body-frame errors ``(N, 3)`` [m, m, rad] and their rates [m/s, m/s, rad/s].
        integral: ``(N, 3)`` [m s, m s, rad s], the memory.
        k: ``(N, 3, 3)`` gains, rows ``kp, ki, kd`` (:meth:`PIDGains.as_array`).
        L: ``(N,)`` lever arms [m] (Eq. 6); dt: control step [s].
        f_pos, f_neg: thruster limits ``(4,)`` [N]; saturation: :class:`Saturation`.
        tau_ff: ``(N, 3)`` feedforward added to ``tau`` or ``None``.
        integrate: ``(N,)`` or ``(N, 3)`` bools, where False the integral is held
            (conditional integration by the caller) or ``None`` (everywhere).

    Returns:
        ``(f, integral)``: saturated thruster forces ``(N, 4)`` [N] and the new integral, frozen
        (clamping anti-windup) on axes the saturated thrust does not deliver while the error
        drives them further into saturation.
    """
    tau = k[:, 0] * e + k[:, 1] * integral + k[:, 2] * e_dot
    if tau_ff is not None:
        tau = tau + tau_ff
    f_sat = saturate(allocate(tau, L), f_pos, f_neg, saturation)
    delivered = body_forces(f_sat, L)
    short = np.abs(tau - delivered) > 1e-9 * (1.0 + np.abs(tau))
    freeze = short & (e * tau > 0.0)
    if integrate is not None:
        grow = np.asarray(integrate, dtype=bool)
        freeze = freeze | ~(grow[:, None] if grow.ndim == 1 else grow)
    return f_sat, integral + np.where(freeze, 0.0, e * dt)


class PID(BatchController):
    """Three body-frame PIDs (surge, sway, yaw) with Table III's gains, as an SB3 policy.

    Args:
        env: a ``TransBoat/Tracking-v0`` env, its vector env (native, sync or async) or an SB3
            ``VecEnv`` over them; the boat's parameters, ``dt``, form and thruster limits are
            read from its ``boat_spec``.
        gains: a :class:`PIDGains` (used at every ``l``) or ``None`` for Table III by form.
        table_reading: how Table III's ``K_I``, ``K_D`` are read, ``"standard"`` (default:
            ``T_i``, ``T_d``) or ``"parallel"`` (gains), see :class:`TableReading`.
        feedforward: add ``D(l)`` times the reference velocity to ``tau`` (default False: the
            paper's plain PID).
        saturation: ``"clip"`` (default) or ``"scale"``, see :class:`Saturation`.
        expansion_m: in the free form, the expansion to command [m] (default: hold the
            observed one).

    ``predict`` takes the tracking observation (or the controller observation, of which it reads
    ``task``) and returns normalised actions; memory is the integral ``state (N, 3)``.
    """

    def __init__(self, env: Any, **options: Any) -> None:
        check_options(options, _OPTIONS, "PID")
        spec, self.n_envs = controller_spec(env, "tracking", "PID")
        self.adopt(spec)
        self.dt = float(spec.dt)

        gains = options.get("gains")
        if gains is not None and not isinstance(gains, PIDGains):
            raise ValueError(f"gains must be a PIDGains or None, got {type(gains).__name__}")
        self.gains = gains
        self.feedforward = bool(options.get("feedforward", False))
        self.saturation = parse_enum(
            Saturation, options.get("saturation", Saturation.CLIP), "saturation"
        )
        self.table_reading = parse_enum(
            TableReading, options.get("table_reading", TableReading.STANDARD), "table_reading"
        )
        exp = options.get("expansion_m")
        self.expansion_m = (
            None if exp is None else float(self.params.check_expansion(exp, "expansion_m"))
        )

    # ------------------------------------------------------------------ memory
    def initial_state(self, n: int) -> np.ndarray:
        return np.zeros((n, 3))

    def reset_state(self, state: np.ndarray, mask: np.ndarray) -> np.ndarray:
        state = np.array(state, dtype=np.float64)
        state[mask] = 0.0
        return state

    # ------------------------------------------------------------------ control law
    def gains_at(self, l: np.ndarray) -> np.ndarray:
        """``(N, 3, 3)`` gains (rows ``kp, ki, kd``) at expansions ``l (N,)`` [m]."""
        l = np.asarray(l, dtype=np.float64)
        if self.gains is not None:
            return np.broadcast_to(self.gains.as_array(), (*l.shape, 3, 3))
        return table_gains(l, self.table_reading, self.params.l_min_m, self.params.l_max_m)

    def act(self, obs: np.ndarray, state: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        integral = np.array(state, dtype=np.float64)
        if integral.shape != (obs.shape[0], 3):
            raise ValueError(f"PID state must have shape ({obs.shape[0]}, 3), got {state.shape}")
        l = obs[:, _I_L]
        e = np.stack(
            [obs[:, _I_ERR[0]], obs[:, _I_ERR[1]], np.arctan2(obs[:, _I_SIN], obs[:, _I_COS])],
            axis=-1,
        )
        nu = obs[:, list(_I_NU)]
        ref_uv = obs[:, list(_I_REF)]
        e_dot = np.stack([ref_uv[:, 0] - nu[:, 0], ref_uv[:, 1] - nu[:, 1], -nu[:, 2]], axis=-1)
        k = self.gains_at(l)
        tau_ff = None
        if self.feedforward:
            h = self.params.hydro(l)
            tau_ff = np.stack([h.Xu * ref_uv[:, 0], h.Yv * ref_uv[:, 1], 0.0 * l], axis=-1)
        f_sat, integral = pid_law(
            e, e_dot, integral, k, self.params.lever_arm(l), self.dt, self.f_pos, self.f_neg,
            self.saturation, tau_ff,
        )  # fmt: skip
        a = forces_to_actions(f_sat, self.f_pos, self.f_neg)
        if self.n_act > 4:
            out = np.zeros((obs.shape[0], self.n_act))
            out[:, :4] = a
            if self.form.free:
                target = l if self.expansion_m is None else np.full_like(l, self.expansion_m)
                span = self.params.l_max_m - self.params.l_min_m
                out[:, 4] = 2.0 * (target - self.params.l_min_m) / span - 1.0
            a = out
        return a, integral
