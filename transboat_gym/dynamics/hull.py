"""The hull as the waves and the hydrostatics see it: the TransBoat's waterplane and mass.

:class:`Hull` is five wall-sided rectangles at one draft, a square main hull and four
outriggers whose centres sit at ``L = l + 0.4435`` on the body axes; :data:`HULL` is the
default. The wave loads (:mod:`.wave_loads`), roll and pitch (:mod:`.attitude`) and the tasks'
contact and drag models read it. Dimensions and sources: ``docs/design/effects.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .scalars import set_scalar_fields
from .water import WATER_DENSITY

__all__ = ["HULL", "Hull"]


@dataclass(frozen=True)
class Hull:
    """Waterplane and hydrostatics of the TransBoat as the waves see it (no drawing is published:
    dimensions chosen to match Table I, see ``docs/design/effects.md``).

    The waterplane is five wall-sided rectangles at one draft: a square main hull at the centre
    and four outriggers whose centres sit at ``L = l + 0.4435`` on the body axes (stern, starboard,
    bow, port: thrusters 1-4), so the span is ``2 (L + outrigger_radial_m / 2)`` = 1.2 m at
    ``l = 0`` and 2.2 m at ``l = 0.5`` m (Table I).

    Attributes:
        mass_kg: displacement (Table I: 42 kg) > 0.
        main_length_m, main_width_m: main hull waterplane along body x / y > 0 [m].
        outrigger_radial_m, outrigger_tangential_m: each outrigger's waterplane along / across
            its arm > 0 [m].
        cog_height_m: centre of gravity above the keel (``KG``) >= 0 [m].
        water_density_kg_m3: > 0 (fresh water, the pool).
        inertia_coefficient: scale on the horizontal Froude-Krylov loads (1: pure Froude-Krylov;
            a Morison-type ``C_M = 1 + C_A`` accounts for diffraction), in [0, 3].
        reflection_coefficient: ``R`` in the mean drift ``0.5 rho g a^2 B R^2``, in [0, 1]; ``None``
            for Ursell's (1947) fixed thin barrier of the hull's draft, ``R(k T)``.
    """

    mass_kg: float = 42.0
    main_length_m: float = 0.56
    main_width_m: float = 0.56
    outrigger_radial_m: float = 0.313
    outrigger_tangential_m: float = 0.25
    cog_height_m: float = 0.15
    water_density_kg_m3: float = WATER_DENSITY
    inertia_coefficient: float = 1.0
    reflection_coefficient: float | None = None

    def __post_init__(self) -> None:
        pos = (0.0, math.inf, "", True)
        set_scalar_fields(
            self,
            "hull.",
            mass_kg=(0.0, math.inf, "kg", True),
            main_length_m=pos,
            main_width_m=pos,
            outrigger_radial_m=pos,
            outrigger_tangential_m=pos,
            cog_height_m=(0.0, 10.0, "m"),
            water_density_kg_m3=pos,
            inertia_coefficient=(0.0, 3.0, ""),
            reflection_coefficient=(0.0, 1.0, ""),
        )

    @property
    def waterplane_area_m2(self) -> float:
        return (
            self.main_length_m * self.main_width_m
            + 4.0 * self.outrigger_radial_m * self.outrigger_tangential_m
        )

    @property
    def displacement_m3(self) -> float:
        return self.mass_kg / self.water_density_kg_m3

    @property
    def draft_m(self) -> float:
        """``T = volume / waterplane area`` [m]: wall-sided hulls, one draft for every ``l``."""
        return self.displacement_m3 / self.waterplane_area_m2

    def patches(self, L: Any) -> tuple[np.ndarray, np.ndarray]:
        """Rectangles of the waterplane: centres ``(..., 5, 2)`` [m] (body x, y) for lever arms
        ``L (...)`` [m], and sizes ``(5, 2)`` [m]; order main, stern, starboard, bow, port."""
        L = np.asarray(L, dtype=np.float64)[..., None]
        zero = np.zeros_like(L)
        cx = np.concatenate([zero, -L, zero, L, zero], axis=-1)
        cy = np.concatenate([zero, zero, L, zero, -L], axis=-1)
        r, t = self.outrigger_radial_m, self.outrigger_tangential_m
        sizes = np.array([[self.main_length_m, self.main_width_m], [r, t], [t, r], [r, t], [t, r]])
        return np.stack([cx, cy], axis=-1), sizes


#: The default hull (dimensions in ``docs/design/effects.md``).
HULL = Hull()
