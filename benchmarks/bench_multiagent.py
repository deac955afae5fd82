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

    python benchmarks/bench_multiagent.py [--steps 400] [--repeats 5]
"""

from __future__ import annotations

import argparse
import importlib.util
import platform
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if importlib.util.find_spec("transboat_gym") is None:  # run from a checkout, not installed
    sys.path.insert(0, str(ROOT))

from transboat_gym.multiagent import construction_v0  # noqa: E402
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


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--steps", type=int, default=400)
    ap.add_argument("--repeats", type=int, default=5)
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


if __name__ == "__main__":
    main()
