"""numba's disk cache keyed on every kernel source (``transboat_gym.kernel_cache``).

The list of kernel modules is every module that defines kernels; each module's sources hold
every package module it imports (as Python's ``ast`` reads the imports); the digest changes with
any of them; stale entries go, fresh ones stay; unwritable folders, a second process and an
unexpected error never fail the import; and, with numba itself, a cached caller returns its
edited callee's new result (it returns the old one without the guard), in the package folder,
under ``NUMBA_CACHE_DIR`` and in numba's user-wide cache.
"""

from __future__ import annotations

import ast
import hashlib
import os
import re
import shutil
import subprocess
import sys
import threading
from pathlib import Path

import pytest

from transboat_gym import kernel_cache as kc

ROOT = Path(kc.PACKAGE_DIR)
REPO = ROOT.parent
_KERNEL_CODE = re.compile(
    r"^\s*@(?:numba\.)?(?:njit|jit|vectorize|guvectorize|cfunc|stencil)\b"
    r"|^\s*(?:from numba\b|import numba\b)",
    re.MULTILINE,
)


def _package_files() -> list[Path]:
    return sorted(p for p in ROOT.rglob("*.py") if "__pycache__" not in p.parts)


def _rel(path: str | Path) -> str:
    return Path(path).relative_to(ROOT).as_posix()


def test_the_kernel_modules_are_every_module_that_defines_or_caches_kernels():
    jitted = {_rel(p) for p in _package_files() if _KERNEL_CODE.search(p.read_text())}
    caching = {
        _rel(p)
        for p in _package_files()
        if re.search(r"cache\s*=\s*True|[\"']cache[\"']\s*:\s*True", p.read_text())
    } - {"kernel_cache.py"}  # its docstring names the option
    assert jitted == set(kc.KERNEL_MODULES), (
        "transboat_gym.kernel_cache.KERNEL_MODULES must list every module that defines numba "
        f"kernels: missing {sorted(jitted - set(kc.KERNEL_MODULES))}, "
        f"not kernels {sorted(set(kc.KERNEL_MODULES) - jitted)}"
    )
    # a file that only holds the options (dynamics/jit.py) counts through the modules it serves
    covered = jitted | {_rel(p) for m in kc.KERNEL_MODULES for p in kc.kernel_sources(m)}
    assert caching <= covered and "dynamics/jit.py" in caching


def _ast_imports(path: Path) -> set[Path]:
    """The package files ``path`` imports, as Python's parser reads its import statements."""
    out: set[Path] = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = path.parent
                for _ in range(node.level - 1):
                    base = base.parent
            elif (node.module or "").split(".")[0] == ROOT.name:
                base = REPO
            else:
                continue
            mod = base.joinpath(*(node.module or "").split(".")) if node.module else base
            names = [a.name for a in node.names]
            cands = [mod.with_suffix(".py"), mod / "__init__.py"]
            cands += [mod / f"{n}.py" for n in names] + [mod / n / "__init__.py" for n in names]
        elif isinstance(node, ast.Import):
            cands = []
            for a in node.names:
                if a.name.split(".")[0] == ROOT.name:
                    mod = REPO.joinpath(*a.name.split("."))
                    cands += [mod.with_suffix(".py"), mod / "__init__.py"]
        else:
            continue
        out |= {c for c in cands if c.is_file() and ROOT in c.parents}
    return out


@pytest.mark.parametrize("module", kc.KERNEL_MODULES)
def test_a_kernel_modules_sources_hold_every_module_it_imports(module):
    seen = {ROOT / module}
    todo = [ROOT / module]
    while todo:
        for dep in _ast_imports(todo.pop()) - seen:
            seen.add(dep)
            todo.append(dep)
    sources = {Path(p) for p in kc.kernel_sources(module)}
    assert seen <= sources, f"not in {module}'s sources: {sorted(map(_rel, seen - sources))}"
    for folder in {p.parent for p in seen}:  # and the data they read
        if (folder / "data").is_dir():
            assert {p for p in (folder / "data").iterdir() if p.is_file()} <= sources


def test_the_bridge_kernels_depend_on_what_they_inline_and_read():
    bridge = {_rel(p) for p in kc.kernel_sources("tasks/bridge.py")}
    # callees inlined (pickup, docking), constants read (bridge_design <- blocks <- dynamics)
    assert {"tasks/pickup.py", "tasks/docking.py", "tasks/bridge_design.py"} <= bridge
    assert {"tasks/blocks.py", "dynamics/params.py"} <= bridge
    assert "envs/base.py" not in bridge and "tasks/tracking.py" not in bridge
    assert [_rel(p) for p in kc.kernel_sources("envs/actions.py")] == ["envs/actions.py"]
    # composed.py imports water only inside a function; it inlines kernels.py's and trig.py's
    composed = {_rel(p) for p in kc.kernel_sources("dynamics/composed.py")}
    assert {"dynamics/water.py", "dynamics/kernels.py", "dynamics/trig.py"} <= composed
    with pytest.raises(ValueError, match="no such file"):
        kc.kernel_sources("tasks/nope.py")


def _copy_package(dest: Path) -> Path:
    shutil.copytree(ROOT, dest, ignore=shutil.ignore_patterns("__pycache__"))
    return dest


def _digests(root: Path) -> dict[str, str]:
    r = str(root)
    return {m: kc.sources_digest(kc.kernel_sources(m, r), r) for m in kc.KERNEL_MODULES}


def test_the_digest_changes_when_any_source_changes_and_only_then(tmp_path):
    root = _copy_package(tmp_path / "transboat_gym")
    before = _digests(root)
    assert _digests(root) == before and len(set(before.values())) == len(before)
    sources = {m: {_rel(p) for p in kc.kernel_sources(m)} for m in kc.KERNEL_MODULES}
    every = [*sorted(set().union(*sources.values())), "envs/base.py"]  # + one outside them
    for rel in every:
        path = root / rel
        text = path.read_bytes()
        path.write_bytes(text + b"\n")
        after = _digests(root)
        path.write_bytes(text)
        changed = {m for m in kc.KERNEL_MODULES if after[m] != before[m]}
        assert changed == {m for m in kc.KERNEL_MODULES if rel in sources[m]}, rel
    assert _digests(root) == before
    shutil.copy(root / "tasks" / "docking.py", root / "tasks" / "docking_.py")
    assert _digests(root) == before  # a file no kernel module imports does not count
    (root / "tasks" / "blocks.py").unlink()  # a removed one does
    after = _digests(root)
    assert (
        {m for m in after if after[m] != before[m]}
        == {m for m in kc.KERNEL_MODULES if "tasks/blocks.py" in sources[m]}
        == {"multiagent/kernels.py", "tasks/bridge.py", "tasks/bridge_design.py", "tasks/pickup.py"}
    )
    with pytest.raises(ValueError, match="not a file under root"):
        kc.sources_digest(["/etc/hostname"], str(root))


def _tiny_package(tmp_path: Path) -> Path:
    """``a.py`` imports ``b.py``; both are kernel modules; ``c.py`` stands beside them."""
    root = tmp_path / "pkg"
    root.mkdir()
    (root / "__init__.py").write_text("")
    (root / "a.py").write_text("from .b import G\n")
    (root / "b.py").write_text("G = 1\n")
    (root / "c.py").write_text("H = 1\n")
    return root


def _entries(folder: Path, stem: str) -> list[Path]:
    return sorted(p for p in folder.glob(f"{stem}.*") if p.suffix in (".nbi", ".nbc"))


def _fake_entries(folder: Path, stem: str) -> list[Path]:
    folder.mkdir(parents=True, exist_ok=True)
    paths = [folder / f"{stem}.f-3.py311.nbi", folder / f"{stem}.f-3.py311.1.nbc"]
    for p in paths:
        p.write_bytes(b"x")
    return paths


def test_stale_entries_go_and_fresh_ones_stay(tmp_path):
    root = _tiny_package(tmp_path)
    env = {"NUMBA_CACHE_DIR": str(tmp_path / "ncd"), "XDG_CACHE_HOME": str(tmp_path / "xdg")}
    (user, tree), (_, in_tree), (_, wide) = kc.cache_folders(str(root), env)
    assert (user, tree) == (
        "numba_cache_dir",
        os.path.join(tmp_path / "ncd", "pkg_" + hashlib.sha1(str(root).encode()).hexdigest()),
    )
    assert in_tree == str(root / "__pycache__") and wide.startswith(str(tmp_path / "xdg/numba"))
    mods = ("a.py", "b.py", "c.py")
    for folder in (tree, in_tree, wide):  # old entries in all three, another module's too
        for stem in ("a", "b", "c"):
            _fake_entries(Path(folder), stem)
    other = _fake_entries(root / "__pycache__", "ab")  # a module whose name starts like a's
    removed = kc.refresh(str(root), mods, env)
    assert removed == {tree: 6, in_tree: 6, wide: 6}  # stamps missing: nothing is trusted
    assert all(p.exists() for p in other)
    for folder in (tree, in_tree, wide):
        assert all(not _entries(Path(folder), s) for s in "abc")
        assert (Path(folder) / "a.sources.sha256").is_file()
    assert kc.refresh(str(root), mods, env) == {}
    fresh = {s: _fake_entries(Path(tree), s) for s in "abc"}  # what numba compiles next
    assert kc.refresh(str(root), mods, env) == {}
    assert all(p.exists() for ps in fresh.values() for p in ps)
    (root / "b.py").write_text("G = 2\n")  # b's edit is a's and b's, not c's
    assert kc.refresh(str(root), mods, env) == {tree: 4}
    assert not _entries(Path(tree), "a") and not _entries(Path(tree), "b")
    assert _entries(Path(tree), "c") == sorted(fresh["c"])


def test_only_the_folder_numba_writes_is_created(tmp_path):
    root = _tiny_package(tmp_path)
    env = {"XDG_CACHE_HOME": str(tmp_path / "xdg")}
    (_, in_tree), (_, wide) = kc.cache_folders(str(root), env)
    assert kc.refresh(str(root), ("a.py",), env) == {}
    assert (Path(in_tree) / "a.sources.sha256").is_file() and not Path(wide).exists()
    shutil.rmtree(in_tree)
    (root / "__pycache__").write_text("")  # the package folder cannot hold numba's cache
    assert kc.refresh(str(root), ("a.py",), env) == {}
    assert (Path(wide) / "a.sources.sha256").is_file()  # numba falls back to it: so do we


def test_unwritable_folders_never_fail_and_leave_no_stamp(tmp_path, monkeypatch, recwarn):
    root = _tiny_package(tmp_path)
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    # nothing can be made or listed: the package's __pycache__, NUMBA_CACHE_DIR and the user
    # cache lie under, or are, regular files (as a read-only install gives OSError)
    (root / "__pycache__").write_text("")
    env = {"NUMBA_CACHE_DIR": str(blocker / "ncd"), "XDG_CACHE_HOME": str(blocker)}
    assert kc.refresh(str(root), ("a.py", "b.py"), env) == {}
    # stale entries that cannot be removed (EROFS, EACCES) keep no stamp: the next one retries
    (root / "__pycache__").unlink()
    stale = _fake_entries(root / "__pycache__", "a")

    def refuse(path, *args, **kwargs):
        raise PermissionError(13, "Permission denied", path)

    with monkeypatch.context() as m:
        m.setattr(kc.os, "unlink", refuse)
        assert kc.refresh(str(root), ("a.py",), {}) == {}
    assert all(p.exists() for p in stale)
    assert not (root / "__pycache__" / "a.sources.sha256").exists()
    with monkeypatch.context() as m:  # the stamp cannot be written
        m.setattr("transboat_gym.files.atomic_write_text", refuse)
        assert kc.refresh(str(root), ("a.py",), {}) == {str(root / "__pycache__"): 2}
    assert not (root / "__pycache__" / "a.sources.sha256").exists()
    assert not [w for w in recwarn if w.category is RuntimeWarning]
    if os.geteuid() != 0:  # root writes through permission bits: only a mount would stop it
        stale = _fake_entries(root / "__pycache__", "a")
        os.chmod(root / "__pycache__", 0o555)
        try:
            assert kc.refresh(str(root), ("a.py",), {"XDG_CACHE_HOME": str(blocker)}) == {}
        finally:
            os.chmod(root / "__pycache__", 0o755)


def test_an_unexpected_error_is_a_warning_not_a_failed_import(tmp_path, monkeypatch):
    root = _tiny_package(tmp_path)

    def broken(self, module):
        raise RuntimeError("boom")

    monkeypatch.setattr(kc._Tree, "closure", broken)
    with pytest.warns(RuntimeWarning, match="could not check numba's cache.*boom"):
        assert kc.refresh(str(root), ("a.py",), {}) == {}


def test_processes_starting_at_once_agree(tmp_path):
    root = _tiny_package(tmp_path)
    env = {"NUMBA_CACHE_DIR": str(tmp_path / "ncd")}
    folder = Path(kc.cache_folders(str(root), env)[0][1])
    for _ in range(20):
        for stem in "ab":
            _fake_entries(folder, stem)
        for stamp in folder.glob("*.sha256"):
            stamp.unlink()
        errors: list[BaseException] = []

        def run(errors: list[BaseException] = errors) -> None:
            try:
                kc.refresh(str(root), ("a.py", "b.py"), env)
            except BaseException as exc:  # pragma: no cover - what the test looks for
                errors.append(exc)

        threads = [threading.Thread(target=run) for _ in range(6)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        assert not errors
        assert sorted(p.name for p in folder.iterdir()) == ["a.sources.sha256", "b.sources.sha256"]
        assert kc.refresh(str(root), ("a.py", "b.py"), env) == {}  # the stamps are whole


# ------------------------------------------------------------------- with numba itself
_CALLER = """\
from numba import njit

from .callee import g


@njit(cache=True)
def f(x):
    return g(x) * 2.0
"""
_CALLEE = """\
from numba import njit

OFFSET = {offset}


@njit(cache=True)
def g(x):
    return x + OFFSET
"""
_INIT = """\
import os

if os.environ.get("DEMO_GUARD") == "1":
    from transboat_gym.kernel_cache import refresh

    refresh(os.path.dirname(os.path.abspath(__file__)), ("caller.py", "callee.py"))
"""
_RUN = "import demo.caller as c; print(c.f(1.0), sum(c.f.stats.cache_hits.values()))"


def _demo(tmp_path: Path) -> Path:
    pkg = tmp_path / "src" / "demo"
    pkg.mkdir(parents=True)
    (pkg / "__init__.py").write_text(_INIT)
    (pkg / "caller.py").write_text(_CALLER)
    (pkg / "callee.py").write_text(_CALLEE.format(offset=1.0))
    return pkg


def _run(pkg: Path, env: dict[str, str], guard: bool) -> tuple[float, int]:
    env = {
        **{k: v for k, v in os.environ.items() if not k.startswith(("NUMBA_", "XDG_"))},
        **env,
        "DEMO_GUARD": "1" if guard else "0",
        "PYTHONPATH": os.pathsep.join([str(pkg.parent), str(REPO)]),
        "PYTHONDONTWRITEBYTECODE": "1",
    }
    out = subprocess.run(
        [sys.executable, "-c", _RUN], env=env, capture_output=True, text=True, timeout=120
    )
    assert out.returncode == 0, out.stderr
    value, hits = out.stdout.split()
    return float(value), int(hits)


@pytest.mark.parametrize(
    "where",
    [
        "in_tree",
        pytest.param("numba_cache_dir", marks=pytest.mark.slow),
        pytest.param("user_wide", marks=pytest.mark.slow),
    ],
)
def test_a_cached_caller_sees_its_edited_callee(tmp_path, where):
    """In the package folder: cached, edited, stale without the guard, fresh with it (three
    processes, ~5 s); the slow cases also check where numba wrote and that fresh entries stay."""
    pkg = _demo(tmp_path)
    env = {"XDG_CACHE_HOME": str(tmp_path / "xdg")}
    if where == "numba_cache_dir":
        env["NUMBA_CACHE_DIR"] = str(tmp_path / "ncd")
    if where == "user_wide":
        (pkg / "__pycache__").write_text("")  # the package folder cannot hold the cache
    folder = Path(dict(kc.cache_folders(str(pkg), env))[where])
    assert _run(pkg, env, guard=True) == (4.0, 0)  # compiled, cached
    assert _entries(folder, "caller")  # where the guard looks: numba wrote it there
    if where != "in_tree":
        assert _run(pkg, env, guard=True) == (4.0, 1)  # loaded, not removed again
    (pkg / "callee.py").write_text(_CALLEE.format(offset=100.0))
    if where == "in_tree":
        assert _run(pkg, env, guard=False) == (4.0, 1)  # numba alone: the old code, silently
    assert _run(pkg, env, guard=True) == (202.0, 0)  # the guard: compiled afresh
    if where != "in_tree":
        assert _run(pkg, env, guard=True) == (202.0, 1)
