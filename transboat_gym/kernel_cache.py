"""numba's disk cache keyed on every source a kernel depends on, not only on the kernel's file.

numba (``@njit(cache=True)``, checked with 0.68.1) keys a cached function on a SHA-256 of its own
source file. A kernel that calls a jitted function of another module compiles that callee into
its own cache entry, and reads the other module's globals as compile-time constants, so when the
other module is edited a fresh process still loads the old machine code and returns the old
results, silently (numba's documentation says as much: "Changes in other files, in particular
functions called from the cached function, are not seen"). This package has such calls:
``tasks/bridge.py`` and ``multiagent/kernels.py`` inline ``tasks/pickup.py``,
``tasks/bridge_design.py`` and ``tasks/docking.py``; ``bridge_design.py``'s constants come from
``tasks/blocks.py`` and the dynamics.

:func:`refresh` closes that gap. It runs once, at ``import transboat_gym`` (before any kernel is
compiled or loaded: kernel modules are imported later, and numba reads its cache at a kernel's
first call). For each module that defines kernels (:data:`KERNEL_MODULES`) it hashes (SHA-256)
the module and every module of the package it imports, transitively (read from the ``import``
lines as text, so nothing is imported), and the files of those modules' ``data/`` folders. Each
folder numba may keep that module's cache in holds a stamp ``<module>.sources.sha256`` with the
digest; where the stamp differs from the digest (or is missing), the module's cache files there
(``<module>.*.nbi``, the index, and ``<module>.*.nbc``, the data) are removed and the new stamp is
written, atomically (:mod:`transboat_gym.files`). numba then compiles the module's kernels afresh
at their first call and caches them again.

The folders numba may cache a module of the source folder ``D`` in (numba's documentation,
"Cache files"; the sub-folder names are those numba 0.68.1 uses, held to it by
``tests/test_kernel_cache.py``, which runs numba): ``$NUMBA_CACHE_DIR/<name of D>_<sha1 of D>``
when ``NUMBA_CACHE_DIR`` is set, else ``D/__pycache__`` when that folder is writable, else the
same sub-folder of numba's user-wide cache (``$XDG_CACHE_HOME/numba`` or ``~/.cache/numba`` on
Linux). Folders numba does not write now are checked too where they exist (a later process may
use them). The folder numba writes is created if missing, and its stamp written, so that its
first entries are not removed again by the next process.

Nothing here fails the import: a read-only install, a missing or foreign folder, a file removed
by a second process starting at the same time are skipped (a stamp left unwritten only means the
next process checks again); anything unexpected is a ``RuntimeWarning``. Cost: ~1 ms per import
when nothing changed (24 files, 0.24 MB hashed; measured in ``docs/design/kernels.md``).

Limits: the digest sees only this package's files (an edit to numpy or numba is numba's own
business: its index records its version); ``NUMBA_CACHE_DIR`` is read from the environment, not
from a ``.numba_config.yaml``; a process that was already running when a source was edited, and
compiles a new specialisation afterwards, can still write an entry built from the old code (it
stamps the entry with its caller's unchanged file), as can a kernel module imported for the first
time in a process that imported ``transboat_gym`` before the edit.
"""

from __future__ import annotations

import hashlib
import os
import re
import sys
import warnings
from collections.abc import Iterable, Mapping, Sequence

__all__ = [
    "KERNEL_MODULES",
    "PACKAGE_DIR",
    "STAMP_SUFFIX",
    "cache_folders",
    "kernel_sources",
    "refresh",
    "sources_digest",
]

PACKAGE_DIR: str = os.path.dirname(os.path.abspath(__file__))
"""This package's folder, spelled as numba spells a kernel's folder (``os.path.abspath``, no
symlinks resolved), so that the sub-folder names in numba's cache directories match."""

KERNEL_MODULES: tuple[str, ...] = (
    "dynamics/composed.py",
    "dynamics/kernels.py",
    "dynamics/trig.py",
    "envs/actions.py",
    "multiagent/contact.py",
    "multiagent/kernels.py",
    "tasks/bridge.py",
    "tasks/bridge_design.py",
    "tasks/docking.py",
    "tasks/pickup.py",
    "tasks/tracking.py",
)
"""The package's modules that define numba kernels (relative to :data:`PACKAGE_DIR`, ``/``
separated); ``tests/test_kernel_cache.py`` checks the list against every ``.py`` file of the
package that uses numba (a jit decorator or a numba import) and every one that says
``cache=True``."""

STAMP_SUFFIX = ".sources.sha256"
"""A module ``m.py``'s stamp is ``m.sources.sha256`` beside numba's ``m.*.nbi`` files."""

_FORMAT = b"transboat-gym kernel sources v1\n"
_DATA_FOLDER = "data"
# ``from .x import a, b``, ``from transboat_gym.x import (a, b)``, ``import transboat_gym.x``, at
# any indentation (imports inside functions count); the names may be submodules
_FROM = re.compile(
    rb"^[ \t]*from[ \t]+(\.*)([\w.]*)[ \t]+import[ \t]+(\([^)]*\)|[^\r\n]*)", re.MULTILINE
)
_IMPORT = re.compile(rb"^[ \t]*import[ \t]+([\w.]+)", re.MULTILINE)
_NAME = re.compile(rb"^[ \t(]*(\w+)")


class _Tree:
    """Reads of one package tree, each done once: folder listings and file contents."""

    def __init__(self, root: str) -> None:
        self.root = root
        self.package = os.path.basename(root).encode()
        self._listings: dict[str, frozenset[str]] = {}
        self._contents: dict[str, bytes] = {}
        self._imports: dict[str, tuple[str, ...]] = {}
        self._digests: dict[str, bytes] = {}

    def listing(self, folder: str) -> frozenset[str]:
        if folder not in self._listings:
            try:
                self._listings[folder] = frozenset(os.listdir(folder))
            except OSError:
                self._listings[folder] = frozenset()
        return self._listings[folder]

    def read(self, path: str) -> bytes:
        if path not in self._contents:
            with open(path, "rb") as fh:
                self._contents[path] = fh.read()
        return self._contents[path]

    def file_digest(self, path: str) -> bytes:
        if path not in self._digests:
            self._digests[path] = hashlib.sha256(self.read(path)).digest()
        return self._digests[path]

    def module_files(self, folder: str, dotted: str, names: Iterable[str]) -> list[str]:
        """The files of ``folder``'s module ``dotted`` (``""``: the package ``folder`` itself)
        and of its submodules among ``names``, those that exist."""
        parts = [p for p in dotted.split(".") if p]
        for part in parts[:-1]:
            if part not in self.listing(folder):
                return []
            folder = os.path.join(folder, part)
        found = []
        if parts:
            last = parts[-1]
            here = self.listing(folder)
            if last + ".py" in here:
                return [os.path.join(folder, last + ".py")]
            if last not in here:
                return []
            folder = os.path.join(folder, last)
        here = self.listing(folder)
        if "__init__.py" in here:
            found.append(os.path.join(folder, "__init__.py"))
        found += [os.path.join(folder, n + ".py") for n in names if n + ".py" in here]
        found += [
            os.path.join(folder, n, "__init__.py")
            for n in names
            if n in here and "__init__.py" in self.listing(os.path.join(folder, n))
        ]
        return found

    def imports(self, path: str) -> tuple[str, ...]:
        """The package's files that ``path`` imports (directly)."""
        if path in self._imports:
            return self._imports[path]
        text = self.read(path)
        here = os.path.dirname(path)
        out: list[str] = []
        froms, plain = [], []
        at = text.find(b"import")
        while at != -1:  # a scan for the word, then a match at its line's start: ~20x findall
            start = text.rfind(b"\n", 0, at) + 1
            m = _FROM.match(text, start)
            if m and m.end(3) > at:
                froms.append(m.groups())
                at = m.end()
            else:
                m = _IMPORT.match(text, start)
                if m:
                    plain.append(m.group(1))
            at = text.find(b"import", at + 6)
        for dots, dotted, names in froms:
            wanted = [m.group(1).decode() for m in map(_NAME.match, _names(names)) if m]
            if dots:
                folder = here
                for _ in range(len(dots) - 1):
                    folder = os.path.dirname(folder)
                out += self.module_files(folder, dotted.decode(), wanted)
            elif dotted.split(b".")[0] == self.package:
                sub = dotted.decode().partition(".")[2]
                out += self.module_files(self.root, sub, wanted)
        for dotted in plain:
            if dotted.split(b".")[0] == self.package:
                out += self.module_files(self.root, dotted.decode().partition(".")[2], ())
        inside = self.root + os.sep
        self._imports[path] = tuple(p for p in out if p.startswith(inside))
        return self._imports[path]

    def closure(self, module: str) -> list[str]:
        """``module``'s file, every package file it imports transitively, and the files of the
        ``data/`` folders beside them; sorted."""
        seen = {module}
        todo = [module]
        while todo:
            for dep in self.imports(todo.pop()):
                if dep not in seen:
                    seen.add(dep)
                    todo.append(dep)
        for folder in {os.path.dirname(p) for p in seen}:
            if _DATA_FOLDER in self.listing(folder):
                data = os.path.join(folder, _DATA_FOLDER)
                files = (os.path.join(data, n) for n in self.listing(data))
                seen.update(p for p in files if os.path.isfile(p))
        return sorted(seen)


def _names(spec: bytes) -> list[bytes]:
    """The comma-separated names of an ``import`` clause, comments and parentheses dropped."""
    lines = [line.partition(b"#")[0] for line in spec.splitlines()]
    return [n.strip() for n in b" ".join(lines).strip(b"() \t").split(b",") if n.strip()]


def kernel_sources(
    module: str, root: str = PACKAGE_DIR, *, _tree: _Tree | None = None
) -> tuple[str, ...]:
    """The files a kernel module's cache entries depend on: the module ``module`` (a path
    relative to the package folder ``root``, ``/`` separated), every module of the package it
    imports, transitively, and the files of their ``data/`` folders; absolute paths, sorted."""
    tree = _tree or _Tree(root)
    path = os.path.join(root, *module.split("/"))
    if not os.path.isfile(path):
        raise ValueError(f"kernel module {module!r}: no such file under {root!r}")
    return tuple(tree.closure(path))


def sources_digest(
    paths: Sequence[str], root: str = PACKAGE_DIR, *, _tree: _Tree | None = None
) -> str:
    """SHA-256 (hex) of the files ``paths`` (under ``root``): each file's path relative to
    ``root`` and the SHA-256 of its bytes, in the given order, so that an edit, a rename, an
    added or a removed file changes it."""
    tree = _tree or _Tree(root)
    h = hashlib.sha256(_FORMAT)
    inside = root + os.sep
    for path in paths:
        if not path.startswith(inside):
            raise ValueError(f"sources_digest: {path!r} is not a file under root {root!r}")
        rel = path[len(root) + 1 :].replace(os.sep, "/").encode()  # paths lie under root
        h.update(b"%s\0%s" % (rel, tree.file_digest(path)))
    return h.hexdigest()


def _user_cache_root(environ: Mapping[str, str]) -> str:
    """numba's user-wide cache folder (``appdirs``' user cache folder for ``numba``)."""
    if sys.platform == "darwin":
        return os.path.join(os.path.expanduser("~/Library/Caches"), "numba")
    if os.name == "nt":
        local = environ.get("LOCALAPPDATA", os.path.expanduser("~\\AppData\\Local"))
        return os.path.join(local, "numba", "Cache")
    return os.path.join(environ.get("XDG_CACHE_HOME", os.path.expanduser("~/.cache")), "numba")


def cache_folders(
    source_folder: str, environ: Mapping[str, str] | None = None
) -> tuple[tuple[str, str], ...]:
    """The folders numba may cache a module of ``source_folder`` (absolute) in, each with its
    kind, in numba's order of preference: ``("numba_cache_dir", $NUMBA_CACHE_DIR/...)`` when
    that variable is set, ``("in_tree", source_folder/__pycache__)``, ``("user_wide", ...)``."""
    environ = os.environ if environ is None else environ
    name = os.path.basename(source_folder)
    sub = f"{name}_{hashlib.sha1(source_folder.encode()).hexdigest()}"
    out = []
    if environ.get("NUMBA_CACHE_DIR"):
        out.append(("numba_cache_dir", os.path.join(environ["NUMBA_CACHE_DIR"], sub)))
    out.append(("in_tree", os.path.join(source_folder, "__pycache__")))
    out.append(("user_wide", os.path.join(_user_cache_root(environ), sub)))
    return tuple(out)


def _sync(folder: str, stem: str, digest: str, create: bool) -> tuple[bool, int]:
    """Bring ``folder``'s cache of the module ``stem`` in line with ``digest`` (``create``: make
    the folder if missing): ``(stamped, removed)``, ``stamped`` when the stamp holds ``digest``
    (it did, or now does), ``removed`` the files deleted. Not stamped (a missing, read-only or
    foreign folder) only means that the next process checks again."""
    stamp = os.path.join(folder, stem + STAMP_SUFFIX)
    try:
        with open(stamp, "rb") as fh:
            if fh.read().strip() == digest.encode():
                return True, 0
    except OSError:
        pass
    try:
        if create:
            os.makedirs(folder, exist_ok=True)
        names = os.listdir(folder)
    except OSError:
        return False, 0
    prefix = stem + "."
    ours = [n for n in names if n.startswith(prefix) and n.endswith((".nbi", ".nbc"))]
    removed = 0
    # the indexes first: without its index numba never opens a data file
    for name in sorted(ours, key=lambda n: not n.endswith(".nbi")):
        try:
            os.unlink(os.path.join(folder, name))
            removed += 1
        except FileNotFoundError:  # a second process got there first
            pass
        except OSError:
            return False, removed
    from .files import atomic_write_text  # only here: most imports never write

    try:
        atomic_write_text(stamp, digest + "\n")
    except OSError:
        return False, removed
    return True, removed


def refresh(
    root: str = PACKAGE_DIR,
    modules: Sequence[str] = KERNEL_MODULES,
    environ: Mapping[str, str] | None = None,
) -> dict[str, int]:
    """Remove the numba cache entries of every kernel module in ``modules`` (paths relative to
    the package folder ``root``, ``/`` separated) whose sources changed since they were cached
    (the module's docstring has the rule); ``environ`` is ``os.environ`` unless given. Returns
    ``{cache folder: files removed}`` for the folders where files were removed. Never raises: an
    unexpected error is a ``RuntimeWarning`` and an empty result."""
    try:
        return _refresh(os.path.abspath(root), modules, environ)
    except Exception as exc:  # the import must not fail: say so, go on with numba's own key
        warnings.warn(
            f"transboat_gym.kernel_cache: could not check numba's cache ({exc!r}); a kernel may "
            "run stale code compiled before an edit of another file than its own until its "
            "cache files (*.nbi, *.nbc) are removed",
            RuntimeWarning,
            stacklevel=2,
        )
        return {}


def _refresh(
    root: str, modules: Sequence[str], environ: Mapping[str, str] | None
) -> dict[str, int]:
    tree = _Tree(root)
    out: dict[str, int] = {}
    for module in modules:
        path = os.path.join(root, *module.split("/"))
        digest = sources_digest(tree.closure(path), root, _tree=tree)
        stem = os.path.splitext(os.path.basename(path))[0]
        writes = False  # numba writes into the first folder of cache_folders it can write to
        for _, folder in cache_folders(os.path.dirname(path), environ):
            stamped, removed = _sync(folder, stem, digest, create=not writes)
            writes = writes or stamped
            if removed:
                out[folder] = out.get(folder, 0) + removed
    return out
