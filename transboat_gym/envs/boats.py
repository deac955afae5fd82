"""The physics half shared by every TransBoat env: ``N`` boats, their form, thrusters and sea.

:class:`BoatBatch` owns the boats' state in structure-of-arrays layout, decodes the normalised
actions (``envs.actions``), follows the expansion command at the servo's rate, and advances the
boats one control step:

* the paper model in calm water (the default) runs in the fast kernel, in place;
* anything else (``fidelity="realistic"``, a sea state) goes through the composed plant of
  ``dynamics.plant`` (drag, thrust lag, waves with roll and pitch, sensor).

Every random draw of env ``i`` comes from env ``i``'s own generator, in the same order whatever
the number of envs, so a vector env equals its single envs step for step.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces

from ..dynamics import kernels, mechanism, propulsion, sensors
from ..dynamics import plant as plant_mod
from ..dynamics import waves as waves_mod
from ..dynamics.attitude import AttitudeParams
from ..dynamics.params import HYDRO_NAMES, TransBoatParams, load_params
from ..render.scene import BoatView
from ..validation import check_dt, check_positive
from .actions import check_action_batch, decode_actions, servo_expansion
from .options import Fidelity, parse_fidelity, parse_form

__all__ = ["SEA_STATES", "BoatBatch", "parse_sea_state"]

#: Named sea states; a ``RegularWave`` or ``JonswapSea`` object is accepted too.
SEA_STATES = ("calm", "turbulent")
_ZERO2 = np.zeros((2, 1))
_ZERO3 = np.zeros((3, 1))
_FIELD_ARRAYS = ("amplitude_m", "omega_rad_s", "wavenumber_rad_m", "direction_rad", "phase_rad")


def parse_sea_state(spec: Any) -> waves_mod.RegularWave | waves_mod.JonswapSea | None:
    """``"calm"`` -> ``None``, ``"turbulent"`` -> the paper's pool waves, or a wave object."""
    if isinstance(spec, (waves_mod.RegularWave, waves_mod.JonswapSea)):
        return spec
    if isinstance(spec, str) and spec in SEA_STATES:
        return None if spec == "calm" else waves_mod.POOL_TURBULENT
    raise ValueError(
        f"unknown sea_state {spec!r}; valid ones are: {', '.join(SEA_STATES)}, "
        "or a dynamics.waves.RegularWave / JonswapSea"
    )


class BoatBatch:
    """``N`` boats stepped together.

    ``extra_actions`` names task actions after the thrusters (and after the expansion command in
    the free form), e.g. ``("magnet",)``; ``attitude=True`` simulates roll and pitch even in
    calm water with the paper model (they are always on with waves or ``fidelity="realistic"``).
    """

    def __init__(
        self,
        num_envs: int,
        *,
        form: Any = "contracted",
        sea_state: Any = "calm",
        fidelity: Any = "paper",
        dt: float = 0.1,
        params: Any = None,
        randomize: float = 0.0,
        extra_actions: tuple[str, ...] = (),
        attitude: bool = False,
    ) -> None:
        self.n = check_positive(num_envs, "num_envs", "envs", integer=True)
        self.form = parse_form(form)
        self.fidelity = parse_fidelity(fidelity)
        self.sea = parse_sea_state(sea_state)
        self.dt = check_dt(dt)
        self.params: TransBoatParams = load_params(params)
        if self.params.batch_shape:
            raise ValueError(
                "params must be one boat's parameters; use randomize= for per-env variation"
            )
        self.randomize = float(randomize)
        if not 0.0 <= self.randomize < 1.0:
            raise ValueError(f"randomize must be a relative scale in [0, 1), got {randomize!r}")
        self.action_names = (
            ("f1", "f2", "f3", "f4")
            + (("expansion",) if self.form.free else ())
            + tuple(extra_actions)
        )
        self.n_act = len(self.action_names)
        pmap = propulsion.PropulsionMap.default()
        self.f_pos = np.ascontiguousarray(pmap.f_max_N, dtype=np.float64)
        self.f_neg = np.ascontiguousarray(-pmap.f_min_N, dtype=np.float64)

        coef, self.L0 = kernels.coefficients(self.params)
        self.coef = np.repeat(coef, self.n, axis=0) if self.randomize > 0 else coef
        n = self.n
        self.q = np.zeros((6, n))  # true state, SoA
        self.meas = self.q  # what the agent sees: the true state unless a sensor is on
        self.attitude = np.zeros((n, 2))  # roll, pitch [rad]
        self.l = np.full(n, self.form.l_m)
        self.t = np.zeros(n)
        self.steps = np.zeros(n, dtype=np.int64)
        self.f = np.zeros((4, n))
        self.action = np.zeros((n, self.n_act))
        self.prev_action = np.zeros((n, self.n_act))
        self._l_mid = np.zeros(n)
        self._servo_step = mechanism.DEFAULT_EXPANSION_RATE_M_S * self.dt

        self.plant: plant_mod.PlantConfig | None = None
        if self.fidelity is Fidelity.REALISTIC:
            self.plant = plant_mod.PlantConfig.realistic(sea=self.sea, params=self.params)
        elif self.sea is not None:
            self.plant = plant_mod.PlantConfig(
                params=self.params, sea=self.sea, attitude=AttitudeParams(), substeps=5
            )
        elif attitude:  # roll and pitch wanted in calm water too (heel from the thrusters)
            self.plant = plant_mod.PlantConfig(params=self.params, attitude=AttitudeParams())
        # The sensor runs here, per env, so that its draws come from each env's own generator.
        self.sensor = None if self.plant is None else self.plant.sensor
        self._plant_core = None if self.plant is None else self.plant.replace(sensor=None)
        self._pstate: plant_mod.PlantState | None = None
        self._sensor_state: sensors.SensorState | None = None

    # ------------------------------------------------------------------ spaces
    def spaces(self) -> tuple[spaces.Box, spaces.Box]:
        """Observation (the task's ``obs_low``/``obs_high`` then the last action) and action."""
        lo = np.concatenate([self.obs_low, -np.ones(self.n_act)]).astype(np.float32)
        hi = np.concatenate([self.obs_high, np.ones(self.n_act)]).astype(np.float32)
        obs = spaces.Box(lo, hi, dtype=np.float32)
        act = spaces.Box(-1.0, 1.0, shape=(self.n_act,), dtype=np.float32)
        return obs, act

    # ------------------------------------------------------------------ parameters
    def boat_params(self) -> TransBoatParams:
        """The (per-boat, if randomised) parameters as a ``TransBoatParams``."""
        if self.randomize == 0:
            return self.params
        return self.params.replace(**{k: self.coef[:, j, :] for j, k in enumerate(HYDRO_NAMES)})

    # ------------------------------------------------------------------ reset
    def reset_boats(
        self,
        idx: np.ndarray,
        rngs: list[np.random.Generator],
        q0: np.ndarray,
        l0: np.ndarray | None = None,
    ) -> None:
        """Put boats ``idx`` at ``q0 (len(idx), 6)`` at rest, drawing from their generators.

        Draw order per boat: parameter factors (with ``randomize``), then its wave realisation.
        """
        if l0 is None:
            l0 = np.full(len(idx), self.form.l_m)
        for j, (i, rng) in enumerate(zip(idx, rngs, strict=True)):
            self.q[:, i] = q0[j]
            self.l[i] = l0[j]
            if self.randomize > 0:
                boat = self.params.randomize(rng, 1, self.randomize)
                self.coef[i] = kernels.coefficients(boat)[0][0]
        self.t[idx] = 0.0
        self.steps[idx] = 0
        self.f[:, idx] = 0.0
        self.action[idx] = 0.0
        self.prev_action[idx] = 0.0
        self.attitude[idx] = 0.0
        if self.plant is not None:
            self._reset_plant(idx, rngs)

    def _reset_plant(self, idx: np.ndarray, rngs: list[np.random.Generator]) -> None:
        cfg = self._plant_core
        assert cfg is not None
        if self._pstate is None:  # no draws here: waves and noise come from the envs' generators
            self._pstate = plant_mod.plant_reset(cfg.replace(sea=None), rngs[0], self.q.T, self.l)
            if self.sensor is not None:
                self._sensor_state = sensors.sensor_reset(self.sensor, self.q.T)
        state = self._pstate
        waves = state.waves
        if cfg.sea is not None:
            rows = {i: waves_mod.realise(cfg.sea, rng) for i, rng in zip(idx, rngs, strict=True)}
            arrays = {}
            for name in _FIELD_ARRAYS:
                first = getattr(next(iter(rows.values())), name)
                arr = (
                    np.zeros((self.n, first.shape[-1]))
                    if waves is None
                    else np.array(getattr(waves, name))
                )
                for i, field in rows.items():
                    arr[i] = getattr(field, name)
                arrays[name] = arr
            waves = waves_mod.WaveField(**arrays, depth_m=cfg.sea.depth_m)
        thrust = np.array(state.thrust)
        thrust[idx] = 0.0
        att = np.array(state.attitude)
        att[idx] = 0.0
        self._pstate = plant_mod.PlantState(
            self.q.T.copy(), self.t.copy(), thrust, att, waves, None
        )
        if self.sensor is not None:
            q = self.q.T
            if self.meas is not self.q:
                self.meas[:, idx] = self.q[:, idx]  # a fresh sensor reports the start exactly
            s = self._sensor_state
            buf, last = np.array(s.buffer), np.array(s.last)
            buf[idx] = q[idx, None, :]
            last[idx] = q[idx]
            self._sensor_state = s._replace(buffer=buf, last=last)
        if self.randomize > 0:
            self._plant_core = cfg.replace(params=self.boat_params())

    # ------------------------------------------------------------------ step
    def apply(
        self,
        action: Any,
        rngs: list[np.random.Generator],
        skip: np.ndarray | None = None,
        tau_ext: np.ndarray | None = None,
    ) -> None:
        """Decode ``action (N, n_act)``, move the servos and advance every boat by ``dt``.

        ``skip (N,)`` marks envs about to be reset (next-step autoreset): they are stepped too
        (their result is then overwritten) but draw nothing from their generators.
        ``tau_ext (3, N)`` is a body-frame force [N, N, N m] the task adds over the step (a
        magnet, a contact, a towed block), held constant over it.
        """
        a = check_action_batch(action, self.n, self.n_act)
        self.prev_action, self.action = self.action, self.prev_action
        if decode_actions(
            a, self.f_pos, self.f_neg, self.action, self.f, self.t, self.steps, self.dt
        ):
            self.action, self.prev_action = self.prev_action, self.action
            self.t -= self.dt  # the failed step leaves the envs as they were
            self.steps -= 1
            bad = np.argwhere(~np.isfinite(a))[0]
            raise ValueError(
                f"action must be finite, got {a[tuple(bad)]} at index {tuple(int(i) for i in bad)}"
            )
        l_step = self.l
        if self.form.free:  # the servo moves during the step: the physics sees its mean expansion
            l_step = self._l_mid
            servo_expansion(self.action, 4, self.l, self._servo_step, l_step)
        if self.plant is None:
            if tau_ext is None:
                kernels.paper_step_soa(self.q, self.f, l_step, self.dt, self.coef, self.L0, self.q)
            else:
                kernels.plant_step_soa(
                    self.q, self.f, l_step, self.dt, self.coef, self.L0,
                    np.ascontiguousarray(tau_ext, dtype=np.float64), _ZERO2, _ZERO3, self.q,
                )  # fmt: skip
            return
        self._step_plant(l_step, rngs, skip, tau_ext)

    def _step_plant(
        self,
        l_step: np.ndarray,
        rngs: list[np.random.Generator],
        skip: np.ndarray | None,
        tau_ext: np.ndarray | None,
    ) -> None:
        cfg = self._plant_core
        assert cfg is not None and self._pstate is not None
        extra = {} if tau_ext is None else {"tau_ext": np.asarray(tau_ext).T}
        state, meas = plant_mod.plant_step(
            cfg, self._pstate, self.f.T, l_step, self.dt, rngs[0], **extra
        )
        self._pstate = state
        self.q[:] = state.q.T
        self.attitude[:] = meas.attitude
        if self.sensor is not None:  # per-env noise streams: env i's draws come from rngs[i]
            self._sensor_state, y = _measure_per_env(
                self.sensor, self._sensor_state, state.q, rngs, skip
            )
            self.meas = np.ascontiguousarray(y.T)

    # ------------------------------------------------------------------ info
    def boat_view(self, i: int) -> BoatView:
        """Boat ``i`` for the renderer."""
        return BoatView(
            pose=self.q[:3, i].copy(),
            expansion_m=float(self.l[i]),
            thrust_n=self.f[:, i].copy(),
            thrust_max_n=float(self.f_pos.max()),
            roll_rad=float(self.attitude[i, 0]),
            pitch_rad=float(self.attitude[i, 1]),
        )

    def wave_elevation_fn(self, i: int) -> Any:
        """``f(x, y) -> eta`` [m] of env ``i``'s sea now (for the renderer), or ``None`` if calm."""
        waves = None if self._pstate is None else self._pstate.waves
        if waves is None:
            return None
        field = waves_mod.WaveField(
            **{name: getattr(waves, name)[i] for name in _FIELD_ARRAYS}, depth_m=waves.depth_m
        )
        t = float(self.t[i])
        return lambda x, y: waves_mod.wave_elevation(field, t, x, y)

    def boat_info(self, i: int) -> dict[str, Any]:
        return {
            "q": self.q[:, i].copy(),
            "thrust_n": self.f[:, i].copy(),
            "expansion_m": float(self.l[i]),
            "time_s": float(self.t[i]),
            "roll_rad": float(self.attitude[i, 0]),
            "pitch_rad": float(self.attitude[i, 1]),
        }

    def boat_infos(self) -> dict[str, Any]:
        return {
            "q": self.q.T.copy(),
            "thrust_n": self.f.T.copy(),
            "expansion_m": self.l.copy(),
            "time_s": self.t.copy(),
            "roll_rad": self.attitude[:, 0].copy(),
            "pitch_rad": self.attitude[:, 1].copy(),
        }


def _measure_per_env(sensor, sstate, q, rngs, skip):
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
