"""The fleet kernels' shortcuts agree with the single-boat task's functions they stand for.
The kernels' own tests: they call them on a ``ConstructionCore``'s packed arrays (``core._P``,
``core._D``) and private kernels (``_free_faces``, ``_nearest_free``)."""

from __future__ import annotations

import numpy as np

from transboat_gym.multiagent import kernels as mk
from transboat_gym.multiagent.core import ConstructionCore
from transboat_gym.tasks import pickup


def test_nearest_free_block_is_the_one_pickup_gives_bit_for_bit():
    """``_free_faces``/``_nearest_free`` take ``tasks.pickup.pickup_geometry``'s face centre and
    interface (once per call instead of once per boat and block); held equal on random scenes,
    some blocks taken."""
    core = ConstructionCore(4, 6, "bridge")
    core.reset(np.random.default_rng(0))
    rng = np.random.default_rng(1)
    K, M = core.K, core.M
    for _ in range(50):
        q = core.q.copy()
        q[:2] = rng.uniform(-2.5, 2.5, (2, K + M))
        q[2] = rng.uniform(-np.pi, np.pi, K + M)
        q[3:] = rng.normal(0.0, 0.2, (3, K + M))
        carrier = np.where(rng.random(M) < 0.2, 0, -1).astype(np.int64)
        slot_of = np.where(rng.random(M) < 0.2, 1, -1).astype(np.int64)
        l = rng.uniform(0.0, 0.25, K)
        faces = np.zeros((2, M))
        mk._free_faces(q, K, carrier, slot_of, core._D, faces)
        qb = np.ascontiguousarray(q[:, K:])
        for i in range(K):
            got = mk._nearest_free(q, i, l, carrier, slot_of, faces, core._P)
            best, want = np.inf, -1
            for j in range(M):
                if carrier[j] >= 0 or slot_of[j] >= 0:
                    continue
                out = pickup.pickup_geometry(*q[:6, i], 0.0, 0.0, l[i], qb, j, core._P, core._D)
                ix, iy, fx, fy = out[7:11]
                assert (faces[0, j], faces[1, j]) == (fx, fy)
                d = (fx - ix) ** 2 + (fy - iy) ** 2
                if d < best:
                    best, want = d, j
            assert got == want
