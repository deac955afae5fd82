"""The ``summary.json`` contract as a JSON-Schema dict, and a small validator for it.

The validator understands the subset of JSON Schema the dict uses (``type`` incl. lists of types,
``properties``, ``required``, ``additionalProperties``, ``items``, ``minItems``/``maxItems``,
``enum``, ``propertyNames``), so checking needs no extra dependency.

The format stays ``transboat-bench/summary/1``: a fleet task's rows add the optional ``boats``
(fleet size) and ``layout`` (``bridge | platform``), which with ``task, policy, form, sea`` key
the row, and a suite with fleet rows adds the optional top-level ``fleet`` object (the scaling
against one boat and the target). Rows without them, and summaries without fleet rows, are as
before. A run of a suite with the paper's experiments adds the optional top-level ``table_i``
array (the boat's Table I figures per fidelity and form, :mod:`.table_i`) and their entries at
the end of ``paper.entries``.
"""

from __future__ import annotations

from typing import Any

from .metrics import METRICS

__all__ = ["SUMMARY_SCHEMA", "validate", "validate_summary"]

_NUM = ["number", "null"]
_STAT = {
    "type": "object",
    "required": ["mean", "iqm", "ci95"],
    "properties": {
        "mean": {"type": _NUM},
        "iqm": {"type": _NUM},
        "ci95": {"type": "array", "items": {"type": _NUM}, "minItems": 2, "maxItems": 2},
        "n": {"type": "integer"},
    },
    "additionalProperties": False,
}
_ROW = {
    "type": "object",
    "required": ["task", "policy", "form", "sea", "episodes", "metrics"],
    "properties": {
        "task": {"type": "string"},
        "policy": {"type": "string"},
        "form": {"type": "string"},
        "sea": {"type": "string"},
        "boats": {"type": "integer"},
        "layout": {"enum": ["bridge", "platform"]},
        "episodes": {"type": "integer"},
        "metrics": {
            "type": "object",
            "propertyNames": {"enum": list(METRICS)},
            "additionalProperties": _STAT,
        },
    },
    "additionalProperties": False,
}
_ENTRY = {
    "type": "object",
    "required": ["quantity", "unit", "paper", "sim", "difference"],
    "properties": {
        "quantity": {"type": "string"},
        "unit": {"type": "string"},
        "paper": {"type": ["number", "string"]},
        "sim": {"type": ["number", "string", "null"]},
        "difference": {"type": ["number", "string", "null"]},
        "note": {"type": "string"},
    },
    "additionalProperties": False,
}
_PAIR = {"type": "array", "items": {"type": _NUM}, "minItems": 2, "maxItems": 2}
_SCALING = {
    "type": "object",
    "required": ["task", "policy", "form", "layout", "blocks", "boats", "episodes",
                 "build_time_s", "time_ratio", "speedup", "success_rate", "collisions",
                 "energy_j"],
    "properties": {
        "task": {"type": "string"},
        "policy": {"type": "string"},
        "form": {"type": "string"},
        "layout": {"enum": ["bridge", "platform"]},
        "blocks": {"type": "integer"},
        "boats": {"type": "integer"},
        "episodes": {"type": "integer"},
        "build_time_s": {"type": _NUM},
        "build_time_ci95": _PAIR,
        "time_ratio": {"type": _NUM},
        "speedup": {"type": _NUM},
        "success_rate": {"type": _NUM},
        "collisions": {"type": ["integer", "null"]},
        "energy_j": {"type": _NUM},
    },
    "additionalProperties": False,
}  # fmt: skip
_TARGET = {
    "type": "object",
    "required": ["quantity", "task", "policy", "form", "blocks", "episodes", "time_ratio",
                 "collisions", "met", "text"],
    "properties": {
        "quantity": {"type": "string"},
        "task": {"type": "string"},
        "policy": {"type": "string"},
        "form": {"type": "string"},
        "blocks": {"type": "integer"},
        "episodes": {"type": "integer"},
        "time_ratio": {"type": _NUM},
        "collisions": {"type": ["integer", "null"]},
        "met": {"type": "boolean"},
        "text": {"type": "string"},
    },
    "additionalProperties": False,
}  # fmt: skip
_FORCES = {"type": "array", "items": {"type": "number"}, "minItems": 4, "maxItems": 4}
_TABLE_I_RUN = {
    "type": "object",
    "required": ["fidelity", "form", "expansion_m", "max_speed_mps", "speed_steady",
                 "speed_time_s", "time_to_90_s", "distance_to_90_m", "pool_run_m",
                 "max_yaw_rate_deg_s", "yaw_steady", "yaw_time_s", "yaw_time_to_90_s",
                 "surge_action", "yaw_action", "surge_thrust_n", "yaw_thrust_n"],
    "properties": {
        "fidelity": {"type": "string"},
        "form": {"type": ["string", "number"]},
        "expansion_m": {"type": "number"},
        "max_speed_mps": {"type": "number"},
        "speed_steady": {"type": "boolean"},
        "speed_time_s": {"type": "number"},
        "time_to_90_s": {"type": _NUM},
        "distance_to_90_m": {"type": _NUM},
        "pool_run_m": {"type": "number"},
        "max_yaw_rate_deg_s": {"type": "number"},
        "yaw_steady": {"type": "boolean"},
        "yaw_time_s": {"type": "number"},
        "yaw_time_to_90_s": {"type": _NUM},
        "surge_action": _FORCES,
        "yaw_action": _FORCES,
        "surge_thrust_n": _FORCES,
        "yaw_thrust_n": _FORCES,
    },
    "additionalProperties": False,
}  # fmt: skip
SUMMARY_SCHEMA: dict[str, Any] = {
    "type": "object",
    "required": ["format", "suite", "config", "rows", "paper"],
    "properties": {
        "format": {"enum": ["transboat-bench/summary/1"]},
        "suite": {"type": "string"},
        "config": {"type": "string"},
        "notes": {"type": "array", "items": {"type": "string"}},
        "rows": {"type": "array", "items": _ROW},
        "paper": {
            "type": "object",
            "required": ["source", "policy", "entries"],
            "properties": {
                "source": {"type": "string"},
                "policy": {"type": "string"},
                "entries": {"type": "array", "items": _ENTRY},
            },
            "additionalProperties": False,
        },
        "fleet": {
            "type": "object",
            "required": ["scaling", "targets"],
            "properties": {
                "scaling": {"type": "array", "items": _SCALING},
                "targets": {"type": "array", "items": _TARGET},
            },
            "additionalProperties": False,
        },
        "table_i": {"type": "array", "items": _TABLE_I_RUN},
    },
    "additionalProperties": False,
}

_TYPES = {
    "object": dict,
    "array": list,
    "string": str,
    "null": type(None),
    "boolean": bool,
}


def _is(value: Any, kind: str) -> bool:
    if kind == "integer":
        return isinstance(value, int) and not isinstance(value, bool)
    if kind == "number":
        return isinstance(value, (int, float)) and not isinstance(value, bool)
    return isinstance(value, _TYPES[kind])


def validate(value: Any, schema: dict[str, Any], where: str = "$") -> None:
    """Raise ``ValueError`` naming the first place where ``value`` breaks ``schema``."""
    if "type" in schema:
        kinds = schema["type"] if isinstance(schema["type"], list) else [schema["type"]]
        if not any(_is(value, k) for k in kinds):
            raise ValueError(f"{where}: expected {' or '.join(kinds)}, got {value!r:.80}")
    if "enum" in schema and value not in schema["enum"]:
        raise ValueError(f"{where}: {value!r} is not one of {schema['enum']}")
    if isinstance(value, dict):
        for key in schema.get("required", ()):
            if key not in value:
                raise ValueError(f"{where}: missing key {key!r}")
        props = schema.get("properties", {})
        extra = schema.get("additionalProperties", True)
        for key, item in value.items():
            if "propertyNames" in schema:
                validate(key, schema["propertyNames"], f"{where} key")
            if key in props:
                validate(item, props[key], f"{where}.{key}")
            elif extra is False:
                raise ValueError(f"{where}: unexpected key {key!r}")
            elif isinstance(extra, dict):
                validate(item, extra, f"{where}.{key}")
    if isinstance(value, list):
        if len(value) < schema.get("minItems", 0):
            raise ValueError(f"{where}: needs at least {schema['minItems']} items")
        if "maxItems" in schema and len(value) > schema["maxItems"]:
            raise ValueError(f"{where}: holds more than {schema['maxItems']} items")
        if "items" in schema:
            for i, item in enumerate(value):
                validate(item, schema["items"], f"{where}[{i}]")


def validate_summary(summary: Any) -> None:
    """Check ``summary`` against :data:`SUMMARY_SCHEMA` (``ValueError`` where it breaks)."""
    validate(summary, SUMMARY_SCHEMA)
