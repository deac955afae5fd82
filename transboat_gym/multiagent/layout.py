"""What the fleet builds and where everything starts: the structure's slots (a straight bridge or
a rectangular platform), the depot of floating blocks, and the boats' start spots.

Pool frame as everywhere (``z`` down, the pool spans ``+-POOL_HALF_SIZE_M``). Slot ``(r, c)``
of a structure with heading ``h`` and origin ``o`` has its centre at ``o + (c + 1/2) L e_h + r W
e_h'`` with ``e_h = (cos h, sin h)`` and ``e_h'`` turned by ``+pi/2``; the block's yaw is ``h``.
With the default heading (``+y``) the rows grow toward the pool centre (``-x``), the side the
blocks' docking faces look at. The bridge is row 0 only (the single-boat env's slots exactly).
A slot can take a block once its neighbour toward the origin in its row is placed (``c = 0``:
the abutment), so every row grows from its anchored end, as the bridge does.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, fields

import numpy as np

from ..tasks.blocks import BlockParams
from ..validation import parse_enum

__all__ = ["ConstructionDesign", "Layout", "parse_layout"]


class Layout(str, enum.Enum):
    """The structure the fleet builds."""

    BRIDGE = "bridge"  # one row of blocks end to end (the paper's bridge)
    PLATFORM = "platform"  # ``platform_rows`` such rows side by side


def parse_layout(spec: object) -> Layout:
    return parse_enum(Layout, spec, "layout")


@dataclass(frozen=True)
class ConstructionDesign:
    """The structure, the depot and the start (pool frame; ``docs/design/multiagent.md``).

    Attributes:
        origin_x_m, origin_y_m: the structure's anchored corner (the bridge's abutment) [m].
        heading_rad: the direction its rows grow in [rad].
        platform_rows: rows of the platform layout (the bridge has one); ``n_blocks`` must be
            a multiple of it.
        attach_tolerance_m, attach_tolerance_rad: as ``tasks.bridge_design.BridgeDesign``'s.
        depot_x_m: the depot's first column (blocks waiting, face toward ``+x``) [m].
        depot_pitch_x_m, depot_pitch_y_m: spacing of the depot's columns and rows [m].
        depot_heading_rad: the waiting blocks' yaw (the single env's pickup yaw).
        start_heading_rad: the boats' start heading; start_noise_m, start_noise_rad: uniform
            half-widths of their start noise.
        start_clearance_m: free water kept between start discs, blocks, slots and walls [m].
    """

    origin_x_m: float = 2.0
    origin_y_m: float = -1.5
    heading_rad: float = math.pi / 2
    platform_rows: int = 2
    attach_tolerance_m: float = 0.04
    attach_tolerance_rad: float = math.radians(10.0)
    depot_x_m: float = -2.6
    depot_pitch_x_m: float = 0.6
    depot_pitch_y_m: float = 0.6
    depot_heading_rad: float = -math.pi / 2
    start_heading_rad: float = math.pi
    start_noise_m: float = 0.04
    start_noise_rad: float = 0.2
    start_clearance_m: float = 0.1

    def __post_init__(self) -> None:
        rows = self.platform_rows
        if isinstance(rows, bool) or not isinstance(rows, (int, np.integer)) or rows < 1:
            raise ValueError(f"design.platform_rows must be a positive integer, got {rows!r}")
        object.__setattr__(self, "platform_rows", int(rows))
        for f in fields(self):
            if f.name == "platform_rows":
                continue
            value = getattr(self, f.name)
            try:
                x = float(value)
            except (TypeError, ValueError):
                raise ValueError(f"design.{f.name} must be a number, got {value!r}") from None
            if not math.isfinite(x):
                raise ValueError(f"design.{f.name} must be finite, got {value!r}")
            object.__setattr__(self, f.name, x)
        for name in ("attach_tolerance_m", "attach_tolerance_rad", "depot_pitch_x_m",
                     "depot_pitch_y_m"):  # fmt: skip
            if getattr(self, name) <= 0.0:
                raise ValueError(f"design.{name} must be > 0, got {getattr(self, name)!r}")
        for name in ("start_noise_m", "start_noise_rad", "start_clearance_m"):
            if getattr(self, name) < 0.0:
                raise ValueError(f"design.{name} must be >= 0, got {getattr(self, name)!r}")

    # ------------------------------------------------------------------ structure
    def shape(self, layout: Layout, n_blocks: int) -> tuple[int, int]:
        """``(rows, columns)`` of the structure, or a ``ValueError`` saying what is allowed."""
        rows = 1 if layout is Layout.BRIDGE else self.platform_rows
        if n_blocks % rows:
            raise ValueError(
                f"a platform of {rows} rows needs n_blocks to be a multiple of {rows}, got "
                f"{n_blocks}; allowed: {', '.join(str(rows * k) for k in range(1, 7))}, ... "
                "(or another design.platform_rows)"
            )
        return rows, n_blocks // rows

    def slots(self, layout: Layout, n_blocks: int, block: BlockParams) -> np.ndarray:
        """Slot poses ``(n_blocks, 3)`` ``[x, y, psi]``, row by row [m, m, rad]."""
        rows, cols = self.shape(layout, n_blocks)
        h = self.heading_rad
        ex, ey = math.cos(h), math.sin(h)
        out = np.zeros((n_blocks, 3))
        for r in range(rows):
            for c in range(cols):
                along, across = (c + 0.5) * block.length_m, r * block.width_m
                out[r * cols + c] = (
                    self.origin_x_m + along * ex - across * ey,
                    self.origin_y_m + along * ey + across * ex,
                    h,
                )
        return out

    def predecessors(self, layout: Layout, n_blocks: int) -> np.ndarray:
        """``(n_blocks,)``: the slot that must be filled before each (``-1``: none)."""
        _, cols = self.shape(layout, n_blocks)
        k = np.arange(n_blocks)
        return np.where(k % cols == 0, -1, k - 1).astype(np.int64)

    def depot(self, n_blocks: int, block: BlockParams, pool_half_m: float) -> np.ndarray:
        """Start poses ``(n_blocks, 3)`` of the blocks: columns from ``depot_x_m`` inward, each
        filled from the pool's centre line outward."""
        lim = pool_half_m - 0.5 * math.hypot(block.length_m, block.width_m)
        per_col = math.floor(2.0 * lim / self.depot_pitch_y_m) + 1
        ys = (np.arange(per_col) - (per_col - 1) / 2) * self.depot_pitch_y_m
        ys = ys[np.argsort(np.abs(ys), kind="stable")]
        out = np.zeros((n_blocks, 3))
        for j in range(n_blocks):
            col, row = divmod(j, per_col)
            out[j] = self.depot_x_m + col * self.depot_pitch_x_m, ys[row], self.depot_heading_rad
        return out

    def start_spots(
        self, blocks: np.ndarray, block: BlockParams, radius: float, pool_half_m: float
    ) -> np.ndarray:
        """Every boat start spot ``(S, 2)`` [m]: greedy on a 5 cm grid, nearest the pool's
        centre first, each disc of ``radius`` (+ noise and clearance) clear of the walls, of
        the ``blocks (B, 3)`` rectangles (depot and slots) and of the spots already taken."""
        r = radius + self.start_noise_m + self.start_clearance_m
        lim = pool_half_m - r
        if lim <= 0.0:
            return np.zeros((0, 2))
        g = np.arange(-lim, lim + 1e-9, 0.05)
        gx, gy = np.meshgrid(g, g, indexing="ij")
        cand = np.stack([gx.ravel(), gy.ravel()], axis=1)
        ok = np.ones(len(cand), dtype=bool)
        hl, hw = block.length_m / 2, block.width_m / 2
        for bx, by, bpsi in blocks:
            c, s = math.cos(bpsi), math.sin(bpsi)
            dx, dy = cand[:, 0] - bx, cand[:, 1] - by
            ex, ey = c * dx + s * dy, -s * dx + c * dy
            px, py = np.clip(ex, -hl, hl), np.clip(ey, -hw, hw)
            ok &= (ex - px) ** 2 + (ey - py) ** 2 >= r * r
        cand = cand[ok]
        cand = cand[np.lexsort((cand[:, 1], cand[:, 0], np.hypot(cand[:, 0], cand[:, 1])))]
        spots: list[np.ndarray] = []
        gap2 = (2.0 * (radius + self.start_noise_m) + self.start_clearance_m) ** 2
        for p in cand:
            if all(((p - q) ** 2).sum() >= gap2 for q in spots):
                spots.append(p)
        return np.array(spots).reshape(-1, 2)
