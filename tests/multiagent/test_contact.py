"""Contact physics of the construction core: bounded interpenetration, conserved momentum.

The core's own tests: they build a ``ConstructionCore`` and call its contact solver's private
kernels and state (``contact._collect``, ``core._base``) directly."""

from __future__ import annotations

import math

import numpy as np
import pytest

from transboat_gym.multiagent import contact
from transboat_gym.multiagent.contact import ContactParams
from transboat_gym.multiagent.core import ConstructionCore
from transboat_gym.tasks.blocks import BlockParams

#: the stated bound: the projection's slop plus 1 mm
MAX_DEPTH_M = ContactParams().slop_m + 0.001


def _undamped_core() -> ConstructionCore:
    """One boat and one block with no hydrodynamic damping at all (``TransBoatParams`` rejects
    ``X_u = 0``, so the linear damping rows of the kernel's coefficients are zeroed here) and
    elastic contact."""
    block = BlockParams(linear_damping_kg_s_m2=0.0, drag_coefficient=0.0)
    core = ConstructionCore(1, 1, "bridge", block=block, contact=ContactParams(restitution=1.0))
    core._base[:, 3:, :] = 0.0
    core.coef[:, 3:, :] = 0.0
    core.reset(np.random.default_rng(0))
    core.q[:] = 0.0
    return core


@pytest.mark.parametrize("form", ["contracted", 0.25])
def test_two_boats_pushed_together_do_not_interpenetrate(form):
    core = ConstructionCore(2, 1, "bridge", form=form)
    core.reset(np.random.default_rng(0))
    r = core.radius[:2].copy()
    # face to face on the y = 1 line, 5 cm apart, both at full thrust toward each other
    core.q[:, 0] = [-r[0] - 0.025, 1.0, 0.0, 0.0, 0.0, 0.0]
    core.q[:, 1] = [r[1] + 0.025, 1.0, np.pi, 0.0, 0.0, 0.0]
    act = np.zeros((2, 5))
    act[:, 1] = act[:, 3] = 1.0  # thrusters 2 and 4 push along body x
    deepest, pressed = 0.0, 0
    for _ in range(100):
        core.step(act)
        d = np.hypot(*(core.q[:2, 1] - core.q[:2, 0]))
        deepest = max(deepest, r[0] + r[1] - d)
        pressed += core.depth_found > MAX_DEPTH_M  # the step itself drove them in deeper
        assert core.depth_left <= MAX_DEPTH_M
        touching = d <= r[0] + r[1]
        assert (core.boat_touched[:2] > 0).tolist() == [touching, touching]
    assert deepest <= MAX_DEPTH_M
    assert pressed >= 20  # (the frictionless discs slide off each other in the end)


def test_a_boat_touching_a_block_is_a_contact_but_not_a_boat_contact():
    core = _undamped_core()
    core.q[:, 0] = [-1.0, 0.0, 0.0, 0.3, 0.0, 0.0]
    core.q[:, 1] = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    touched = 0
    for _ in range(40):
        core.step(np.zeros((1, 5)))
        touched += int(core.touched[0] > 0)
        assert core.boat_touched.sum() == 0
    assert touched > 0


@pytest.mark.parametrize(("offset", "yaw", "rel_tol"), [(0.0, 0.0, 1e-13), (0.15, 0.5, 1e-5)])
def test_momentum_conserved_in_a_boat_block_collision_without_damping(offset, yaw, rel_tol):
    """Head on, nothing turns and the run conserves momentum to rounding; off-centre both bodies
    spin and RK4's own truncation error on the rotating bodies (exact dynamics conserve ``R M
    nu``) shows at 1e-6 relative; the contact itself is exact (next test)."""
    core = _undamped_core()
    core.q[:, 0] = [-1.0, 0.0, 0.0, 0.3, 0.0, 0.0]  # surging toward the block
    core.q[:, 1] = [0.0, offset, yaw, 0.0, 0.0, 0.0]
    p0 = core.momentum().sum(axis=0)
    hit = False
    for _ in range(40):
        core.step(np.zeros((1, 5)))
        hit = hit or core.depth_found > 0.0
    assert hit
    assert np.hypot(core.q[3, 1], core.q[4, 1]) > 0.05  # the block was pushed
    p1 = core.momentum().sum(axis=0)
    np.testing.assert_allclose(p1, p0, rtol=0, atol=rel_tol * np.abs(p0).max())


def test_the_contact_resolution_conserves_momentum_exactly():
    core = _undamped_core()
    rng = np.random.default_rng(5)
    for _ in range(20):
        core.q[:, 0] = [-0.75 + rng.uniform(0, 0.05), rng.uniform(-0.3, 0.3),
                        rng.uniform(-np.pi, np.pi), 0.3, 0.1, rng.uniform(-0.5, 0.5)]  # fmt: skip
        core.q[:, 1] = [0.0, 0.0, rng.uniform(-np.pi, np.pi), -0.1, 0.0, 0.2]
        p0 = core.momentum().sum(axis=0)
        core._settle()
        assert core.depth_found > 0.0
        p1 = core.momentum().sum(axis=0)
        np.testing.assert_allclose(p1, p0, rtol=0, atol=1e-12)


def test_elastic_head_on_collision_keeps_kinetic_energy():
    core = _undamped_core()
    core.q[:, 0] = [-1.0, 0.0, 0.0, 0.3, 0.0, 0.0]
    core.q[:, 1] = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]

    def energy():
        m = [np.polyval(core.coef[b, 0], core.l[0] if b == 0 else 0.0) for b in range(2)]
        return sum(0.5 * m[b] * core.q[3, b] ** 2 for b in range(2))

    e0 = energy()
    for _ in range(40):
        core.step(np.zeros((1, 5)))
    assert core.q[3, 1] > 0.0
    assert energy() == pytest.approx(e0, rel=1e-9)


def test_a_placed_block_does_not_move_when_hit():
    core = ConstructionCore(1, 6, "bridge")
    core.reset(np.random.default_rng(0))
    # place block 0 in slot 0 by hand
    core.q[:3, 1] = core.slots[0]
    core.step(np.zeros((1, 5)))
    assert core.slot_of[0] == 0
    pose = core.q[:3, 1].copy()
    # ram it at full surge
    core.q[:, 0] = [core.slots[0, 0] - 0.9, core.slots[0, 1], 0.0, 0.5, 0.0, 0.0]
    act = np.zeros((1, 5))
    act[0, 1] = act[0, 3] = 1.0
    for _ in range(30):
        core.step(act)
        assert core.depth_left <= MAX_DEPTH_M
    np.testing.assert_array_equal(core.q[:3, 1], pose)


def _contacts_by_pair(cand, n_cand, buf):
    """``{(a, b): rows (n, 5)}`` of the pairs :func:`contact._collect` found in contact."""
    per = contact._MAX_PER_PAIR
    return {
        (int(cand[k, 0]), int(cand[k, 1])): buf[per * k : per * k + cand[k, 2], :5].copy()
        for k in range(n_cand)
        if cand[k, 2] > 0
    }


def test_the_pruned_collection_finds_the_contacts_of_every_pair():
    """The broad phase, the separating-axis rejection and the re-collection of the moved pairs
    only (the projection's) find what the narrow phase finds on every pair, from scratch."""
    rng = np.random.default_rng(7)
    n_discs, n_rects = 3, 12
    B = n_discs + n_rects
    radius = np.zeros(B)
    half = np.array([0.25, 0.2])
    owner, inv = np.arange(B), np.ones((3, B))
    cand, buf, _, body = contact.contact_scratch(B)
    cs, moved = body[3:5], body[5]
    found = 0
    for _ in range(100):
        q = np.zeros((6, B))
        q[:2] = rng.uniform(-1.2, 1.2, (2, B))
        q[2] = rng.uniform(-np.pi, np.pi, B)
        radius[:n_discs] = rng.uniform(0.3, 0.6, n_discs)
        n_cand = contact._candidates(q, radius, half, owner, inv, 0.1, cand)
        moved[:] = 1.0
        contact._collect(q, radius, half, cand, n_cand, cs, moved, buf)
        # a few bodies moved by the projection (less than the broad phase's margin)
        shift = rng.random(B) < 0.3
        q[:2, shift] += rng.uniform(-0.02, 0.02, (2, int(shift.sum())))
        q[2, shift] += rng.uniform(-0.05, 0.05, int(shift.sum()))
        moved[shift] = 1.0
        contact._collect(q, radius, half, cand, n_cand, cs, moved, buf)
        got = _contacts_by_pair(cand, n_cand, buf)

        ref_cs = np.array([[math.cos(p) for p in q[2]], [math.sin(p) for p in q[2]]])
        ref_out = np.zeros((contact._MAX_PER_PAIR, 12))
        want = {}
        for a in range(B):
            for b in range(a + 1, B):
                n = contact._pair(q, ref_cs, a, b, radius, half, ref_out, 0)
                if n:
                    want[(a, b)] = ref_out[:n, :5].copy()
        assert got.keys() == want.keys()
        for ab, rows in want.items():
            np.testing.assert_allclose(got[ab], rows, rtol=0, atol=1e-12)
        found += len(want)
    assert found > 300  # the configurations do overlap (rectangle pairs among them)
