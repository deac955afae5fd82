"""Multi-agent TransBoat environments (PettingZoo; the ``marl`` extra).

``construction_v0``: a fleet of boats building a bridge or a platform from floating blocks.
Importing :mod:`transboat_gym` does not import this package (nor PettingZoo).
"""
