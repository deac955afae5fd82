"""Training checkpoints written atomically, verified on load, resumable.

A checkpoint is one directory ``<run>/checkpoints/step_<num_timesteps>/`` holding ``model.zip``,
``replay_buffer.pkl`` (off-policy algorithms), ``vecnormalize.npz`` (when observations are
normalised: ``VecNormalize``'s statistics as plain arrays, read with ``allow_pickle=False``) and
``state.json`` (step count, callback state and the SHA-256 of every file). It is written under a
temporary name and renamed into place, so a crash never leaves a half-written checkpoint where
:func:`latest_checkpoint` looks; a file changed or truncated afterwards fails its checksum in
:func:`verify_checkpoint` with a message that names it. Temporary directories of writers that
died (``kill -9``) are removed by :func:`remove_stale_temporaries`.

**Trust boundary.** ``model.zip`` and ``replay_buffer.pkl`` are SB3's own files and hold pickles
(SB3 has no other way to save an off-policy run's replay buffer or the full algorithm state): a
resume unpickles them, so it reads them only from your own run directory, files owned by you and
writable by nobody else (:func:`check_trusted`). Never resume from a checkpoint you did not write;
to use someone else's agent, take its agent bundle (:mod:`agents.bundle`: no pickle).
"""

from __future__ import annotations

import json
import os
import re
import shutil
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from transboat_gym.files import atomic_write_dir, first_mismatch, sha256_file

__all__ = [
    "NORMALIZATION",
    "CorruptCheckpointError",
    "UntrustedFileError",
    "check_trusted",
    "latest_checkpoint",
    "read_normalization",
    "remove_stale_temporaries",
    "verify_checkpoint",
    "write_checkpoint",
    "write_normalization",
]

_PREFIX = "step_"
_KEEP = 2
NORMALIZATION = "vecnormalize.npz"
#: ``VecNormalize``'s pickle, written by earlier versions; never read.
_OLD_NORMALIZATION = "vecnormalize.pkl"
_NORM_ARRAYS = ("obs_mean", "obs_var", "obs_count", "ret_mean", "ret_var", "ret_count")
_NORM_SCALARS = ("clip_obs", "clip_reward", "gamma", "epsilon", "norm_obs", "norm_reward")
# a temporary directory or file of atomic_write_dir, train.py's _write_text or the evaluation's
# scratch file: ``.<name>.tmp-<pid>``, then ``-<hex>`` (a directory) or a suffix (``.npz``)
_TEMPORARY = re.compile(r"^\..+\.tmp-(\d+)(-[0-9a-f]+|\.npz)?$")


class CorruptCheckpointError(ValueError):
    """A checkpoint whose files are missing, unreadable or fail their checksum."""


class UntrustedFileError(ValueError):
    """A pickle-holding checkpoint file that is not the user's own (see the trust boundary)."""


def check_trusted(path: str | Path) -> None:
    """Refuse to unpickle ``path`` unless it is a regular file owned by the current user and
    writable by nobody else (a file of the user's own run directory)."""
    path = Path(path)
    st = path.lstat()
    problems = []
    if not path.is_file() or path.is_symlink():
        problems.append("not a regular file")
    if hasattr(os, "getuid") and st.st_uid != os.getuid():
        problems.append(f"owned by uid {st.st_uid}, not by you (uid {os.getuid()})")
    if st.st_mode & 0o022:
        problems.append(f"writable by others (mode {st.st_mode & 0o777:o})")
    if problems:
        raise UntrustedFileError(
            f"refusing to unpickle {path}: {', '.join(problems)}. Checkpoints hold pickles and are "
            "resumed only from your own run directory (docs/design/agents.md, Trust boundary); "
            "to use another's agent, load its agent bundle with agents.load"
        )


def write_normalization(path: str | Path, vecnormalize: Any) -> None:
    """``VecNormalize``'s statistics and settings as plain arrays in the ``.npz`` ``path``."""
    obs, ret = vecnormalize.obs_rms, vecnormalize.ret_rms
    arrays = {
        "obs_mean": obs.mean, "obs_var": obs.var, "obs_count": obs.count,
        "ret_mean": ret.mean, "ret_var": ret.var, "ret_count": ret.count,
        "clip_obs": vecnormalize.clip_obs, "clip_reward": vecnormalize.clip_reward,
        "gamma": vecnormalize.gamma, "epsilon": vecnormalize.epsilon,
        "norm_obs": vecnormalize.norm_obs, "norm_reward": vecnormalize.norm_reward,
    }  # fmt: skip
    with open(path, "wb") as fh:
        np.savez(fh, **{k: np.asarray(v, dtype=np.float64) for k, v in arrays.items()})


def read_normalization(path: str | Path) -> dict[str, Any]:
    """What :func:`write_normalization` wrote (arrays, floats and bools), read without pickle; a
    file that is not plain finite arrays is a :class:`CorruptCheckpointError` naming it."""
    try:
        with np.load(path, allow_pickle=False) as data:
            out = {k: np.array(data[k], dtype=np.float64) for k in _NORM_ARRAYS + _NORM_SCALARS}
    except (KeyError, ValueError, OSError, EOFError) as exc:
        raise CorruptCheckpointError(
            f"{path}: not the normalisation statistics as plain arrays "
            f"({', '.join(_NORM_ARRAYS + _NORM_SCALARS)}): {type(exc).__name__}: {exc}"
        ) from None
    for k, v in out.items():
        if not np.all(np.isfinite(v)):
            raise CorruptCheckpointError(f"{path}: {k} must be finite")
    if np.any(out["obs_var"] < 0) or np.any(out["ret_var"] < 0):
        raise CorruptCheckpointError(f"{path}: a variance is negative")
    for k in _NORM_SCALARS:
        out[k] = bool(out[k]) if k.startswith("norm_") else float(out[k])
    return out


def _pid_alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OSError):
        return True  # another user's process, or no way to tell: keep its files
    return True


def remove_stale_temporaries(*dirs: str | Path) -> list[Path]:
    """Remove the temporary files and directories (``.<name>.tmp-<pid>[-<hex>|.npz]``) in ``dirs``
    whose writing process is dead (killed mid-write); returns what was removed."""
    removed = []
    for d in map(Path, dirs):
        if not d.is_dir():
            continue
        for p in d.iterdir():
            m = _TEMPORARY.match(p.name)
            if m is None or _pid_alive(int(m.group(1))):
                continue
            if p.is_dir() and not p.is_symlink():
                shutil.rmtree(p, ignore_errors=True)
            else:
                p.unlink(missing_ok=True)
            removed.append(p)
    if removed:
        names = ", ".join(str(p) for p in removed)
        print(f"removed temporaries of dead processes: {names}", file=sys.stderr)
    return removed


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
            write_normalization(tmp / NORMALIZATION, vecnormalize)
        files = {p.name: sha256_file(p) for p in sorted(tmp.iterdir())}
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
    if _OLD_NORMALIZATION in files or (path / _OLD_NORMALIZATION).exists():
        raise CorruptCheckpointError(
            f"checkpoint {path} holds {_OLD_NORMALIZATION}, a pickle, which is never loaded: the "
            f"normalisation statistics are read only from {NORMALIZATION} (plain arrays). It was "
            "written by an older transboat-gym or changed by someone; retrain, or delete this "
            "checkpoint directory to resume from the previous one"
        )
    bad = first_mismatch(path, files)
    if bad is not None and bad[1] == "missing":
        raise CorruptCheckpointError(f"checkpoint {path}: {bad[0]} is missing")
    if bad is not None:
        raise CorruptCheckpointError(
            f"checkpoint {path}: {bad[0]} does not match its checksum (truncated or changed); "
            "delete this checkpoint directory to resume from the previous one"
        )
    return state
