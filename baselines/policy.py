"""What every baseline controller is: an SB3-style policy with explicit memory.

A controller implements ``predict(observation, state=None, episode_start=None,
deterministic=False) -> (actions, state)``, the signature of SB3's ``BasePolicy.predict``, so
``stable_baselines3.common.evaluation.evaluate_policy``, the benchmark and a hardware run treat
it like a trained agent. Its memory (an integrator, a warm start) lives in ``state``, one row per
env, never in the object: the caller passes back what the last call returned, and rows whose
``episode_start`` is True are reset first. That is what makes a vectorised evaluation correct.

:class:`BatchController` does the bookkeeping once (a single observation or a batch, creating
and resetting the state, checking shapes and NaNs); a controller supplies
:meth:`~BatchController.initial_state`, :meth:`~BatchController.reset_state` and
:meth:`~BatchController.act`.

A controller sees data only: at construction the env's static description
(:class:`~transboat_gym.envs.spec.BoatSpec`, read by :func:`controller_spec` through
``get_wrapper_attr`` / ``get_attr``: the boat's parameters, control step, form, thruster limits,
the task's geometry), and each step its observation. Controllers that need the measured state
and the reference (the NMPC) take the controller observation (``obs_mode="controller"``,
:class:`ControllerObservation`); the others take the task observation, alone or as the
controller observation's ``task`` entry. So they run on any vector env (native, sync, async,
SB3's ``SubprocVecEnv``), behind wrappers, and on recorded observations.
"""

from __future__ import annotations

import abc
from collections.abc import Iterable, Mapping
from typing import Any, ClassVar, NamedTuple, Protocol, runtime_checkable

import numpy as np

from transboat_gym.envs.spec import BoatSpec, boat_specs
from transboat_gym.validation import reject_unknown

__all__ = [
    "BatchController",
    "ControllerObservation",
    "Policy",
    "actions_to_forces",
    "check_options",
    "controller_spec",
    "forces_to_actions",
]


@runtime_checkable
class Policy(Protocol):
    """The SB3 ``predict`` protocol every baseline (and a trained SB3 model) satisfies."""

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = False,
    ) -> tuple[np.ndarray, Any]: ...


def check_options(given: Mapping[str, Any], valid: Iterable[str], who: str) -> None:
    """Raise ``ValueError`` for option names outside ``valid``, listing the valid ones."""
    reject_unknown(given, valid, f"{who} option")


class ControllerObservation(NamedTuple):
    """A batch of controller observations (``obs_mode="controller"``, ``envs.spec``), float64.

    ``task (N, O)`` the task observation; ``q (N, 6)`` the measured state [m, m, rad, m/s, m/s,
    rad/s]; ``time_s (N,)`` [s]; ``expansion (N,)`` [m]; ``reference (N, K+1, 6)`` (tracking) or
    ``None``.
    """

    task: np.ndarray
    q: np.ndarray
    time_s: np.ndarray
    expansion: np.ndarray
    reference: np.ndarray | None


def controller_spec(env: Any, task: str, who: str) -> tuple[BoatSpec, int]:
    """The :class:`~transboat_gym.envs.spec.BoatSpec` ``env``'s envs share and how many envs
    there are: a controller's configuration, read through the public ways in
    (:func:`~transboat_gym.envs.spec.boat_specs`). ``ValueError`` where the env is not a
    TransBoat env of ``task`` or its envs differ in ``dt``, parameters, form or layout."""
    specs = boat_specs(env)
    spec = specs[0]
    if spec.task != task:
        raise ValueError(f"the {who} drives the {task} task; got an env of the {spec.task} task")
    if not all(other is spec or spec.same_boat(other) for other in specs[1:]):
        raise ValueError(f"every env the {who} drives must share dt, params, form and actions")
    return spec, len(specs)


def forces_to_actions(f: np.ndarray, f_pos: np.ndarray, f_neg: np.ndarray) -> np.ndarray:
    """Thruster forces ``(..., 4)`` [N] as the env's normalised actions (``envs.actions``):
    ``f / f_max_i`` forward, ``f / |f_min_i|`` reverse."""
    f = np.asarray(f, dtype=np.float64)
    return np.where(f >= 0.0, f / f_pos, f / f_neg)


def actions_to_forces(a: np.ndarray, f_pos: np.ndarray, f_neg: np.ndarray) -> np.ndarray:
    """The inverse of :func:`forces_to_actions` (the env's decoding), ``(..., 4)`` [N]."""
    a = np.clip(np.asarray(a, dtype=np.float64), -1.0, 1.0)
    return np.where(a >= 0.0, a * f_pos, a * f_neg)


class BatchController(abc.ABC):
    """Base of the baselines: ``predict`` over one observation ``(O,)`` or a batch ``(N, O)``.

    Subclasses set ``n_obs``, ``n_act``, ``action_dtype`` and implement the three hooks. State
    objects are never modified in place: :meth:`reset_state` and :meth:`act` return new ones.
    """

    n_obs: int
    n_act: int
    action_dtype: Any = np.float32
    #: the observation the controller reads: ``"task"`` (the task observation, alone or as the
    #: controller observation's ``task`` entry) or ``"controller"`` (:meth:`act` then gets a
    #: :class:`ControllerObservation`; the env must be made with ``obs_mode="controller"``)
    obs_mode: ClassVar[str] = "task"
    #: the reference window a controller-observation controller needs (``K``)
    reference_steps: int = 0

    # ------------------------------------------------------------------ hooks
    @abc.abstractmethod
    def initial_state(self, n: int) -> Any:
        """The memory of ``n`` envs at the start of an episode."""

    @abc.abstractmethod
    def reset_state(self, state: Any, mask: np.ndarray) -> Any:
        """``state`` with the rows where ``mask (N,)`` is True set to their initial value."""

    @abc.abstractmethod
    def act(self, obs: np.ndarray, state: Any) -> tuple[np.ndarray, Any]:
        """Normalised actions ``(N, n_act)`` and the new state for ``obs (N, n_obs)`` float64."""

    def adopt(self, spec: BoatSpec) -> None:
        """Take the boat's configuration from its description: ``spec``, ``params``, ``form``,
        the thruster limits ``f_pos``, ``f_neg`` [N] and the layout ``n_act``, ``n_obs``."""
        self.spec = spec
        self.params = spec.params
        self.form = spec.form
        self.f_pos = np.array(spec.f_pos, dtype=np.float64)
        self.f_neg = np.array(spec.f_neg, dtype=np.float64)
        self.n_act = spec.n_act
        self.n_obs = spec.n_obs

    @staticmethod
    def _rows(value: Any, name: str, shape: tuple[int, ...]) -> tuple[np.ndarray, bool]:
        """``value`` as float64 rows ``(N, *shape)`` (one row if it has ``shape``), finite."""
        arr = np.asarray(value, dtype=np.float64)
        single = arr.shape == shape
        if single:
            arr = arr[None]
        if arr.ndim != len(shape) + 1 or arr.shape[1:] != shape:
            want = f"{shape} or (N, {', '.join(map(str, shape))})"
            raise ValueError(f"{name} must have shape {want}, got {np.shape(value)}")
        if not np.isfinite(arr).all():
            at = tuple(int(i) for i in np.argwhere(~np.isfinite(arr))[0])
            raise ValueError(f"{name} must be finite, got {arr[at]} at {at[1:] if single else at}")
        return arr, single

    def _controller_batch(self, observation: Mapping[str, Any]) -> ControllerObservation:
        """A controller observation (a dict) as float64 rows, checked key by key."""
        keys = ["task", "q", "time_s", "expansion"]
        if self.obs_mode == "controller" and self.reference_steps:
            keys.append("reference")
        missing = [k for k in keys if k not in observation]
        if missing:
            raise ValueError(
                f"the controller observation lacks {', '.join(map(repr, missing))}; it holds "
                f"{', '.join(map(repr, observation))} (make the env with obs_mode='controller')"
            )
        task, single = self._rows(observation["task"], "observation['task']", (self.n_obs,))
        n = task.shape[0]
        shapes = {"q": (6,), "time_s": (1,), "expansion": (1,)}
        if "reference" in keys:
            ref = np.asarray(observation["reference"])
            if ref.ndim < 2 or ref.shape[-2] < self.reference_steps + 1:
                raise ValueError(
                    f"observation['reference'] must hold at least {self.reference_steps + 1} "
                    f"rows (reference_steps >= {self.reference_steps}), got shape {ref.shape}; "
                    f"make the env with reference_steps={self.reference_steps}"
                )
            shapes["reference"] = ref.shape[-2:]
        rows = {}
        for key, shape in shapes.items():
            arr, one = self._rows(observation[key], f"observation[{key!r}]", shape)
            if one != single or arr.shape[0] != n:
                raise ValueError(
                    f"observation[{key!r}] holds {arr.shape[0]} rows but observation['task'] {n}"
                )
            rows[key] = arr
        return ControllerObservation(
            task, rows["q"], rows["time_s"][:, 0], rows["expansion"][:, 0], rows.get("reference")
        )

    def state_size(self, state: Any) -> int:
        """How many envs ``state`` holds (rows of its first array)."""
        first = state[0] if isinstance(state, tuple) else state
        return int(np.shape(first)[0])

    # ------------------------------------------------------------------ predict
    def predict(
        self,
        observation: Any,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = False,
    ) -> tuple[np.ndarray, Any]:
        """SB3's ``predict``: actions in the env's action space and the controller's memory.

        Args:
            observation: ``(n_obs,)`` for one env or ``(N, n_obs)`` for a batch, in env order.
            state: what the previous call returned, or ``None`` at the start (fresh memory).
            episode_start: ``(N,)`` bools; True rows have their memory reset before acting.
            deterministic: accepted for SB3's signature; the baselines are deterministic.

        Returns:
            ``(actions, state)``: actions ``(n_act,)`` or ``(N, n_act)``, ``float32`` in
            ``[-1, 1]``.
        """
        del deterministic
        if isinstance(observation, Mapping):
            data = self._controller_batch(observation)
            obs, single = data.task, np.ndim(observation.get("task")) == 1
        elif self.obs_mode == "controller":
            raise ValueError(
                f"{type(self).__name__} reads the controller observation (a dict of task, q, "
                "time_s, expansion, reference): make the env with obs_mode='controller', e.g. "
                "gym.make('TransBoat/Tracking-v0', obs_mode='controller')"
            )
        else:
            obs, single = self._rows(observation, "observation", (self.n_obs,))
            data = None
        n = obs.shape[0]
        if state is None:
            state = self.initial_state(n)
        elif self.state_size(state) != n:
            raise ValueError(
                f"state holds {self.state_size(state)} envs but the observation {n}; pass "
                "state=None to start fresh"
            )
        if episode_start is not None:
            mask = np.asarray(episode_start, dtype=bool).reshape(-1)
            if mask.size == 1 and n > 1:
                mask = np.repeat(mask, n)
            if mask.shape != (n,):
                raise ValueError(
                    f"episode_start must have shape ({n},), got {np.shape(episode_start)}"
                )
            if mask.any():
                state = self.reset_state(state, mask)
        actions, state = self.act(data if self.obs_mode == "controller" else obs, state)
        actions = np.clip(actions, -1.0, 1.0).astype(self.action_dtype)
        return (actions[0] if single else actions), state
