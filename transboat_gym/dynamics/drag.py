"""Quadratic drag (opt-in, beyond the paper): ``D_q(l) |nu_r| nu_r`` added to Eq. (9)'s ``D nu``.

The paper keeps only linear damping (Eq. 13, "owing to the low movement speed"). The lab's own
logs say otherwise: the contracted boat's straight runs settle at speeds the linear Table II
model overestimates by a factor of 1.5-4 (``docs/design/effects.md``). Fossen (2011, Sec. 6.4)
writes the damping of a surface vessel as linear plus quadratic, ``D(nu) = D_l + D_n(nu)``
with ``D_n = diag(X_|u|u |u|, Y_|v|v |v|, N_|r|r |r|)``; this module holds the quadratic
coefficients as polynomials in the expansion ``l`` like Table II (Eq. 18), ``X_uu = Y_vv`` by
the hull's symmetry, and hands them to :func:`transboat_gym.dynamics.api.step_plant` as
``quad_drag``. The realistic plant's values are identified with the masses, the linear
damping and the thrust calibration as a whole on the lab's takes
(:mod:`.identified`, ``data/realistic_plant.json``, ``docs/design/sysid.md``).
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..validation import (
    as_float_array,
    check_finite,
    check_in_range,
    load_json_file,
    reject_unknown,
)

__all__ = ["QuadraticDrag"]

_FIELDS = ("X_uu", "N_rr")
_UNITS = {"X_uu": "kg/m", "N_rr": "kg m^2"}


def _horner(coef: np.ndarray, l: np.ndarray) -> np.ndarray:
    val = np.zeros(np.broadcast_shapes(coef.shape[:-1], l.shape))
    for k in range(coef.shape[-1]):
        val = val * l + coef[..., k]
    return val


@dataclass(frozen=True, eq=False)
class QuadraticDrag:
    """Quadratic damping coefficients as polynomials in ``l`` [m], highest order first.

    Attributes:
        X_uu: surge and sway coefficient ``X_|u|u = Y_|v|v`` [kg/m], shape ``(K,)`` or
            ``(..., K)`` (one polynomial per boat).
        N_rr: yaw coefficient ``N_|r|r`` [kg m^2], same layout.
        l_min_m, l_max_m: the range the coefficients were identified on; both must be >= 0
            over it (a drag, never a thrust).
    """

    X_uu: np.ndarray
    N_rr: np.ndarray
    l_min_m: float = 0.0
    l_max_m: float = 0.5

    def __post_init__(self) -> None:
        lo, hi = float(self.l_min_m), float(self.l_max_m)
        if not (np.isfinite(lo) and np.isfinite(hi) and 0.0 <= lo < hi):
            raise ValueError(f"drag range must satisfy 0 <= l_min_m < l_max_m, got [{lo}, {hi}]")
        object.__setattr__(self, "l_min_m", lo)
        object.__setattr__(self, "l_max_m", hi)
        grid = np.linspace(lo, hi, 51)
        for name in _FIELDS:
            arr = np.array(as_float_array(getattr(self, name), f"drag.{name}"), ndmin=1)
            if arr.shape[-1] == 0:
                raise ValueError(f"drag.{name} needs at least one polynomial coefficient")
            check_finite(arr, f"drag.{name}")
            values = _horner(arr, grid.reshape((51,) + (1,) * (arr.ndim - 1)))
            if (values < 0.0).any():
                raise ValueError(
                    f"drag.{name} must be >= 0 {_UNITS[name]} for every l in [{lo}, {hi}] m, "
                    f"but reaches {float(values.min()):.6g}"
                )
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    def at(self, l: Any) -> np.ndarray:
        """``[X_uu, Y_vv, N_rr] (..., 3)`` at expansion ``l`` (scalar or ``(...)``, in range)."""
        arr = as_float_array(l, "l")
        check_in_range(arr, self.l_min_m, self.l_max_m, "l", "m")
        x = _horner(self.X_uu, arr)
        return np.stack([x, x, _horner(self.N_rr, arr)], axis=-1)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: coefficient lists (highest order first) and the range."""
        return {
            "X_uu": self.X_uu.tolist(),
            "N_rr": self.N_rr.tolist(),
            "l_min_m": self.l_min_m,
            "l_max_m": self.l_max_m,
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> QuadraticDrag:
        """From ``{"X_uu": [...], "N_rr": [...]}`` (+ optional range); keys starting with ``_``
        (provenance written by the identification tool) are ignored, others rejected."""
        if not isinstance(data, Mapping):
            raise ValueError(f"drag must be a JSON object, got {type(data).__name__}")
        data = {k: v for k, v in data.items() if not str(k).startswith("_")}
        reject_unknown(data, (*_FIELDS, "l_min_m", "l_max_m"), "drag field")
        missing = [n for n in _FIELDS if n not in data]
        if missing:
            raise ValueError(f"drag lacks {', '.join(missing)}; required: {', '.join(_FIELDS)}")
        return cls(**data)

    @classmethod
    def from_json(cls, path: str | os.PathLike[str]) -> QuadraticDrag:
        return load_json_file(path, "drag file", cls.from_dict)

    def __repr__(self) -> str:
        return f"QuadraticDrag(X_uu={self.X_uu.tolist()}, N_rr={self.N_rr.tolist()})"
