"""An opt-in learned residual on top of the identified physics (issue 16, item 6).

:mod:`.model`: the physics base, the network and its file, the open-loop simulation and the
held-out score (on :mod:`transboat_gym.sysid.grid`, as ``sysid.fit`` scores)
them; :mod:`.training`: the fit on training logs. See ``docs/design/residual.md``.
"""

from .model import (
    N_INPUTS,
    RESIDUAL_FORMAT,
    PhysicsBase,
    Residual,
    simulate_residual,
    validate_residual,
)
from .training import fit_residual, fit_residual_report, heading_mismatch_deg, residual_targets

__all__ = [
    "N_INPUTS",
    "RESIDUAL_FORMAT",
    "PhysicsBase",
    "Residual",
    "fit_residual",
    "fit_residual_report",
    "heading_mismatch_deg",
    "residual_targets",
    "simulate_residual",
    "validate_residual",
]
