"""The batched core of the construction env: ``K`` boats and ``M`` blocks as the lanes of one
state array, stepped by one call of the Fossen kernel per control step, then the contacts and
the task's kernels. No PettingZoo here (``construction_v0`` wires it).

Per step: ``construction_forces`` (magnet pulls, carried-block drag) -> the boats' actions
decoded (``envs.actions``) -> ``dynamics.kernels.plant_step_soa`` on all ``K + M`` lanes (the
boats with their per-boat Eq. (18) coefficients, a carried block's added in; the blocks with
their constant coefficients, zero thrust and their quadratic drag) -> ``settle`` (fixed bodies,
carried blocks) -> ``contact.resolve_contacts`` -> ``construction_transition`` ->
``construction_observe``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..dynamics import kernels as dyn
from ..dynamics import mechanism
from ..dynamics.hull import HULL
from ..dynamics.params import load_params
from ..dynamics.stability import NonFiniteStateError, check_stable_coefficients
from ..envs.actions import check_action_batch, decode_actions, servo_expansion, tick
from ..envs.boats import BoatBatch
from ..envs.options import parse_instance
from ..tasks import bridge as task
from ..tasks.blocks import BlockParams, at_least_quadratic, carry_delta
from ..tasks.bridge_design import BridgeDesign, pack
from ..tasks.docking import DockingParams
from ..tasks.references import POOL_HALF_SIZE_M
from . import kernels as mk
from .contact import ContactParams, contact_scratch, resolve_contacts
from .layout import ConstructionDesign, Layout, parse_layout

__all__ = ["MAX_BOATS", "ConstructionCore"]

MAX_BOATS = 8
_HULL_HALF0 = mechanism.CONTRACTED_HALF_LENGTH_M
_NO_CURRENT = np.zeros((2, 1))
#: bounds of the neighbour features (present, dx, dy, sin, cos, du, dv, l) and
#: (present, dx, dy, sin, cos, carried, placed)
_BOAT_HIGH = np.array([1, 10, 10, 1, 1, 6, 6, 0.5])
_BOAT_LOW = np.array([0, -10, -10, -1, -1, -6, -6, 0])
_BLOCK_HIGH = np.array([1, 10, 10, 1, 1, 1, 1])
_BLOCK_LOW = np.array([0, -10, -10, -1, -1, 0, 0])


def diverged_lanes(q: np.ndarray, n_boats: int, t: float, dt: float) -> NonFiniteStateError:
    """The error of a step that left some lanes of ``q (6, K + M)`` not finite: names the boats
    and blocks, the time [s] and ``dt`` [s]."""
    bad = np.flatnonzero(~np.isfinite(q).all(axis=0)).tolist()
    what = [f"boat {i}" if i < n_boats else f"block {i - n_boats}" for i in bad]
    return NonFiniteStateError(
        f"the state of {', '.join(what[:8]) or 'a body'} is not finite after the step from "
        f"t = {t:.4g} s (dt = {dt:g} s): the simulation diverged; reset the env"
    )


def _count(value: Any, name: str, lo: int, hi: int | None) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise ValueError(f"{name} must be an integer, got {value!r}")
    if value < lo or (hi is not None and value > hi):
        allowed = f"{lo}..{hi}" if hi is not None else f">= {lo}"
        raise ValueError(f"{name}={value} is out of range; allowed: {allowed}")
    return int(value)


class ConstructionCore:
    """``n_boats`` boats building ``layout`` from ``n_blocks`` blocks (see
    ``construction_v0.raw_env`` for the options)."""

    def __init__(
        self,
        n_boats: int = 2,
        n_blocks: int = 6,
        layout: Any = "bridge",
        *,
        form: Any = "contracted",
        dt: float = 0.1,
        params: Any = None,
        design: ConstructionDesign | None = None,
        block: BlockParams | None = None,
        docking: DockingParams | None = None,
        reward_weights: task.BridgeWeights | None = None,
        contact: ContactParams | None = None,
        n_near_boats: int = 3,
        n_near_blocks: int = 4,
    ) -> None:
        K = _count(n_boats, "n_boats", 1, MAX_BOATS)
        M = _count(n_blocks, "n_blocks", 1, None)
        self.layout: Layout = parse_layout(layout)
        self.n_near_boats = _count(n_near_boats, "n_near_boats", 0, 7)
        self.n_near_blocks = _count(n_near_blocks, "n_near_blocks", 0, 32)
        self.design: ConstructionDesign = parse_instance(design, ConstructionDesign, "design")
        self.block: BlockParams = parse_instance(block, BlockParams, "block")
        self.docking: DockingParams = parse_instance(docking, DockingParams, "docking")
        self.weights: task.BridgeWeights = parse_instance(
            reward_weights, task.BridgeWeights, "reward_weights"
        )
        self.contact: ContactParams = parse_instance(contact, ContactParams, "contact")
        # the boats' options, parsed and checked by the single envs' own code
        self.boats = BoatBatch(
            K, form=form, dt=dt, params=at_least_quadratic(load_params(params)),
            extra_actions=("magnet",),
        )  # fmt: skip
        bb = self.boats
        self.K, self.M, self.B = K, M, K + M
        self.dt, self.L0, self.n_act = bb.dt, bb.L0, bb.n_act
        self.mag_col = self.n_act - 1
        d = self.design
        self.slots = np.ascontiguousarray(d.slots(self.layout, M, self.block))
        self.pred = d.predecessors(self.layout, M)
        self.depot = d.depot(M, self.block, POOL_HALF_SIZE_M)
        self._check_fits(np.concatenate([self.slots, self.depot]))
        radius0 = mechanism.boat_half_length(bb.form.l_m)
        spots = d.start_spots(
            np.concatenate([self.slots, self.depot]), self.block, radius0, POOL_HALF_SIZE_M
        )
        if K > len(spots):
            raise ValueError(
                f"n_boats={K} does not fit: the pool holds at most {len(spots)} "
                f"{bb.form.mode.value} boats beside a {self.layout.value} of {M} blocks and its "
                f"depot; allowed: n_boats in 1..{len(spots)} (or fewer blocks, the contracted "
                "form, another design)"
            )
        self.spots = spots[:K]
        bridge_design = BridgeDesign(
            n_blocks=M, attach_tolerance_m=d.attach_tolerance_m,
            attach_tolerance_rad=d.attach_tolerance_rad, pickup_x_m=float(self.depot[0, 0]),
            pickup_y_m=float(self.depot[0, 1]), pickup_heading_rad=float(self.depot[0, 2]),
        )  # fmt: skip
        self._P = self.docking.pack(self.L0, HULL.outrigger_radial_m / 2)
        self._D = pack(bridge_design, self.block, POOL_HALF_SIZE_M, _HULL_HALF0, self.L0)
        self._w = self.weights.as_array()
        self._cp = self.contact.pack(POOL_HALF_SIZE_M)

        kc = bb.coef.shape[2]
        carry0 = self.L0 + self.docking.interface_offset_m + self.block.width_m / 2
        self._delta = carry_delta(self.block, carry0, kc)
        self._base = np.array(np.broadcast_to(bb.coef, (K, 6, kc)))
        self.coef = np.zeros((self.B, 6, kc))
        self.coef[K:, :, -1] = self.block.coefficients()[0, :, 0]
        # a carried block changes the boat's M and D, and the block is a body of its own
        carrying = self._base[0] + self._delta
        check_stable_coefficients(self.dt, carrying, bb.params, "a boat carrying the block")
        if self.M:
            check_stable_coefficients(self.dt, self.coef[K], bb.params, "the block")
        self.quad = np.zeros((3, self.B))
        self.quad[:, K:] = np.array(self.block.quadratic())[:, None]
        self.radius = np.zeros(self.B)
        self.hull_radius0 = _HULL_HALF0  # a boat's contact disc at l = 0 [m]
        self.half = np.array([self.block.length_m / 2, self.block.width_m / 2])

        B = self.B
        self.q = np.zeros((6, B))
        self.f = np.zeros((4, B))
        self.l_step = np.zeros(B)
        self.l = np.zeros(K)
        self._l_mid = np.zeros(K)
        self._l_cmd = np.zeros(K)
        self._magnet = np.zeros(K, dtype=np.bool_)
        self._exp_col = 4 if bb.form.free else -1
        self._f_boats = np.zeros((4, K))
        self.t, self.steps = np.zeros(K), np.zeros(K, dtype=np.int64)
        self.action = np.zeros((K, self.n_act))
        self.tau = np.zeros((3, B))
        self.owner = np.zeros(B, dtype=np.int64)
        self.inv = np.zeros((3, B))
        self.touched = np.zeros(B, dtype=np.int64)
        self.boat_touched = np.zeros(B, dtype=np.int64)
        self._depth = np.zeros(1)
        self._contact_work = contact_scratch(B)  # made once: a resolution allocates nothing
        # the per-boat and per-block task state, one record each (kernels.BOAT_STATE,
        # BLOCK_STATE), passed to the kernels as one argument each; the attributes below are
        # views of their fields (not copies)
        self.boat_state = np.zeros(K, dtype=mk.BOAT_STATE)
        self.block_state = np.zeros(M, dtype=mk.BLOCK_STATE)
        bs, ks = self.boat_state, self.block_state
        self.closing0, self.pick = bs["closing0"], bs["pick"]
        self.carried = bs["carried"]
        self.carried[:] = -1
        self.carrier = ks["carrier"]
        self.carrier[:] = -1
        self.held, self.alive = bs["held"], bs["alive"]
        self.alive[:] = True
        self.hold = bs["hold"]
        self.slot_of = ks["slot_of"]
        self.slot_of[:] = -1
        self.filled = np.full(M, -1, dtype=np.int64)
        self.place_pose, self.place_err = ks["place_pose"], ks["place_err"]
        self.energy, self.d_last = bs["energy"], bs["d_last"]
        self.key_last = bs["key_last"]
        self.wall_hit = bs["wall_hit"]
        self.terms = np.zeros((K, mk.N_TERMS))
        self.reward = np.zeros(K)
        self.n_filled = 0
        self.depth_left = 0.0  # deepest penetration after the last contact resolution [m]
        self.depth_found = 0.0  # ... and before it
        nb, nk = self.n_near_boats, self.n_near_blocks
        lo = np.concatenate([task.OBS_LOW, -np.ones(self.n_act), np.tile(_BOAT_LOW, nb),
                             np.tile(_BLOCK_LOW, nk)])  # fmt: skip
        hi = np.concatenate([task.OBS_HIGH, np.ones(self.n_act), np.tile(_BOAT_HIGH, nb),
                             np.tile(_BLOCK_HIGH, nk)])  # fmt: skip
        self.obs_low = np.ascontiguousarray(lo, dtype=np.float64)
        self.obs_high = np.ascontiguousarray(hi, dtype=np.float64)
        self.obs = np.zeros((K, len(lo)))

    def _check_fits(self, poses: np.ndarray) -> None:
        half = 0.5 * float(np.hypot(self.block.length_m, self.block.width_m))
        for k, (x, y, _) in enumerate(poses):
            if max(abs(x), abs(y)) + half > POOL_HALF_SIZE_M:
                what = f"slot {k}" if k < self.M else f"depot place {k - self.M}"
                raise ValueError(
                    f"a {self.layout.value} of n_blocks={self.M} does not fit the pool "
                    f"(+-{POOL_HALF_SIZE_M} m): {what} lies at ({x:.2f}, {y:.2f}) m; use fewer "
                    "blocks, the platform layout, or another design"
                )

    # ------------------------------------------------------------------ reset and step
    def reset(self, rng: np.random.Generator, q0: np.ndarray | None = None) -> None:
        """Boats at their start spots (uniform noise, drawn boat by boat: x, y, psi), blocks
        at rest in the depot, nothing carried or placed. ``q0 (K, 6)`` [m, m, rad, m/s, m/s,
        rad/s], if given, places the boats there instead (the noise is drawn all the same)."""
        d, K = self.design, self.K
        scale = np.array([d.start_noise_m, d.start_noise_m, d.start_noise_rad])
        self.q[:] = 0.0
        for i in range(K):
            noise = rng.uniform(-1.0, 1.0, 3) * scale
            self.q[:2, i] = self.spots[i] + noise[:2]
            self.q[2, i] = d.start_heading_rad + noise[2]
        if q0 is not None:
            self.q[:, :K] = np.asarray(q0, dtype=np.float64).T
        self.q[:3, K:] = self.depot.T
        self.l[:] = self.boats.form.l_m
        self.coef[:K] = self._base
        self.radius[:K] = mechanism.boat_half_length(self.l)
        for arr in (self.t, self.steps, self.action, self.energy, self.terms, self.reward,
                    self.place_err, self.tau):  # fmt: skip
            arr[...] = 0
        for arr in (self.carried, self.carrier, self.slot_of, self.filled):
            arr[:] = -1
        self.held[:], self.alive[:], self.wall_hit[:] = False, True, False
        self.n_filled = 0
        self._settle()
        mk.init_progress(
            self.q, self.l, K, self.boat_state, self.block_state, self.filled, self.pred,
            self.slots, self._P, self._D,
        )  # fmt: skip
        self.observe()

    def step(self, action: Any) -> None:
        """Advance by ``dt`` with ``action (K, n_act)`` (dead boats' rows are ignored)."""
        K = self.K
        a = check_action_batch(action, K, self.n_act)
        a = np.where(self.alive[:, None], a, 0.0)
        if self.boats.form.free:  # a dead boat keeps its expansion
            a[~self.alive, 4] = 4.0 * self.l[~self.alive] - 1.0
        mk.construction_forces(
            self.q, self.l, a, self.mag_col, K, self.boat_state, self.block_state, self._base,
            self._P, self._D, self.dt, self.tau,
        )  # fmt: skip
        bb = self.boats
        if decode_actions(a, bb.f_pos, bb.f_neg, self._exp_col, self.mag_col, self.action,
                          self._f_boats, self._l_cmd, self._magnet):  # fmt: skip
            raise ValueError("action must be finite, got NaN or inf")  # nothing changed
        self.f[:, :K] = self._f_boats
        l_mid = self.l
        if bb.form.free:
            l_mid = self._l_mid
            servo_expansion(self._l_cmd, self.l, bb.servo_step_m, l_mid)
            self.radius[:K] = mechanism.boat_half_length(self.l)
        self.l_step[:K] = l_mid
        # every boat and block of the env in one call of the Fossen kernel
        if dyn.plant_step_soa(
            self.q, self.f, self.l_step, self.dt, self.coef, self.L0, self.tau, _NO_CURRENT,
            self.quad, self.q,
        ):  # fmt: skip
            raise diverged_lanes(self.q, K, float(self.t[0]), self.dt)
        tick(self.t, self.steps, self.dt)
        self._settle()
        self.n_filled = mk.construction_transition(
            self.q, self.l, self.f, self.action, self.mag_col, K, self.touched, self.boat_state,
            self.block_state, self.filled, self.pred, self.slots, self.coef, self._base,
            self._delta, self._P, self._D, self._w, self.dt, self.terms, self.reward,
        )  # fmt: skip
        self.observe()

    def _settle(self) -> None:
        mk.settle(
            self.q, self.l, self.K, self.boat_state, self.block_state, self.coef, self._P,
            self._D, self.owner, self.inv,
        )  # fmt: skip
        self.depth_left = resolve_contacts(
            self.q, self.radius, self.half, self.owner, self.inv, self._cp, self.K, self.touched,
            self.boat_touched, self._depth, *self._contact_work,
        )  # fmt: skip
        self.depth_found = float(self._depth[0])

    def observe(self) -> None:
        mk.construction_observe(
            self.q, self.l, self.action, self.mag_col, self.K, self.boat_state,
            self.block_state, self.filled, self.pred, self.slots, self._P, self._D,
            self.obs_low, self.obs_high, self.n_near_boats, self.n_near_blocks, self.obs,
        )  # fmt: skip

    # ------------------------------------------------------------------ info
    @property
    def success(self) -> bool:
        return self.n_filled == self.M

    def momentum(self) -> np.ndarray:
        """Pool-frame generalised momentum ``R M nu`` of every body ``(B, 2)`` [kg m/s] (a
        carried block's is in its boat's combined mass)."""
        out = np.zeros((self.B, 2))
        for b in range(self.B):
            lb = self.l[b] if b < self.K else 0.0
            m1 = np.polyval(self.coef[b, 0], lb)
            m2 = np.polyval(self.coef[b, 1], lb)
            c, s = np.cos(self.q[2, b]), np.sin(self.q[2, b])
            pu, pv = m1 * self.q[3, b], m2 * self.q[4, b]
            out[b] = c * pu - s * pv, s * pu + c * pv
        return out
