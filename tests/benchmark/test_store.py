"""The output directory: foreign files are refused untouched; a torn last line is dropped."""

from __future__ import annotations

import json

import pytest

from transboat_bench import store


def rec(i, suite="s", config="c"):
    return {"id": f"e{i}", "config": config, "suite": suite, "task": "t", "policy": "p",
            "form": "f", "sea": "calm", "seed": i, "metrics": {"effort": 1.0}}  # fmt: skip


def test_records_are_appended_as_lines_and_read_back_on_resume(tmp_path):
    st = store.open_store(str(tmp_path / "out"), "s", "c", resume=False)
    st.append(rec(0))
    st.append(rec(1))
    st.close()
    lines = (tmp_path / "out" / store.EPISODES).read_text().splitlines()
    assert [json.loads(x)["id"] for x in lines] == ["e0", "e1"]
    again = store.open_store(str(tmp_path / "out"), "s", "c", resume=True)
    assert again.done() == {"e0", "e1"}
    again.close()


@pytest.mark.parametrize(
    ("content", "resume", "message"),
    [
        ("hello world\n", True, "not a transboat-bench episodes file"),
        ('{"a": 1}\n', True, "lacks the keys"),
        (json.dumps(rec(0, suite="other")) + "\n", True, "another configuration"),
        (json.dumps(rec(0, config="zzz")) + "\n", True, "another configuration"),
        (json.dumps(rec(0)) + "\n", False, "pass --resume"),
        ("hello", True, "not a transboat-bench episodes file"),
        ('{"id": "torn', False, "pass --resume"),
    ],
)
def test_a_foreign_or_existing_episodes_file_is_refused_untouched(
    tmp_path, content, resume, message
):
    path = tmp_path / store.EPISODES
    path.write_text(content)
    (tmp_path / "summary.json").write_text("theirs")
    with pytest.raises(ValueError, match=message):
        store.open_store(str(tmp_path), "s", "c", resume=resume)
    assert path.read_text() == content
    assert (tmp_path / "summary.json").read_text() == "theirs"


def test_a_torn_last_line_from_a_kill_is_dropped_on_resume(tmp_path):
    path = tmp_path / store.EPISODES
    path.write_text(json.dumps(rec(0)) + "\n" + json.dumps(rec(1))[:25])
    st = store.open_store(str(tmp_path), "s", "c", resume=True)
    assert st.done() == {"e0"}
    st.append(rec(1))
    st.close()
    assert [json.loads(x)["id"] for x in path.read_text().splitlines()] == ["e0", "e1"]


def test_resume_needs_an_out_dir_and_out_must_be_a_directory(tmp_path):
    with pytest.raises(ValueError, match="--resume needs --out"):
        store.open_store(None, "s", "c", resume=True)
    (tmp_path / "file").write_text("x")
    with pytest.raises(ValueError, match="not a directory"):
        store.open_store(str(tmp_path / "file"), "s", "c", resume=False)


@pytest.mark.parametrize(
    "tail",
    [b"{", b'{"i', b'{"id', b"\x00\x00\x00\x00", b'{"id": ["s", "t"\x00\x00\x00', b"\x00"],
    ids=["1-byte", "3-bytes", "4-bytes", "nul-bytes", "record-then-nul", "one-nul"],
)
def test_a_short_or_nul_torn_tail_is_dropped_like_any_torn_last_line(tmp_path, tail):
    # a kill mid-write can leave under 6 bytes of the record, or a power loss NUL bytes
    path = tmp_path / store.EPISODES
    path.write_bytes((json.dumps(rec(0)) + "\n").encode() + tail)
    st = store.open_store(str(tmp_path), "s", "c", resume=True)
    assert st.done() == {"e0"}
    st.close()
    assert path.read_bytes() == (json.dumps(rec(0), separators=(",", ":")) + "\n").encode()


def test_nul_bytes_inside_the_file_are_still_refused(tmp_path):
    path = tmp_path / store.EPISODES
    content = b"\x00\x00\n" + (json.dumps(rec(0)) + "\n").encode()
    path.write_bytes(content)
    with pytest.raises(ValueError, match="line 1 is not JSON"):
        store.open_store(str(tmp_path), "s", "c", resume=True)
    assert path.read_bytes() == content
