"""System identification of the TransBoat's hydrodynamic parameters (paper Section III-B).

:mod:`.manoeuvres` makes (or smooths) the straight, circle and spin takes; :mod:`.logs` reads
and checks logs (CSV, Parquet, Motive, the hardware backend's JSON lines); :mod:`.models` holds
the two model structures (``paper``, ``rich``); :mod:`.fit` solves Eq. (17) at each expansion,
regresses Eq. (18) across them and validates on held-out logs; :mod:`.whole` identifies the
realistic plant as a whole (hull per expansion, one in-water thrust calibration, the lag);
:mod:`.residual` is an opt-in learned residual on top of any physics; :mod:`.results` writes the
parameter file and the tables, :mod:`.plots` the Fig. 8-style figures; :mod:`.cli` is
``transboat-sysid``.
"""

from .fit import fit_expansion, identify, regress, regress_drag, validate
from .logs import read_log, validate_log, write_log
from .manoeuvres import COLUMNS, Manoeuvre, estimate_velocities, generate_set, synthetic_log
from .models import ModelStructure
from .whole import WholeFit, fit_whole, validate_whole

__all__ = [
    "COLUMNS",
    "Manoeuvre",
    "ModelStructure",
    "WholeFit",
    "estimate_velocities",
    "fit_expansion",
    "fit_whole",
    "generate_set",
    "identify",
    "read_log",
    "regress",
    "regress_drag",
    "synthetic_log",
    "validate",
    "validate_log",
    "validate_whole",
    "write_log",
]
