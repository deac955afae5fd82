"""The construction core's own bookkeeping, set up by writing its state (the env's tests go
through the public API: ``test_construction_api``)."""

from __future__ import annotations

import numpy as np
import pytest

from transboat_gym.multiagent.core import ConstructionCore
from transboat_gym.multiagent.kernels import TERMS


def test_a_boat_captures_carries_and_the_team_places():
    """Scripted: boat 0 sits at a block's face with the magnet on, captures it and is paid;
    the block placed by moving the boat (rigid carry) to its slot pays the whole team."""
    c = ConstructionCore(2, 6, "bridge")
    c.reset(np.random.default_rng(0))
    K = c.K
    # block 0's face looks toward +x; put boat 0's interface 1 cm in front of it, facing it
    bx, by, bpsi = c.q[:3, K]
    nx, ny = -np.sin(bpsi), np.cos(bpsi)
    arm = c.L0 + c.docking.interface_offset_m
    fx, fy = bx + c.half[1] * nx, by + c.half[1] * ny
    c.q[:, 0] = [fx + (arm + 0.01) * nx, fy + (arm + 0.01) * ny, np.arctan2(-ny, -nx), 0, 0, 0]
    c.q[:3, 1] = [0.5, 2.0, 0.0]
    c.observe()
    act = np.zeros((2, 5))
    act[0, 4] = 1.0
    picked = False
    for _ in range(20):
        c.step(act)
        if c.carried[0] >= 0:
            picked = True
            assert c.terms[0, TERMS.index("pickup")] > 0
            break
    assert picked
    assert c.carrier[0] == 0
    j = int(c.carried[0])
    # carry it into slot 0 by moving the boat there (rigid carry)
    slot = c.slots[0]
    d = c.l[0] + arm + c.half[1]
    psi = slot[2] - np.pi / 2
    c.q[:, 0] = [slot[0] - d * np.cos(psi), slot[1] - d * np.sin(psi), psi, 0, 0, 0]
    c.step(act)
    assert c.slot_of[j] == 0 and c.n_filled == 1
    assert c.held[0]
    for i in (0, 1):
        assert c.terms[i, TERMS.index("placement")] == pytest.approx(50.0)
