"""The multi-boat planner baseline over ``construction_v0`` (:class:`FleetPlanner`): modes and
policy in :mod:`.planner`, right of way in :mod:`.right_of_way`, memory layout in :mod:`.state`.
"""

from .planner import FleetPlanner

__all__ = ["FleetPlanner"]
