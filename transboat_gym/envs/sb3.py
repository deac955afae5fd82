"""An SB3 ``VecEnv`` over a native TransBoat vector env, so SB3 trains on it directly.

SB3 expects same-step autoreset, one info dict per env, ``info["terminal_observation"]`` for a
finished episode and ``info["TimeLimit.truncated"]`` for a truncated one; this adapter gives it
exactly that on top of one batched core (no per-env Python objects on the hot path beyond the
info dicts SB3 requires).

Usage::

    from transboat_gym.envs.sb3 import make_sb3_vec_env
    venv = make_sb3_vec_env("TransBoat/Tracking-v0", num_envs=16, trajectory="random")
    model = stable_baselines3.PPO("MlpPolicy", venv)

Needs the ``rl`` extra (``pip install "transboat-gym[rl]"``).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np

try:
    from stable_baselines3.common.vec_env.base_vec_env import VecEnv
except ImportError as exc:  # pragma: no cover - exercised only without the extra
    raise ImportError(
        'the SB3 adapter needs stable-baselines3: pip install "transboat-gym[rl]"'
    ) from exc

__all__ = ["TransBoatVecEnv", "make_sb3_vec_env"]


class TransBoatVecEnv(VecEnv):
    """SB3 view of a native vector env created with ``autoreset_mode="same_step"``.

    ``info_keys``: the env info entries copied into SB3's per-env dicts (all by default).
    Training needs few of them, and building fewer dicts keeps the adapter cheap; the
    ``terminal_observation`` and ``TimeLimit.truncated`` entries are always there.
    """

    def __init__(self, venv: gym.vector.VectorEnv, info_keys: Sequence[str] | None = None) -> None:
        self.info_keys = None if info_keys is None else frozenset(info_keys)
        if venv.metadata.get("autoreset_mode") is not gym.vector.AutoresetMode.SAME_STEP:
            raise ValueError(
                "TransBoatVecEnv needs a vector env made with autoreset_mode='same_step'"
            )
        self.venv = venv
        self._actions: np.ndarray | None = None
        super().__init__(venv.num_envs, venv.single_observation_space, venv.single_action_space)

    # ------------------------------------------------------------------ the loop
    def reset(self) -> np.ndarray:
        seeds = self._seeds
        seed = None if all(s is None for s in seeds) else seeds
        obs, info = self.venv.reset(seed=seed)
        self.reset_infos = self._split(info, np.zeros(self.num_envs, np.bool_))
        self._reset_seeds()
        self._reset_options()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions)

    def step_wait(self):
        if self._actions is None:
            raise RuntimeError("step_wait() called before step_async()")
        obs, reward, terminated, truncated, info = self.venv.step(self._actions)
        self._actions = None
        done = terminated | truncated
        infos = self._split(info, truncated)
        if "final_obs" in info:
            final = info["final_obs"]
            for j, i in enumerate(info["final_index"]):
                infos[i]["terminal_observation"] = (
                    {k: v[j] for k, v in final.items()} if isinstance(final, dict) else final[j]
                )
        return obs, reward.astype(np.float32), done, infos

    def _split(self, info: dict[str, Any], truncated: np.ndarray) -> list[dict[str, Any]]:
        """One info dict per env. Columns are cut into per-env rows once (``tolist`` for
        vectors, row views for matrices) and zipped, which is ~5x faster than indexing every
        entry per env, so the adapter stays a small share of a vector step."""
        n = self.num_envs
        names: list[str] = []
        columns: list[list[Any]] = []
        for key, value in info.items():
            if key in ("final_obs", "final_index"):
                continue
            if self.info_keys is not None and key not in self.info_keys:
                continue
            names.append(key)
            if isinstance(value, dict):
                sub = list(value)
                rows = zip(*(_rows(value[k], n) for k in sub), strict=True)
                columns.append([dict(zip(sub, r, strict=True)) for r in rows])
            else:
                columns.append(_rows(value, n))
        names.append("TimeLimit.truncated")
        columns.append([bool(t) for t in truncated])
        return [dict(zip(names, r, strict=True)) for r in zip(*columns, strict=True)]

    def close(self) -> None:
        self.venv.close()

    # ------------------------------------------------------------------ attributes
    def _targets(self, indices: Any) -> Sequence[int]:
        return list(self._get_indices(indices))

    def get_attr(self, attr_name: str, indices: Any = None) -> list[Any]:
        if attr_name == "render_mode":
            return [getattr(self.venv, "render_mode", None) for _ in self._targets(indices)]
        value = getattr(self.venv, attr_name)
        return [value for _ in self._targets(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
        raise AttributeError(
            f"cannot set {attr_name!r} on one env of a batched TransBoat vector env; "
            "pass it as an env option instead"
        )

    def env_method(self, method_name: str, *args: Any, indices: Any = None, **kwargs: Any):
        method = getattr(self.venv, method_name)
        return [method(*args, **kwargs) for _ in self._targets(indices)]

    def env_is_wrapped(self, wrapper_class: type, indices: Any = None) -> list[bool]:
        return [False for _ in self._targets(indices)]


def _rows(value: Any, n: int) -> list[Any]:
    """Per-env entries of one info column: Python scalars for a vector, row views for a
    matrix (the core hands out fresh copies, so views are safe), the value itself otherwise."""
    if isinstance(value, np.ndarray) and value.ndim >= 1 and len(value) == n:
        return value.tolist() if value.ndim == 1 else list(value)
    return [value] * n


def make_sb3_vec_env(
    env_id: str, num_envs: int = 1, info_keys: Sequence[str] | None = None, **kwargs: Any
) -> TransBoatVecEnv:
    """Make the native vector env of ``env_id`` (same-step autoreset) and wrap it for SB3
    (``info_keys``: see :class:`TransBoatVecEnv`)."""
    venv = gym.make_vec(
        env_id,
        num_envs=num_envs,
        vectorization_mode="vector_entry_point",
        autoreset_mode="same_step",
        **kwargs,
    )
    return TransBoatVecEnv(venv, info_keys)
