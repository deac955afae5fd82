"""Env throughput against Gymnasium's CartPole, measured side by side in one run.

Targets (issue "Gymnasium environments"):
* single-env ``step()`` through ``gymnasium.make`` (all wrappers on) no slower than 1.3x
  CartPole-v1's ``step()`` (issue 14; it was 2x);
* native vector Tracking at N = 1024 at least half of CartPole's native vector env at N = 1024,
  and at least 5 million env-steps/s at N = 4096.

Run: ``python benchmarks/bench_envs.py [--quick] [--repeats K]``. Figures are best-of-K.
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np

import transboat_gym  # noqa: F401 - registers the ids

TRACKING = "TransBoat/Tracking-v0"


def best_of(fn, n_steps: int, repeats: int) -> float:
    """Best seconds per call of ``fn`` over ``repeats`` runs of ``n_steps`` calls."""
    fn()
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(n_steps):
            fn()
        best = min(best, (time.perf_counter() - t0) / n_steps)
    return best


def single_step_time(env_id: str, action, n_steps: int, repeats: int, **kw) -> float:
    env = gym.make(env_id, **kw)
    env.reset(seed=0)
    # episodes end; reset outside the timed call like a training loop would

    def one():
        _, _, term, trunc, _ = env.step(action)
        if term or trunc:
            env.reset()

    return best_of(one, n_steps, repeats)


def vector_rate(env_id: str, n: int, action, n_steps: int, repeats: int, **kw) -> float:
    env = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", **kw)
    env.reset(seed=0)
    return n / best_of(lambda: env.step(action), n_steps, repeats)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer steps (a smoke run)")
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    k = 0.2 if args.quick else 1.0
    rep = 2 if args.quick else args.repeats

    print("single env, step() through gymnasium.make (wrappers on)")
    t_cp = single_step_time("CartPole-v1", 1, int(20000 * k), rep)
    print(f"  {'CartPole-v1':32s} {t_cp * 1e6:8.2f} us/step")
    zero = np.zeros(4, np.float32)
    rows = []
    for label, kw in [
        ("Tracking (square, contracted)", {}),
        ("Tracking (random, free form)", {"trajectory": "random", "form": "free"}),
    ]:
        act = np.zeros(5 if kw.get("form") == "free" else 4, np.float32)
        t = single_step_time(TRACKING, act if kw else zero, int(20000 * k), rep, **kw)
        rows.append((label, t))
        print(
            f"  {label:32s} {t * 1e6:8.2f} us/step   "
            f"ratio to CartPole {t / t_cp:5.2f}  (target <= 1.3)"
        )

    print("\nnative vector env, env-steps/s")
    header = f"  {'N':>6s} {'CartPole':>12s} {'Tracking':>12s} {'ratio':>7s}"
    print(header)
    for n in (64, 1024, 4096, 16384):
        steps = max(20, int(k * 2_000_000 / n))
        cp = vector_rate("CartPole-v1", n, np.zeros(n, np.int64), steps, rep)
        tr = vector_rate(TRACKING, n, np.zeros((n, 4), np.float32), steps, rep)
        note = ""
        if n == 1024:
            note = "  (target ratio >= 0.5)"
        if n == 4096:
            note = f"  (target >= 5.0 M/s: {'met' if tr >= 5e6 else 'NOT met'})"
        print(f"  {n:6d} {cp / 1e6:10.2f} M {tr / 1e6:10.2f} M {tr / cp:7.2f}{note}")


if __name__ == "__main__":
    main()
