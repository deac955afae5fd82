"""Hyperparameter files in the RL Zoo's format, checked against the algorithm they configure.

A file under ``agents/configs/`` (``sac.yml``, ``ppo.yml``...) maps env ids to their
hyperparameters, as ``rl_zoo3`` does::

    TransBoat/Tracking-v0:
      n_envs: 8
      n_timesteps: 200000
      policy: MlpPolicy
      normalize: "{'norm_obs': True, 'norm_reward': False}"
      env_kwargs: {trajectory: random}
      learning_rate: lin_7.3e-4
      policy_kwargs: "dict(net_arch=[64, 64])"

The keys the Zoo itself consumes (:data:`ZOO_KEYS`) are split off; every other key goes to the
algorithm's constructor, and a key the algorithm does not take is a ``ValueError`` that lists
the ones it does. ``policy_kwargs`` and ``normalize`` may be written as the Zoo writes them (a
Python literal string) or as YAML mappings; strings are parsed without ``eval``.
"""

from __future__ import annotations

import ast
import inspect
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from transboat_gym.validation import read_text_file

__all__ = [
    "ZOO_KEYS",
    "TrainConfig",
    "config_path",
    "load_config",
    "parse_literal",
    "parse_overrides",
]

CONFIG_DIR = Path(__file__).resolve().parent / "configs"

#: Keys of a Zoo entry that configure the run rather than the algorithm.
ZOO_KEYS = (
    "n_envs", "n_timesteps", "policy", "normalize", "normalize_kwargs", "env_kwargs",
    "eval_env_kwargs", "vec_env", "max_episode_steps", "frame_stack", "noise_type", "noise_std",
    "action_scale",
)  # fmt: skip
NOISE_TYPES = ("normal", "ornstein-uhlenbeck")

# Names allowed inside a policy_kwargs string; resolved lazily to torch classes.
_TORCH_NAMES = ("ReLU", "Tanh", "ELU", "LeakyReLU", "SiLU", "GELU")


@dataclass
class TrainConfig:
    """One resolved entry: the env it trains on, the run settings and the algorithm kwargs."""

    env_id: str
    algo: str
    n_envs: int = 8
    n_timesteps: int = 100_000
    policy: str = "MlpPolicy"
    normalize: dict[str, Any] | None = None
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    eval_env_kwargs: dict[str, Any] = field(default_factory=dict)
    vec_env: str = "native"
    frame_stack: int = 1
    action_scale: float = 1.0
    noise_type: str | None = None
    noise_std: float = 0.1
    hyperparams: dict[str, Any] = field(default_factory=dict)
    source: str = ""

    def as_zoo_entry(self) -> dict[str, Any]:
        """The entry as it would be written in a Zoo file (for the run's ``config.yml``)."""
        out: dict[str, Any] = {
            "n_envs": self.n_envs,
            "n_timesteps": self.n_timesteps,
            "policy": self.policy,
            "vec_env": self.vec_env,
        }
        if self.frame_stack > 1:
            out["frame_stack"] = self.frame_stack
        if self.action_scale != 1.0:
            out["action_scale"] = self.action_scale
        if self.noise_type is not None:
            out["noise_type"] = self.noise_type
            out["noise_std"] = self.noise_std
        if self.normalize is not None:
            out["normalize"] = dict(self.normalize)
        if self.env_kwargs:
            out["env_kwargs"] = dict(self.env_kwargs)
        if self.eval_env_kwargs:
            out["eval_env_kwargs"] = dict(self.eval_env_kwargs)
        out.update(self.hyperparams)
        return {self.env_id: out}


def config_path(algo: str) -> Path:
    """The shipped config file of ``algo`` (``agents/configs/<algo>.yml``)."""
    return CONFIG_DIR / f"{algo}.yml"


def parse_literal(text: Any, what: str) -> Any:
    """Parse a Zoo-style literal (``"dict(net_arch=[64, 64], activation_fn=nn.Tanh)"``).

    Accepts Python literals, ``dict(...)`` calls with keyword arguments and the torch activation
    names ``nn.ReLU``... (returned as the classes). Anything else raises ``ValueError``.
    """
    if isinstance(text, dict):
        return {k: parse_literal(v, f"{what}.{k}") if _is_torch_name(v) else v
                for k, v in text.items()}  # fmt: skip
    if not isinstance(text, str):
        return text
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError as exc:
        raise ValueError(f"{what}: cannot parse {text!r} ({exc.msg})") from None
    return _eval_node(tree.body, what, text)


def _is_torch_name(value: Any) -> bool:
    return isinstance(value, str) and value.startswith("nn.") and value[3:] in _TORCH_NAMES


def _eval_node(node: ast.AST, what: str, text: str) -> Any:
    if isinstance(node, ast.Constant):
        return node.value
    if isinstance(node, (ast.List, ast.Tuple)):
        items = [_eval_node(e, what, text) for e in node.elts]
        return items if isinstance(node, ast.List) else tuple(items)
    if isinstance(node, ast.Dict):
        return {
            _eval_node(k, what, text): _eval_node(v, what, text)
            for k, v in zip(node.keys, node.values, strict=True)
            if k is not None
        }
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub):
        return -_eval_node(node.operand, what, text)
    if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "dict":
        if node.args:
            raise ValueError(f"{what}: dict(...) takes keyword arguments only, got {text!r}")
        return {kw.arg: _eval_node(kw.value, what, text) for kw in node.keywords}
    if (
        isinstance(node, ast.Attribute)
        and isinstance(node.value, ast.Name)
        and node.value.id == "nn"
        and node.attr in _TORCH_NAMES
    ):
        from torch import nn

        return getattr(nn, node.attr)
    raise ValueError(
        f"{what}: {ast.unparse(node)!r} in {text!r} is not allowed; use literals, dict(...) "
        f"and nn.{{{', '.join(_TORCH_NAMES)}}}"
    )


def parse_overrides(items: list[str] | None, what: str) -> dict[str, Any]:
    """``["learning_rate:1e-3", "net:dict(a=1)"]`` -> ``{"learning_rate": 0.001, ...}``."""
    out: dict[str, Any] = {}
    for item in items or []:
        key, sep, value = item.partition(":")
        if not sep or not key:
            raise ValueError(f"{what}: expected key:value, got {item!r}")
        try:
            out[key] = parse_literal(value, f"{what} {key}")
        except ValueError:
            out[key] = value  # a bare word, e.g. form:expanded
    return out


def _schedule(value: Any, key: str) -> Any:
    """``lin_3e-4`` -> a linear schedule from 3e-4 to 0, as in the Zoo; ``"1e-3"`` (a float
    PyYAML reads as a string, lacking a dot) -> ``0.001``."""
    if isinstance(value, str):
        try:
            return float(value)
        except ValueError:
            pass
    if isinstance(value, str) and value.startswith("lin_"):
        try:
            start = float(value[4:])
        except ValueError:
            raise ValueError(f"{key}: bad linear schedule {value!r} (write lin_<float>)") from None
        return _LinearSchedule(start)
    return value


class _LinearSchedule:
    """A picklable linear schedule ``progress_remaining * start``."""

    def __init__(self, start: float) -> None:
        self.start = start

    def __call__(self, progress_remaining: float) -> float:
        return progress_remaining * self.start

    def __repr__(self) -> str:
        return f"lin_{self.start:g}"


def load_config(
    env_id: str,
    algo: str,
    algo_class: type,
    path: str | Path | None = None,
    overrides: dict[str, Any] | None = None,
    env_overrides: dict[str, Any] | None = None,
) -> TrainConfig:
    """Read ``env_id``'s entry for ``algo`` from ``path`` (the shipped file by default) and check
    every hyperparameter against ``algo_class``'s constructor."""
    import yaml

    path = Path(path) if path is not None else config_path(algo)
    if not path.is_file():
        raise FileNotFoundError(f"no hyperparameter file {path}")
    text = read_text_file(path, "hyperparameter file", "a YAML file of hyperparameters")
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ValueError(f"{path}: malformed YAML ({exc})") from None
    if not isinstance(data, dict):
        raise ValueError(f"{path}: expected a mapping of env ids to hyperparameters")
    if env_id not in data:
        raise ValueError(f"{path} has no entry for {env_id!r}; entries: {sorted(data)}")
    if not isinstance(data[env_id] or {}, dict):
        raise ValueError(
            f"{path} [{env_id}]: expected a mapping of hyperparameters, "
            f"got {type(data[env_id]).__name__}"
        )
    entry = dict(data[env_id] or {})
    entry.update(overrides or {})

    zoo = {k: entry.pop(k) for k in ZOO_KEYS if k in entry}
    valid = _constructor_keys(algo_class)
    unknown = sorted(set(entry) - set(valid))
    if unknown:
        raise ValueError(
            f"{path} [{env_id}]: {algo_class.__name__} takes no {', '.join(map(repr, unknown))}; "
            f"it takes {', '.join(valid)} (and the Zoo keys {', '.join(ZOO_KEYS)})"
        )
    hyper = {k: _schedule(v, k) for k, v in entry.items()}
    if "policy_kwargs" in hyper:
        hyper["policy_kwargs"] = parse_literal(hyper["policy_kwargs"], "policy_kwargs")
        if not isinstance(hyper["policy_kwargs"], dict):
            raise ValueError(f"policy_kwargs must be a mapping, got {hyper['policy_kwargs']!r}")

    normalize = zoo.get("normalize", False)
    normalize = parse_literal(normalize, "normalize")
    if normalize is True:
        normalize = {}
    elif normalize is False or normalize is None:
        normalize = None
    elif not isinstance(normalize, dict):
        raise ValueError(f"normalize must be true, false or a mapping, got {normalize!r}")
    if normalize is not None:
        normalize.update(parse_literal(zoo.get("normalize_kwargs", {}), "normalize_kwargs"))

    env_kwargs = dict(zoo.get("env_kwargs") or {})
    env_kwargs.update(env_overrides or {})
    vec_env = str(zoo.get("vec_env", "native"))
    if vec_env not in ("native", "subproc", "dummy"):
        raise ValueError(f"vec_env must be native, subproc or dummy, got {vec_env!r}")
    n_envs = int(zoo.get("n_envs", 8))
    n_timesteps = int(float(zoo.get("n_timesteps", 100_000)))
    noise_type = zoo.get("noise_type")
    if noise_type is not None and noise_type not in NOISE_TYPES:
        raise ValueError(f"noise_type must be one of {', '.join(NOISE_TYPES)}, got {noise_type!r}")
    action_scale = float(zoo.get("action_scale", 1.0))
    if not 0.0 < action_scale <= 1.0:
        raise ValueError(f"action_scale must be in (0, 1], got {action_scale!r}")
    frame_stack = int(zoo.get("frame_stack", 1))
    if n_envs < 1 or n_timesteps < 1 or frame_stack < 1:
        raise ValueError(
            f"n_envs, n_timesteps and frame_stack must be >= 1, got {n_envs}, {n_timesteps}, "
            f"{frame_stack}"
        )
    if "max_episode_steps" in zoo:
        env_kwargs.setdefault("max_episode_steps", int(zoo["max_episode_steps"]))
    return TrainConfig(
        env_id=env_id,
        algo=algo,
        n_envs=n_envs,
        n_timesteps=n_timesteps,
        policy=str(zoo.get("policy", "MlpPolicy")),
        normalize=normalize,
        env_kwargs=env_kwargs,
        eval_env_kwargs=dict(zoo.get("eval_env_kwargs") or {}),
        vec_env=vec_env,
        frame_stack=frame_stack,
        action_scale=action_scale,
        noise_type=noise_type,
        noise_std=float(zoo.get("noise_std", 0.1)),
        hyperparams=hyper,
        source=str(path),
    )


def _constructor_keys(algo_class: type) -> list[str]:
    params = inspect.signature(algo_class.__init__).parameters
    skip = {"self", "policy", "env", "_init_setup_model", "tensorboard_log", "verbose", "seed"}
    kinds = (inspect.Parameter.KEYWORD_ONLY, inspect.Parameter.POSITIONAL_OR_KEYWORD)
    return [k for k, p in params.items() if k not in skip and p.kind in kinds]
