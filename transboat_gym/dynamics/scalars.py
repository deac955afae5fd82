"""Checked scalar fields of the effects' frozen parameter dataclasses (hull, sea states, roll
and pitch): a number, finite, in its range, else a ``ValueError`` naming it and the range."""

from __future__ import annotations

import math
from typing import Any

__all__ = ["check_scalar", "set_scalar_fields"]


def check_scalar(
    value: Any,
    name: str,
    lo: float = -math.inf,
    hi: float = math.inf,
    unit: str = "",
    open_lo: bool = False,
) -> float:
    """``value`` as a finite float in ``[lo, hi]`` (``(lo, hi]`` with ``open_lo``), in ``unit``
    (for the message only), else a ``ValueError`` naming ``name`` and the allowed range."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None
    u = f" {unit}" if unit else ""
    if not math.isfinite(x):
        raise ValueError(f"{name} must be finite, got {x}{u}")
    if not (lo <= x <= hi) or (open_lo and x == lo):
        raise ValueError(f"{name} must lie in {'(' if open_lo else '['}{lo}, {hi}]{u}, got {x}{u}")
    return x


def set_scalar_fields(obj: Any, prefix: str, **spec: tuple[Any, ...]) -> None:
    """Check and store float fields of a frozen dataclass (from its ``__post_init__``):
    ``name=(lo, hi, unit[, open_lo])`` as in :func:`check_scalar`, the error naming
    ``prefix + name``; a field that is ``None`` stays ``None`` (optional)."""
    for name, (lo, hi, unit, *open_lo) in spec.items():
        value = getattr(obj, name)
        if value is not None:
            x = check_scalar(value, prefix + name, lo, hi, unit, bool(open_lo and open_lo[0]))
            object.__setattr__(obj, name, x)
