"""Locate and read the real TransBoat data set (``shared/data/transboat-lab``).

The data are the paper's authors' own recordings (dynamometer tables of the four thrusters and
150 OptiTrack takes). They are never copied into this package: tests, benchmarks and the
calibration tools read them from where they lie, found by :func:`find_lab_data`:

1. the environment variable ``TRANSBOAT_LAB_DATA`` (a folder holding the two archives), else
2. ``shared/data/transboat-lab`` beside the working directory or any of its parents, or beside
   this package's checkout.

Everything returns ``None`` / raises :class:`LabDataMissing` where the data are absent, so a test
can skip with a clear reason.
"""

from __future__ import annotations

import lzma
import os
import tarfile
from collections.abc import Iterator
from pathlib import Path

from .validation import decode_text

__all__ = ["LabDataMissing", "extract_lab_archive", "find_lab_data", "iter_thruster_csv"]

_ENV = "TRANSBOAT_LAB_DATA"
_REL = Path("shared") / "data" / "transboat-lab"
THRUSTER_ARCHIVE = "thrusters.tar.xz"
USV_ARCHIVE = "usv-logs.tar.xz"


class LabDataMissing(FileNotFoundError):
    """The real data set is not on this machine (a test should skip, not fail)."""


def find_lab_data() -> Path | None:
    """The folder holding ``thrusters.tar.xz`` and ``usv-logs.tar.xz``, or ``None``."""
    env = os.environ.get(_ENV)
    if env:
        p = Path(env)
        return p if (p / THRUSTER_ARCHIVE).exists() or (p / USV_ARCHIVE).exists() else None
    starts = [Path.cwd(), Path(__file__).resolve().parent]
    for start in starts:
        for base in (start, *start.parents):
            cand = base / _REL
            if (cand / THRUSTER_ARCHIVE).exists() or (cand / USV_ARCHIVE).exists():
                return cand
    return None


def _archive(name: str) -> Path:
    root = find_lab_data()
    env = os.environ.get(_ENV)
    if env and (root is None or not (root / name).exists()):
        raise LabDataMissing(f"{_ENV}={env} holds no {name}; set it to the folder holding it")
    if root is None or not (root / name).exists():
        raise LabDataMissing(
            f"the TransBoat lab data ({name}) were not found: set {_ENV} or place "
            f"shared/data/transboat-lab beside the checkout"
        )
    return root / name


def iter_thruster_csv() -> Iterator[tuple[int, int, str]]:
    """Yield ``(thruster, run, csv_text)`` for every dynamometer run, read from the archive."""
    src = _archive(THRUSTER_ARCHIVE)
    with _open_archive(src) as tar:
        for member in sorted(_members(tar, src), key=lambda m: m.name):
            parts = Path(member.name).parts
            if not member.isfile() or not member.name.endswith(".csv") or "Thruster" not in parts:
                continue
            thruster = int(parts[parts.index("Thruster") + 1])
            run = int(Path(member.name).stem.rsplit("_", 1)[-1])
            fh = tar.extractfile(member)
            assert fh is not None
            where = f"{src}: {member.name}"
            yield thruster, run, decode_text(fh.read(), where, "thruster table", "UTF-8 CSV")


def _open_archive(src: Path) -> tarfile.TarFile:
    try:
        return tarfile.open(src, "r:xz")
    except (tarfile.TarError, lzma.LZMAError, EOFError) as exc:
        raise ValueError(f"{src} is not a readable .tar.xz archive ({exc})") from None


def _members(tar: tarfile.TarFile, src: Path) -> list[tarfile.TarInfo]:
    try:
        return tar.getmembers()
    except (tarfile.TarError, lzma.LZMAError, EOFError) as exc:
        raise ValueError(f"{src} is not a readable .tar.xz archive ({exc})") from None


def extract_lab_archive(
    name: str = USV_ARCHIVE, dest: str | os.PathLike[str] | None = None
) -> Path:
    """Extract an archive once into a cache folder and return the folder holding ``Data/``.

    The cache defaults to ``$XDG_CACHE_HOME/transboat-gym/<archive>`` (``~/.cache``); a marker
    file written last makes an interrupted extraction start again rather than leave half a tree.
    """
    src = _archive(name)
    base = (
        Path(dest)
        if dest is not None
        else Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "transboat-gym"
    )
    out = base / name.split(".")[0]
    marker = out / ".complete"
    stamp = f"{src.stat().st_size}:{int(src.stat().st_mtime)}"
    if marker.exists() and marker.read_text() == stamp:
        return out
    out.mkdir(parents=True, exist_ok=True)
    with _open_archive(src) as tar:
        try:
            tar.extractall(out, filter="data")
        except (tarfile.TarError, lzma.LZMAError, EOFError) as exc:
            raise ValueError(f"{src} is not a readable .tar.xz archive ({exc})") from None
    marker.write_text(stamp)
    return out
