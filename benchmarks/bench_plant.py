"""Speed of the composed plant: ``plant_step``'s numpy loop against its compiled path.

Prints, measured side by side in one run,

    (a) ``plant_step(..., fast=False)``: the numpy reference loop (sub-steps of thrust lag,
        wave loads, current, ``step_plant``, roll and pitch, each function checking its inputs);
    (b) ``plant_step(...)``: the compiled path (``composed.composed_step``), checked once;

as boat-steps per second and microseconds per call for N = 1, 64, 1024 boats, in the paper's
pool waves (``PlantConfig.realistic()``: 40 JONSWAP components, 5 sub-steps) and in calm water
(``realistic(sea=None)``), both without the sensor (which costs the same on both paths and runs
per env in the envs). Then the ``TransBoat/Tracking-v0`` env with ``sea_state="turbulent"`` and
``fidelity="realistic"``: one env's ``step()`` through ``gymnasium.make`` and the native vector
env at N = 1024, with the envs' ``plant_step`` forced onto the numpy loop ("before") and as
shipped ("after").

    python benchmarks/bench_plant.py            # the full table (~1 min)
    python benchmarks/bench_plant.py --quick    # fewer, shorter repeats

Every figure is the best of ``--repeats`` samples, each about ``--budget`` seconds long; the
numpy and the compiled samples of a row are interleaved, so that a load that comes and goes on
a shared machine weighs on both alike.
"""

from __future__ import annotations

import argparse
import contextlib
import functools
import importlib.util
import platform
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if importlib.util.find_spec("transboat_gym") is None:  # run from a checkout, not installed
    sys.path.insert(0, str(ROOT))

import gymnasium as gym  # noqa: E402

import transboat_gym  # noqa: E402, F401 - registers the ids
from transboat_gym.dynamics import plant  # noqa: E402

SIZES = (1, 64, 1024)
TRACKING = "TransBoat/Tracking-v0"
ENV_OPTIONS = {"sea_state": "turbulent", "fidelity": "realistic"}


def best_time(fn: Callable[[], object], repeats: int, budget: float) -> float:
    """Best seconds per call of ``fn`` over ``repeats`` samples of about ``budget`` s each."""
    return best_times([fn], repeats, budget)[0]


def best_times(fns: list[Callable[[], object]], repeats: int, budget: float) -> list[float]:
    """:func:`best_time` of each of ``fns``, their samples interleaved, so that a load that
    comes and goes on a shared machine weighs on all of them alike."""
    inner = []
    for fn in fns:
        fn()
        t = time.perf_counter()
        fn()
        inner.append(max(1, int(budget / max(time.perf_counter() - t, 1e-7))))
    best = [float("inf")] * len(fns)
    for _ in range(repeats):
        for i, fn in enumerate(fns):
            t = time.perf_counter()
            for _ in range(inner[i]):
                fn()
            best[i] = min(best[i], (time.perf_counter() - t) / inner[i])
    return best


def plant_call(config: plant.PlantConfig, n: int, fast: bool) -> Callable[[], object]:
    """One control step of ``n`` boats from a state 2 s into a run (waves and lag settled)."""
    rng = np.random.default_rng(0)
    q0 = np.zeros((n, 6))
    q0[:, 2] = rng.uniform(-np.pi, np.pi, n)
    l = rng.uniform(0.0, 0.5, n)
    state = plant.plant_reset(config, rng, q0, l)
    f = rng.uniform(-10.0, 10.0, (n, 4))
    for _ in range(20):
        state, _ = plant.plant_step(config, state, f, l, 0.1, rng)
    return functools.partial(plant.plant_step, config, state, f, l, 0.1, rng, fast=fast)


def plant_table(repeats: int, budget: float) -> None:
    print("plant_step, one control step (dt = 0.1 s), boat-steps/s and us per call")
    head = (
        f"{'case':>10} | {'N':>5} | {'numpy /s':>10} | {'fast /s':>11} | "
        f"{'numpy us':>10} | {'fast us':>9} | {'fast/numpy':>10}"
    )
    print(head)
    print("-" * len(head))
    for case, config in (
        ("turbulent", plant.PlantConfig.realistic(sensor=None)),
        ("calm", plant.PlantConfig.realistic(sea=None, sensor=None)),
    ):
        for n in SIZES:
            calls = [plant_call(config, n, False), plant_call(config, n, True)]
            t_np, t_fast = best_times(calls, repeats, budget)
            print(
                f"{case:>10} | {n:5d} | {n / t_np:10.4g} | {n / t_fast:11.4g} | "
                f"{t_np * 1e6:10.1f} | {t_fast * 1e6:9.1f} | {t_np / t_fast:9.1f}x"
            )


@contextlib.contextmanager
def numpy_plant() -> Iterator[None]:
    """The envs' ``plant_mod.plant_step`` with ``fast=False`` (the "before" of this change)."""
    original = plant.plant_step
    plant.plant_step = functools.partial(original, fast=False)
    try:
        yield
    finally:
        plant.plant_step = original


def env_single_step() -> Callable[[], None]:
    env = gym.make(TRACKING, **ENV_OPTIONS)
    env.reset(seed=0)
    action = np.zeros(4, np.float32)

    def one() -> None:
        _, _, term, trunc, _ = env.step(action)
        if term or trunc:
            env.reset()

    return one


def env_vector_step(n: int) -> Callable[[], None]:
    env = gym.make_vec(TRACKING, num_envs=n, vectorization_mode="vector_entry_point", **ENV_OPTIONS)
    env.reset(seed=0)
    action = np.zeros((n, 4), np.float32)
    return lambda: env.step(action)


def on_numpy_plant(fn: Callable[[], None]) -> Callable[[], None]:
    def run() -> None:
        with numpy_plant():
            fn()

    return run


def env_table(repeats: int, budget: float) -> None:
    print(f"\n{TRACKING}, {ENV_OPTIONS}")
    for label, make, unit in (
        ("single env step() [us]", env_single_step, 1e6),
        ("vector env N=1024 step() [ms]", functools.partial(env_vector_step, 1024), 1e3),
    ):
        before, after = best_times([on_numpy_plant(make()), make()], repeats, budget)
        print(
            f"  {label:30s} before {before * unit:9.1f}   after {after * unit:9.1f}   "
            f"{before / after:5.1f}x"
        )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer, shorter repeats")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--budget", type=float, default=0.3, help="seconds per sample")
    args = ap.parse_args()
    repeats = 2 if args.quick else args.repeats
    budget = 0.05 if args.quick else args.budget
    print(f"{platform.processor() or platform.machine()}, python {platform.python_version()}")
    plant_table(repeats, budget)
    env_table(repeats, budget)


if __name__ == "__main__":
    main()
