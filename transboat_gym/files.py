"""Files written atomically: a reader sees the old file or the new one, never half of one.

Each writer writes a temporary file (or directory) beside the target, named ``.<name>.*`` so that
listings that look for the target's pattern skip it, flushes it to disk and moves it into place
with ``os.replace``; a failure removes the temporary and leaves the target as it was. Written
files get the usual mode (``0o666`` less the umask), as ``open`` would give them.

* :func:`atomic_write_bytes`, :func:`atomic_write_text`: the content in hand;
* :func:`atomic_write`: a callback writes the temporary path (``Figure.savefig``, a zip or
  Parquet writer, SB3's ``model.save``); the temporary keeps the target's suffix, which such
  writers read the format from;
* :func:`atomic_write_dir`: a callback fills a temporary directory (a checkpoint), which then
  replaces the target directory.
"""

from __future__ import annotations

import hashlib
import os
import secrets
import shutil
import tempfile
from collections.abc import Callable, Mapping
from pathlib import Path

__all__ = [
    "atomic_write",
    "atomic_write_bytes",
    "atomic_write_dir",
    "atomic_write_text",
    "first_mismatch",
    "sha256_file",
]

_UMASK = os.umask(0o022)
os.umask(_UMASK)


def _fsync(path: str | os.PathLike[str]) -> None:
    with open(path, "rb") as fh:
        os.fsync(fh.fileno())


def atomic_write(path: str | os.PathLike[str], write: Callable[[Path], object]) -> Path:
    """Write ``path`` atomically through ``write(tmp)``, which must write the file ``tmp`` (a
    temporary path beside ``path``, with its suffix); returns ``path`` as a ``Path``."""
    path = Path(path)
    fd, name = tempfile.mkstemp(
        prefix=f".{path.stem}.", suffix=f".tmp{path.suffix}", dir=path.parent
    )
    os.close(fd)
    tmp = Path(name)
    try:
        os.chmod(tmp, 0o666 & ~_UMASK)  # mkstemp makes 0600; keep the files' usual mode
        write(tmp)
        _fsync(tmp)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically; returns ``path`` as a ``Path``."""
    return atomic_write(path, lambda tmp: tmp.write_bytes(data))


def atomic_write_text(path: str | os.PathLike[str], text: str, encoding: str = "utf-8") -> Path:
    """Write ``text`` to ``path`` atomically (``encoding``, UTF-8 by default); returns ``path``."""
    return atomic_write_bytes(path, text.encode(encoding))


def atomic_write_dir(path: str | os.PathLike[str], write: Callable[[Path], object]) -> Path:
    """Replace the directory ``path`` atomically by what ``write(tmp)`` puts in ``tmp``, a
    directory beside ``path`` that does not exist yet (``write`` creates it, or the writer it
    calls does); an old ``path`` is removed just before the new one is moved into place."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}-{secrets.token_hex(4)}")
    try:
        write(tmp)
        if not tmp.is_dir():
            raise ValueError(f"atomic_write_dir: the writer left no directory at {tmp}")
        if path.exists():  # os.replace cannot move a directory onto a non-empty one
            shutil.rmtree(path)
        os.replace(tmp, path)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return path


def sha256_file(path: str | os.PathLike[str]) -> str:
    """The SHA-256 hex digest of the file ``path``, read in 1 MiB chunks."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def first_mismatch(
    directory: str | os.PathLike[str], digests: Mapping[str, str]
) -> tuple[str, str] | None:
    """The first file named in ``digests`` (name -> SHA-256 hex) that is not as listed under
    ``directory``: ``(name, "missing")`` or ``(name, "changed")``; ``None`` when all match.
    Callers raise their own error (a checkpoint's, a bundle's) naming the file."""
    for name, digest in digests.items():
        f = Path(directory) / name
        if not f.is_file():
            return name, "missing"
        if sha256_file(f) != digest:
            return name, "changed"
    return None
