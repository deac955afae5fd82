"""``TransBoat/Docking-v0``: dock the boat's magnet to a dock beside the pool (the paper's
Section V-C docking experiment).

One batched core (:class:`DockingCore`) steps ``N`` boats in a few kernel calls: the magnet's
pull (``tasks.docking.magnet_wrench``) enters the physics as ``tau_ext`` through
:meth:`BoatBatch.apply`; capture, contact, reward and the observation are
``tasks.docking``'s kernels. The single env is that core with ``N = 1`` and the native vector
env the same core with ``N = num_envs``, so the two agree step for step (a test holds them
equal).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from ..dynamics import mechanism
from ..dynamics.hull import HULL
from ..render.scene import DockView, Scene
from ..tasks import docking as task
from ..tasks.references import POOL_HALF_SIZE_M
from .actions import check_action_batch
from .base import CoreEnv, CoreVectorEnv
from .boats import BoatBatch
from .spec import BoatSpec, ObsMode, describe

__all__ = ["DockingCore", "DockingEnv", "DockingVectorEnv"]

DEFAULT_MAX_EPISODE_STEPS = 3000
_HULL_HALF0 = mechanism.CONTRACTED_HALF_LENGTH_M
_OPTIONS = (
    "form", "sea_state", "fidelity", "dt", "params", "randomize", "attitude", "docking",
    "reward_weights", "obs_mode",
)  # fmt: skip
_GEOM = ("gap_m", "lateral_offset_m", "closing_speed_mps", "vertical_offset_m")
_GEOM_COLS = (0, 1, 4, 5)  # of tasks.docking.docking_observe's geom; 2, 3: cos, sin of the yaw


class DockingCore(BoatBatch):
    """``N`` docking boats as structure-of-arrays; no gymnasium here beyond the arrays.

    See :class:`DockingEnv` for the meaning of the options.
    """

    def __init__(
        self,
        num_envs: int,
        *,
        attitude: bool = True,
        docking: task.DockingParams | None = None,
        reward_weights: task.DockingWeights | None = None,
        **boat_options: Any,
    ) -> None:
        if not isinstance(attitude, (bool, np.bool_)):
            raise ValueError(f"attitude must be True or False, got {attitude!r}")
        super().__init__(
            num_envs, extra_actions=("magnet",), attitude=bool(attitude), **boat_options
        )
        self.docking = task.DockingParams() if docking is None else docking
        if not isinstance(self.docking, task.DockingParams):
            raise ValueError(
                f"docking must be a tasks.docking.DockingParams, got {type(docking).__name__}"
            )
        self.weights = task.DockingWeights() if reward_weights is None else reward_weights
        if not isinstance(self.weights, task.DockingWeights):
            raise ValueError(
                "reward_weights must be a tasks.docking.DockingWeights, "
                f"got {type(reward_weights).__name__}"
            )
        self._w = self.weights.as_array()
        # the interface's arm a = l + L0 + offset; the other outriggers' tips at l + L0 + r/2
        self._P = self.docking.pack(self.L0, HULL.outrigger_radial_m / 2)
        self.mag_col = self.n_act - 1
        self.n_obs = len(task.DOCKING_OBS) + self.n_act

        n = self.n
        self.obs = np.zeros((n, self.n_obs))
        self.terms = np.zeros((n, len(task.DOCKING_TERMS)))
        self.reward = np.zeros(n)
        self.terminated = np.zeros(n, dtype=np.bool_)
        # the per-env task state, one record per env (tasks.docking.DOCKING_STATE), passed to
        # the kernels as one argument; the attributes below are views of its fields (not copies)
        self.state = np.zeros(n, dtype=task.DOCKING_STATE)
        self.phase = self.state["phase"]
        self.docked = self.state["docked"]
        self.retries = self.state["retries"]
        self.touching = self.state["touching"]
        self.hold = self.state["hold"]  # (N, 3)
        self.potential = self.state["potential"]  # (N, 2)
        self.geom = np.zeros((n, 6))
        self.r0 = np.zeros((n, 3))
        self._tau = np.zeros((3, n))
        self._closing0 = np.zeros(n)
        self.obs_low = task.OBS_LOW.astype(np.float64)
        self.obs_high = task.OBS_HIGH.astype(np.float64)

    def boat_spec(self, mode: ObsMode, reference_steps: int) -> BoatSpec:
        """The static description (``envs.spec.BoatSpec``): the dock's geometry."""
        return describe(self, "docking", task.DOCKING_OBS, mode, 0, {"docking": self.docking})

    def waypoints(self, i: int) -> np.ndarray:
        """R0, R1, R2 ``(3, 3)`` ``[x, y, psi]`` of env ``i`` at its current expansion."""
        return np.vstack([self.r0[i], task.waypoints(self.l[i], self.docking, self.L0)])

    # ------------------------------------------------------------------ reset and step
    def reset_envs(
        self,
        idx: np.ndarray,
        rngs: list[np.random.Generator],
        q0: np.ndarray | None = None,
        l0: np.ndarray | None = None,
    ) -> None:
        """Reset envs ``idx``, each drawing from its own generator (same draws as a single env).

        Draw order per env: its start pose R0 (``tasks.docking.sample_start``), then the boat's
        own draws (:meth:`BoatBatch.reset_boats`). ``q0 (len(idx), 6)`` and ``l0 (len(idx),)``,
        if given, put the boats there instead of the drawn start (drawn all the same; R0 is then
        the given pose).
        """
        drawn = np.zeros((len(idx), 6))
        for j, (i, rng) in enumerate(zip(idx, rngs, strict=True)):
            self.r0[i] = task.sample_start(
                rng, self.form.l_m, self.docking, self.L0, POOL_HALF_SIZE_M, _HULL_HALF0
            )
            drawn[j, :3] = self.r0[i]
        idx = np.asarray(idx, dtype=np.int64)
        if q0 is not None:
            self.r0[idx] = q0[:, :3]
        self.reset_boats(idx, rngs, drawn if q0 is None else q0, l0)
        task.docking_reset(
            idx, self.q, self.l, self._P, self.state, self.terms, self.reward, self.terminated
        )
        self._observe()

    def step(
        self, action: Any, rngs: list[np.random.Generator], skip: np.ndarray | None = None
    ) -> None:
        a = check_action_batch(action, self.n, self.n_act)
        pulled = task.magnet_wrench(
            self.q, self.l, self.attitude, a, self.mag_col, self.docked, self._P, self._tau,
            self._closing0,
        )  # fmt: skip
        # no pull anywhere: the fast paper kernel (bit-equal to the tau_ext one with zeros)
        self.apply(a, rngs, skip, self._tau if pulled else None)
        task.docking_transition(  # a capture, bounce or hold moves q in place: the owner's
            self.q, self.l, self.attitude, self.action, self._closing0, 4, self.mag_col, self._P,
            self._w, POOL_HALF_SIZE_M, _HULL_HALF0, self.state, self.terms, self.reward,
            self.terminated,
        )  # fmt: skip
        self._observe()

    def place_boat(self, i: int, q: Any, attitude: Any = None) -> None:
        """Put boat ``i`` at the state ``q (6,)`` [m, m, rad, m/s, m/s, rad/s] (and, if given,
        roll and pitch ``(2,)`` [rad], at rest) directly, mid-episode, for tests and scripted
        scenarios (:meth:`BoatBatch.place`); the plant, the measurement (a sensor's history is
        not rewritten), the observation and the reward's potential follow. The task's phase,
        retries and docked flag are kept. To start an episode somewhere, use the reset option
        ``q0`` instead."""
        q = np.asarray(q, dtype=np.float64)
        if q.shape != (6,) or not np.isfinite(q).all():
            raise ValueError(f"q must be 6 finite numbers [x, y, psi, u, v, r], got {q!r}")
        idx = np.array([i], dtype=np.int64)
        self.place(idx, q[None], None if attitude is None else np.reshape(attitude, (1, 2)))
        keep = self.phase[i], self.docked[i], self.retries[i]
        task.docking_reset(
            idx, self.q, self.l, self._P, self.state, self.terms, self.reward, self.terminated
        )
        self.phase[i], self.docked[i], self.retries[i] = keep
        self._observe()

    def _observe(self) -> None:
        task.docking_observe(
            self.meas, self.q, self.l, self.attitude, self.action, self.mag_col, self.phase,
            self._P, self.obs_low, self.obs_high, self.obs, self.geom,
        )  # fmt: skip

    # ------------------------------------------------------------------ info
    def scene(self, i: int) -> Scene:
        d = self.docking
        magnet = bool(self.action[i, self.mag_col] > 0)
        boat = dataclasses.replace(self.boat_view(i), magnet_on=magnet, docked=bool(self.docked[i]))
        status = "docked" if self.docked[i] else ("to R1", "to R2")[min(int(self.phase[i]), 1)]
        return Scene(
            time_s=float(self.t[i]),
            boats=(boat,),
            targets=self.waypoints(i),
            docks=(DockView(np.array([d.dock_x_m, d.dock_y_m, d.dock_heading_rad]), "dock"),),
            wave_elevation=self.wave_elevation_fn(i),
            text=(
                f"Docking ({status}, retries {int(self.retries[i])})",
                f"gap {self.geom[i, 0]:+.3f} m, lateral {self.geom[i, 1]:+.3f} m",
                f"reward {self.reward[i]:+.3f}",
            ),
        )

    def info(self, i: int) -> dict[str, Any]:
        out = self.boat_info(i)
        out["docked"] = bool(self.docked[i])
        out["retries"] = int(self.retries[i])
        out["phase"] = int(self.phase[i])
        out["magnet_on"] = bool(self.action[i, self.mag_col] > 0)
        for j, k in zip(_GEOM_COLS, _GEOM, strict=True):
            out[k] = float(self.geom[i, j])
        out["yaw_error_rad"] = float(np.arctan2(self.geom[i, 3], self.geom[i, 2]))
        out["reward_terms"] = dict(zip(task.DOCKING_TERMS, self.terms[i].tolist(), strict=True))
        return out

    def infos(self) -> dict[str, Any]:
        out = self.boat_infos()
        out["docked"] = self.docked.copy()
        out["retries"] = self.retries.copy()
        out["phase"] = self.phase.copy()
        out["magnet_on"] = self.action[:, self.mag_col] > 0
        for j, k in zip(_GEOM_COLS, _GEOM, strict=True):
            out[k] = self.geom[:, j].copy()
        out["yaw_error_rad"] = np.arctan2(self.geom[:, 3], self.geom[:, 2])
        out["reward_terms"] = {k: self.terms[:, j].copy() for j, k in enumerate(task.DOCKING_TERMS)}
        return out


class DockingEnv(CoreEnv):
    """Docking the TransBoat's magnet to a dock beside the pool.

    ## Description
    As in the paper's docking experiment (6 m x 6 m pool, a docking system fixed beside it),
    the boat starts at a random pose R0, reaches the preparation pose R1 0.4 m in front of the
    dock, then R2, where its interface (the switchable magnet on the bow outrigger, at
    ``L + 0.22`` m from the centre, ``L = l + 0.4435``) touches the dock's face. With the magnet
    on, the magnet pulls within a few cm and the connection is made when the interface lies
    inside the elastic damper's envelope (gap <= 4 cm, lateral <= 2.5 cm, yaw within +-45 deg,
    the faces' vertical misalignment from pitch within 2.5 cm, closing speed <= 0.15 m/s); a
    contact outside it bounces off (restitution 0.3) and the boat may retry. The dock's face is
    at ``x = 2.6`` m facing the pool centre by default. Paper model (Table II) by default,
    with roll and pitch (thrust heel in calm water, waves with ``sea_state="turbulent"``).
    Model and sources: ``docs/design/docking.md``.

    ## Action Space
    ``Box(-1, 1, (5,))``, or ``(6,)`` with ``form="free"``:

    =====  ==========================================================  ==========
    index  action                                                      unit
    =====  ==========================================================  ==========
    0-3    thrusters 1-4 (stern, starboard, bow, port); ``+-1`` is      fraction
           full forward / reverse thrust of that thruster (its
           measured plateau, about 16-19 N)
    4      (``form="free"`` only) expansion command, ``[-1, 1] ->       fraction
           [0, 0.5]`` m, followed at the servo's rate (0.1 m/s)
    last   magnet: on for ``> 0``, off otherwise                        -
    =====  ==========================================================  ==========

    Actions outside ``[-1, 1]`` are clipped to it; NaN/inf raise ``ValueError``.

    ## Observation Space
    ``Box`` float32 of ``len(DOCKING_OBS) + n_actions`` entries, documented in
    :mod:`transboat_gym.tasks.docking`: the current target (R1, then R2) in the body frame
    [m]; the dock's face relative to the interface: gap [m], lateral offset [m], sin/cos of
    the yaw error, closing speed [m/s]; ``u, v, r`` [m/s, rad/s]; roll, pitch [rad];
    expansion [m]; magnet (0/1); the phase one-hot; the last action. Clipped to finite bounds.

    ## Rewards
    Sum of ``progress`` and ``alignment`` (potential differences: distance to go via R1 [m],
    ``1 - cos`` yaw error), ``effort``, ``time``, ``bounce``, ``wall`` and ``success`` (see
    :mod:`transboat_gym.tasks.docking`); ``info["reward_terms"]`` holds each.

    ## Episode End
    Terminated on capture (success, ``info["docked"]``) or when the hull touches the pool wall;
    truncated after ``max_episode_steps`` (default 3000 steps = 300 s; the paper's mean docking
    times are 96-135 s in waves).
    A step whose new state is not finite (forces or velocities far beyond the physical) is no
    episode end but an error, ``dynamics.NonFiniteStateError`` (a ``ValueError``); reset the
    env after it. ``dt`` is checked at construction against the RK4 stability limit.

    ## Arguments
    ``form``: ``contracted | expanded | free`` or an expansion in m; ``sea_state``: ``calm |
    turbulent`` or a wave object; ``fidelity``: ``paper | realistic``; ``dt``: control step [s]
    (0.1); ``params``: ``paper`` (Table II), ``identified`` or a JSON path (default: the
    fidelity's); ``randomize``: relative scale of per-episode parameter randomisation, in [0,
    0.5] (0), or ``identified`` (realistic: a bootstrap boat per episode); ``attitude``:
    simulate roll and pitch in calm water with the paper model too (True; False keeps them 0
    there and halves the step's cost; they are always on with waves or
    ``fidelity="realistic"``); ``docking``: a ``tasks.docking.DockingParams`` (dock pose, damper
    envelope, magnet, contact, start distribution); ``reward_weights``: a
    ``tasks.docking.DockingWeights``; ``obs_mode``: ``task`` (the Box above) or ``controller``
    (a Dict of it and the measured state, clock and expansion, ``transboat_gym.envs.spec``).

    Info: ``docked``, ``retries``, ``phase`` (0 to R1, 1 to R2, 2 docked), ``magnet_on``,
    ``time_s``, ``q``, ``thrust_n``, ``expansion_m``, ``roll_rad``, ``pitch_rad``, ``gap_m``,
    ``lateral_offset_m``, ``yaw_error_rad``, ``closing_speed_mps``, ``vertical_offset_m``,
    ``reward_terms`` (SI units).

    ## Starting State
    At rest at the random pose R0 (``tasks.docking.sample_start``).
    ``reset(seed=s, options={"q0": [x, y, psi, u, v, r], "expansion_m": l})`` starts the
    episode at that state [m, m, rad, m/s, m/s, rad/s] and expansion [m] (the free form's; a
    fixed form takes only its own) instead, after the same draws, with the observation and info
    of that start; the native vector env takes ``q0 (num_envs, 6)`` and ``expansion_m`` a
    number or ``(num_envs,)``. Other reset options raise and list these. With ``q0``, R0 is
    the given pose.

    ## Version History
    * v0: initial release.
    """

    core_class = DockingCore
    options = _OPTIONS

    def place_boat(self, q: Any, attitude: Any = None) -> tuple[Any, dict[str, Any]]:
        """Put the boat at the state ``q (6,)`` [m, m, rad, m/s, m/s, rad/s] (and, if given,
        roll and pitch ``(2,)`` [rad], at rest) mid-episode, for scripted scenarios
        (:meth:`DockingCore.place_boat`: the phase, retries and docked flag are kept, the
        reward's potential restarts there). Returns the observation and info of that state, as
        ``reset`` does. To start an episode somewhere, use the reset option ``q0``. Raises
        ``ValueError`` on a bad state, and on hardware (the real boat cannot be moved)."""
        if not self._rngs:
            raise RuntimeError("call reset() before place_boat()")
        self.core.place_boat(0, q, attitude)
        return self._observer.one(0), self.core.info(0)


class DockingVectorEnv(CoreVectorEnv):
    """``num_envs`` docking boats stepped in one batched kernel call (native vector env).

    Takes the options of :class:`DockingEnv` plus ``max_episode_steps`` and ``autoreset_mode``
    (see :class:`~.base.CoreVectorEnv`).
    """

    core_class = DockingCore
    options = _OPTIONS
    default_max_episode_steps = DEFAULT_MAX_EPISODE_STEPS
