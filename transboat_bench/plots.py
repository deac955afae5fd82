"""PNG plots of a run, from the traces in its episode records (matplotlib, Agg, no pyplot).

* ``tracking_<task>.png``: as the paper's tracking figure, per form: the paths against the
  reference, the position error and the effort ``u^T u`` over time, one line per policy (the
  first seed);
* ``docking_box.png``: success rate and box plots of the time to dock per form and sea state;
* ``docking_attitude.png``: roll and pitch traces of up to three docked episodes per form, calm
  and turbulent, as the paper's docking-angle figure;
* ``bridge_timeline.png``: blocks placed and the expansion over time per policy (first seed);
* ``fleet_scaling.png``: the fleet task's scaling curve from the summary's fleet rows: build
  time (mean of the completed builds, 95 % CI bars, the ideal ``t_1 / K`` dotted), fleet energy
  and success rate against the number of boats, one line per layout (and task, policy, form).

Each is written atomically (:func:`transboat_gym.files.atomic_write_bytes`).
"""

from __future__ import annotations

import io
from pathlib import Path
from typing import Any

import numpy as np

from transboat_gym.files import atomic_write_bytes

__all__ = ["write_plots"]

_FORMS = ("contracted", "expanded")


def _figure(w: float, h: float) -> Any:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(w, h), dpi=100, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _save(fig: Any, path: Path) -> None:
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    atomic_write_bytes(path, buf.getvalue())


def _first_seed(recs: list[dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """policy -> its record with the smallest seed."""
    out: dict[str, dict[str, Any]] = {}
    for r in sorted(recs, key=lambda r: r["seed"]):
        out.setdefault(r["policy"], r)
    return out


def _tracking(task: str, recs: list[dict[str, Any]], path: Path) -> None:
    forms = sorted({r["form"] for r in recs}, key=lambda f: (f not in _FORMS, f))
    fig = _figure(4.2 * len(forms), 9.0)
    axes = fig.subplots(3, len(forms), squeeze=False)
    for j, form in enumerate(forms):
        first = _first_seed([r for r in recs if r["form"] == form and r["sea"] == "calm"] or
                            [r for r in recs if r["form"] == form])  # fmt: skip
        ref_drawn = False
        for policy, r in first.items():
            tr = r["trace"]
            if not ref_drawn and "ref_xy" in tr:
                ref = np.asarray(tr["ref_xy"])
                axes[0, j].plot(ref[:, 0], ref[:, 1], "k--", lw=1, label="reference")
                ref_drawn = True
            axes[0, j].plot(tr["x"], tr["y"], lw=1.2, label=policy)
            axes[1, j].plot(tr["t"], 1e3 * np.asarray(tr["err_m"]), lw=1, label=policy)
            axes[2, j].plot(tr["t"], tr["uTu"], lw=1, label=policy)
        axes[0, j].set(title=f"{task}, {form}", xlabel="x [m]", ylabel="y [m]", aspect="equal")
        axes[0, j].invert_yaxis()  # z-down frame seen from above
        axes[1, j].set(xlabel="t [s]", ylabel="position error [mm]", yscale="log")
        axes[2, j].set(xlabel="t [s]", ylabel="u^T u [N^2]")
        axes[0, j].legend(fontsize=7)
    _save(fig, path)


def _docking_box(recs: list[dict[str, Any]], path: Path) -> None:
    groups = sorted({(r["sea"], r["form"]) for r in recs}, key=lambda g: (g[0] != "calm", g))
    policies = list(dict.fromkeys(r["policy"] for r in recs))
    fig = _figure(max(6.0, 1.6 * len(groups) * len(policies)), 6.5)
    ax_s, ax_t = fig.subplots(2, 1)
    width = 0.8 / len(policies)
    for k, policy in enumerate(policies):
        pos = np.arange(len(groups)) + (k - (len(policies) - 1) / 2) * width
        rate, times = [], []
        for sea, form in groups:
            sel = [r for r in recs if (r["sea"], r["form"], r["policy"]) == (sea, form, policy)]
            rate.append(100 * np.mean([r["metrics"]["success_rate"] for r in sel]) if sel else 0)
            times.append([r["metrics"]["time_s"] for r in sel if r["metrics"]["time_s"]] or [0])
        ax_s.bar(pos, rate, width, label=policy)
        ax_t.boxplot(times, positions=pos, widths=0.8 * width)
    labels = [f"{f}\n{s}" for s, f in groups]
    ax_s.set(ylabel="success [%]", ylim=(0, 105), xticks=range(len(groups)), xticklabels=labels)
    ax_s.legend(fontsize=7)
    ax_t.set(ylabel="time to dock [s]", xticks=range(len(groups)), xticklabels=labels)
    _save(fig, path)


def _docking_attitude(recs: list[dict[str, Any]], path: Path) -> None:
    seas = sorted({r["sea"] for r in recs}, key=lambda s: s != "calm")
    fig = _figure(5.0 * len(seas), 6.0)
    axes = fig.subplots(2, len(seas), squeeze=False)
    policy = recs[0]["policy"]
    for j, sea in enumerate(seas):
        for form in _FORMS:
            sel = [
                r for r in recs
                if (r["sea"], r["form"], r["policy"]) == (sea, form, policy)
                and r["metrics"].get("success_rate") and "roll_deg" in r["trace"]
            ][:3]  # fmt: skip
            for n, r in enumerate(sel):
                tr = r["trace"]
                style = {"color": "C0" if form == "contracted" else "C1", "lw": 0.8}
                lab = {"label": form} if n == 0 else {}
                axes[0, j].plot(tr["t"], tr["roll_deg"], **style, **lab)
                axes[1, j].plot(tr["t"], tr["pitch_deg"], **style, **lab)
        axes[0, j].set(title=f"docking ({policy}), {sea}", ylabel="roll [deg]")
        axes[1, j].set(xlabel="t [s]", ylabel="pitch [deg]")
        axes[0, j].legend(fontsize=7)
    _save(fig, path)


def _bridge(recs: list[dict[str, Any]], path: Path) -> None:
    fig = _figure(8.0, 5.5)
    ax_b, ax_l = fig.subplots(2, 1, sharex=True)
    for policy, r in _first_seed(recs).items():
        tr = r["trace"]
        lab = f"{policy} ({r['form']}, {r['sea']}, seed {r['seed']})"
        ax_b.step(tr["t"], tr.get("blocks_placed", []), where="post", label=lab)
        ax_l.plot(tr["t"], tr["expansion_m"], lw=1, label=lab)
    ax_b.set(ylabel="blocks placed", title="bridge build (Algorithm 1)")
    ax_b.legend(fontsize=7)
    ax_l.set(xlabel="t [s]", ylabel="expansion l [m]")
    _save(fig, path)


def _fleet_scaling(rows: list[dict[str, Any]], path: Path) -> None:
    lines: dict[tuple, list[dict[str, Any]]] = {}
    for r in rows:
        lines.setdefault((r["task"], r["policy"], r["form"], r["layout"]), []).append(r)
    fig = _figure(13.0, 4.2)
    ax_t, ax_e, ax_s = fig.subplots(1, 3)
    tasks = {k[0] for k in lines}
    for n, (key, group) in enumerate(lines.items()):
        task, policy, form, layout = key
        group = sorted(group, key=lambda r: r["boats"])
        label = layout if len(lines) <= 2 else f"{layout} ({task}, {policy}, {form})"
        if len(tasks) == 1 and len(lines) > 2:
            label = f"{layout} ({policy}, {form})"
        color = f"C{n % 10}"
        for ax, name, scale in ((ax_t, "build_time_s", 1.0), (ax_e, "energy_j", 1.0),
                                (ax_s, "success_rate", 100.0)):  # fmt: skip
            pts = [(r["boats"], r["metrics"][name]) for r in group
                   if name in r["metrics"] and r["metrics"][name]["mean"] is not None]  # fmt: skip
            if not pts:
                continue
            k = np.array([p[0] for p in pts], dtype=float)
            mean = scale * np.array([p[1]["mean"] for p in pts], dtype=float)
            lo = scale * np.array([p[1]["ci95"][0] for p in pts], dtype=float)
            hi = scale * np.array([p[1]["ci95"][1] for p in pts], dtype=float)
            err = np.vstack([mean - lo, hi - mean]).clip(min=0.0)
            ax.errorbar(k, mean, yerr=err, color=color, marker="o", capsize=3, label=label)
            if name == "build_time_s" and k[0] == 1:
                ideal = np.array(sorted({r["boats"] for r in group}), dtype=float)
                ax.plot(ideal, mean[0] / ideal, ":", color=color, lw=1)
        for r in group:  # fleet sizes that completed no build have no build-time point
            if (r["metrics"].get("build_time_s") or {}).get("mean") is None:
                where = ax_t.get_xaxis_transform()  # x in boats, y in axes fractions
                ax_t.text(r["boats"], 0.03 + 0.06 * n, f"{label}: none built", color=color,
                          fontsize=7, ha="center", transform=where)  # fmt: skip
    boats = sorted({r["boats"] for r in rows})
    ax_t.set(xlabel="boats", ylabel="build time [s] (completed builds)",
             title="build time (dotted: 1 boat / K)", xticks=boats)  # fmt: skip
    ax_e.set(xlabel="boats", ylabel="fleet energy [J]", title="thruster energy", xticks=boats)
    ax_s.set(xlabel="boats", ylabel="success [%]", title="structure completed", xticks=boats,
             ylim=(-5, 105))  # fmt: skip
    for ax in (ax_t, ax_e, ax_s):
        ax.grid(alpha=0.3)
    ax_t.legend(fontsize=7)
    _save(fig, path)


def write_plots(
    out: Path, records: list[dict[str, Any]], summary: dict[str, Any] | None = None
) -> list[str]:
    """Write every plot the records (and the summary's fleet rows) allow into ``out``; the file
    names written."""
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        return []
    written: list[str] = []
    by_task: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for r in records:
        by_task.setdefault((r["env"], r["task"]), []).append(r)
    docking = [r for (env, _), rs in by_task.items() if "Docking" in env for r in rs]
    bridge = [r for (env, _), rs in by_task.items() if "Bridge" in env for r in rs]
    for (env, task), recs in by_task.items():
        if "Tracking" in env:
            name = f"tracking_{task}.png".replace("/", "_")
            _tracking(task, recs, out / name)
            written.append(name)
    if docking:
        _docking_box(docking, out / "docking_box.png")
        written.append("docking_box.png")
        if any("roll_deg" in r["trace"] for r in docking):
            _docking_attitude(docking, out / "docking_attitude.png")
            written.append("docking_attitude.png")
    if bridge:
        _bridge(bridge, out / "bridge_timeline.png")
        written.append("bridge_timeline.png")
    fleet_rows = [r for r in (summary or {}).get("rows", []) if "boats" in r]
    if fleet_rows:
        _fleet_scaling(fleet_rows, out / "fleet_scaling.png")
        written.append("fleet_scaling.png")
    return written
