"""Per-episode metrics, defined once (``benchmarks/bench_nmpc.py`` uses the same functions).

Units are SI unless the name says otherwise (``_deg``). The names are those of
``summary.json`` (:data:`METRICS`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from transboat_gym.dynamics import PAPER_PARAMS, force_limits, terminal_speeds
from transboat_gym.dynamics.params import RANDOMIZE_MAX
from transboat_gym.tasks.references import POOL_HALF_SIZE_M

__all__ = [
    "ALWAYS_FINITE",
    "ERROR_MARGIN",
    "METRICS",
    "SPEED_LIMIT_MPS",
    "TRANSIENT_S",
    "control_effort",
    "error_limit_m",
    "failures",
    "oscillation_amplitude_deg",
    "tracking_errors",
]

#: metric name -> (unit, what it is); the first nine are the ``summary.json`` contract's names
METRICS: dict[str, tuple[str, str]] = {
    "mae_m": ("m", "mean tracking error over t in [10 s, end] (after the initial transient)"),
    "max_err_m": ("m", "largest tracking error over t in [10 s, end]"),
    "effort": ("N^2 s", "control effort sum(f^T f) dt of the applied thruster forces"),
    "success_rate": (
        "-",
        "docked (docking), bridge complete (bridge) or structure complete (fleet): 1 or 0 per "
        "episode",
    ),
    "time_s": ("s", "time to dock / to complete the bridge, successful episodes only"),
    "roll_amp_deg": ("deg", "roll oscillation amplitude sqrt(2) std(roll) over the episode"),
    "pitch_amp_deg": ("deg", "pitch oscillation amplitude sqrt(2) std(pitch) over the episode"),
    "blocks_placed": ("-", "blocks attached to the bridge (fleet: the structure) at the end"),
    "placement_err_m": ("m", "the env's placement error of the bridge at the end"),
    "retries": ("-", "docking retries (contacts outside the capture envelope)"),
    "energy_j": ("J", "the bridge env's propulsion energy (fleet: summed over the boats)"),
    "build_time_s": ("s", "fleet: time to complete the structure, successful episodes only"),
    "collisions": (
        "-",
        "fleet: boat-boat contact onsets (a boat going from no contact with another boat's hull "
        "or carried block to contact), summed over the boats",
    ),
}

#: the initial transient left out of the tracking errors (the paper's plots start settled)
TRANSIENT_S = 10.0


def tracking_errors(
    err_m: np.ndarray, dt: float, transient_s: float = TRANSIENT_S
) -> tuple[float, float]:
    """``(mae, max)`` [m] of the position error ``err_m (T,)`` after ``transient_s``.

    At least the last sample is kept when the run is shorter than the transient.
    """
    err = np.asarray(err_m, dtype=np.float64)
    if err.size == 0:
        return math.nan, math.nan
    skip = min(round(transient_s / dt), len(err) - 1)
    return float(err[skip:].mean()), float(err[skip:].max())


def control_effort(thrust_n: np.ndarray, dt: float) -> float:
    """``sum_k f_k^T f_k dt`` [N^2 s] of the applied thruster forces ``thrust_n (T, 4)``."""
    f = np.asarray(thrust_n, dtype=np.float64).reshape(-1, 4)
    return float(np.einsum("ij,ij->", f, f) * dt)


def oscillation_amplitude_deg(angle_rad: np.ndarray) -> float:
    """The amplitude [deg] of the sinusoid with the same rms about the mean as ``angle_rad``:
    ``sqrt(2) std``. A bias (a steady heel from thrust) is not an oscillation."""
    a = np.asarray(angle_rad, dtype=np.float64)
    if a.size < 2:
        return math.nan
    return float(math.degrees(math.sqrt(2.0) * a.std()))


# ---------------------------------------------------------------------------- failed episodes
#: metrics every episode that reports them must give as a finite number (a NaN or inf there is
#: a result that blew up, not a measurement; ``time_s`` is NaN by design when nothing finished)
ALWAYS_FINITE = ("mae_m", "max_err_m", "effort", "placement_err_m", "energy_j")


def _speed_limit_mps() -> float:
    """Above any speed the thrusters can give: all four at full thrust together against the
    least surge/sway damping of Table II, randomised down by the largest scale (x 0.5)."""
    f_min, f_max = force_limits()
    force = float(max(f_max.sum(), -f_min.sum()))
    l = np.linspace(PAPER_PARAMS.l_min_m, PAPER_PARAMS.l_max_m, 51)
    h = PAPER_PARAMS.hydro(l)
    damping = float(min(h.Xu.min(), h.Yv.min())) * (1.0 - RANDOMIZE_MAX)
    return float(terminal_speeds(damping, 0.0, force))


#: [m/s] the boat's speed ``hypot(u, v)`` can never exceed (about 7.2 m/s; the boat's top
#: speed at full thrust is about 2 m/s): an episode faster than this diverged
SPEED_LIMIT_MPS = _speed_limit_mps()

#: how many times the pool's and the reference's extent a position error may reach before it
#: is impossible (the boat ends at the pool wall; the margin covers references outside it)
ERROR_MARGIN = 10.0


def error_limit_m(reference_extent_m: float = 0.0) -> float:
    """[m] the largest position or placement error that is physically possible:
    :data:`ERROR_MARGIN` times the pool's diagonal (the boat is stopped at the wall) plus the
    farthest reference point's distance from the pool centre ``reference_extent_m`` [m]."""
    return ERROR_MARGIN * (2.0 * math.sqrt(2.0) * POOL_HALF_SIZE_M + float(reference_extent_m))


def failures(
    metrics: Mapping[str, float | None],
    *,
    error_limit: float | None = None,
    peak_speed_mps: float | None = None,
) -> list[str]:
    """Why an episode's results are not a measurement, one line per reason (empty: valid).

    A metric of :data:`ALWAYS_FINITE` that is NaN or ``None``, any metric that is infinite, an
    error (``mae_m``, ``max_err_m``, ``placement_err_m``) above ``error_limit`` [m]
    (:func:`error_limit_m`), or a peak speed above :data:`SPEED_LIMIT_MPS`. The benchmark marks
    such an episode failed: its record's ``failed`` lists these, and the summary leaves it out
    of the aggregates and counts it in the row's ``failed``.
    """
    out = []
    for name, value in metrics.items():
        x = math.nan if value is None else float(value)
        if math.isinf(x) or (name in ALWAYS_FINITE and math.isnan(x)):
            out.append(f"{name} = {x} is not finite")
        elif (
            error_limit is not None
            and name in ("mae_m", "max_err_m", "placement_err_m")
            and x > error_limit
        ):
            out.append(f"{name} = {x:.6g} m is above the physically possible {error_limit:.4g} m")
    if peak_speed_mps is not None and not peak_speed_mps <= SPEED_LIMIT_MPS:
        out.append(
            f"peak speed {peak_speed_mps:.6g} m/s is above what the thrusters can give "
            f"({SPEED_LIMIT_MPS:.3g} m/s)"
        )
    return out
