"""The NMPC's prediction model: Eqs. (8)-(16) as CasADi expressions, mirroring ``fossen.qdot``.

This is the one place the equations of motion are written a second time, because CasADi needs
them as symbolic expressions and :func:`transboat_gym.dynamics.fossen.qdot` is numpy. Each line
below corresponds to a line there; ``tests/baselines/test_nmpc.py`` holds the RK4 step of this
model equal to :func:`transboat_gym.dynamics.step` to 1e-9 over random states, forces and
expansions, so the two cannot drift apart unnoticed.

The expansion ``l`` [m] is a symbolic input: the hydrodynamic parameters are the polynomials of
Eq. (18) in ``l`` (Table II by default), so one model (and one solver built on it) serves every
form. Only the paper model is written here (no waves, current or quadratic drag): it is what the
paper's NMPC predicts with, and what a controller knows about the boat.

Shapes: ``q (6,)`` [m, m, rad, m/s, m/s, rad/s], ``f (4,)`` [N], ``l`` scalar [m].
"""

from __future__ import annotations

from typing import Any

import numpy as np

from transboat_gym.dynamics.params import HYDRO_NAMES, TransBoatParams
from transboat_gym.validation import check_dt

__all__ = ["hydro", "qdot", "qdot_function", "require_casadi", "rk4_function", "rk4_step"]

_INSTALL = 'pip install "transboat-gym[nmpc]"'


def require_casadi() -> Any:
    """The ``casadi`` module, or an ``ImportError`` that names the extra to install."""
    try:
        import casadi
    except ImportError as exc:
        raise ImportError(
            f"the NMPC baseline needs CasADi (casadi>=3.6), which is not installed: {_INSTALL}"
        ) from exc
    return casadi


def hydro(params: TransBoatParams, l: Any) -> tuple[Any, ...]:
    """``(m1, m2, m3, Xu, Yv, Nr)`` at expansion ``l`` by Horner's rule (Eq. 18), symbolic in
    ``l``. ``params`` must be one boat's (no batch axes)."""
    if params.batch_shape:
        raise ValueError(
            "the NMPC model takes one boat's parameters, got a batch of shape "
            f"{params.batch_shape}; pass params.select(i)"
        )
    out = []
    for name in HYDRO_NAMES:
        coef = np.asarray(getattr(params, name), dtype=np.float64)
        val: Any = float(coef[0])
        for c in coef[1:]:
            val = val * l + float(c)
        out.append(val)
    return tuple(out)


def qdot(q: Any, f: Any, l: Any, params: TransBoatParams) -> Any:
    """``q_dot`` of Eq. (14) for CasADi ``q (6,)``, ``f (4,)`` and scalar ``l``; ``(6, 1)``.

    Same arithmetic as :func:`transboat_gym.dynamics.fossen.qdot` with its defaults:
    ``tau = E(L) f`` (Eq. 6, ``L = l + L0``), ``eta_dot = R(psi) nu`` (Eqs. 8, 10) and
    ``nu_dot = M^-1 (tau - C(nu) nu - D nu)`` (Eqs. 9, 11-13).
    """
    ca = require_casadi()
    m1, m2, m3, Xu, Yv, Nr = hydro(params, l)
    L = l + params.thruster_offset_m
    psi, u, v, r = q[2], q[3], q[4], q[5]
    c, s = ca.cos(psi), ca.sin(psi)
    f1, f2, f3, f4 = f[0], f[1], f[2], f[3]
    # tau = E(L) f, as allocation.body_forces
    X = f2 + f4
    Y = f1 + f3
    N = L * (f3 + f4 - f1 - f2)
    # C(nu) nu from Eq. (12), written out as in fossen.nu_dot
    fx = X + m2 * v * r - Xu * u
    fy = Y - m1 * u * r - Yv * v
    fn = N - (m2 - m1) * u * v - Nr * r
    return ca.vertcat(c * u - s * v, s * u + c * v, r, fx / m1, fy / m2, fn / m3)


def rk4_step(q: Any, f: Any, l: Any, dt: float, params: TransBoatParams) -> Any:
    """One classical RK4 step of :func:`qdot` with ``f`` and ``l`` held over ``dt`` [s], as
    :func:`transboat_gym.dynamics.fossen.step_reference`."""
    k1 = qdot(q, f, l, params)
    k2 = qdot(q + 0.5 * dt * k1, f, l, params)
    k3 = qdot(q + 0.5 * dt * k2, f, l, params)
    k4 = qdot(q + dt * k3, f, l, params)
    return q + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def qdot_function(params: TransBoatParams) -> Any:
    """``casadi.Function("qdot", [q, f, l], [q_dot])`` of :func:`qdot`."""
    ca = require_casadi()
    q, f, l = ca.SX.sym("q", 6), ca.SX.sym("f", 4), ca.SX.sym("l")
    return ca.Function("qdot", [q, f, l], [qdot(q, f, l, params)], ["q", "f", "l"], ["qdot"])


def rk4_function(params: TransBoatParams, dt: float) -> Any:
    """``casadi.Function("rk4", [q, f, l], [q_next])``: one RK4 step of ``dt`` [s]."""
    ca = require_casadi()
    dt = check_dt(dt)
    q, f, l = ca.SX.sym("q", 6), ca.SX.sym("f", 4), ca.SX.sym("l")
    return ca.Function(
        "rk4", [q, f, l], [rk4_step(q, f, l, float(dt), params)], ["q", "f", "l"], ["q_next"]
    )
