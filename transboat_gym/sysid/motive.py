"""Read the lab's OptiTrack Motive CSV takes into identification logs.

A take of ``usv-logs.tar.xz`` (``shared/data/transboat-lab/README.md``) is a Motive CSV export:
7 header lines, then one row per frame at 120 Hz: ``Frame, Time (Seconds)``, the rigid body's
rotation as a quaternion ``X, Y, Z, W``, its position ``X, Y, Z`` [m], the mean marker error and
the raw markers. Its folders name the expansion (``Extension_<cm>``) and the constant board
commands (``PWM1_a_PWM2_b_PWM3_c_PWM4_d``, ``0`` = thruster not driven).

Frame conversion: Motive's frame is Y-up. Our inertial ``(x, y)`` is Motive's ``(X, Z)`` with
``z`` down (right-handed: ``X x Z = -Y``), so the heading is measured from ``X`` toward ``Z``; the
bow is the rigid body's local ``+Z`` axis. Checked on the data: Forward takes move ``+u``,
Rightward ``+v`` (starboard), Clockwise spins ``+r``.
"""

from __future__ import annotations

import csv
import math
import os
import re
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..dynamics.propulsion import N_THRUSTERS, NEUTRAL_COMMAND, command_to_force
from ..validation import read_text_file
from .manoeuvres import COLUMNS, estimate_velocities

__all__ = [
    "FRAME_RATE_HZ",
    "HEADER_LINES",
    "MAX_SPEED",
    "MAX_TILT_RAD",
    "MAX_YAW_RATE",
    "commands_to_forces",
    "level_frames",
    "parse_commands",
    "parse_extension",
    "planar_state",
    "read_motive_csv",
    "read_take",
    "tracked_frames",
    "unflip_heading",
]

#: Motive's capture rate in the lab [Hz].
FRAME_RATE_HZ = 120.0
#: Header lines before the first frame of a Motive CSV export.
HEADER_LINES = 7

#: Fastest plausible yaw rate [rad/s]: a heading change faster than this between two frames is
#: a mis-tracked frame (Motive flipping the rigid body by 90 or 180 deg), not the boat.
MAX_YAW_RATE = 10.0
#: Largest plausible tilt of the rigid body from level [rad] (20 deg).
MAX_TILT_RAD = math.radians(20.0)
#: Fastest plausible speed [m/s] (the boat's top speed is about 0.6 m/s).
MAX_SPEED = 2.0
_YAW_SLACK = 0.1  # [rad] allowed on top of the rate limit (marker noise)
_POS_SLACK = 0.01  # [m]
_FLIP_RAD = 0.5  # [rad] a heading change between two frames beyond this is a flip

_COMMANDS = re.compile(r"PWM1_(\d+)_PWM2_(\d+)_PWM3_(\d+)_PWM4_(\d+)$")
_EXTENSION = re.compile(r"Extension_(\d+)$")
# the 6th and 7th header lines of a rigid-body export, over Time and the 7 pose columns
_KIND_ROW = ("Rotation",) * 4 + ("Position",) * 3
_AXIS_ROW = ("Time (Seconds)", "X", "Y", "Z", "W", "X", "Y", "Z")


def parse_commands(name: str) -> tuple[int, int, int, int] | None:
    """The four board commands a ``PWM1_a_PWM2_b_PWM3_c_PWM4_d`` folder name gives, or ``None``."""
    m = _COMMANDS.match(name)
    return None if m is None else tuple(int(g) for g in m.groups())  # type: ignore[return-value]


def parse_extension(name: str) -> float | None:
    """The expansion [m] an ``Extension_<cm>`` folder name gives, or ``None``."""
    m = _EXTENSION.match(name)
    return None if m is None else int(m.group(1)) / 100.0


def commands_to_forces(commands: Sequence[int]) -> np.ndarray:
    """``[f1, f2, f3, f4]`` [N] of constant board commands through the shipped propulsion table;
    command ``0`` (not driven) is zero force."""
    cmds = np.asarray(commands)
    if cmds.shape != (N_THRUSTERS,):
        raise ValueError(f"expected {N_THRUSTERS} thruster commands, got {commands!r}")
    return np.where(cmds == 0, 0.0, command_to_force(np.where(cmds == 0, NEUTRAL_COMMAND, cmds)))


def read_take(path: str | os.PathLike[str]) -> np.ndarray:
    """``(n, 8)``: time [s], quaternion x, y, z, w, position X, Y, Z [m]; frames with a missing
    value dropped. Raises :class:`ValueError` naming the file when it is not a rigid-body
    Motive export (wrong header, unreadable number, no complete frame)."""
    path = Path(path)
    rows = []
    text = read_text_file(path, "Motive export", "a Motive CSV export in UTF-8")
    for i, line in enumerate(text.split("\n")):
        line = line.rstrip("\r")
        if '"' in line:  # a cell quoted, as spreadsheet tools write them
            cells = next(csv.reader([line]))[1:9]
        else:
            cells = line.split(",", 9)[1:9]
        if i == HEADER_LINES - 2 and tuple(cells[1:]) != _KIND_ROW:
            raise ValueError(f"{path}: line {i + 1} is not a rigid-body rotation/position row")
        if i == HEADER_LINES - 1 and tuple(cells) != _AXIS_ROW:
            raise ValueError(
                f"{path}: line {i + 1} lacks the Time, quaternion X, Y, Z, W and position "
                f"X, Y, Z columns (got {cells!r})"
            )
        if i < HEADER_LINES:
            continue
        if len(cells) == 8 and all(cells):
            try:
                rows.append([float(c) for c in cells])
            except ValueError:
                raise ValueError(f"{path}: line {i + 1} has a non-numeric value") from None
    if not rows:
        raise ValueError(f"{path}: no complete frame after the {HEADER_LINES} header lines")
    return np.asarray(rows)


def planar_state(raw: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Time ``(n,)`` and ``eta (n, 3)`` [m, m, rad] in our frame (see the module docstring)."""
    t, qx, qy, qz, qw, X, _, Z = raw.T
    # heading of the body's local +Z axis projected on the water plane, from X toward Z
    zx = 2.0 * (qx * qz + qw * qy)
    zz = 1.0 - 2.0 * (qx * qx + qy * qy)
    psi = np.unwrap(np.arctan2(zz, zx))
    return t, np.stack([X, Z, psi], axis=-1)


def level_frames(raw: np.ndarray, max_tilt_rad: float = MAX_TILT_RAD) -> np.ndarray:
    """``(n,)`` bool: frames of :func:`read_take` whose rigid body is within ``max_tilt_rad``
    of level. The boat rolls and pitches a few degrees at most; Motive's mis-solved frames in
    the lab's takes are tilted by tens of degrees (its local up axis ``Y`` leaves the
    vertical), and their heading is meaningless."""
    qx, qz = raw[:, 1], raw[:, 3]
    cos_tilt = 1.0 - 2.0 * (qx * qx + qz * qz)  # world-Y component of the body's local Y
    return cos_tilt >= math.cos(max_tilt_rad)


def unflip_heading(psi: np.ndarray) -> np.ndarray:
    """The heading with Motive's flips undone: a change of more than 0.5 rad between two
    frames (impossible at 120 Hz for a boat turning at most ~2.5 rad/s) is a flip of the
    rigid-body solution by a multiple of 90 deg, subtracted from that frame on (and added
    back when it flips back). The orientation most frames agree on (modulo 360 deg) is taken
    as right: two of the lab's takes start with a few frames flipped by 90 resp. 180 deg and
    stay in the other solution afterwards, which taking the first frame as right turned whole
    takes sideways (Extension_40 circles 017 and 019). Returns an unwrapped copy."""
    d = np.diff(psi)
    d = (d + np.pi) % (2.0 * np.pi) - np.pi
    quarter = 0.5 * np.pi
    steps = np.where(np.abs(d) > _FLIP_RAD, np.round(d / quarter), 0.0)
    # quarter turns each frame is flipped by, relative to the first frame
    state = np.concatenate([[0], np.cumsum(steps).astype(np.int64)]) % 4
    offset = int(np.argmax(np.bincount(state, minlength=4)))
    return psi[0] + offset * quarter + np.concatenate([[0.0], np.cumsum(d - steps * quarter)])


def tracked_frames(
    t: np.ndarray,
    eta: np.ndarray,
    max_speed: float = MAX_SPEED,
    max_yaw_rate: float = MAX_YAW_RATE,
) -> np.ndarray:
    """``(n,)`` bool: the frames whose pose is consistent with the last consistent one.

    Motive sometimes solves the rigid body turned by 90 or 180 deg, or displaced, for a few
    frames (seen in the lab's takes: heading jumps of +-1.57 and +-3.13 rad and position jumps
    of up to 0.55 m between frames 1/120 s apart). A frame is kept when its heading (wrapped)
    and position lie within ``max_yaw_rate`` resp. ``max_speed`` times the time since the last
    kept frame (plus 0.1 rad, 1 cm of slack) of that frame's; the first frame is taken as good.
    """
    keep = np.ones(len(t), dtype=bool)
    ref_t, ref = t[0], eta[0].copy()
    for k in range(1, len(t)):
        gap = t[k] - ref_t
        d = (eta[k, 2] - ref[2] + np.pi) % (2.0 * np.pi) - np.pi
        moved = math.hypot(eta[k, 0] - ref[0], eta[k, 1] - ref[1])
        if abs(d) <= max_yaw_rate * gap + _YAW_SLACK and moved <= max_speed * gap + _POS_SLACK:
            ref_t = t[k]
            ref[:2] = eta[k, :2]
            ref[2] += d
        else:
            keep[k] = False
    return keep


def read_motive_csv(
    path: str | os.PathLike[str],
    commands: Sequence[int] | None = None,
    l: float | None = None,
) -> dict[str, np.ndarray]:
    """One Motive take as a log (the columns of :data:`.manoeuvres.COLUMNS`).

    Args:
        path: the CSV file.
        commands: the four constant board commands; ``None``: from the nearest
            ``PWM1_a_PWM2_b_PWM3_c_PWM4_d`` folder above the file. Forces through
            :func:`commands_to_forces` (``0`` = not driven = 0 N).
        l: the expansion [m]; ``None``: from the nearest ``Extension_<cm>`` folder above it.

    ``u, v, r`` come from :func:`.manoeuvres.estimate_velocities` (which assumes the frames
    uniformly sampled; frames with a missing value, and mis-tracked frames
    (tilted, :func:`level_frames`; jumping, :func:`tracked_frames`), are dropped first, and
    the heading's flips undone, :func:`unflip_heading`).
    """
    path = Path(path)
    parents = path.parent.parts[::-1]
    if commands is None:
        commands = next((c for c in map(parse_commands, parents) if c is not None), None)
        if commands is None:
            raise ValueError(f"{path}: no PWM1_a_PWM2_b_PWM3_c_PWM4_d folder; pass commands=")
    if l is None:
        l = next((e for e in map(parse_extension, parents) if e is not None), None)
        if l is None:
            raise ValueError(f"{path}: no Extension_<cm> folder; pass l=")
    f = commands_to_forces(commands)
    raw = read_take(path)
    raw = raw[level_frames(raw)]
    if len(raw) == 0:
        raise ValueError(f"{path}: no frame with the rigid body level")
    t, eta = planar_state(raw)
    eta[:, 2] = unflip_heading(eta[:, 2])
    good = tracked_frames(t, eta)
    t, eta = t[good], eta[good]
    n = len(t)
    log = {
        "t": t,
        "x": eta[:, 0],
        "y": eta[:, 1],
        "psi": eta[:, 2],
        "u": np.zeros(n),
        "v": np.zeros(n),
        "r": np.zeros(n),
        **{f"f{i + 1}": np.full(n, float(f[i])) for i in range(N_THRUSTERS)},
        "l": np.full(n, float(l)),
    }
    try:
        log = estimate_velocities(log)
    except ValueError as e:
        raise ValueError(f"{path}: {e}") from None
    return {k: log[k] for k in COLUMNS}
