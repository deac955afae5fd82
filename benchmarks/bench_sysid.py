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
from transboat_gym.sysid.labrun import RATE_HZ, run
from transboat_gym.sysid.plots import plot_identification
from transboat_gym.sysid.results import document, markdown, polynomial_table, write_json

_TITLES = {
    "table_ii": "Table II as printed (paper model)",
    "paper": "paper model, refitted (Eq. 17, linear damping)",
    "rich": "rich model (+ quadratic drag, thrust lag), all free",
    "realistic": "Table II + identified drag + lag (shipped realistic plant)",
}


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


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", type=Path, default=Path("bench_out") / "sysid")
    ap.add_argument("--rate-hz", type=float, default=RATE_HZ)
    args = ap.parse_args(argv)
    if labdata.find_lab_data() is None:
        print("the lab data are not on this machine (see transboat_gym.labdata)", file=sys.stderr)
        return 2
    t0 = time.perf_counter()
    res = run(labdata.extract_lab_archive(), args.rate_hz, log=print)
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
        f"## Held-out validation ({len(res['held_out'])} takes, open loop from the logged "
        "initial state)",
        validation_table(res["validation"]),
        by_motion(res["validation"]),
        "## Wall time [s]",
        markdown(["part", "s"], [[k, f"{v:.1f}"] for k, v in res["seconds"].items()]),
    ]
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
