"""Tests reach the envs through their public API, so that a redesign of a task core costs no test.

Every test module is parsed (never imported) and its reads of a task core collected: an
attribute ``.core`` on anything (``env.unwrapped.core``, ``env.core``, ``venv.unwrapped.core.q``)
and ``getattr(x, "core")`` with a literal name. Outside the core's own tests
(:data:`CORE_TESTS`) there must be none: an env test reads ``info`` (its documented keys),
``boat_spec``, the observation (``obs_mode="controller"``), ``env.scene()``, the reset options and
the env's documented methods; a module constant is imported (``from x.core import NAME``).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

TESTS = Path(__file__).resolve().parent

#: The test modules that may read a task core, each with why; an entry goes when its module no
#: longer reads one (the test fails on an entry that does not occur: the list only shrinks).
CORE_TESTS = {
    # the core's own tests: BoatBatch (envs/boats.py), its parameter draws, its one backend and
    # the state a rejected action must leave untouched, which only the batch holds
    "envs/test_boat_batch.py",
}


def core_reads(code: str) -> list[int]:
    """The line numbers of ``code``'s reads of a task core (see the module docstring)."""
    lines = []
    for node in ast.walk(ast.parse(code)):
        if isinstance(node, ast.Attribute) and node.attr == "core":
            lines.append(node.lineno)
        elif (
            isinstance(node, ast.Call)
            and isinstance(node.func, ast.Name)
            and node.func.id in ("getattr", "hasattr", "setattr")
            and len(node.args) >= 2
            and isinstance(node.args[1], ast.Constant)
            and node.args[1].value == "core"
        ):
            lines.append(node.lineno)
    return sorted(lines)


def _modules() -> dict[str, Path]:
    return {p.relative_to(TESTS).as_posix(): p for p in sorted(TESTS.rglob("*.py"))}


def test_every_test_module_was_parsed():
    modules = _modules()
    assert "test_public_api.py" in modules and "envs/test_docking.py" in modules
    assert len(modules) > 60


def test_no_test_outside_the_cores_own_reads_a_core():
    found = {}
    for name, path in _modules().items():
        lines = core_reads(path.read_text(encoding="utf-8"))
        if lines:
            found[name] = lines
    bad = {name: lines for name, lines in found.items() if name not in CORE_TESTS}
    assert not bad, (
        "these tests read a task core (file: lines); use the public API (info, boat_spec, "
        f"obs_mode='controller', env.scene(), reset options, the env's methods): {bad}"
    )
    stale = sorted(CORE_TESTS - set(found))
    assert not stale, f"these no longer read a core: remove them from CORE_TESTS: {stale}"


@pytest.mark.parametrize(
    "code",
    [
        "core = env.unwrapped.core\n",
        "x = env.unwrapped.core.q[0, 0]\n",
        "env.core.alive[1] = False\n",
        "def f(venv):\n    return pd(obs, venv.unwrapped.core)\n",
        "c = getattr(env.unwrapped, 'core')\n",
        "import transboat_gym.multiagent.core\nn = transboat_gym.multiagent.core.MAX_BOATS\n",
    ],
)
def test_a_read_of_a_core_is_caught(code):
    assert core_reads(code)


@pytest.mark.parametrize(
    "code",
    [
        "from transboat_gym.multiagent.core import MAX_BOATS, ConstructionCore\n",
        "spec = env.get_wrapper_attr('boat_spec')\nscene = env.unwrapped.scene()\n",
        "core = ConstructionCore(2)\ncore.step(a)\n",  # a core the test built itself
        "x = info['core']\n",
    ],
)
def test_the_public_ways_in_are_not_flagged(code):
    assert core_reads(code) == []
