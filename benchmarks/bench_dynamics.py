"""Speed of the physics step: the numpy reference against the compiled kernels.

Prints boat-steps per second of one RK4 step of the paper model for several batch sizes, for

    (a) ``fossen.step_reference``: plain batched numpy, rows ``(N, 6)``;
    (b) ``kernels.paper_step_soa``: the envs' kernel, columns ``(6, N)``, preallocated output;
    (c) ``dynamics.step``: the public, checked entry point on rows;

with (b)/(a) and (c)/(a) from the same run, plus the single-boat latency, the import time and
the numba compile time (cold, then from the disk cache), each in a fresh interpreter.

    python benchmarks/bench_dynamics.py            # the full table (~1 min)
    python benchmarks/bench_dynamics.py --quick    # fewer, shorter repeats
    python benchmarks/bench_dynamics.py --parallel # also the multi-threaded kernel

Every figure is the best of ``--repeats`` samples (``time.perf_counter``), each long enough
(``--budget`` seconds) to swamp the timer; the machine is shared, so the best is the figure
that means something.
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import platform
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from functools import partial
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if importlib.util.find_spec("transboat_gym") is None:  # run from a checkout, not installed
    sys.path.insert(0, str(ROOT))

from transboat_gym.dynamics import PAPER_PARAMS, fossen, kernels, step, step_plant  # noqa: E402

SIZES = (1, 64, 1024, 16384, 65536)


def best_time(fn: Callable[[], object], repeats: int, budget: float) -> float:
    """Best seconds per call of ``fn`` over ``repeats`` samples of about ``budget`` s each."""
    fn()
    t = time.perf_counter()
    fn()
    once = max(time.perf_counter() - t, 1e-7)
    inner = max(1, int(budget / once))
    best = float("inf")
    for _ in range(repeats):
        t = time.perf_counter()
        for _ in range(inner):
            fn()
        best = min(best, (time.perf_counter() - t) / inner)
    return best


def inputs(n: int, rng: np.random.Generator) -> dict[str, np.ndarray]:
    q = rng.normal(size=(n, 6)) * [10.0, 10.0, 1.0, 1.0, 0.5, 0.8]
    q[:, 2] = rng.uniform(-50.0, 50.0, n)
    return {"q": q, "f": rng.uniform(-40.0, 40.0, (n, 4)), "l": rng.uniform(0.0, 0.5, n)}


def throughput_table(sizes: list[int], repeats: int, budget: float, parallel: bool) -> None:
    rng = np.random.default_rng(0)
    coef, L0 = kernels.coefficients(PAPER_PARAMS)
    l_shared = np.array([0.25])
    head = (
        f"{'N':>6} | {'numpy ref':>10} | {'kernel SoA':>10} | {'public step':>11} | "
        f"{'SoA/numpy':>9} | {'step/numpy':>10} | {'SoA l,params':>12} | {'plant SoA':>9}"
    )
    if parallel:
        head += f" | {'SoA threads':>11}"
    print("boat-steps per second (M/s), paper model, one RK4 step, dt = 0.05 s, one thread")
    if parallel:
        import numba

        kernels.paper_step_soa_parallel(
            np.zeros((6, 1)), np.zeros((4, 1)), l_shared, 0.05, coef, L0, np.empty((6, 1))
        )
        print(
            f"  SoA threads: paper_step_soa_parallel on {numba.get_num_threads()} threads "
            f"({numba.threading_layer()} layer)"
        )
    print("  SoA l,params: per-boat l and per-boat (randomised) parameters")
    print("  plant SoA: with tau_ext, current and quad_drag per boat")
    print(head)
    print("-" * len(head))
    for n in sizes:
        d = inputs(n, rng)
        q, f = d["q"], d["f"]
        qs, fs, out = np.ascontiguousarray(q.T), np.ascontiguousarray(f.T), np.empty((6, n))
        per_boat = PAPER_PARAMS.randomize(rng, n) if n > 1 else PAPER_PARAMS
        coef_n, _ = kernels.coefficients(per_boat)
        extras = [np.ascontiguousarray(rng.normal(size=(k, n)) * s) for k, s in ((3, 2), (2, 0.3))]
        extras.append(np.abs(rng.normal(size=(3, n))) * 5.0)
        soa, plant = kernels.paper_step_soa, kernels.plant_step_soa
        t_ref = best_time(partial(fossen.step_reference, q, f, 0.25, 0.05), repeats, budget)
        t_soa = best_time(partial(soa, qs, fs, l_shared, 0.05, coef, L0, out), repeats, budget)
        t_step = best_time(partial(step, q, f, 0.25, 0.05), repeats, budget)
        t_pb = best_time(partial(soa, qs, fs, d["l"], 0.05, coef_n, L0, out), repeats, budget)
        t_plant = best_time(
            partial(plant, qs, fs, d["l"], 0.05, coef, L0, *extras, out), repeats, budget
        )
        row = (
            f"{n:>6} | {n / t_ref / 1e6:>10.3g} | {n / t_soa / 1e6:>10.1f} | "
            f"{n / t_step / 1e6:>11.1f} | {t_ref / t_soa:>8.1f}x | {t_ref / t_step:>9.1f}x | "
            f"{n / t_pb / 1e6:>12.1f} | {n / t_plant / 1e6:>9.1f}"
        )
        if parallel:
            par = partial(kernels.paper_step_soa_parallel, qs, fs, l_shared, 0.05, coef, L0, out)
            t_par = best_time(par, repeats, budget)
            row += f" | {n / t_par / 1e6:>11.1f}"
        print(row, flush=True)


def latency(repeats: int, budget: float) -> None:
    from numba import njit

    @njit(cache=False)
    def noop(q, f, l, dt, coef, L0):  # the dispatcher's own cost with these arguments
        return q

    rng = np.random.default_rng(1)
    d = inputs(1, rng)
    q, f = d["q"][0], d["f"][0]
    coef, L0 = kernels.coefficients(PAPER_PARAMS)
    c0 = coef[0]
    q1, f1, o1, l1 = q[None].copy(), f[None].copy(), np.empty((1, 6)), np.array([0.25])
    rows = [
        ("np.add of two (6,) arrays", lambda: np.add(q, q)),
        ("empty numba call, same arguments", lambda: noop(q, f, 0.25, 0.05, c0, L0)),
        ("kernels.paper_step_single", lambda: kernels.paper_step_single(q, f, 0.25, 0.05, c0, L0)),
        (
            "kernels.paper_step_single_into",
            lambda: kernels.paper_step_single_into(q, f, 0.25, 0.05, c0, L0, o1[0]),
        ),
        (
            "kernels.paper_step_aos (N = 1)",
            lambda: kernels.paper_step_aos(q1, f1, l1, 0.05, coef, L0, o1),
        ),
        ("dynamics.step, one boat (checked)", lambda: step(q, f, 0.25, 0.05)),
        ("dynamics.step_plant, one boat", lambda: step_plant(q, f, 0.25, 0.05, tau_ext=[1, 0, 0])),
        ("fossen.step_reference, one boat", lambda: fossen.step_reference(q, f, 0.25, 0.05)),
    ]
    print("\nsingle-boat latency (us per step; x np.add: the ratio to the first row, same run)")
    ref = None
    for name, fn in rows:
        t = best_time(fn, repeats, budget)
        ref = ref or t
        print(f"  {name:<36} {t * 1e6:8.2f}  {t / ref:7.1f}x np.add")


def _run(code: str, env: dict[str, str]) -> list[float]:
    res = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True
    )
    return [float(x) for x in res.stdout.split()]


def import_time(repeats: int) -> None:
    code = (
        "import time; t = time.perf_counter(); import transboat_gym; t1 = time.perf_counter();"
        "import transboat_gym.dynamics; t2 = time.perf_counter(); import sys;"
        "print(t1 - t, t2 - t, float('numba' in sys.modules))"
    )
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    runs = [_run(code, env) for _ in range(max(3, repeats))]
    pkg, dyn = min(r[0] for r in runs), min(r[1] for r in runs)
    numba_loaded = "yes" if runs[0][2] else "no"
    print(f"\nimport time (fresh interpreter, best of {len(runs)})")
    print(f"  import transboat_gym            {pkg * 1e3:8.1f} ms")
    print(
        f"  import transboat_gym.dynamics   {dyn * 1e3:8.1f} ms   (numba imported: {numba_loaded})"
    )


def compile_time() -> None:
    code = (
        "import time; t0 = time.perf_counter(); import numpy as np;"
        "from transboat_gym.dynamics import step, kernels; t1 = time.perf_counter();"
        "step(np.zeros((2, 6)), np.zeros(4), 0.1, 0.05); t2 = time.perf_counter();"
        "step(np.zeros(6), np.zeros(4), 0.1, 0.05); t3 = time.perf_counter();"
        "print(t1 - t0, t2 - t1, t3 - t2)"
    )
    print("\nfirst call in a fresh interpreter (numba import + compile or cache load), s")
    print(f"  {'':<8} {'batched kernels':>16} {'single boat':>12}")
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "PYTHONPATH": str(ROOT), "NUMBA_CACHE_DIR": cache}
        for label in ("cold", "cached"):
            _, batched, single = _run(code, env)
            print(f"  {label:<8} {batched:>16.2f} {single:>12.2f}")


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--quick", action="store_true", help="3 repeats of 0.02 s each")
    p.add_argument("--sizes", type=int, nargs="+", default=list(SIZES), help="batch sizes N")
    p.add_argument("--repeats", type=int, default=None, help="samples per figure (default 9)")
    p.add_argument("--budget", type=float, default=None, help="seconds per sample (0.05)")
    p.add_argument("--parallel", action="store_true", help="also the multi-threaded kernel")
    p.add_argument("--no-compile", action="store_true", help="skip the cold-compile subprocess")
    args = p.parse_args(argv)
    repeats = args.repeats or (3 if args.quick else 9)
    budget = args.budget or (0.02 if args.quick else 0.05)

    import numba

    print(
        f"# {platform.processor() or platform.machine()}, {os.cpu_count()} cpus, python "
        f"{platform.python_version()}, numpy {np.__version__}, numba {numba.__version__}"
    )
    throughput_table(args.sizes, repeats, budget, args.parallel)
    latency(repeats, budget)
    import_time(repeats)
    if not args.no_compile:
        compile_time()


if __name__ == "__main__":
    main()
