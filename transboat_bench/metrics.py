"""Per-episode metrics, defined once (``benchmarks/bench_nmpc.py`` uses the same functions).

Units are SI unless the name says otherwise (``_deg``). The names are those of
``summary.json`` (:data:`METRICS`).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "METRICS",
    "TRANSIENT_S",
    "control_effort",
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
