"""The water the boat floats in: gravity, the pool's fresh water and its depth (SI units)."""

from __future__ import annotations

__all__ = ["GRAVITY", "POOL_DEPTH_M", "WATER_DENSITY"]

GRAVITY = 9.80665  # m/s^2
WATER_DENSITY = 998.2  # kg/m^3, fresh water at 20 C (the pool)
POOL_DEPTH_M = 0.4  # the paper's pool: 6 m x 6 m x 0.4 m
