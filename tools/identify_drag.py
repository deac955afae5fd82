"""Identify the realistic plant's quadratic drag from the lab's OptiTrack logs.

    python tools/identify_drag.py            # prints the table, writes the shipped JSON
    python tools/identify_drag.py --check    # prints, and fails unless the JSON regenerates
                                             # byte for byte

The realistic plant (``PlantConfig.realistic``) is Table II plus quadratic drag
``X_uu = Y_vv``, ``N_rr`` and a 0.15 s thrust lag. This tool identifies the drag in exactly that
structure with the system-identification package (``docs/design/sysid.md``): the ``rich``
model of :mod:`transboat_gym.sysid.models` with Table II's masses and linear damping held,
fitted by Eq. (17) (trajectory simulation of every training take from its logged initial state
with its logged commands through the shipped propulsion table) at each expansion, then a
quadratic in ``l`` (Eq. 18). The takes, their split and the rate are
:mod:`transboat_gym.sysid.labrun`'s; the held-out takes score it. Numbers are rounded to six
significant digits, so a rerun writes the same bytes.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

from transboat_gym import labdata
from transboat_gym.dynamics import PAPER_PARAMS
from transboat_gym.dynamics.drag import QuadraticDrag, realistic_drag_path
from transboat_gym.dynamics.propulsion import force_limits
from transboat_gym.files import atomic_write_text
from transboat_gym.sysid.fit import validate
from transboat_gym.sysid.labrun import (
    by_expansion,
    drag_document,
    identify_realistic_drag,
    lab_takes,
    split_takes,
)

#: Table I of the paper: (contracted, expanded) top speed [m/s] and steering speed [deg/s].
TABLE_I = {"speed_mps": (0.6, 0.4), "yaw_rate_deg_s": (139.80, 60.16)}


def steady_speed(F: float, linear: float, quad: float) -> float:
    """Root of ``linear U + quad U^2 = F`` (``F >= 0``)."""
    if quad <= 0.0:
        return F / linear
    return 2.0 * F / (linear + math.sqrt(linear * linear + 4.0 * quad * F))


def identify(data_root: Path) -> tuple[dict[str, Any], dict[str, Any]]:
    """The JSON document and the held-out validation of the drag it holds."""
    takes = lab_takes(data_root)
    train, held = split_takes(takes)
    cache: dict[str, Any] = {}
    params, report = identify_realistic_drag(by_expansion(train, cache=cache))
    scores = validate(by_expansion(held, cache=cache), params, report["drag"])
    return drag_document(params, report, train, scores), scores


def report(doc: dict[str, Any], scores: dict[str, Any]) -> str:
    """Per-expansion values, the polynomials, held-out errors and the Table I cross-check."""
    drag = QuadraticDrag.from_dict(doc)
    out = [f"{'l':>4} {'X_uu fit':>9} {'X_uu poly':>9} {'N_rr fit':>9} {'N_rr poly':>9} takes"]
    for key, v in doc["_per_expansion"].items():
        poly = drag.at(float(key))
        out.append(
            f"{float(key):4.1f} {v['X_uu']:9.3f} {poly[0]:9.3f} {v['N_rr']:9.4f} {poly[2]:9.4f} "
            f"{v['n_takes']:5d}"
        )
    out.append(f"X_uu(l) = {doc['X_uu']} kg/m, N_rr(l) = {doc['N_rr']} kg m^2")
    out.append(
        f"held-out ({len(scores['runs'])} takes): rms speed {scores['rms_speed']:.4f} m/s, "
        f"rms r {scores['rms_r']:.4f} rad/s"
    )
    fmin, fmax = force_limits()
    out.append("Table I cross-check (full thrust): paper model | + quadratic drag | Table I")
    for i, l in enumerate((0.0, 0.5)):
        h, dq = PAPER_PARAMS.hydro(l), drag.at(l)
        F = float(fmax[1] + fmax[3])
        N = float(PAPER_PARAMS.lever_arm(l) * (fmax[2] + fmax[3] - fmin[0] - fmin[1]))
        out.append(
            f"  l={l}: speed {F / h.Xu:.2f} | {steady_speed(F, float(h.Xu), dq[0]):.2f} | "
            f"{TABLE_I['speed_mps'][i]} m/s;  yaw {math.degrees(N / h.Nr):.0f} | "
            f"{math.degrees(steady_speed(N, float(h.Nr), dq[2])):.1f} | "
            f"{TABLE_I['yaw_rate_deg_s'][i]} deg/s"
        )
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--check", action="store_true", help="fail if the shipped JSON differs")
    parser.add_argument("--out", type=Path, default=realistic_drag_path())
    args = parser.parse_args(argv)
    if labdata.find_lab_data() is None:
        print("the lab data are not on this machine (see transboat_gym.labdata)", file=sys.stderr)
        return 2
    doc, scores = identify(labdata.extract_lab_archive())
    print(report(doc, scores))
    text = json.dumps(doc, indent=2) + "\n"
    if args.check:
        same = args.out.exists() and args.out.read_text() == text
        print("shipped JSON is up to date" if same else f"{args.out} differs from the logs' fit")
        return 0 if same else 1
    atomic_write_text(args.out, text)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
