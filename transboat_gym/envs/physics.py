"""What advances a :class:`~.boats.BoatBatch`'s boats: one protocol, :class:`BatchBackend`, and
its two simulated implementations.

* :class:`KernelBackend`: the paper model in calm water, in the fast SoA kernel, in place.
* :class:`PlantBackend`: the composed plant of ``dynamics.plant`` (drag, thrust lag, waves with
  roll and pitch, the sensor), for ``fidelity="realistic"``, a sea state or ``attitude=True``.
* the real boat, a recorded run or the digital twin: any single-boat
  ``backends.base.Backend`` through the one adapter ``backends.env.SingleBoatBackend``.

The batch owns the boats' state (``q (6, N)``, ``l (N,)``, ``f (4, N)``, ``attitude (N, 2)``,
``meas (6, N)``, the clock) and the step's command (``f``, ``l_cmd (N,)``, ``magnet (N,)``,
decoded from the action by ``envs.actions`` before the backend is called). A backend reads the
command and writes the state in place; whatever else it carries (the plant's thrust lag, its
roll and pitch rates, the waves, the sensor's history) is its own and never a copy of the
batch's state. ``docs/design/backends.md`` gives the order of a step.
"""

from __future__ import annotations

import dataclasses
import math
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import numpy as np

from ..dynamics import kernels, sensors
from ..dynamics import plant as plant_mod
from ..dynamics import waves as waves_mod
from ..dynamics.params import HYDRO_NAMES
from ..dynamics.stability import NonFiniteStateError
from .actions import servo_expansion

if TYPE_CHECKING:
    from .boats import BoatBatch

__all__ = [
    "FIELD_ARRAYS",
    "BatchBackend",
    "KernelBackend",
    "PlantBackend",
    "diverged",
    "servo_step",
]

_paper_step_soa = kernels.paper_step_soa
_ZERO2 = np.zeros((2, 1))
_ZERO3 = np.zeros((3, 1))
#: The per-boat arrays of a ``dynamics.waves.WaveField``.
FIELD_ARRAYS = ("amplitude_m", "omega_rad_s", "wavenumber_rad_m", "direction_rad", "phase_rad")


@runtime_checkable
class BatchBackend(Protocol):
    """What a :class:`~.boats.BoatBatch` calls to reset and step its ``N`` boats.

    Every method takes the batch (``boats``), which owns the state; a backend edits the
    batch's arrays in place (``q``, ``l``, ``f``, ``attitude``; ``meas`` may be rebound) and
    never keeps a second copy of them. ``rngs[i]`` is env ``i``'s generator; a backend draws
    from it in a fixed order so that a vector env equals its single envs.
    """

    def attach(self, boats: BoatBatch) -> None:
        """Called once when the batch takes this backend (``BoatBatch.use_backend``): check
        that it can drive these boats (their number, ``dt``) or raise ``ValueError``."""
        ...

    def reset(self, boats: BoatBatch, idx: np.ndarray, rngs: list[np.random.Generator]) -> None:
        """Boats ``idx`` were put at their start (``boats.q[:, idx]``, ``boats.l[idx]``, at
        rest, the clock at 0): start them there, drawing each boat's realisation (its waves)
        from its generator. The real boat cannot be moved: it writes where it is."""
        ...

    def step(
        self,
        boats: BoatBatch,
        rngs: list[np.random.Generator],
        skip: np.ndarray | None,
        tau_ext: np.ndarray | None,
    ) -> None:
        """Advance every boat by ``boats.dt`` under the decoded command (``boats.f`` [N],
        ``boats.l_cmd`` [m], ``boats.magnet``) and the task's body-frame force ``tau_ext
        (3, N)`` [N, N, N m] (``None``: none), held over the step. ``skip (N,)`` marks envs
        about to be reset: stepped too, but drawing nothing. Writes ``q``, ``l``,
        ``attitude``, ``meas`` (and ``f`` where the thrusters report what they applied)."""
        ...

    def place(self, boats: BoatBatch, idx: np.ndarray, attitude: bool) -> None:
        """Boats ``idx`` were moved directly (``BoatBatch.place``): carry on from there, with
        roll and pitch from ``boats.attitude[idx]`` at rest when ``attitude``."""
        ...

    def params_changed(self, boats: BoatBatch) -> None:
        """``boats.coef`` (the per-boat Eq. (18) coefficients) changed: use them from now on."""
        ...

    def wave_field(self) -> waves_mod.WaveField | None:
        """Each boat's wave realisation (``(N, J)`` arrays), or ``None`` in calm water."""
        ...

    def close(self) -> None:
        """Release what the backend holds (the real boat: neutral thrust, disarm). Idempotent."""
        ...


def diverged(q: np.ndarray, t: np.ndarray, dt: float) -> NonFiniteStateError:
    """The error of a step that left the state ``q (6, N)`` of some envs not finite (the clock
    ``t (N,)`` [s] still at the step's start): names the envs, the time and ``dt``."""
    bad = np.flatnonzero(~np.isfinite(q).all(axis=0))
    envs = ", ".join(map(str, bad[:8].tolist())) + (", ..." if len(bad) > 8 else "")
    when = float(t[bad[0]]) if len(bad) else math.nan
    return NonFiniteStateError(
        f"the state of env(s) {envs} is not finite after the step from t = {when:.4g} s "
        f"(dt = {dt:g} s): the simulation diverged; reset the env (forces, velocities or a "
        "task force far beyond the physical)"
    )


def servo_step(boats: BoatBatch) -> np.ndarray:
    """The expansion servos follow ``boats.l_cmd`` over the step (free form only): updates
    ``boats.l`` and returns the step's mean expansion ``(N,)`` [m], which the physics sees."""
    if not boats.form.free:
        return boats.l
    servo_expansion(boats.l_cmd, boats.l, boats.servo_step_m, boats.l_mid)
    return boats.l_mid


class KernelBackend:
    """The paper model (Eqs. 8-16, RK4, forces held over the step) in calm water, stepped in
    place by ``dynamics.kernels`` (``paper_step_soa``, or ``plant_step_soa`` with a task
    force); the boats' per-env coefficients are ``boats.coef``."""

    def __init__(self) -> None:
        self._free = False

    def attach(self, boats: BoatBatch) -> None:
        self._free = boats.form.free

    def reset(self, boats: BoatBatch, idx: np.ndarray, rngs: list[np.random.Generator]) -> None:
        pass

    def step(
        self,
        boats: BoatBatch,
        rngs: list[np.random.Generator],
        skip: np.ndarray | None,
        tau_ext: np.ndarray | None,
    ) -> None:
        q, l_step = boats.q, boats.l
        if self._free:  # :func:`servo_step`, inline: this is the envs' hot path
            servo_expansion(boats.l_cmd, l_step, boats.servo_step_m, boats.l_mid)
            l_step = boats.l_mid
        if tau_ext is None:
            bad = _paper_step_soa(q, boats.f, l_step, boats.dt, boats.coef, boats.L0, q)
        else:
            bad = kernels.plant_step_soa(
                q, boats.f, l_step, boats.dt, boats.coef, boats.L0,
                np.ascontiguousarray(tau_ext, dtype=np.float64), _ZERO2, _ZERO3, q,
            )  # fmt: skip
        if bad:  # the kernel's count of boats whose new state is not finite
            raise diverged(q, boats.t, boats.dt)

    def place(self, boats: BoatBatch, idx: np.ndarray, attitude: bool) -> None:
        pass

    def params_changed(self, boats: BoatBatch) -> None:
        pass

    def wave_field(self) -> waves_mod.WaveField | None:
        return None

    def close(self) -> None:
        pass


class PlantBackend:
    """The composed plant (``dynamics.plant.plant_step``) of ``config``; its sensor runs here,
    per env, so that env ``i``'s noise comes from env ``i``'s generator.

    Carries the plant's own state (time, the thrusters' actual forces, roll and pitch with their
    rates, the waves, the sensor's history); the pose and velocities are the batch's ``q``,
    read at each step.
    """

    def __init__(self, config: plant_mod.PlantConfig) -> None:
        self.sensor = config.sensor
        self.config = config.replace(sensor=None)
        self._time: np.ndarray | None = None  # (N,) [s]
        self._thrust = np.zeros((0, 4))  # (N, 4) [N]
        self._attitude = np.zeros((0, 4))  # (N, 4) [phi, p, theta, q]
        self._waves: waves_mod.WaveField | None = None
        self._sensor_state: sensors.SensorState | None = None

    def attach(self, boats: BoatBatch) -> None:
        pass

    def reset(self, boats: BoatBatch, idx: np.ndarray, rngs: list[np.random.Generator]) -> None:
        """Draw order per boat: its wave realisation."""
        cfg = self.config
        if self._time is None:  # no draws here: waves and noise come from the envs' generators
            first = plant_mod.plant_reset(cfg.replace(sea=None), rngs[0], boats.q.T, boats.l)
            self._thrust, self._attitude = first.thrust, first.attitude
            if self.sensor is not None:
                self._sensor_state = sensors.sensor_reset(self.sensor, boats.q.T)
        waves = self._waves
        if cfg.sea is not None:
            rows = {i: waves_mod.realise(cfg.sea, rng) for i, rng in zip(idx, rngs, strict=True)}
            arrays = {}
            for name in FIELD_ARRAYS:
                first_row = getattr(next(iter(rows.values())), name)
                arr = (
                    np.zeros((boats.n, first_row.shape[-1]))
                    if waves is None
                    else np.array(getattr(waves, name))
                )
                for i, field in rows.items():
                    arr[i] = getattr(field, name)
                arrays[name] = arr
            waves = waves_mod.WaveField(**arrays, depth_m=cfg.sea.depth_m)
        thrust = np.array(self._thrust)
        thrust[idx] = 0.0
        att = np.array(self._attitude)
        att[idx] = 0.0
        self._time, self._thrust, self._attitude, self._waves = boats.t.copy(), thrust, att, waves
        if self.sensor is not None:
            q = boats.q.T
            if boats.meas is not boats.q:
                boats.meas[:, idx] = boats.q[:, idx]  # a fresh sensor reports the start exactly
            s = self._sensor_state
            assert s is not None
            buf, last = np.array(s.buffer), np.array(s.last)
            buf[idx] = q[idx, None, :]
            last[idx] = q[idx]
            self._sensor_state = s._replace(buffer=buf, last=last)
        if boats.draws:
            thr = cfg.thrusters
            self.config = cfg.replace(
                params=boats.boat_params(),
                drag=boats.boat_drag(),
                thrusters=None if thr is None else dataclasses.replace(
                    thr, calibration=boats.boat_calibration()
                ),
            )  # fmt: skip
        elif boats.randomize > 0:
            self.config = cfg.replace(params=boats.boat_params())

    def step(
        self,
        boats: BoatBatch,
        rngs: list[np.random.Generator],
        skip: np.ndarray | None,
        tau_ext: np.ndarray | None,
    ) -> None:
        assert self._time is not None, "reset the boats before stepping them"
        l_step = servo_step(boats)
        extra = {} if tau_ext is None else {"tau_ext": np.asarray(tau_ext).T}
        state = plant_mod.PlantState(
            np.ascontiguousarray(boats.q.T), self._time, self._thrust, self._attitude,
            self._waves, None,
        )  # fmt: skip
        try:
            state, meas = plant_mod.plant_step(
                self.config, state, boats.f.T, l_step, boats.dt, rngs[0], **extra
            )
        except NonFiniteStateError as exc:
            raise NonFiniteStateError(
                f"the simulation diverged in the step from t = {float(boats.t[0]):.4g} s "
                f"(dt = {boats.dt:g} s); reset the env: {exc}"
            ) from None
        self._time, self._thrust, self._attitude = state.time, state.thrust, state.attitude
        boats.q[:] = state.q.T
        boats.attitude[:] = meas.attitude
        if self.sensor is not None:  # per-env noise streams: env i's draws come from rngs[i]
            self._sensor_state, y = _measure_per_env(
                self.sensor, self._sensor_state, state.q, rngs, skip
            )
            boats.meas = np.ascontiguousarray(y.T)

    def place(self, boats: BoatBatch, idx: np.ndarray, attitude: bool) -> None:
        """The pose is the batch's; roll and pitch, if given, start at rest there. The sensor's
        history is not rewritten."""
        if attitude and self._time is not None:
            att = np.array(self._attitude)
            att[idx] = 0.0
            att[idx, 0::2] = boats.attitude[idx]
            self._attitude = att

    def params_changed(self, boats: BoatBatch) -> None:
        """The plant takes its parameters as an object: hand it the per-env ones."""
        params = boats.params.replace(
            **{k: boats.coef[:, j, :].copy() for j, k in enumerate(HYDRO_NAMES)}
        )
        self.config = self.config.replace(params=params)

    def wave_field(self) -> waves_mod.WaveField | None:
        return self._waves

    def close(self) -> None:
        pass


def _measure_per_env(
    sensor: sensors.MocapSensor,
    sstate: Any,
    q: np.ndarray,
    rngs: list[np.random.Generator],
    skip: np.ndarray | None,
) -> tuple[sensors.SensorState, np.ndarray]:
    """``sensors.sensor_measure`` with env ``i``'s draws taken from ``rngs[i]`` (the same draws, in
    the same order, as a single env's sensor). Envs in ``skip`` draw nothing: they are reset next,
    which overwrites their sensor rows."""
    n = len(rngs)
    normals = np.zeros((n, 6))
    uniforms = np.ones(n)
    for i, rng in enumerate(rngs):
        if skip is None or not skip[i]:
            normals[i] = rng.standard_normal(6)
            uniforms[i] = rng.random()
    new, y, _ = sensors.sensor_measure(sensor, sstate, q, None, draws=(normals, uniforms))
    return new, y
