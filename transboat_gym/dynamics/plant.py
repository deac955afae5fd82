"""The composed plant: the paper's model plus any of the opt-in effects, stepped purely.

:class:`PlantConfig` says which effects are on (each ``None`` = off); :meth:`PlantConfig.paper`
is exactly the paper's model (a :func:`plant_step` is then :func:`~.api.step`, bit for bit) and
:meth:`PlantConfig.realistic` switches everything on with its documented defaults. The state
is explicit (:class:`PlantState`); :func:`plant_reset` and :func:`plant_step` are pure and take
every random draw from the ``numpy.random.Generator`` passed in.

One control step ``dt`` is cut into ``substeps`` equal sub-steps ``h``; in each, in order:

1. the thrusters advance towards the command (``thrusters.step``, exact first-order lag) and
   their mean force over the sub-step is applied;
2. the oscillating wave loads are evaluated at the sub-step's midpoint time and the boat's
   pose at its start, the current at the same time and pose, and all are held over the
   sub-step (zero-order hold) while ``api.step_plant`` integrates Eqs. (8)-(16) with them and
   the quadratic drag; the mean drift is evaluated once per control step (it depends on the
   heading only);
3. roll and pitch advance exactly under the wave and thrust heeling moments.

Take ``h`` well below the wave period (the default 5 sub-steps of a 0.1 s step give 33 per
period at 1.5 Hz). The sensor then measures the state once per control step.

The loop above, in numpy, is the readable definition. :func:`plant_step` runs the same
arithmetic compiled (``composed.composed_step``: all sub-steps of all boats in one call, the
inputs checked once), equal to it to ~1e-13 relative (``tests/dynamics/test_plant_fast.py``
holds them to 1e-12), unless ``fast=False`` or the inputs are outside what the kernel takes,
when the numpy loop runs (``docs/design/kernels.md`` lists the cases): per-boat thruster time
constants; per-boat parameters, limits, drag or waves whose batch shape is not ``()``,
``(1,)`` or ``(N,)``; state arrays or ``tau_ext`` of other shapes. Whatever the numpy loop
would raise on (a non-finite state, ``l`` outside the drag's range, ``GM <= 0``, water
shallower than the draft) also goes to it, so that the errors are its own.

Shapes: ``N`` boats, batch axis first: ``q (N, 6)``, ``f (N, 4)``, ``l`` scalar or ``(N,)``.
"""

from __future__ import annotations

import dataclasses
import weakref
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from ..validation import as_float_array, check_dt, check_finite, check_last_axis, reject_unknown
from .api import load_kernels, step, step_plant
from .attitude import AttitudeParams, attitude_step, thrust_heel
from .current import Current, current_velocity
from .drag import QuadraticDrag
from .hull import HULL, Hull
from .identified import load_identified_plant
from .params import PAPER_PARAMS, TransBoatParams
from .sensors import MocapSensor, SensorState, sensor_measure, sensor_reset
from .thrusters import ThrusterDynamics, first_order_lag
from .water import GRAVITY
from .wave_loads import depth_factors, mean_drift, oscillating_loads, ursell_reflection
from .waves import POOL_TURBULENT, JonswapSea, RegularWave, WaveField, realise

__all__ = ["Measurement", "PlantConfig", "PlantState", "plant_reset", "plant_step"]

_Q_LAYOUT = "[x, y, psi, u, v, r] in [m, m, rad, m/s, m/s, rad/s]"


@dataclass(frozen=True, eq=False)
class PlantConfig:
    """Which effects the plant includes; ``None`` switches one off.

    Attributes:
        params: the paper's parameter functions (Table II), or identified / randomised ones.
        drag: quadratic drag (:class:`~.drag.QuadraticDrag`).
        sea: a sea state (:class:`~.waves.RegularWave`, :class:`~.waves.JonswapSea`); each boat
            gets its own realisation at reset.
        hull: the waterplane the waves act on and the hydrostatics of roll and pitch.
        current: a :class:`~.current.Current`.
        attitude: roll and pitch (:class:`~.attitude.AttitudeParams`); off, they stay 0.
        thrusters: saturation and thrust lag (:class:`~.thrusters.ThrusterDynamics`).
        sensor: the state measurement (:class:`~.sensors.MocapSensor`); off, it is exact.
        substeps: sub-steps per control step, 1-1000.
    """

    params: TransBoatParams = PAPER_PARAMS
    drag: QuadraticDrag | None = None
    sea: RegularWave | JonswapSea | None = None
    hull: Hull = HULL
    current: Current | None = None
    attitude: AttitudeParams | None = None
    thrusters: ThrusterDynamics | None = None
    sensor: MocapSensor | None = None
    substeps: int = 1

    def __post_init__(self) -> None:
        for name, kind in (
            ("params", TransBoatParams),
            ("drag", QuadraticDrag),
            ("sea", (RegularWave, JonswapSea)),
            ("hull", Hull),
            ("current", Current),
            ("attitude", AttitudeParams),
            ("thrusters", ThrusterDynamics),
            ("sensor", MocapSensor),
        ):
            value = getattr(self, name)
            optional = name not in ("params", "hull")
            if not (isinstance(value, kind) or (value is None and optional)):
                kinds = kind if isinstance(kind, tuple) else (kind,)
                allowed = " or ".join(k.__name__ for k in kinds) + (" or None" if optional else "")
                raise ValueError(f"config.{name} must be a {allowed}, got {type(value).__name__}")
        n = self.substeps
        if isinstance(n, bool) or int(n) != n or not 1 <= n <= 1000:
            raise ValueError(f"config.substeps must be an integer in [1, 1000], got {n!r}")
        object.__setattr__(self, "substeps", int(n))

    @classmethod
    def paper(cls, params: TransBoatParams = PAPER_PARAMS) -> PlantConfig:
        """Exactly the paper's model (Eqs. 6, 8-16): no effect, one sub-step."""
        return cls(params=params)

    @classmethod
    def realistic(cls, **changes: Any) -> PlantConfig:
        """Every effect on, with the documented defaults; ``changes`` override fields.

        The boat identified on the lab's takes (:func:`~.identified.load_identified_plant`:
        masses, linear and quadratic damping over ``l``, the in-water thrust calibration and
        the thrust lag), the paper's pool waves (:data:`~.waves.POOL_TURBULENT`), roll and
        pitch, thruster limits, an OptiTrack-like sensor, 5 sub-steps; no current (the pool
        has none).
        """
        reject_unknown(changes, [f.name for f in dataclasses.fields(cls)], "plant config field")
        boat = load_identified_plant()
        base = cls(
            params=boat.params,
            drag=boat.drag,
            sea=POOL_TURBULENT,
            attitude=AttitudeParams(),
            thrusters=ThrusterDynamics(
                time_constant_s=boat.thrust_time_constant_s, calibration=boat.calibration
            ),
            sensor=MocapSensor(),
            substeps=5,
        )
        return dataclasses.replace(base, **changes)

    def replace(self, **changes: Any) -> PlantConfig:
        """A copy with some fields changed (unknown names raise)."""
        reject_unknown(changes, [f.name for f in dataclasses.fields(self)], "plant config field")
        return dataclasses.replace(self, **changes)

    @property
    def is_paper(self) -> bool:
        """True when no effect is on and there is one sub-step: the plant is :func:`~.api.step`."""
        effects = (self.drag, self.sea, self.current, self.attitude, self.thrusters, self.sensor)
        return self.substeps == 1 and all(e is None for e in effects)


class PlantState(NamedTuple):
    """Everything the plant carries between steps (replaced, never modified in place).

    Attributes:
        q: ``(N, 6)`` true state [m, m, rad, m/s, m/s, rad/s].
        time: ``(N,)`` [s] since reset.
        thrust: ``(N, 4)`` [N] actual thruster forces (the command when there is no lag).
        attitude: ``(N, 4)`` ``[phi, p, theta, q]`` [rad, rad/s, rad, rad/s].
        waves: each boat's wave realisation (``(N, J)`` arrays), or ``None`` in calm water.
        sensor: the sensor's history, or ``None`` with an exact measurement.
    """

    q: np.ndarray
    time: np.ndarray
    thrust: np.ndarray
    attitude: np.ndarray
    waves: WaveField | None
    sensor: SensorState | None


class Measurement(NamedTuple):
    """What a controller sees after a step.

    Attributes:
        q: ``(N, 6)`` measured state (noisy, delayed, held on dropouts with a sensor; else exact).
        valid: ``(N,)`` bool, False where the frame dropped out.
        attitude: ``(N, 2)`` true roll and pitch [rad] (zeros without the attitude model).
    """

    q: np.ndarray
    valid: np.ndarray
    attitude: np.ndarray


def _check_common(config: Any, rng: Any) -> None:
    if not isinstance(config, PlantConfig):
        raise ValueError(f"config must be a PlantConfig, got {type(config).__name__}")
    if not isinstance(rng, np.random.Generator):
        raise ValueError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")


def _boats(value: Any, name: str, size: int, layout: str) -> np.ndarray:
    arr = as_float_array(value, name)
    check_last_axis(arr, size, name, layout)
    if arr.ndim != 2:
        raise ValueError(f"{name} must have shape (N, {size}) = {layout}, got shape {arr.shape}")
    check_finite(arr, name)
    return arr


def _expansion(config: PlantConfig, l: Any, n: int) -> np.ndarray:
    arr = config.params.check_expansion(l, "l")
    if arr.ndim > 1 or (arr.ndim == 1 and arr.shape[0] != n):
        raise ValueError(f"l must be a scalar or have shape ({n},), got shape {arr.shape}")
    return np.broadcast_to(arr, (n,))


def _measure(
    config: PlantConfig, state: PlantState, rng: np.random.Generator
) -> tuple[SensorState | None, Measurement]:
    angles = state.attitude[:, 0::2]
    if config.sensor is None:
        return None, Measurement(state.q.copy(), np.ones(state.q.shape[0], dtype=bool), angles)
    assert state.sensor is not None
    sensor, y, valid = sensor_measure(config.sensor, state.sensor, state.q, rng)
    return sensor, Measurement(y, valid, angles)


def plant_reset(config: PlantConfig, rng: np.random.Generator, q0: Any, l: Any) -> PlantState:
    """The state at ``t = 0``: boats at ``q0 (N, 6)`` with expansion ``l``, thrusters idle,
    roll and pitch at rest, a fresh wave realisation per boat (drawn from ``rng``)."""
    _check_common(config, rng)
    q0 = _boats(q0, "q0", 6, _Q_LAYOUT)
    n = q0.shape[0]
    _expansion(config, l, n)
    waves = None if config.sea is None else realise(config.sea, rng, n)
    sensor = None if config.sensor is None else sensor_reset(config.sensor, q0)
    return PlantState(q0.copy(), np.zeros(n), np.zeros((n, 4)), np.zeros((n, 4)), waves, sensor)


def plant_step(
    config: PlantConfig,
    state: PlantState,
    f_cmd: Any,
    l: Any,
    dt: float,
    rng: np.random.Generator,
    tau_ext: Any = None,
    *,
    fast: bool = True,
) -> tuple[PlantState, Measurement]:
    """Advance every boat by one control step ``dt`` [s] with thruster commands ``f_cmd (N, 4)``
    [N] held over it and expansion ``l`` [m] (scalar or ``(N,)``; quasi-static, as the paper).

    ``tau_ext (N, 3)`` is an extra body-frame force [N, N, N m] held over the whole step (a
    magnet, a contact, a towed block: the task's forces), added to the wave loads.

    Returns the new :class:`PlantState` and the :class:`Measurement` of it. ``state`` is left
    untouched. With :meth:`PlantConfig.paper` the new ``q`` is ``api.step(q, f_cmd, l, dt)``.
    ``fast=False`` runs the numpy reference loop instead of the compiled step (same results to
    ~1e-13; for tests and benchmarks).
    """
    _check_common(config, rng)
    if not isinstance(state, PlantState):
        raise ValueError(
            f"state must be a PlantState (from plant_reset), got {type(state).__name__}"
        )
    n = state.q.shape[0]
    f_cmd = _boats(f_cmd, "f_cmd", 4, "[f1, f2, f3, f4] thruster forces in N")
    if f_cmd.shape[0] != n:
        raise ValueError(f"f_cmd has {f_cmd.shape[0]} boats, the state {n}")
    l = _expansion(config, l, n)
    dt = check_dt(dt)
    if (config.sea is None) != (state.waves is None) or (config.sensor is None) != (
        state.sensor is None
    ):
        raise ValueError("state does not match config: reset it with plant_reset(config, ...)")

    p, hull = config.params, config.hull
    if config.is_paper:
        q = (
            step(state.q, f_cmd, l, dt, p)
            if tau_ext is None
            else step_plant(state.q, f_cmd, l, dt, p, tau_ext=tau_ext)
        )
        new = state._replace(q=q, time=state.time + dt, thrust=f_cmd.copy())
        sensor, meas = _measure(config, new, rng)
        return new._replace(sensor=sensor), meas

    h = dt / config.substeps
    thr = config.thrusters
    if thr is not None:
        # the force the thrusters tend to (clipped, then calibrated); within the limits, so the
        # kernel's own clip leaves it alone
        f_cmd = thr.target(f_cmd)
    out = _fast_substeps(config, state, f_cmd, l, h, tau_ext) if fast else None
    if out is not None:
        new = state._replace(q=out[0], time=state.time + dt, thrust=out[1], attitude=out[2])
        sensor, meas = _measure(config, new, rng)
        return new._replace(sensor=sensor), meas
    q, thrust, att = state.q, state.thrust, state.attitude
    quad = None if config.drag is None else config.drag.at(l)
    drift = None if state.waves is None else mean_drift(state.waves, q, l, hull, p)
    for i in range(config.substeps):
        t_mid = state.time + (i + 0.5) * h
        if thr is None:
            f_apply = thrust = f_cmd
        else:  # f_cmd is the target already: thr.step without its target
            thrust, f_apply = first_order_lag(thrust, f_cmd, h, thr.time_constant_s)
        tau, heel = tau_ext, np.zeros((n, 2))
        if state.waves is not None:
            tau, heel = oscillating_loads(state.waves, t_mid, q, l, hull, p)
            tau = tau + drift if tau_ext is None else tau + drift + tau_ext
        vc = None if config.current is None else current_velocity(config.current, t_mid, q[:, :2])
        q = step_plant(q, f_apply, l, h, p, tau_ext=tau, current=vc, quad_drag=quad)
        if config.attitude is not None:
            moment = heel + thrust_heel(config.attitude, f_apply)
            att = attitude_step(config.attitude, att, moment, l, h, hull, p)
    new = state._replace(
        q=q, time=state.time + dt, thrust=np.array(thrust, dtype=np.float64), attitude=att
    )
    sensor, meas = _measure(config, new, rng)
    return new._replace(sensor=sensor), meas


# ---------------------------------------------------------------------------- the compiled path
class _Plan(NamedTuple):
    """What ``composed.composed_step`` needs from a config, formed once per (frozen) config."""

    coef: np.ndarray  # (P, 6, K)
    L0: float
    hc: np.ndarray  # composed.constants_array(composed.plant_constants(...))
    f_min: np.ndarray  # (P, 4)
    f_max: np.ndarray
    tconst: np.ndarray  # (4,)
    drag_x: np.ndarray  # (P, K)
    drag_n: np.ndarray
    drag_range: tuple[float, float] | None  # to check l against, where params' range is wider


_PLANS: weakref.WeakKeyDictionary[PlantConfig, _Plan | None] = weakref.WeakKeyDictionary()
_PACKS: weakref.WeakKeyDictionary[WaveField, tuple[Hull, np.ndarray]] = weakref.WeakKeyDictionary()
_NO_LIMIT = (np.full((1, 4), -np.inf), np.full((1, 4), np.inf))
_NO_DRAG = np.zeros((1, 1))
_NO_TAU = np.zeros((1, 3))
_NO_WAVES = np.zeros((1, 1, 12, 1))  # a pack of the right rank, unread in calm water


def _rows2(arr: np.ndarray) -> np.ndarray:
    """``(K,)`` or ``(P, K)`` as C-contiguous float64 ``(P, K)``."""
    return np.ascontiguousarray(arr.reshape(1, -1) if arr.ndim == 1 else arr, dtype=np.float64)


_COMPOSED: list[Any] = []  # :mod:`.composed`, once imported


def _load_composed() -> Any:
    """The compiled composed step, :mod:`.composed`, imported on first use (it imports numba,
    which ``import transboat_gym.dynamics`` does not); the module afterwards."""
    if not _COMPOSED:
        from . import composed

        _COMPOSED.append(composed)
    return _COMPOSED[0]


def _make_plan(config: PlantConfig) -> _Plan | None:
    p = config.params
    coef, L0, pshape = load_kernels().cached_coefficients(p)
    if len(pshape) > 1:
        return None
    if config.attitude is not None:
        m_c = config.hull.mass_kg - 4.0 * config.attitude.outrigger_mass_kg
        if m_c <= 0:  # attitude.roll_pitch_inertia raises
            return None
    f_min, f_max = _NO_LIMIT
    tconst = np.zeros(4)
    thr = config.thrusters
    if thr is not None:
        tau = thr.time_constant_s
        if tau.ndim > 1:
            return None
        tconst = np.ascontiguousarray(np.broadcast_to(tau, (4,)), dtype=np.float64)
        if thr.limits is not None:
            f_min, f_max = np.broadcast_arrays(thr.limits.f_min_N, thr.limits.f_max_N)
            if f_min.ndim > 2:
                return None
            f_min, f_max = _rows2(f_min), _rows2(f_max)
    drag_x = drag_n = _NO_DRAG
    drag_range = None
    if config.drag is not None:
        d = config.drag
        if d.X_uu.ndim > 2 or d.N_rr.ndim > 2:
            return None
        drag_x, drag_n = _rows2(d.X_uu), _rows2(d.N_rr)
        if d.l_min_m > p.l_min_m or d.l_max_m < p.l_max_m:
            drag_range = (d.l_min_m, d.l_max_m)
    k = _load_composed()
    hc = k.constants_array(k.plant_constants(config.hull, config.attitude, config.current))
    return _Plan(coef, L0, hc, f_min, f_max, tconst, drag_x, drag_n, drag_range)


def _plan(config: PlantConfig) -> _Plan | None:
    try:
        return _PLANS[config]
    except KeyError:
        plan = _PLANS[config] = _make_plan(config)
        return plan


def _wave_pack(field: WaveField, hull: Hull) -> np.ndarray | None:
    """``field`` as the kernel's wave pack (``composed.pack_components``): the component terms
    of ``wave_loads.oscillating_loads`` and ``wave_loads.mean_drift`` that depend on the field
    and the hull only, formed by the same numpy expressions, once per field."""
    hit = _PACKS.get(field)
    if hit is not None and (hit[0] is hull or hit[0] == hull):
        return hit[1]
    if len(field.batch_shape) > 1 or field.depth_m <= hull.draft_m:
        return None
    J = field.amplitude_m.shape[-1]
    a, k, beta = (x.reshape(-1, J) for x in (field.amplitude_m, field.wavenumber_rad_m,
                                             field.direction_rad))  # fmt: skip
    T = hull.draft_m
    rho_g = hull.water_density_kg_m3 * GRAVITY
    s_b, d0, d1 = depth_factors(k, field.depth_m, T)
    if hull.reflection_coefficient is None:
        R = ursell_reflection(k * T)
    else:
        R = np.full_like(k, hull.reflection_coefficient)
    rows = (  # in the order of composed.WAVE_PACK_ROWS
        a, field.omega_rad_s.reshape(-1, J), k, field.phase_rad.reshape(-1, J), beta,
        np.cos(beta), np.sin(beta), -rho_g * hull.inertia_coefficient * d0, rho_g * s_b,
        (hull.cog_height_m - T) - d1 / d0, 0.5 * hull.water_density_kg_m3 * GRAVITY * a * a, R,
    )  # fmt: skip
    pack = _load_composed().pack_components(rows)
    _PACKS[field] = (hull, pack)
    return pack


def _fast_substeps(
    config: PlantConfig, state: PlantState, f_cmd: np.ndarray, l: np.ndarray, h: float, tau_ext: Any
) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """The sub-step loop of :func:`plant_step` in ``composed.composed_step``: the new ``q``,
    thrust and attitude, or ``None`` where the numpy loop must run (see the module docstring)."""
    plan = _plan(config)
    if plan is None:
        return None
    n = f_cmd.shape[0]
    if not all(a.shape[0] in (1, n) for a in (plan.coef, plan.f_min, plan.drag_x, plan.drag_n)):
        return None
    if np.shape(state.time) != (n,) or np.shape(state.thrust) != (n, 4):
        return None
    if np.shape(state.attitude) != (n, 4) or np.shape(state.q) != (n, 6):
        return None
    if plan.drag_range is not None:
        lo, hi = plan.drag_range
        if not (lo <= l.min() and l.max() <= hi):
            return None
    pack = _NO_WAVES
    if state.waves is not None:
        pack = _wave_pack(state.waves, config.hull)
        if pack is None or pack.shape[0] not in (1, n):
            return None
    text = _NO_TAU
    if tau_ext is not None:
        try:
            text = np.asarray(tau_ext, dtype=np.float64)
        except (TypeError, ValueError):
            return None
        if text.shape == (3,):
            text = text.reshape(1, 3)
        if text.ndim != 2 or text.shape[1] != 3 or text.shape[0] not in (1, n):
            return None
    c = np.ascontiguousarray
    q_out, thrust_out, att_out = np.empty((n, 6)), np.empty((n, 4)), np.empty((n, 4))
    status = _load_composed().composed_step(
        c(state.q, dtype=np.float64), c(state.time, dtype=np.float64),
        c(state.thrust, dtype=np.float64), c(state.attitude, dtype=np.float64), c(f_cmd),
        c(l[:1]) if l.strides[0] == 0 else c(l), h, config.substeps, plan.coef, plan.L0,
        c(text), plan.f_min, plan.f_max, plan.tconst, plan.drag_x, plan.drag_n, pack,
        0 if state.waves is None else state.waves.amplitude_m.shape[-1], plan.hc,
        state.waves is not None, config.attitude is not None, config.current is not None,
        q_out, thrust_out, att_out,
    )  # fmt: skip
    return None if status else (q_out, thrust_out, att_out)
