"""Scale-out: the same TransBoat envs trained with Ray RLlib (new API stack).

``python train.py --engine rllib --env TransBoat/Tracking-v0 --algo ppo --num-env-runners 2``

Each env runner is a Ray actor that builds its own envs from the registered creator below (so
``transboat_gym`` is imported inside the actor); checkpoints go to ``<run>/rllib/`` with
``Algorithm.save_to_path`` and a run resumes from there. Needs the ``distributed`` extra
(``pip install "transboat-gym[distributed]"``); RLlib pins gymnasium 1.2.x and the envs run on it.
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path
from typing import Any

__all__ = ["RLLIB_ALGOS", "rllib_config", "train_rllib"]

#: ``--algo`` -> (module, config class); algorithm classes, never strings, go to Ray.
RLLIB_ALGOS = {
    "ppo": ("ray.rllib.algorithms.ppo", "PPOConfig"),
    "sac": ("ray.rllib.algorithms.sac", "SACConfig"),
}


def _import_config(algo: str):
    import importlib

    key = algo.lower()
    if key not in RLLIB_ALGOS:
        raise ValueError(f"--engine rllib supports {', '.join(RLLIB_ALGOS)}, got {algo!r}")
    try:
        module = importlib.import_module(RLLIB_ALGOS[key][0])
    except ImportError as exc:
        raise ImportError(
            'the RLlib engine needs Ray: pip install "transboat-gym[distributed]"'
        ) from exc
    return getattr(module, RLLIB_ALGOS[key][1])


def _env_creator(env_id: str):
    def create(env_config: dict[str, Any]):
        import gymnasium as gym

        import transboat_gym  # noqa: F401  (registers the ids inside the Ray actor)

        return gym.make(env_id, **dict(env_config))

    return create


def rllib_config(
    env_id: str,
    algo: str = "ppo",
    *,
    env_kwargs: dict[str, Any] | None = None,
    num_env_runners: int = 2,
    num_envs_per_env_runner: int = 1,
    seed: int = 0,
    train_batch_size: int = 4000,
):
    """The RLlib ``AlgorithmConfig`` for ``env_id`` (new API stack, torch, small MLP)."""
    from ray.tune.registry import register_env

    cfg_class = _import_config(algo)
    name = "transboat-" + env_id.replace("/", "-")
    register_env(name, _env_creator(env_id))
    config = (
        cfg_class()
        .environment(name, env_config=dict(env_kwargs or {}))
        .framework("torch")
        .env_runners(
            num_env_runners=int(num_env_runners),
            num_envs_per_env_runner=int(num_envs_per_env_runner),
        )
        .debugging(seed=int(seed))
    )
    if algo.lower() == "ppo":
        config = config.training(
            train_batch_size_per_learner=int(train_batch_size),
            minibatch_size=min(512, int(train_batch_size)),
            num_epochs=5,
            lr=3e-4,
            gamma=0.98,
        )
    return config


def train_rllib(
    env_id: str,
    algo: str = "ppo",
    *,
    seed: int = 0,
    out: str | Path = "runs",
    name: str | None = None,
    env_kwargs: dict[str, Any] | None = None,
    num_env_runners: int = 2,
    iterations: int | None = None,
    timesteps: int | None = None,
    train_batch_size: int = 4000,
    ray_address: str | None = None,
) -> dict[str, Any]:
    """Train with RLlib until ``iterations`` (or ``timesteps`` env steps); checkpoint at the end."""
    import ray

    run = Path(out) / (name or f"{env_id.replace('TransBoat/', '').lower()}_{algo}_rllib_s{seed}")
    run.mkdir(parents=True, exist_ok=True)
    if not ray.is_initialized():
        ray.init(address=ray_address, include_dashboard=False, log_to_driver=False)
    config = rllib_config(
        env_id, algo, env_kwargs=env_kwargs, num_env_runners=num_env_runners, seed=seed,
        train_batch_size=train_batch_size,
    )  # fmt: skip
    build = getattr(config, "build_algo", None) or config.build
    algorithm = build()
    ckpt = run / "rllib"
    if (ckpt / "algorithm_state.pkl").exists() or (ckpt / "rllib_checkpoint.json").exists():
        algorithm.restore_from_path(str(ckpt.resolve()))
    if iterations is None and timesteps is None:
        iterations = 1
    start = time.perf_counter()
    history = []
    steps = 0
    i = 0
    while True:
        result = algorithm.train()
        i += 1
        steps = int(_lookup(result, "num_env_steps_sampled_lifetime") or 0)
        ret = _lookup(result, "episode_return_mean")
        history.append({"iteration": i, "env_steps": steps, "episode_return_mean": ret})
        if iterations is not None and i >= iterations:
            break
        if timesteps is not None and steps >= timesteps:
            break
    wall = time.perf_counter() - start
    tmp = run / f".rllib.tmp-{os.getpid()}"
    algorithm.save_to_path(str(tmp.resolve()))
    if ckpt.exists():
        import shutil

        shutil.rmtree(ckpt)
    os.replace(tmp, ckpt)
    algorithm.stop()
    summary = {
        "run": str(run),
        "engine": "rllib",
        "algo": algo,
        "env_id": env_id,
        "num_timesteps": steps,
        "train_wall_s": round(wall, 1),
        "history": history,
    }
    (run / "rllib_summary.json").write_text(json.dumps(summary, indent=1, default=str))
    return summary


def _lookup(result: dict[str, Any], key: str) -> Any:
    """Find ``key`` anywhere in RLlib's nested result dict (its layout differs by version)."""
    if key in result:
        return result[key]
    for value in result.values():
        if isinstance(value, dict):
            found = _lookup(value, key)
            if found is not None:
                return found
    return None
