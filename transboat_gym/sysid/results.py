"""What an identification hands on: the parameter file, and the tables a person reads.

The parameter file is the JSON of :meth:`transboat_gym.dynamics.params.TransBoatParams.to_dict`
(keys ``m1, m2, m3, Xu, Yv, Nr``, each the coefficients of Eq. (18), highest order first, as in
Table II), so that every env, the NMPC and the benchmark accept it (``params="myboat.json"``,
:func:`transboat_gym.dynamics.params.load_params`). Everything else rides in keys that start
with ``_``, which the loader ignores: ``_model``, ``_order``, ``_symmetric``, the rich model's
``_drag`` (the :class:`~transboat_gym.dynamics.drag.QuadraticDrag` dict, loadable with
``QuadraticDrag.from_dict``) and ``_thrust_time_constant_s``, the stage-1 ``_points`` and the
per-run ``_residuals``.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ..dynamics.drag import QuadraticDrag
from ..dynamics.params import HYDRO_NAMES, PAPER_PARAMS, TransBoatParams
from ..files import atomic_write_text
from .models import DRAG_NAMES

__all__ = [
    "document",
    "load_drag",
    "points_table",
    "polynomial_table",
    "residual_table",
    "write_json",
]

_UNITS = {
    "m1": "kg",
    "m2": "kg",
    "m3": "kg m^2",
    "Xu": "kg/s",
    "Yv": "kg/s",
    "Nr": "kg m^2/s",
    "X_uu": "kg/m",
    "N_rr": "kg m^2",
}


def _round(x: float, digits: int | None) -> float:
    if digits is None or x == 0.0 or not math.isfinite(x):
        return float(x)
    return float(f"{x:.{digits}g}")


def document(
    params: TransBoatParams,
    report: Mapping[str, Any],
    sources: Sequence[str] = (),
    digits: int | None = None,
) -> dict[str, Any]:
    """The parameter file's content (see the module docstring).

    ``digits``: significant digits every number is rounded to (``None``: full precision), so
    that a rerun on another machine writes the same bytes despite last-bit differences.
    """

    def rnd(v: Any) -> Any:
        if isinstance(v, float):
            return _round(v, digits)
        if isinstance(v, list):
            return [rnd(x) for x in v]
        if isinstance(v, dict):
            return {k: rnd(x) for k, x in v.items()}
        return v

    doc: dict[str, Any] = {
        "_comment": "Identified by transboat-sysid (docs/design/sysid.md); keys m1..Nr are "
        "Eq. (18) coefficients, highest order first, as in Table II.",
        "_model": report["model"],
        "_order": report["order"],
        "_symmetric": report["symmetric"],
    }
    doc.update(rnd(params.to_dict()))
    drag = report.get("drag")
    if drag is not None:
        doc["_drag"] = rnd(drag.to_dict())
        doc["_thrust_time_constant_s"] = report["thrust_time_constant_s"]
    names = HYDRO_NAMES + (DRAG_NAMES if drag is not None else ())
    doc["_points"] = {
        f"{l:g}": {n: rnd(float(v[n])) for n in names} for l, v in sorted(report["points"].items())
    }
    doc["_residuals"] = {
        f"{l:g}": {run: rnd(dict(r)) for run, r in v["runs"].items()}
        for l, v in sorted(report["points"].items())
    }
    if sources:
        doc["_sources"] = list(sources)
    return doc


def load_drag(doc: Mapping[str, Any]) -> QuadraticDrag | None:
    """The rich model's drag of a parameter file's content (``None`` for the paper model)."""
    drag = doc.get("_drag")
    return None if drag is None else QuadraticDrag.from_dict(drag)


def write_json(path: str | os.PathLike[str], doc: Mapping[str, Any]) -> str:
    """Write ``doc`` as indented JSON atomically (a temporary file renamed into place);
    returns the text written."""
    text = json.dumps(doc, indent=2) + "\n"
    atomic_write_text(path, text)
    return text


def points_table(report: Mapping[str, Any]) -> tuple[list[str], list[list[str]]]:
    """Stage-1 values per expansion beside the regressed functions: ``(header, rows)``."""
    names = HYDRO_NAMES + (DRAG_NAMES if report.get("drag") is not None else ())
    header = ["l [m]", *(f"{n} [{_UNITS[n]}]" for n in names), "residual"]
    rows = []
    for l, v in sorted(report["points"].items()):
        rows.append([f"{l:.2f}", *(f"{v[n]:.4g}" for n in names), f"{v['residual']:.4g}"])
    return header, rows


def polynomial_table(
    params: TransBoatParams, drag: QuadraticDrag | None = None, reference: bool = True
) -> tuple[list[str], list[list[str]]]:
    """The regressed coefficients (highest order first), beside Table II's if ``reference``."""
    header = ["parameter", "identified [c_K .. c0]"] + (
        ["Table II [c2, c1, c0]"] if reference else []
    )
    rows = []
    for n in HYDRO_NAMES:
        row = [f"{n} [{_UNITS[n]}]", _coefs(getattr(params, n))]
        if reference:
            row.append(_coefs(getattr(PAPER_PARAMS, n)))
        rows.append(row)
    if drag is not None:
        for n in DRAG_NAMES:
            rows.append(
                [f"{n} [{_UNITS[n]}]", _coefs(getattr(drag, n))] + ([""] if reference else [])
            )
    return header, rows


def _coefs(c: np.ndarray) -> str:
    return "[" + ", ".join(f"{x:.5g}" for x in np.asarray(c).ravel()) + "]"


def residual_table(report: Mapping[str, Any]) -> tuple[list[str], list[list[str]]]:
    """Per run: its expansion, rows and RMS velocity errors of the fit (run names shorn of the
    folder they all share)."""
    header = ["l [m]", "run", "rows", "rms u [m/s]", "rms v [m/s]", "rms r [rad/s]"]
    names = [run for v in report["points"].values() for run in v["runs"]]
    try:
        common = os.path.commonpath(names) if len(names) > 1 else ""
    except ValueError:  # a mix of absolute and relative names
        common = ""
    cut = len(common) + 1 if common and all(n.startswith(common + os.sep) for n in names) else 0
    rows = []
    for l, v in sorted(report["points"].items()):
        for run, r in v["runs"].items():
            rows.append(
                [
                    f"{l:.2f}",
                    run[cut:],
                    str(r["rows"]),
                    f"{r['rms_u']:.4f}",
                    f"{r['rms_v']:.4f}",
                    f"{r['rms_r']:.4f}",
                ]
            )
    return header, rows


def markdown(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    """A GitHub markdown table."""
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(out)


def plain(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    """A fixed-width text table."""
    width = [max(len(str(x)) for x in col) for col in zip(header, *rows, strict=True)]
    line = lambda r: "  ".join(str(x).rjust(w) for x, w in zip(r, width, strict=True))  # noqa: E731
    return "\n".join([line(header), "  ".join("-" * w for w in width), *map(line, rows)])
