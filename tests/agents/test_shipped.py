"""The shipped agents: they load, act in their env's spaces, and still do what they were
shipped for (regression bounds well above the figures measured when they were trained)."""

from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

import agents
import transboat_gym  # noqa: F401
from agents.loading import PRETRAINED_DIR

SHIPPED = agents.available()


def test_the_issue_s_agents_are_shipped():
    assert {"ppo-tracking-contracted", "ppo-tracking-expanded"} <= set(SHIPPED)
    assert any(n.startswith("ppo-docking") for n in SHIPPED)


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_agent_loads_and_acts_in_its_spaces(name):
    meta = json.loads((PRETRAINED_DIR / name / "agent.json").read_text())
    assert meta["command"].startswith("python train.py") and meta["num_timesteps"] > 0
    assert (PRETRAINED_DIR / name / "weights.pt").stat().st_size < 400_000
    agent = agents.load(name)
    env = gym.make(agent.env_id, **agent.env_kwargs)
    obs, _ = env.reset(seed=0)
    a1, _ = agent.predict(obs)
    a2, _ = agent.predict(obs)
    assert env.action_space.contains(a1.astype(np.float32))
    np.testing.assert_array_equal(a1, a2)
    batch, _ = agent.predict(np.stack([obs, obs]))
    np.testing.assert_allclose(batch[0], a1, atol=1e-6)  # batched matmul rounding


def _tracking_mae(name: str, **env_kw) -> float:
    agent = agents.load(name)
    env = gym.make("TransBoat/Tracking-v0", trajectory="square", form=agent.env_kwargs["form"],
                   **env_kw)  # fmt: skip
    obs, _ = env.reset(seed=100)
    errs = []
    for _ in range(400):
        action, _ = agent.predict(obs)
        obs, _, term, _, info = env.step(action)
        errs.append(info["position_error_m"])
        assert not term
    return float(np.mean(errs[100:]))


@pytest.mark.parametrize("name", ["ppo-tracking-contracted", "ppo-tracking-expanded"])
def test_shipped_tracking_agent_tracks_the_square_in_waves(name):
    """Measured at shipping (retrained on the identified plant, issue 16): 10.5-11.3 mm
    (contracted), 7.5-8.6 mm (expanded) MAE under the turbulent sea with the realistic plant; the
    NMPC gets 38-53 mm there. Bound: 25 mm."""
    mae = _tracking_mae(name, sea_state="turbulent", fidelity="realistic")
    assert mae < 0.025, mae


def test_shipped_docking_agent_docks_in_calm_water():
    agent = agents.load("ppo-docking-contracted")
    docked = 0
    for seed in range(3):
        env = gym.make("TransBoat/Docking-v0", **agent.env_kwargs)
        obs, _ = env.reset(seed=500 + seed)
        for _ in range(3000):
            action, _ = agent.predict(obs)
            obs, _, term, trunc, info = env.step(action)
            if term or trunc:
                break
        docked += bool(info["docked"])
    assert docked >= 2, docked


REFERENCE = PRETRAINED_DIR.parents[1] / "tests" / "agents" / "data" / "shipped_actions.npz"


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_agent_acts_as_its_sb3_model_zip_did(name):
    """The bundles were converted from SB3 model.zip files (tools/convert_agent.py): the same
    actions, bit for bit, on the observations recorded with the old loader."""
    with np.load(REFERENCE) as ref:
        obs, actions, batch = (ref[f"{name}/{k}"] for k in ("obs", "actions", "batch_actions"))
    agent = agents.load(name)
    for o, a in zip(obs, actions, strict=True):
        np.testing.assert_array_equal(agent.predict(o)[0], a)
    np.testing.assert_array_equal(agent.predict(obs)[0], batch)
    assert not (PRETRAINED_DIR / name / "model.zip").exists()
