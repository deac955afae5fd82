"""Training checkpoints written atomically, verified on load, resumable.

A checkpoint is one directory ``<run>/checkpoints/step_<num_timesteps>/`` holding ``model.zip``,
``replay_buffer.pkl`` (off-policy algorithms), ``vecnormalize.pkl`` (when observations are
normalised) and ``state.json`` (step count, callback state and the SHA-256 of every file). It is
written under a temporary name and renamed into place, so a crash never leaves a half-written
checkpoint where :func:`latest_checkpoint` looks; a file changed or truncated afterwards fails its
checksum in :func:`verify_checkpoint` with a message that names it.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import time
from pathlib import Path
from typing import Any

from transboat_gym.files import atomic_write_dir

__all__ = [
    "CorruptCheckpointError",
    "latest_checkpoint",
    "verify_checkpoint",
    "write_checkpoint",
]

_PREFIX = "step_"
_KEEP = 2


class CorruptCheckpointError(ValueError):
    """A checkpoint whose files are missing, unreadable or fail their checksum."""


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def write_checkpoint(
    root: str | Path, model: Any, vecnormalize: Any | None, state: dict[str, Any], keep: int = _KEEP
) -> Path:
    """Write a checkpoint of ``model`` (and its replay buffer and normalisation) under ``root``.

    Returns the checkpoint directory; older checkpoints beyond the newest ``keep`` are removed.
    """
    root = Path(root)
    root.mkdir(parents=True, exist_ok=True)
    steps = int(model.num_timesteps)
    final = root / f"{_PREFIX}{steps:010d}"

    def write(tmp: Path) -> None:
        tmp.mkdir()
        model.save(tmp / "model.zip")
        if hasattr(model, "replay_buffer") and model.replay_buffer is not None:
            model.save_replay_buffer(tmp / "replay_buffer.pkl")
        if vecnormalize is not None:
            vecnormalize.save(str(tmp / "vecnormalize.pkl"))
        files = {p.name: _sha256(p) for p in sorted(tmp.iterdir())}
        meta = {**state, "num_timesteps": steps, "files": files, "written_at": time.time()}
        with open(tmp / "state.json", "w") as fh:
            json.dump(meta, fh, indent=1)
            fh.flush()
            os.fsync(fh.fileno())

    # the same step written twice (e.g. interrupted right after a checkpoint) replaces it
    atomic_write_dir(final, write)
    for old in _checkpoints(root)[:-keep]:
        shutil.rmtree(old, ignore_errors=True)
    return final


def _checkpoints(root: Path) -> list[Path]:
    if not root.is_dir():
        return []
    found = [p for p in root.iterdir() if p.is_dir() and p.name.startswith(_PREFIX)]
    return sorted(found, key=lambda p: p.name)


def latest_checkpoint(root: str | Path) -> Path | None:
    """The newest complete checkpoint under ``root``, or ``None``."""
    found = _checkpoints(Path(root))
    return found[-1] if found else None


def verify_checkpoint(path: str | Path) -> dict[str, Any]:
    """Check every file of checkpoint ``path`` against ``state.json``; return the state."""
    path = Path(path)
    state_file = path / "state.json"
    try:
        state = json.loads(state_file.read_text())
    except FileNotFoundError:
        raise CorruptCheckpointError(f"checkpoint {path} has no state.json") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise CorruptCheckpointError(f"checkpoint {state_file} is not valid JSON ({exc})") from None
    files = state.get("files")
    if not isinstance(files, dict) or "model.zip" not in files:
        raise CorruptCheckpointError(f"checkpoint {state_file} lists no model.zip")
    for name, digest in files.items():
        f = path / name
        if not f.is_file():
            raise CorruptCheckpointError(f"checkpoint {path}: {name} is missing")
        if _sha256(f) != digest:
            raise CorruptCheckpointError(
                f"checkpoint {path}: {name} does not match its checksum (truncated or changed); "
                "delete this checkpoint directory to resume from the previous one"
            )
    return state
