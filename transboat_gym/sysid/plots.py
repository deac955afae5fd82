"""Figures like the paper's Fig. 8: residual errors per test, identified points, fitted curves.

matplotlib with the Agg backend (no display needed); imported only when plots are asked for.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ..dynamics.params import HYDRO_NAMES, PAPER_PARAMS, TransBoatParams
from ..files import atomic_write
from .models import DRAG_NAMES

__all__ = ["plot_identification", "plot_overlays"]


def _pyplot() -> Any:
    try:
        import matplotlib
    except ImportError:  # pragma: no cover - the sysid extra installs it
        raise ValueError("plots need matplotlib (pip install transboat-gym[sysid])") from None
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig: Any, path: Path) -> None:
    atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=110))


def plot_identification(
    params: TransBoatParams,
    report: Mapping[str, Any],
    out_dir: str | os.PathLike[str],
    prefix: str = "sysid",
    reference: TransBoatParams | None = PAPER_PARAMS,
) -> list[Path]:
    """Write ``<prefix>_residuals.png`` (RMS velocity error of every run, by expansion: Fig. 8's
    residual panel) and ``<prefix>_parameters.png`` (the stage-1 points and the regressed
    curves of every parameter, with ``reference``'s curves, Table II by default, dashed).
    Returns the paths written."""
    plt = _pyplot()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    points = dict(sorted(report["points"].items()))
    paths = []

    fig, axes = plt.subplots(3, 1, figsize=(10, 7), sharex=True)
    labels, xs, k = [], [], 0
    for l, v in points.items():
        runs = v["runs"]
        x = np.arange(k, k + len(runs))
        for ax, key, unit in zip(
            axes, ("rms_u", "rms_v", "rms_r"), ("u [m/s]", "v [m/s]", "r [rad/s]"), strict=True
        ):
            ax.bar(x, [r[key] for r in runs.values()], label=f"l = {l:g} m")
            ax.set_ylabel(f"RMS error {unit}")
        xs.append(x.mean())
        labels.append(f"{l:g}")
        k += len(runs) + 1
    axes[-1].set_xticks(xs, labels)
    axes[-1].set_xlabel("runs, grouped by expansion l [m]")
    axes[0].set_title(f"Residual errors per run ({report['model']} model)")
    fig.tight_layout()
    paths.append(out / f"{prefix}_residuals.png")
    _save(fig, paths[-1])
    plt.close(fig)

    drag = report.get("drag")
    names = list(
        dict.fromkeys(n for n in HYDRO_NAMES if not (report["symmetric"] and n in ("m2", "Yv")))
    )
    if drag is not None:
        names += list(DRAG_NAMES)
    cols = 4 if len(names) > 6 else 3
    rows = -(-len(names) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3.6 * cols, 3.0 * rows), squeeze=False)
    ls = np.array(list(points))
    grid = np.linspace(params.l_min_m, params.l_max_m, 101)
    for ax, n in zip(axes.ravel(), names, strict=False):
        ax.plot(ls, [points[x][n] for x in ls], "o", label="identified")
        if n in DRAG_NAMES:
            curve = drag.at(grid)[:, 0 if n == "X_uu" else 2]
        else:
            curve = getattr(params.hydro(grid), n)
        ax.plot(grid, curve, "-", label="fitted, Eq. (18)")
        if reference is not None and n in HYDRO_NAMES:
            ax.plot(grid, getattr(reference.hydro(grid), n), "--", label="Table II")
        ax.set_title(n)
        ax.set_xlabel("l [m]")
    for ax in axes.ravel()[len(names) :]:
        ax.axis("off")
    axes[0, 0].legend(fontsize=7)
    fig.suptitle(f"Identified parameters ({report['model']} model)")
    fig.tight_layout()
    paths.append(out / f"{prefix}_parameters.png")
    _save(fig, paths[-1])
    plt.close(fig)
    return paths


def plot_overlays(
    logs_by_l: Mapping[float, Mapping[str, Any]],
    states: Mapping[str, Mapping[str, np.ndarray]],
    out_dir: str | os.PathLike[str],
    name: str = "sysid_overlays",
    per_page: int = 8,
) -> list[Path]:
    """Per-take overlays of the real and the simulated ``u, v, r`` of (held-out) takes.

    ``states``: ``"<l>/<take>"`` -> the simulated ``t, u, v, r`` (``validate_whole(...,
    return_states=True)["states"]``). One row per take, ``per_page`` rows per figure,
    ``<name>_<page>.png``. Returns the files written.
    """
    plt = _pyplot()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    keys = [f"{l:g}/{n}" for l, logs in sorted(logs_by_l.items()) for n in sorted(logs)]
    keys = [k for k in keys if k in states]
    written = []
    labels = (("u", "surge u [m/s]"), ("v", "sway v [m/s]"), ("r", "yaw rate r [rad/s]"))
    for page, start in enumerate(range(0, len(keys), per_page)):
        chunk = keys[start : start + per_page]
        fig, axes = plt.subplots(len(chunk), 3, figsize=(13, 2.0 * len(chunk) + 0.8),
                                 squeeze=False)  # fmt: skip
        for row, key in zip(axes, chunk, strict=True):
            l_text, take = key.split("/", 1)
            log, sim = logs_by_l[float(l_text)][take], states[key]
            t = np.asarray(log["t"]) - float(log["t"][0])
            for ax, (c, label) in zip(row, labels, strict=True):
                ax.plot(t, log[c], lw=0.8, label="real (OptiTrack)")
                ax.plot(sim["t"], sim[c], lw=1.2, label="simulated")
                ax.set_ylabel(label, fontsize=7)
                ax.tick_params(labelsize=7)
            short = "/".join(take.split("/")[1:4])
            row[0].set_title(f"l = {l_text} m, {short}", fontsize=7, loc="left")
        for ax in axes[-1]:
            ax.set_xlabel("time since the take's start [s]", fontsize=7)
        axes[0, 0].legend(fontsize=7)
        fig.suptitle("Held-out takes: real and simulated body velocities, open loop from the "
                     "logged start with the logged commands", fontsize=9)  # fmt: skip
        fig.tight_layout()
        path = out / f"{name}_{page + 1:02d}.png"
        _save(fig, path)
        plt.close(fig)
        written.append(path)
    return written
