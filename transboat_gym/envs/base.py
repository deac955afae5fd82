"""Gymnasium wiring shared by every TransBoat env: a single env and a native vector env over one
batched task core.

A task core (e.g. ``TrackingCore``) is a :class:`~.boats.BoatBatch` that adds its task and
exposes: ``spaces()``, ``reset_envs(idx, rngs, q0=None, l0=None)``, ``step(action, rngs, skip)``,
the arrays
``obs (N, O)``, ``reward (N,)``, ``terminated (N,)``, ``info(i)``, ``infos()`` and
``scene(i, text)`` for rendering. :class:`CoreEnv` runs it with ``N = 1`` and
:class:`CoreVectorEnv` with ``N = num_envs``; env ``i`` of ``reset(seed=s)`` draws from the same
generator as a single env reset with ``seed=s + i``, so the two agree step for step.

Reset options (both envs): ``q0``, the boat's start state ``[x, y, psi, u, v, r]`` [m, m, rad,
m/s, m/s, rad/s] (``(6,)``, or ``(num_envs, 6)`` on the vector env), and ``expansion_m``, its
expansion [m] (a number, or ``(num_envs,)``; the free form's, or the fixed form's own value).
They place the boats exactly, after the episode's own draws (made all the same, so every other
draw of the episode is as without them), and the task's outputs (observation, info) are those
of that start. They apply to this reset only (autoresets draw as usual).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector.utils import batch_space

from ..validation import check_positive, reject_unknown
from .spec import BoatSpec, ObsMode, controller_space, parse_obs_mode

if TYPE_CHECKING:
    from ..render.scene import Scene

#: The options ``reset(options=...)`` takes.
RESET_OPTIONS = ("q0", "expansion_m")

__all__ = ["CoreEnv", "CoreVectorEnv"]

#: The observation's dtype, as an object: ``astype`` takes it faster than the ``np.float32`` type.
_F32 = np.dtype(np.float32)

_AUTORESET = {
    "next_step": gym.vector.AutoresetMode.NEXT_STEP,
    "same_step": gym.vector.AutoresetMode.SAME_STEP,
}


def _split_obs_mode(kwargs: dict[str, Any], core_class: type) -> tuple[ObsMode, int]:
    """Pop ``obs_mode`` (``task`` | ``controller``) and, where the task has a reference
    (tracking), ``reference_steps`` (the controller observation's window, default 20)."""
    mode = parse_obs_mode(kwargs.pop("obs_mode", ObsMode.TASK))
    if not getattr(core_class, "has_reference", False):
        return mode, 0
    steps = kwargs.pop("reference_steps", None)
    if steps is None:
        return mode, (DEFAULT_REFERENCE_STEPS if mode is ObsMode.CONTROLLER else 0)
    steps = check_positive(steps, "reference_steps", "control steps", integer=True)
    if mode is not ObsMode.CONTROLLER:
        raise ValueError("reference_steps is the window of obs_mode='controller'; pass both")
    return mode, steps


class _Observer:
    """The observation of envs ``idx`` from a task core: the task's ``Box`` rows, or the
    controller ``Dict`` (``envs.spec``)."""

    def __init__(self, core: Any, mode: ObsMode, reference_steps: int) -> None:
        self.core, self.mode, self.k = core, mode, reference_steps
        self.controller = mode is ObsMode.CONTROLLER
        self._ticks = np.arange(reference_steps + 1) * float(core.dt)

    def spec(self) -> BoatSpec:
        return self.core.boat_spec(self.mode, self.k)

    def space(self, task_space: gym.spaces.Box) -> gym.spaces.Space:
        return controller_space(task_space, self.k) if self.controller else task_space

    def rows(self, idx: np.ndarray | None = None) -> Any:
        """Envs ``idx`` (``None``: all) as a batch."""
        core = self.core
        sel = slice(None) if idx is None else idx
        task = core.obs[sel].astype(_F32)
        if not self.controller:
            return task
        out = {
            "task": task,
            "q": np.array(core.meas[:, sel].T, dtype=np.float64, order="C"),
            "time_s": np.array(core.t[sel], dtype=np.float64)[:, None],
            "expansion": np.array(core.l[sel], dtype=np.float64)[:, None],
        }
        if self.k:
            envs = range(core.n) if idx is None else idx
            out["reference"] = np.stack(
                [core.reference(int(i)).state(float(core.t[i]) + self._ticks) for i in envs]
            )
        return out

    def one(self, i: int) -> Any:
        if not self.controller:
            return self.core.obs[i].astype(_F32)  # a fresh array, the caller's
        return {key: value[0] for key, value in self.rows(np.array([i])).items()}


def _split_render_mode(
    kwargs: dict[str, Any], allowed: tuple[str, ...], modes: list[str]
) -> tuple[dict[str, Any], str | None]:
    reject_unknown(kwargs, (*allowed, "render_mode"), "option")
    render_mode = kwargs.pop("render_mode", None)
    if render_mode is not None and render_mode not in modes:
        raise ValueError(f"render_mode must be one of {modes}, got {render_mode!r}")
    return kwargs, render_mode


#: The controller observation's default reference window (the NMPC's default horizon).
DEFAULT_REFERENCE_STEPS = 20

#: The values of the single envs' ``backend`` option (``transboat_gym.backends.BACKENDS``).
BACKENDS = ("sim", "hardware")


def _split_backend(kwargs: dict[str, Any]) -> tuple[dict[str, Any], Any]:
    """Pop ``backend`` (``sim`` | ``hardware``) and ``config``; for ``hardware`` load the boat
    config and merge its ``env`` section under the given options. Returns the options and the
    hardware config (``None`` for ``sim``)."""
    backend = kwargs.pop("backend", "sim")
    config = kwargs.pop("config", None)
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {', '.join(BACKENDS)}, got {backend!r}")
    if backend == "sim":
        if config is not None:
            raise ValueError("config= is the boat file of backend='hardware'; the sim takes none")
        return kwargs, None
    if config is None:
        raise ValueError("backend='hardware' needs config= (a boat.yaml path or a mapping)")
    from ..backends.hardware.config import load_config

    cfg = load_config(config)
    for bad in ("backend", "config"):
        if bad in cfg.env:
            raise ValueError(f"{bad!r} cannot be given inside the env options of a boat config")
    return {**cfg.env, **kwargs}, cfg


def _start_options(
    options: dict[str, Any] | None, core: Any
) -> tuple[np.ndarray | None, np.ndarray | None]:
    """The reset options ``q0`` and ``expansion_m`` as ``(N, 6)`` and ``(N,)`` arrays (``None``
    where not given), checked; an unknown option raises listing the valid ones."""
    if not options:
        return None, None
    reject_unknown(options, RESET_OPTIONS, "reset option")
    n = core.n
    q0 = l0 = None
    if options.get("q0") is not None:
        try:
            q0 = np.array(options["q0"], dtype=np.float64)
        except (TypeError, ValueError):
            q0 = np.full(1, np.nan)
        if q0.shape == (6,) and n == 1:
            q0 = q0.reshape(1, 6)
        want = "(6,)" if n == 1 else f"({n}, 6)"
        if q0.shape != (n, 6) or not np.isfinite(q0).all():
            raise ValueError(
                f"reset option q0 must be {want} finite numbers [x, y, psi, u, v, r] in "
                f"[m, m, rad, m/s, m/s, rad/s], got {options['q0']!r}"
            )
    if options.get("expansion_m") is not None:
        try:
            l0 = np.array(np.broadcast_to(options["expansion_m"], (n,)), dtype=np.float64)
        except (TypeError, ValueError):
            l0 = np.full(n, np.nan)
        lo, hi = core.params.l_min_m, core.params.l_max_m
        fixed = not core.form.free
        if not (np.isfinite(l0).all() and (l0 >= lo).all() and (l0 <= hi).all()) or (
            fixed and (l0 != core.form.l_m).any()
        ):
            allowed = f"{core.form.l_m} m (the form's)" if fixed else f"in [{lo}, {hi}] m"
            raise ValueError(
                f"reset option expansion_m must be {allowed}"
                f"{'' if n == 1 else f', a number or ({n},)'}, got {options['expansion_m']!r}"
            )
    return q0, l0


class CoreEnv(gym.Env[np.ndarray, np.ndarray]):
    """A single env over a task core with ``N = 1``. Subclasses set ``core_class`` and
    ``options`` (the keyword names the core takes).

    ``backend="sim"`` (default) steps the batched model; ``backend="hardware",
    config="boat.yaml"`` drives the real boat (or its digital twin) through
    :class:`~transboat_gym.backends.hardware.HardwareBackend`: the task (observation, reward,
    termination, info) runs unchanged on what the backend measures (``docs/design/hardware.md``);
    :attr:`backend` is then that ``HardwareBackend`` (``None`` in simulation). On hardware
    ``fidelity`` defaults to ``"realistic"``: the ``boat_spec`` controllers predict with is the
    boat identified on the lab's takes (``fidelity="paper"`` for Table II).

    ``reset(seed=..., options={"q0": [x, y, psi, u, v, r], "expansion_m": l})`` starts the
    episode at that state (see the module docstring; on hardware the boat stays where it is).
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["human", "rgb_array"], "render_fps": 10}
    core_class: ClassVar[type]
    options: ClassVar[tuple[str, ...]]

    def __init__(self, **kwargs: Any) -> None:
        kwargs = dict(kwargs)
        clock = kwargs.pop("clock", None)  # the hardware path's time (a VirtualClock in tests)
        kwargs, hw_config = _split_backend(kwargs)
        if clock is not None and hw_config is None:
            raise ValueError("clock= is for backend='hardware'; the sim has no clock")
        if hw_config is not None and "fidelity" in self.options:
            # the real boat: its spec (what controllers predict with) is the identified boat
            kwargs.setdefault("fidelity", "realistic")
        options, self.render_mode = _split_render_mode(
            kwargs, self.options, self.metadata["render_modes"]
        )
        mode, steps = _split_obs_mode(options, self.core_class)
        self.core = self.core_class(1, **options)
        self._observer = _Observer(self.core, mode, steps)
        #: The boat and the task as a controller may know them (``envs.spec.BoatSpec``).
        self.boat_spec: BoatSpec = self._observer.spec()
        task_space, self.action_space = self.core.spaces()
        self.observation_space = self._observer.space(task_space)
        self._renderer: Any = None
        self._rngs: list[np.random.Generator] = []
        self.backend: Any = None
        if hw_config is not None:
            from ..backends.env import SingleBoatBackend
            from ..backends.hardware.backend import HardwareBackend

            extra = {} if clock is None else {"clock": clock}
            self.backend = HardwareBackend(hw_config, dt=float(self.core.dt), **extra)
            try:
                self.core.use_backend(SingleBoatBackend(self.backend))
            except BaseException:
                self.backend.close()
                raise

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        q0, l0 = _start_options(options, self.core)
        super().reset(seed=seed)
        self._rngs = [self.np_random]
        self.core.reset_envs(np.zeros(1, dtype=np.int64), self._rngs, q0, l0)
        return self._observer.one(0), self.core.info(0)

    def step(self, action: Any):
        if not self._rngs:
            raise RuntimeError("call reset() before step()")
        core = self.core
        core.step(action, self._rngs, None)
        return (
            self._observer.one(0),
            core.reward.item(0),  # a Python float / bool, as float() / bool() give
            core.terminated.item(0),
            False,
            core.info(0),
        )

    def render(self):
        if self.render_mode is None:
            gym.logger.warn(
                "render() called without a render_mode; pass render_mode='rgb_array' or 'human'"
            )
            return None
        from ..render import Renderer

        if self._renderer is None:
            self._renderer = Renderer(
                self.render_mode, fps=self.metadata["render_fps"], params=self.core.params
            )
        return self._renderer.render(self.core.scene(0))

    def scene(self) -> Scene:
        """The current frame as a :class:`~transboat_gym.render.Scene` (what :meth:`render`
        draws: the boat, the task's targets, docks, blocks and slots, the waves), for a viewer
        or a check of one's own; needs no ``render_mode`` and no pygame."""
        if not self._rngs:
            raise RuntimeError("call reset() before scene()")
        return self.core.scene(0)

    def close(self):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        self.core.backend.close()  # on hardware: neutral thrust, disarm, release the links


class CoreVectorEnv(gym.vector.VectorEnv):
    """``num_envs`` envs stepped by one batched core (native vector env).

    Takes the options of the single env plus ``max_episode_steps`` (truncation is native here)
    and ``autoreset_mode``: ``"next_step"`` (Gymnasium's default) or ``"same_step"``, where the
    final observation of an env that finished is in ``info["final_obs"]`` (rows) with its
    indices in ``info["final_index"]``.

    ``reset(seed=..., options={"q0": (num_envs, 6), "expansion_m": l or (num_envs,)})`` starts
    every env at those states (see the module docstring).
    """

    metadata: ClassVar[dict[str, Any]] = {
        "render_modes": ["rgb_array"],
        "render_fps": 10,
        "autoreset_mode": gym.vector.AutoresetMode.NEXT_STEP,
    }
    core_class: ClassVar[type]
    options: ClassVar[tuple[str, ...]]
    default_max_episode_steps: ClassVar[int] = 1000

    def __init__(
        self,
        num_envs: int = 1,
        max_episode_steps: int | None = None,
        autoreset_mode: Any = "next_step",
        **kwargs: Any,
    ) -> None:
        self._renderer: Any = None  # first: close() runs even when the checks below raise
        kwargs = dict(kwargs)
        if kwargs.pop("backend", "sim") != "sim" or "config" in kwargs:
            raise ValueError(
                "the vector env runs the simulator only; drive the real boat with a single env: "
                "gym.make(env_id, backend='hardware', config='boat.yaml')"
            )
        options, self.render_mode = _split_render_mode(
            kwargs, self.options, self.metadata["render_modes"]
        )
        obs_mode, ref_steps = _split_obs_mode(options, self.core_class)
        mode = next((k for k, v in _AUTORESET.items() if v is autoreset_mode), autoreset_mode)
        if mode not in _AUTORESET:
            raise ValueError(
                f"unknown autoreset_mode {autoreset_mode!r}; "
                f"valid ones are: {', '.join(_AUTORESET)}"
            )
        self.metadata = {**self.metadata, "autoreset_mode": _AUTORESET[mode]}
        self._same_step = mode == "same_step"
        steps = self.default_max_episode_steps if max_episode_steps is None else max_episode_steps
        self.max_episode_steps = check_positive(steps, "max_episode_steps", "steps", integer=True)
        self.core = self.core_class(num_envs, **options)
        self.num_envs = self.core.n
        self._observer = _Observer(self.core, obs_mode, ref_steps)
        #: The boat and the task as a controller may know them (``envs.spec.BoatSpec``).
        self.boat_spec: BoatSpec = self._observer.spec()
        task_space, self.single_action_space = self.core.spaces()
        self.single_observation_space = self._observer.space(task_space)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._rngs: list[np.random.Generator] = []
        self._done = np.zeros(self.num_envs, dtype=np.bool_)
        self._all = np.arange(self.num_envs, dtype=np.int64)

    def reset(
        self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None
    ):
        q0, l0 = _start_options(options, self.core)
        if seed is None:
            seeds: list[int | None] = [None] * self.num_envs
        elif isinstance(seed, (int, np.integer)):
            seeds = [int(seed) + i for i in range(self.num_envs)]
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise ValueError(
                    f"seed must be an int or a list of {self.num_envs} seeds, got {len(seeds)}"
                )
        if seed is not None or not self._rngs:
            self._rngs = [seeding.np_random(s)[0] for s in seeds]
        self.core.reset_envs(self._all, self._rngs, q0, l0)
        self._done[:] = False
        return self._observer.rows(), self.core.infos()

    def step(self, actions: Any):
        if not self._rngs:
            raise RuntimeError("call reset() before step()")
        core = self.core
        core.step(actions, self._rngs, None if self._same_step else self._done)
        terminated = core.terminated.copy()
        truncated = core.steps >= self.max_episode_steps  # as TimeLimit: both flags may be set
        reward = core.reward.copy()
        if self._same_step:
            done = terminated | truncated
            infos = core.infos()
            if done.any():
                idx = np.flatnonzero(done)
                final_obs = self._observer.rows(idx)
                core.reset_envs(idx, [self._rngs[i] for i in idx])
                infos["final_obs"] = final_obs
                infos["final_index"] = idx
            return self._observer.rows(), reward, terminated, truncated, infos
        if self._done.any():
            idx = np.flatnonzero(self._done)
            core.reset_envs(idx, [self._rngs[i] for i in idx])
            reward[idx] = 0.0
            terminated[idx] = False
            truncated[idx] = False
        self._done = terminated | truncated
        return self._observer.rows(), reward, terminated, truncated, core.infos()

    def get_attr(self, name: str) -> tuple[Any, ...]:
        """``name`` of each env, as Gymnasium's sync and async vector envs give it (the envs of
        one native vector env share their attributes, e.g. ``boat_spec``)."""
        return (getattr(self, name),) * self.num_envs

    def render(self):
        """The first env's frame (``rgb_array``)."""
        if self.render_mode is None:
            return None
        from ..render import Renderer

        if self._renderer is None:
            self._renderer = Renderer(
                self.render_mode, fps=self.metadata["render_fps"], params=self.core.params
            )
        return self._renderer.render(self.core.scene(0))

    def close_extras(self, **kwargs: Any) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
