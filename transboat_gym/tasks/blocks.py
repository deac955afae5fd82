"""The building block as a floating body: its parameters (:class:`BlockParams`), the damping
constants it takes over from the boat, and what a carried block adds to the boat's Eq. (18)
polynomials (:func:`carry_delta`, :func:`at_least_quadratic`). Shared by
``Bridge-v0`` (``envs/bridge.py``) and the fleet (``multiagent/``); the numba kernels that pick a
block up and carry it are in :mod:`.pickup`. Model and sources: ``docs/design/bridge.md``.

Geometry (pool frame, ``z`` down, ``y`` to starboard). A block is an ``L x W`` box, its body
``x`` along its length; its docking face (the ferromagnetic plate) is the long side at body
``+W/2 y``, outward normal ``n = (-sin psi_b, cos psi_b)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from ..dynamics.hull import HULL
from ..dynamics.mechanism import boat_length
from ..dynamics.params import HYDRO_NAMES, PAPER_PARAMS, TransBoatParams
from ..dynamics.water import WATER_DENSITY

__all__ = [
    "BOAT_DRAG_COEFFICIENT",
    "BOAT_LINEAR_DAMPING_PER_AREA",
    "BlockParams",
    "at_least_quadratic",
    "carry_delta",
    "check_number_fields",
]


#: The contracted boat's quadratic surge drag [kg/m] the blocks' drag coefficient is scaled
#: from: the value of the drag identified with Table II's masses held (before issue 16; the
#: identified plant now puts most of the boat's damping into the linear term). A constant, so
#: that the blocks, a task parameter, do not change with the boat's model.
_BOAT_X_UU_0 = 88.7249


def _boat_reference() -> tuple[float, float]:
    """The contracted boat's linear damping per wetted area [kg/(s m^2)] (Table II's ``X_u``
    over the wetted area of ``hull.HULL`` at its draft) and the drag coefficient its identified
    quadratic drag implies on its submerged frontal area (``dynamics.drag``, 1.2 m x draft)."""
    h = HULL
    area = h.main_length_m * h.main_width_m + 4 * h.outrigger_radial_m * h.outrigger_tangential_m
    draft = h.mass_kg / (h.water_density_kg_m3 * area)
    perimeter = 2 * (h.main_length_m + h.main_width_m) + 8 * (
        h.outrigger_radial_m + h.outrigger_tangential_m
    )
    wetted = area + perimeter * draft
    xu = float(PAPER_PARAMS.hydro(0.0).Xu)
    x_uu = _BOAT_X_UU_0
    frontal = float(boat_length(0.0)) * draft
    return xu / wetted, 2.0 * x_uu / (h.water_density_kg_m3 * frontal)


#: ~18.3 kg/(s m^2) and ~1.63: the boat's identified damping, carried over to the blocks.
BOAT_LINEAR_DAMPING_PER_AREA, BOAT_DRAG_COEFFICIENT = _boat_reference()


def check_number_fields(obj: object, prefix: str, positive: tuple[str, ...]) -> None:
    """Every field of the frozen dataclass ``obj`` but ``n_blocks`` as a finite ``float``
    (written back onto ``obj``), those named in ``positive`` also > 0; else a ``ValueError``
    naming ``<prefix>.<field>``."""
    for f in fields(obj):  # type: ignore[arg-type]
        value = getattr(obj, f.name)
        if f.name == "n_blocks":
            continue
        try:
            x = float(value)
        except (TypeError, ValueError):
            raise ValueError(f"{prefix}.{f.name} must be a number, got {value!r}") from None
        if not math.isfinite(x):
            raise ValueError(f"{prefix}.{f.name} must be finite, got {value!r}")
        if f.name in positive and x <= 0.0:
            raise ValueError(f"{prefix}.{f.name} must be > 0, got {value!r}")
        object.__setattr__(obj, f.name, x)


@dataclass(frozen=True)
class BlockParams:
    """A building block: a passive floating box (defaults and sources in
    ``docs/design/bridge.md``).

    Attributes:
        length_m, width_m, height_m: the box, along body x (the bridge) / y / z [m].
        foam_density_kg_m3: its buoyancy material (EVA, 160 kg/m^3 like the boat: paper).
        hardware_kg: ferromagnetic plate, permanent magnets and their mounts [kg] (estimate).
        linear_damping_kg_s_m2: linear damping per wetted area (the boat's, Table II).
        drag_coefficient: of the quadratic drag on the submerged frontal areas (the boat's).
        water_density_kg_m3: the pool's fresh water.
    """

    length_m: float = 0.5
    width_m: float = 0.4
    height_m: float = 0.15
    foam_density_kg_m3: float = 160.0
    hardware_kg: float = 1.2
    linear_damping_kg_s_m2: float = BOAT_LINEAR_DAMPING_PER_AREA
    drag_coefficient: float = BOAT_DRAG_COEFFICIENT
    water_density_kg_m3: float = WATER_DENSITY

    def __post_init__(self) -> None:
        positive = ("length_m", "width_m", "height_m", "foam_density_kg_m3", "water_density_kg_m3")
        check_number_fields(self, "block", positive)
        for name in ("hardware_kg", "linear_damping_kg_s_m2", "drag_coefficient"):
            if getattr(self, name) < 0.0:
                raise ValueError(f"block.{name} must be >= 0, got {getattr(self, name)!r}")
        if self.draft_m >= self.height_m:
            raise ValueError(
                f"block sinks: its draft {self.draft_m:.3f} m reaches its height "
                f"{self.height_m} m (lighter hardware_kg or a bigger box)"
            )

    @property
    def mass_kg(self) -> float:
        return self.foam_density_kg_m3 * self.length_m * self.width_m * self.height_m + (
            self.hardware_kg
        )

    @property
    def draft_m(self) -> float:
        """Wall-sided box in equilibrium: ``m / (rho L W)`` [m]."""
        return self.mass_kg / (self.water_density_kg_m3 * self.length_m * self.width_m)

    def hydro(self) -> tuple[float, float, float, float, float, float]:
        """``(m11, m22, m66, X_u, Y_v, N_r)`` of the block in its body frame, Eq. (9)'s form.

        Rigid body plus added mass; the added mass of a wall-sided section of draft ``T`` moving
        sideways is taken as ``rho pi T^2 / 2`` per unit length (a plate of depth ``T`` at the
        free surface, high-frequency limit), integrated over the side facing the motion.
        Damping: wetted area times ``linear_damping_kg_s_m2``; yaw as a surface spread like the
        bottom, ``N_r = X_u (L^2 + W^2) / 12``.
        """
        L, W, T = self.length_m, self.width_m, self.draft_m
        m = self.mass_kg
        k = self.water_density_kg_m3 * math.pi * T * T / 2.0
        xu = self.linear_damping_kg_s_m2 * (L * W + 2.0 * (L + W) * T)
        return (
            m + k * W,
            m + k * L,
            m * (L * L + W * W) / 12.0 + k * L**3 / 12.0,
            xu,
            xu,
            xu * (L * L + W * W) / 12.0,
        )

    def quadratic(self) -> tuple[float, float, float]:
        """``(X_|u|u, Y_|v|v, N_|r|r)`` [kg/m, kg/m, kg m^2]: ``rho C_D A / 2`` on the frontal
        area ``W T`` (surge) / ``L T`` (sway); yaw by strips, ``rho C_D T (L^4 + W^4) / 64``."""
        L, W, T = self.length_m, self.width_m, self.draft_m
        q = 0.5 * self.water_density_kg_m3 * self.drag_coefficient
        return q * W * T, q * L * T, q * T * (L**4 + W**4) / 32.0

    def coefficients(self) -> np.ndarray:
        """The block as the kernels' ``coef (1, 6, 1)``: constant ``m1 .. Nr``."""
        return np.array(self.hydro(), dtype=np.float64).reshape(1, 6, 1)


def carry_delta(block: BlockParams, carry_offset0_m: float, n_coef: int) -> np.ndarray:
    """What a carried block adds to the boat's Eq. (18) polynomials, ``(6, n_coef)`` (highest
    order first), with the block at body ``(d, 0)``, ``d = l + carry_offset0_m``, turned by
    ``pi/2`` (its x along the boat's y).

    The combined rigid body about the boat's centre: the block's surge/sway masses swap axes,
    yaw gains the parallel-axis terms ``m11 d^2`` and ``X_u d^2`` (polynomials in ``l``).
    The sway-yaw coupling ``m11 d`` is dropped: the model's ``M`` is diagonal (Eq. 10).
    """
    if n_coef < 3:
        raise ValueError("carry_delta needs quadratic polynomials (n_coef >= 3)")
    m11, m22, m66, xu, yv, nr = block.hydro()
    d0 = carry_offset0_m
    delta = np.zeros((6, n_coef))
    delta[0, -1], delta[1, -1] = m22, m11
    delta[2, -3:] = m11, 2.0 * m11 * d0, m66 + m11 * d0 * d0
    delta[3, -1], delta[4, -1] = yv, xu
    delta[5, -3:] = xu, 2.0 * xu * d0, nr + xu * d0 * d0
    return delta


def at_least_quadratic(params: TransBoatParams) -> TransBoatParams:
    """``params`` with every Eq. (18) polynomial at least quadratic (leading zeros: the same
    functions of ``l``), the order a carried block's parallel-axis terms need
    (:func:`carry_delta`); ``params`` itself when they all are."""
    short = {k: getattr(params, k) for k in HYDRO_NAMES if getattr(params, k).shape[-1] < 3}
    if not short:
        return params
    return params.replace(
        **{k: np.concatenate([np.zeros((*c.shape[:-1], 3 - c.shape[-1])), c], axis=-1)
           for k, c in short.items()}
    )  # fmt: skip
