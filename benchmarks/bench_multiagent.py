"""Cost of a step of ``construction_v0``: 8 boats with 24 blocks against 1 boat with 6 blocks.

Target (issue 7): stepping 8 boats with 24 blocks costs at most 3x the time of stepping one boat
with 6 blocks. Both are measured in the same run, as the best of ``--repeats`` samples of
``--steps`` steps each (``time.perf_counter``; the machine is shared, so the best is the figure
that means something), at two levels:

* ``core``: ``ConstructionCore.step`` (the batched physics, contacts and task kernels);
* ``parallel``: ``ParallelEnv.step`` with dicts of actions in and dicts out (the user's cost).

Random actions in [-1, 1], drawn beforehand; an agent that ends is not replaced, so the
episode is reset when every agent has ended (the reset is not timed). The 8 x 24 configuration
is a 4-row platform (24 blocks do not fit the 6 m pool as a bridge) with the structure moved to
the far wall and the depot packed closer so that eight contracted boats fit at the start.

``--pieces`` also prints where a step of ``ParallelEnv.step`` goes: each numba kernel that
``ConstructionCore.step`` calls (timed by wrappers put in place of the names ``core.py`` calls),
the rest of the core (its Python, and the wrappers' own ~0.3 us each), the env's dicts of
observations and infos, and the rest of the env; best of the repeats for each piece alone.

    python benchmarks/bench_multiagent.py [--steps 400] [--repeats 5] [--pieces]
"""

from __future__ import annotations

import argparse
import importlib.util
import platform
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if importlib.util.find_spec("transboat_gym") is None:  # run from a checkout, not installed
    sys.path.insert(0, str(ROOT))

from transboat_gym.multiagent import construction_v0  # noqa: E402
from transboat_gym.multiagent import core as core_module  # noqa: E402
from transboat_gym.multiagent.layout import ConstructionDesign  # noqa: E402

TARGET_RATIO = 3.0
#: the 8-boat, 24-block configuration (see the module docstring)
BIG_DESIGN = ConstructionDesign(
    platform_rows=4, origin_x_m=2.6, depot_pitch_x_m=0.45, depot_pitch_y_m=0.55,
    start_noise_m=0.0, start_clearance_m=0.02,
)  # fmt: skip
CONFIGS = {
    "1 boat, 6 blocks (bridge)": {"n_boats": 1, "n_blocks": 6, "layout": "bridge"},
    "8 boats, 24 blocks (platform)": {
        "n_boats": 8, "n_blocks": 24, "layout": "platform", "design": BIG_DESIGN,
    },
}  # fmt: skip


def _time_parallel(cfg: dict, steps: int, repeats: int) -> float:
    env = construction_v0.parallel_env(**cfg, max_cycles=10**9)
    rng = np.random.default_rng(0)
    acts = rng.uniform(-1, 1, (steps, env.core.K, env.core.n_act)).astype(np.float32)
    names = env.possible_agents
    best = float("inf")
    for _ in range(repeats):
        env.reset(seed=0)
        elapsed = 0.0
        for k in range(steps):
            a = {n: acts[k, i] for i, n in enumerate(names) if n in env.agents}
            t0 = time.perf_counter()
            env.step(a)
            elapsed += time.perf_counter() - t0
            if not env.agents:
                env.reset(seed=k)
        best = min(best, elapsed / steps)
    return best


def _time_core(cfg: dict, steps: int, repeats: int) -> float:
    env = construction_v0.parallel_env(**cfg)
    core = env.core
    rng = np.random.default_rng(0)
    acts = rng.uniform(-1, 1, (steps, core.K, core.n_act))
    best = float("inf")
    for _ in range(repeats):
        core.reset(np.random.default_rng(0))
        t0 = time.perf_counter()
        for k in range(steps):
            core.step(acts[k])
        best = min(best, (time.perf_counter() - t0) / steps)
    return best


#: the kernels of ``ConstructionCore.step``, as ``core.py`` names them: (its module-level name,
#: the attribute or None, the piece)
_KERNELS = (
    ("mk", "construction_forces", "forces"),
    ("decode_actions", None, "decode"),
    ("dyn", "plant_step_soa", "plant"),
    ("mk", "settle", "settle"),
    ("resolve_contacts", None, "contacts"),
    ("mk", "construction_transition", "transition"),
    ("mk", "construction_observe", "observe"),
)
_ENV_PIECES = ("env: observations", "env: infos")
_PIECES = (*(p for *_, p in _KERNELS), "core, rest", *_ENV_PIECES, "env, rest")


class _Module:
    """A module with some functions replaced (the rest looked up in it)."""

    def __init__(self, module: Any, replaced: dict[str, Callable]) -> None:
        self._module, self._replaced = module, replaced

    def __getattr__(self, name: str) -> Any:
        return self._replaced.get(name) or getattr(self._module, name)


def _timed(fn: Callable, acc: dict[str, float], piece: str) -> Callable:
    def call(*args: Any) -> Any:
        t0 = time.perf_counter()
        out = fn(*args)
        acc[piece] += time.perf_counter() - t0
        return out

    return call


@contextmanager
def _kernels_timed(acc: dict[str, float]) -> Iterator[None]:
    """``core.py``'s kernels replaced by timed wrappers that add into ``acc``."""
    saved = {name: getattr(core_module, name) for name, _, _ in _KERNELS}
    replaced: dict[str, dict[str, Callable]] = {}
    for name, attr, piece in _KERNELS:
        if attr is None:
            setattr(core_module, name, _timed(saved[name], acc, piece))
        else:
            replaced.setdefault(name, {})[attr] = _timed(getattr(saved[name], attr), acc, piece)
    for name, funcs in replaced.items():
        setattr(core_module, name, _Module(saved[name], funcs))
    try:
        yield
    finally:
        for name, fn in saved.items():
            setattr(core_module, name, fn)


def _time_pieces(cfg: dict, steps: int, repeats: int) -> dict[str, float]:
    """Per piece, the best over the repeats of its mean time per ``ParallelEnv.step`` [s] (the
    workload of :func:`_time_parallel`)."""
    env = construction_v0.parallel_env(**cfg, max_cycles=10**9)
    rng = np.random.default_rng(0)
    acts = rng.uniform(-1, 1, (steps, env.core.K, env.core.n_act)).astype(np.float32)
    names = env.possible_agents
    best = dict.fromkeys(_PIECES, float("inf"))
    acc = dict.fromkeys(_PIECES, 0.0)
    core_step, observations, infos = env.core.step, env._observations, env._infos
    env.core.step = _timed(core_step, acc, "core")  # type: ignore[method-assign]
    env._observations = _timed(observations, acc, "env: observations")  # type: ignore[method-assign]
    env._infos = _timed(infos, acc, "env: infos")  # type: ignore[method-assign]
    with _kernels_timed(acc):
        for _ in range(repeats):
            env.reset(seed=0)
            acc.update(dict.fromkeys(acc, 0.0), core=0.0, env=0.0)
            for k in range(steps):
                a = {n: acts[k, i] for i, n in enumerate(names) if n in env.agents}
                t0 = time.perf_counter()
                env.step(a)
                acc["env"] += time.perf_counter() - t0
                if not env.agents:  # the reset's kernels are not timed
                    kept = dict(acc)
                    env.reset(seed=k)
                    acc.update(kept)
            kernels = sum(acc[p] for *_, p in _KERNELS)
            acc["core, rest"] = acc["core"] - kernels
            acc["env, rest"] = acc["env"] - acc["core"] - sum(acc[p] for p in _ENV_PIECES)
            for p in _PIECES:
                best[p] = min(best[p], acc[p] / steps)
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--steps", type=int, default=400)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--pieces", action="store_true", help="also time the pieces of a step")
    args = ap.parse_args()
    print(f"python {platform.python_version()}, {platform.machine()}, {platform.processor()}")
    for cfg in CONFIGS.values():  # compile (or load from the cache) outside the timing
        _time_core(cfg, 5, 1)
        _time_parallel(cfg, 5, 1)
    rows = {}
    for name, cfg in CONFIGS.items():
        rows[name] = (
            _time_core(cfg, args.steps, args.repeats),
            _time_parallel(cfg, args.steps, args.repeats),
        )
    print(f"{'configuration':32s} {'core step [us]':>15s} {'parallel step [us]':>19s}")
    for name, (core, par) in rows.items():
        print(f"{name:32s} {core * 1e6:15.1f} {par * 1e6:19.1f}")
    small, big = rows.values()
    for level, k in (("core", 0), ("parallel", 1)):
        ratio = big[k] / small[k]
        verdict = "meets" if ratio <= TARGET_RATIO else "MISSES"
        print(f"ratio ({level}): {ratio:.2f} x ({verdict} the target of {TARGET_RATIO:.0f} x)")
    if args.pieces:
        small, big = (_time_pieces(cfg, args.steps, args.repeats) for cfg in CONFIGS.values())
        print(f"\n{'piece of ParallelEnv.step':26s} {'1 x 6 [us]':>11s} {'8 x 24 [us]':>12s} "
              f"{'ratio':>6s}")  # fmt: skip
        for p in _PIECES:
            print(f"{p:26s} {small[p] * 1e6:11.2f} {big[p] * 1e6:12.2f} {big[p] / small[p]:6.1f}")


if __name__ == "__main__":
    main()
