"""An opt-in learned residual on top of an identified physics model (issue 16, item 6).

The physics (:class:`PhysicsBase`: any parameter functions, quadratic drag, thrust lag and
in-water force map) predicts the body acceleration ``nu_dot``; a small network adds

    d nu_dot = g(u, v, r, f1 .. f4, l)      [m/s^2, m/s^2, rad/s^2]

where ``f`` are the in-water forces the base applies over the step [N] and ``l`` the expansion
[m]. The network (:class:`Residual`) is two ``tanh`` layers on normalised inputs and a bounded
output, ``g = a_max * tanh(z)``: whatever its inputs, ``|g| <= a_max`` per channel, so the
residual cannot make the open-loop simulation diverge (the base's damping grows with the speed,
the residual does not); it can still steer it somewhere wrong, which the fit's early stopping
on open-loop validation guards. Its weights are plain arrays in a JSON file (nothing loaded
executes).

* :func:`simulate_residual`: the base's open-loop simulation (the rich structure of
  :func:`transboat_gym.sysid.models.simulate`: thrust clipped at the plateaus, first-order lag,
  its mean over each step applied, RK4 of :func:`transboat_gym.dynamics.step_plant`) with
  ``M(l) g`` added as a body force held over each step;
* :func:`fit_residual`: fitted on training logs only (:mod:`.training`);
* :func:`validate_residual`: the held-out score in :func:`transboat_gym.sysid.fit.validate`'s
  format, so the base and base + residual are reported side by side.
"""

from __future__ import annotations

import itertools
import json
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ...dynamics.api import step_plant
from ...dynamics.drag import QuadraticDrag
from ...dynamics.params import HYDRO_NAMES, TransBoatParams
from ...dynamics.thrusters import DEFAULT_THRUST_TIME_CONSTANT_S, ThrusterLimits
from ...files import atomic_write_text
from ...validation import check_number, load_json_file, reject_unknown
from ..grid import grid_errors, log_grid, pooled_scores, run_scores

__all__ = [
    "N_INPUTS",
    "RESIDUAL_FORMAT",
    "PhysicsBase",
    "Residual",
    "simulate_residual",
    "validate_residual",
]

#: The file's ``format`` and the versions this code reads.
RESIDUAL_FORMAT = "transboat-residual"
_VERSIONS = (1,)
#: Network inputs: ``u, v, r`` [m/s, m/s, rad/s], ``f1 .. f4`` [N] (in water), ``l`` [m].
N_INPUTS = 8
_N_OUT = 3
_KEYS = ("format", "version", "input_mean", "input_std", "output_bound", "layers")


def _frozen(arr: Any) -> np.ndarray:
    out = np.array(arr, dtype=np.float64, copy=True)
    out.setflags(write=False)
    return out


@dataclass(frozen=True)
class PhysicsBase:
    """The physics the residual sits on.

    Attributes:
        params: the parameter functions (masses, linear damping) over ``l``.
        drag: quadratic drag ``X_uu = Y_vv``, ``N_rr`` over ``l``, or ``None`` (none).
        thrust_time_constant_s: the first-order thrust lag ``tau`` [s] (0: none).
        force_map: maps logged thruster forces ``(..., 4)`` [N] (the dynamometer's, after the
            plateau clip) to the forces in the water the base applies; ``None`` = identity.
        switched_on: the thrusters start each log at zero force (the identified plant's
            hypothesis, ``sysid.whole``); else at the first row's command (running).
    """

    params: TransBoatParams
    drag: QuadraticDrag | None = None
    thrust_time_constant_s: float = DEFAULT_THRUST_TIME_CONSTANT_S
    force_map: Callable[[np.ndarray], np.ndarray] | None = field(default=None, compare=False)
    switched_on: bool = False

    def __post_init__(self) -> None:
        tau = float(self.thrust_time_constant_s)
        if not (math.isfinite(tau) and tau >= 0.0):
            raise ValueError(f"thrust_time_constant_s must be a finite number >= 0 s, got {tau}")
        object.__setattr__(self, "thrust_time_constant_s", tau)

    def at(self, l: float) -> tuple[TransBoatParams, np.ndarray | None, np.ndarray]:
        """``(params, quad_drag, masses)`` at one expansion: the parameters as constants (as
        :func:`transboat_gym.sysid.fit.validate` builds them), ``[X_uu, Y_vv, N_rr]`` or
        ``None``, and ``[m1, m2, m3]`` [kg, kg, kg m^2]."""
        h = self.params.hydro(l)
        const = TransBoatParams(**{n: np.array([float(getattr(h, n))]) for n in HYDRO_NAMES})
        quad = None if self.drag is None else np.asarray(self.drag.at(l), dtype=np.float64)
        return const, quad, np.array([float(h.m1), float(h.m2), float(h.m3)])

    def in_water(self, f_logged: np.ndarray) -> np.ndarray:
        """The thrust commands the base's lag follows: ``f (..., 4)`` [N], clipped at the
        propulsion table's plateaus, then through ``force_map``."""
        cmd = ThrusterLimits.default().clip(f_logged)
        if self.force_map is None:
            return cmd
        out = np.asarray(self.force_map(cmd), dtype=np.float64)
        if out.shape != cmd.shape or not np.isfinite(out).all():
            raise ValueError(
                f"force_map must return finite forces of the input's shape {cmd.shape}, "
                f"got shape {out.shape}"
            )
        return out

    def lag_constants(self, dt: float) -> tuple[float, float]:
        """``(decay, mean_factor)`` of the first-order lag over a held step ``dt`` [s]."""
        tau = float(self.thrust_time_constant_s)
        if tau <= 0.0:
            return 0.0, 0.0
        x = dt / tau
        return math.exp(-x), -math.expm1(-x) / x


@dataclass(frozen=True, eq=False)
class Residual:
    """A small MLP ``g(x) = a_max * tanh(W_n tanh(... tanh(W_1 x_n + b_1) ...) + b_n)``.

    Attributes:
        input_mean, input_std: ``(8,)`` normalisation of ``[u, v, r, f1, f2, f3, f4, l]``
            (``x_n = (x - mean) / std``), SI units.
        output_bound: ``(3,)`` ``a_max`` [m/s^2, m/s^2, rad/s^2], > 0: the largest correction.
        weights, biases: per layer ``(n_in, n_out)`` and ``(n_out,)``; the first takes 8
            inputs, the last gives 3 outputs; hidden layers use ``tanh``.
    """

    input_mean: np.ndarray
    input_std: np.ndarray
    output_bound: np.ndarray
    weights: tuple[np.ndarray, ...]
    biases: tuple[np.ndarray, ...]

    def __post_init__(self) -> None:
        for name, size in (("input_mean", N_INPUTS), ("input_std", N_INPUTS)):
            object.__setattr__(self, name, _checked(getattr(self, name), (size,), name))
        bound = _checked(self.output_bound, (_N_OUT,), "output_bound")
        if not (bound > 0).all() or not (self.input_std > 0).all():
            raise ValueError(
                "output_bound and input_std must be > 0, got "
                f"{bound.tolist()} and {self.input_std.tolist()}"
            )
        object.__setattr__(self, "output_bound", bound)
        if len(self.weights) != len(self.biases) or not self.weights:
            raise ValueError(
                f"weights and biases must be one of each per layer, got {len(self.weights)} "
                f"weight and {len(self.biases)} bias arrays"
            )
        n_in, ws, bs = N_INPUTS, [], []
        for i, (w, b) in enumerate(zip(self.weights, self.biases, strict=True)):
            w = np.asarray(w, dtype=np.float64)
            last = i == len(self.weights) - 1
            n_out = _N_OUT if last else (w.shape[1] if w.ndim == 2 else -1)
            ws.append(_checked(w, (n_in, n_out), f"layer {i} weights"))
            bs.append(_checked(b, (n_out,), f"layer {i} biases"))
            n_in = n_out
        object.__setattr__(self, "weights", tuple(ws))
        object.__setattr__(self, "biases", tuple(bs))

    @classmethod
    def zero(
        cls,
        hidden: tuple[int, ...] = (32, 32),
        input_mean: Any = None,
        input_std: Any = None,
        output_bound: Any = 1.0,
    ) -> Residual:
        """A residual whose every weight and bias is 0: it predicts exactly 0."""
        sizes = (N_INPUTS, *hidden, _N_OUT)
        return cls(
            input_mean=np.zeros(N_INPUTS) if input_mean is None else input_mean,
            input_std=np.ones(N_INPUTS) if input_std is None else input_std,
            output_bound=np.broadcast_to(np.asarray(output_bound, dtype=np.float64), (_N_OUT,)),
            weights=tuple(np.zeros((a, b)) for a, b in itertools.pairwise(sizes)),
            biases=tuple(np.zeros(b) for b in sizes[1:]),
        )

    @property
    def hidden(self) -> tuple[int, ...]:
        """Widths of the hidden layers."""
        return tuple(int(b.shape[0]) for b in self.biases[:-1])

    def features(self, nu: Any, f: Any, l: Any) -> np.ndarray:
        """The raw inputs ``(..., 8)`` from ``nu (..., 3)``, ``f (..., 4)`` [N], ``l (...)``."""
        nu, f = np.asarray(nu, dtype=np.float64), np.asarray(f, dtype=np.float64)
        shape = np.broadcast_shapes(nu.shape[:-1], f.shape[:-1], np.shape(l))
        lcol = np.broadcast_to(np.asarray(l, dtype=np.float64), shape)[..., None]
        return np.concatenate(
            [np.broadcast_to(nu, (*shape, 3)), np.broadcast_to(f, (*shape, 4)), lcol], axis=-1
        )

    def from_features(self, x: np.ndarray) -> np.ndarray:
        """``g`` ``(..., 3)`` [m/s^2, m/s^2, rad/s^2] of raw inputs ``x (..., 8)``."""
        h = (x - self.input_mean) / self.input_std
        for w, b in zip(self.weights[:-1], self.biases[:-1], strict=True):
            h = np.tanh(h @ w + b)
        return self.output_bound * np.tanh(h @ self.weights[-1] + self.biases[-1])

    def __call__(self, nu: Any, f: Any, l: Any) -> np.ndarray:
        """``d nu_dot (..., 3)`` [m/s^2, m/s^2, rad/s^2] at body velocities ``nu (..., 3)``
        [m/s, m/s, rad/s], in-water forces ``f (..., 4)`` [N] and expansion ``l (...)`` [m]."""
        return self.from_features(self.features(nu, f, l))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: every array as (nested) lists of floats."""
        return {
            "format": RESIDUAL_FORMAT,
            "version": _VERSIONS[-1],
            "input_mean": self.input_mean.tolist(),
            "input_std": self.input_std.tolist(),
            "output_bound": self.output_bound.tolist(),
            "layers": [
                {"weights": w.tolist(), "biases": b.tolist()}
                for w, b in zip(self.weights, self.biases, strict=True)
            ],
        }

    @classmethod
    def from_dict(cls, data: Any) -> Residual:
        """The inverse of :meth:`to_dict`; keys starting with ``_`` (notes) are ignored."""
        if not isinstance(data, Mapping):
            raise ValueError(f"a residual must be a JSON object, got {type(data).__name__}")
        reject_unknown([k for k in data if not str(k).startswith("_")], _KEYS, "residual key")
        missing = [k for k in _KEYS if k not in data]
        if missing:
            raise ValueError(f"a residual lacks key(s) {', '.join(missing)}")
        if data["format"] != RESIDUAL_FORMAT:
            raise ValueError(f"format must be {RESIDUAL_FORMAT!r}, got {data['format']!r}")
        version = check_number(data["version"], "version", 1, max(_VERSIONS), integer=True)
        if version not in _VERSIONS:
            raise ValueError(f"version must be one of {_VERSIONS}, got {version}")
        layers = data["layers"]
        if not isinstance(layers, list) or not all(
            isinstance(x, Mapping) and set(x) == {"weights", "biases"} for x in layers
        ):
            raise ValueError('layers must be a list of {"weights": ..., "biases": ...} objects')
        n = range(len(layers))
        return cls(
            input_mean=_numeric(data["input_mean"], "input_mean"),
            input_std=_numeric(data["input_std"], "input_std"),
            output_bound=_numeric(data["output_bound"], "output_bound"),
            weights=tuple(_numeric(layers[i]["weights"], f"layer {i} weights") for i in n),
            biases=tuple(_numeric(layers[i]["biases"], f"layer {i} biases") for i in n),
        )

    def to_json(self, path: str | Path, notes: Mapping[str, Any] | None = None) -> Path:
        """Write the file atomically; ``notes`` go under keys prefixed ``_`` (ignored on load).
        Floats are written with ``repr``, so :meth:`from_json` gives back the same bits."""
        doc = self.to_dict() | {f"_{k}": v for k, v in (notes or {}).items()}
        return atomic_write_text(path, json.dumps(doc, indent=1, allow_nan=False) + "\n")

    @classmethod
    def from_json(cls, path: str | Path) -> Residual:
        """Read :meth:`to_json`'s file; a bad one is a ``ValueError`` naming the file."""
        return load_json_file(path, "residual", cls.from_dict)


def _numeric(value: Any, name: str) -> np.ndarray:
    try:
        arr = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a (nested) list of numbers") from None
    return arr


def _checked(value: Any, shape: tuple[int, ...], name: str) -> np.ndarray:
    arr = np.asarray(value, dtype=np.float64)
    if arr.shape != shape or min(shape) < 1:
        parts = ["n" if s < 0 else str(s) for s in shape]
        want = "(" + ", ".join(parts) + ("," if len(parts) == 1 else "") + ")"
        raise ValueError(f"{name} must have shape {want}, got {arr.shape}")
    if not np.isfinite(arr).all():
        idx = tuple(int(i) for i in np.argwhere(~np.isfinite(arr))[0])
        raise ValueError(f"{name} must be finite, got {arr[idx]} at index {idx}")
    return _frozen(arr)


def simulate_residual(
    base: PhysicsBase,
    residual: Residual | None,
    q0: np.ndarray,
    f: np.ndarray,
    l: float,
    dt: float,
) -> np.ndarray:
    """Open-loop states of ``n_logs`` logs under the base plus the residual.

    Each step: the lag advances towards ``base.in_water(f[k])`` and its mean over the step
    ``f_mean`` is applied (as :func:`transboat_gym.sysid.models.simulate`'s rich structure),
    and the residual, evaluated at the step's start ``g(nu_k, f_mean, l)``, enters as the
    body force ``M(l) g`` held over the step (RK4 of ``step_plant``'s ``tau_ext``). With
    ``residual=None`` (or one of zero weights) this is the base alone, bit for bit.

    Args:
        q0: ``(n_logs, 6)`` initial states [m, m, rad, m/s, m/s, rad/s].
        f: ``(n_steps, n_logs, 4)`` logged thrust [N] held over each step.
        l: expansion [m]; dt: step [s].

    Returns:
        ``(n_steps + 1, n_logs, 6)``, ``[0]`` the initial state.
    """
    params, quad, masses = base.at(l)
    cmd = base.in_water(f)
    decay, mean_factor = base.lag_constants(dt)
    q = np.array(q0, dtype=np.float64)
    out = np.empty((len(f) + 1, *q.shape))
    out[0] = q
    thrust = np.zeros_like(cmd[0]) if base.switched_on else cmd[0].copy()
    for k in range(len(f)):
        err = thrust - cmd[k]
        f_mean = cmd[k] + err * mean_factor
        thrust = cmd[k] + err * decay
        tau_ext = None if residual is None else masses * residual(q[..., 3:], f_mean, l)
        q = step_plant(q, f_mean, l, dt, params, quad_drag=quad, tau_ext=tau_ext)
        out[k + 1] = q
    return out


def validate_residual(
    held_logs_by_l: Mapping[float, Any], base: PhysicsBase, residual: Residual | None
) -> dict[str, Any]:
    """:func:`transboat_gym.sysid.fit.validate` for the base plus the residual: every log
    simulated open loop from its logged initial state with its logged thrust
    (:func:`simulate_residual`), scored on its own times. Returns ``{"runs": {"<l>/<name>":
    {rms_u, rms_v, rms_r, rms_speed, rows}}, "rms_speed", "rms_u", "rms_v", "rms_r"}``
    [m/s, rad/s]; ``residual=None`` scores the base alone."""
    runs: dict[str, dict[str, float]] = {}
    errs = []
    for l, logs in held_logs_by_l.items():
        l = float(base.params.check_expansion(l, "l"))
        grid = log_grid(logs, l)
        q = simulate_residual(base, residual, grid.q0, grid.f, l, grid.dt)
        err = grid_errors(q[..., 3:], grid)
        errs.append(err)
        for name, r in run_scores(err, grid).items():
            runs[f"{l:g}/{name}"] = r
    if not errs:
        raise ValueError("validate_residual needs at least one log")
    return {"runs": runs, **pooled_scores(errs)}
