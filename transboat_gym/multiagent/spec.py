"""What a controller and a benchmark may know of ``construction_v0``: data, never the core.

Three parts, as the single-boat envs' :mod:`transboat_gym.envs.spec`:

* the env's static :class:`~transboat_gym.envs.spec.BoatSpec` (``env.boat_spec``, or
  ``env.unwrapped.boat_spec`` through PettingZoo wrappers), built by :func:`describe`: the boats
  (``task="construction"``, control step, Table II parameters, form, thruster limits, the
  action and observation layouts) and in ``geometry`` the structure (see :func:`describe`);
* the **controller observation** (``obs_mode="controller"``): per agent a ``Dict`` of its task
  observation and the fleet's state (:func:`fleet_observation`, :func:`controller_space`):

  ============  ===========  ==============================================================
  key           shape        meaning
  ============  ===========  ==============================================================
  ``task``      ``(O,)``     the agent's task observation, exactly the default mode's
                             (float32)
  ``q``         ``(B, 6)``   every body's state ``[x, y, psi, u, v, r]`` [m, m, rad, m/s, m/s,
                             rad/s], the ``K`` boats first, then the ``M`` blocks (``B = K +
                             M``), float64
  ``expansion`` ``(K,)``     each boat's expansion ``l`` [m], float64
  ``alive``     ``(K,)``     1 while the boat's agent is live (0 once it ended: a passive
                             obstacle), int8
  ``carried``   ``(K,)``     the block each boat carries (``-1``: none), int64
  ``filled``    ``(M,)``     the block in each slot (``-1``: open), int64
  ``time_s``    ``(K,)``     each boat's clock [s], float64
  ============  ===========  ==============================================================

  every agent's Dict holds the same fleet entries (its own copies), taken after the step's
  ends are applied (an agent that ends at this step is already ``alive = 0``);
* the **episode figures** (``env.episode_figures()``, :class:`EpisodeFigures`): what a
  benchmark measures, for every boat (those no longer agents too).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from gymnasium import spaces

from ..envs.spec import BoatSpec, ObsMode
from ..envs.spec import describe as describe_boats
from ..tasks.bridge import BRIDGE_OBS
from ..tasks.references import POOL_HALF_SIZE_M

__all__ = [
    "FLEET_KEYS",
    "EpisodeFigures",
    "controller_space",
    "describe",
    "episode_figures",
    "fleet_observation",
]

#: The fleet's entries of the controller observation (after ``task``).
FLEET_KEYS = ("q", "expansion", "alive", "carried", "filled", "time_s")


@dataclass(frozen=True)
class EpisodeFigures:
    """The construction episode's figures after the last step (copies; every boat, live or
    not).

    Attributes:
        time_s: ``(K,)`` each boat's clock [s].
        blocks_placed: slots filled.
        success: every slot filled.
        energy_j: ``(K,)`` each boat's thruster energy so far [J].
        boat_contact: ``(K,)`` the boat touches another boat's hull or the block it carries
            (this step).
    """

    time_s: np.ndarray
    blocks_placed: int
    success: bool
    energy_j: np.ndarray
    boat_contact: np.ndarray


def describe(core: Any, obs_names: tuple[str, ...], mode: ObsMode) -> BoatSpec:
    """The env's :class:`~transboat_gym.envs.spec.BoatSpec` (``task="construction"``) for the
    :class:`~.core.ConstructionCore` ``core`` whose observation has the entries ``obs_names``
    (its first ones ``Bridge-v0``'s, then the last action).

    ``geometry`` holds ``n_boats`` ``K``, ``n_blocks`` ``M``, ``layout`` (``Layout``),
    ``design`` (``ConstructionDesign``), ``block`` (``BlockParams``), ``docking``
    (``DockingParams``), ``slots (M, 3)`` and ``depot (M, 3)`` ``[x, y, heading]`` [m, m,
    rad], ``pool_half_size_m`` [m] and ``hull_radius0_m``, a boat's contact disc at ``l = 0``
    [m] (its radius is ``hull_radius0_m + l``)."""
    spec = describe_boats(core.boats, "construction", BRIDGE_OBS, mode, 0, {})
    geometry = {
        "n_boats": int(core.K),
        "n_blocks": int(core.M),
        "layout": core.layout,
        "design": core.design,
        "block": core.block,
        "docking": core.docking,
        "slots": np.array(core.slots),
        "depot": np.array(core.depot),
        "pool_half_size_m": float(POOL_HALF_SIZE_M),
        "hull_radius0_m": float(core.hull_radius0),
    }
    last = spec.obs_names[len(BRIDGE_OBS) :]
    rest = obs_names[len(BRIDGE_OBS) + len(last) :]
    return replace(spec, obs_names=(*spec.obs_names, *rest), geometry=geometry)


def controller_space(task_space: spaces.Box, n_boats: int, n_blocks: int) -> spaces.Dict:
    """An agent's controller observation space over its task ``Box`` (the module docstring)."""
    K, M, inf = n_boats, n_blocks, np.inf
    return spaces.Dict(
        {
            "task": task_space,
            "q": spaces.Box(-inf, inf, (K + M, 6), np.float64),
            "expansion": spaces.Box(0.0, inf, (K,), np.float64),
            "alive": spaces.Box(0, 1, (K,), np.int8),
            "carried": spaces.Box(-1, M - 1, (K,), np.int64),
            "filled": spaces.Box(-1, M - 1, (M,), np.int64),
            "time_s": spaces.Box(0.0, inf, (K,), np.float64),
        }
    )


def fleet_observation(core: Any) -> dict[str, np.ndarray]:
    """The fleet's entries of the controller observation (:data:`FLEET_KEYS`), copies."""
    return {
        "q": np.array(core.q.T, dtype=np.float64, order="C"),
        "expansion": np.array(core.l, dtype=np.float64),
        "alive": np.array(core.alive, dtype=np.int8),
        "carried": np.array(core.carried, dtype=np.int64),
        "filled": np.array(core.filled, dtype=np.int64),
        "time_s": np.array(core.t, dtype=np.float64),
    }


def episode_figures(core: Any) -> EpisodeFigures:
    """The :class:`EpisodeFigures` of ``core`` now."""
    K = core.K
    return EpisodeFigures(
        time_s=np.array(core.t, dtype=np.float64),
        blocks_placed=int(core.n_filled),
        success=bool(core.success),
        energy_j=np.array(core.energy, dtype=np.float64),
        boat_contact=np.array(core.boat_touched[:K] > 0),
    )
