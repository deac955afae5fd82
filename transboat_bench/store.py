"""The output directory: ``episodes.jsonl`` appended per finished episode, atomic files.

``episodes.jsonl`` holds one JSON record per line, written and flushed (and fsynced) as each
episode finishes, so a killed run loses at most the episode in flight. :func:`open_store` refuses
to touch a directory whose ``episodes.jsonl`` belongs to another run: without ``resume`` any
existing record is an error, with ``resume`` every record must carry this suite's name and
configuration hash; a ``summary.json`` or ``report.md`` of another suite or configuration (or
of another program) is refused too. A torn last line (a kill mid-write: any start of a record,
however short, or NUL bytes) is dropped on resume. Everything else (``summary.json``,
``report.md``, the plots) is written atomically
(:mod:`transboat_gym.files`), so a reader never sees half a file.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from transboat_gym.files import atomic_write_text

__all__ = ["EPISODES", "EpisodeStore", "open_store"]

EPISODES = "episodes.jsonl"
_RECORD_START = b'{"id":'  # how every record this module writes begins
#: how the ``format`` of every ``summary.json`` this package writes begins
SUMMARY_FORMAT_PREFIX = "transboat-bench/summary/"
_REQUIRED = ("id", "config", "suite", "task", "policy", "form", "sea", "seed", "metrics")


def _is_torn_record(line: bytes) -> bool:
    """Whether an unterminated last line is what a kill mid-write leaves of a record: the start
    of one (even under the 6 bytes of ``{"id":``), with or without the NUL bytes a file system
    can leave in place of data it had not written yet, or NUL bytes only."""
    text = line.rstrip(b"\x00")
    return text.startswith(_RECORD_START) or _RECORD_START.startswith(text)


def _read_records(path: Path) -> tuple[list[dict[str, Any]], bool]:
    """The records of ``path`` and whether its last line is torn (an unterminated partial)."""
    raw = path.read_bytes()
    lines = raw.split(b"\n")
    torn = False
    if lines and lines[-1] == b"":
        lines.pop()
    elif lines:  # no final newline: the last write was cut
        torn = True
    records = []
    for i, line in enumerate(lines, 1):
        try:
            rec = json.loads(line)
        except (json.JSONDecodeError, UnicodeDecodeError):
            if torn and i == len(lines) and _is_torn_record(line):
                break
            raise ValueError(
                f"{path} is not a transboat-bench episodes file (line {i} is not JSON); "
                "choose another --out"
            ) from None
        if not isinstance(rec, dict) or any(k not in rec for k in _REQUIRED):
            raise ValueError(
                f"{path} is not a transboat-bench episodes file (line {i} lacks the keys "
                f"{', '.join(_REQUIRED)}); choose another --out"
            )
        records.append(rec)
    return records, torn


def _our_summary(path: Path, suite: str, config: str) -> bool:
    try:
        data = json.loads(path.read_bytes())
    except (OSError, ValueError):
        return False
    return (
        isinstance(data, dict)
        and str(data.get("format", "")).startswith(SUMMARY_FORMAT_PREFIX)
        and data.get("suite") == suite
        and data.get("config") == config
    )


def _our_report(path: Path, suite: str, config: str) -> bool:
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, ValueError):
        return False
    head = f"# transboat-bench: suite `{suite}`\n"
    return text.startswith(head) and f"Configuration `{config}`" in text


def _check_outputs(path: Path, suite: str, config: str) -> None:
    """Refuse a ``summary.json`` or ``report.md`` that another suite or configuration (or
    another program) wrote: this run would overwrite it."""
    for name, ours in (("summary.json", _our_summary), ("report.md", _our_report)):
        target = path / name
        if target.exists() and not ours(target, suite, config):
            raise ValueError(
                f"{target} was not written by this run (suite {suite!r}, config {config}); "
                "move it away or choose another --out (nothing was overwritten)"
            )


class EpisodeStore:
    """Appends records to ``episodes.jsonl`` (or keeps them in memory when ``out`` is None)."""

    def __init__(self, out: Path | None, records: list[dict[str, Any]]) -> None:
        self.out = out
        self.records = {r["id"]: r for r in records}
        self._fh = None if out is None else open(out / EPISODES, "a", encoding="utf-8")

    def done(self) -> set[str]:
        """The ids of the finished episodes (a failed one's is not: ``--resume`` reruns it)."""
        return {k for k, r in self.records.items() if "error" not in r}

    def append(self, record: dict[str, Any]) -> None:
        self.records[record["id"]] = record
        if self._fh is not None:
            self._fh.write(json.dumps(record, separators=(",", ":"), allow_nan=False) + "\n")
            self._fh.flush()
            os.fsync(self._fh.fileno())

    def close(self) -> None:
        if self._fh is not None:
            self._fh.close()
            self._fh = None


def open_store(out: str | None, suite: str, config: str, resume: bool) -> EpisodeStore:
    """Check ``out`` and open its store; ``ValueError`` (nothing written) if it is not ours."""
    if out is None:
        if resume:
            raise ValueError("--resume needs --out DIR (the run to resume)")
        return EpisodeStore(None, [])
    path = Path(out)
    if path.exists() and not path.is_dir():
        raise ValueError(f"--out {out!r} exists and is not a directory")
    episodes = path / EPISODES
    records: list[dict[str, Any]] = []
    if episodes.exists():
        records, torn = _read_records(episodes)
        if (records or torn) and not resume:
            whose = f" (suite {records[0]['suite']!r})" if records else ""
            raise ValueError(
                f"{episodes} already holds {len(records)} episodes{whose}; pass --resume to "
                "continue that run, or choose another --out (nothing was overwritten)"
            )
        foreign = [r for r in records if r["suite"] != suite or r["config"] != config]
        if foreign:
            r = foreign[0]
            raise ValueError(
                f"{episodes} comes from another configuration (suite {r['suite']!r}, config "
                f"{r['config']}; this run: suite {suite!r}, config {config}); resume it with the "
                "same suite and policies, or choose another --out (nothing was overwritten)"
            )
        _check_outputs(path, suite, config)
        if torn:  # our own file, cut mid-line by a kill: keep the complete records
            atomic_write_text(
                episodes,
                "".join(json.dumps(r, separators=(",", ":")) + "\n" for r in records),
            )
    else:
        _check_outputs(path, suite, config)
        path.mkdir(parents=True, exist_ok=True)
    return EpisodeStore(path, records)
