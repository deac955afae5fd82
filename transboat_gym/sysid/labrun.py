"""The identification run on the lab's 150 OptiTrack takes (``shared/data/transboat-lab``).

Shared by ``benchmarks/bench_sysid.py`` (the comparison with Table II and the held-out
validation) and ``tools/identify_drag.py`` (the realistic plant's shipped drag). Everything is
deterministic: the takes are read in sorted order, split by a fixed rule, fitted from fixed
starts, and the shipped numbers rounded (:func:`drag_document`) so that a rerun writes the
same bytes.

* Takes: every ``Data/USV/Extension_<cm>/<Motion>/<Direction>/PWM.../*.csv`` (read by
  :func:`transboat_gym.sysid.logs.read_log`: commands and expansion from the folder names,
  forces through the shipped propulsion table), fitted at :data:`RATE_HZ`.
* Split (:func:`split_takes`): in every (expansion, motion, direction) group of two or more
  takes, the second by path is held out; about a third of the takes.
* The takes start under way (the boat already moving, thrusters running), so the initial
  velocity is the logged (smoothed) one and is not fitted: fitting it lets the optimiser absorb
  the model's misfit into the starts (measured: the paper model's ``m3`` then runs to its bound).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..dynamics.drag import QuadraticDrag
from ..dynamics.params import PAPER_PARAMS, TransBoatParams
from ..dynamics.thrusters import DEFAULT_THRUST_TIME_CONSTANT_S
from .fit import identify, validate
from .logs import decimate, read_log
from .motive import parse_commands, parse_extension

__all__ = [
    "RATE_HZ",
    "LabTake",
    "by_expansion",
    "drag_document",
    "identify_realistic_drag",
    "lab_takes",
    "run",
    "split_takes",
]

#: Rate the takes are fitted at [Hz] (every 12th of the 120 Hz frames; velocities smoothed).
RATE_HZ = 10.0
_FIT = {"fit_initial_velocity": False}
_TABLE_II_HELD = ("m1", "m3", "Xu", "Nr")  # with symmetry, m2 and Yv follow


@dataclass(frozen=True)
class LabTake:
    """One take: its path, the path below ``Data/USV``, expansion [m], motion, direction."""

    path: Path
    name: str
    l: float
    motion: str  # "straight", "circle" or "spin"
    direction: str
    commands: tuple[int, int, int, int]


def lab_takes(root: str | Path) -> list[LabTake]:
    """Every take under ``root/Data/USV`` (the extracted ``usv-logs.tar.xz``), sorted."""
    base = Path(root) / "Data" / "USV"
    out = []
    for path in sorted(base.glob("Extension_*/*/*/PWM*/*.csv")):
        ext, motion, direction, cmds = path.parts[-5:-1]
        l, commands = parse_extension(ext), parse_commands(cmds)
        if l is None or commands is None:
            raise ValueError(f"{path}: unexpected folder names {ext!r}, {cmds!r}")
        kind = (
            "straight"
            if motion.lower().startswith("straig")  # some folders are spelled StraigntLine
            else {"Circle": "circle", "Spinning": "spin"}.get(motion)
        )
        if kind is None:
            raise ValueError(f"{path}: unknown motion folder {motion!r}")
        out.append(LabTake(path, str(path.relative_to(base)), l, kind, direction, commands))
    if not out:
        raise ValueError(f"no take under {base}")
    return out


def split_takes(takes: Sequence[LabTake]) -> tuple[list[LabTake], list[LabTake]]:
    """``(train, held_out)``: the second take (by path) of every (expansion, motion,
    direction) group with at least two takes is held out."""
    groups: dict[tuple[float, str, str], list[LabTake]] = {}
    for tk in sorted(takes, key=lambda t: t.name):
        groups.setdefault((tk.l, tk.motion, tk.direction), []).append(tk)
    held = {g[1].name for g in groups.values() if len(g) >= 2}
    return [t for t in takes if t.name not in held], [t for t in takes if t.name in held]


def by_expansion(
    takes: Sequence[LabTake], rate_hz: float | None = RATE_HZ, cache: dict | None = None
) -> dict[float, dict[str, dict[str, Any]]]:
    """``{l: {name: log}}`` of the takes, read (once, with ``cache``) and decimated."""
    out: dict[float, dict[str, dict[str, Any]]] = {}
    for tk in takes:
        if cache is not None and tk.name in cache:
            log = cache[tk.name]
        else:
            log = decimate(read_log(tk.path), rate_hz)
            if cache is not None:
                cache[tk.name] = log
        out.setdefault(tk.l, {})[tk.name] = log
    return dict(sorted(out.items()))


def _table_ii(name: str) -> Callable[[float], float]:
    return lambda l: float(getattr(PAPER_PARAMS.hydro(l), name))


def identify_realistic_drag(
    train: Mapping[float, Any],
) -> tuple[TransBoatParams, dict[str, Any]]:
    """The rich model with Table II's masses and linear damping held (the realistic plant's
    structure: ``PlantConfig.realistic`` adds drag and the thrust lag to Table II): only
    ``X_uu = Y_vv`` and ``N_rr`` are fitted, per expansion, then regressed quadratically."""
    return identify(
        train,
        model="rich",
        fixed={n: _table_ii(n) for n in _TABLE_II_HELD},
        thrust_time_constant_s=DEFAULT_THRUST_TIME_CONSTANT_S,
        **_FIT,
    )


def run(
    root: str | Path, rate_hz: float = RATE_HZ, log: Callable[[str], None] | None = None
) -> dict[str, Any]:
    """The whole real-data study (a few minutes). Returns a dict of

    * ``takes``, ``train``, ``held_out``: the :class:`LabTake` lists;
    * ``fits``: name -> ``(params, report)`` for ``paper_all`` (the paper's procedure on all
      takes, the comparison with Table II), ``paper`` and ``rich`` (trained on the training
      takes), ``realistic`` (:func:`identify_realistic_drag` on the training takes);
    * ``validation``: name -> :func:`transboat_gym.sysid.fit.validate` on the held-out takes,
      for those fits and for ``table_ii`` (the paper's model as printed);
    * ``seconds``: wall time of each part.
    """
    say = log or (lambda s: None)
    seconds: dict[str, float] = {}
    t0 = time.perf_counter()
    takes = lab_takes(root)
    train, held = split_takes(takes)
    cache: dict[str, Any] = {}
    all_logs = by_expansion(takes, rate_hz, cache)
    train_logs, held_logs = by_expansion(train, rate_hz, cache), by_expansion(held, rate_hz, cache)
    seconds["read"] = time.perf_counter() - t0
    say(
        f"read {len(takes)} takes ({len(train)} train, {len(held)} held out) "
        f"in {seconds['read']:.1f} s"
    )
    fits: dict[str, tuple[TransBoatParams, dict[str, Any]]] = {}
    jobs: list[tuple[str, Callable[[], tuple[TransBoatParams, dict[str, Any]]]]] = [
        ("paper_all", lambda: identify(all_logs, model="paper", **_FIT)),
        ("paper", lambda: identify(train_logs, model="paper", **_FIT)),
        ("rich", lambda: identify(train_logs, model="rich", **_FIT)),
        ("realistic", lambda: identify_realistic_drag(train_logs)),
    ]
    for name, job in jobs:
        t = time.perf_counter()
        fits[name] = job()
        seconds[name] = time.perf_counter() - t
        say(f"fitted {name} in {seconds[name]:.1f} s")
    t = time.perf_counter()
    validation = {"table_ii": validate(held_logs, PAPER_PARAMS)}
    for name in ("paper", "rich", "realistic"):
        params, report = fits[name]
        validation[name] = validate(held_logs, params, report["drag"])
    seconds["validate"] = time.perf_counter() - t
    seconds["total"] = time.perf_counter() - t0
    return {
        "takes": takes,
        "train": train,
        "held_out": held,
        "fits": fits,
        "validation": validation,
        "seconds": seconds,
    }


def drag_document(
    params: TransBoatParams,
    report: Mapping[str, Any],
    train: Sequence[LabTake],
    held: Mapping[str, Any],
    digits: int = 6,
) -> dict[str, Any]:
    """``dynamics/data/realistic_drag.json``'s content from :func:`identify_realistic_drag`,
    numbers rounded to ``digits`` significant digits (byte-identical reruns)."""
    drag: QuadraticDrag = report["drag"]

    def r(x: float) -> float:
        return float(f"{float(x):.{digits}g}")

    counts: dict[float, int] = {}
    for tk in train:
        counts[tk.l] = counts.get(tk.l, 0) + 1
    doc = {
        "_comment": "Quadratic drag of the TransBoat, added to Table II (masses and linear terms "
        "kept) with the 0.15 s thrust lag: the realistic plant's structure. Written by "
        "tools/identify_drag.py (transboat_gym.sysid.labrun); see docs/design/sysid.md.",
        "_source": "shared/data/transboat-lab/usv-logs.tar.xz: the training takes of "
        "transboat_gym.sysid.labrun.split_takes, all motions",
        "_force_map": "transboat_gym/dynamics/data/propulsion_table.json (command_to_force)",
        "_method": f"Eq. (17) trajectory fit of the rich model at {RATE_HZ:g} Hz, X_uu = Y_vv "
        "and N_rr free, initial velocities as logged; Eq. (18) quadratic in l",
        "_per_expansion": {
            f"{l:.1f}": {"X_uu": r(v["X_uu"]), "N_rr": r(v["N_rr"]), "n_takes": counts[l]}
            for l, v in sorted(report["points"].items())
        },
        "_held_out_rms": {
            "speed_m_s": r(held["rms_speed"]),
            "r_rad_s": r(held["rms_r"]),
            "n_takes": len(held["runs"]),
        },
        "X_uu": [r(c) for c in drag.X_uu],
        "N_rr": [r(c) for c in drag.N_rr],
        "l_min_m": params.l_min_m,
        "l_max_m": params.l_max_m,
    }
    QuadraticDrag.from_dict(doc)  # the rounded polynomials must still be a drag
    return doc
