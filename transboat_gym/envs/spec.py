"""What a controller may know of a TransBoat env: a static boat description and, per step, data.

The seam between the envs and the controllers (``baselines``, a user's own), in two parts:

* :class:`BoatSpec`, a frozen description of the boat and the task that does not change during
  an episode (control step, Table II parameters, form, thruster limits, the action and
  observation layouts, the task's fixed geometry). Every TransBoat env carries it as the
  attribute ``boat_spec``; read it with :func:`boat_specs`, which uses only the public ways in:
  ``env.get_wrapper_attr("boat_spec")`` through Gymnasium wrappers, ``get_attr("boat_spec")``
  on Gymnasium's sync/async vector envs and on SB3's ``VecEnv`` s (subprocesses included).
* The **controller observation** (``obs_mode="controller"``), what changes every step, as data
  in the observation itself, so it reaches a controller through any vector env, wrapper or log:
  a ``Dict`` of

  ============  ============  ==========================================================
  key           shape         meaning
  ============  ============  ==========================================================
  ``task``      ``(O,)``      the task observation, exactly the default mode's (float32)
  ``q``         ``(6,)``      the measured state ``[x, y, psi, u, v, r]`` [m, m, rad, m/s,
                              m/s, rad/s] (the true state unless a sensor model is on)
  ``time_s``    ``(1,)``      the episode's clock [s]
  ``expansion`` ``(1,)``      the expansion ``l`` [m]
  ``reference`` ``(K+1, 6)``  tracking only: the reference states at ``time_s + k dt``,
                              ``k = 0..K`` (``K = reference_steps``, default 20), as
                              ``Reference.state`` gives them (heading not unwrapped)
  ============  ============  ==========================================================

  all float64 but ``task``. The default ``obs_mode="task"`` keeps the plain ``Box``.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from gymnasium import spaces

from ..dynamics.params import TransBoatParams
from ..validation import parse_enum
from .options import Fidelity, FormSpec

__all__ = [
    "CONTROLLER_KEYS",
    "BoatSpec",
    "ObsMode",
    "boat_specs",
    "controller_space",
    "describe",
    "parse_obs_mode",
]

#: The keys of the controller observation (``reference`` only in the tracking task).
CONTROLLER_KEYS = ("task", "q", "time_s", "expansion", "reference")


class ObsMode(str, enum.Enum):
    """What the observation holds (the env option ``obs_mode``)."""

    TASK = "task"  # the task's Box, for learning agents (the default)
    CONTROLLER = "controller"  # a Dict: the task's Box and what a model-based controller needs


def parse_obs_mode(spec: Any) -> ObsMode:
    return parse_enum(ObsMode, spec, "obs_mode")


@dataclass(frozen=True, eq=False)
class BoatSpec:
    """The boat and the task as a controller may know them before an episode starts.

    Attributes:
        task: ``"tracking"``, ``"docking"`` or ``"bridge"``.
        dt: control step [s].
        params: the boat's parameters (Table II unless given; per-episode randomisation, if any,
            is not in here: a controller models the nominal boat).
        form: how the expansion is set (``FormSpec``: mode and the fixed or initial ``l`` [m]).
        fidelity: the plant (``paper`` or ``realistic``).
        attitude: roll and pitch are simulated (``info["roll_rad"]`` / ``["pitch_rad"]`` mean
            something).
        f_pos, f_neg: ``(4,)`` each thruster's full forward thrust and the magnitude of its full
            reverse thrust [N]: the action ``+-1`` (``envs.actions``).
        lever_arm0_m: the thrusters' lever arm ``L`` at ``l = 0`` [m] (Eq. 6: ``L = l + L0``).
        action_names: the action's entries, in order (``f1..f4``, ``expansion`` in the free
            form, ``magnet`` in docking and bridge).
        obs_names: the task observation's entries, in order (the task's, then ``last_<action>``).
        mode: the env's :class:`ObsMode`.
        reference_steps: ``K`` of the controller observation's reference window (tracking).
        geometry: the task's fixed geometry: tracking ``{"reference": Reference | None}``
            (``None`` for ``trajectory="random"``: a new path every episode); docking
            ``{"docking": DockingParams}``; bridge ``{"docking", "design", "block", "slots"}``.
    """

    task: str
    dt: float
    params: TransBoatParams
    form: FormSpec
    fidelity: Fidelity
    attitude: bool
    f_pos: np.ndarray
    f_neg: np.ndarray
    lever_arm0_m: float
    action_names: tuple[str, ...]
    obs_names: tuple[str, ...]
    mode: ObsMode = ObsMode.TASK
    reference_steps: int = 0
    geometry: dict[str, Any] = field(default_factory=dict)

    @property
    def n_act(self) -> int:
        return len(self.action_names)

    @property
    def n_obs(self) -> int:
        """Entries of the task observation (the ``Box``, or the controller ``Dict``'s ``task``)."""
        return len(self.obs_names)

    def same_boat(self, other: BoatSpec) -> bool:
        """Whether ``other`` describes the same controller configuration (task, ``dt``,
        parameters, form, actions and observation): what one controller may drive at once."""
        return (
            self.task == other.task
            and self.dt == other.dt
            and self.form == other.form
            and self.action_names == other.action_names
            and self.obs_names == other.obs_names
            and self.mode == other.mode
            and self.reference_steps == other.reference_steps
            and self.params.to_dict() == other.params.to_dict()
        )


def describe(
    core: Any,
    task: str,
    task_obs: tuple[str, ...],
    mode: ObsMode,
    reference_steps: int,
    geometry: dict[str, Any],
) -> BoatSpec:
    """The :class:`BoatSpec` of a task core (``envs.boats.BoatBatch``) whose task observation
    has the entries ``task_obs`` (then the last action)."""
    plant = core.plant
    return BoatSpec(
        task=task,
        dt=float(core.dt),
        params=core.params,
        form=core.form,
        fidelity=core.fidelity,
        attitude=plant is not None and plant.attitude is not None,
        f_pos=np.array(core.f_pos, dtype=np.float64),
        f_neg=np.array(core.f_neg, dtype=np.float64),
        lever_arm0_m=float(core.L0),
        action_names=tuple(core.action_names),
        obs_names=(*task_obs, *(f"last_{a}" for a in core.action_names)),
        mode=mode,
        reference_steps=int(reference_steps),
        geometry=dict(geometry),
    )


def controller_space(task_space: spaces.Box, reference_steps: int) -> spaces.Dict:
    """The controller observation's space over the task's ``Box`` (see the module docstring);
    ``reference_steps`` 0 leaves ``reference`` out."""
    inf = np.inf
    entries: dict[str, spaces.Space] = {
        "task": task_space,
        "q": spaces.Box(-inf, inf, (6,), np.float64),
        "time_s": spaces.Box(0.0, inf, (1,), np.float64),
        "expansion": spaces.Box(0.0, inf, (1,), np.float64),
    }
    if reference_steps > 0:
        entries["reference"] = spaces.Box(-inf, inf, (reference_steps + 1, 6), np.float64)
    return spaces.Dict(entries)


def boat_specs(env: Any) -> list[BoatSpec]:
    """The :class:`BoatSpec` of each env behind ``env``, in batch order.

    ``env`` may be a TransBoat env (any Gymnasium wrappers around it), its native vector env,
    Gymnasium's ``SyncVectorEnv`` / ``AsyncVectorEnv`` of TransBoat envs, or an SB3 ``VecEnv``
    (``DummyVecEnv``, ``SubprocVecEnv``, the adapter ``envs.sb3``, ``VecEnvWrapper`` s) over
    them. Only public interfaces are used (``get_wrapper_attr``, ``get_attr``, ``num_envs``).
    Raises ``ValueError`` for anything else.
    """
    specs: list[Any] | None = None
    try:
        if getattr(env, "num_envs", None) is None:  # a single env
            specs = [env.get_wrapper_attr("boat_spec")]
        else:  # Gymnasium's vector wrappers do not forward get_attr: their unwrapped env does
            get_attr = getattr(env, "get_attr", None) or env.unwrapped.get_attr
            specs = list(get_attr("boat_spec"))
    except (AttributeError, TypeError, NotImplementedError):
        specs = None
    if not specs or not all(isinstance(s, BoatSpec) for s in specs):
        raise ValueError(
            "expected a TransBoat env (gym.make('TransBoat/...')), its vector env (native, sync "
            f"or async) or an SB3 VecEnv over them, got {type(env).__name__}"
        )
    return specs
