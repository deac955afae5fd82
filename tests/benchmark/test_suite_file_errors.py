"""YAML suite files that are not text, not a mapping, or not files (issue 15)."""

from __future__ import annotations

import pytest

pytest.importorskip("yaml")

from transboat_bench import suite_file


def test_a_binary_suite_file_names_the_file_and_byte(tmp_path):
    path = tmp_path / "mine.yaml"
    path.write_bytes(b"tasks:\n  - env: \xff\xfe\x00tracking\n")
    with pytest.raises(
        ValueError,
        match=(
            r"mine\.yaml.* is not UTF-8 text \(byte 0xff at line 2, "
            r"column 10, byte offset 16\); expected a YAML suite file"
        ),
    ):
        suite_file.get_suite(str(path))


def test_a_suite_file_that_is_a_directory_is_refused_by_name(tmp_path):
    folder = tmp_path / "suite.yaml"
    folder.mkdir()
    with pytest.raises(ValueError, match=r"suite\.yaml.* is a directory; expected a YAML suite"):
        suite_file.get_suite(str(folder))


def test_a_suite_with_a_byte_order_mark_parses(tmp_path):
    path = tmp_path / "mine.yaml"
    path.write_bytes(b"\xef\xbb\xbftasks:\n  - env: tracking\n    policies: [pid]\n")
    assert [t.name for t in suite_file.load(str(path)).tasks] == ["tracking"]


def test_a_yaml_error_names_the_file_and_line(tmp_path):
    path = tmp_path / "mine.yaml"
    path.write_text("tasks:\n  - env: tracking\n    policies: [pid\n")
    with pytest.raises(ValueError, match=r"(?s)mine\.yaml.* is not valid YAML: .*line 3"):
        suite_file.load(str(path))
