"""Trained agents as policies like any other: ``agents.load(name_or_path).predict(obs)``.

An *agent bundle* (:mod:`agents.bundle`) is a directory with ``manifest.json`` (the SHA-256 of
the other files), ``agent.json`` (the algorithm, the env id and options it was trained on, the
observation normalisation as plain numbers, the policy's recipe, the command that reproduces it
and its evaluation) and ``weights.pt`` (the policy's tensors). Loading checks the digests, then
every field, rebuilds the policy from its recipe and reads the tensors with
``weights_only=True``: nothing is unpickled. ``train.py`` writes one at ``<run>/agent/``; the
shipped agents live in ``agents/pretrained/<name>/``.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np

from transboat_gym.files import atomic_write, atomic_write_text

from .bundle import (
    MANIFEST,
    META,
    WEIGHTS,
    BundleError,
    check_meta,
    check_spaces,
    decode_value,
    encode_value,
    manifest_for,
    read_json,
    space_from_json,
    space_to_json,
    verify_manifest,
)

__all__ = [
    "PRETRAINED_DIR",
    "BundleError",
    "LoadedAgent",
    "available",
    "bundle_dir",
    "export_agent",
    "load",
    "read_meta",
]

PRETRAINED_DIR = Path(__file__).resolve().parent / "pretrained"


class LoadedAgent:
    """A trained SB3 policy behind SB3's ``predict``, with its observation normalisation.

    ``model`` is the SB3 policy network (``BasePolicy``: ``predict``, ``observation_space``,
    ``action_space``), rebuilt from the bundle's recipe; ``meta`` the checked ``agent.json``.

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
    """The bundle directory of a shipped name, a bundle directory (or a file in it) or a train.py
    run directory."""
    text = os.fspath(name_or_path)
    shipped = PRETRAINED_DIR / text
    if "/" not in text and (shipped / META).is_file():
        return shipped
    path = Path(text)
    if path.is_file():
        path = path.parent
    if path.is_dir() and (path / META).is_file():
        return path
    if path.is_dir() and (path / "agent" / META).is_file():  # a train.py run directory
        return path / "agent"
    raise ValueError(
        f"no agent {text!r}: give a shipped name ({', '.join(available()) or 'none shipped'}), "
        f"an agent bundle directory ({MANIFEST}, {META}, {WEIGHTS}) or a train.py run directory"
    )


def read_meta(name_or_path: str | os.PathLike[str]) -> tuple[Path, dict[str, Any]]:
    """An agent's bundle directory and its checked ``agent.json``, without loading torch: the
    manifest's digests first, then every field (:func:`agents.bundle.check_meta`)."""
    path = bundle_dir(name_or_path)
    verify_manifest(path)
    where = str(path / META)
    return path, check_meta(read_json(path / META, "agent file"), where)


def _zero_schedule(_progress: float) -> float:
    return 0.0


def _build_policy(path: Path, meta: dict[str, Any], device: str) -> Any:
    """The SB3 policy the recipe describes, with the bundle's tensors (``weights_only``)."""
    import gymnasium as gym
    import torch

    from .algos import algo_class

    where = str(path / META)
    recipe = meta["policy"]
    cls = algo_class(meta["algo"])
    aliases = getattr(cls, "policy_aliases", {})
    if recipe["class"] not in aliases:
        raise BundleError(f"{where}: policy.class must be one of {meta['algo']}'s policies "
                          f"({', '.join(aliases)}), got {recipe['class']!r}")  # fmt: skip
    obs_space = space_from_json(recipe["observation_space"], f"{where} policy.observation_space")
    act_space = space_from_json(recipe["action_space"], f"{where} policy.action_space")
    env_id, env_kwargs = meta["env_id"], dict(meta.get("env_kwargs", {}))
    if env_id not in gym.registry:
        ours = sorted(k for k in gym.registry if k.startswith("TransBoat/"))
        raise BundleError(f"{where}: env_id {env_id!r} is not registered; registered: {ours}")
    try:
        env = gym.make(env_id, **env_kwargs)
    except (TypeError, ValueError) as exc:
        raise BundleError(f"{where}: env_kwargs {env_kwargs} rejected by {env_id}: {exc}") from None
    try:
        check_spaces(obs_space, act_space, env.observation_space, env.action_space,
                     int(meta.get("frame_stack", 1)), where)  # fmt: skip
    finally:
        env.close()
    kwargs = decode_value(recipe["kwargs"], f"{where} policy.kwargs")
    try:
        policy = aliases[recipe["class"]](obs_space, act_space, _zero_schedule, **kwargs)
    except (TypeError, ValueError, KeyError) as exc:
        raise BundleError(f"{where}: policy.kwargs do not build {recipe['class']}: {exc}") from None
    weights = path / WEIGHTS
    try:
        state = torch.load(weights, map_location=device, weights_only=True)
    except Exception as exc:  # an UnpicklingError for anything but tensors
        raise BundleError(f"cannot read {weights} as tensors only: {type(exc).__name__}: {exc}"
                          ) from None  # fmt: skip
    if not isinstance(state, dict) or not all(isinstance(v, torch.Tensor) for v in state.values()):
        raise BundleError(f"{weights} must hold a mapping of names to tensors")
    try:
        policy.load_state_dict(state, strict=True)
    except RuntimeError as exc:
        raise BundleError(f"{weights} does not fit the policy of {where}: {exc}") from None
    policy.to(device)
    policy.set_training_mode(False)
    return policy


def load(name_or_path: str | os.PathLike[str], device: str = "cpu") -> LoadedAgent:
    """Load a shipped agent by name, an agent bundle directory or a train.py run directory.

    Nothing is unpickled (:mod:`agents.bundle`); a bundle that fails its manifest, has a field
    out of range or whose env id and options give other spaces than its policy's is a
    :class:`BundleError` (a ``ValueError``) naming the file and the field."""
    path, meta = read_meta(name_or_path)
    return LoadedAgent(_build_policy(path, meta, device), meta, path)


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


def policy_recipe(model: Any) -> dict[str, Any]:
    """The JSON recipe of ``model``'s policy (``agent.json``'s ``policy``)."""
    cls_name = next(
        (alias for alias, c in type(model).policy_aliases.items() if c is model.policy_class), None
    )
    if cls_name is None:
        raise BundleError(f"policy class {model.policy_class.__name__} has no alias of "
                          f"{type(model).__name__}: only its aliases can be bundled")  # fmt: skip
    params = model.policy._get_constructor_parameters()
    for key in ("observation_space", "action_space", "lr_schedule"):
        params.pop(key, None)
    return {
        "class": cls_name,
        "kwargs": encode_value(params, "policy.kwargs"),
        "observation_space": space_to_json(model.policy.observation_space),
        "action_space": space_to_json(model.policy.action_space),
    }


def export_agent(
    out_dir: str | Path, model: Any, vecnormalize: Any | None, meta: dict[str, Any]
) -> Path:
    """Write an agent bundle (``weights.pt``, ``agent.json``, then ``manifest.json``), each file
    atomically; the manifest last, so a crash in between leaves a bundle that fails its check."""
    import torch

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    state = {k: v.detach().cpu() for k, v in model.policy.state_dict().items()}
    atomic_write(out / WEIGHTS, lambda tmp: torch.save(state, tmp))
    full = {
        **meta,
        "obs_normalization": normalization_stats(vecnormalize),
        "policy": policy_recipe(model),
    }
    atomic_write_text(out / META, json.dumps(full, indent=1, default=str) + "\n")
    check_meta(json.loads((out / META).read_text()), str(out / META))
    atomic_write_text(out / MANIFEST, json.dumps(manifest_for(out), indent=1) + "\n")
    return out
