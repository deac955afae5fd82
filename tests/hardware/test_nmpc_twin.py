"""The NMPC closed loop through the digital twin on the tracking square."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import transboat_gym  # noqa: F401  (registers the ids)
from transboat_gym.backends import make_hardware_env

from .conftest import need_hw_extra

need_hw_extra()
from transboat_gym.backends.hardware.twin import DigitalTwin  # noqa: E402

STEPS = 800  # one lap: 80 s of the 3 m square at 0.15 m/s


def _mae(env, steps=STEPS):
    import baselines

    # the twin's filtered pose can leave a solve at its iteration cap; apply its best iterate
    nmpc = baselines.NMPC(env, on_failure="apply")
    obs, info = env.reset(seed=0)
    state, errs = None, []
    for k in range(steps):
        a, state = nmpc.predict(obs, state, episode_start=np.array([k == 0]))
        obs, _, term, _, info = env.step(a)
        assert not term
        errs.append(info["position_error_m"])
    return float(np.mean(errs[100:]))  # t in [10, 80] s: after the approach


@pytest.mark.timeout(300)
def test_nmpc_tracks_the_square_through_the_twin(clock):
    """One lap on the virtual clock, with the default safety timeouts: a solve takes no
    virtual time, so a loaded machine slows the lap down but cannot trip the link or step
    timeout (it did at time_scale 4 and load 3-5: ``no telemetry for 0.220 s``).
    The MAE over t in [10, 80] s below 2 cm and within 150x the pure simulation's (the
    simulation's error is near the model's own floor, so the factor is large while the
    twin's error stays at the scale of the Motive filter's lag and the integer pulse
    widths). On the paper model, twin and spec: the hardware path's own error (on the realistic
    plant the NMPC, which does not model the thrust lag, is tens of mm off in simulation too:
    docs/design/sysid.md)."""
    sim = gym.make("TransBoat/Tracking-v0", trajectory="square", obs_mode="controller")
    q0 = sim.reset(seed=0)[1]["q"]
    sim_mae = _mae(sim)
    with DigitalTwin(q0=q0, clock=clock, fidelity="paper") as twin:
        env = make_hardware_env(
            "TransBoat/Tracking-v0", twin.config(), trajectory="square", obs_mode="controller",
            clock=clock, fidelity="paper",
        )  # fmt: skip
        try:
            twin_mae = _mae(env)
        finally:
            env.close()
    print(f"NMPC square MAE: twin {1e3 * twin_mae:.2f} mm, sim {1e3 * sim_mae:.3f} mm")
    assert twin_mae < min(150 * sim_mae, 0.02), (twin_mae, sim_mae)
