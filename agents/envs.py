"""The vector envs an SB3 training run steps: the base env (the native batched env, or SB3's
``SubprocVecEnv`` / ``DummyVecEnv`` over single envs), the agent's action scale, the held-out
evaluation env, and frame stacking under the observation normalisation.

Imports SB3 at import time (its wrappers are subclassed here): :mod:`agents.train` imports this
module only when it trains with SB3, so ``--engine rllib`` needs no SB3.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import (
    DummyVecEnv,
    SubprocVecEnv,
    VecEnv,
    VecEnvWrapper,
    VecFrameStack,
    VecMonitor,
    VecNormalize,
)

from .config import TrainConfig

__all__ = [
    "EVAL_SEED_OFFSET",
    "TRAIN_INFO_KEYS",
    "ReseedVecEnv",
    "ScaledActions",
    "check_env_id",
    "make_base_env",
    "make_eval_env",
    "make_training_env",
    "normalized",
    "scaled",
]

#: Evaluation episodes start from seeds far from any training seed (held out).
EVAL_SEED_OFFSET = 1_000_003
#: The env info entries training uses (the evaluation's task measures); fewer per-env dicts
#: keep SB3's adapter cheap.
TRAIN_INFO_KEYS = ("position_error_m", "docked", "is_success", "retries", "blocks_placed")


def check_env_id(env_id: str) -> None:
    """A ``ValueError`` listing the registered TransBoat ids unless ``env_id`` is registered."""
    import transboat_gym  # noqa: F401  (registers the ids)

    if env_id not in gym.registry:
        ours = sorted(k for k in gym.registry if k.startswith("TransBoat/"))
        raise ValueError(f"unknown env id {env_id!r}; registered TransBoat ids: {ours}")


def make_base_env(
    env_id: str, n_envs: int, kwargs: dict[str, Any], vec_env: str = "native"
) -> VecEnv:
    """An SB3 ``VecEnv`` of ``n_envs`` copies of ``env_id`` with the env options ``kwargs``:
    the native batched env (``vec_env="native"``, the default) or ``SubprocVecEnv``
    (``"subproc"``) / ``DummyVecEnv`` (``"dummy"``) over single envs."""
    check_env_id(env_id)
    if vec_env == "native":
        from transboat_gym.envs.sb3 import make_sb3_vec_env

        return make_sb3_vec_env(env_id, num_envs=n_envs, info_keys=TRAIN_INFO_KEYS, **kwargs)

    def factory():
        return Monitor(gym.make(env_id, **kwargs))

    cls = SubprocVecEnv if vec_env == "subproc" else DummyVecEnv
    return cls([factory] * n_envs)


class ScaledActions(VecEnvWrapper):
    """The policy's actions, in ``[-1, 1]``, times ``scale`` before they reach the env."""

    def __init__(self, venv: VecEnv, scale: float) -> None:
        super().__init__(venv)
        self.scale = scale

    def step_async(self, actions) -> None:
        self.venv.step_async(np.asarray(actions) * self.scale)

    def reset(self):
        return self.venv.reset()

    def step_wait(self):
        return self.venv.step_wait()


def scaled(venv: VecEnv, scale: float) -> VecEnv:
    """``venv`` whose agent commands a fraction ``scale`` of the thrusters' range
    (``action_scale``, ours, default 1: ``venv`` itself)."""
    if scale == 1.0:
        return venv
    return ScaledActions(venv, scale)


class ReseedVecEnv(VecEnvWrapper):
    """``venv`` reseeded with ``base_seed`` (``base_seed + k`` for sub-env ``k``) before every
    reset, so that every evaluation plays the same episodes."""

    def __init__(self, venv: VecEnv, base_seed: int) -> None:
        super().__init__(venv)
        self.base_seed = base_seed

    def reset(self):
        self.venv.seed(self.base_seed)
        return self.venv.reset()

    def step_wait(self):
        return self.venv.step_wait()


def make_eval_env(cfg: TrainConfig, seed: int, n_envs: int) -> VecEnv:
    """The evaluation env: the training env's options (plus ``eval_env_kwargs``), reseeded with
    the same held-out seeds (``EVAL_SEED_OFFSET + 1000 seed``) before every evaluation so
    evaluations are comparable."""
    kwargs = {**cfg.env_kwargs, **cfg.eval_env_kwargs}
    base = make_base_env(cfg.env_id, n_envs, kwargs, cfg.vec_env)
    return VecMonitor(scaled(ReseedVecEnv(base, EVAL_SEED_OFFSET + 1000 * seed), cfg.action_scale))


def make_training_env(cfg: TrainConfig, seed: int) -> VecEnv:
    """``VecMonitor`` over the base env, seeded ``seed, seed+1, ...`` per sub-env."""
    base = make_base_env(cfg.env_id, cfg.n_envs, cfg.env_kwargs, cfg.vec_env)
    base.seed(seed)
    return VecMonitor(scaled(base, cfg.action_scale))


def normalized(venv: VecEnv, cfg: TrainConfig, training: bool, path: Path | None = None):
    """``VecFrameStack`` (if ``frame_stack > 1``) under ``VecNormalize`` (if configured; its
    statistics loaded from ``path`` if given; frozen and without reward scaling unless
    ``training``).

    Stacking below the normalisation (unlike the Zoo, which stacks above it) is what SB3's
    off-policy algorithms need: they store ``VecNormalize``'s original observations in the
    replay buffer, which must have the policy's (stacked) shape.
    """
    if cfg.frame_stack > 1:
        venv = VecFrameStack(venv, cfg.frame_stack)
    return _normalize_only(venv, cfg, training, path)


def _normalize_only(venv: VecEnv, cfg: TrainConfig, training: bool, path: Path | None):
    if cfg.normalize is None:
        return venv
    if path is not None:
        return _restored(venv, Path(path), training)
    kwargs = dict(cfg.normalize)
    kwargs.setdefault("gamma", cfg.hyperparams.get("gamma", 0.99))
    if not training:
        kwargs["norm_reward"] = False
    norm = VecNormalize(venv, training=training, **kwargs)
    return norm


def _restored(venv: VecEnv, path: Path, training: bool) -> VecNormalize:
    """``VecNormalize`` over ``venv`` with the statistics of a checkpoint's ``vecnormalize.npz``
    (plain arrays, no pickle), frozen and without reward scaling unless ``training``."""
    from .checkpoint import CorruptCheckpointError, read_normalization

    s = read_normalization(path)
    if s["obs_mean"].shape != venv.observation_space.shape:
        raise CorruptCheckpointError(
            f"{path}: obs_mean has shape {s['obs_mean'].shape}, the env's observations "
            f"{venv.observation_space.shape}"
        )
    norm = VecNormalize(
        venv,
        training=training,
        norm_obs=s["norm_obs"],
        norm_reward=s["norm_reward"] and training,
        clip_obs=s["clip_obs"],
        clip_reward=s["clip_reward"],
        gamma=s["gamma"],
        epsilon=s["epsilon"],
    )
    norm.obs_rms.mean, norm.obs_rms.var = s["obs_mean"], s["obs_var"]
    norm.obs_rms.count = float(s["obs_count"])
    norm.ret_rms.mean, norm.ret_rms.var = s["ret_mean"].reshape(()), s["ret_var"].reshape(())
    norm.ret_rms.count = float(s["ret_count"])
    return norm
