"""``transboat_gym.files``: atomic writes leave the target whole and no temporary behind."""

from __future__ import annotations

import hashlib
import os
import stat

import pytest

from transboat_gym import files
from transboat_gym.files import first_mismatch, sha256_file


def test_atomic_write_leaves_no_temporary_file(tmp_path):
    files.atomic_write_text(tmp_path / "a.json", "1")
    files.atomic_write_text(tmp_path / "a.json", "2")
    assert [p.name for p in tmp_path.iterdir()] == ["a.json"]
    assert (tmp_path / "a.json").read_text() == "2"


def test_an_atomic_file_gets_the_mode_open_would_give_it(tmp_path):
    files.atomic_write_bytes(tmp_path / "a.bin", b"\x00\x01")
    (tmp_path / "b.bin").write_bytes(b"\x00\x01")
    mode = stat.S_IMODE(os.stat(tmp_path / "a.bin").st_mode)
    assert mode == stat.S_IMODE(os.stat(tmp_path / "b.bin").st_mode)
    assert (tmp_path / "a.bin").read_bytes() == b"\x00\x01"


def test_a_callback_writes_a_temporary_with_the_targets_suffix(tmp_path):
    seen = []

    def write(tmp):
        seen.append(tmp)
        tmp.write_text("zip")

    assert files.atomic_write(tmp_path / "model.zip", write) == tmp_path / "model.zip"
    assert seen[0].suffix == ".zip" and seen[0].parent == tmp_path
    assert seen[0].name.startswith(".") and not seen[0].exists()
    assert (tmp_path / "model.zip").read_text() == "zip"


def test_a_failed_write_keeps_the_old_file_and_removes_the_temporary(tmp_path):
    target = tmp_path / "a.txt"
    target.write_text("old")

    def broken(tmp):
        tmp.write_text("half")
        raise RuntimeError("disk full")

    with pytest.raises(RuntimeError, match="disk full"):
        files.atomic_write(target, broken)
    assert [p.name for p in tmp_path.iterdir()] == ["a.txt"]
    assert target.read_text() == "old"


def test_a_directory_replaces_the_old_one_whole(tmp_path):
    target = tmp_path / "ckpt"
    target.mkdir()
    (target / "stale.pkl").write_text("x")

    def write(tmp):
        tmp.mkdir()
        (tmp / "model.zip").write_text("new")

    files.atomic_write_dir(target, write)
    assert [p.name for p in tmp_path.iterdir()] == ["ckpt"]
    assert [p.name for p in target.iterdir()] == ["model.zip"]

    def broken(tmp):
        tmp.mkdir()
        raise RuntimeError("killed")

    with pytest.raises(RuntimeError, match="killed"):
        files.atomic_write_dir(target, broken)
    assert [p.name for p in tmp_path.iterdir()] == ["ckpt"]
    with pytest.raises(ValueError, match="left no directory"):
        files.atomic_write_dir(target, lambda tmp: None)


def test_first_mismatch_names_a_missing_or_changed_file(tmp_path):
    (tmp_path / "a").write_bytes(b"alpha")
    (tmp_path / "b").write_bytes(b"beta")
    digests = {"a": sha256_file(tmp_path / "a"), "b": sha256_file(tmp_path / "b")}
    assert digests["a"] == hashlib.sha256(b"alpha").hexdigest()
    assert first_mismatch(tmp_path, digests) is None
    (tmp_path / "b").write_bytes(b"beta!")
    assert first_mismatch(tmp_path, digests) == ("b", "changed")
    (tmp_path / "a").unlink()
    assert first_mismatch(tmp_path, digests) == ("a", "missing")
