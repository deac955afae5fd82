"""The same envs under Ray RLlib (new API stack): one iteration with 0 and 2 env runners.

Ray pins gymnasium 1.2.x, so these run in their own venv (``tools/test_rllib.sh``, called by CI)
and skip elsewhere.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

ray = pytest.importorskip(
    "ray",
    reason="needs the distributed extra; Ray pins gymnasium 1.2, so CI runs these in their own "
    "venv with tools/test_rllib.sh",
)
pytest.importorskip("ray.rllib")

from agents.rllib import train_rllib  # noqa: E402

pytestmark = pytest.mark.ray


@pytest.fixture(scope="module")
def ray_session():
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield
    ray.shutdown()


@pytest.mark.parametrize("runners", [0, 2])
def test_one_rllib_iteration_trains_and_checkpoints(ray_session, tmp_path, runners):
    result = train_rllib(
        "TransBoat/Tracking-v0",
        "ppo",
        out=tmp_path,
        num_env_runners=runners,
        iterations=1,
        train_batch_size=400,
        env_kwargs={"max_episode_steps": 100},
    )
    assert result["num_timesteps"] >= 400
    run = Path(result["run"])
    assert (run / "rllib").is_dir() and any((run / "rllib").iterdir())
    summary = json.loads((run / "rllib_summary.json").read_text())
    assert summary["history"][0]["iteration"] == 1


def test_unknown_rllib_algorithm_is_a_clear_error(tmp_path):
    with pytest.raises(ValueError, match="supports ppo, sac"):
        train_rllib("TransBoat/Tracking-v0", "td3", out=tmp_path, iterations=1)
