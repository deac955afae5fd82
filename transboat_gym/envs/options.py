"""The options every TransBoat env takes, parsed once into enums and plain values.

A bad value is a ``ValueError`` that lists the valid ones; an unknown keyword is rejected by the
env itself (``validation.reject_unknown``).
"""

from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..dynamics.params import PAPER_PARAMS
from ..validation import parse_enum

__all__ = [
    "Fidelity",
    "Form",
    "FormSpec",
    "parse_fidelity",
    "parse_form",
    "parse_instance",
]


class Form(str, enum.Enum):
    """How the hull's expansion is set."""

    CONTRACTED = "contracted"  # l = 0 m, the 1.2 m mono-hull
    EXPANDED = "expanded"  # l = 0.5 m, the 2.2 m pentamaran
    FIXED = "fixed"  # a user length in [0, 0.5] m
    FREE = "free"  # the expansion command is part of the action


class Fidelity(str, enum.Enum):
    """Which plant the boat is simulated with."""

    PAPER = "paper"  # the paper's model exactly (Table II, linear damping, ideal thrusters)
    REALISTIC = "realistic"  # + quadratic drag, thrust lag, mocap noise and latency


@dataclass(frozen=True)
class FormSpec:
    mode: Form
    l_m: float  # the fixed expansion, or the initial one for FREE

    @property
    def free(self) -> bool:
        return self.mode is Form.FREE


def parse_form(spec: Any) -> FormSpec:
    """``"contracted" | "expanded" | "free" | <l in m>`` -> :class:`FormSpec`."""
    lo, hi = PAPER_PARAMS.l_min_m, PAPER_PARAMS.l_max_m
    if isinstance(spec, Form):
        spec = spec.value
    if isinstance(spec, str):
        table = {
            "contracted": (Form.CONTRACTED, lo),
            "expanded": (Form.EXPANDED, hi),
            "free": (Form.FREE, lo),
        }
        if spec not in table:
            raise ValueError(
                f"unknown form {spec!r}; valid ones are: contracted, expanded, free, "
                f"or an expansion in m within [{lo}, {hi}]"
            )
        return FormSpec(*table[spec])
    try:
        l = float(spec)
    except (TypeError, ValueError):
        raise ValueError(
            f"form must be 'contracted', 'expanded', 'free' or a number in m, got {spec!r}"
        ) from None
    if not (np.isfinite(l) and lo <= l <= hi):
        raise ValueError(f"form as an expansion must lie in [{lo}, {hi}] m, got {spec!r}")
    return FormSpec(Form.FIXED, l)


def parse_fidelity(spec: Any) -> Fidelity:
    return parse_enum(Fidelity, spec, "fidelity")


def parse_instance(value: Any, kind: type, name: str) -> Any:
    """``value`` if it is a ``kind`` (a frozen parameter dataclass), ``kind()`` if it is
    ``None``; else a ``ValueError`` naming the option ``name`` and the class it must be."""
    value = kind() if value is None else value
    if not isinstance(value, kind):
        raise ValueError(
            f"{name} must be a {kind.__module__}.{kind.__name__}, got {type(value).__name__}"
        )
    return value
