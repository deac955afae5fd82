"""Trained agents for transboat-gym: training (``train.py``), loading and the shipped agents.

``agents.load(name_or_path)`` returns a policy with SB3's ``predict``, evaluated like the
baselines; ``agents.available()`` lists the shipped agents. Needs the ``rl`` extra.
"""

import transboat_gym  # noqa: F401  (registers the env ids the agents act in)

from .loading import LoadedAgent, available, export_agent, load

__all__ = ["LoadedAgent", "available", "export_agent", "load"]
