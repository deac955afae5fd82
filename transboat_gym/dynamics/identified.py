"""The TransBoat identified on the lab's takes: the realistic plant's boat, and its uncertainty.

``data/realistic_plant.json`` (written by ``tools/identify_plant.py`` from
:mod:`transboat_gym.sysid.whole`; ``docs/design/sysid.md``) holds

* ``params``: the masses and linear damping as functions of ``l`` (Eq. 18,
  :class:`~.params.TransBoatParams`), identified with the drag and the calibration;
* ``drag``: the quadratic drag (:class:`~.drag.QuadraticDrag`);
* ``calibration``: the in-water thrust correction (:class:`~.thrusters.ThrustCalibration`);
* ``thrust_time_constant_s``: the thrust lag (not pinned by the takes; the file says why);
* ``bootstrap``: the same three identified again on takes resampled with replacement, the
  distribution :meth:`IdentifiedPlant.draw` samples for domain randomisation;

and provenance under keys starting with ``_`` (ignored here). Nothing in the file executes.
"""

from __future__ import annotations

import functools
import math
import os
from collections.abc import Mapping
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from ..validation import load_json_file, reject_unknown
from .drag import QuadraticDrag
from .params import HYDRO_NAMES, TransBoatParams
from .thrusters import ThrustCalibration

__all__ = [
    "IDENTIFIED_FORMAT",
    "IdentifiedBoat",
    "IdentifiedPlant",
    "identified_plant_path",
    "load_identified_plant",
    "load_realistic_drag",
]

IDENTIFIED_FORMAT = "transboat-gym/identified-plant"
_VERSION = 1
_DATA_FILE = "realistic_plant.json"
_KEYS = ("format", "version", "params", "drag", "calibration", "thrust_time_constant_s",
         "bootstrap")  # fmt: skip


@dataclass(frozen=True, eq=False)
class IdentifiedBoat:
    """One identified boat: parameter functions, drag and thrust calibration."""

    params: TransBoatParams
    drag: QuadraticDrag
    calibration: ThrustCalibration

    def to_dict(self) -> dict[str, Any]:
        return {
            "params": {n: getattr(self.params, n).tolist() for n in HYDRO_NAMES},
            "drag": {"X_uu": self.drag.X_uu.tolist(), "N_rr": self.drag.N_rr.tolist()},
            "calibration": self.calibration.to_dict(),
        }

    @classmethod
    def from_dict(cls, data: Any, base: TransBoatParams | None, where: str) -> IdentifiedBoat:
        if not isinstance(data, Mapping):
            raise ValueError(f"{where} must be a JSON object, got {type(data).__name__}")
        data = {k: v for k, v in data.items() if not str(k).startswith("_")}
        reject_unknown(data, ("params", "drag", "calibration"), f"key of {where}")
        for key in ("params", "drag", "calibration"):
            if key not in data:
                raise ValueError(f"{where} lacks {key!r}")
        try:
            pdata = dict(data["params"])
            if base is not None:  # a bootstrap draw: the geometry of the main boat
                pdata = base.to_dict() | pdata
            params = TransBoatParams.from_dict(pdata)
            ddata = dict(data["drag"])
            ddata.setdefault("l_min_m", params.l_min_m)
            ddata.setdefault("l_max_m", params.l_max_m)
            drag = QuadraticDrag.from_dict(ddata)
            cal = ThrustCalibration.from_dict(data["calibration"])
        except (TypeError, ValueError) as exc:
            raise ValueError(f"{where}: {exc}") from None
        return cls(params, drag, cal)


@dataclass(frozen=True, eq=False)
class IdentifiedPlant:
    """The identified boat, its thrust lag and the bootstrap over takes.

    Attributes:
        boat: the point estimate (all training takes).
        thrust_time_constant_s: the lag [s] the realistic plant uses.
        bootstrap: boats identified on resampled takes (may be empty).
        meta: the file's provenance keys (``_*``), for reports.
    """

    boat: IdentifiedBoat
    thrust_time_constant_s: float
    bootstrap: tuple[IdentifiedBoat, ...] = ()
    meta: Mapping[str, Any] | None = None

    def __post_init__(self) -> None:
        tau = float(self.thrust_time_constant_s)
        if not (math.isfinite(tau) and tau >= 0.0):
            raise ValueError(f"thrust_time_constant_s must be a finite value >= 0 s, got {tau}")
        object.__setattr__(self, "thrust_time_constant_s", tau)
        object.__setattr__(self, "bootstrap", tuple(self.bootstrap))

    @property
    def params(self) -> TransBoatParams:
        return self.boat.params

    @property
    def drag(self) -> QuadraticDrag:
        return self.boat.drag

    @property
    def calibration(self) -> ThrustCalibration:
        return self.boat.calibration

    def draw(self, rng: np.random.Generator) -> IdentifiedBoat:
        """One boat from the bootstrap distribution, uniformly (from ``rng``)."""
        if not isinstance(rng, np.random.Generator):
            raise ValueError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
        if not self.bootstrap:
            raise ValueError("this identified plant carries no bootstrap draws to sample from")
        return self.bootstrap[int(rng.integers(len(self.bootstrap)))]

    def to_dict(self, meta: Mapping[str, Any] | None = None) -> dict[str, Any]:
        """JSON-ready; ``meta`` keys (each starting with ``_``) are written first."""
        extra = dict(self.meta or {}) if meta is None else dict(meta)
        bad = [k for k in extra if not str(k).startswith("_")]
        if bad:
            raise ValueError(f"metadata keys must start with '_', got {bad}")
        return {
            "format": IDENTIFIED_FORMAT,
            "version": _VERSION,
            **extra,
            "params": self.boat.params.to_dict(),
            "drag": self.boat.drag.to_dict(),
            "calibration": self.boat.calibration.to_dict(),
            "thrust_time_constant_s": self.thrust_time_constant_s,
            "bootstrap": [b.to_dict() for b in self.bootstrap],
        }

    @classmethod
    def from_dict(cls, data: Any) -> IdentifiedPlant:
        if not isinstance(data, Mapping):
            kind = type(data).__name__
            raise ValueError(f"an identified plant must be a JSON object, got {kind}")
        meta = {k: v for k, v in data.items() if str(k).startswith("_")}
        body = {k: v for k, v in data.items() if not str(k).startswith("_")}
        reject_unknown(body, _KEYS, "identified plant key")
        if body.get("format") != IDENTIFIED_FORMAT or body.get("version") != _VERSION:
            raise ValueError(
                f"not an identified plant file: format {body.get('format')!r} version "
                f"{body.get('version')!r}, expected {IDENTIFIED_FORMAT!r} version {_VERSION}"
            )
        boat = IdentifiedBoat.from_dict(
            {k: body.get(k) for k in ("params", "drag", "calibration")}, None, "the plant"
        )
        draws = body.get("bootstrap", [])
        if not isinstance(draws, list):
            raise ValueError(f"bootstrap must be a list of boats, got {type(draws).__name__}")
        boots = tuple(
            IdentifiedBoat.from_dict(d, boat.params, f"bootstrap[{i}]") for i, d in enumerate(draws)
        )
        tau = body.get("thrust_time_constant_s")
        if isinstance(tau, bool) or not isinstance(tau, (int, float)):
            raise ValueError(f"thrust_time_constant_s must be a number of seconds, got {tau!r}")
        return cls(boat, float(tau), boots, meta)

    @classmethod
    def from_json(cls, path: str | os.PathLike[str]) -> IdentifiedPlant:
        return load_json_file(path, "identified plant file", cls.from_dict)


def identified_plant_path() -> Path:
    """The shipped file (``tools/identify_plant.py`` writes it)."""
    return Path(str(resources.files(__package__).joinpath("data", _DATA_FILE)))


@functools.lru_cache(maxsize=1)
def load_identified_plant() -> IdentifiedPlant:
    """The shipped :class:`IdentifiedPlant` (read once)."""
    return IdentifiedPlant.from_json(identified_plant_path())


def load_realistic_drag() -> QuadraticDrag:
    """The realistic plant's :class:`~.drag.QuadraticDrag`: the identified boat's."""
    return load_identified_plant().drag
