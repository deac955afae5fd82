"""The lab data set's readers name the archive and member they could not read (issue 15)."""

from __future__ import annotations

import io
import tarfile

import pytest

from transboat_gym import labdata


def _archive(folder, members):
    folder.mkdir(parents=True, exist_ok=True)
    with tarfile.open(folder / labdata.THRUSTER_ARCHIVE, "w:xz") as tar:
        for name, data in members.items():
            info = tarfile.TarInfo(name)
            info.size = len(data)
            tar.addfile(info, io.BytesIO(data))
    return folder


def test_a_non_utf8_thruster_table_names_archive_and_member(tmp_path, monkeypatch):
    name = "Thrusters/Thruster/2/run_3.csv"
    monkeypatch.setenv("TRANSBOAT_LAB_DATA", str(_archive(tmp_path / "lab", {name: b"\xff1,2\n"})))
    with pytest.raises(ValueError, match=rf"thrusters\.tar\.xz: {name} is not UTF-8 text"):
        list(labdata.iter_thruster_csv())


def test_a_corrupt_archive_is_named(tmp_path, monkeypatch):
    (tmp_path / labdata.THRUSTER_ARCHIVE).write_bytes(b"not an xz archive")
    monkeypatch.setenv("TRANSBOAT_LAB_DATA", str(tmp_path))
    with pytest.raises(ValueError, match=r"thrusters\.tar\.xz is not a readable \.tar\.xz"):
        list(labdata.iter_thruster_csv())


def test_a_lab_data_variable_naming_no_archive_says_so(tmp_path, monkeypatch):
    monkeypatch.setenv("TRANSBOAT_LAB_DATA", str(tmp_path))
    with pytest.raises(labdata.LabDataMissing, match=rf"TRANSBOAT_LAB_DATA={tmp_path} holds no"):
        list(labdata.iter_thruster_csv())
