"""Log files as tools write them and as crashes leave them (issue 15): a byte-order mark or a
quoted header in a CSV, bytes that are not UTF-8, a hardware log torn by a crash, and an
``--out`` that cannot be written."""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest

from transboat_gym.dynamics.params import PAPER_PARAMS
from transboat_gym.sysid import COLUMNS, read_log, synthetic_log, write_log
from transboat_gym.sysid import cli as sysid_cli
from transboat_gym.sysid.logs import sidecar_path

from .test_motive import HEADER, take_dir, write_take


@pytest.fixture(scope="module")
def log():
    return synthetic_log(PAPER_PARAMS, 0.2, "circle", 3.0)


def _same(a, b):
    assert tuple(a) == COLUMNS
    for c in COLUMNS:
        np.testing.assert_array_equal(a[c], b[c], err_msg=c)


# ---------------------------------------------------------------- CSV column tables


def test_a_csv_with_a_byte_order_mark_is_read(tmp_path, log):
    path = tmp_path / "run.csv"
    write_log(log, path)
    path.write_bytes(b"\xef\xbb\xbf" + path.read_bytes())
    _same(read_log(path), log)


def test_a_csv_with_a_quoted_header_and_quoted_cells_is_read(tmp_path, log):
    path = tmp_path / "run.csv"
    write_log(log, path)
    lines = path.read_text().splitlines()
    lines[0] = ",".join(f'"{c}"' for c in lines[0].split(","))
    lines[5] = ",".join(f'"{c}"' for c in lines[5].split(","))  # a spreadsheet's quoting
    path.write_text("\r\n".join(lines) + "\r\n")
    _same(read_log(path), log)


def test_a_binary_csv_names_the_file_line_and_byte(tmp_path, log):
    path = tmp_path / "run.csv"
    write_log(log, path)
    lines = path.read_bytes().split(b"\n")
    lines[3] = b"\xff\xfe" + lines[3]
    path.write_bytes(b"\n".join(lines))
    with pytest.raises(ValueError, match=r"run\.csv is not UTF-8 text \(byte 0xff at line 4"):
        read_log(path)


def test_an_empty_csv_is_named(tmp_path):
    path = tmp_path / "run.csv"
    path.write_bytes(b"")
    with pytest.raises(ValueError, match=r"run\.csv is empty; expected a header line"):
        read_log(path)


# ---------------------------------------------------------------- Motive exports


def _take(tmp_path, header=HEADER):
    t = np.arange(241) / 120.0
    return write_take(take_dir(tmp_path) / "Take 001.csv", t, 0.2 * t, 0 * t, 0 * t, header)


def test_a_motive_export_with_a_byte_order_mark_is_read_as_motive(tmp_path):
    plain = read_log(_take(tmp_path / "a"))
    path = _take(tmp_path / "b")
    path.write_bytes(b"\xef\xbb\xbf" + path.read_bytes())
    _same(read_log(path), plain)


def test_a_motive_export_with_quoted_cells_is_read(tmp_path):
    plain = read_log(_take(tmp_path / "a"))
    quoted = [",".join(f'"{c}"' if c else c for c in line.split(",")) for line in HEADER[:1]]
    quoted += HEADER[1:5]
    quoted += [",".join(f'"{c}"' if c else c for c in line.split(",")) for line in HEADER[5:]]
    _same(read_log(_take(tmp_path / "b", quoted)), plain)


def test_a_binary_motive_frame_names_the_file_and_line(tmp_path):
    path = _take(tmp_path)
    lines = path.read_bytes().split(b"\n")
    lines[20] = lines[20].replace(b".", b"\xff", 1)
    path.write_bytes(b"\n".join(lines))
    with pytest.raises(ValueError, match=r"Take 001\.csv is not UTF-8 text \(byte 0xff at line 21"):
        read_log(path)


def test_a_binary_sidecar_is_named(tmp_path):
    path = _take(tmp_path)
    sidecar_path(path).write_bytes(b'{"l": \xff}')
    with pytest.raises(ValueError, match=r"sidecar .*Take 001\.json is not UTF-8 text"):
        read_log(path)


# ---------------------------------------------------------------- hardware JSON lines


def _jsonl(tmp_path, log):
    path = tmp_path / "hw.jsonl"
    write_log(log, path)
    return path


def test_a_torn_last_line_is_skipped_with_a_warning_naming_file_and_line(tmp_path, log):
    path = _jsonl(tmp_path, log)
    n = len(path.read_text().splitlines())
    with open(path, "a", encoding="utf-8") as fh:
        fh.write('{"t": 99.0, "x": 0.1, "y"')  # the write a crash cut short
    with pytest.warns(UserWarning, match=rf"hw\.jsonl: line {n + 1} is torn .*skipped"):
        back = read_log(path)
    _same(back, log)


def test_a_bad_line_that_is_not_the_last_is_still_refused(tmp_path, log):
    path = _jsonl(tmp_path, log)
    lines = path.read_text().splitlines()
    lines[4] = lines[4][:20]
    path.write_text("\n".join(lines))  # the last line unterminated, but sound
    with pytest.raises(ValueError, match=r"hw\.jsonl: line 5 is not JSON"):
        read_log(path)


def test_a_complete_bad_last_line_is_corruption_not_a_tear(tmp_path, log):
    path = _jsonl(tmp_path, log)
    n = len(path.read_text().splitlines())
    with open(path, "a", encoding="utf-8") as fh:
        fh.write('{"t": 99.0, "x"\n')  # a newline: the writer finished this line
    with pytest.raises(ValueError, match=rf"hw\.jsonl: line {n + 1} is not JSON"):
        read_log(path)


def test_a_sound_log_reads_without_a_warning(tmp_path, log):
    path = _jsonl(tmp_path, log)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        _same(read_log(path), log)


def test_a_binary_hardware_log_names_the_file_and_line(tmp_path, log):
    path = _jsonl(tmp_path, log)
    lines = path.read_bytes().split(b"\n")
    lines[2] = lines[2].replace(b'"x"', b'"\xff"')
    path.write_bytes(b"\n".join(lines))
    with pytest.raises(
        ValueError, match=r"hw\.jsonl is not UTF-8 text \(byte 0xff at line 3, column"
    ):
        read_log(path)


def test_a_hardware_log_with_a_byte_order_mark_is_read(tmp_path, log):
    path = _jsonl(tmp_path, log)
    path.write_bytes(b"\xef\xbb\xbf" + path.read_bytes())
    _same(read_log(path), log)


def test_a_hardware_line_that_is_not_an_object_is_named(tmp_path, log):
    path = _jsonl(tmp_path, log)
    lines = path.read_text().splitlines()
    lines[3] = json.dumps([1, 2, 3])
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(ValueError, match=r"hw\.jsonl: line 4 is not a JSON object"):
        read_log(path)


# ---------------------------------------------------------------- transboat-sysid --out


@pytest.fixture
def no_fit(monkeypatch):
    def identify(*args, **kwargs):
        raise AssertionError("fitted before checking --out")

    monkeypatch.setattr(sysid_cli, "identify", identify)


def _cli_err(capsys, argv):
    assert sysid_cli.main(argv) == 2
    return capsys.readouterr().err


def test_sysid_out_a_directory_is_refused_before_any_fit(tmp_path, log, capsys, no_fit):
    run = _jsonl(tmp_path, log)
    out = tmp_path / "params"
    out.mkdir()
    err = _cli_err(capsys, [str(run), "--out", str(out)])
    assert f"--out {out} is a directory; expected the path of the parameter file" in err


def test_sysid_out_under_a_file_is_refused_before_any_fit(tmp_path, log, capsys, no_fit):
    run = _jsonl(tmp_path, log)
    out = run / "sub" / "p.json"
    err = _cli_err(capsys, [str(run), "--out", str(out)])
    assert f"--out {out}: {run} is a file, not a folder" in err


def test_sysid_plots_a_file_is_refused_before_any_fit(tmp_path, log, capsys, no_fit):
    run = _jsonl(tmp_path, log)
    err = _cli_err(capsys, [str(run), "--out", str(tmp_path / "p.json"), "--plots", str(run)])
    assert f"--plots {run} is a file; expected a folder" in err


def test_a_log_path_that_is_a_directory_is_named_as_one(tmp_path):
    folder = tmp_path / "run.csv"
    folder.mkdir()
    with pytest.raises(ValueError, match=r"run\.csv is a directory; expected a log file"):
        read_log(folder)


def _run_folder(tmp_path):
    from transboat_gym.backends.hardware.log import RunLog

    log = RunLog(tmp_path / "runs" / "boat.jsonl", dt=0.1)
    for k in range(40):
        log.sample(np.array([0.01 * k, 0, 0, 0.1, 0, 0]), np.ones(4), 0.0)
        log.event("pose", x=0.01 * k)
    log.close()
    return tmp_path / "runs"


def test_a_folder_of_run_logs_is_read_without_their_events_files(tmp_path):
    folder = _run_folder(tmp_path)
    logs = sysid_cli.collect_logs([folder])
    assert [list(v) for v in logs.values()] == [[str(folder / "boat.jsonl")]]


def test_an_events_file_named_as_a_log_says_which_file_to_pass(tmp_path):
    events = _run_folder(tmp_path) / "boat.events.jsonl"
    match = r"boat\.events\.jsonl is the events file of a run; pass the samples file beside it"
    with pytest.raises(ValueError, match=match + r", .*boat\.jsonl"):
        read_log(events)
