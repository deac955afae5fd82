"""Log I/O and input checks (:mod:`transboat_gym.sysid.logs`)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from transboat_gym.dynamics.params import PAPER_PARAMS
from transboat_gym.sysid import COLUMNS, read_log, synthetic_log, write_log
from transboat_gym.sysid.logs import decimate, sidecar_path

from .test_motive import take_dir, write_take


@pytest.fixture(scope="module")
def log():
    return synthetic_log(PAPER_PARAMS, 0.2, "circle", 3.0)


@pytest.mark.parametrize("suffix", [".csv", ".parquet", ".jsonl"])
def test_round_trip_through_every_format(tmp_path, log, suffix):
    path = tmp_path / f"run{suffix}"
    write_log(log, path)
    back = read_log(path)
    assert tuple(back) == COLUMNS
    for c in COLUMNS:
        np.testing.assert_array_equal(back[c], log[c], err_msg=c)
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # temp file renamed


@pytest.mark.parametrize("suffix", [".csv", ".parquet", ".jsonl"])
def test_missing_velocities_are_estimated_by_the_smoother(tmp_path, log, suffix):
    path = tmp_path / f"poses{suffix}"
    write_log(log, path)
    if suffix == ".csv":
        lines = path.read_text().splitlines()
        keep = [i for i, c in enumerate(COLUMNS) if c not in ("u", "v", "r")]
        path.write_text(
            "\n".join(",".join(line.split(",")[i] for i in keep) for line in lines) + "\n"
        )
    elif suffix == ".parquet":
        import pyarrow.parquet as pq

        pq.write_table(pq.read_table(path).drop(["u", "v", "r"]), path)
    else:
        rows = [json.loads(x) for x in path.read_text().splitlines()]
        for r in rows[1:]:
            del r["u"], r["v"], r["r"]
        path.write_text("\n".join(json.dumps(r) for r in rows) + "\n")
    back = read_log(path)
    inner = slice(20, -20)  # away from the smoother's end windows
    for c in ("u", "v", "r"):
        np.testing.assert_allclose(back[c][inner], log[c][inner], atol=2e-3, err_msg=c)
    assert np.array_equal(back["x"], log["x"])


def _csv(tmp_path, log, spoil=None, name="bad.csv"):
    path = tmp_path / name
    write_log(log, path)
    if spoil is not None:
        lines = path.read_text().splitlines()
        spoil(lines)
        path.write_text("\n".join(lines) + "\n")
    return path


def _cell(lines, row, col, value):
    cells = lines[row + 1].split(",")
    cells[COLUMNS.index(col)] = value
    lines[row + 1] = ",".join(cells)


@pytest.mark.parametrize(
    ("spoil", "match"),
    [
        (
            lambda ls: ls.__setitem__(0, ls[0].replace(",f3", ",g3")),
            r"bad\.csv lacks column\(s\) f3",
        ),
        (lambda ls: _cell(ls, 12, "t", "0.0"), r"bad\.csv: time is not increasing at row 12"),
        (lambda ls: _cell(ls, 30, "psi", "nan"), r"bad\.csv: column psi is not finite .* row 30"),
        (lambda ls: _cell(ls, 31, "x", ""), r"bad\.csv: column x is not finite .* row 31"),
        (lambda ls: _cell(ls, 7, "f2", "fast"), r"bad\.csv: column f2 is not numeric .* row 7"),
        (lambda ls: ls.__setitem__(slice(6, None), []), r"bad\.csv is too short: 5 rows"),
        (lambda ls: ls.__setitem__(3, "1,2"), r"bad\.csv: line 4 \(row 2\) has 2 values"),
    ],
    ids=["missing-column", "time", "nan", "empty-cell", "text", "short", "ragged"],
)
def test_bad_table_names_the_file_column_and_row(tmp_path, log, spoil, match):
    with pytest.raises(ValueError, match=match):
        read_log(_csv(tmp_path, log, spoil))


def test_bad_hardware_log_names_the_line(tmp_path, log):
    path = tmp_path / "hw.jsonl"
    write_log(log, path)
    lines = path.read_text().splitlines()
    lines[5] = "{not json"
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(ValueError, match=r"hw\.jsonl: line 6 is not JSON"):
        read_log(path)
    lines[0] = json.dumps({"format": "transboat-log", "version": 7})
    lines[5] = lines[6]
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(ValueError, match=r"hw\.jsonl: line 1: unsupported header"):
        read_log(path)


def test_unknown_format_and_missing_file(tmp_path):
    with pytest.raises(ValueError, match="no such file"):
        read_log(tmp_path / "nope.csv")
    (tmp_path / "run.txt").write_text("t,x\n")
    with pytest.raises(ValueError, match=r"unknown format '\.txt'; valid ones are"):
        read_log(tmp_path / "run.txt")


def test_motive_commands_from_arguments_sidecar_and_folder(tmp_path):
    t = np.arange(241) / 120.0
    take = write_take(take_dir(tmp_path) / "Take 001.csv", t, 0.2 * t, 0 * t, 0 * t)
    from_folder = read_log(take)
    assert from_folder["l"][0] == 0.2 and from_folder["f2"][0] > 0
    sidecar_path(take).write_text(json.dumps({"commands": [0, 0, 0, 0], "l": 0.3}))
    from_sidecar = read_log(take)
    assert from_sidecar["l"][0] == 0.3 and from_sidecar["f2"][0] == 0.0
    given = read_log(take, commands=(0, 60, 0, 0), l=0.4)
    assert given["l"][0] == 0.4 and given["f2"][0] > 0 and given["f4"][0] == 0.0
    sidecar_path(take).write_text(json.dumps({"pwm": [1, 2, 3, 4]}))
    with pytest.raises(ValueError, match=r"sidecar .*Take 001\.json"):
        read_log(take)


def test_commands_only_for_motive(tmp_path, log):
    with pytest.raises(ValueError, match="only for Motive exports"):
        read_log(_csv(tmp_path, log, name="ok.csv"), commands=(0, 60, 0, 60))


def test_decimate_keeps_every_kth_row(log):
    d = decimate(log, 30.0)
    np.testing.assert_array_equal(d["t"], log["t"][::4])
    assert decimate(log, None)["t"].size == log["t"].size
