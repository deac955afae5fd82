"""The multi-boat planner baseline over ``construction_v0`` (:class:`FleetPlanner`): assignment,
order and policy in :mod:`.planner`, the fleet's layer over Algorithm 1 in :mod:`.modes`, right
of way in :mod:`.right_of_way`, what it reads each step in :mod:`.data`, modes and memory layout
in :mod:`.state`.
"""

from .planner import FleetPlanner

__all__ = ["FleetPlanner"]
