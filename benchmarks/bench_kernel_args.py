"""What a numba kernel's arguments cost per call: a packed float array against a NamedTuple of
the same floats or a structured array, and separate arrays against a NamedTuple of them.

The task kernels (``tasks/{tracking,docking,bridge}.py``, ``multiagent/kernels.py``) take their
constants as packed float arrays with named indices (``tasks.bridge_design.PICK_X`` ...) and the
bridge, docking and construction kernels their per-env task state as one structured (record)
array (``tasks.bridge.BRIDGE_STATE``, ``tasks.docking.DOCKING_STATE``,
``multiagent.kernels.BOAT_STATE`` / ``BLOCK_STATE``), because a NamedTuple is unboxed field by
field on every call: a few microseconds against a single env's step of ~8 us
(``bench_envs.py``), where a structured array costs about what a plain one does.

Run: ``python benchmarks/bench_kernel_args.py [--calls N] [--repeats K]``. Figures are best-of-K.
"""

from __future__ import annotations

import argparse
import time
from typing import NamedTuple

import numpy as np
from numba import njit

N_CONSTANTS = 17  # as tasks.bridge_design.pack's D
N_STATE = 10


class Constants(NamedTuple):
    c0: float
    c1: float
    c2: float
    c3: float
    c4: float
    c5: float
    c6: float
    c7: float
    c8: float
    c9: float
    c10: float
    c11: float
    c12: float
    c13: float
    c14: float
    c15: float
    c16: float


class State(NamedTuple):
    s0: np.ndarray
    s1: np.ndarray
    s2: np.ndarray
    s3: np.ndarray
    s4: np.ndarray
    s5: np.ndarray
    s6: np.ndarray
    s7: np.ndarray
    s8: np.ndarray
    s9: np.ndarray


@njit(cache=True)
def _packed(D, q):
    return D[3] + q[0, 0]


@njit(cache=True)
def _named(c, q):
    return c.c3 + q[0, 0]


@njit(cache=True)
def _record(R, q):
    return R[0].c3 + q[0, 0]


@njit(cache=True)
def _separate(s0, s1, s2, s3, s4, s5, s6, s7, s8, s9):
    return s0[0, 0] + s1[0, 0]


@njit(cache=True)
def _grouped(s):
    return s.s0[0, 0] + s.s1[0, 0]


def best_us(fn, args: tuple, calls: int, repeats: int) -> float:
    fn(*args)
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(calls):
            fn(*args)
        best = min(best, (time.perf_counter() - t0) / calls)
    return best * 1e6


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--calls", type=int, default=100_000)
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    D = np.arange(float(N_CONSTANTS))
    record = np.zeros(1, dtype=[(f"c{k}", "f8") for k in range(N_CONSTANTS)])
    q = np.zeros((6, 1))
    state = [np.zeros((6, 1)) for _ in range(N_STATE)]
    rows = [
        (f"packed float array D ({N_CONSTANTS},)", _packed, (D, q)),
        (f"NamedTuple of {N_CONSTANTS} floats", _named, (Constants(*D.tolist()), q)),
        (f"structured array (1,) of {N_CONSTANTS} fields", _record, (record, q)),
        (f"{N_STATE} separate arrays", _separate, tuple(state)),
        (f"NamedTuple of {N_STATE} arrays", _grouped, (State(*state),)),
    ]
    print("per call, dispatch and unboxing included")
    for label, fn, a in rows:
        print(f"  {label:40s} {best_us(fn, a, args.calls, args.repeats):7.2f} us")


if __name__ == "__main__":
    main()
