"""What :class:`~baselines.fleet.FleetPlanner` reads each step: the fleet's state from the
controller observation of ``construction_v0`` (``obs_mode="controller"``,
:mod:`transboat_gym.multiagent.spec`), as arrays indexed like the env's lanes.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, NamedTuple

import numpy as np

from transboat_gym.multiagent.spec import FLEET_KEYS

__all__ = ["FleetData", "fleet_data"]


class FleetData(NamedTuple):
    """The fleet at one step.

    ``q (6, B)`` every body's state ``[x, y, psi, u, v, r]`` [m, m, rad, m/s, m/s, rad/s] by
    lane (the ``K`` boats, then the ``M`` blocks); ``l (K,)`` the expansions [m]; ``radius
    (K,)`` the boats' contact discs [m]; ``alive (K,)``; ``carried (K,)`` each boat's block
    (``-1``: none) and ``carrier (M,)`` each block's boat; ``filled (M,)`` each slot's block
    and ``slot_of (M,)`` each block's slot (``-1``: none); ``t (K,)`` the clocks [s];
    ``success``: every slot filled.
    """

    q: np.ndarray
    l: np.ndarray
    radius: np.ndarray
    alive: np.ndarray
    carried: np.ndarray
    carrier: np.ndarray
    filled: np.ndarray
    slot_of: np.ndarray
    t: np.ndarray
    success: bool


def fleet_data(entries: Mapping[str, Any], n_boats: int, n_blocks: int,
               hull_radius0_m: float) -> FleetData:  # fmt: skip
    """The :class:`FleetData` of an agent's controller observation (its fleet entries,
    :data:`~transboat_gym.multiagent.spec.FLEET_KEYS`); ``ValueError`` naming what is wrong."""
    K, M = n_boats, n_blocks
    missing = [k for k in FLEET_KEYS if k not in entries]
    if missing:
        raise ValueError(
            f"a controller observation of construction_v0 holds {', '.join(FLEET_KEYS)}; "
            f"missing {missing} (make the env with obs_mode='controller')"
        )
    shapes = {"q": (K + M, 6), "expansion": (K,), "alive": (K,), "carried": (K,),
              "filled": (M,), "time_s": (K,)}  # fmt: skip
    arr = {}
    for key, shape in shapes.items():
        a = np.asarray(entries[key])
        if a.shape != shape or not np.isfinite(a).all():
            raise ValueError(f"{key} must be {shape} finite numbers, got shape {a.shape}")
        arr[key] = a
    carried = arr["carried"].astype(np.int64)
    filled = arr["filled"].astype(np.int64)
    carrier = np.full(M, -1, dtype=np.int64)
    slot_of = np.full(M, -1, dtype=np.int64)
    for i, j in enumerate(carried):
        if j >= 0:
            carrier[j] = i
    for s, j in enumerate(filled):
        if j >= 0:
            slot_of[j] = s
    l = np.array(arr["expansion"], dtype=np.float64)
    return FleetData(
        q=np.ascontiguousarray(np.asarray(arr["q"], dtype=np.float64).T),
        l=l,
        radius=hull_radius0_m + l,
        alive=arr["alive"].astype(bool),
        carried=carried,
        carrier=carrier,
        filled=filled,
        slot_of=slot_of,
        t=np.array(arr["time_s"], dtype=np.float64),
        success=bool((filled >= 0).all()),
    )
