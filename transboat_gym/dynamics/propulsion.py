"""The propulsion map of Eq. (7), ``f_i = zeta_i(h_i)``: board command <-> thruster force.

Each thruster's ``zeta_i`` is a monotone table fitted to the paper authors' dynamometer runs
(``tools/fit_propulsion.py`` writes it to ``data/propulsion_table.json``; see
``docs/design/propulsion.md`` for the fit). The table is indexed by the integer command the
Arduino board sends (36..154 in the data, 90 neutral, below 90 positive thrust) and is linear
between its integer knots, so every function here also accepts fractional commands.

Three regions, per thruster:

* a **deadband** around 90 where the table is exactly 0 N (the thrust there is below what the
  dynamometer resolves);
* a **ramp** on each side, strictly monotone, so the inverse is unique and continuous;
* a **saturation plateau** at each end where more command gives no more force (the ESC's
  power is flat there). The plateau levels are the force limits ``f_max_N`` / ``f_min_N``.

The conversion from board command to the pulse the ESC sees is kept separate and explicit:
:func:`command_to_pulse_us` is linear, ``90 -> 1500 us`` (the ESC neutral) at
:data:`US_PER_COMMAND` = 1000/180 us per command, i.e. commands 0..180 span 1000..2000 us
(the design note justifies the slope against the paper's 6.1-8.8 % duty range at 50 Hz).

Shapes: with ``thruster=None`` the last axis is the thruster axis, ``(..., 4)``, in the
paper's numbering ``[1, 2, 3, 4]`` (stern, starboard, bow, port); with ``thruster=i`` (a
0-based index, ``0`` is thruster 1) any shape, all entries for that thruster.
"""

from __future__ import annotations

import functools
import json
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from ..files import atomic_write_text
from ..validation import (
    as_float_array,
    check_finite,
    check_in_range,
    check_last_axis,
    load_json_file,
)

__all__ = [
    "BOARD_COMMAND_RANGE",
    "NEUTRAL_COMMAND",
    "NEUTRAL_PULSE_US",
    "N_THRUSTERS",
    "PULSE_RANGE_US",
    "PWM_FREQUENCY_HZ",
    "PWM_PERIOD_US",
    "US_PER_COMMAND",
    "PropulsionMap",
    "command_to_force",
    "command_to_pulse_us",
    "default_table_path",
    "force_limits",
    "force_to_command",
    "force_to_pulse_us",
    "pulse_us_to_command",
    "pulse_us_to_duty",
    "pulse_us_to_force",
]

N_THRUSTERS = 4
#: The board command of zero thrust (the middle of the servo-style 0..180 range).
NEUTRAL_COMMAND = 90
#: The ESC's neutral pulse width [us] (the RC convention: 1000-2000 us, 1500 us stop).
NEUTRAL_PULSE_US = 1500.0
#: Full span of the board's command and of the pulse it produces (servo-style 0..180 ->
#: 1000..2000 us).
_COMMAND_SPAN = 180.0
_PULSE_SPAN_US = 1000.0
#: Slope of the command -> pulse map [us per command step] (= 5.556 us).
US_PER_COMMAND = _PULSE_SPAN_US / _COMMAND_SPAN
#: Commands the board can send, and the pulses they give [us].
BOARD_COMMAND_RANGE: tuple[float, float] = (0.0, _COMMAND_SPAN)
PULSE_RANGE_US: tuple[float, float] = (
    NEUTRAL_PULSE_US - _PULSE_SPAN_US / 2,
    NEUTRAL_PULSE_US + _PULSE_SPAN_US / 2,
)
#: The ESC's PWM frame: 50 Hz, 20 ms.
PWM_FREQUENCY_HZ = 50.0
PWM_PERIOD_US = 1e6 / PWM_FREQUENCY_HZ

_FORMAT = "transboat-gym/propulsion-table"
_FORMAT_VERSION = 1
_DATA_FILE = "propulsion_table.json"
_CMD_LAYOUT = "[h1, h2, h3, h4] board commands of thrusters 1-4"
_F_LAYOUT = "[f1, f2, f3, f4] forces of thrusters 1-4 in N"


def _freeze(arr: np.ndarray) -> np.ndarray:
    arr = np.array(arr, dtype=np.float64, copy=True)
    arr.setflags(write=False)
    return arr


def _check_thruster(thruster: Any) -> int:
    if isinstance(thruster, (bool, np.bool_)) or not isinstance(thruster, (int, np.integer)):
        raise ValueError(
            f"thruster must be None or an integer index in [0, {N_THRUSTERS - 1}] "
            f"(0 = thruster 1), got {thruster!r}"
        )
    if not 0 <= int(thruster) < N_THRUSTERS:
        raise ValueError(
            f"thruster must be an index in [0, {N_THRUSTERS - 1}] (0 = thruster 1), got {thruster}"
        )
    return int(thruster)


def _as_checked(value: Any, name: str, thruster: int | None, layout: str) -> np.ndarray:
    arr = as_float_array(value, name)
    if thruster is None:
        check_last_axis(arr, N_THRUSTERS, name, layout)
    check_finite(arr, name)
    return arr


@dataclass(frozen=True, eq=False)
class PropulsionMap:
    """Per-thruster tables ``f_i = zeta_i(h_i)`` of Eq. (7), linear between integer knots.

    Attributes:
        commands: ``(K,)`` board commands of the knots, strictly increasing, including 90.
        forces_N: ``(4, K)`` force of each thruster at each knot [N]; non-increasing in the
            command, exactly 0 on a deadband that contains 90, strictly monotone outside the
            deadband and the two end plateaus (so the inverse is unique).
        metadata: provenance written by the fitting tool (source archive, method); carried
            through JSON as ``_``-prefixed keys and never used in computation.
    """

    commands: np.ndarray
    forces_N: np.ndarray
    metadata: Mapping[str, Any] = field(default_factory=dict)
    # Derived in __post_init__: per thruster, the knots of the two strictly monotone ramps.
    _ramps: tuple[tuple[np.ndarray, ...], ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        c = as_float_array(self.commands, "propulsion commands")
        f = as_float_array(self.forces_N, "propulsion forces_N")
        if c.ndim != 1 or c.size < 3:
            raise ValueError(
                f"propulsion commands must be a 1-D array of >= 3 knots, got {c.shape}"
            )
        check_finite(c, "propulsion commands")
        if not (np.diff(c) > 0).all():
            raise ValueError("propulsion commands must be strictly increasing")
        if NEUTRAL_COMMAND not in c:
            raise ValueError(
                f"propulsion commands must include the neutral command {NEUTRAL_COMMAND}"
            )
        check_in_range(c, *BOARD_COMMAND_RANGE, "propulsion commands")
        if f.shape != (N_THRUSTERS, c.size):
            raise ValueError(
                f"propulsion forces_N must have shape ({N_THRUSTERS}, {c.size}) = one row per "
                f"thruster, one column per command, got {f.shape}"
            )
        check_finite(f, "propulsion forces_N")
        object.__setattr__(self, "commands", _freeze(c))
        object.__setattr__(self, "forces_N", _freeze(f))
        object.__setattr__(self, "metadata", dict(self.metadata))
        i90 = int(np.flatnonzero(c == NEUTRAL_COMMAND)[0])
        ramps = []
        for i in range(N_THRUSTERS):
            ramps.append(self._check_row(i, f[i], i90))
        object.__setattr__(self, "_ramps", tuple(ramps))

    def _check_row(self, i: int, row: np.ndarray, i90: int) -> tuple[np.ndarray, ...]:
        name = f"propulsion table of thruster {i + 1}"
        if row[i90] != 0.0:
            raise ValueError(f"{name} must be 0 N at the neutral command 90, got {row[i90]}")
        if not (np.diff(row) <= 0).all():
            raise ValueError(
                f"{name} must be non-increasing in the command (below 90 pushes forward)"
            )
        zero = np.flatnonzero(row == 0.0)
        lo = hi = i90
        while lo - 1 >= 0 and row[lo - 1] == 0.0:
            lo -= 1
        while hi + 1 < row.size and row[hi + 1] == 0.0:
            hi += 1
        if zero.size != hi - lo + 1:
            raise ValueError(f"{name}: its zero-force knots must form one deadband around 90")
        if lo == 0 or hi == row.size - 1:
            raise ValueError(f"{name} must give forward and reverse thrust outside its deadband")
        sat_f = int(np.flatnonzero(row == row[0])[-1])
        sat_r = int(np.flatnonzero(row == row[-1])[0])
        steps = np.diff(row)
        flat = np.zeros(steps.size, dtype=bool)
        flat[:sat_f] = True  # forward plateau
        flat[lo:hi] = True  # deadband
        flat[sat_r:] = True  # reverse plateau
        if not (steps[~flat] < 0).all():
            raise ValueError(
                f"{name} must be strictly decreasing between its saturation plateaus and its "
                "deadband (otherwise force_to_command is ambiguous)"
            )
        c = self.commands
        # Ramps as increasing-force knots, the layout np.interp needs for the inverse.
        return (
            row[sat_f : lo + 1][::-1],
            c[sat_f : lo + 1][::-1],
            row[hi : sat_r + 1][::-1],
            c[hi : sat_r + 1][::-1],
        )

    # ------------------------------------------------------------------ derived
    @property
    def command_range(self) -> tuple[float, float]:
        """Smallest and largest tabulated command; other commands are rejected."""
        return float(self.commands[0]), float(self.commands[-1])

    @property
    def f_max_N(self) -> np.ndarray:
        """``(4,)`` largest forward force of each thruster [N] (its forward plateau)."""
        return self.forces_N[:, 0].copy()

    @property
    def f_min_N(self) -> np.ndarray:
        """``(4,)`` largest reverse force of each thruster, negative [N] (its reverse plateau)."""
        return self.forces_N[:, -1].copy()

    @property
    def deadband_commands(self) -> np.ndarray:
        """``(4, 2)`` first and last command of each thruster's zero-force deadband."""
        out = np.empty((N_THRUSTERS, 2))
        for i, (_, cf, _, cr) in enumerate(self._ramps):
            out[i] = cf[0], cr[-1]
        return out

    @property
    def saturation_commands(self) -> np.ndarray:
        """``(4, 2)`` commands where the forward and the reverse plateau begin."""
        out = np.empty((N_THRUSTERS, 2))
        for i, (_, cf, _, cr) in enumerate(self._ramps):
            out[i] = cf[-1], cr[0]
        return out

    # ------------------------------------------------------------------ the map
    def _check_command(self, cmd: Any, thruster: int | None) -> np.ndarray:
        arr = _as_checked(cmd, "cmd", thruster, _CMD_LAYOUT)
        lo, hi = self.command_range
        check_in_range(arr, lo, hi, "cmd (board command)")
        return arr

    def command_to_force(self, cmd: Any, thruster: int | None = None) -> np.ndarray:
        """Eq. (7): thruster force [N] for board command ``cmd`` (linear between knots).

        Args:
            cmd: commands in ``command_range`` (36..154), shape ``(..., 4)`` or, with
                ``thruster``, any shape.
            thruster: ``None`` (last axis = thrusters 1-4) or a 0-based index.

        Returns:
            Forces of the same shape [N]; positive pushes the way ``E`` in Eq. (6) counts.
        """
        th = None if thruster is None else _check_thruster(thruster)
        arr = self._check_command(cmd, th)
        if th is not None:
            return np.interp(arr, self.commands, self.forces_N[th])
        out = np.empty(arr.shape)
        for i in range(N_THRUSTERS):
            out[..., i] = np.interp(arr[..., i], self.commands, self.forces_N[i])
        return out

    def _invert(self, f: np.ndarray, i: int) -> np.ndarray:
        ff, cf, fr, cr = self._ramps[i]
        fwd = np.interp(f, ff, cf)
        rev = np.interp(f, fr, cr)
        return np.where(f > 0.0, fwd, np.where(f < 0.0, rev, float(NEUTRAL_COMMAND)))

    def force_to_command(
        self, force: Any, thruster: int | None = None, *, clip: bool = False
    ) -> np.ndarray:
        """The inverse of Eq. (7): the command that produces ``force`` [N].

        ``0 N`` gives the neutral command 90; any other force inside the limits gives the unique
        command on the forward or reverse ramp (a force equal to a limit gives the command where
        that plateau begins, the least command that reaches it). The result is continuous and
        monotone on each side of 0 and jumps across the deadband at 0, as the thruster does.
        It is fractional: the board rounds to an integer command.

        Args:
            force: ``(..., 4)`` [N] or, with ``thruster``, any shape.
            thruster: ``None`` or a 0-based index.
            clip: ``False`` (default) raises for a force outside ``[f_min_N, f_max_N]``;
                ``True`` saturates it to the limit first (NaN raises either way).
        """
        th = None if thruster is None else _check_thruster(thruster)
        f = _as_checked(force, "force", th, _F_LAYOUT)
        idx = [th] if th is not None else list(range(N_THRUSTERS))
        lo = self.forces_N[idx, -1]
        hi = self.forces_N[idx, 0]
        if th is not None:
            lo, hi = lo[0], hi[0]
        if clip:
            f = np.clip(f, lo, hi)
        else:
            bad = (f < lo) | (f > hi)
            if bad.any():
                where = np.unravel_index(int(np.argmax(bad)), f.shape) if f.ndim else ()
                i = th if th is not None else int(where[-1])
                raise ValueError(
                    f"force for thruster {i + 1} must lie in [{self.forces_N[i, -1]:.6g}, "
                    f"{self.forces_N[i, 0]:.6g}] N, got {float(f[where]):.6g} N "
                    "(pass clip=True to saturate)"
                )
        if th is not None:
            return self._invert(f, th)
        out = np.empty(f.shape)
        for i in range(N_THRUSTERS):
            out[..., i] = self._invert(f[..., i], i)
        return out

    # ------------------------------------------------------------------ I/O
    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict; integer knots are written as integers."""
        cmds = [int(c) if float(c).is_integer() else float(c) for c in self.commands]
        out: dict[str, Any] = {
            "format": _FORMAT,
            "version": _FORMAT_VERSION,
            "commands": cmds,
            "forces_N": self.forces_N.tolist(),
        }
        out.update({f"_{k}": v for k, v in self.metadata.items()})
        return out

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> PropulsionMap:
        """Build from the JSON layout (``format``, ``version``, ``commands``, ``forces_N``;
        ``_``-prefixed keys become :attr:`metadata`); any other key is an error."""
        if not isinstance(data, Mapping):
            raise ValueError(f"a propulsion table must be a JSON object, got {type(data).__name__}")
        meta = {str(k)[1:]: v for k, v in data.items() if str(k).startswith("_")}
        body = {k: v for k, v in data.items() if not str(k).startswith("_")}
        valid = ("format", "version", "commands", "forces_N")
        unknown = sorted(set(body) - set(valid))
        if unknown:
            raise ValueError(
                f"unknown propulsion table key(s) {unknown}; valid ones are: {', '.join(valid)}"
            )
        if body.get("format") != _FORMAT or body.get("version") != _FORMAT_VERSION:
            raise ValueError(
                f"not a propulsion table: expected format {_FORMAT!r} version {_FORMAT_VERSION}, "
                f"got {body.get('format')!r} version {body.get('version')!r}"
            )
        missing = [k for k in ("commands", "forces_N") if k not in body]
        if missing:
            raise ValueError(f"propulsion table lacks {', '.join(missing)}")
        return cls(commands=body["commands"], forces_N=body["forces_N"], metadata=meta)

    @classmethod
    def from_json(cls, path: str | os.PathLike[str]) -> PropulsionMap:
        """Load a table written by :meth:`to_json` (or ``tools/fit_propulsion.py``)."""
        return load_json_file(path, "propulsion table", cls.from_dict)

    def to_json_text(self) -> str:
        """The JSON text :meth:`to_json` writes: one line per key, each thruster's row on one
        line, so a diff of two fits reads by thruster."""
        d = self.to_dict()
        lines = []
        for key, value in d.items():
            if key == "forces_N":
                rows = ",\n    ".join(json.dumps(r) for r in value)
                lines.append(f'  "{key}": [\n    {rows}\n  ]')
            else:
                lines.append(f"  {json.dumps(key)}: {json.dumps(value, sort_keys=True)}")
        return "{\n" + ",\n".join(lines) + "\n}\n"

    def to_json(self, path: str | os.PathLike[str]) -> None:
        """Write the table as JSON, atomically (a temporary file renamed into place)."""
        atomic_write_text(path, self.to_json_text())

    @classmethod
    def default(cls) -> PropulsionMap:
        """The table shipped with the package (fitted to the lab's dynamometer data), cached."""
        return _default_map()

    def __repr__(self) -> str:
        lo, hi = self.command_range
        return (
            f"PropulsionMap(commands {lo:g}..{hi:g}, f_max_N={np.round(self.f_max_N, 3).tolist()}, "
            f"f_min_N={np.round(self.f_min_N, 3).tolist()})"
        )


def default_table_path() -> Path:
    """Where the shipped table lives inside the package."""
    return Path(str(resources.files(__package__).joinpath("data", _DATA_FILE)))


@functools.lru_cache(maxsize=1)
def _default_map() -> PropulsionMap:
    return PropulsionMap.from_json(default_table_path())


# ---------------------------------------------------------------------- board units <-> pulse
def command_to_pulse_us(cmd: Any) -> np.ndarray:
    """Pulse width [us] the ESC receives for board command ``cmd`` (0..180, any shape).

    ``pulse = 1500 + (cmd - 90) * 1000/180``: linear, 90 -> 1500 us (neutral), 0..180 ->
    1000..2000 us; commands below 90 give shorter pulses and forward (positive) thrust.
    """
    arr = as_float_array(cmd, "cmd")
    check_in_range(arr, *BOARD_COMMAND_RANGE, "cmd (board command)")
    # Multiply before dividing: integer commands give exact pulse widths (36 -> 1200.0).
    return NEUTRAL_PULSE_US + (arr - NEUTRAL_COMMAND) * _PULSE_SPAN_US / _COMMAND_SPAN


def pulse_us_to_command(pulse_us: Any) -> np.ndarray:
    """The board command for pulse width ``pulse_us`` in [1000, 2000] us (inverse of
    :func:`command_to_pulse_us`; fractional where the pulse falls between commands)."""
    arr = as_float_array(pulse_us, "pulse_us")
    check_in_range(arr, *PULSE_RANGE_US, "pulse_us", "us")
    return NEUTRAL_COMMAND + (arr - NEUTRAL_PULSE_US) * _COMMAND_SPAN / _PULSE_SPAN_US


def pulse_us_to_duty(pulse_us: Any) -> np.ndarray:
    """Duty cycle (a fraction, not %) of a pulse of ``pulse_us`` [us] in the 50 Hz frame."""
    arr = as_float_array(pulse_us, "pulse_us")
    check_in_range(arr, 0.0, PWM_PERIOD_US, "pulse_us", "us")
    return arr / PWM_PERIOD_US


# ---------------------------------------------------------------------- conveniences (default)
def command_to_force(cmd: Any, thruster: int | None = None) -> np.ndarray:
    """:meth:`PropulsionMap.command_to_force` of the shipped table."""
    return _default_map().command_to_force(cmd, thruster)


def force_to_command(force: Any, thruster: int | None = None, *, clip: bool = False) -> np.ndarray:
    """:meth:`PropulsionMap.force_to_command` of the shipped table."""
    return _default_map().force_to_command(force, thruster, clip=clip)


def force_to_pulse_us(force: Any, thruster: int | None = None, *, clip: bool = False) -> np.ndarray:
    """Pulse width [us] for a thruster force [N] (shipped table, then the explicit pulse map)."""
    return command_to_pulse_us(force_to_command(force, thruster, clip=clip))


def pulse_us_to_force(pulse_us: Any, thruster: int | None = None) -> np.ndarray:
    """Thruster force [N] for a pulse width [us] (the explicit pulse map, then the table)."""
    return command_to_force(pulse_us_to_command(pulse_us), thruster)


def force_limits() -> tuple[np.ndarray, np.ndarray]:
    """``(f_min_N, f_max_N)``, each ``(4,)`` [N], of the shipped table."""
    m = _default_map()
    return m.f_min_N, m.f_max_N
