"""docs/reliability.md is a table of promises, each held by a test: every test it names exists,
and every row names one (``tests/<file>.py::<test>``, or a whole ``tests/<file>.py``)."""

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "reliability.md"
TEST_REF = re.compile(r"`(tests/[\w/]+\.py)(?:::(\w+))?(?:\[[^`]*\])?`")


def _rows() -> list[str]:
    lines = DOC.read_text(encoding="utf-8").splitlines()
    return [ln for ln in lines if ln.startswith("| ") and not ln.startswith("| case ")]


def _test_names(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    return {
        node.name
        for node in ast.walk(tree)
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef) and node.name.startswith("test")
    }


def test_every_row_names_a_test():
    rows = _rows()
    assert len(rows) > 50
    bare = [row for row in rows if not TEST_REF.search(row)]
    assert not bare, "rows without a test (`tests/<file>.py::<test>`):\n" + "\n".join(bare)


def test_every_test_the_table_names_exists():
    missing = []
    for row in _rows():
        for file, name in TEST_REF.findall(row):
            path = ROOT / file
            if not path.is_file() or (name and name not in _test_names(path)):
                missing.append(f"{file}::{name}" if name else file)
    assert not missing, "docs/reliability.md names tests that do not exist: " + ", ".join(missing)
