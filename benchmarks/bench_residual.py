"""Held-out error of the physics alone and of physics + the learned residual, side by side.

    python benchmarks/bench_residual.py [--base rich|realistic] [--seed 0] [--out DIR]
        [--validation-every N]

Reads the lab's 150 takes, splits them as :func:`transboat_gym.sysid.labrun.split_takes` does
(103 train, 47 held out), builds the physics base (``realistic``, the default: the shipped
realistic plant, the boat identified as a whole on the training takes, ``realistic_plant.json``:
masses, damping, thrust calibration and lag, thrusters switched on with each take, nothing
fitted here; ``rich``: the rich model with all eight parameters fitted on the training takes,
as ``labrun.run``'s ``"rich"`` fit, the dynamometer map and a 0.15 s lag),
fits :func:`transboat_gym.sysid.residual.fit_residual` on the training takes only, and prints
for both models on the held-out takes: RMS of speed, u, v, r; speed / r by motion (straight,
circle, spin); the median per-take ratio; and the same without the held-out takes whose
recorded heading disagrees with their thrust (:func:`heading_mismatch_deg` > 90 deg, the
screen the fit applies to its training takes). With ``--out``: ``residual.json`` (the
residual, its figures as notes) and ``residual.md`` (the tables). Needs the lab data; exits 2
without them.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from transboat_gym import labdata
from transboat_gym.dynamics.identified import load_identified_plant
from transboat_gym.files import atomic_write_text
from transboat_gym.sysid.fit import identify
from transboat_gym.sysid.labrun import by_expansion, lab_takes, split_takes
from transboat_gym.sysid.residual import (
    PhysicsBase,
    fit_residual_report,
    heading_mismatch_deg,
    validate_residual,
)
from transboat_gym.sysid.results import markdown

_MOTIONS = (("straight", "Straig"), ("circle", "Circle"), ("spin", "Spinni"))


def pooled(runs: dict[str, dict[str, float]], keep: Any = None) -> tuple[float, float]:
    """Row-weighted RMS speed [m/s] and r [rad/s] over the runs whose name ``keep`` accepts."""
    sel = [r for n, r in runs.items() if keep is None or keep(n)]
    w = np.array([r["rows"] for r in sel], dtype=float)
    sp = np.sqrt(np.sum(w * [r["rms_speed"] ** 2 for r in sel]) / w.sum())
    rr = np.sqrt(np.sum(w * [r["rms_r"] ** 2 for r in sel]) / w.sum())
    return float(sp), float(rr)


def _motion(prefix: str) -> Any:
    return lambda n: n.split("/")[2].startswith(prefix)


def tables(base: dict[str, Any], res: dict[str, Any], flagged: list[str]) -> list[str]:
    """The side-by-side tables (markdown)."""
    rows = []
    for name, v in (("physics", base), ("physics + residual", res)):
        rows.append([name] + [f"{v[k]:.4f}" for k in ("rms_speed", "rms_u", "rms_v", "rms_r")])
    overall = markdown(["held out", "speed [m/s]", "u", "v", "r [rad/s]"], rows)
    rows = []
    for name, v in (("physics", base), ("physics + residual", res)):
        cells = [name]
        for _, prefix in _MOTIONS:
            cells.append("{:.4f} / {:.4f}".format(*pooled(v["runs"], _motion(prefix))))
        clean = pooled(v["runs"], lambda n: n not in flagged)
        cells.append(f"{clean[0]:.4f} / {clean[1]:.4f}")
        rows.append(cells)
    head = ["speed / r"] + [m for m, _ in _MOTIONS] + [f"without {len(flagged)} flagged"]
    motion = markdown(head, rows)
    ratio = np.array(
        [
            [res["runs"][n]["rms_speed"] / r["rms_speed"], res["runs"][n]["rms_r"] / r["rms_r"]]
            for n, r in base["runs"].items()
        ]
    )
    med = np.median(ratio, axis=0)
    better = (ratio < 1.0).sum(axis=0)
    per_take = (
        f"per take (residual / physics): median speed ratio {med[0]:.2f} ({better[0]} of "
        f"{len(ratio)} better), median r ratio {med[1]:.2f} ({better[1]} better)"
    )
    return [overall, motion, per_take]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--base", choices=("rich", "realistic"), default="realistic")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=None)
    ap.add_argument(
        "--validation-every",
        type=int,
        default=5,
        help="every N-th training take per expansion is scored open loop for early stopping "
        "(the zero residual competes; the fit's default 5); 0: none, the last step wins",
    )
    args = ap.parse_args(argv)
    if labdata.find_lab_data() is None:
        print("the lab data are not on this machine (see transboat_gym.labdata)", file=sys.stderr)
        return 2
    t0 = time.perf_counter()
    train, held = split_takes(lab_takes(labdata.extract_lab_archive()))
    cache: dict[str, Any] = {}
    train_logs, held_logs = by_expansion(train, cache=cache), by_expansion(held, cache=cache)
    print(
        f"read {len(train)} training and {len(held)} held-out takes in "
        f"{time.perf_counter() - t0:.1f} s"
    )
    t = time.perf_counter()
    if args.base == "rich":
        params, report = identify(train_logs, model="rich", fit_initial_velocity=False)
        base = PhysicsBase(params, report["drag"], report["thrust_time_constant_s"])
    else:
        plant = load_identified_plant()
        base = PhysicsBase(plant.params, plant.drag, plant.thrust_time_constant_s,
                           force_map=plant.calibration.apply, switched_on=True)  # fmt: skip
    print(f"physics base ({args.base}) in {time.perf_counter() - t:.1f} s")
    t = time.perf_counter()
    residual, rep = fit_residual_report(
        train_logs, base, args.seed, validation_every=args.validation_every
    )
    fit_s = time.perf_counter() - t
    print(
        f"residual fitted on {rep['rows']} targets of {len(rep['fit_logs'])} training takes "
        f"in {fit_s:.1f} s; left out: {rep['excluded_logs'] or 'none'}"
    )
    v_base = validate_residual(held_logs, base, None)
    v_res = validate_residual(held_logs, base, residual)
    flagged = []
    for l, logs in held_logs.items():
        for name, log in logs.items():
            ang = heading_mismatch_deg(log, name)
            if ang is not None and ang > 90.0:
                flagged.append(f"{l:g}/{name}")
    parts = [
        f"# Learned residual on the {args.base} physics (seed {args.seed}, validation every "
        f"{args.validation_every}: best step {rep['best_step']})",
        f"{len(train)} training takes ({len(rep['excluded_logs'])} left out by the heading "
        f"screen), {len(held)} held out; fit {fit_s:.1f} s. Held-out takes flagged by the "
        f"same screen (scored in every column but the last): {', '.join(flagged) or 'none'}.",
        *tables(v_base, v_res, flagged),
        f"total {time.perf_counter() - t0:.1f} s",
    ]
    text = "\n\n".join(parts) + "\n"
    print(text)
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        notes = {
            "comment": "transboat_gym.sysid.residual, written by benchmarks/bench_residual.py",
            "base": args.base,
            "seed": args.seed,
            "validation_every": args.validation_every,
            "train_takes": len(rep["fit_logs"]),
            "excluded": rep["excluded_logs"],
            "held_out": {
                "physics": {k: v for k, v in v_base.items() if k != "runs"},
                "physics_plus_residual": {k: v for k, v in v_res.items() if k != "runs"},
            },
        }
        residual.to_json(args.out / "residual.json", notes=notes)
        atomic_write_text(args.out / "residual.md", text)
        print(f"wrote {args.out / 'residual.json'}, {args.out / 'residual.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
