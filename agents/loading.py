"""Trained agents as policies like any other: ``agents.load(name_or_path).predict(obs)``.

An *agent bundle* is a directory with ``model.zip`` (the SB3 model) and ``agent.json``: the
algorithm, the env id and options it was trained on, the observation normalisation (the
``VecNormalize`` statistics as plain numbers, so no pickle is needed to use it), the command that
reproduces it and its evaluation. ``train.py`` writes one at ``<run>/agent/``; the shipped agents
live in ``agents/pretrained/<name>/``.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np

from transboat_gym.files import atomic_write, atomic_write_text

__all__ = [
    "PRETRAINED_DIR",
    "LoadedAgent",
    "available",
    "bundle_dir",
    "export_agent",
    "load",
    "read_meta",
]

PRETRAINED_DIR = Path(__file__).resolve().parent / "pretrained"


class LoadedAgent:
    """A trained SB3 model behind SB3's ``predict``, with its observation normalisation.

    ``predict`` defaults to ``deterministic=True`` (an agent loaded to be evaluated); observations
    are normalised exactly as ``VecNormalize`` did during training. An agent trained with
    ``frame_stack = k`` keeps its last ``k`` observations in the ``state`` that ``predict``
    returns (zeros at an ``episode_start``, as ``VecFrameStack`` does) and normalises the stack,
    so pass the state back on the next call, as ``evaluate_policy`` does. An agent trained with
    ``action_scale = s`` returns its policy's action times ``s``, as the env received it.
    """

    def __init__(self, model: Any, meta: dict[str, Any], path: Path) -> None:
        self.model = model
        self.meta = meta
        self.path = path
        self.name = str(meta.get("name", path.name))
        self.algo = str(meta["algo"])
        self.env_id = str(meta["env_id"])
        self.env_kwargs: dict[str, Any] = dict(meta.get("env_kwargs", {}))
        norm = meta.get("obs_normalization")
        if norm is not None:
            self._mean = np.asarray(norm["mean"], dtype=np.float64)
            self._std = np.sqrt(np.asarray(norm["var"], dtype=np.float64) + float(norm["epsilon"]))
            self._clip = float(norm["clip_obs"])
        else:
            self._mean = None
        self.frame_stack = int(meta.get("frame_stack", 1))
        self.action_scale = float(meta.get("action_scale", 1.0))
        self.observation_space = model.observation_space
        self.action_space = model.action_space
        self.obs_dim = self.observation_space.shape[-1] // self.frame_stack

    def normalize(self, observation: np.ndarray) -> np.ndarray:
        obs = np.asarray(observation, dtype=np.float64)
        if self._mean is None:
            return obs.astype(np.float32)
        return np.clip((obs - self._mean) / self._std, -self._clip, self._clip).astype(np.float32)

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        obs = np.asarray(observation)
        if obs.shape[-1:] != (self.obs_dim,):
            raise ValueError(
                f"agent {self.name!r} takes observations of shape ({self.obs_dim},) "
                f"(trained on {self.env_id} with {self.env_kwargs}), got {obs.shape}"
            )
        x = obs.astype(np.float32)
        if self.frame_stack > 1:
            x, state = self._stack(x, state, episode_start)
        action, _ = self.model.predict(self.normalize(x), deterministic=deterministic)
        if self.action_scale != 1.0:
            action = (action * self.action_scale).astype(action.dtype)
        return action, (state if self.frame_stack > 1 else None)

    def _stack(self, x: np.ndarray, state: Any, episode_start: Any) -> tuple[np.ndarray, Any]:
        single = x.ndim == 1
        xb = x[None] if single else x
        n, d = xb.shape[0], self.obs_dim
        if state is None:
            stack = np.zeros((n, d * self.frame_stack), dtype=np.float32)
        else:
            stack = np.array(state, dtype=np.float32).reshape(n, d * self.frame_stack)
        if episode_start is not None:
            stack[np.asarray(episode_start, dtype=bool).reshape(n)] = 0.0
        stack = np.concatenate([stack[:, d:], xb], axis=1)
        return (stack[0] if single else stack), stack

    def __repr__(self) -> str:
        return f"LoadedAgent({self.name!r}, {self.algo}, {self.env_id}, {self.env_kwargs})"


def available() -> list[str]:
    """Names of the shipped agents (``agents/pretrained/<name>/``)."""
    if not PRETRAINED_DIR.is_dir():
        return []
    return sorted(
        p.name for p in PRETRAINED_DIR.iterdir() if (p / "agent.json").is_file()
    )  # fmt: skip


def bundle_dir(name_or_path: str | os.PathLike[str]) -> Path:
    text = os.fspath(name_or_path)
    shipped = PRETRAINED_DIR / text
    if "/" not in text and (shipped / "agent.json").is_file():
        return shipped
    path = Path(text)
    if path.is_file() and path.suffix == ".zip":
        path = path.parent
    if path.is_dir() and (path / "agent.json").is_file():
        return path
    if path.is_dir() and (path / "agent" / "agent.json").is_file():  # a train.py run directory
        return path / "agent"
    raise ValueError(
        f"no agent {text!r}: give a shipped name ({', '.join(available()) or 'none shipped'}), "
        "an agent directory with agent.json and model.zip, or a train.py run directory"
    )


def read_meta(name_or_path: str | os.PathLike[str]) -> tuple[Path, dict[str, Any]]:
    """An agent's bundle directory and its checked ``agent.json``, without loading torch."""
    path = bundle_dir(name_or_path)
    try:
        meta = json.loads((path / "agent.json").read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ValueError(f"{path / 'agent.json'} is not valid JSON ({exc})") from None
    for key in ("algo", "env_id"):
        if key not in meta:
            raise ValueError(f"{path / 'agent.json'} lacks {key!r}")
    return path, meta


def load(name_or_path: str | os.PathLike[str], device: str = "cpu") -> LoadedAgent:
    """Load a shipped agent by name, an agent bundle directory or a train.py run directory."""
    from .algos import algo_class

    path, meta = read_meta(name_or_path)
    cls = algo_class(meta["algo"])
    model_file = path / "model.zip"
    if not model_file.is_file():
        raise ValueError(f"agent {path} has no model.zip")
    try:
        model = cls.load(model_file, device=device)
    except Exception as exc:  # SB3 raises many kinds on a damaged zip
        raise ValueError(f"cannot load {model_file}: {type(exc).__name__}: {exc}") from exc
    return LoadedAgent(model, meta, path)


def normalization_stats(vecnormalize: Any | None) -> dict[str, Any] | None:
    """``VecNormalize``'s observation statistics as JSON-ready numbers."""
    if vecnormalize is None or not getattr(vecnormalize, "norm_obs", False):
        return None
    rms = vecnormalize.obs_rms
    return {
        "mean": np.asarray(rms.mean).tolist(),
        "var": np.asarray(rms.var).tolist(),
        "epsilon": float(vecnormalize.epsilon),
        "clip_obs": float(vecnormalize.clip_obs),
    }


def export_agent(
    out_dir: str | Path, model: Any, vecnormalize: Any | None, meta: dict[str, Any]
) -> Path:
    """Write an agent bundle (``model.zip`` + ``agent.json``) atomically."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    atomic_write(
        out / "model.zip", lambda tmp: model.save(tmp, exclude=["replay_buffer", "rollout_buffer"])
    )
    full = {**meta, "obs_normalization": normalization_stats(vecnormalize)}
    atomic_write_text(out / "agent.json", json.dumps(full, indent=1, default=str) + "\n")
    return out
