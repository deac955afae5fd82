"""Reading identification logs from disk, and checking any log before it is fitted.

A log is a ``dict`` of 1-D float arrays with the columns of :data:`.manoeuvres.COLUMNS`
(``t, x, y, psi, u, v, r, f1, f2, f3, f4, l``, SI units). :func:`read_log` reads it from:

* a CSV table (``.csv`` whose first line names the columns) or a Parquet file (``.parquet``,
  ``.pq``) with those columns, ``u, v, r`` optional: if any of the three is absent, all three
  are estimated from the poses by :func:`.manoeuvres.estimate_velocities` (Savitzky-Golay);
* an OptiTrack Motive CSV export (detected by its ``Format Version`` first line), read by
  :func:`.motive.read_motive_csv`. Its constant thruster commands and expansion come, first
  found first used, from the arguments (the CLI's ``--commands``/``--expansion``), a sidecar
  JSON beside the take (same stem, ``.json``: ``{"commands": [a, b, c, d], "l": 0.2}``, either
  key optional), or the folder names ``PWM1_a_PWM2_b_PWM3_c_PWM4_d`` and ``Extension_<cm>``;
* the hardware backend's log, JSON lines (``.jsonl``; schema in ``docs/design/sysid.md``):
  an optional header object ``{"format": "transboat-log", "version": 1, ...}``, then one
  object per sample with the keys ``t, x, y, psi, f, l`` (``f`` the list of the four applied
  thruster forces [N]; ``f1 .. f4`` accepted instead) and optionally ``u, v, r``. A last line
  without its newline that is not a JSON object (a write a crash cut short) is skipped with a
  warning naming the file and line; a bad line anywhere else is an error.

Files are UTF-8 (a leading byte-order mark dropped; CSV cells may be quoted as spreadsheet
tools write them); a byte that is not UTF-8 is a ``ValueError`` naming the file and line.

:func:`validate_log` is what every log passes through before a fit: a missing column,
non-numeric or non-finite values, unequal lengths, time that does not increase and a log too
short to identify anything are each a ``ValueError`` naming the log (its file), the column and
the row.
"""

from __future__ import annotations

import csv
import io
import json
import os
import warnings
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..files import atomic_write
from ..validation import decode_text, read_file_bytes, read_text_file
from .manoeuvres import COLUMNS, estimate_velocities
from .motive import read_motive_csv

__all__ = [
    "EVENTS_SUFFIX",
    "HARDWARE_FORMAT",
    "MIN_SAMPLES",
    "OPTIONAL_COLUMNS",
    "decimate",
    "read_log",
    "sidecar_path",
    "validate_log",
    "write_log",
]

#: Fewest rows a log may have (and at least 1 s of data for the velocity smoother).
MIN_SAMPLES = 10
#: Columns a file may omit (estimated from the poses then).
OPTIONAL_COLUMNS: tuple[str, ...] = ("u", "v", "r")
#: The ``format`` of the hardware backend's JSON-lines header.
HARDWARE_FORMAT = "transboat-log"
_HARDWARE_VERSIONS = (1,)
#: The hardware backend writes its frames and faults beside the samples, ``<name>.events.jsonl``:
#: not a log to identify from (folders are searched without them).
EVENTS_SUFFIX = ".events.jsonl"
_VEL = ("u", "v", "r")


def validate_log(log: Any, name: str, l: float | None = None) -> dict[str, np.ndarray]:
    """The log's columns as float arrays, or a ``ValueError`` naming ``name``, column and row.

    ``l``: when given, every row's ``l`` must equal it (to 1e-6 m).
    """
    if not isinstance(log, Mapping):
        raise ValueError(f"log {name} must be a mapping of columns, got {type(log).__name__}")
    missing = [c for c in COLUMNS if c not in log]
    if missing:
        raise ValueError(f"log {name} lacks column(s) {', '.join(missing)}")
    cols = {}
    for c in COLUMNS:
        try:
            arr = np.asarray(log[c], dtype=np.float64)
        except (TypeError, ValueError):
            raise ValueError(f"log {name}: column {c} is not numeric") from None
        if arr.ndim != 1:
            raise ValueError(f"log {name}: column {c} must be 1-D, got shape {arr.shape}")
        cols[c] = arr
    n = len(cols["t"])
    for c, arr in cols.items():
        if len(arr) != n:
            raise ValueError(f"log {name}: column {c} has {len(arr)} rows, column t has {n}")
    if n < MIN_SAMPLES:
        raise ValueError(f"log {name} is too short: {n} rows, at least {MIN_SAMPLES} needed")
    for c, arr in cols.items():
        bad = np.flatnonzero(~np.isfinite(arr))
        if bad.size:
            raise ValueError(
                f"log {name}: column {c} is not finite ({arr[bad[0]]}) at row {bad[0]}"
            )
    back = np.flatnonzero(np.diff(cols["t"]) <= 0.0)
    if back.size:
        k = int(back[0]) + 1
        raise ValueError(f"log {name}: time is not increasing at row {k} (t = {cols['t'][k]} s)")
    if l is not None:
        off = np.flatnonzero(np.abs(cols["l"] - l) > 1e-6)
        if off.size:
            raise ValueError(
                f"log {name}: column l is {cols['l'][off[0]]} m at row {off[0]}, "
                f"but the logs are fitted at l = {l} m"
            )
    return cols


def _complete(cols: dict[str, np.ndarray], name: str) -> dict[str, np.ndarray]:
    """Validate a table read from a file; estimate ``u, v, r`` if any of them is absent."""
    absent = [c for c in COLUMNS if c not in cols]
    required = [c for c in absent if c not in OPTIONAL_COLUMNS]
    if required:
        raise ValueError(f"log {name} lacks column(s) {', '.join(required)}")
    if absent:
        n = len(next(iter(cols.values())))
        full = {**cols, **{c: np.zeros(n) for c in _VEL}}
        validate_log(full, name)  # poses and time first: the smoother needs them sound
        try:
            cols = estimate_velocities(full)
        except ValueError as e:
            raise ValueError(f"log {name}: {e}") from None
    out = validate_log(cols, name)
    return {c: out[c] for c in COLUMNS}


def _read_table_csv(path: Path) -> dict[str, np.ndarray]:
    text = read_text_file(path, "log", "a CSV table of the columns " + ", ".join(COLUMNS))
    reader = csv.reader(io.StringIO(text, newline=""))
    header = next(reader, None)
    if header is None:
        raise ValueError(f"log {path} is empty; expected a header line naming the columns")
    names = [h.strip() for h in header]
    dup = sorted({h for h in names if names.count(h) > 1})
    if dup:
        raise ValueError(f"log {path}: column(s) {', '.join(dup)} appear twice in the header")
    rows: list[list[float]] = []
    for cells in reader:
        i = reader.line_num
        if not "".join(cells).strip():
            continue
        if len(cells) != len(names):
            raise ValueError(
                f"log {path}: line {i} (row {len(rows)}) has {len(cells)} values, "
                f"the header {len(names)}"
            )
        try:
            rows.append([float(c) if c.strip() else np.nan for c in cells])
        except ValueError:
            bad = next(j for j, c in enumerate(cells) if not _is_float(c))
            raise ValueError(
                f"log {path}: column {names[bad]} is not numeric ({cells[bad]!r}) "
                f"at row {len(rows)} (line {i})"
            ) from None
    data = np.asarray(rows, dtype=np.float64).reshape(len(rows), len(names))
    return {n: data[:, j] for j, n in enumerate(names) if n in COLUMNS}


def _is_float(cell: str) -> bool:
    try:
        float(cell)
    except ValueError:
        return not cell.strip()
    return True


def _read_parquet(path: Path) -> dict[str, np.ndarray]:
    try:
        import pyarrow.parquet as pq
    except ImportError:  # pragma: no cover - the sysid extra installs it
        raise ValueError(
            f"log {path}: reading Parquet needs pyarrow (pip install transboat-gym[sysid])"
        ) from None
    try:
        table = pq.read_table(path)
    except Exception as e:  # pyarrow raises its own error types for corrupt files
        raise ValueError(f"log {path}: not a readable Parquet file ({e})") from None
    out = {}
    for c in table.column_names:
        if c in COLUMNS:
            try:
                out[c] = table.column(c).to_numpy(zero_copy_only=False).astype(np.float64)
            except (TypeError, ValueError):
                raise ValueError(f"log {path}: column {c} is not numeric") from None
    return out


def _hardware_lines(path: Path) -> Iterator[tuple[int, dict[str, Any]]]:
    """``(line number, object)`` of each non-blank line of a hardware log.

    The writer ends every line with a newline in the same ``os.write``, so a last line without
    one that is not a JSON object is a write a crash cut short: skipped with a warning naming
    the file and line (``docs/hardware-protocol.md``). Any other bad line, a finished last
    line too, is corruption: a ``ValueError`` naming the file and line.
    """
    expected = "JSON lines of the hardware backend's log"
    data = read_file_bytes(path, "log", expected)
    body, newline, tail = data.rpartition(b"\n")
    lines = decode_text(body + newline, path, "log", expected).split("\n")[:-1]
    for i, line in enumerate(lines, start=1):
        if not line.strip():
            continue
        try:
            obj = json.loads(line)
        except json.JSONDecodeError as e:
            raise ValueError(f"log {path}: line {i} is not JSON ({e.msg})") from None
        if not isinstance(obj, dict):
            raise ValueError(f"log {path}: line {i} is not a JSON object")
        yield i, obj
    if tail.strip():
        last = _finished_object(tail if lines else tail.removeprefix(b"\xef\xbb\xbf"))
        if last is None:
            warnings.warn(
                f"log {path}: line {len(lines) + 1} is torn (the last line, without its "
                "newline, is not a JSON object: a crash cut the write short); skipped, the "
                "lines before it stand",
                stacklevel=3,
            )
        else:
            yield len(lines) + 1, last


def _finished_object(raw: bytes) -> dict[str, Any] | None:
    """The JSON object ``raw`` holds, or ``None`` if it holds none (a torn write)."""
    try:
        obj = json.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError):
        return None
    return obj if isinstance(obj, dict) else None


def _read_hardware(path: Path) -> dict[str, np.ndarray]:
    rows: list[dict[str, Any]] = []
    for i, obj in _hardware_lines(path):
        if "format" in obj:
            if obj["format"] != HARDWARE_FORMAT or obj.get("version") not in (_HARDWARE_VERSIONS):
                raise ValueError(
                    f"log {path}: line {i}: unsupported header {obj.get('format')!r} "
                    f"version {obj.get('version')!r} (expected {HARDWARE_FORMAT!r} "
                    f"version {_HARDWARE_VERSIONS[-1]})"
                )
            continue
        if "f" in obj:
            f = obj.pop("f")
            if not (isinstance(f, Sequence) and len(f) == 4):
                raise ValueError(
                    f"log {path}: line {i} (row {len(rows)}): f must list 4 forces, got {f!r}"
                )
            obj.update({f"f{j + 1}": f[j] for j in range(4)})
        rows.append(obj)
    if not rows:
        raise ValueError(f"log {path} holds no sample")
    out: dict[str, np.ndarray] = {}
    for c in COLUMNS:
        have = [c in r for r in rows]
        if not any(have):
            continue
        if not all(have):
            k = have.index(False)
            raise ValueError(f"log {path}: column {c} is missing at row {k}")
        try:
            out[c] = np.array([np.nan if r[c] is None else r[c] for r in rows], dtype=np.float64)
        except (TypeError, ValueError):
            raise ValueError(f"log {path}: column {c} is not numeric") from None
    return out


def sidecar_path(path: str | os.PathLike[str]) -> Path:
    """The sidecar of a Motive take: the same name with ``.json`` (``Take 001.json``)."""
    return Path(path).with_suffix(".json")


def _read_sidecar(path: Path) -> dict[str, Any]:
    side = sidecar_path(path)
    if not side.exists():
        return {}
    text = read_text_file(side, "sidecar", 'a JSON object {"commands": [a, b, c, d], "l": L}')
    try:
        data = json.loads(text)
    except json.JSONDecodeError as e:
        raise ValueError(f"sidecar {side}: not readable JSON ({e})") from None
    if not isinstance(data, dict) or set(data) - {"commands", "l"}:
        raise ValueError(f"sidecar {side}: expected an object with keys 'commands' and/or 'l'")
    return data


def _is_motive(path: Path) -> bool:
    with open(path, "rb") as fh:
        first = fh.readline(4096).removeprefix(b"\xef\xbb\xbf").lstrip(b'"')
    return first.startswith(b"Format Version")


def read_log(
    path: str | os.PathLike[str],
    *,
    commands: Sequence[int] | None = None,
    l: float | None = None,
) -> dict[str, np.ndarray]:
    """Read one log file (format by content and suffix; see the module docstring).

    Args:
        path: ``.csv`` (a column table or a Motive export), ``.parquet``/``.pq``, ``.jsonl``.
        commands: a Motive take's four board commands (overrides sidecar and folder name).
        l: a Motive take's expansion [m] (overrides sidecar and folder name); for the other
            formats the ``l`` column is the truth and this must be ``None``.

    Returns:
        A validated log with the columns of :data:`.manoeuvres.COLUMNS`, in that order.
    """
    path = Path(path)
    if path.is_dir():
        raise ValueError(
            f"log {path} is a directory; expected a log file (.csv, .parquet, .pq, .jsonl); "
            "transboat-sysid searches folders for them"
        )
    if not path.is_file():
        raise ValueError(f"log {path}: no such file")
    if path.name.endswith(EVENTS_SUFFIX):
        samples = path.with_name(path.name[: -len(EVENTS_SUFFIX)] + ".jsonl")
        raise ValueError(
            f"log {path} is the events file of a run; pass the samples file beside it, {samples}"
        )
    suffix = path.suffix.lower()
    if suffix == ".csv" and _is_motive(path):
        side = _read_sidecar(path)
        cmds = commands if commands is not None else side.get("commands")
        ext = l if l is not None else side.get("l")
        log = read_motive_csv(path, commands=cmds, l=ext)
        return {c: v for c, v in validate_log(log, str(path)).items()}
    if commands is not None or l is not None:
        raise ValueError(
            f"log {path}: commands and expansion are read from its columns "
            "(they can be given only for Motive exports)"
        )
    if suffix == ".csv":
        cols = _read_table_csv(path)
    elif suffix in (".parquet", ".pq"):
        cols = _read_parquet(path)
    elif suffix == ".jsonl":
        cols = _read_hardware(path)
    else:
        raise ValueError(
            f"log {path}: unknown format {suffix!r}; valid ones are: .csv, .parquet, .pq, .jsonl"
        )
    return _complete(cols, str(path))


def decimate(log: Mapping[str, Any], rate_hz: float | None) -> dict[str, np.ndarray]:
    """Every ``k``-th row of a log, ``k = round(log rate / rate_hz)`` (>= 1; ``None``: all).

    The velocities are already smoothed (:func:`.manoeuvres.estimate_velocities`), so keeping
    fewer rows loses little; the fit simulates on the rows' step, so it runs ``k`` times faster.
    """
    out = {k: np.asarray(v, dtype=np.float64) for k, v in log.items()}
    if rate_hz is None:
        return out
    if not (np.isfinite(rate_hz) and rate_hz > 0):
        raise ValueError(f"rate_hz must be > 0 Hz, got {rate_hz}")
    t = out["t"]
    k = max(1, round(float(np.median(np.diff(t))) ** -1 / rate_hz)) if len(t) > 1 else 1
    return {c: v[::k] for c, v in out.items()}


def write_log(log: Mapping[str, Any], path: str | os.PathLike[str]) -> None:
    """Write a log as a column table (``.csv``), Parquet or hardware JSON lines, atomically."""
    path = Path(path)
    cols = validate_log(log, str(path))
    suffix = path.suffix.lower()
    if suffix == ".csv":
        data = np.stack([cols[c] for c in COLUMNS], axis=-1)

        def write(tmp: Path) -> None:
            with open(tmp, "w", encoding="utf-8") as fh:
                fh.write(",".join(COLUMNS) + "\n")
                for row in data:
                    fh.write(",".join(repr(float(x)) for x in row) + "\n")

    elif suffix in (".parquet", ".pq"):
        import pyarrow as pa
        import pyarrow.parquet as pq

        def write(tmp: Path) -> None:
            pq.write_table(pa.table({c: cols[c] for c in COLUMNS}), tmp)

    elif suffix == ".jsonl":

        def write(tmp: Path) -> None:
            with open(tmp, "w", encoding="utf-8") as fh:
                fh.write(json.dumps({"format": HARDWARE_FORMAT, "version": 1}) + "\n")
                for k in range(len(cols["t"])):
                    row = {c: float(cols[c][k]) for c in COLUMNS if not c.startswith("f")}
                    row["f"] = [float(cols[f"f{j}"][k]) for j in range(1, 5)]
                    fh.write(json.dumps(row) + "\n")

    else:
        raise ValueError(f"log {path}: unknown format {suffix!r}; valid: .csv, .parquet, .jsonl")
    atomic_write(path, write)
