"""The agent bundle format: plain files, checked before anything is read, no pickle.

An agent bundle (format 2) is a directory of three files:

* ``manifest.json``: ``{"format": 2, "sha256": {"agent.json": <hex>, "weights.pt": <hex>}}``,
  the SHA-256 digest of every other file; checked before any of them is read.
* ``agent.json``: what the agent is (algorithm, env id and options, frame stack, action scale,
  observation normalisation as plain numbers, the command and configuration that reproduce it,
  its evaluation) and the *recipe* of its policy network (``policy``: the SB3 policy alias, its
  constructor arguments as JSON, the observation and action spaces it was built on).
* ``weights.pt``: the policy's ``state_dict``, tensors only, read with
  ``torch.load(..., weights_only=True)``.

Loading rebuilds the policy from the recipe (classes only from an allow-list: SB3's policy
aliases of the algorithm, torch activations and optimisers, SB3's flatten extractor) and loads the
tensors into it: nothing in a bundle is unpickled, so a crafted file cannot run code. Every field
is checked (:func:`check_meta`), errors naming the field. SB3's own ``model.zip`` (format 1) is
not read, since its ``data`` entry holds cloudpickle: ``tools/convert_agent.py`` converts one
you trust.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from transboat_gym.files import first_mismatch, sha256_file
from transboat_gym.validation import reject_unknown

__all__ = [
    "BUNDLE_FORMAT",
    "MANIFEST",
    "META",
    "WEIGHTS",
    "BundleError",
    "check_meta",
    "check_spaces",
    "decode_value",
    "encode_value",
    "manifest_for",
    "space_from_json",
    "space_to_json",
    "verify_manifest",
]

BUNDLE_FORMAT = 2
MANIFEST = "manifest.json"
META = "agent.json"
WEIGHTS = "weights.pt"
#: A frame stack above this is surely a typo (the shipped agents use 1).
MAX_FRAME_STACK = 64
_MAX_JSON_BYTES = 16 << 20

#: Top-level fields of ``agent.json``.
META_FIELDS = (
    "name", "algo", "env_id", "env_kwargs", "seed", "num_timesteps", "train_wall_s", "command",
    "config", "frame_stack", "action_scale", "evaluation", "obs_normalization", "policy",
)  # fmt: skip
NORM_FIELDS = ("mean", "var", "epsilon", "clip_obs")
POLICY_FIELDS = ("class", "kwargs", "observation_space", "action_space")


class BundleError(ValueError):
    """An agent bundle that is incomplete, fails its manifest or has a field out of range."""


def manifest_for(directory: Path) -> dict[str, Any]:
    """The manifest of the bundle files written in ``directory``."""
    return {
        "format": BUNDLE_FORMAT,
        "sha256": {name: sha256_file(directory / name) for name in (META, WEIGHTS)},
    }


def read_json(path: Path, what: str) -> Any:
    """A JSON file of at most 16 MiB, every failure a :class:`BundleError` naming it."""
    try:
        if path.stat().st_size > _MAX_JSON_BYTES:
            raise BundleError(f"{what} {path} is larger than {_MAX_JSON_BYTES >> 20} MiB")
        return json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise BundleError(f"{what} {path} does not exist") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise BundleError(f"{what} {path} is not valid JSON ({exc})") from None


def verify_manifest(directory: Path) -> None:
    """Check ``directory``'s files against its ``manifest.json`` before any is read."""
    manifest_file = directory / MANIFEST
    if not manifest_file.is_file():
        old = (
            " (it holds an SB3 model.zip, format 1)" if (directory / "model.zip").is_file() else ""
        )
        raise BundleError(
            f"agent bundle {directory} has no {MANIFEST}{old}: bundles are loaded only in format "
            f"{BUNDLE_FORMAT} ({MANIFEST}, {META}, {WEIGHTS}; no pickle). An SB3 model.zip can "
            "run code when it is loaded; convert one you trust with "
            "`python tools/convert_agent.py DIR`"
        )
    manifest = read_json(manifest_file, "agent manifest")
    if not isinstance(manifest, dict) or manifest.get("format") != BUNDLE_FORMAT:
        got = manifest.get("format") if isinstance(manifest, dict) else manifest
        raise BundleError(f"{manifest_file}: format must be {BUNDLE_FORMAT}, got {got!r}")
    digests = manifest.get("sha256")
    if not isinstance(digests, dict) or set(digests) != {META, WEIGHTS}:
        listed = sorted(digests) if isinstance(digests, dict) else digests
        raise BundleError(f"{manifest_file}: sha256 must list {META} and {WEIGHTS}, got {listed}")
    bad = first_mismatch(directory, digests)
    if bad is not None and bad[1] == "missing":
        raise BundleError(f"agent bundle {directory}: {bad[0]} is missing")
    if bad is not None:
        raise BundleError(
            f"agent bundle {directory}: {bad[0]} does not match its SHA-256 in {MANIFEST} "
            "(truncated, changed or replaced)"
        )


# ---------------------------------------------------------------------------- the recipe
def _allowed_classes() -> dict[str, type]:
    """Qualified name -> class for every class a recipe may name."""
    import torch
    from stable_baselines3.common.torch_layers import FlattenExtractor

    names = {f"torch.nn.{n}": getattr(torch.nn, n)
             for n in ("ReLU", "Tanh", "ELU", "LeakyReLU", "SiLU", "GELU", "Identity")}  # fmt: skip
    names.update({f"torch.optim.{n}": getattr(torch.optim, n)
                  for n in ("Adam", "AdamW", "RMSprop", "SGD")})  # fmt: skip
    names["stable_baselines3.FlattenExtractor"] = FlattenExtractor
    return names


def encode_value(value: Any, where: str) -> Any:
    """A policy constructor argument as JSON: classes as ``{"class": name}`` from the
    allow-list, containers recursively; anything else is a ``BundleError`` naming ``where``."""
    if isinstance(value, type):
        for name, cls in _allowed_classes().items():
            if cls is value:
                return {"class": name}
        raise BundleError(f"{where}: class {value.__module__}.{value.__qualname__} is not one a "
                          f"bundle may name ({', '.join(_allowed_classes())})")  # fmt: skip
    if isinstance(value, dict):
        return {str(k): encode_value(v, f"{where}.{k}") for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [encode_value(v, f"{where}[{i}]") for i, v in enumerate(value)]
    if isinstance(value, np.generic):
        return value.item()
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    raise BundleError(f"{where}: {type(value).__name__} {value!r} cannot be stored in a bundle")


def decode_value(value: Any, where: str) -> Any:
    """Inverse of :func:`encode_value`; a class not on the allow-list is a ``BundleError``."""
    if isinstance(value, dict):
        if set(value) == {"class"}:
            classes = _allowed_classes()
            if value["class"] not in classes:
                raise BundleError(f"{where}: class {value['class']!r} is not allowed; allowed: "
                                  f"{', '.join(classes)}")  # fmt: skip
            return classes[value["class"]]
        return {k: decode_value(v, f"{where}.{k}") for k, v in value.items()}
    if isinstance(value, list):
        return [decode_value(v, f"{where}[{i}]") for i, v in enumerate(value)]
    return value


def space_to_json(space: Any) -> dict[str, Any]:
    """A ``gymnasium.spaces.Box`` as plain numbers (bounds may be +-inf)."""
    from gymnasium import spaces

    if not isinstance(space, spaces.Box):
        raise BundleError(f"only Box spaces can be stored in a bundle, got {space}")
    return {
        "type": "Box",
        "shape": list(space.shape),
        "dtype": str(space.dtype),
        "low": space.low.astype(np.float64).ravel().tolist(),
        "high": space.high.astype(np.float64).ravel().tolist(),
    }


def space_from_json(data: Any, where: str) -> Any:
    """The ``Box`` :func:`space_to_json` wrote; a malformed one is a ``BundleError``."""
    from gymnasium import spaces

    if not isinstance(data, dict):
        raise BundleError(f"{where} must be an object, got {data!r}")
    reject_unknown(
        data, ("type", "shape", "dtype", "low", "high"), f"field in {where}", error=BundleError
    )
    if data.get("type") != "Box" or data.get("dtype") not in ("float32", "float64"):
        raise BundleError(f"{where} must be a float32/float64 Box, got {data.get('type')!r} "
                          f"{data.get('dtype')!r}")  # fmt: skip
    shape = data.get("shape")
    if not (isinstance(shape, list) and len(shape) == 1 and _is_int(shape[0]) and shape[0] >= 1):
        raise BundleError(f"{where}.shape must be [n] with n >= 1, got {shape!r}")
    try:
        low = np.asarray(data["low"], dtype=np.float64)
        high = np.asarray(data["high"], dtype=np.float64)
    except (KeyError, TypeError, ValueError):
        raise BundleError(f"{where}: low and high must be lists of numbers") from None
    if low.shape != tuple(shape) or high.shape != tuple(shape) or not np.all(low <= high):
        raise BundleError(f"{where}: low and high must be {shape[0]} numbers with low <= high")
    dtype = np.dtype(data["dtype"])
    return spaces.Box(low.astype(dtype), high.astype(dtype), shape=tuple(shape), dtype=dtype)


def check_spaces(recipe_obs: Any, recipe_act: Any, env_obs: Any, env_act: Any, frame_stack: int,
                 where: str) -> None:  # fmt: skip
    """The env's spaces (``env_id`` with ``env_kwargs``) must be those the weights were built on:
    observations stacked ``frame_stack`` times as ``VecFrameStack`` does, the same actions."""
    d = int(np.prod(env_obs.shape))
    if recipe_obs.shape != (d * frame_stack,) or not (
        np.array_equal(recipe_obs.low, np.repeat(env_obs.low, frame_stack))
        and np.array_equal(recipe_obs.high, np.repeat(env_obs.high, frame_stack))
    ):
        raise BundleError(
            f"{where}: env_id and env_kwargs give observations of shape {env_obs.shape} "
            f"(x frame_stack {frame_stack}), but the policy was built on "
            f"{recipe_obs.shape}: the bundle's env_id, env_kwargs or frame_stack was changed"
        )
    if recipe_act.shape != env_act.shape or not (
        np.array_equal(recipe_act.low, env_act.low)
        and np.array_equal(recipe_act.high, env_act.high)
    ):
        raise BundleError(
            f"{where}: env_id and env_kwargs give actions {env_act}, but the policy was built on "
            f"{recipe_act}: the bundle's env_id or env_kwargs was changed"
        )


# ---------------------------------------------------------------------------- field checks
def _is_int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _finite(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _vector(value: Any, n: int, field: str) -> np.ndarray:
    if not isinstance(value, list) or not all(_finite(x) for x in value):
        raise BundleError(f"{field} must be a list of finite numbers, got {str(value)[:80]}")
    if len(value) != n:
        raise BundleError(
            f"{field} has {len(value)} entries; the policy takes {n} observations "
            "(observation size x frame_stack)"
        )
    return np.asarray(value, dtype=np.float64)


def check_meta(meta: Any, where: str) -> dict[str, Any]:
    """Check every field of an ``agent.json`` (``where``: the file, for the messages) that does
    not need torch or the env; returns it. Range errors name the field and what is allowed."""
    from .algos import ALGOS

    if not isinstance(meta, dict):
        raise BundleError(f"{where} must hold a JSON object, got {type(meta).__name__}")
    reject_unknown(meta, META_FIELDS, f"field in {where}:", error=BundleError)
    for key in ("algo", "env_id", "policy"):
        if key not in meta:
            raise BundleError(f"{where} lacks {key!r}")
    if meta["algo"] not in ALGOS:
        raise BundleError(f"{where}: algo must be one of {', '.join(ALGOS)}, got {meta['algo']!r}")
    for key in ("name", "env_id", "command"):
        if key in meta and not isinstance(meta[key], str):
            raise BundleError(f"{where}: {key} must be a string, got {meta[key]!r}")
    if not meta["env_id"].startswith("TransBoat/"):
        raise BundleError(f"{where}: env_id must be a TransBoat/ env id, got {meta['env_id']!r}")
    for key in ("env_kwargs", "config", "evaluation"):
        if not isinstance(meta.get(key, {}), dict):
            raise BundleError(f"{where}: {key} must be an object, got {meta[key]!r}")
    for key in ("seed", "num_timesteps"):
        if key in meta and not (_is_int(meta[key]) and meta[key] >= 0):
            raise BundleError(f"{where}: {key} must be an integer >= 0, got {meta[key]!r}")
    if "train_wall_s" in meta and not (_finite(meta["train_wall_s"]) and meta["train_wall_s"] >= 0):
        raise BundleError(f"{where}: train_wall_s must be a number >= 0 [s], "
                          f"got {meta['train_wall_s']!r}")  # fmt: skip
    k = meta.get("frame_stack", 1)
    if not (_is_int(k) and 1 <= k <= MAX_FRAME_STACK):
        raise BundleError(f"{where}: frame_stack must be an integer in [1, {MAX_FRAME_STACK}], "
                          f"got {k!r}")  # fmt: skip
    s = meta.get("action_scale", 1.0)
    if not (_finite(s) and 0.0 < s <= 1.0):
        raise BundleError(f"{where}: action_scale must be a number in (0, 1] (the fraction of "
                          f"the thrusters' range the agent commands), got {s!r}")  # fmt: skip
    policy = meta["policy"]
    if not isinstance(policy, dict):
        raise BundleError(f"{where}: policy must be an object, got {policy!r}")
    reject_unknown(policy, POLICY_FIELDS, f"field in {where} policy:", error=BundleError)
    if not isinstance(policy.get("class"), str) or not isinstance(policy.get("kwargs"), dict):
        raise BundleError(f"{where}: policy.class must be a string and policy.kwargs an object")
    obs_space = space_from_json(
        policy.get("observation_space"), f"{where} policy.observation_space"
    )
    space_from_json(policy.get("action_space"), f"{where} policy.action_space")
    decode_value(policy["kwargs"], f"{where} policy.kwargs")
    if obs_space.shape[0] % k:
        raise BundleError(f"{where}: the policy's {obs_space.shape[0]} observations are not a "
                          f"multiple of frame_stack {k}")  # fmt: skip
    norm = meta.get("obs_normalization")
    if norm is not None:
        _check_normalization(norm, obs_space.shape[0], f"{where} obs_normalization")
    return meta


def _check_normalization(norm: Any, n: int, where: str) -> None:
    if not isinstance(norm, dict):
        raise BundleError(f"{where} must be an object or null, got {norm!r}")
    reject_unknown(norm, NORM_FIELDS, f"field in {where}:", error=BundleError)
    missing = [f for f in NORM_FIELDS if f not in norm]
    if missing:
        raise BundleError(f"{where} lacks {', '.join(missing)}")
    _vector(norm["mean"], n, f"{where}.mean")
    var = _vector(norm["var"], n, f"{where}.var")
    if np.any(var < 0):
        i = int(np.argmin(var))
        raise BundleError(f"{where}.var must be >= 0 (a variance), got {var[i]} at index {i}")
    eps = norm["epsilon"]
    if not (_finite(eps) and 0 < eps <= 1):
        raise BundleError(f"{where}.epsilon must be a number in (0, 1], got {eps!r}")
    clip = norm["clip_obs"]
    if not (_finite(clip) and clip > 0):
        raise BundleError(f"{where}.clip_obs must be a positive number, got {clip!r}")
