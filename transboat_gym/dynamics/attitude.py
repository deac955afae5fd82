"""Roll and pitch (opt-in, beyond the paper): two damped oscillators forced by the waves.

The paper's model is planar (Eqs. 8-16); its docking experiments measure roll and pitch and
find that the expanded form oscillates less. Here each of roll ``phi`` and pitch ``theta`` is
a linear oscillator about the upright (Fossen 2011, Sec. 4.2; Faltinsen 1990, Ch. 3)

    I(l) phi_dd + b(l) phi_d + K(l) phi = M_wave(t) + M_thrust,

with the hydrostatic restoring ``K = rho g (I_wp(l) + V (KB - KG)) = rho g V GM`` of the
waterplane of :class:`~.hull.Hull` (outriggers at ``L = l + 0.4435`` add ``A_o L^2`` each to
``I_wp``, so ``K`` grows about as ``L^2``), the inertia ``I(l)`` of a main body plus four
outrigger masses at ``L`` times ``(1 + added-inertia ratio)``, and ``b = 2 zeta sqrt(K I)``.
Roll and pitch do not feed back into the planar motion (small angles, one-way coupling).

The oscillator state is ``x = [phi, p, theta, q] (..., 4)`` [rad, rad/s, rad, rad/s]; one step
holds the moment over ``dt`` and is the exact solution (zero-order-hold discretisation), not a
numerical integration. Modelling choices, sources and defaults: ``docs/design/effects.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..validation import as_float_array, check_finite, check_last_axis
from .hull import HULL, Hull
from .params import PAPER_PARAMS, TransBoatParams
from .scalars import check_scalar, set_scalar_fields
from .water import GRAVITY

__all__ = [
    "AttitudeParams",
    "attitude_step",
    "natural_frequency",
    "restoring_stiffness",
    "roll_pitch_inertia",
    "thrust_heel",
]

_X_LAYOUT = "[phi, p, theta, q] in [rad, rad/s, rad, rad/s]"


@dataclass(frozen=True)
class AttitudeParams:
    """Mass distribution and damping of roll and pitch (the hull's shape is a :class:`Hull`).

    Attributes:
        outrigger_mass_kg: mass carried out with each outrigger (hull, thruster, docking system,
            share of the scissor arm) [kg]; the rest of ``hull.mass_kg`` stays at the centre.
        main_gyradius_m: radius of gyration of the central mass about a horizontal axis [m].
        added_inertia_ratio: hydrodynamic added inertia as a fraction of the rigid one, >= 0.
        damping_ratio: ``zeta`` of both oscillators, in [0, 1) (radiation + viscous, lumped).
        thrust_heel_lever_m: height of the hulls' centre of lateral resistance above the thrust
            line [m]: thrust ``F`` heels the boat by ``-lever F_y`` (roll), ``+lever F_x``
            (pitch). 0 switches thrust heel off.
    """

    outrigger_mass_kg: float = 3.0
    main_gyradius_m: float = 0.17
    added_inertia_ratio: float = 0.3
    damping_ratio: float = 0.1
    thrust_heel_lever_m: float = 0.09

    def __post_init__(self) -> None:
        set_scalar_fields(
            self,
            "attitude.",
            outrigger_mass_kg=(0.0, math.inf, "kg"),
            main_gyradius_m=(0.0, math.inf, "m"),
            added_inertia_ratio=(0.0, 10.0, ""),
            damping_ratio=(0.0, 0.999, ""),
            thrust_heel_lever_m=(-1.0, 1.0, "m"),
        )


def _lever(l: Any, params: TransBoatParams) -> np.ndarray:
    return params.lever_arm(params.check_expansion(l, "l"))


def _waterplane_inertia(hull: Hull, L: np.ndarray) -> np.ndarray:
    """Second moments ``[int y^2 dA, int x^2 dA]`` (..., 2) [m^4] (roll, pitch axes)."""
    centres, sizes = hull.patches(L)
    area = sizes[:, 0] * sizes[:, 1]
    own = area * sizes[:, ::-1].T ** 2 / 12.0  # (2, 5): A ly^2/12 for roll, A lx^2/12 for pitch
    roll = np.sum(area * centres[..., 1] ** 2 + own[0], axis=-1)
    pitch = np.sum(area * centres[..., 0] ** 2 + own[1], axis=-1)
    return np.stack([roll, pitch], axis=-1)


def restoring_stiffness(
    l: Any, hull: Hull = HULL, params: TransBoatParams = PAPER_PARAMS
) -> np.ndarray:
    """``K = rho g (I_wp + V (KB - KG)) = rho g V GM`` (..., 2) [N m/rad], roll and pitch.

    ``KB = T / 2`` for the wall-sided hulls; raises if ``GM <= 0`` (the boat would capsize).
    """
    L = _lever(l, params)
    T = hull.draft_m
    V = hull.displacement_m3
    K = (
        hull.water_density_kg_m3
        * GRAVITY
        * (_waterplane_inertia(hull, L) + V * (0.5 * T - hull.cog_height_m))
    )
    if not (K > 0).all():
        raise ValueError(f"hull.cog_height_m = {hull.cog_height_m} m leaves GM <= 0: lower it")
    return K


def roll_pitch_inertia(
    att: AttitudeParams, l: Any, hull: Hull = HULL, params: TransBoatParams = PAPER_PARAMS
) -> np.ndarray:
    """``I = (1 + added) (m_c k^2 + sum_outriggers m_o (d^2 + s^2 / 12))`` (..., 2) [kg m^2].

    ``d`` is an outrigger's distance from the axis (``L`` for the two across it, 0 for the two on
    it), ``s`` its size across the axis; ``m_c = hull.mass_kg - 4 m_o``.
    """
    if not isinstance(att, AttitudeParams):
        raise ValueError(f"att must be an AttitudeParams, got {type(att).__name__}")
    m_o = att.outrigger_mass_kg
    m_c = hull.mass_kg - 4.0 * m_o
    if m_c <= 0:
        raise ValueError(
            f"attitude.outrigger_mass_kg must be < hull.mass_kg / 4 = {hull.mass_kg / 4} kg, "
            f"got {m_o}"
        )
    L = _lever(l, params)
    r, t = hull.outrigger_radial_m, hull.outrigger_tangential_m
    # about either axis: two outriggers at +-L (extent r across it), two on it (extent t across it)
    rigid = m_c * att.main_gyradius_m**2 + m_o * (2.0 * (L * L + r * r / 12.0) + 2.0 * t * t / 12.0)
    I = (1.0 + att.added_inertia_ratio) * rigid
    return np.stack([I, I], axis=-1)


def natural_frequency(
    att: AttitudeParams, l: Any, hull: Hull = HULL, params: TransBoatParams = PAPER_PARAMS
) -> np.ndarray:
    """Undamped natural frequencies ``sqrt(K / I)`` (..., 2) [rad/s] of roll and pitch."""
    return np.sqrt(restoring_stiffness(l, hull, params) / roll_pitch_inertia(att, l, hull, params))


def thrust_heel(att: AttitudeParams, f: Any) -> np.ndarray:
    """Heeling moments of the thrusters ``f (..., 4)`` [N] -> ``(..., 2)`` [N m] (roll, pitch).

    The thrust acts ``thrust_heel_lever_m`` below the hulls' lateral resistance, so sway thrust
    (thrusters 1, 3) rolls the boat away from it and surge thrust (2, 4) lifts the bow.
    """
    f = as_float_array(f, "f")
    check_last_axis(f, 4, "f", "[f1, f2, f3, f4] thruster forces in N")
    check_finite(f, "f")
    lever = att.thrust_heel_lever_m
    return np.stack([-lever * (f[..., 0] + f[..., 2]), lever * (f[..., 1] + f[..., 3])], axis=-1)


def attitude_step(
    att: AttitudeParams,
    x: Any,
    moment: Any,
    l: Any,
    dt: float,
    hull: Hull = HULL,
    params: TransBoatParams = PAPER_PARAMS,
) -> np.ndarray:
    """Advance ``x = [phi, p, theta, q] (..., 4)`` by ``dt`` [s] under ``moment (..., 2)`` [N m]
    (roll, pitch) held constant: the exact solution of the damped oscillator.

    With ``w = sqrt(K/I)``, ``s = zeta w``, ``wd = w sqrt(1 - zeta^2)`` and ``e = angle - M/K``:
    ``e(dt) = e^(-s dt) (e0 cos + (rate0 + s e0) sin / wd)``,
    ``rate(dt) = e^(-s dt) (rate0 cos - (s rate0 + w^2 e0) sin / wd)``, the trigonometric terms of
    ``wd dt``. Returns the new state, the broadcast shape of the inputs.
    """
    x = as_float_array(x, "x")
    check_last_axis(x, 4, "x", _X_LAYOUT)
    check_finite(x, "x")
    moment = as_float_array(moment, "moment")
    check_last_axis(moment, 2, "moment", "[roll, pitch] in N m")
    check_finite(moment, "moment")
    dt = check_scalar(dt, "dt", 0.0, math.inf, "s", open_lo=True)
    K = restoring_stiffness(l, hull, params)
    w = np.sqrt(K / roll_pitch_inertia(att, l, hull, params))
    zeta = att.damping_ratio
    s, wd = zeta * w, w * math.sqrt(1.0 - zeta * zeta)
    decay, c, sn = np.exp(-s * dt), np.cos(wd * dt), np.sin(wd * dt)
    angle, rate = x[..., 0::2], x[..., 1::2]
    ss = moment / K
    e0 = angle - ss
    e = decay * (e0 * c + (rate + s * e0) * sn / wd)
    rate_new = decay * (rate * c - (s * rate + w * w * e0) * sn / wd)
    out = np.stack([e + ss, rate_new], axis=-1)  # (..., 2 axes, [angle, rate])
    return out.reshape(*out.shape[:-2], 4)
