"""The import arrows run one way: core <- baselines <- agents <- benchmark, with no cycle.

Every ``.py`` file of the four packages is parsed (never imported) and its imports collected:
``import``/``from`` statements at any depth (inside functions too) and
``importlib.import_module("...")`` / ``__import__("...")`` with a literal name. Three rules:

* **layers**: ``transboat_gym`` imports none of ``baselines``, ``agents``, ``transboat_bench``;
  ``baselines`` imports neither ``agents`` nor ``transboat_bench``; ``agents`` does not import
  ``transboat_bench``;
* **no cycle** among the repository's modules, over the imports a module runs when it is
  imported (its module-level statements; ``if TYPE_CHECKING:`` blocks excluded);
* **no private name from another module**: no ``from x import _y`` and no ``import x._y`` of
  another module's ``_y``; a private module (``pkg/_y.py``) is for its own package only.
"""

from __future__ import annotations

import ast
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("transboat_gym", "baselines", "agents", "transboat_bench")
#: package -> the packages it must not import
FORBIDDEN = {
    "transboat_gym": ("baselines", "agents", "transboat_bench"),
    "baselines": ("agents", "transboat_bench"),
    "agents": ("transboat_bench",),
}
#: (importer, what it imports) of the private-name imports allowed to remain: none since issue 14
#: was done (an entry would go when its import is fixed: the test fails on an entry that no
#: longer occurs, so the list only shrinks)
ALLOWED_PRIVATE: frozenset[tuple[str, str]] = frozenset()


@dataclass(frozen=True)
class Import:
    source: str  # the importing module
    target: str  # the imported module (as far as it is a module of the repo, or as written)
    names: tuple[str, ...]  # for ``from target import names``; () for ``import target``
    module_level: bool  # run when ``source`` is imported
    line: int


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _files() -> dict[str, Path]:
    return {
        _module_name(p): p
        for pkg in PACKAGES
        for p in sorted((ROOT / pkg).rglob("*.py"))
        if "__pycache__" not in p.parts
    }


FILES = _files()
MODULES = set(FILES)


def _resolve(source: str, is_package: bool, level: int, module: str | None) -> str:
    """The absolute name of ``from <level dots><module> import ...`` written in ``source``."""
    if level == 0:
        return module or ""
    base = source.split(".")
    if not is_package:
        base = base[:-1]
    if level > 1:
        base = base[: len(base) - (level - 1)]
    return ".".join([*base, module] if module else base)


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def _imports(name: str, path: Path) -> list[Import]:
    return imports_of(name, path.read_text(encoding="utf-8"), path.name == "__init__.py")


def imports_of(name: str, code: str, is_package: bool = False) -> list[Import]:
    """The imports in the source ``code`` of module ``name``."""
    tree = ast.parse(code, name)
    found: list[Import] = []

    def visit(node: ast.AST, module_level: bool) -> None:
        if isinstance(node, ast.Import):
            for alias in node.names:
                found.append(Import(name, alias.name, (), module_level, node.lineno))
        elif isinstance(node, ast.ImportFrom):
            target = _resolve(name, is_package, node.level, node.module)
            names = tuple(a.name for a in node.names)
            found.append(Import(name, target, names, module_level, node.lineno))
        elif isinstance(node, ast.Call):
            func = node.func
            called = func.attr if isinstance(func, ast.Attribute) else getattr(func, "id", "")
            if (
                called in ("import_module", "__import__")
                and node.args
                and isinstance(node.args[0], ast.Constant)
                and isinstance(node.args[0].value, str)
            ):
                found.append(Import(name, node.args[0].value, (), False, node.lineno))
        if isinstance(node, ast.If) and _is_type_checking(node.test):
            for child in node.body:
                visit(child, False)
            for child in node.orelse:
                visit(child, module_level)
            return
        inner = module_level and not isinstance(
            node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)
        )
        for child in ast.iter_child_nodes(node):
            visit(child, inner)

    visit(tree, True)
    return found


IMPORTS = [imp for name, path in FILES.items() for imp in _imports(name, path)]


def _edges(imp: Import) -> list[str]:
    """The repository modules that running ``imp`` imports (the submodules named by a
    ``from package import submodule`` rather than the package)."""
    if not imp.names:
        return [imp.target] if imp.target in MODULES else []
    subs = [f"{imp.target}.{n}" for n in imp.names if f"{imp.target}.{n}" in MODULES]
    rest = len(subs) < len(imp.names)
    return subs + ([imp.target] if rest and imp.target in MODULES else [])


def _top(module: str) -> str:
    return module.split(".")[0]


def layer_violations(imports: list[Import]) -> list[str]:
    return [
        f"{imp.source} (line {imp.line}) imports {imp.target}"
        for imp in imports
        if _top(imp.target) in FORBIDDEN.get(_top(imp.source), ())
    ]


def cycles(imports: list[Import]) -> list[list[str]]:
    """The import cycles among the modules (module-level imports), each as a closed path."""
    graph: dict[str, set[str]] = {m: set() for m in MODULES}
    for imp in imports:
        if imp.module_level:
            graph[imp.source].update(t for t in _edges(imp) if t != imp.source)
    found, state, stack = [], dict.fromkeys(graph, 0), []

    def dfs(node: str) -> None:  # 0 unseen, 1 on the stack, 2 done
        state[node] = 1
        stack.append(node)
        for nxt in sorted(graph[node]):
            if state[nxt] == 1:
                found.append([*stack[stack.index(nxt) :], nxt])
            elif state[nxt] == 0:
                dfs(nxt)
        stack.pop()
        state[node] = 2

    for node in sorted(graph):
        if state[node] == 0:
            dfs(node)
    return found


def _private(part: str) -> bool:
    return part.startswith("_") and not (part.startswith("__") and part.endswith("__"))


def _package_of(module: str) -> str:
    return module if FILES.get(module, Path()).name == "__init__.py" else module.rpartition(".")[0]


def private_imports(imports: list[Import]) -> set[tuple[str, str]]:
    """``(importer, "module:name")`` or ``(importer, "module")`` of each private import from
    another module; a private module may be imported inside the package that holds it."""
    found = set()
    for imp in imports:
        parts = imp.target.split(".")
        for i, part in enumerate(parts):
            if _private(part):
                owner = ".".join(parts[:i])  # the package the private module belongs to
                mine = _package_of(imp.source)
                if not (mine == owner or mine.startswith(owner + ".")):
                    found.add((imp.source, ".".join(parts[: i + 1])))
                break
        for n in imp.names:
            own_module = f"{imp.target}.{n}" in MODULES and _package_of(imp.source).startswith(
                imp.target
            )
            if not _private(n) or own_module:
                continue  # a public name, or a private module of the importer's own package
            if imp.target != imp.source:
                found.add((imp.source, f"{imp.target}:{n}"))
    return found


# ---------------------------------------------------------------------- the rules
def test_every_package_was_parsed():
    for pkg in PACKAGES:
        assert pkg in MODULES, f"{pkg}/__init__.py not found under {ROOT}"
    assert len(IMPORTS) > 100


def test_imports_point_down_the_layers():
    assert layer_violations(IMPORTS) == []


def test_no_import_cycle_among_the_modules():
    assert cycles(IMPORTS) == []


def test_no_private_name_is_imported_from_another_module():
    found = private_imports(IMPORTS)
    assert sorted(found - ALLOWED_PRIVATE) == [], "new private imports"
    # the allow-list only shrinks: an entry fixed is an entry removed
    assert sorted(ALLOWED_PRIVATE - found) == [], "fixed: remove from ALLOWED_PRIVATE"


# ---------------------------------------------------------------------- the checks can fail
@pytest.mark.parametrize(
    "code",
    [
        "import baselines\n",
        "def f():\n    from agents import load\n",
        "import importlib\nimportlib.import_module('transboat_bench.cli')\n",
        "class A:\n    def f(self):\n        __import__('baselines.pid')\n",
    ],
)
def test_a_core_module_importing_a_consumer_is_caught(code):
    assert layer_violations(imports_of("transboat_gym.envs.probe", code))


def test_a_cycle_and_a_private_import_are_caught():
    a = imports_of("transboat_bench.suites", "from . import runner\n")
    b = imports_of("transboat_bench.runner", "from .suites import EpisodeSpec\n")
    assert cycles(IMPORTS + a + b)
    lazy = imports_of("transboat_bench.suites", "def f():\n    from . import runner\n")
    typed = "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from . import runner\n"
    typed_imports = imports_of("transboat_bench.suites", typed)
    assert not cycles(IMPORTS + lazy + b) and not cycles(IMPORTS + typed_imports + b)
    bad = imports_of("transboat_bench.fleet", "from .registry import _class_of\nimport a._b\n")
    assert private_imports(bad) == {
        ("transboat_bench.fleet", "transboat_bench.registry:_class_of"),
        ("transboat_bench.fleet", "a._b"),
    }
