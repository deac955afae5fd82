"""Rerun the identification of the real boat from the lab's 150 OptiTrack takes.

    python benchmarks/bench_sysid.py --out bench_out/sysid

Runs :func:`transboat_gym.sysid.labrun.run` (the paper's procedure on all takes; the paper and
the rich model on the training takes; the realistic plant's drag; every fit scored on the
held-out takes), prints the figures, and writes to ``--out``:

* ``sysid.md``: stage-1 values beside Table II per expansion, the fitted polynomials beside
  Table II's, the held-out velocity errors of every model, the wall times;
* ``<fit>_residuals.png``, ``<fit>_parameters.png``: the Fig. 8-style plots of each fit;
* ``<fit>.json``: each fit's parameter file (``load_params`` reads it; the rich ones carry
  ``_drag``).

Needs the lab data (``transboat_gym.labdata``); exits 2 without them. Target: < 5 minutes.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from transboat_gym import labdata
from transboat_gym.dynamics.params import HYDRO_NAMES, PAPER_PARAMS
from transboat_gym.sysid.labrun import N_BOOTSTRAP, RATE_HZ, run
from transboat_gym.sysid.plots import plot_identification, plot_overlays
from transboat_gym.sysid.results import document, markdown, polynomial_table, write_json

_TITLES = {
    "table_ii": "Table II as printed (paper model)",
    "paper": "paper model, refitted (Eq. 17, linear damping)",
    "rich": "rich model (+ quadratic drag, thrust lag), all free",
    "realistic": "Table II + identified drag + 0.15 s lag (the realistic plant before issue 16)",
    "plant": "whole model: hull, calibration and lag identified together (the realistic plant)",
}

#: Table I of the paper, for the steady-state cross-check of the identified functions.
TABLE_I = {"speed_mps": (0.6, 0.4), "yaw_rate_deg_s": (139.80, 60.16)}


def beside_table_ii(report: dict[str, Any]) -> str:
    """Stage-1 values per expansion, each beside Table II's value there (and the ratio)."""
    names = ("m1", "m3", "Xu", "Nr") if report["symmetric"] else HYDRO_NAMES
    header = ["l [m]"] + [f"{n} fit / Table II (ratio)" for n in names]
    rows = []
    for l, v in sorted(report["points"].items()):
        h = PAPER_PARAMS.hydro(l)
        rows.append(
            [f"{l:.1f}"]
            + [
                f"{v[n]:.3g} / {float(getattr(h, n)):.3g} ({v[n] / float(getattr(h, n)):.2f})"
                for n in names
            ]
        )
    return markdown(header, rows)


def validation_table(validation: dict[str, Any]) -> str:
    header = ["model", "held-out rms speed [m/s]", "rms u", "rms v", "rms r [rad/s]"]
    rows = [
        [
            _TITLES[k],
            f"{v['rms_speed']:.4f}",
            f"{v['rms_u']:.4f}",
            f"{v['rms_v']:.4f}",
            f"{v['rms_r']:.4f}",
        ]
        for k, v in validation.items()
    ]
    return markdown(header, rows)


def by_motion(validation: dict[str, Any]) -> str:
    """Held-out errors split by the kind of take."""
    header = ["model"] + [f"{m} speed / r" for m in ("StraightLine", "Circle", "Spinning")]
    rows = []
    for k, v in validation.items():
        row = [_TITLES[k]]
        for motion in ("Straig", "Circle", "Spinni"):
            runs = [r for n, r in v["runs"].items() if n.split("/")[2].startswith(motion)]
            w = np.array([r["rows"] for r in runs], dtype=float)
            sp = np.sqrt(np.sum(w * [r["rms_speed"] ** 2 for r in runs]) / w.sum())
            rr = np.sqrt(np.sum(w * [r["rms_r"] ** 2 for r in runs]) / w.sum())
            row.append(f"{sp:.4f} / {rr:.4f}")
        rows.append(row)
    return markdown(header, rows)


def straight_table(straight: dict[str, list[dict[str, Any]]]) -> str:
    """Per expansion: the median absolute error of the steady straight-run speed and the median
    rise time (to 90 % of the steady speed), real and simulated, for each model."""
    header = ["l [m]", "takes", "real rise [s]"]
    for name in straight:
        header += [f"{name}: speed error (median abs)", f"{name}: rise [s]"]
    rows = []
    ls = sorted({r["l"] for rs in straight.values() for r in rs})
    for l in ls:
        first = [r for r in next(iter(straight.values())) if r["l"] == l]
        real = [r["real_rise_s"] for r in first if r["real_rise_s"] is not None]
        row = [f"{l:.1f}", str(len(first)), f"{np.median(real):.2f}" if real else "-"]
        for rs in straight.values():
            mine = [r for r in rs if r["l"] == l]
            err = [abs(r["sim_speed"] / r["real_speed"] - 1.0) for r in mine]
            sim = [r["sim_rise_s"] for r in mine if r["sim_rise_s"] is not None]
            row += [f"{100 * np.median(err):.1f} %", f"{np.median(sim):.2f}" if sim else "-"]
        rows.append(row)
    return markdown(header, rows)


def bootstrap_table(plant: Any, boots: list[Any]) -> str:
    """The point estimate and the bootstrap's spread of the identified functions."""
    if not boots:
        return "(no bootstrap)"
    header = ["quantity", "point estimate", "bootstrap mean", "bootstrap std", "std / mean"]
    rows = []
    for l in (0.0, 0.5):
        for name in ("m1", "m3", "Xu", "Nr"):
            vals = [float(getattr(b.params.hydro(l), name)) for b in boots]
            p = float(getattr(plant.params.hydro(l), name))
            rows.append(_spread(f"{name}({l:g})", p, vals))
        for j, name in ((0, "X_uu"), (2, "N_rr")):
            vals = [float(b.drag.at(l)[j]) for b in boots]
            rows.append(_spread(f"{name}({l:g})", float(plant.drag.at(l)[j]), vals))
    for i in range(4):
        for side, label in ((0, "+"), (1, "-")):
            vals = [float(b.calibration.gains[i, side]) for b in boots]
            rows.append(_spread(f"gain k{label} thruster {i + 1}",
                                float(plant.calibration.gains[i, side]), vals))  # fmt: skip
    taus = [b.thrust_time_constant_s for b in boots]
    rows.append(_spread("thrust lag tau [s]", plant.thrust_time_constant_s, taus))
    return markdown(header, rows)


def _spread(label: str, point: float, vals: list[float]) -> list[str]:
    m, sd = float(np.mean(vals)), float(np.std(vals, ddof=1)) if len(vals) > 1 else 0.0
    return [label, f"{point:.4g}", f"{m:.4g}", f"{sd:.3g}", f"{sd / abs(m):.2f}" if m else "-"]


def table_i_check(plant: Any) -> str:
    """Steady states of the identified functions at full thrust (closed form, no env): surge
    ``F = f2 + f4`` at the plateaus through the calibration (1 there), yaw the largest pure
    moment ``2 L (a + b)``, each opposed pair (1 and 3, 2 and 4) at its weaker limit (as
    ``transboat_bench.table_i`` drives the env)."""
    from transboat_gym.dynamics.propulsion import force_limits

    fmin, fmax = force_limits()
    rows = []
    for i, l in enumerate((0.0, 0.5)):
        h, d = plant.params.hydro(l), plant.drag.at(l)
        force = float(fmax[1] + fmax[3])
        u = _root(force, float(h.Xu), float(d[0]))
        pair = max(  # net force zero: f3 = -f1, f4 = -f2, either sense
            min(fmax[0], -fmin[2]) + min(fmax[1], -fmin[3]),
            min(-fmin[0], fmax[2]) + min(-fmin[1], fmax[3]),
        )
        moment = float(plant.params.lever_arm(l)) * 2.0 * float(pair)
        r = np.degrees(_root(moment, float(h.Nr), float(d[2])))
        rows.append([f"{l:.1f}", f"{u:.3f} / {TABLE_I['speed_mps'][i]}",
                     f"{r:.1f} / {TABLE_I['yaw_rate_deg_s'][i]}"])  # fmt: skip
    return markdown(["l [m]", "top speed [m/s] (Table I)", "steering [deg/s] (Table I)"], rows)


def _root(force: float, linear: float, quad: float) -> float:
    """Root of ``linear U + quad U^2 = force``."""
    if quad <= 0.0:
        return force / linear
    return 2.0 * force / (linear + float(np.sqrt(linear * linear + 4.0 * quad * force)))


def lag_table(profile: dict[str, Any]) -> str:
    rows = [[f"{t:g}", f"{a:.2f}", f"{b:.2f}"]
            for t, a, b in zip(profile["taus"], profile["switched_on"], profile["running"],
                               strict=True)]  # fmt: skip
    return markdown(["tau [s]", "cost, switched on at the take's start", "cost, running"], rows)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", type=Path, default=Path("bench_out") / "sysid")
    ap.add_argument("--rate-hz", type=float, default=RATE_HZ)
    ap.add_argument("--bootstrap", type=int, default=N_BOOTSTRAP,
                    help="refits on resampled takes (0: none)")  # fmt: skip
    args = ap.parse_args(argv)
    if labdata.find_lab_data() is None:
        print("the lab data are not on this machine (see transboat_gym.labdata)", file=sys.stderr)
        return 2
    t0 = time.perf_counter()
    res = run(labdata.extract_lab_archive(), args.rate_hz, log=print, n_bootstrap=args.bootstrap)
    plant = res["plant"]
    args.out.mkdir(parents=True, exist_ok=True)
    parts = [
        "# System identification on the lab's takes",
        f"{len(res['takes'])} takes ({len(res['train'])} train, {len(res['held_out'])} held "
        f"out), fitted at {args.rate_hz:g} Hz; force map: the shipped propulsion table.",
        "## The paper's procedure on all takes, beside Table II",
        beside_table_ii(res["fits"]["paper_all"][1]),
        "Eq. (18) polynomials:",
        markdown(*polynomial_table(*_pd(res["fits"]["paper_all"]))),
        "## The rich model (training takes)",
        beside_table_ii(res["fits"]["rich"][1]),
        markdown(*polynomial_table(*_pd(res["fits"]["rich"]))),
        "## The realistic plant's drag (Table II held, training takes)",
        markdown(*polynomial_table(*_pd(res["fits"]["realistic"]), reference=False)),
        "## The whole model (the realistic plant): hull per expansion, one calibration, the lag",
        beside_table_ii({"points": plant.points, "symmetric": True}),
        markdown(*polynomial_table(plant.params, plant.drag)),
        "In-water thrust calibration `g(f) = f (1 + k (1 - |f|/F))`, gains `[k+, k-]` per "
        f"thruster: {np.round(plant.calibration.gains, 3).tolist()}; thrust lag "
        f"{plant.thrust_time_constant_s:.3f} s.",
        "Thrust lag profile (training takes, first 3 s, hull and calibration held):",
        lag_table(res["lag_profile"]),
        "Bootstrap over takes (training takes resampled within each expansion):",
        bootstrap_table(plant, res["bootstrap"]),
        "Table I from the identified functions (closed-form steady states):",
        table_i_check(plant),
        f"## Held-out validation ({len(res['held_out'])} takes, open loop from the logged "
        "initial state)",
        validation_table({k: v for k, v in res["validation"].items()}),
        by_motion(res["validation"]),
        "Straight takes (held out): steady speed (median of the last quarter) and rise time",
        straight_table(res["straight"]),
        "## Wall time [s]",
        markdown(["part", "s"], [[k, f"{v:.1f}"] for k, v in res["seconds"].items()]),
    ]
    states = res["validation"]["plant"].pop("states")
    for p in plot_overlays(res["held_logs"], states, args.out, name="plant_overlays"):
        print(f"wrote {p}")
    for name, (params, report) in res["fits"].items():
        doc = document(params, report, sources=[tk.name for tk in res["train"]])
        doc["_validation_rms"] = {
            k: v for k, v in res["validation"].get(name, {}).items() if k != "runs"
        }
        write_json(args.out / f"{name}.json", doc)
        for p in plot_identification(params, report, args.out, prefix=name):
            print(f"wrote {p}")
    text = "\n\n".join(parts) + "\n"
    (args.out / "sysid.md").write_text(text)
    print(text)
    print(f"wrote {args.out / 'sysid.md'}; total {time.perf_counter() - t0:.1f} s")
    return 0


def _pd(fit: tuple[Any, dict[str, Any]]) -> tuple[Any, Any]:
    return fit[0], fit[1]["drag"]


if __name__ == "__main__":
    sys.exit(main())
