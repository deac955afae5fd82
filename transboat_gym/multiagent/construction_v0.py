"""``construction_v0``: a fleet of TransBoats building a floating structure (PettingZoo).

``parallel_env(n_boats=2, n_blocks=6, layout="bridge")`` is the ``ParallelEnv``; ``env(...)``
its AEC form through PettingZoo's ``parallel_to_aec``; ``raw_env`` the class.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv
from pettingzoo.utils.conversions import parallel_to_aec

from ..envs.spec import ObsMode, parse_obs_mode
from ..tasks.bridge import BRIDGE_OBS
from ..validation import as_float_array, reject_unknown
from . import spec as fleet_spec
from .core import ConstructionCore
from .kernels import TERMS
from .spec import EpisodeFigures

__all__ = ["env", "parallel_env", "raw_env"]

DEFAULT_MAX_CYCLES = 6000
_CORE_OPTIONS = (
    "form", "dt", "params", "design", "block", "docking", "reward_weights", "contact",
    "n_near_boats", "n_near_blocks",
)  # fmt: skip
_RENDER_MODES: tuple[str, ...] = ()
_TEAM = TERMS[:2]


class raw_env(ParallelEnv):
    """A fleet of ``n_boats`` TransBoats building a bridge or a platform from floating blocks.

    ## Description
    The single-boat ``TransBoat/Bridge-v0`` task (the paper's Section V-D) with ``n_boats``
    (1-8) boats sharing ``n_blocks`` blocks. All blocks float from the start in a depot by the
    ``-x`` wall (faces toward the pool centre); any boat may capture any free block with its
    magnet (``Bridge-v0``'s docking envelope; one boat per block) and carry it to the structure,
    where it attaches to the nearest fillable slot (free, its neighbour toward the row's anchored
    end placed) within 4 cm and 10 deg. ``layout="bridge"``: one row (``Bridge-v0``'s slots);
    ``layout="platform"``: ``design.platform_rows`` rows side by side. Boats (discs) and blocks
    (rectangles) collide: impulses with restitution and a position projection
    (``multiagent.contact``, ``docs/design/multiagent.md``). Every boat and block of the env is
    advanced by one batched call of the Fossen kernel per step. Paper model, calm water.

    ## Action Space
    Per agent, ``Box(-1, 1, (5,))`` (``(6,)`` with ``form="free"``), as ``Bridge-v0``: thrusters
    1-4, (the expansion command), the magnet (on for ``> 0``).

    ## Observation Space
    ``obs_mode="task"`` (the default): per agent, ``Box`` float32: ``Bridge-v0``'s 18 entries
    (``tasks.bridge.BRIDGE_OBS``: the target, the boat's velocities, the target block,
    roll/pitch (0), carrying, docked, the fraction of slots filled, ``l``, magnet), the last
    action, then the nearest ``n_near_boats`` other boats (present, ``dx, dy`` body frame [m],
    sin/cos of the yaw difference, relative velocity ``du, dv`` body frame [m/s], their ``l``
    [m]) and the nearest ``n_near_blocks`` blocks other than its own (present, ``dx, dy``,
    sin/cos, carried, placed), zero-padded. Picking, the target is the nearest free block's
    face; carrying, the nearest fillable slot. Clipped to the bounds.

    ``obs_mode="controller"``: per agent a ``Dict`` of that ``Box`` (``task``) and the fleet's
    state (every body's ``q``, the boats' ``expansion``, ``alive``, ``carried``, the slots'
    ``filled``, the boats' ``time_s``: ``multiagent.spec``), what a model-based fleet
    controller (``baselines.FleetPlanner``) reads. The static rest (slots, block and docking
    geometry, lever arm, pool, hull radius) is the env's ``boat_spec``
    (``transboat_gym.envs.spec.BoatSpec``, ``task="construction"``, the structure in
    ``geometry``). ``episode_figures()`` returns the episode's figures for every boat
    (``multiagent.spec.EpisodeFigures``).

    ## Rewards
    ``reward = team + own``: the team's ``placement`` and ``placement_error`` (every agent gets
    the whole team's, for any block attached) and the boat's own ``progress``, ``pickup``,
    ``effort``, ``collision`` (``-w`` per step in contact with a body; the contact itself is
    simulated) and ``wall`` (``Bridge-v0``'s weights). ``infos[agent]["reward_terms"]`` holds
    each; ``team_reward`` and ``own_reward`` their sums. Also there: ``blocks_placed``,
    ``is_success``, ``carrying``, ``docked``, ``in_contact`` (touching any body this step),
    ``boat_contact`` (touching another boat's hull or the block it carries), ``energy_j``,
    ``time_s``.

    ## Episode End
    Every agent terminates when every slot is filled (``is_success``); an agent whose hull (or
    carried block) touches the pool wall terminates alone (its boat drifts on, passive, as an
    obstacle; agents never revive); all truncate after ``max_cycles`` steps (6000 = 600 s).
    A step whose new state is not finite (forces or velocities far beyond the physical) is no
    episode end but an error, ``dynamics.NonFiniteStateError`` (a ``ValueError``); reset the
    env after it. ``dt`` is checked at construction against the RK4 stability limit.

    ## Arguments
    ``n_boats`` (1-8, and as many as the pool holds at their start spots), ``n_blocks``,
    ``layout`` (``bridge | platform``), ``form`` (``contracted | expanded | free`` or ``l`` in
    m), ``dt``, ``params``, ``design`` (``multiagent.layout.ConstructionDesign``), ``block``,
    ``docking``, ``reward_weights`` (``tasks.bridge.BridgeWeights``), ``contact``
    (``multiagent.contact.ContactParams``), ``n_near_boats`` (3), ``n_near_blocks`` (4),
    ``max_cycles``.

    ## Version History
    * v0: initial release.
    """

    metadata = {"name": "transboat_construction_v0", "render_modes": list(_RENDER_MODES),
                "is_parallelizable": True}  # fmt: skip

    def __init__(
        self,
        n_boats: int = 2,
        n_blocks: int = 6,
        layout: str = "bridge",
        *,
        max_cycles: int = DEFAULT_MAX_CYCLES,
        render_mode: str | None = None,
        obs_mode: Any = ObsMode.TASK,
        **options: Any,
    ) -> None:
        reject_unknown(options, _CORE_OPTIONS, "construction_v0 option")
        self.obs_mode = parse_obs_mode(obs_mode)
        if render_mode is not None:
            raise ValueError(f"render_mode {render_mode!r} is not supported; valid ones: None")
        if (
            isinstance(max_cycles, bool)
            or not isinstance(max_cycles, (int, np.integer))
            or (max_cycles < 1)
        ):
            raise ValueError(f"max_cycles must be a positive integer, got {max_cycles!r}")
        self.render_mode = None
        self.max_cycles = int(max_cycles)
        self.core = ConstructionCore(n_boats, n_blocks, layout, **options)
        c = self.core
        self.possible_agents = [f"boat_{i}" for i in range(c.K)]
        self.agents: list[str] = []
        self._index = {a: i for i, a in enumerate(self.possible_agents)}
        lo, hi = c.obs_low.astype(np.float32), c.obs_high.astype(np.float32)
        self.observation_spaces: dict[str, spaces.Space] = {
            a: spaces.Box(lo, hi, dtype=np.float32) for a in self.possible_agents
        }
        if self.obs_mode is ObsMode.CONTROLLER:
            self.observation_spaces = {
                a: fleet_spec.controller_space(box, c.K, c.M)
                for a, box in self.observation_spaces.items()
            }
        self.action_spaces = {
            a: spaces.Box(-1.0, 1.0, shape=(c.n_act,), dtype=np.float32)
            for a in self.possible_agents
        }
        self.obs_names = (
            BRIDGE_OBS + c.boats.action_names
            + tuple(f"boat{k}_{n}" for k in range(c.n_near_boats)
                    for n in ("present", "dx", "dy", "sin", "cos", "du", "dv", "l"))
            + tuple(f"block{k}_{n}" for k in range(c.n_near_blocks)
                    for n in ("present", "dx", "dy", "sin", "cos", "carried", "placed"))
        )  # fmt: skip
        #: the static description of the boats and the structure (``multiagent.spec``)
        self.boat_spec = fleet_spec.describe(c, self.obs_names, self.obs_mode)
        self._rng = np.random.default_rng()
        self._cycles = 0
        self._actions = np.zeros((c.K, c.n_act))

    def observation_space(self, agent: str) -> spaces.Space:
        return self.observation_spaces[agent]

    def action_space(self, agent: str) -> spaces.Box:
        return self.action_spaces[agent]

    # ------------------------------------------------------------------ API
    def reset(
        self, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, dict[str, Any]]]:
        q0 = self._reset_options(options)
        if seed is not None:
            self._rng = np.random.default_rng(seed)
        self.core.reset(self._rng, q0)
        self._cycles = 0
        self.agents = list(self.possible_agents)
        return self._observations(), self._infos()

    def step(self, actions: dict[str, Any]) -> tuple[dict, dict, dict, dict, dict]:
        c = self.core
        if not self.agents:  # SuperSuit's black_death_v3 steps once more after the last end
            if actions:
                raise ValueError(f"no live agents to take actions {sorted(actions)}; reset()")
            return {}, {}, {}, {}, {}
        unknown = set(actions) - set(self.agents)
        if unknown:
            raise ValueError(
                f"actions for agents that are not live: {sorted(unknown)}; live: {self.agents}"
            )
        a = self._actions
        a[:] = 0.0
        for agent, act in actions.items():
            arr = np.asarray(act, dtype=np.float64)
            if arr.shape != (c.n_act,):
                raise ValueError(f"action of {agent} must have shape ({c.n_act},), got {arr.shape}")
            a[self._index[agent]] = arr
        c.step(a)
        self._cycles += 1
        done = c.success
        trunc = self._cycles >= self.max_cycles
        live, index = self.agents, self._index
        reward, wall_hit = c.reward.tolist(), c.wall_hit.tolist()
        rewards = {ag: reward[index[ag]] for ag in live}
        terms = {ag: bool(done or wall_hit[index[ag]]) for ag in live}
        truncs = dict.fromkeys(live, trunc)
        for ag in live:  # before the observations: the controller mode's ``alive`` shows it
            if terms[ag] or trunc:
                c.alive[self._index[ag]] = False
        obs, infos = self._observations(), self._infos()
        self.agents = [ag for ag in live if not (terms[ag] or trunc)]
        return obs, rewards, terms, truncs, infos

    def close(self) -> None:
        pass

    def render(self) -> None:
        return None

    def state(self) -> np.ndarray:
        """The global state: every lane's ``q`` [m, m, rad, m/s, m/s, rad/s], flattened."""
        return self.core.q.T.astype(np.float32).ravel()

    def fleet_observation(self) -> dict[str, np.ndarray]:
        """The fleet's entries of the controller observation now (``multiagent.spec``:
        ``q``, ``expansion``, ``alive``, ``carried``, ``filled``, ``time_s``; copies), in
        either observation mode."""
        return fleet_spec.fleet_observation(self.core)

    def episode_figures(self) -> EpisodeFigures:
        """The episode's figures after the last step, for every boat (copies, read-only use:
        ``time_s``, ``blocks_placed``, ``success``, ``energy_j``, ``boat_contact``)."""
        return fleet_spec.episode_figures(self.core)

    # ------------------------------------------------------------------ helpers
    def _reset_options(self, options: dict[str, Any] | None) -> np.ndarray | None:
        if options is None:
            return None
        if not isinstance(options, dict):
            raise ValueError(f"reset options must be a dict, got {type(options).__name__}")
        # other keys are ignored, not rejected: PettingZoo's api checker passes its own
        if options.get("q0") is None:
            return None
        q0 = as_float_array(options["q0"], "q0")
        K = self.core.K
        if q0.shape != (K, 6) or not np.isfinite(q0).all():
            raise ValueError(
                f"reset option q0 must be the boats' states, {K} rows of 6 finite numbers "
                f"[x, y, psi, u, v, r], got shape {q0.shape}"
            )
        return q0

    def _observations(self) -> dict[str, Any]:
        obs = self.core.obs.astype(np.float32)
        if self.obs_mode is ObsMode.TASK:
            return {ag: obs[self._index[ag]] for ag in self.agents}
        return {
            ag: {"task": obs[self._index[ag]], **fleet_spec.fleet_observation(self.core)}
            for ag in self.agents
        }

    def _infos(self) -> dict[str, dict[str, Any]]:
        c = self.core
        terms, energy, t = c.terms.tolist(), c.energy.tolist(), c.t.tolist()
        carried, held, touched = c.carried.tolist(), c.held.tolist(), c.touched.tolist()
        boat_touched = c.boat_touched.tolist()
        placed, success = int(c.n_filled), bool(c.success)
        index = self._index
        out = {}
        for ag in self.agents:
            i = index[ag]
            ti = terms[i]
            team = ti[0] + ti[1]
            out[ag] = {
                "reward_terms": dict(zip(TERMS, ti, strict=True)),
                "team_reward": team,
                "own_reward": sum(ti) - team,
                "blocks_placed": placed,
                "is_success": success,
                "carrying": carried[i],
                "docked": held[i],
                "in_contact": touched[i] > 0,
                "boat_contact": boat_touched[i] > 0,
                "energy_j": energy[i],
                "time_s": t[i],
            }
        return out


def parallel_env(n_boats: int = 2, n_blocks: int = 6, layout: str = "bridge", **kwargs: Any):
    """The ``ParallelEnv`` (see :class:`raw_env`)."""
    return raw_env(n_boats=n_boats, n_blocks=n_blocks, layout=layout, **kwargs)


def env(n_boats: int = 2, n_blocks: int = 6, layout: str = "bridge", **kwargs: Any):
    """The AEC form, through PettingZoo's ``parallel_to_aec``."""
    return parallel_to_aec(parallel_env(n_boats=n_boats, n_blocks=n_blocks, layout=layout,
                                        **kwargs))  # fmt: skip
