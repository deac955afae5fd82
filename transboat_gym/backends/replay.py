"""Replay: a recorded run played back step by step behind the backend interface.

A policy can be re-evaluated or inspected offline on what the boat really measured: the env
is driven as usual (``attach_backend(gym.make(env_id, ...), ReplayBackend("run.jsonl"))``),
:meth:`ReplayBackend.observe` returns the logged pose, expansion and applied forces of the next
step, and :meth:`ReplayBackend.apply` records the policy's new command next to the one logged
for that step (:attr:`ReplayBackend.records`, :meth:`ReplayBackend.commands`). The boat does
not react to the new commands: this is open-loop playback of the measured trajectory, the tool
to ask "what would this policy have commanded there", not a simulator.

The log is the samples file of the hardware backend (``hardware.log.RunLog``,
``docs/hardware-protocol.md``): a header with ``dt``, then one sample per step; the sample that
``reset()`` took carries ``"reset": true`` and starts an episode. A log without such markers
(or a sysid JSON-lines log) is one episode starting at its first sample. Reading it needs no
hardware extra. Stepping past the last sample of the episode raises :class:`EndOfLog`.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np

from ..validation import check_dt, read_text_file
from .base import Command, Observation

__all__ = ["EndOfLog", "ReplayBackend"]

_STATE = ("x", "y", "psi", "u", "v", "r")


class EndOfLog(RuntimeError):
    """The replay asked for a step the log does not have; the message says where it ended."""


def _read(path: Path) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    header: dict[str, Any] = {}
    samples: list[dict[str, Any]] = []
    lines = read_text_file(
        path, "replay log", "JSON lines of the hardware backend's log"
    ).splitlines(keepends=True)
    for i, line in enumerate(lines):
        try:
            rec = json.loads(line)
        except json.JSONDecodeError:
            if i == len(lines) - 1 and not line.endswith("\n"):
                break  # torn by a crash: everything before it stands
            raise ValueError(f"replay log {path}: line {i + 1} is not JSON") from None
        if not isinstance(rec, dict):
            raise ValueError(f"replay log {path}: line {i + 1} is not a JSON object")
        if "format" in rec:
            header = rec
            continue
        missing = [k for k in ("t", "x", "y", "psi") if k not in rec]
        if missing:
            raise ValueError(f"replay log {path}: line {i + 1} lacks {', '.join(missing)}")
        samples.append(rec)
    return header, samples


def _forces(rec: dict[str, Any]) -> np.ndarray:
    if rec.get("f") is not None:
        return np.asarray(rec["f"], dtype=np.float64)
    if all(f"f{j}" in rec for j in range(1, 5)):
        return np.array([rec[f"f{j}"] for j in range(1, 5)], dtype=np.float64)
    return np.zeros(4)


class ReplayBackend:
    """Plays the samples file ``path`` back, one logged step per :meth:`observe`.

    Args:
        path: the run's samples file (``*.jsonl``, not ``*.events.jsonl``).
        dt: the control step [s]; ``None``: the header's ``dt``, else the median spacing of the
            samples' time.

    Attributes:
        episodes: ``[(first, end)]`` sample index ranges, one per episode in the log.
        records: one dict per replayed step: ``t`` [s] (the logged run time), ``logged_cmd_f``
            and ``cmd_f`` (``(4,)`` [N], the logged command and the new one),
            ``logged_angle_cdeg`` (the servo angles sent) and ``l_cmd`` [m] (the new expansion
            set-point), ``logged_magnet`` and ``magnet``.
    """

    def __init__(self, path: str | os.PathLike[str], dt: float | None = None) -> None:
        self.path = Path(path)
        if self.path.name.endswith(".events.jsonl"):
            raise ValueError(f"{self.path} is an events file; replay the samples file beside it")
        if not self.path.is_file():
            raise ValueError(f"replay log {self.path}: no such file")
        self.header, self.samples = _read(self.path)
        if len(self.samples) < 2:
            raise ValueError(
                f"replay log {self.path} has {len(self.samples)} sample(s); at least 2 needed"
            )
        starts = [i for i, s in enumerate(self.samples) if s.get("reset")]
        if not starts or starts[0] != 0:
            starts = [0, *starts]
        self.episodes = list(zip(starts, [*starts[1:], len(self.samples)], strict=True))
        if dt is None:
            dt = self.header.get("dt")
        if dt is None:
            dt = float(np.median(np.diff([s["t"] for s in self.samples])))
        self.dt = check_dt(dt)
        self.episode = -1
        self._k = -1
        self._end = 0
        self._pending: Command | None = None
        self.records: list[dict[str, Any]] = []
        self._closed = False

    # ------------------------------------------------------------------ the protocol
    def reset(self, q0: Any = None, expansion_m: float = 0.0) -> Observation:
        """Start the log's next episode; returns its logged first sample (``q0`` is ignored:
        the replay is where the boat was)."""
        self._check_open()
        if self.episode + 1 >= len(self.episodes):
            raise EndOfLog(
                f"replay of {self.path}: all {len(self.episodes)} episode(s) were played; "
                "reset() has no further episode to start"
            )
        self.episode += 1
        self._k, self._end = self.episodes[self.episode]
        self._pending = None
        return self._observation(self._k)

    def apply(self, command: Command) -> None:
        self._check_open()
        if self._k < 0:
            raise RuntimeError("replay: call reset() before apply()")
        self._pending = command

    def observe(self) -> Observation:
        """The next logged step; :class:`EndOfLog` past the episode's last sample."""
        self._check_open()
        if self._k < 0:
            raise RuntimeError("replay: call reset() before observe()")
        k = self._k + 1
        if k >= self._end:
            n = self._end - self.episodes[self.episode][0] - 1
            raise EndOfLog(
                f"replay of {self.path}: episode {self.episode} has {n} logged step(s), all "
                f"played (sample {self._end - 1} was the last); reset() starts the next one"
            )
        rec = self.samples[k]
        cmd = self._pending
        logged = rec.get("cmd_f")
        angle = rec.get("angle_cdeg")
        self.records.append(
            {
                "t": self._time(k),
                "logged_cmd_f": None if logged is None else np.asarray(logged, dtype=np.float64),
                "cmd_f": None if cmd is None else cmd.thrust_n.copy(),
                "logged_angle_cdeg": angle,
                "l_cmd": None if cmd is None else cmd.expansion_m,
                "logged_magnet": rec.get("magnet"),
                "magnet": None if cmd is None else cmd.magnet,
            }
        )
        self._k = k
        self._pending = None
        return self._observation(k)

    def close(self) -> None:
        self._closed = True

    def __enter__(self) -> ReplayBackend:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ------------------------------------------------------------------ results
    def commands(self) -> tuple[np.ndarray, np.ndarray]:
        """``(logged, replayed)``: ``(N, 4)`` [N] each, over the steps replayed so far (NaN
        where a step had no command)."""
        nan = np.full(4, np.nan)

        def col(key: str) -> np.ndarray:
            rows = [nan if r[key] is None else r[key] for r in self.records]
            return np.asarray(rows, dtype=np.float64).reshape(-1, 4)

        return col("logged_cmd_f"), col("cmd_f")

    # ------------------------------------------------------------------ helpers
    def _time(self, k: int) -> float:
        rec = self.samples[k]
        if "t_run" in rec:
            return float(rec["t_run"])
        return float(rec["t"]) - float(self.samples[self.episodes[self.episode][0]]["t"])

    def _observation(self, k: int) -> Observation:
        rec = self.samples[k]
        q = np.array([float(rec.get(c, 0.0)) for c in _STATE])
        faults = tuple(rec.get("faults") or ())
        return Observation(q, float(rec.get("l", 0.0)), _forces(rec), self._time(k), faults)

    def _check_open(self) -> None:
        if self._closed:
            raise RuntimeError(f"the replay of {self.path} is closed")
