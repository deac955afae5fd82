"""The numba options of the dynamics' compiled kernels (:mod:`.trig`, :mod:`.kernels`,
:mod:`.composed`), in one place so that every kernel and its inlined callees compile alike.

``cache=True``: numba's disk cache (keyed on every source a kernel imports by
:mod:`transboat_gym.kernel_cache`); ``nogil=True``: envs may call kernels from their own
threads; ``error_model="numpy"``: a division by zero gives inf/NaN as numpy does, without a
check per division; ``fastmath={"contract"}``: FMA contraction only (a few ulps against the
numpy reference, nothing else). :data:`INLINE` adds ``inline="always"`` (numba-level inlining:
a call left in a loop stops the vectoriser). No numba import here.
"""

from __future__ import annotations

from typing import Any

__all__ = ["INLINE", "OPTS"]

OPTS: dict[str, Any] = {
    "cache": True,
    "nogil": True,
    "error_model": "numpy",
    "fastmath": {"contract"},
}
INLINE: dict[str, Any] = {**OPTS, "inline": "always"}
