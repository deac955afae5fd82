"""The bridge's geometry: its design (:class:`BridgeDesign`: the slots, the pickup pose, the
attachment tolerances, the start), the float array ``D`` of constants the bridge kernels take
(:func:`pack`, its layout as module constants) and the yaw error modulo ``pi`` a slot is
checked with (:func:`wrap_half`). Shared by ``Bridge-v0`` and the fleet (``multiagent/``, which
packs its own design into the same ``D``). Defaults and sources: ``docs/design/bridge.md``.

Slot ``k`` of the bridge has its centre ``(k + 1/2) L`` along the bridge's heading from its
origin and the block's yaw equal to that heading (a block fits either way round: yaw errors are
taken modulo ``pi``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from .blocks import BlockParams, check_number_fields

__all__ = [
    "HALF_L",
    "HALF_W",
    "HULL_HALF0",
    "L0",
    "M11",
    "M22",
    "M66",
    "NRR",
    "N_BLOCKS",
    "PICK_PSI",
    "PICK_X",
    "PICK_Y",
    "POOL_HALF",
    "TOL_POS",
    "TOL_YAW",
    "XUU",
    "YVV",
    "BridgeDesign",
    "pack",
    "wrap_half",
]


@dataclass(frozen=True)
class BridgeDesign:
    """The bridge, the pickup point and the start (pool frame; defaults in
    ``docs/design/bridge.md``).

    Attributes:
        n_blocks: blocks in the bridge (paper: 6), placed in slot order.
        origin_x_m, origin_y_m: the bridge's anchored end (its abutment) [m].
        heading_rad: the direction the bridge grows in [rad].
        pickup_x_m, pickup_y_m, pickup_heading_rad: where each next block appears, its yaw.
        attach_tolerance_m: largest offset of a block's centre from its slot, along the bridge
            (the gap to its neighbour) and across it, at which its permanent magnets take hold;
            they then close the gap, the offset across stays [m].
        attach_tolerance_rad: largest yaw error (modulo ``pi``) at which they take hold [rad].
        start_x_m, start_y_m, start_heading_rad: the boat's start pose.
        start_noise_m, start_noise_rad: half-widths of the uniform start noise.
    """

    n_blocks: int = 6
    origin_x_m: float = 2.0
    origin_y_m: float = -1.5
    heading_rad: float = math.pi / 2
    pickup_x_m: float = -2.0
    pickup_y_m: float = 0.0
    pickup_heading_rad: float = -math.pi / 2
    attach_tolerance_m: float = 0.04
    attach_tolerance_rad: float = math.radians(10.0)
    start_x_m: float = 0.0
    start_y_m: float = 0.0
    start_heading_rad: float = math.pi
    start_noise_m: float = 0.25
    start_noise_rad: float = 0.2

    def __post_init__(self) -> None:
        n = self.n_blocks
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
            raise ValueError(f"n_blocks must be a positive integer, got {n!r}")
        object.__setattr__(self, "n_blocks", int(n))
        check_number_fields(self, "design", ("attach_tolerance_m", "attach_tolerance_rad"))
        for name in ("start_noise_m", "start_noise_rad"):
            if getattr(self, name) < 0.0:
                raise ValueError(f"design.{name} must be >= 0, got {getattr(self, name)!r}")

    def slots(self, block: BlockParams) -> np.ndarray:
        """Design poses ``(n_blocks, 3)`` ``[x, y, psi]`` of the blocks [m, m, rad]."""
        k = (np.arange(self.n_blocks) + 0.5) * block.length_m
        c, s = math.cos(self.heading_rad), math.sin(self.heading_rad)
        return np.stack(
            [self.origin_x_m + k * c, self.origin_y_m + k * s, np.full(k.shape, self.heading_rad)],
            axis=1,
        )

    def check_fits(self, block: BlockParams, pool_half_m: float) -> None:
        """A ``ValueError`` unless every slot and the pickup block lie inside the pool."""
        half = 0.5 * math.hypot(block.length_m, block.width_m)
        for k, (x, y, _) in enumerate(self.slots(block)):
            if max(abs(x), abs(y)) + half > pool_half_m:
                raise ValueError(
                    f"a bridge of n_blocks={self.n_blocks} leaves the pool at slot {k} "
                    f"({x:.2f}, {y:.2f}) m; the pool spans +-{pool_half_m} m: fewer blocks or "
                    "another design.origin_* / heading_rad"
                )
        if max(abs(self.pickup_x_m), abs(self.pickup_y_m)) + half > pool_half_m:
            raise ValueError("design.pickup_* puts the pickup block outside the pool")


#: Layout of the packed array ``D (17,)`` the kernels take (:func:`pack`): the pickup pose [m, m,
#: rad], the attachment tolerances [m, rad], the block's half length and width [m], its masses
#: ``m11, m22`` [kg] and ``m66`` [kg m^2], its quadratic drag ``X_|u|u, Y_|v|v`` [kg/m] and
#: ``N_|r|r`` [kg m^2], the pool's half size [m], the contracted hull's half length [m], the
#: boat's ``L0`` [m] (``L = l + L0``) and the number of blocks (a float).
(PICK_X, PICK_Y, PICK_PSI, TOL_POS, TOL_YAW, HALF_L, HALF_W, M11, M22, M66, XUU, YVV, NRR,
 POOL_HALF, HULL_HALF0, L0, N_BLOCKS) = range(17)  # fmt: skip
_N_PACKED = N_BLOCKS + 1


def pack(
    design: BridgeDesign,
    block: BlockParams,
    pool_half_m: float,
    hull_half0_m: float,
    thruster_offset_m: float,
) -> np.ndarray:
    """The float array ``D (17,)`` the kernels take, filled by the names of its layout
    (``PICK_X`` ..., see above; the docking system's is ``DockingParams.pack``):
    ``pool_half_m`` the pool's half size, ``hull_half0_m`` the contracted hull's half length,
    ``thruster_offset_m`` the boat's ``L0`` [m]."""
    D = np.zeros(_N_PACKED)
    D[PICK_X], D[PICK_Y] = design.pickup_x_m, design.pickup_y_m
    D[PICK_PSI] = design.pickup_heading_rad
    D[TOL_POS], D[TOL_YAW] = design.attach_tolerance_m, design.attach_tolerance_rad
    D[HALF_L], D[HALF_W] = block.length_m / 2, block.width_m / 2
    D[M11], D[M22], D[M66], _, _, _ = block.hydro()
    D[XUU], D[YVV], D[NRR] = block.quadratic()
    D[POOL_HALF], D[HULL_HALF0], D[L0] = pool_half_m, hull_half0_m, thruster_offset_m
    D[N_BLOCKS] = design.n_blocks
    return D


@njit(cache=True, error_model="numpy", inline="always")
def wrap_half(a):
    """``a`` [rad] modulo ``pi`` into ``[-pi/2, pi/2]``: the yaw error of a block against its
    slot (it fits either way round)."""
    return a - math.pi * math.floor(a / math.pi + 0.5)
