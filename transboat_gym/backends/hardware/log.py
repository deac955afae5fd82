"""The run log: every command and measurement, timestamped, as JSON lines; and its replay.

Two files per run:

* ``<name>.jsonl``, one sample per control step, in the hardware format the
  identification tool reads (``transboat_gym.sysid.logs.read_log``): a header
  ``{"format": "transboat-log", "version": 1, ...}``, then objects with ``t, x, y, psi, u, v,
  r`` (the measured state), ``f`` (the four applied forces [N]), ``l`` [m], and what else the
  step had (``cmd_f``, ``pulse_us``, ``angle_cdeg``, ``magnet``, ``faults``).
* ``<name>.events.jsonl``: every frame sent and received, every pose, every fault, with its
  time ``t`` [s] since the run opened.

Times: ``t`` comes from the clock the log is given (the backend's, :mod:`.clock`): the real
monotonic clock on the boat, the virtual one in tests, whose logs then carry virtual times.
The header's ``wall_time`` is the host's wall clock (Unix time [s]) when the run opened.

Each line is written by one ``os.write`` on an ``O_APPEND`` descriptor and flushed (samples are
also ``fsync``-ed), so a crash can lose at most the line being written; :func:`read_samples`
skips a torn last line (no newline, not JSON). A non-finite number is written as ``null``,
never as the ``NaN`` token strict JSON readers refuse.

A log is never appended to: both files are created exclusively (``O_EXCL``), and a name already
taken (a fixed ``log:`` path, two runs started within the same second of ``{time}``) gets the
first free suffix, ``<stem>-2.jsonl``, ``<stem>-3.jsonl``, ...; :attr:`RunLog.path` is the name
the run got.
"""

from __future__ import annotations

import json
import math
import os
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from ...sysid.logs import HARDWARE_FORMAT
from ...validation import read_text_file
from .clock import REAL, Clock

__all__ = ["RunLog", "events_path", "read_events", "read_samples"]


def events_path(path: str | os.PathLike[str]) -> Path:
    p = Path(path)
    return p.with_name(p.stem + ".events.jsonl")


def _plain(v: Any) -> Any:
    """``v`` as JSON values; a non-finite float becomes ``None`` (JSON has no NaN, and the
    readers refuse the ``NaN`` token Python would write)."""
    if isinstance(v, np.ndarray):
        return _plain(v.tolist())
    if isinstance(v, (np.floating, np.integer, np.bool_)):
        v = v.item()
    if isinstance(v, float):
        return v if math.isfinite(v) else None
    if isinstance(v, (tuple, list)):
        return [_plain(x) for x in v]
    return v


MAX_SUFFIX = 10_000


def _create_pair(path: Path) -> tuple[Path, int, int]:
    """Create ``path`` and its events file, both new (``O_EXCL``), or the first free
    ``<stem>-<k><suffix>`` pair; returns the path taken and the two descriptors."""
    flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_APPEND
    for k in range(1, MAX_SUFFIX + 1):
        p = path if k == 1 else path.with_name(f"{path.stem}-{k}{path.suffix}")
        try:
            fd = os.open(p, flags, 0o644)
        except FileExistsError:
            continue
        try:
            efd = os.open(events_path(p), flags, 0o644)
        except FileExistsError:  # an events file without its samples: leave it, try the next
            os.close(fd)
            p.unlink()
            continue
        except BaseException:
            os.close(fd)
            p.unlink()
            raise
        return p, fd, efd
    raise FileExistsError(
        f"run log {path}: this name and {MAX_SUFFIX - 1} numbered variants are taken; "
        "use {time} in the log path or another folder"
    )


class RunLog:
    """Append-only run log (thread-safe) in files of its own. ``t`` of each record: seconds
    since it opened, on ``clock``. ``path``: the name asked for; :attr:`path` then holds the
    one taken. ``header``: more fields of the header line."""

    def __init__(self, path: str | os.PathLike[str], *, clock: Clock = REAL, **header: Any) -> None:
        asked = Path(path)
        asked.parent.mkdir(parents=True, exist_ok=True)
        self.path, self._fd, self._efd = _create_pair(asked)
        # re-entrant: the SIGINT handler logs from the main thread, which it may interrupt
        # inside a write (each line is still one os.write, so lines never interleave)
        self._lock = threading.RLock()
        self._clock = clock
        self.t0 = clock.now()
        self._last_t = -1.0
        self.closed = False
        head = {"format": HARDWARE_FORMAT, "version": 1, "wall_time": time.time(), **header}
        self._write(self._fd, head, sync=True)

    def now(self) -> float:
        """Seconds since the log opened, on its clock."""
        return self._clock.now() - self.t0

    def _write(self, fd: int, obj: dict[str, Any], sync: bool) -> None:
        text = json.dumps({k: _plain(v) for k, v in obj.items()}, allow_nan=False)
        line = (text + "\n").encode()
        with self._lock:
            if self.closed:
                return
            os.write(fd, line)
            if sync:
                os.fsync(fd)

    def sample(self, q: np.ndarray, f: np.ndarray, l: float, **extra: Any) -> None:
        """One control step: measured ``q (6,)``, applied forces ``f (4,)`` [N], ``l`` [m]."""
        t = self.now()
        if t <= self._last_t:  # the reader needs strictly increasing time
            t = self._last_t + 1e-6
        self._last_t = t
        x, y, psi, u, v, r = (float(a) for a in q)
        rec = {"t": t, "x": x, "y": y, "psi": psi, "u": u, "v": v, "r": r}
        rec.update(f=[float(a) for a in f], l=float(l), **extra)
        self._write(self._fd, rec, sync=True)

    def event(self, kind: str, **fields: Any) -> None:
        self._write(self._efd, {"t": self.now(), "kind": kind, **fields}, sync=False)

    def close(self) -> None:
        with self._lock:
            if self.closed:
                return
            self.closed = True
            for fd in (self._fd, self._efd):
                try:
                    os.fsync(fd)
                except OSError:
                    pass
                os.close(fd)


def _read_lines(path: Path) -> Iterator[dict[str, Any]]:
    """The records of one JSON-lines file; a ``ValueError`` naming the file for one that is
    missing, a directory, not UTF-8 (a binary file) or has a line that is not JSON, except a
    torn last line (no newline), which is skipped."""
    text = read_text_file(path, "run log", "a JSON-lines run log in UTF-8")
    lines = text.split("\n")
    last = lines.pop()  # what follows the last newline: "" unless the last line is torn
    for i, line in enumerate(lines):
        try:
            yield json.loads(line)
        except json.JSONDecodeError:
            raise ValueError(f"{path}: line {i + 1} is not JSON") from None
    if last:
        try:
            yield json.loads(last)
        except json.JSONDecodeError:
            return  # a line torn by a crash: everything before it stands


def read_samples(path: str | os.PathLike[str]) -> list[dict[str, Any]]:
    """The samples of a run log (header skipped)."""
    return [r for r in _read_lines(Path(path)) if "format" not in r]


def read_events(path: str | os.PathLike[str]) -> list[dict[str, Any]]:
    """The events beside a run log."""
    return list(_read_lines(events_path(path)))
