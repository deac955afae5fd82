"""The identification run on the lab's 150 OptiTrack takes (``shared/data/transboat-lab``).

Shared by ``benchmarks/bench_sysid.py`` (the comparison with Table II and the held-out
validation) and ``tools/identify_plant.py`` (the realistic plant's shipped boat). Everything is
deterministic: the takes are read in sorted order, split by a fixed rule, fitted from fixed
starts (the bootstrap from a seeded generator), and the shipped numbers rounded
(:func:`plant_document`) so that a rerun writes the same bytes.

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

import numpy as np

from ..dynamics.identified import IDENTIFIED_FORMAT, IdentifiedBoat, IdentifiedPlant
from ..dynamics.params import HYDRO_NAMES, PAPER_PARAMS, TransBoatParams
from ..dynamics.thrusters import DEFAULT_THRUST_TIME_CONSTANT_S, ThrustCalibration
from .fit import identify, validate
from .logs import decimate, read_log
from .motive import parse_commands, parse_extension
from .whole import WholeFit, fit_whole, lag_profile, validate_whole

__all__ = [
    "RATE_HZ",
    "LabTake",
    "bootstrap_plant",
    "by_expansion",
    "identify_plant",
    "identify_realistic_drag",
    "lab_takes",
    "plant_document",
    "resample_takes",
    "run",
    "split_takes",
    "straight_runs",
]

#: Rate the takes are fitted at [Hz] (every 12th of the 120 Hz frames; velocities smoothed).
RATE_HZ = 10.0
_FIT = {"fit_initial_velocity": False}
#: Bootstrap draws shipped with the identified plant, and their solver budget (each starts at
#: the point estimate, so a few iterations converge).
N_BOOTSTRAP = 8
_BOOT_NFEV = 6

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
    root: str | Path,
    rate_hz: float = RATE_HZ,
    log: Callable[[str], None] | None = None,
    n_bootstrap: int = N_BOOTSTRAP,
) -> dict[str, Any]:
    """The whole real-data study (a few minutes). Returns a dict of

    * ``takes``, ``train``, ``held_out``: the :class:`LabTake` lists;
    * ``fits``: name -> ``(params, report)`` for ``paper_all`` (the paper's procedure on all
      takes, the comparison with Table II), ``paper`` and ``rich`` (trained on the training
      takes), ``realistic`` (:func:`identify_realistic_drag` on the training takes);
    * ``validation``: name -> :func:`transboat_gym.sysid.fit.validate` on the held-out takes,
      for those fits and for ``table_ii`` (the paper's model as printed);
    * ``plant``: the whole model (:func:`identify_plant`, a :class:`~.whole.WholeFit`) on the
      training takes, scored in ``validation["plant"]`` (with ``"states"``, the simulated
      velocities of every held-out take, for overlays); ``bootstrap``: its refits on
      resampled takes (``n_bootstrap``); ``lag_profile``: :func:`~.whole.lag_profile`;
      ``straight``: :func:`straight_runs` of the held-out takes for ``plant``, ``rich`` and
      ``realistic``;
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
    plant = identify_plant(train_logs)
    seconds["plant"] = time.perf_counter() - t
    say(f"fitted the whole plant in {seconds['plant']:.1f} s")
    t = time.perf_counter()
    boots = bootstrap_plant(train_logs, plant, n_bootstrap, progress=say) if n_bootstrap else []
    seconds["bootstrap"] = time.perf_counter() - t
    t = time.perf_counter()
    validation = {"table_ii": validate(held_logs, PAPER_PARAMS)}
    for name in ("paper", "rich", "realistic"):
        params, report = fits[name]
        validation[name] = validate(held_logs, params, report["drag"])
    tau = plant.thrust_time_constant_s
    validation["plant"] = validate_whole(held_logs, plant.params, plant.drag, plant.calibration,
                                         tau, return_states=True, switched_on=True)  # fmt: skip
    lags = lag_profile(train_logs, plant)
    straight = {"plant": straight_runs(held_logs, _boat(plant), tau)}
    for name in ("rich", "realistic"):
        params, report = fits[name]
        straight[name] = straight_runs(
            held_logs, IdentifiedBoat(params, report["drag"], ThrustCalibration.identity()),
            report["thrust_time_constant_s"], switched_on=False,
        )  # fmt: skip
    seconds["validate"] = time.perf_counter() - t
    seconds["total"] = time.perf_counter() - t0
    return {
        "takes": takes,
        "train": train,
        "held_out": held,
        "held_logs": held_logs,
        "fits": fits,
        "plant": plant,
        "bootstrap": boots,
        "lag_profile": lags,
        "straight": straight,
        "validation": validation,
        "seconds": seconds,
    }


def _boat(fit: WholeFit) -> IdentifiedBoat:
    return IdentifiedBoat(fit.params, fit.drag, fit.calibration)


# ---------------------------------------------------------------------------- the whole plant


def identify_plant(
    train: Mapping[float, Any], progress: Callable[[str], None] | None = None
) -> WholeFit:
    """The realistic plant's boat on the training takes (:func:`.whole.fit_whole`): hull per
    expansion, calibration and the thrust lag (thrusters switched on with each take), every
    sample weighted alike."""
    return fit_whole(train, fit_lag=True, progress=progress)


def resample_takes(
    train: Mapping[float, Mapping[str, Any]], rng: np.random.Generator
) -> dict[float, dict[str, Any]]:
    """The training takes resampled with replacement within each expansion (a take drawn
    twice counts twice): one bootstrap replicate."""
    out: dict[float, dict[str, Any]] = {}
    for l, logs in sorted(train.items()):
        names = sorted(logs)
        pick = rng.integers(len(names), size=len(names))
        out[l] = {f"{names[i]}#{j}": logs[names[i]] for j, i in enumerate(pick)}
    return out


def bootstrap_plant(
    train: Mapping[float, Mapping[str, Any]],
    point: WholeFit,
    n: int = N_BOOTSTRAP,
    seed: int = 0,
    progress: Callable[[str], None] | None = None,
) -> list[WholeFit]:
    """``n`` fits on resampled takes (:func:`resample_takes`), each started at ``point``."""
    rng = np.random.default_rng(seed)
    out = []
    for i in range(int(n)):
        fit = fit_whole(resample_takes(train, rng), start=point.points, max_nfev=_BOOT_NFEV,
                        gains_start=point.calibration.gains, fit_lag=point.switched_on,
                        lag_start_s=max(point.thrust_time_constant_s, 0.01))  # fmt: skip
        out.append(fit)
        if progress is not None:
            progress(f"bootstrap {i + 1}/{n}")
    return out


def straight_runs(
    logs_by_l: Mapping[float, Mapping[str, Any]],
    boat: IdentifiedBoat | None,
    thrust_time_constant_s: float = 0.0,
    settle: float = 0.9,
    switched_on: bool = True,
) -> list[dict[str, Any]]:
    """Steady speed and rise time of the straight takes, real and simulated.

    Each straight take is simulated from its logged initial state with its commands (through
    ``boat``; ``None``: skip the simulation). Steady speed: the median speed over the take's
    last quarter [m/s]. Rise time: from the take's start to the first time the speed reaches
    ``v0 + settle (v_steady - v0)`` [s] (``None`` where it starts above that or never gets
    there). Returns one dict per take: ``name, l, real_speed, sim_speed, real_rise_s,
    sim_rise_s``.
    """
    out = []
    for l, logs in sorted(logs_by_l.items()):
        for name, log in sorted(logs.items()):
            if "StraightLine" not in name and "StraigntLine" not in name:
                continue
            t = np.asarray(log["t"]) - float(log["t"][0])
            real = np.hypot(log["u"], log["v"])
            row: dict[str, Any] = {"name": name, "l": float(l)}
            row["real_speed"], row["real_rise_s"] = _steady_and_rise(t, real, settle)
            row["sim_speed"] = row["sim_rise_s"] = None
            if boat is not None:
                v = validate_whole(
                    {l: {name: log}}, boat.params, boat.drag, boat.calibration,
                    thrust_time_constant_s, return_states=True, switched_on=switched_on,
                )["states"][f"{l:g}/{name}"]  # fmt: skip
                row["sim_speed"], row["sim_rise_s"] = _steady_and_rise(
                    v["t"], np.hypot(v["u"], v["v"]), settle
                )
            out.append(row)
    return out


def _steady_and_rise(t: np.ndarray, speed: np.ndarray, settle: float) -> tuple[float, Any]:
    n = len(t)
    steady = float(np.median(speed[-max(1, n // 4) :]))
    goal = speed[0] + settle * (steady - speed[0])
    if steady <= speed[0]:
        return steady, None
    hit = np.nonzero(speed >= goal)[0]
    return steady, (float(t[hit[0]]) if len(hit) else None)


def plant_document(
    fit: WholeFit,
    boots: Sequence[WholeFit],
    train: Sequence[LabTake],
    held: Mapping[str, Any],
    digits: int = 6,
) -> dict[str, Any]:
    """``dynamics/data/realistic_plant.json``'s content (numbers rounded to ``digits``
    significant digits, so that reruns write the same bytes)."""

    def r(x: Any) -> Any:
        if isinstance(x, (list, tuple, np.ndarray)):
            return [r(v) for v in np.asarray(x).tolist()]
        return float(f"{float(x):.{digits}g}")

    def boat(f: WholeFit) -> dict[str, Any]:
        return {
            "params": {n: r(getattr(f.params, n)) for n in HYDRO_NAMES},
            "drag": {"X_uu": r(f.drag.X_uu), "N_rr": r(f.drag.N_rr)},
            "calibration": {"gains": r(f.calibration.gains)},
        }

    counts: dict[float, int] = {}
    for tk in train:
        counts[tk.l] = counts.get(tk.l, 0) + 1
    main = boat(fit)
    params = TransBoatParams.from_dict(PAPER_PARAMS.to_dict() | main["params"])
    doc = {
        "format": IDENTIFIED_FORMAT,
        "version": 1,
        "_comment": "The TransBoat identified as a whole on the lab's OptiTrack takes: masses, "
        "linear and quadratic damping per expansion (Eq. 17) regressed over l (Eq. 18), one "
        "in-water thrust calibration and the thrust lag shared by all expansions. Written by "
        "tools/identify_plant.py (transboat_gym.sysid.labrun, sysid.whole); see "
        "docs/design/sysid.md.",
        "_source": "shared/data/transboat-lab/usv-logs.tar.xz: the training takes of "
        "transboat_gym.sysid.labrun.split_takes, all motions",
        "_force_map": "transboat_gym/dynamics/data/propulsion_table.json (command_to_force), "
        "corrected by 'calibration' (exact at each thruster's plateau)",
        "_method": f"joint trajectory fit at {RATE_HZ:g} Hz, initial velocities as logged, "
        "thrusters switched on at each take's first frame; bootstrap: training takes resampled "
        f"with replacement within each expansion, {len(boots)} refits",
        "_per_expansion": {
            f"{l:.1f}": {n: r(v[n]) for n in ("m1", "m3", "Xu", "Nr", "X_uu", "N_rr")}
            | {"n_takes": counts.get(l, 0)}
            for l, v in sorted(fit.points.items())
        },
        "_held_out_rms": {
            "speed_m_s": r(held["rms_speed"]),
            "r_rad_s": r(held["rms_r"]),
            "n_takes": len(held["runs"]),
        },
        "params": params.to_dict(),
        "drag": {**main["drag"], "l_min_m": params.l_min_m, "l_max_m": params.l_max_m},
        "calibration": main["calibration"],
        "thrust_time_constant_s": r(fit.thrust_time_constant_s),
        "bootstrap": [boat(b) for b in boots],
    }
    IdentifiedPlant.from_dict(doc)  # the rounded document must load
    return doc
