"""``TransBoat/Bridge-v0``: build a floating bridge of blocks fetched one by one from a fixed
pickup point (the paper's Section V-D, Algorithm 1).

One batched core (:class:`BridgeCore`) steps ``N`` boats and their ``N`` active blocks: the
boats through :meth:`BoatBatch.apply` (the magnet's pull or a carried block's drag as
``tau_ext``; a carried block's inertia and linear damping in the boat's own per-env Eq. (18)
coefficients), the blocks as extra bodies with their own mass and damping through the same
Fossen kernel (``dynamics.kernels.plant_step_soa``, zero thrust). Capture, carrying, release,
assembly, reward and the observation are ``tasks.bridge``'s kernels. The single env is that
core with ``N = 1`` and the native vector env the same core with ``N = num_envs``, so the two
agree step for step (a test holds them equal).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from ..dynamics import kernels, mechanism
from ..dynamics.hull import HULL
from ..dynamics.params import load_params
from ..dynamics.stability import check_stable_coefficients
from ..render.scene import BlockView, Scene
from ..tasks import bridge as task
from ..tasks.blocks import BlockParams, at_least_quadratic, carry_delta
from ..tasks.bridge_design import BridgeDesign, pack
from ..tasks.docking import DockingParams
from ..tasks.references import POOL_HALF_SIZE_M
from .actions import check_action_batch
from .base import CoreEnv, CoreVectorEnv
from .boats import BoatBatch, resolve_params
from .options import parse_fidelity, parse_instance
from .physics import diverged
from .spec import BoatSpec, ObsMode, describe

__all__ = ["BridgeCore", "BridgeEnv", "BridgeVectorEnv"]

DEFAULT_MAX_EPISODE_STEPS = 6000
_HULL_HALF0 = mechanism.CONTRACTED_HALF_LENGTH_M
_OPTIONS = (
    "form", "sea_state", "fidelity", "dt", "params", "randomize", "n_blocks", "design", "block",
    "docking", "reward_weights", "obs_mode",
)  # fmt: skip
_NO_THRUST = np.zeros((4, 1))
_NO_EXPANSION = np.zeros(1)
_NO_CURRENT = np.zeros((2, 1))


class BridgeCore(BoatBatch):
    """``N`` bridge-building boats and their blocks as structure-of-arrays; no gymnasium here
    beyond the arrays.

    See :class:`BridgeEnv` for the meaning of the options.
    """

    def __init__(
        self,
        num_envs: int,
        *,
        n_blocks: int | None = None,
        design: BridgeDesign | None = None,
        block: BlockParams | None = None,
        docking: DockingParams | None = None,
        reward_weights: task.BridgeWeights | None = None,
        params: Any = None,
        **boat_options: Any,
    ) -> None:
        super().__init__(
            num_envs, extra_actions=("magnet",),
            params=at_least_quadratic(load_params(resolve_params(
                params, parse_fidelity(boat_options.get("fidelity", "paper"))))),
            **boat_options,
        )  # fmt: skip
        design = parse_instance(design, BridgeDesign, "design")
        if n_blocks is not None:
            design = dataclasses.replace(design, n_blocks=n_blocks)
        self.design: BridgeDesign = design
        self.block: BlockParams = parse_instance(block, BlockParams, "block")
        self.docking: DockingParams = parse_instance(docking, DockingParams, "docking")
        self.weights: task.BridgeWeights = parse_instance(
            reward_weights, task.BridgeWeights, "reward_weights"
        )
        design.check_fits(self.block, POOL_HALF_SIZE_M)
        reach = POOL_HALF_SIZE_M - mechanism.boat_half_length(self.form.l_m)
        if max(abs(design.start_x_m), abs(design.start_y_m)) + design.start_noise_m >= reach:
            raise ValueError(
                "design.start_x_m / start_y_m (+- start_noise_m) put the hull at the pool wall; "
                f"keep |x|, |y| + noise below {reach:.2f} m in this form"
            )
        self.n_blocks = design.n_blocks
        self.slots = np.ascontiguousarray(design.slots(self.block))
        self._w = self.weights.as_array()
        self._P = self.docking.pack(self.L0, HULL.outrigger_radial_m / 2)
        self._D = pack(design, self.block, POOL_HALF_SIZE_M, _HULL_HALF0, self.L0)
        self.mag_col = self.n_act - 1
        self.n_obs = len(task.BRIDGE_OBS) + self.n_act

        n = self.n
        k = self.coef.shape[2]
        carry0 = self.L0 + self.docking.interface_offset_m + self.block.width_m / 2
        self._delta = carry_delta(self.block, carry0, k)
        # per-env coefficients: the boat's own (base) plus a carried block's (delta)
        self._coef_base = np.array(np.broadcast_to(self.coef, (n, 6, k)))
        self.coef = self._coef_base.copy()
        self._coef_block = self.block.coefficients()
        self._quad_block = np.array(self.block.quadratic()).reshape(3, 1)
        # a carried block changes the boat's M and D, and the block is a body of its own
        carrying = self._coef_base[0] + self._delta
        check_stable_coefficients(self.dt, carrying, self.params, "a boat carrying the block",
                                  self.randomize)  # fmt: skip
        check_stable_coefficients(self.dt, self._coef_block[0], self.params, "the block")

        self.qb = np.zeros((6, n))  # the active block of each env, SoA like q
        # the per-env task state, one record per env (tasks.bridge.BRIDGE_STATE), passed to the
        # kernels as one argument; the attributes below are views of its fields (not copies)
        self.state = np.zeros(n, dtype=task.BRIDGE_STATE)
        self.active = self.state["active"]
        self.carrying = self.state["carrying"]
        self.held = self.state["held"]
        self.n_placed = self.state["n_placed"]
        self.energy = self.state["energy"]
        self.success = self.state["success"]
        self.placed = np.zeros((n, self.n_blocks, 3))
        self.place_err = np.zeros((n, self.n_blocks))
        self.obs = np.zeros((n, self.n_obs))
        self.terms = np.zeros((n, len(task.BRIDGE_TERMS)))
        self.reward = np.zeros(n)
        self.terminated = np.zeros(n, dtype=np.bool_)
        self._tau = np.zeros((3, n))
        self._tau_b = np.zeros((3, n))
        self._closing0 = np.zeros(n)
        self.obs_low = task.OBS_LOW.astype(np.float64)
        self.obs_high = task.OBS_HIGH.astype(np.float64)

    # ------------------------------------------------------------------ reset and step
    def boat_spec(self, mode: ObsMode, reference_steps: int) -> BoatSpec:
        """The static description (``envs.spec.BoatSpec``): the bridge's design, its blocks,
        their slots ``(n_blocks, 3)`` ``[x, y, psi]`` and the docking system."""
        geometry = {
            "design": self.design,
            "block": self.block,
            "slots": self.slots.copy(),
            "docking": self.docking,
        }
        return describe(self, "bridge", task.BRIDGE_OBS, mode, 0, geometry)

    def reset_envs(
        self,
        idx: np.ndarray,
        rngs: list[np.random.Generator],
        q0: np.ndarray | None = None,
        l0: np.ndarray | None = None,
    ) -> None:
        """Reset envs ``idx``, each drawing from its own generator (same draws as a single env).

        Draw order per env: its start noise (x, y, psi), then the boat's own draws
        (:meth:`BoatBatch.reset_boats`). The first block waits at the pickup point, at rest.
        ``q0 (len(idx), 6)`` and ``l0 (len(idx),)``, if given, put the boats there instead of
        the drawn start (drawn all the same).
        """
        d = self.design
        start = np.array([d.start_x_m, d.start_y_m, d.start_heading_rad])
        scale = np.array([d.start_noise_m, d.start_noise_m, d.start_noise_rad])
        drawn = np.zeros((len(idx), 6))
        for j, (_, rng) in enumerate(zip(idx, rngs, strict=True)):
            drawn[j, :3] = start + rng.uniform(-1.0, 1.0, 3) * scale
        self.reset_boats(idx, rngs, drawn if q0 is None else q0, l0)
        idx = np.asarray(idx, dtype=np.int64)
        if self.per_boat:  # reset_boats drew new coefficients into coef[idx]
            self._coef_base[idx] = self.coef[idx]
        task.bridge_reset(
            idx, self.q, self.l, self.attitude, self.qb, self.state, self.placed,
            self.place_err, self.coef, self._coef_base, self.slots, self._P, self._D,
            self.terms, self.reward, self.terminated,
        )  # fmt: skip
        self.params_changed()
        self._observe()

    def step(
        self, action: Any, rngs: list[np.random.Generator], skip: np.ndarray | None = None
    ) -> None:
        a = check_action_batch(action, self.n, self.n_act)
        forced = task.bridge_forces(
            self.q, self.l, self.attitude, a, self.mag_col, self.qb, self.state,
            self._coef_base, self._P, self._D, self.dt, self._tau, self._tau_b, self._closing0,
        )  # fmt: skip
        # nothing pulls anywhere: the fast paper kernel (bit-equal to the tau_ext one with zeros)
        self.apply(a, rngs, skip, self._tau if forced else None)
        if kernels.plant_step_soa(
            self.qb, _NO_THRUST, _NO_EXPANSION, self.dt, self._coef_block, 0.0, self._tau_b,
            _NO_CURRENT, self._quad_block, self.qb,
        ):  # fmt: skip
            raise diverged(self.qb, self.t, self.dt)
        flags = task.bridge_transition(
            self.q, self.l, self.attitude, self.f, self.action, self._closing0, 4, self.mag_col,
            self.qb, self.state, self.placed, self.place_err, self.slots, self.coef,
            self._coef_base, self._delta, self._P, self._D, self._w, self.dt, self.terms,
            self.reward, self.terminated,
        )  # fmt: skip
        # flags & 1: a hold or a capture moved q in place, which every backend steps on from
        if flags & 2:  # a block carried or let go: the boats' coefficients changed
            self.params_changed()
        self._observe()

    def _observe(self) -> None:
        task.bridge_observe(
            self.meas, self.l, self.attitude, self.action, self.mag_col, self.qb, self.state,
            self.slots, self._P, self._D, self.obs_low, self.obs_high, self.obs,
        )  # fmt: skip

    def place_boat(self, i: int, q: Any, attitude: Any = None) -> None:
        """Put boat ``i`` at the state ``q (6,)`` [m, m, rad, m/s, m/s, rad/s] (and, if given,
        roll and pitch ``(2,)`` [rad], at rest) directly, mid-episode, for tests and scripted
        scenarios (:meth:`BoatBatch.place`); the observation follows. The task's state is kept:
        a carried block comes along at the next step, a boat held at the bridge stays held, and
        the progress term's potential is the old one (the next step's ``progress`` pays the
        move)."""
        q = np.asarray(q, dtype=np.float64)
        if q.shape != (6,) or not np.isfinite(q).all():
            raise ValueError(f"q must be 6 finite numbers [x, y, psi, u, v, r], got {q!r}")
        att = None if attitude is None else np.reshape(attitude, (1, 2))
        self.place(np.array([i], dtype=np.int64), q[None], att)
        self._observe()

    def place_block(self, i: int, qb: Any) -> None:
        """Put env ``i``'s active block (the one to fetch next) at the state ``qb (6,)`` [m, m,
        rad, m/s, m/s, rad/s] directly, mid-episode, for tests and scripted scenarios; the
        observation follows, the progress term's potential is the old one. The next step moves
        it on as usual (a block left within tolerance of its slot attaches). Raises
        ``ValueError`` on a bad state, while the block is carried (it moves with the boat:
        place the boat) and when the bridge is complete (no block is left)."""
        qb = np.asarray(qb, dtype=np.float64)
        if qb.shape != (6,) or not np.isfinite(qb).all():
            raise ValueError(f"qb must be 6 finite numbers [x, y, psi, u, v, r], got {qb!r}")
        if not self.active[i]:
            raise ValueError("the bridge is complete: no block is left to place")
        if self.carrying[i]:
            raise ValueError("the carried block moves with the boat: place the boat instead")
        self.qb[:, i] = qb
        self._observe()

    # ------------------------------------------------------------------ info
    def placement_error(self) -> np.ndarray:
        """Mean distance of each env's placed blocks from their slots ``(N,)`` [m] (0: none)."""
        k = self.n_placed
        return np.where(k > 0, self.place_err.sum(axis=1) / np.maximum(k, 1), 0.0)

    def scene(self, i: int) -> Scene:
        size = (self.block.length_m, self.block.width_m)
        k = int(self.n_placed[i])
        blocks = [BlockView(self.placed[i, j].copy(), size, attached=True) for j in range(k)]
        if self.active[i]:
            blocks.append(BlockView(self.qb[:3, i].copy(), size, carried=bool(self.carrying[i])))
        magnet = bool(self.action[i, self.mag_col] > 0)
        docked = bool(self.carrying[i] or self.held[i])
        boat = dataclasses.replace(self.boat_view(i), magnet_on=magnet, docked=docked)
        d = self.design
        status = "done" if not self.active[i] else ("carrying" if self.carrying[i] else "pickup")
        return Scene(
            time_s=float(self.t[i]),
            boats=(boat,),
            targets=np.array([[d.pickup_x_m, d.pickup_y_m, d.pickup_heading_rad]]),
            target_labels=("pickup",),
            blocks=tuple(blocks),
            bridge_slots=self.slots,
            slot_size_m=size,
            wave_elevation=self.wave_elevation_fn(i),
            text=(
                f"Bridge ({k}/{self.n_blocks} placed, {status})",
                f"placement error {self.placement_error()[i]:.3f} m",
                f"reward {self.reward[i]:+.3f}",
            ),
        )

    def info(self, i: int) -> dict[str, Any]:
        out = self.boat_info(i)
        out["blocks_placed"] = int(self.n_placed[i])
        out["placement_error_m"] = float(self.placement_error()[i])
        out["carrying"] = bool(self.carrying[i])
        out["docked"] = bool(self.held[i])
        out["magnet_on"] = bool(self.action[i, self.mag_col] > 0)
        out["is_success"] = bool(self.success[i])
        out["energy_j"] = float(self.energy[i])
        out["block_q"] = self.qb[:, i].copy()
        out["reward_terms"] = dict(zip(task.BRIDGE_TERMS, self.terms[i].tolist(), strict=True))
        return out

    def infos(self) -> dict[str, Any]:
        out = self.boat_infos()
        out["blocks_placed"] = self.n_placed.copy()
        out["placement_error_m"] = self.placement_error()
        out["carrying"] = self.carrying.copy()
        out["docked"] = self.held.copy()
        out["magnet_on"] = self.action[:, self.mag_col] > 0
        out["is_success"] = self.success.copy()
        out["energy_j"] = self.energy.copy()
        out["block_q"] = self.qb.T.copy()
        out["reward_terms"] = {k: self.terms[:, j].copy() for j, k in enumerate(task.BRIDGE_TERMS)}
        return out


class BridgeEnv(CoreEnv):
    """Building a floating bridge with the TransBoat.

    ## Description
    As in the paper's bridge-construction experiment (Algorithm 1), the boat fetches
    ``n_blocks`` (6) building blocks one at a time from a fixed pickup point and assembles them
    into a straight floating bridge. Each block (0.5 m x 0.4 m x 0.15 m of EVA foam with a
    ferromagnetic plate and permanent magnets, 6.0 kg) is a passive floating body stepped by the
    same Fossen kernel as the boat, with its own mass and linear + quadratic damping.
    **Pickup**: with the magnet on, the boat's interface (on the bow outrigger) pulls the
    block's face and captures it inside the docking system's envelope (``tasks.docking``: gap <=
    4 cm, lateral <= 2.5 cm, yaw within +-45 deg, closing speed <= 0.15 m/s). **Delivery**: a
    captured block is carried rigidly, self-centred on the interface; boat and block move as one
    body (their masses and damping added). **Assembly**: a block whose centre comes within 4 cm
    of its slot along and across the bridge with its yaw within 10 deg (modulo 180 deg) attaches
    by its permanent magnets, which close the gap along the bridge (the offset across it stays:
    ``placement_error_m``); it is fixed from then on. The boat, still docked to it, is held
    until it switches the magnet off. **Release**: magnet off lets a carried block go; it floats
    on. The next block then appears at the pickup point. The bridge grows from ``(2.0, -1.5)`` m
    along ``+y``; the pickup point is ``(-2.0, 0)`` m, its face toward the pool centre; the boat
    starts at the centre facing it. Contact between bodies is not simulated (``collision``
    penalises the hull overlapping a block). Model and sources: ``docs/design/bridge.md``.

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
    ``Box`` float32 of ``len(BRIDGE_OBS) + n_actions`` entries, documented in
    :mod:`transboat_gym.tasks.bridge`:

    =====  ================================================================  ==========
    index  observation                                                       unit
    =====  ================================================================  ==========
    0-1    the current target, body frame: the block's face centre minus     m
           the interface (picking) or the slot minus the block's centre
           (carrying); 0 when done
    2-3    sin, cos of the heading error to the target                       -
    4-6    ``u, v, r`` (measured)                                            m/s, rad/s
    7-8    active block's centre minus the boat's, body frame                m
    9-10   active block's velocity, body frame                               m/s
    11-12  roll, pitch (0 in calm water with the paper fidelity)             rad
    13-14  carrying, docked to the bridge (0/1)                              -
    15     blocks placed / ``n_blocks``                                      -
    16     expansion ``l``                                                   m
    17     magnet (0/1)                                                      -
    18-    the last action (normalised, clipped)                             -
    =====  ================================================================  ==========

    Clipped to finite bounds (``tasks.bridge.OBS_LOW/OBS_HIGH``).

    ## Rewards
    Sum of ``progress`` (potential difference of the distance in entries 0-1),
    ``pickup`` (+ on a capture, - when a block is let go outside its slot), ``placement``
    (+ per attached block), ``placement_error`` (- per m of its distance from the slot),
    ``effort``, ``collision`` and ``wall`` (see :mod:`transboat_gym.tasks.bridge`);
    ``info["reward_terms"]`` holds each.

    ## Episode End
    Terminated when the bridge is complete (success, ``info["is_success"]``; every block is then
    within tolerance of its slot) or when the hull, or the carried block, touches the pool
    wall; truncated after ``max_episode_steps`` (default 6000 steps = 600 s).
    A step whose new state is not finite (forces or velocities far beyond the physical) is no
    episode end but an error, ``dynamics.NonFiniteStateError`` (a ``ValueError``); reset the
    env after it. ``dt`` is checked at construction against the RK4 stability limit.

    ## Arguments
    ``form``: ``contracted | expanded | free`` or an expansion in m; ``sea_state``: ``calm |
    turbulent`` or a wave object (on the boat only: the blocks feel no waves in v0);
    ``fidelity``: ``paper | realistic``; ``dt``: control step [s] (0.1); ``params``: ``paper``
    (Table II), ``identified`` or a JSON path (default: the fidelity's); ``randomize``
    (``identified`` with ``fidelity="realistic"``: a bootstrap boat per episode): relative
    scale of per-episode boat parameter randomisation
    in [0, 0.5] (0); ``n_blocks``: blocks in the bridge (``design``'s, 6); ``design``: a
    ``tasks.bridge_design.BridgeDesign`` (bridge origin and heading, pickup pose, attachment
    tolerances, start); ``block``: a ``tasks.blocks.BlockParams``; ``docking``: a
    ``tasks.docking.DockingParams`` (only the docking system's fields: interface, envelope,
    magnet); ``reward_weights``: a ``tasks.bridge.BridgeWeights``; ``obs_mode``: ``task`` (the
    Box above) or ``controller`` (a Dict of it and the measured state, clock and expansion,
    ``transboat_gym.envs.spec``).

    Info (SI): ``blocks_placed``, ``placement_error_m`` (mean distance of the placed blocks from
    their slots, 0 with none), ``carrying``, ``docked``, ``magnet_on``, ``is_success``,
    ``energy_j`` (``integral sum_i |f_i u_i| dt``, the thrusters' mechanical power, ``u_i`` the
    speed of thruster ``i``'s mount along its force), ``block_q`` (the active block's state),
    ``q``, ``thrust_n``, ``expansion_m``, ``time_s``, ``roll_rad``, ``pitch_rad``,
    ``reward_terms``.

    ## Starting State
    At rest at the design's start, ``+-start_noise_m`` and ``+-start_noise_rad`` (uniform); the
    first block at the pickup point.
    ``reset(seed=s, options={"q0": [x, y, psi, u, v, r], "expansion_m": l})`` starts the
    episode at that state [m, m, rad, m/s, m/s, rad/s] and expansion [m] (the free form's; a
    fixed form takes only its own) instead, after the same draws, with the observation and info
    of that start; the native vector env takes ``q0 (num_envs, 6)`` and ``expansion_m`` a
    number or ``(num_envs,)``. Other reset options raise and list these.

    ## Version History
    * v0: initial release.
    """

    core_class = BridgeCore
    options = _OPTIONS

    def place_boat(self, q: Any, attitude: Any = None) -> tuple[Any, dict[str, Any]]:
        """Put the boat at the state ``q (6,)`` [m, m, rad, m/s, m/s, rad/s] (and, if given,
        roll and pitch ``(2,)`` [rad]) mid-episode, for scripted scenarios
        (:meth:`BridgeCore.place_boat`: the task's state is kept). Returns the observation and
        info of that state, as ``reset`` does. To start an episode somewhere, use the reset
        option ``q0``. Raises ``ValueError`` on a bad state, and on hardware."""
        if not self._rngs:
            raise RuntimeError("call reset() before place_boat()")
        self.core.place_boat(0, q, attitude)
        return self._observer.one(0), self.core.info(0)

    def place_block(self, qb: Any) -> tuple[Any, dict[str, Any]]:
        """Put the active block (the one to fetch next, ``info["block_q"]``) at the state
        ``qb (6,)`` [m, m, rad, m/s, m/s, rad/s] mid-episode, for scripted scenarios
        (:meth:`BridgeCore.place_block`). Returns the observation and info of that state.
        Raises ``ValueError`` on a bad state, while the block is carried and when the bridge
        is complete."""
        if not self._rngs:
            raise RuntimeError("call reset() before place_block()")
        self.core.place_block(0, qb)
        return self._observer.one(0), self.core.info(0)


class BridgeVectorEnv(CoreVectorEnv):
    """``num_envs`` bridge-building boats stepped in a few batched kernel calls (native vector
    env).

    Takes the options of :class:`BridgeEnv` plus ``max_episode_steps`` and ``autoreset_mode``
    (see :class:`~.base.CoreVectorEnv`).
    """

    core_class = BridgeCore
    options = _OPTIONS
    default_max_episode_steps = DEFAULT_MAX_EPISODE_STEPS
