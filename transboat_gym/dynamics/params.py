"""Hydrodynamic parameters of the TransBoat as functions of the expansion ``l``.

The paper identifies, at six expansions, the lumped (rigid-body + added) masses ``m1 = m2``,
``m3`` and the linear damping ``Xu = Yv``, ``Nr``, then fits a quadratic in ``l`` to each, Eq. (18):
``lambda(l) = c2 l^2 + c1 l + c0`` with the coefficients of Table II. This module holds those
coefficients in a frozen object, evaluates them, loads and saves them as JSON (the format the
system-identification tool writes) and randomises them per boat.

A coefficient field may carry leading batch axes, shape ``(..., K)``: one polynomial per boat,
which is how domain randomisation reaches the batched dynamics without any extra code path.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from ..files import atomic_write_text
from ..validation import (
    as_float_array,
    check_finite,
    check_in_range,
    load_json_file,
    reject_unknown,
)

__all__ = [
    "HYDRO_NAMES",
    "PAPER_PARAMS",
    "RANDOMIZE_MAX",
    "Hydro",
    "TransBoatParams",
    "load_params",
]

#: The six identified parameters, in the order of Eq. (17)'s ``lambda``.
HYDRO_NAMES: tuple[str, ...] = ("m1", "m2", "m3", "Xu", "Yv", "Nr")

#: Table II of the paper, highest order first ``[c2, c1, c0]``.
_TABLE_II: dict[str, tuple[float, float, float]] = {
    "m1": (0.11317070, 8.13430784, 22.82839307),
    "m2": (0.11317070, 8.13430784, 22.82839307),
    "m3": (0.13027175, 1.88878483, 7.57931479),
    "Xu": (-1.01327442, 9.75583033, 19.79519544),
    "Yv": (-1.01327442, 9.75583033, 19.79519544),
    "Nr": (0.21534853, 1.19699306, 2.27478185),
}

#: The largest relative scale :meth:`TransBoatParams.randomize` draws factors with: masses and
#: damping stay within a factor 2 of the nominal (at least half of it: positive with a margin),
#: and the fastest mode at most 3 times as fast (``(1 + s) / (1 - s)``), which the envs' ``dt``
#: is checked against (``dynamics.stability``). Beyond it, ``randomize = 0.99`` drew boats
#: 100 times lighter and reached ``|u| = 1e8 m/s``.
RANDOMIZE_MAX = 0.5

_UNITS = {"m1": "kg", "m2": "kg", "m3": "kg m^2", "Xu": "kg/s", "Yv": "kg/s", "Nr": "kg m^2/s"}
_SCALAR_FIELDS = ("thruster_offset_m", "l_min_m", "l_max_m")


class Hydro(NamedTuple):
    """The six parameters evaluated at given expansions; each entry has the broadcast shape.

    Units: ``m1, m2`` [kg], ``m3`` [kg m^2], ``Xu, Yv`` [kg/s], ``Nr`` [kg m^2/s].
    """

    m1: np.ndarray
    m2: np.ndarray
    m3: np.ndarray
    Xu: np.ndarray
    Yv: np.ndarray
    Nr: np.ndarray


def _horner(coef: np.ndarray, l: np.ndarray) -> np.ndarray:
    """Evaluate ``sum_j c_j l^j`` with ``coef[..., 0]`` the highest order (Eq. 18)."""
    val = np.broadcast_to(coef[..., 0], np.broadcast_shapes(coef.shape[:-1], np.shape(l)))
    val = val.astype(np.float64, copy=True)
    for k in range(1, coef.shape[-1]):
        val = val * l + coef[..., k]
    return val


def check_scale(value: Any, name: str = "randomize") -> float:
    """A randomisation's relative scale as a float in ``[0, RANDOMIZE_MAX]``, or a
    ``ValueError`` naming ``name`` and the allowed range (a string, a bool, NaN, a negative or
    too large value)."""
    ok = isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool)
    s = float(value) if ok else math.nan
    if not 0.0 <= s <= RANDOMIZE_MAX:  # also false for NaN
        raise ValueError(
            f"{name} must be a relative scale, a number in [0, {RANDOMIZE_MAX}] (masses and "
            f"damping drawn within a factor 1 +- scale of the nominal), got {value!r}"
        )
    return s


def _freeze(arr: np.ndarray) -> np.ndarray:
    arr = np.array(arr, dtype=np.float64, copy=True)
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class TransBoatParams:
    """Parameter functions of Table II and the fixed geometry of Eq. (6).

    Each of ``m1 .. Nr`` is an array of polynomial coefficients in the expansion ``l`` [m],
    highest order first, shape ``(K,)`` or ``(..., K)`` for one polynomial per boat.

    Attributes:
        thruster_offset_m: ``L0`` in ``L = l + L0``, the lever arm of each thruster at ``l = 0``
            (Eq. 6: 0.4435 m).
        l_min_m, l_max_m: the expansion range the parameter functions were identified on
            (0 to 0.5 m); the dynamics reject any ``l`` outside it.
    """

    m1: np.ndarray
    m2: np.ndarray
    m3: np.ndarray
    Xu: np.ndarray
    Yv: np.ndarray
    Nr: np.ndarray
    thruster_offset_m: float = 0.4435
    l_min_m: float = 0.0
    l_max_m: float = 0.5

    def __post_init__(self) -> None:
        for name in HYDRO_NAMES:
            arr = as_float_array(getattr(self, name), f"params.{name}")
            if arr.ndim == 0:
                arr = arr.reshape(1)
            if arr.shape[-1] == 0:
                raise ValueError(f"params.{name} needs at least one polynomial coefficient")
            check_finite(arr, f"params.{name}")
            object.__setattr__(self, name, _freeze(arr))
        for name in _SCALAR_FIELDS:
            value = float(getattr(self, name))
            if not np.isfinite(value):
                raise ValueError(f"params.{name} must be finite, got {value}")
            object.__setattr__(self, name, value)
        if not 0.0 <= self.l_min_m < self.l_max_m:
            raise ValueError(
                f"params expansion range must satisfy 0 <= l_min_m < l_max_m, "
                f"got [{self.l_min_m}, {self.l_max_m}]"
            )
        if self.thruster_offset_m <= 0.0:
            raise ValueError(
                f"params.thruster_offset_m must be > 0 m, got {self.thruster_offset_m}"
            )
        try:
            self.batch_shape  # noqa: B018 - raises on incompatible per-boat shapes
        except ValueError as exc:
            raise ValueError(
                f"params coefficient arrays have incompatible batch shapes: {exc}"
            ) from None
        # Every parameter must stay physical over the whole range: M positive definite, D > 0.
        grid = np.linspace(self.l_min_m, self.l_max_m, 51).reshape(
            (51,) + (1,) * len(self.batch_shape)
        )
        for name in HYDRO_NAMES:
            values = _horner(getattr(self, name), grid)
            if not (values > 0.0).all():
                worst = float(values.min())
                raise ValueError(
                    f"params.{name} must be > 0 {_UNITS[name]} for every l in "
                    f"[{self.l_min_m}, {self.l_max_m}] m, but reaches {worst:.6g}"
                )

    # ------------------------------------------------------------------ evaluation
    @property
    def batch_shape(self) -> tuple[int, ...]:
        """Broadcast of the leading (per-boat) axes of the coefficient arrays; ``()`` if shared."""
        return np.broadcast_shapes(*(getattr(self, n).shape[:-1] for n in HYDRO_NAMES))

    def hydro(self, l: Any) -> Hydro:
        """Evaluate Eq. (18) at expansion ``l`` [m] (scalar or array, no range check here)."""
        l = np.asarray(l, dtype=np.float64)
        return Hydro(*(_horner(getattr(self, n), l) for n in HYDRO_NAMES))

    def lever_arm(self, l: Any) -> np.ndarray:
        """``L = l + L0`` [m], the distance of each thruster from the centre (Eq. 6)."""
        return np.asarray(l, dtype=np.float64) + self.thruster_offset_m

    def check_expansion(self, l: Any, name: str = "l") -> np.ndarray:
        """``l`` as a float array, or a ``ValueError`` if it is non-finite or out of range."""
        arr = as_float_array(l, name)
        check_in_range(arr, self.l_min_m, self.l_max_m, name, "m")
        return arr

    def coefficient_matrix(self, order: int | None = None) -> np.ndarray:
        """All coefficients stacked, shape ``batch_shape + (6, K)``, zero-padded to order ``K-1``.

        This is the layout the fast kernels take.
        """
        k = max(getattr(self, n).shape[-1] for n in HYDRO_NAMES)
        if order is not None:
            k = max(k, order + 1)
        out = np.zeros((*self.batch_shape, len(HYDRO_NAMES), k))
        for i, n in enumerate(HYDRO_NAMES):
            c = getattr(self, n)
            out[..., i, k - c.shape[-1] :] = c
        return out

    # ------------------------------------------------------------------ variants
    def replace(self, **changes: Any) -> TransBoatParams:
        """A copy with some fields changed (``dataclasses.replace`` that rejects unknown names)."""
        reject_unknown(changes, [f.name for f in dataclasses.fields(self)], "parameter")
        return dataclasses.replace(self, **changes)

    def randomize(
        self, rng: np.random.Generator, n: int, scale: float | Mapping[str, float] = 0.1
    ) -> TransBoatParams:
        """``n`` boats whose parameter functions are this one's times a factor in ``[1-s, 1+s]``.

        The factor is drawn per boat and per parameter (uniformly, from ``rng``) and scales the
        whole polynomial, so each randomised function keeps its shape and stays positive.
        ``m1 = m2`` and ``Xu = Yv`` stay equal where they are equal here (the hull's symmetry).
        ``scale`` is one number or a dict per parameter name, each in ``[0, RANDOMIZE_MAX]``
        (0.5: :func:`check_scale`).
        """
        if not isinstance(rng, np.random.Generator):
            raise ValueError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
        if int(n) != n or n < 1:
            raise ValueError(f"n must be a positive integer, got {n!r}")
        if self.batch_shape:
            raise ValueError("randomize() needs shared (unbatched) parameters to start from")
        scales = (
            dict.fromkeys(HYDRO_NAMES, scale) if not isinstance(scale, Mapping) else dict(scale)
        )
        reject_unknown(scales, HYDRO_NAMES, "parameter name in scale")
        factors: dict[str, np.ndarray] = {}
        for name in HYDRO_NAMES:
            s = check_scale(scales.get(name, 0.0), f"scale for {name}")
            twin = {"m2": "m1", "Yv": "Xu"}.get(name)
            if (
                twin is not None
                and np.array_equal(getattr(self, name), getattr(self, twin))
                and s == scales.get(twin, 0.0)
            ):
                factors[name] = factors[twin]
            else:
                factors[name] = rng.uniform(1.0 - s, 1.0 + s, size=(int(n), 1))
        return self.replace(**{k: getattr(self, k) * factors[k] for k in HYDRO_NAMES})

    def select(self, index: Any) -> TransBoatParams:
        """The parameters of some boats of a batch (``index`` into ``batch_shape``)."""
        if not self.batch_shape:
            return self
        return self.replace(
            **{
                n: np.broadcast_to(
                    getattr(self, n), (*self.batch_shape, getattr(self, n).shape[-1])
                )[index]
                for n in HYDRO_NAMES
            }
        )

    # ------------------------------------------------------------------ I/O
    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict: ``m1 .. Nr`` as coefficient lists (highest order first) and geometry."""
        out: dict[str, Any] = {n: getattr(self, n).tolist() for n in HYDRO_NAMES}
        out.update({n: getattr(self, n) for n in _SCALAR_FIELDS})
        return out

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> TransBoatParams:
        """Build from a mapping with keys ``m1, m2, m3, Xu, Yv, Nr`` (coefficient lists).

        Geometry keys (``thruster_offset_m``, ``l_min_m``, ``l_max_m``) are optional; any other
        key is an error that lists the valid ones. Keys starting with ``_`` (comments, metadata
        written by the identification tool) are ignored.
        """
        if not isinstance(data, Mapping):
            raise ValueError(f"parameters must be a JSON object, got {type(data).__name__}")
        data = {k: v for k, v in data.items() if not str(k).startswith("_")}
        reject_unknown(data, HYDRO_NAMES + _SCALAR_FIELDS, "parameter")
        missing = [n for n in HYDRO_NAMES if n not in data]
        if missing:
            raise ValueError(
                f"parameters lack {', '.join(missing)}; required: {', '.join(HYDRO_NAMES)}"
            )
        return cls(**data)

    @classmethod
    def from_json(cls, path: str | os.PathLike[str]) -> TransBoatParams:
        """Load a parameter file (the JSON that ``transboat-sysid`` writes)."""
        return load_json_file(path, "parameter file", cls.from_dict)

    def to_json(self, path: str | os.PathLike[str]) -> None:
        """Write the parameters as JSON, atomically (a temporary file renamed into place)."""
        atomic_write_text(path, json.dumps(self.to_dict(), indent=2) + "\n")

    def __repr__(self) -> str:
        b = f", batch_shape={self.batch_shape}" if self.batch_shape else ""
        m1 = self.m1.tolist() if not b else "..."
        return f"TransBoatParams(m1={m1}{b}, L0={self.thruster_offset_m})"


#: The paper's identified model (Table II, Eq. 6).
PAPER_PARAMS = TransBoatParams(**{k: np.array(v) for k, v in _TABLE_II.items()})


#: ``params="identified"`` of the envs: the boat identified on the lab's takes
#: (``dynamics.identified``; resolved by ``envs.boats.resolve_params``).
IDENTIFIED = "identified"


def load_params(
    spec: TransBoatParams | str | os.PathLike[str] | Mapping[str, Any] | None,
) -> TransBoatParams:
    """Resolve a user's ``params=`` argument: ``None`` or ``"paper"`` (Table II), an object, a
    mapping, or the path of a JSON file. (The envs also take ``"identified"``, the realistic
    plant's boat: ``dynamics.identified.load_identified_plant().params``.)"""
    if spec is None or (isinstance(spec, str) and spec == "paper"):
        return PAPER_PARAMS
    if isinstance(spec, TransBoatParams):
        return spec
    if isinstance(spec, Mapping):
        return TransBoatParams.from_dict(spec)
    if isinstance(spec, (str, os.PathLike)):
        return TransBoatParams.from_json(spec)
    raise ValueError(
        "params must be None, 'paper', 'identified', a TransBoatParams, a dict or a JSON path, "
        f"got {type(spec).__name__}"
    )
