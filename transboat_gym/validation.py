"""Input checks shared by the core, the baselines, the agents and the benchmark.

Every public function that takes an array or a setting from a user runs it through these, so
that a wrong shape, a NaN, an out-of-range value, a bad time step or count, or an unknown option
is a ``ValueError`` that names the argument and what is allowed, never a silent NaN further down.
"""

from __future__ import annotations

import enum
import json
import math
import os
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

E = TypeVar("E", bound=enum.Enum)

__all__ = [
    "as_float_array",
    "check_dt",
    "check_finite",
    "check_in_range",
    "check_last_axis",
    "check_number",
    "check_positive",
    "check_positive_int",
    "decode_text",
    "is_positive_int",
    "load_json_file",
    "parse_enum",
    "read_file_bytes",
    "read_text_file",
    "reject_unknown",
]

T = TypeVar("T")


def as_float_array(value: Any, name: str) -> np.ndarray:
    """``value`` as a float64 array, or a ``ValueError`` naming ``name`` if it is not numeric."""
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be numeric, got {type(value).__name__}: {exc}") from None
    return arr


def check_last_axis(arr: np.ndarray, size: int, name: str, layout: str) -> None:
    """Require ``arr.shape == (..., size)``; ``layout`` describes the entries for the message."""
    if arr.ndim == 0 or arr.shape[-1] != size:
        raise ValueError(f"{name} must have shape (..., {size}) = {layout}, got shape {arr.shape}")


def check_dt(dt: Any, name: str = "dt") -> float:
    """A time step as a positive, finite float [s], or a ``ValueError`` naming ``name``."""
    try:
        value = float(dt)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a positive number of seconds, got {dt!r}") from None
    if not (math.isfinite(value) and value > 0.0):
        raise ValueError(f"{name} must be a positive number of seconds, got {value!r}")
    return value


def check_positive(value: Any, name: str, unit: str, integer: bool = False) -> Any:
    """A positive finite number (an int if ``integer``: a whole number, ``2.0`` allowed), or a
    ``ValueError`` naming ``name`` and its ``unit``."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a positive number ({unit}), got {value!r}") from None
    if not (np.isfinite(v) and v > 0) or (integer and v != int(v)):
        kind = "integer" if integer else "number"
        raise ValueError(f"{name} must be a positive {kind} ({unit}), got {value!r}")
    return int(v) if integer else v


def is_positive_int(value: Any) -> bool:
    """Whether ``value`` is an integer >= 1 (a Python or NumPy int; not a bool, not ``2.0``)."""
    return not isinstance(value, bool) and isinstance(value, (int, np.integer)) and value >= 1


def check_positive_int(value: Any, name: str) -> int:
    """``value`` as an int if :func:`is_positive_int`, else a ``ValueError`` naming ``name``."""
    if not is_positive_int(value):
        raise ValueError(f"{name} must be a positive integer, got {value!r}")
    return int(value)


def check_finite(arr: np.ndarray, name: str) -> None:
    """Reject NaN and inf, naming the first offending index."""
    finite = np.isfinite(arr)
    if not finite.all():
        idx = np.unravel_index(int(np.argmin(finite)), arr.shape) if arr.ndim else ()
        bad = arr[idx] if arr.ndim else arr
        raise ValueError(f"{name} must be finite, got {bad} at index {tuple(int(i) for i in idx)}")


def check_in_range(arr: np.ndarray, lo: float, hi: float, name: str, unit: str = "") -> None:
    """Reject values outside ``[lo, hi]`` (and NaN), naming the allowed range."""
    if arr.size == 0:
        return
    amin = float(np.min(arr))
    amax = float(np.max(arr))
    if not (lo <= amin and amax <= hi):  # also false for NaN
        bad = amin if not lo <= amin else amax
        u = f" {unit}" if unit else ""
        raise ValueError(f"{name} must lie in [{lo}, {hi}]{u}, got {bad}{u}")


def parse_enum(cls: type[E], value: Any, name: str) -> E:
    """``value`` as a member of the string enum ``cls`` (a member, or its value), else a
    ``ValueError``: ``unknown <name> <value>; valid ones are: <values>``."""
    try:
        return cls(value.value if isinstance(value, enum.Enum) else value)
    except ValueError:
        raise ValueError(
            f"unknown {name} {value!r}; valid ones are: {', '.join(m.value for m in cls)}"
        ) from None


def reject_unknown(
    given: Mapping[str, Any] | Iterable[str],
    allowed: Iterable[str],
    what: str,
    error: type[ValueError] = ValueError,
) -> None:
    """Raise ``error`` (a ``ValueError`` or a subclass of it, e.g. a file format's own) if
    ``given`` has names outside ``allowed``, listing the valid ones."""
    allowed = sorted(allowed)
    unknown = sorted(set(given) - set(allowed))
    if unknown:
        raise error(
            f"unknown {what} {', '.join(map(repr, unknown))}; valid ones are: {', '.join(allowed)}"
        )


def load_json_file(path: str | os.PathLike[str], what: str, build: Callable[[Any], T]) -> T:
    """Read a JSON file and ``build`` an object from it; every failure is a ``ValueError`` that
    names the file: missing, not JSON, or rejected by ``build`` (its message prefixed)."""
    path = Path(path)
    text = read_text_file(path, what, "a JSON file")
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ValueError(f"{what} {path} is not valid JSON: {exc}") from None
    try:
        return build(data)
    except ValueError as exc:
        raise ValueError(f"{what} {path}: {exc}") from None


def read_file_bytes(path: str | os.PathLike[str], what: str, expected: str) -> bytes:
    """The bytes of the user's file ``path``; a missing file, a directory or an unreadable one
    is a ``ValueError`` naming ``what``, the path and ``expected`` (``"a JSON file"``)."""
    path = Path(path)
    try:
        return path.read_bytes()
    except FileNotFoundError:
        raise ValueError(f"{what} {path} does not exist; expected {expected}") from None
    except IsADirectoryError:
        raise ValueError(f"{what} {path} is a directory; expected {expected}") from None
    except OSError as exc:
        raise ValueError(
            f"{what} {path} cannot be read ({exc.strerror or exc}); expected {expected}"
        ) from None


def decode_text(
    data: bytes, path: str | os.PathLike[str], what: str, expected: str, first_line: int = 1
) -> str:
    """``data`` (the content of ``path`` from line ``first_line`` on) as UTF-8 text, a leading
    byte-order mark dropped (spreadsheet tools and Windows editors write one); bytes that are
    not UTF-8 are a ``ValueError`` naming the file, the line, column and offset of the first
    bad byte, and ``expected``."""
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        at = exc.start
        line = first_line + data.count(b"\n", 0, at)
        column = at - (data.rfind(b"\n", 0, at) + 1) + 1
        raise ValueError(
            f"{what} {path} is not UTF-8 text (byte 0x{data[at]:02x} at line {line}, "
            f"column {column}, byte offset {at}); expected {expected}"
        ) from None
    return text.removeprefix("\ufeff")


def read_text_file(path: str | os.PathLike[str], what: str, expected: str) -> str:
    """The text of the user's file ``path`` (UTF-8, a leading byte-order mark dropped); every
    failure is a ``ValueError`` naming ``what``, the file and ``expected``: missing, a
    directory, unreadable (:func:`read_file_bytes`) or not UTF-8 (:func:`decode_text`)."""
    return decode_text(read_file_bytes(path, what, expected), path, what, expected)


def check_number(
    value: Any,
    name: str,
    lo: float,
    hi: float,
    unit: str = "",
    *,
    integer: bool = False,
    lo_open: bool = False,
) -> Any:
    """A real number (an int if ``integer``) in ``[lo, hi]`` (``(lo, hi]`` if ``lo_open``), or a
    ``ValueError`` naming ``name``, the allowed range with its ``unit`` and the value given.

    Strictly typed, for settings read from files: a string (``"0.6"``), a bool, NaN or inf is
    refused rather than converted; ``integer`` refuses ``2.5`` and ``2.0`` alike."""
    kind = "an integer" if integer else "a number"
    interval = f"{'(' if lo_open else '['}{lo:g}, {hi:g}]{' ' + unit if unit else ''}"
    ok_type = (int, np.integer) if integer else (int, float, np.integer, np.floating)
    ok = not isinstance(value, bool) and isinstance(value, ok_type)
    if ok:
        v = float(value)
        ok = math.isfinite(v) and (lo < v if lo_open else lo <= v) and v <= hi
    if not ok:
        raise ValueError(
            f"{name} must be {kind} in {interval}, got {value!r} ({type(value).__name__})"
        )
    return int(value) if integer else float(value)
