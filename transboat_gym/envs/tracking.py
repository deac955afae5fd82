"""``TransBoat/Tracking-v0``: follow a time-parameterised reference (the paper's Section IV-B).

One batched core (:class:`TrackingCore`) steps ``N`` boats in a few kernel calls; the single env
is that core with ``N = 1`` and the native vector env the same core with ``N = num_envs``, so the
two agree step for step by construction (a test holds them equal).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..dynamics import mechanism
from ..render.scene import Scene
from ..tasks import references as refs
from ..tasks import tracking as task
from ..validation import check_positive, reject_unknown
from .base import CoreEnv, CoreVectorEnv
from .boats import BoatBatch
from .spec import BoatSpec, ObsMode, describe

__all__ = ["TrackingCore", "TrackingEnv", "TrackingVectorEnv"]

DEFAULT_MAX_EPISODE_STEPS = 1000
_RANDOM_PATH_POINTS = 128
_OPTIONS = (
    "trajectory", "form", "sea_state", "fidelity", "dt", "params", "randomize", "speed_mps",
    "reset_noise_m", "reward_weights", "obs_mode", "reference_steps",
)  # fmt: skip


def _weights(value: Any) -> task.TrackingWeights:
    """``reward_weights`` as given: ``None`` (defaults), a ``TrackingWeights`` or a mapping of
    some of its fields (as a YAML config writes it)."""
    if value is None:
        return task.TrackingWeights()
    if isinstance(value, task.TrackingWeights):
        return value
    if isinstance(value, dict):
        fields = tuple(task.TrackingWeights.__dataclass_fields__)
        reject_unknown(value, fields, "reward_weights key")
        return task.TrackingWeights(**{k: float(v) for k, v in value.items()})
    raise ValueError(
        f"reward_weights must be a TrackingWeights or a mapping of its fields, got {value!r}"
    )


class TrackingCore(BoatBatch):
    """``N`` tracking boats as structure-of-arrays; no gymnasium here beyond the arrays.

    See :class:`TrackingEnv` for the meaning of the options.
    """

    def __init__(
        self,
        num_envs: int,
        *,
        trajectory: Any = "square",
        speed_mps: float = refs.DEFAULT_SPEED_MPS,
        reset_noise_m: float = 0.25,
        reward_weights: task.TrackingWeights | None = None,
        **boat_options: Any,
    ) -> None:
        super().__init__(num_envs, **boat_options)
        self.speed = check_positive(speed_mps, "speed_mps", "m/s")
        self.reset_noise = float(reset_noise_m)
        if not (np.isfinite(self.reset_noise) and self.reset_noise >= 0):
            raise ValueError(f"reset_noise_m must be >= 0 m, got {reset_noise_m!r}")
        self.weights = _weights(reward_weights)
        self._consts = task.pack_constants(
            self.weights, refs.POOL_HALF_SIZE_M, mechanism.CONTRACTED_HALF_LENGTH_M
        )
        self.n_obs = len(task.TRACKING_OBS) + self.n_act

        self.random_paths = isinstance(trajectory, str) and trajectory == "random"
        if self.random_paths:
            self.bank = task.ReferenceBank(self.n, _RANDOM_PATH_POINTS)
            self.slot = np.arange(self.n, dtype=np.int64)
        else:
            ref = (
                trajectory
                if isinstance(trajectory, refs.Reference)
                else refs.make_reference(trajectory, speed_mps=self.speed)
            )
            self.bank = task.ReferenceBank(1, len(ref.points))
            self.bank.set(0, ref)
            self.slot = np.zeros(self.n, dtype=np.int64)

        n = self.n
        self.obs = np.zeros((n, self.n_obs))
        self.terms = np.zeros((n, len(task.TRACKING_TERMS)))
        self.reward = np.zeros(n)
        self.terminated = np.zeros(n, dtype=np.bool_)
        self.err = np.zeros(n)
        self._obs_bounds = task.pack_bounds(task.OBS_LOW, task.OBS_HIGH)
        self.obs_low, self.obs_high = self._obs_bounds

    #: the controller observation carries a reference window (``envs.spec``)
    has_reference = True

    def boat_spec(self, mode: ObsMode, reference_steps: int) -> BoatSpec:
        """The static description (``envs.spec.BoatSpec``); the path when it is fixed."""
        path = None if self.random_paths else self.reference(0)
        return describe(
            self, "tracking", task.TRACKING_OBS, mode, reference_steps, {"reference": path}
        )

    def reference(self, i: int) -> refs.Reference:
        ref = self.bank.refs[self.slot[i]]
        assert ref is not None
        return ref

    # ------------------------------------------------------------------ reset and step
    def reset_envs(
        self,
        idx: np.ndarray,
        rngs: list[np.random.Generator],
        q0: np.ndarray | None = None,
        l0: np.ndarray | None = None,
    ) -> None:
        """Reset envs ``idx``, each drawing from its own generator (same draws as a single env).

        Draw order per env: its random path (``trajectory="random"``), its start pose, then the
        boat's own draws (:meth:`BoatBatch.reset_boats`). ``q0 (len(idx), 6)`` and ``l0
        (len(idx),)``, if given, put the boats there instead of the drawn start (drawn all the
        same).
        """
        drawn = np.zeros((len(idx), 6))
        for j, (i, rng) in enumerate(zip(idx, rngs, strict=True)):
            if self.random_paths:
                path = refs.random_smooth(
                    rng, n_points=_RANDOM_PATH_POINTS, max_radius_m=1.6, speed_mps=self.speed
                )
                self.bank.set(i, path)
            start = self.reference(i).state(0.0)
            noise = rng.uniform(-1.0, 1.0, 3) * np.array([self.reset_noise, self.reset_noise, 0.2])
            drawn[j, :3] = start[:3] + noise
        self.reset_boats(idx, rngs, drawn if q0 is None else q0, l0)
        self._outputs()

    def _outputs(self) -> None:
        b = self.bank
        task.tracking_outputs(
            self.meas, self.q, self.l, self.t, b.path, b.meta, self.slot, self.action,
            self.prev_action, 4, self._consts, self._obs_bounds, self.obs, self.terms,
            self.reward, self.terminated, self.err,
        )  # fmt: skip

    def step(
        self, action: Any, rngs: list[np.random.Generator], skip: np.ndarray | None = None
    ) -> None:
        self.apply(action, rngs, skip)
        self._outputs()

    # ------------------------------------------------------------------ info
    def scene(self, i: int) -> Scene:
        ref = self.reference(i)
        return Scene(
            time_s=float(self.t[i]),
            boats=(self.boat_view(i),),
            reference_path=np.asarray(ref.points),
            reference_closed=ref.closed,
            reference_point=ref.position(float(self.t[i])),
            wave_elevation=self.wave_elevation_fn(i),
            text=(
                f"Tracking ({ref.name})",
                f"error {self.err[i]:.3f} m",
                f"reward {self.reward[i]:+.3f}",
            ),
        )

    def info(self, i: int) -> dict[str, Any]:
        out = self.boat_info(i)
        out["position_error_m"] = self.err.item(i)
        out["reward_terms"] = task.terms_by_name(self.terms[i].tolist())
        return out

    def infos(self) -> dict[str, Any]:
        out = self.boat_infos()
        out["position_error_m"] = self.err.copy()
        out["reward_terms"] = {
            k: self.terms[:, j].copy() for j, k in enumerate(task.TRACKING_TERMS)
        }
        return out


class TrackingEnv(CoreEnv):
    """Trajectory tracking with the TransBoat.

    ## Description
    The boat follows a reference point that moves along a path at constant speed, as in the
    paper's tracking experiment (circle, square, hourglass in a 6 m x 6 m pool), with the paper's
    3-DOF model (Table II) by default.

    ## Action Space
    ``Box(-1, 1, (4,))``, or ``(5,)`` with ``form="free"``:

    =====  ==========================================================  ==========
    index  action                                                      unit
    =====  ==========================================================  ==========
    0-3    thrusters 1-4 (stern, starboard, bow, port); ``+-1`` is      fraction
           full forward / reverse thrust of that thruster (its
           measured plateau, about 16-19 N)
    4      expansion command, ``[-1, 1] -> [0, 0.5]`` m, followed at     fraction
           the servo's rate (0.1 m/s)
    =====  ==========================================================  ==========

    Actions outside ``[-1, 1]`` are clipped to it; NaN/inf raise ``ValueError``.

    ## Observation Space
    ``Box`` float32 of ``len(TRACKING_OBS) + n_actions`` entries, documented in
    :mod:`transboat_gym.tasks.tracking` (reference error, lookahead, heading error and velocities
    in the body frame, expansion, last action). Clipped to its finite bounds.

    ## Rewards
    Sum of ``position``, ``heading``, ``effort``, ``smoothness`` and ``wall`` terms (see
    :mod:`transboat_gym.tasks.tracking`); ``info["reward_terms"]`` holds each.

    ## Episode End
    Terminated when the hull touches the pool wall; truncated after ``max_episode_steps``
    (default 1000 steps = 100 s).
    A step whose new state is not finite (forces or velocities far beyond the physical) is no
    episode end but an error, ``dynamics.NonFiniteStateError`` (a ``ValueError``); reset the
    env after it. ``dt`` is checked at construction against the RK4 stability limit.

    ## Arguments
    ``trajectory``: ``circle | square | hourglass | random`` or a ``(K, 2)`` waypoint array;
    ``form``: ``contracted | expanded | free`` or an expansion in m; ``sea_state``: ``calm``;
    ``fidelity``: ``paper``; ``dt``: control step [s] (0.1); ``params``: ``paper`` (Table II),
    ``identified`` (the boat identified on the lab's takes) or a JSON path (default: the
    fidelity's); ``randomize``: relative scale of per-episode parameter randomisation, in
    [0, 0.5] (0), or ``identified`` (``fidelity="realistic"``: a boat of the identification's
    bootstrap per episode);
    ``speed_mps``: reference speed (0.15); ``reset_noise_m`` (0.25); ``reward_weights``;
    ``obs_mode``: ``task`` (the Box above) or ``controller`` (a Dict of it and the measured state,
    clock, expansion and the reference window, ``transboat_gym.envs.spec``); ``reference_steps``:
    the controller observation's window ``K`` (20 control steps).

    ## Starting State
    At rest at the reference's start, ``+-reset_noise_m`` in ``x`` and ``y`` and ``+-0.2`` rad
    in heading (uniform).
    ``reset(seed=s, options={"q0": [x, y, psi, u, v, r], "expansion_m": l})`` starts the
    episode at that state [m, m, rad, m/s, m/s, rad/s] and expansion [m] (the free form's; a
    fixed form takes only its own) instead, after the same draws, with the observation and info
    of that start; the native vector env takes ``q0 (num_envs, 6)`` and ``expansion_m`` a
    number or ``(num_envs,)``. Other reset options raise and list these.

    ## Version History
    * v0: initial release.
    """

    core_class = TrackingCore
    options = _OPTIONS


class TrackingVectorEnv(CoreVectorEnv):
    """``num_envs`` tracking boats stepped in one batched kernel call (native vector env).

    Takes the options of :class:`TrackingEnv` plus ``max_episode_steps`` and ``autoreset_mode``
    (see :class:`~.base.CoreVectorEnv`).
    """

    core_class = TrackingCore
    options = _OPTIONS
    default_max_episode_steps = DEFAULT_MAX_EPISODE_STEPS
