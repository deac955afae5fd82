"""agents.load under hostile input: nothing in a bundle is unpickled, the manifest is checked
before any file is read, and every field is checked at load, errors naming the field."""

from __future__ import annotations

import base64
import hashlib
import io
import json
import pickle
import re
import shutil
import zipfile
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

import agents
import transboat_gym  # noqa: F401

TRACK = "TransBoat/Tracking-v0"
KW = {"max_episode_steps": 20}


class _Payload:
    """Unpickling this writes ``marker``: what a crafted file would do."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self):
        return (exec, (f"open({str(self.marker)!r}, 'w').write('ran')",))


def _meta() -> dict:
    return {"name": "tiny", "algo": "ppo", "env_id": TRACK, "env_kwargs": dict(KW), "seed": 0,
            "num_timesteps": 0, "command": "", "frame_stack": 1, "action_scale": 1.0}  # fmt: skip


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    """A small untrained PPO agent bundle, and the SB3 model.zip of the same model."""
    from stable_baselines3 import PPO

    root = tmp_path_factory.mktemp("tiny")
    model = PPO("MlpPolicy", gym.make(TRACK, **KW), n_steps=64, batch_size=32, seed=0,
                policy_kwargs={"net_arch": [8, 8]}, device="cpu")  # fmt: skip
    agents.export_agent(root / "bundle", model, None, _meta())
    model.save(root / "model.zip")
    return root


def _copy(tiny: Path, tmp_path: Path) -> Path:
    dst = tmp_path / "agent"
    shutil.copytree(tiny / "bundle", dst)
    return dst


def _reseal(bundle: Path) -> None:
    """Update the manifest's digests, as an attacker who edits the files would."""
    manifest = bundle / "manifest.json"
    if manifest.is_file():
        m = json.loads(manifest.read_text())
        for name in m["sha256"]:
            m["sha256"][name] = hashlib.sha256((bundle / name).read_bytes()).hexdigest()
        manifest.write_text(json.dumps(m))


def _edit(bundle: Path, change) -> None:
    meta = json.loads((bundle / "agent.json").read_text())
    change(meta)
    (bundle / "agent.json").write_text(json.dumps(meta))
    _reseal(bundle)


def _crafted_model_zip(tiny: Path, directory: Path, marker: Path) -> Path:
    """An SB3 model.zip whose ``data`` entry holds a cloudpickle that runs code."""
    directory.mkdir()
    src = zipfile.ZipFile(tiny / "model.zip")
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w") as dst:
        for item in src.infolist():
            blob = src.read(item)
            if item.filename == "data":
                data = json.loads(blob)
                evil = base64.b64encode(pickle.dumps(_Payload(marker))).decode()
                data["learning_rate"] = {":type:": "<class 'function'>", ":serialized:": evil}
                blob = json.dumps(data).encode()
            dst.writestr(item, blob)
    (directory / "model.zip").write_bytes(out.getvalue())
    (directory / "agent.json").write_text(json.dumps(_meta()))
    return directory / "model.zip"


def test_a_crafted_sb3_model_zip_runs_no_code_on_load(tiny, tmp_path):
    marker = tmp_path / "marker"
    model_zip = _crafted_model_zip(tiny, tmp_path / "downloaded", marker)
    for name in (model_zip, model_zip.parent):
        with pytest.raises(ValueError) as err:
            agents.load(name)
        assert not marker.exists(), "loading ran the crafted pickle"
        assert re.search(r"no manifest.json .*convert_agent", str(err.value))


def test_a_benchmark_suite_naming_a_crafted_model_zip_runs_no_code(tiny, tmp_path, capsys):
    from transboat_bench import cli

    marker = tmp_path / "marker"
    model_zip = _crafted_model_zip(tiny, tmp_path / "downloaded", marker)
    suite = tmp_path / "suite.yaml"
    suite.write_text(f"tasks:\n  - env: tracking\n    policies: [{model_zip}]\n"
                     "    max_episode_steps: 5\n    episodes: 1\n")  # fmt: skip
    code = cli.main(["--suite", str(suite), "--out", str(tmp_path / "out"), "--workers", "1",
                     "--quiet", "--no-plots"])  # fmt: skip
    assert not marker.exists(), "the benchmark ran the crafted pickle"
    assert code != 0
    assert "manifest.json" in capsys.readouterr().err


def test_crafted_weights_with_a_matching_manifest_run_no_code(tiny, tmp_path):
    import torch

    bundle = _copy(tiny, tmp_path)
    marker = tmp_path / "marker"
    torch.save({"evil": _Payload(marker)}, bundle / "weights.pt")
    _reseal(bundle)
    with pytest.raises(ValueError, match=r"weights.pt as tensors only"):
        agents.load(bundle)
    assert not marker.exists()


def test_a_file_changed_after_the_manifest_is_refused(tiny, tmp_path):
    bundle = _copy(tiny, tmp_path)
    meta = json.loads((bundle / "agent.json").read_text())
    meta["action_scale"] = 0.5
    (bundle / "agent.json").write_text(json.dumps(meta))
    with pytest.raises(ValueError, match=r"agent.json does not match its SHA-256"):
        agents.load(bundle)


def test_an_exported_bundle_loads_and_acts_as_its_model(tiny):
    from stable_baselines3 import PPO

    agent = agents.load(tiny / "bundle")
    model = PPO.load(tiny / "model.zip", device="cpu")  # our own file: trusted
    obs = np.random.default_rng(0).normal(size=(16, agent.obs_dim)).astype(np.float32)
    np.testing.assert_array_equal(agent.predict(obs)[0], model.predict(obs, deterministic=True)[0])


def _norm(n=18, **over):
    return {"mean": [0.0] * n, "var": [1.0] * n, "epsilon": 1e-8, "clip_obs": 10.0, **over}


BAD_FIELDS = {
    "mean-length": (
        lambda m: m.update(obs_normalization=_norm(mean=[0.5])),
        r"obs_normalization.mean has 1 entries; the policy takes 18",
    ),
    "var-length": (
        lambda m: m.update(obs_normalization=_norm(var=[1.0] * 17)),
        r"obs_normalization.var has 17 entries",
    ),
    "var-negative": (
        lambda m: m.update(obs_normalization=_norm(var=[1.0] * 17 + [-2.0])),
        r"obs_normalization.var must be >= 0 .* -2.0 at index 17",
    ),
    "var-nan": (
        lambda m: m.update(obs_normalization=_norm(var=[float("nan")] * 18)),
        r"obs_normalization.var must be a list of finite numbers",
    ),
    "epsilon": (
        lambda m: m.update(obs_normalization=_norm(epsilon=-1)),
        r"obs_normalization.epsilon must be a number in \(0, 1\]",
    ),
    "clip": (
        lambda m: m.update(obs_normalization=_norm(clip_obs=0)),
        r"obs_normalization.clip_obs must be a positive number",
    ),
    "norm-unknown": (
        lambda m: m.update(obs_normalization=_norm(scale=2)),
        r"unknown field in .*obs_normalization: 'scale'",
    ),
    "frame-stack-0": (
        lambda m: m.update(frame_stack=0),
        r"frame_stack must be an integer in \[1, 64\], got 0",
    ),
    "frame-stack-str": (lambda m: m.update(frame_stack="2"), r"frame_stack must be an integer"),
    "frame-stack-changed": (
        lambda m: m.update(frame_stack=2),
        r"observations of shape \(18,\) \(x frame_stack 2\)",
    ),
    "action-scale": (
        lambda m: m.update(action_scale=1e9),
        r"action_scale must be a number in \(0, 1\] .* got 1000000000.0",
    ),
    "env-id": (
        lambda m: m.update(env_id="TransBoat/Docking-v0"),
        r"env_id and env_kwargs give observations of shape \(22,\)",
    ),
    "env-id-unknown": (
        lambda m: m.update(env_id="TransBoat/Sailing-v0"),
        r"env_id 'TransBoat/Sailing-v0' is not registered",
    ),
    "env-kwargs": (
        lambda m: m.update(env_kwargs={"colour": "red"}),
        r"env_kwargs \{'colour': 'red'\} rejected by TransBoat/Tracking-v0",
    ),
    "algo": (lambda m: m.update(algo="dqn"), r"algo must be one of ppo, sac, td3, tqc"),
    "unknown-field": (lambda m: m.update(weights="x"), r"unknown field in .*: 'weights'"),
    "class": (
        lambda m: m["policy"]["kwargs"].update(activation_fn={"class": "os.system"}),
        r"policy.kwargs.activation_fn: class 'os.system' is not allowed",
    ),
    "policy-class": (
        lambda m: (
            m["policy"].update({"class": "CnnPolicy"})
            or m["policy"].update({"class": "EvilPolicy"})
        ),
        r"policy.class must be one of ppo's policies",
    ),
    "seed": (lambda m: m.update(seed=-1), r"seed must be an integer >= 0, got -1"),
}


@pytest.mark.parametrize("case", list(BAD_FIELDS))
def test_bundle_fields_are_checked_at_load(tiny, tmp_path, case):
    change, message = BAD_FIELDS[case]
    bundle = _copy(tiny, tmp_path)
    _edit(bundle, change)
    with pytest.raises(ValueError, match=message):
        agents.load(bundle)
