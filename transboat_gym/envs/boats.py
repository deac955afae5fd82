"""The physics half shared by every TransBoat env: ``N`` boats, their form, thrusters and sea.

:class:`BoatBatch` owns the boats' state in structure-of-arrays layout (``q (6, N)``, the
expansion, the forces, roll and pitch, the measurement, the clock) and holds one backend
(:class:`~.physics.BatchBackend`) that advances it:

* the paper model in calm water (the default) runs in the fast kernel, in place
  (:class:`~.physics.KernelBackend`);
* anything else (``fidelity="realistic"``, a sea state, ``attitude=True``) goes through the
  composed plant of ``dynamics.plant`` (drag, thrust lag, waves with roll and pitch, sensor;
  :class:`~.physics.PlantBackend`);
* the real boat, a recorded run or the digital twin through ``backends.env.SingleBoatBackend``
  (:meth:`BoatBatch.use_backend`).

A step (:meth:`BoatBatch.apply`): the action is checked and decoded into the command
(``envs.actions``), the backend advances the boats, then the clock advances. A task edits the
state only through the batch's arrays (its kernels write ``q`` in place) or :meth:`place`.

Every random draw of env ``i`` comes from env ``i``'s own generator, in the same order whatever
the number of envs, so a vector env equals its single envs step for step.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces

from ..dynamics import kernels, mechanism, propulsion
from ..dynamics import plant as plant_mod
from ..dynamics import waves as waves_mod
from ..dynamics.attitude import AttitudeParams
from ..dynamics.drag import QuadraticDrag
from ..dynamics.identified import IdentifiedBoat, load_identified_plant
from ..dynamics.params import HYDRO_NAMES, IDENTIFIED, TransBoatParams, check_scale, load_params
from ..dynamics.stability import check_stable_dt
from ..dynamics.thrusters import ThrustCalibration
from ..render.scene import BoatView
from ..validation import check_dt, check_positive
from .actions import check_action_batch, decode_actions, non_finite_error, tick
from .options import Fidelity, parse_fidelity, parse_form
from .physics import FIELD_ARRAYS, BatchBackend, KernelBackend, PlantBackend

__all__ = ["SEA_STATES", "BoatBatch", "parse_sea_state"]

#: Named sea states; a ``RegularWave`` or ``JonswapSea`` object is accepted too.
SEA_STATES = ("calm", "turbulent")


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
    calm water with the paper model (they are always on with waves or ``fidelity="realistic"``);
    ``servo_rate_m_s`` is the expansion servos' rate [m/s].

    State (owned here, written by the backend and the task's kernels in place): ``q (6, N)``
    [m, m, rad, m/s, m/s, rad/s], ``l (N,)`` [m], ``f (4, N)`` [N] (the commanded forces; on
    hardware those applied), ``attitude (N, 2)`` roll, pitch [rad], ``meas (6, N)`` what the
    agent sees (``q`` itself unless a sensor is on), ``t (N,)`` [s], ``steps (N,)``, the clipped
    ``action`` and ``prev_action (N, n_act)``. The step's command: ``f``, ``l_cmd (N,)`` [m] (the
    expansion set-point; the fixed form's ``l``), ``magnet (N,)``.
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
        randomize: Any = 0.0,
        extra_actions: tuple[str, ...] = (),
        attitude: bool = False,
        servo_rate_m_s: float = mechanism.DEFAULT_EXPANSION_RATE_M_S,
    ) -> None:
        self.n = check_positive(num_envs, "num_envs", "envs", integer=True)
        self.form = parse_form(form)
        self.fidelity = parse_fidelity(fidelity)
        self.sea = parse_sea_state(sea_state)
        self.dt = check_dt(dt)
        self.params: TransBoatParams = load_params(resolve_params(params, self.fidelity))
        if self.params.batch_shape:
            raise ValueError(
                "params must be one boat's parameters; use randomize= for per-env variation"
            )
        #: per-episode boats drawn from the identified plant's bootstrap (randomize="identified")
        self.draws: tuple[IdentifiedBoat, ...] = ()
        if isinstance(randomize, str) and randomize == IDENTIFIED:
            if self.fidelity is not Fidelity.REALISTIC:
                raise ValueError(
                    "randomize='identified' draws the realistic plant's identified boats; it "
                    f"needs fidelity='realistic', got fidelity={self.fidelity.value!r}"
                )
            self.draws = load_identified_plant().bootstrap
            randomize = 0.0
        self.randomize = check_scale(randomize, "randomize")
        #: whether every boat carries its own coefficients (randomised or drawn)
        self.per_boat = self.randomize > 0 or bool(self.draws)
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
        self.coef = np.repeat(coef, self.n, axis=0) if self.per_boat else coef
        if self.draws:  # the draws' arrays, formed once: a reset only picks one
            self._draw_coef = np.concatenate(
                [kernels.coefficients(b.params)[0] for b in self.draws]
            )  # (D, 6, K)
            if self._draw_coef.shape[1:] != coef.shape[1:]:
                raise ValueError(
                    f"the identified plant's bootstrap boats have coefficients of shape "
                    f"{self._draw_coef.shape[1:]}, its point estimate {coef.shape[1:]}"
                )
            k = max(len(c) for b in self.draws for c in (b.drag.X_uu, b.drag.N_rr))
            self._draw_drag = np.array(
                [[_padded(b.drag.X_uu, k), _padded(b.drag.N_rr, k)] for b in self.draws]
            )  # (D, 2, K)
            self._draw_gains = np.array([b.calibration.gains for b in self.draws])  # (D, 4, 2)
            self.drag_coef = np.repeat(self._draw_drag[:1], self.n, axis=0)  # per boat
            self.gains = np.repeat(self._draw_gains[:1], self.n, axis=0)
        n = self.n
        self.q = np.zeros((6, n))  # true state, SoA
        self.meas = self.q  # what the agent sees: the true state unless a sensor is on
        self.attitude = np.zeros((n, 2))  # roll, pitch [rad]
        self.l = np.full(n, self.form.l_m)
        self.t = np.zeros(n)
        self.steps = np.zeros(n, dtype=np.int64)
        self.f = np.zeros((4, n))
        self.l_cmd = np.full(n, self.form.l_m)
        self.magnet = np.zeros(n, dtype=np.bool_)
        self.action = np.zeros((n, self.n_act))
        self.prev_action = np.zeros((n, self.n_act))
        names = self.action_names
        self._exp_col = names.index("expansion") if "expansion" in names else -1
        self._mag_col = names.index("magnet") if "magnet" in names else -1
        self.l_mid = np.zeros(n)  # the servos' mean expansion over the step (free form)
        self.servo_step_m = check_positive(servo_rate_m_s, "servo_rate_m_s", "m/s") * self.dt

        self.plant: plant_mod.PlantConfig | None = None
        if self.fidelity is Fidelity.REALISTIC:
            self.plant = plant_mod.PlantConfig.realistic(sea=self.sea, params=self.params)
        elif self.sea is not None:
            self.plant = plant_mod.PlantConfig(
                params=self.params, sea=self.sea, attitude=AttitudeParams(), substeps=5
            )
        elif attitude:  # roll and pitch wanted in calm water too (heel from the thrusters)
            self.plant = plant_mod.PlantConfig(params=self.params, attitude=AttitudeParams())
        self._check_stable()
        self.backend: BatchBackend
        self.use_backend(KernelBackend() if self.plant is None else PlantBackend(self.plant))

    def boat_drag(self) -> QuadraticDrag | None:
        """The plant's drag, per boat where drawn (``randomize="identified"``)."""
        if self.plant is None or not self.draws:
            return None if self.plant is None else self.plant.drag
        return QuadraticDrag(X_uu=self.drag_coef[:, 0], N_rr=self.drag_coef[:, 1])

    def boat_calibration(self) -> ThrustCalibration | None:
        """The thrust calibration, per boat where drawn."""
        thr = None if self.plant is None else self.plant.thrusters
        if thr is None or not self.draws:
            return None if thr is None else thr.calibration
        return ThrustCalibration(gains=self.gains.copy())

    def _check_stable(self) -> None:
        """``dt`` (the plant's sub-step) against the RK4 stability limit of the parameters, over
        the randomisation's range and, with quadratic drag, at full-thrust speed: a
        ``ValueError`` naming the limit (``dynamics.stability``)."""
        plant = self.plant
        boats = [(self.params, None if plant is None else plant.drag)]
        boats += [(b.params, b.drag) for b in self.draws]
        for params, drag in boats:
            check_stable_dt(
                self.dt, params, name="dt", scale=self.randomize,
                substeps=1 if plant is None else plant.substeps, drag=drag,
                force_max_n=float(max(self.f_pos.sum(), self.f_neg.sum())),
            )  # fmt: skip

    def use_backend(self, backend: BatchBackend) -> None:
        """Advance the boats with ``backend`` from now on (the simulated one of the options is
        the default; ``backends.attach_backend`` and ``backend="hardware"`` pass the real
        boat's). Raises ``ValueError`` where the backend cannot drive these boats."""
        if not isinstance(backend, BatchBackend):
            raise ValueError(
                "backend must implement envs.physics.BatchBackend (attach, reset, step, place, "
                f"params_changed, wave_field, close), got {type(backend).__name__}; wrap a "
                "single-boat backends.Backend in backends.env.SingleBoatBackend"
            )
        backend.attach(self)
        self.backend = backend
        self.meas = self.q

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
        if not self.per_boat:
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

        Draw order per boat: parameter factors (with ``randomize``) or the index of the
        identified boat (``randomize="identified"``), then the backend's (its wave
        realisation).
        """
        if l0 is None:
            l0 = np.full(len(idx), self.form.l_m)
        for j, (i, rng) in enumerate(zip(idx, rngs, strict=True)):
            self.q[:, i] = q0[j]
            self.l[i] = l0[j]
            if self.draws:
                k = int(rng.integers(len(self.draws)))
                self.coef[i] = self._draw_coef[k]
                self.drag_coef[i] = self._draw_drag[k]
                self.gains[i] = self._draw_gains[k]
            elif self.randomize > 0:
                boat = self.params.randomize(rng, 1, self.randomize)
                self.coef[i] = kernels.coefficients(boat)[0][0]
        self.l_cmd[idx] = self.l[idx]
        self.magnet[idx] = False
        self.t[idx] = 0.0
        self.steps[idx] = 0
        self.f[:, idx] = 0.0
        self.action[idx] = 0.0
        self.prev_action[idx] = 0.0
        self.attitude[idx] = 0.0
        self.backend.reset(self, np.asarray(idx, dtype=np.int64), rngs)

    def place(self, idx: Any, q: Any, attitude: Any = None) -> None:
        """Put boats ``idx`` at the states ``q (len(idx), 6)`` [m, m, rad, m/s, m/s, rad/s] (and,
        if given, roll and pitch ``(len(idx), 2)`` [rad], at rest) directly; the backend carries
        on from there and the measurement reports it (a sensor's history is not rewritten). The
        task's outputs are the caller's to recompute. Raises ``ValueError`` on a bad state and
        where the backend cannot move its boat (the real one)."""
        idx = np.atleast_1d(np.asarray(idx, dtype=np.int64))
        q = np.asarray(q, dtype=np.float64).reshape(len(idx), -1)
        if q.shape[1] != 6 or not np.isfinite(q).all():
            raise ValueError(f"q must be 6 finite numbers [x, y, psi, u, v, r] per boat, got {q!r}")
        self.q[:, idx] = q.T
        if self.meas is not self.q:
            self.meas[:, idx] = q.T
        if attitude is not None:
            self.attitude[idx] = np.asarray(attitude, dtype=np.float64).reshape(len(idx), 2)
        self.backend.place(self, idx, attitude is not None)

    def params_changed(self) -> None:
        """``coef`` (the per-boat Eq. (18) coefficients) was changed in place (a block carried
        or let go): the backend uses the new ones from the next step."""
        self.backend.params_changed(self)

    # ------------------------------------------------------------------ step
    def apply(
        self,
        action: Any,
        rngs: list[np.random.Generator],
        skip: np.ndarray | None = None,
        tau_ext: np.ndarray | None = None,
    ) -> None:
        """Decode ``action (N, n_act)`` into the command and advance every boat by ``dt``.

        ``skip (N,)`` marks envs about to be reset (next-step autoreset): they are stepped too
        (their result is then overwritten) but draw nothing from their generators.
        ``tau_ext (3, N)`` is a body-frame force [N, N, N m] the task adds over the step (a
        magnet, a contact, a towed block), held constant over it. A non-finite action raises
        ``ValueError`` before anything changes.
        """
        a = check_action_batch(action, self.n, self.n_act, keep_float32=True)
        if decode_actions(
            a, self.f_pos, self.f_neg, self._exp_col, self._mag_col, self.prev_action, self.f,
            self.l_cmd, self.magnet,
        ):  # fmt: skip
            raise non_finite_error(a)
        self.prev_action, self.action = self.action, self.prev_action
        self.backend.step(self, rngs, skip, tau_ext)
        tick(self.t, self.steps, self.dt)

    def advance(
        self,
        rngs: list[np.random.Generator],
        skip: np.ndarray | None = None,
        tau_ext: np.ndarray | None = None,
    ) -> None:
        """Advance every boat by ``dt`` under the command already in ``f`` [N] and ``l_cmd``
        [m] (:meth:`apply` without the decoding: ``backends.SimBackend`` drives it so)."""
        self.backend.step(self, rngs, skip, tau_ext)
        tick(self.t, self.steps, self.dt)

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
        waves = self.backend.wave_field()
        if waves is None:
            return None
        field = waves_mod.WaveField(
            **{name: getattr(waves, name)[i] for name in FIELD_ARRAYS}, depth_m=waves.depth_m
        )
        t = float(self.t[i])
        return lambda x, y: waves_mod.wave_elevation(field, t, x, y)

    def boat_info(self, i: int) -> dict[str, Any]:
        """Boat ``i``'s entries of ``info``: fresh copies of its arrays and Python floats
        (``ndarray.item``, the value ``float()`` gives, without a NumPy scalar in between: this
        runs on every single-env step)."""
        att = self.attitude
        return {
            "q": self.q[:, i].copy(),
            "thrust_n": self.f[:, i].copy(),
            "expansion_m": self.l.item(i),
            "time_s": self.t.item(i),
            "roll_rad": att.item(i, 0),
            "pitch_rad": att.item(i, 1),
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


def _padded(coef: np.ndarray, n: int) -> np.ndarray:
    """Polynomial coefficients (highest order first, at most ``n``) with leading zeros to
    length ``n``: the same polynomial."""
    c = np.asarray(coef, dtype=np.float64)
    return np.concatenate([np.zeros(n - len(c)), c])


def resolve_params(params: Any, fidelity: Fidelity) -> Any:
    """A ``params=`` option with its default filled in and ``"identified"`` resolved: the
    identified boat's parameters for the realistic fidelity, Table II otherwise."""
    if params is None:
        params = IDENTIFIED if fidelity is Fidelity.REALISTIC else "paper"
    if isinstance(params, str) and params == IDENTIFIED:
        return load_identified_plant().params
    return params
