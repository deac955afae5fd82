"""One run at a time in an ``--out`` folder: an OS lock that dies with the process holding it.

:func:`hold` takes an exclusive ``flock`` on the folder itself (nothing is written to take it)
and, once held, writes :data:`HOLDER` (the holder's pid, host, command line and start time) so
that a second run can name who holds the folder. The kernel releases the lock when the holding
process ends, however it ends (``kill -9`` too), so a lock left by a dead run never blocks: its
stale :data:`HOLDER` file is overwritten by the next run, and removed when a run ends. Writing
:data:`HOLDER` is also the check that the folder is writable, before any episode runs. Where
the OS has no ``fcntl`` (Windows) no lock is taken.
"""

from __future__ import annotations

import json
import os
import socket
import sys
import time
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path

from transboat_gym.files import atomic_write_text

try:
    import fcntl
except ImportError:  # Windows
    fcntl = None  # type: ignore[assignment]

__all__ = ["HOLDER", "hold"]

#: the file in the folder that names the run holding it
HOLDER = ".transboat-bench.lock"


def _holder_text(path: Path) -> str:
    try:
        info = json.loads((path / HOLDER).read_text(encoding="utf-8"))
        return (
            f"pid {info['pid']} on {info['host']}, started {info['started']}: "
            f"{' '.join(info['command'])}"
        )
    except (OSError, ValueError, KeyError, TypeError):
        return "it has not written its name yet"


def _create(path: Path, out: str) -> None:
    if path.exists() and not path.is_dir():
        raise ValueError(f"--out {out!r} exists and is not a directory")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ValueError(
            f"--out {out!r} cannot be created ({exc.strerror}); choose a folder you can write"
        ) from None


@contextmanager
def hold(out: str | None, command: Sequence[str] = ()) -> Iterator[None]:
    """Hold the folder ``out`` (created if missing) for the ``with`` block; ``None``: no folder,
    nothing to hold. ``ValueError`` (nothing written) if another run holds it or it is not
    writable; ``command`` is what :data:`HOLDER` names (default ``sys.argv``)."""
    if out is None:
        yield
        return
    path = Path(out)
    _create(path, out)
    fd = os.open(path, os.O_RDONLY)
    try:
        if fcntl is not None:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                raise ValueError(
                    f"--out {out!r} is in use by another transboat-bench run "
                    f"({_holder_text(path)}); wait for it to end or choose another --out "
                    "(nothing was written)"
                ) from None
            except OSError:  # a file system without locks (some network mounts): run unlocked
                pass
        info = {
            "pid": os.getpid(),
            "host": socket.gethostname(),
            "command": list(command or sys.argv),
            "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        }
        try:
            atomic_write_text(path / HOLDER, json.dumps(info) + "\n")
        except OSError as exc:
            raise ValueError(
                f"--out {out!r} is not writable ({exc.strerror}); choose a folder you can write "
                "(nothing was run)"
            ) from None
        try:
            yield
        finally:
            (path / HOLDER).unlink(missing_ok=True)
    finally:
        os.close(fd)  # releases the lock
