"""Scale-out: the same TransBoat envs trained with Ray RLlib (new API stack).

``python train.py --engine rllib --env TransBoat/Tracking-v0 --algo ppo --num-env-runners 2``

Each env runner is a Ray actor that builds its own envs from the registered creator below (so
``transboat_gym`` is imported inside the actor); checkpoints go to ``<run>/rllib/`` with
``Algorithm.save_to_path`` and a run resumes from there. Needs the ``distributed`` extra
(``pip install "transboat-gym[distributed]"``); RLlib pins gymnasium 1.2.x and the envs run on it.

Fleets (PettingZoo ``ParallelEnv``, ``RLLIB_FLEET_ENVS``) train with one policy shared by every
boat, through RLlib's ``ParallelPettingZooEnv`` (:func:`train_rllib_fleet`)::

    python train.py --engine rllib --env construction_v0 --algo ppo --env-kwargs n_boats:3
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path
from typing import Any

from transboat_gym.files import atomic_write_dir

__all__ = [
    "RLLIB_ALGOS",
    "RLLIB_FLEET_ALGOS",
    "RLLIB_FLEET_ENVS",
    "SHARED_POLICY",
    "check_fleet_env",
    "is_fleet_env",
    "load_rllib_fleet",
    "rllib_config",
    "rllib_fleet_config",
    "shared_policy_mapping",
    "train_rllib",
    "train_rllib_fleet",
]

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
    config = _base_config(
        cfg_class, name, env_kwargs, num_env_runners, num_envs_per_env_runner, seed
    )
    if algo.lower() == "ppo":
        config = _ppo_training(config, train_batch_size)
    return config


def _base_config(cfg_class, name, env_kwargs, num_env_runners, num_envs_per_env_runner, seed):
    """``cfg_class()`` on the registered env ``name`` (torch, the env runners, the seed)."""
    return (
        cfg_class()
        .environment(name, env_config=dict(env_kwargs or {}))
        .framework("torch")
        .env_runners(
            num_env_runners=int(num_env_runners),
            num_envs_per_env_runner=int(num_envs_per_env_runner),
        )
        .debugging(seed=int(seed))
    )


def _ppo_training(config, train_batch_size: int):
    """Our PPO settings (the single-boat and the fleet runs share them)."""
    batch = int(train_batch_size)
    return config.training(
        train_batch_size_per_learner=batch,
        minibatch_size=min(512, batch),
        num_epochs=5,
        lr=3e-4,
        gamma=0.98,
    )


def _train(algorithm, ckpt: Path, iterations, timesteps, entry) -> tuple[list, int, float]:
    """Train until ``iterations`` (or ``timesteps`` env steps; one iteration if neither), save
    atomically into ``ckpt``, stop the algorithm (also on an error). ``entry(result, i, steps,
    elapsed_s, iterations)`` gives each iteration's history row. Returns the history, the env
    steps and the wall time [s]."""
    if iterations is None and timesteps is None:
        iterations = 1
    start = time.perf_counter()
    history: list[dict[str, Any]] = []
    steps = i = 0
    try:
        while True:
            result = algorithm.train()
            i += 1
            steps = int(_lookup(result, "num_env_steps_sampled_lifetime") or 0)
            history.append(entry(result, i, steps, time.perf_counter() - start, iterations))
            if iterations is not None and i >= iterations:
                break
            if timesteps is not None and steps >= timesteps:
                break
        wall = time.perf_counter() - start
        _save_atomic(algorithm, ckpt)
    finally:
        algorithm.stop()
    return history, steps, wall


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
    algorithm = _build(config)
    ckpt = run / "rllib"
    _restore_if_present(algorithm, ckpt)

    def entry(result, i, steps, elapsed, total):
        ret = _lookup(result, "episode_return_mean")
        return {"iteration": i, "env_steps": steps, "episode_return_mean": ret}

    history, steps, wall = _train(algorithm, ckpt, iterations, timesteps, entry)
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


# ---------------------------------------------------------------------------------- fleets
#: Fleet (PettingZoo ``ParallelEnv``) names ``--engine rllib`` takes -> the module whose
#: ``parallel_env(**env_kwargs)`` builds it.
RLLIB_FLEET_ENVS = {"construction_v0": "transboat_gym.multiagent.construction_v0"}
#: Algorithms for fleets. PPO only: it is what the single-boat agents use, and RLlib's SAC
#: multi-agent path adds a replay buffer per module with nothing for a shared policy to gain.
RLLIB_FLEET_ALGOS = ("ppo",)
#: The one module (policy) every boat maps to.
SHARED_POLICY = "shared"


def is_fleet_env(env: str) -> bool:
    """Whether ``env`` names a fleet env (``construction_v0``), not a gymnasium id."""
    return env in RLLIB_FLEET_ENVS


def _fleet_module(env: str):
    import importlib

    if env not in RLLIB_FLEET_ENVS:
        raise ValueError(f"unknown fleet env {env!r}; fleet envs: {', '.join(RLLIB_FLEET_ENVS)}")
    try:
        return importlib.import_module(RLLIB_FLEET_ENVS[env])
    except ImportError as exc:
        raise ImportError(
            f'{env} needs PettingZoo: pip install "transboat-gym[marl]" ({exc})'
        ) from exc


def _check_fleet_algo(algo: str) -> str:
    key = algo.lower()
    if key not in RLLIB_FLEET_ALGOS:
        raise ValueError(
            f"--engine rllib trains fleets (construction_v0) with {', '.join(RLLIB_FLEET_ALGOS)} "
            f"only, one policy shared by every boat; got {algo!r} (SAC is for the single-boat "
            "envs; for a fleet under SB3 see SuperSuit in docs/design/multiagent.md)"
        )
    return key


def check_fleet_env(env: str = "construction_v0", env_kwargs: dict[str, Any] | None = None):
    """Build the fleet env once here, so that a bad option is the env's own ``ValueError``
    (raised before Ray starts, not from inside an env-runner actor); returns its agents."""
    module = _fleet_module(env)
    par_env = module.parallel_env(**dict(env_kwargs or {}))
    try:
        return list(par_env.possible_agents)
    finally:
        par_env.close()


def _fleet_env_name(env: str) -> str:
    """The name the fleet's creator is registered under (the checkpoint's config refers to it)."""
    return f"transboat-fleet-{env}"


def _fleet_env_creator(env: str):
    module_name = RLLIB_FLEET_ENVS[env]

    def create(env_config: dict[str, Any]):
        import importlib

        from ray.rllib.env.wrappers.pettingzoo_env import ParallelPettingZooEnv

        # imported here, inside the Ray actor
        module = importlib.import_module(module_name)
        return ParallelPettingZooEnv(module.parallel_env(**dict(env_config)))

    return create


def shared_policy_mapping(agent_id: Any, episode: Any = None, **kwargs: Any) -> str:
    """RLlib's ``policy_mapping_fn``: every boat acts with (and trains) :data:`SHARED_POLICY`.
    A module-level function, so checkpoints pickle it by reference."""
    return SHARED_POLICY


def rllib_fleet_config(
    env: str = "construction_v0",
    algo: str = "ppo",
    *,
    env_kwargs: dict[str, Any] | None = None,
    num_env_runners: int = 2,
    num_envs_per_env_runner: int = 1,
    seed: int = 0,
    train_batch_size: int = 4000,
):
    """The RLlib ``PPOConfig`` for a fleet: ``ParallelPettingZooEnv`` over ``env``'s
    ``parallel_env(**env_kwargs)``, one module :data:`SHARED_POLICY` for every agent (new API
    stack, torch, RLlib's default MLP). ``train_batch_size`` counts env steps, each of which
    holds one transition per live boat."""
    from ray.rllib.core.rl_module.multi_rl_module import MultiRLModuleSpec
    from ray.rllib.core.rl_module.rl_module import RLModuleSpec
    from ray.tune.registry import register_env

    _fleet_module(env)  # a clear error for an unknown env, before anything is registered
    cfg_class = _import_config(_check_fleet_algo(algo))
    name = _fleet_env_name(env)
    register_env(name, _fleet_env_creator(env))
    modules = MultiRLModuleSpec(rl_module_specs={SHARED_POLICY: RLModuleSpec()})
    config = _base_config(
        cfg_class, name, env_kwargs, num_env_runners, num_envs_per_env_runner, seed
    )
    config = config.multi_agent(
        policies={SHARED_POLICY}, policy_mapping_fn=shared_policy_mapping
    ).rl_module(rl_module_spec=modules)
    return _ppo_training(config, train_batch_size)


def train_rllib_fleet(
    env: str = "construction_v0",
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
    progress: bool = True,
) -> dict[str, Any]:
    """Train one policy shared by every boat of a fleet env with RLlib (PPO, new API stack).

    Runs until ``iterations`` (or ``timesteps`` env steps; one iteration if neither), printing
    one line per iteration to stderr (``progress``); checkpoints at the end into
    ``<out>/<name>/rllib/`` (temporary directory, then renamed) and restores from there when a
    run of that name exists. The options are checked by building the env once here first, so
    an unknown one is the env's ``ValueError``. Agents that end early (a boat at the wall) drop
    out of the episode, as RLlib's multi-agent episodes allow. Returns the summary also written
    to ``<run>/rllib_summary.json`` (``checkpoint`` is the restorable directory).
    """
    algo = _check_fleet_algo(algo)
    env_kwargs = dict(env_kwargs or {})
    agents = check_fleet_env(env, env_kwargs)
    try:
        import ray
    except ImportError as exc:
        raise ImportError(
            'the RLlib engine needs Ray: pip install "transboat-gym[distributed]"'
        ) from exc

    run = Path(out) / (name or f"{env}_{algo}_rllib_s{seed}")
    run.mkdir(parents=True, exist_ok=True)
    if not ray.is_initialized():
        ray.init(address=ray_address, include_dashboard=False, log_to_driver=False)
    config = rllib_fleet_config(
        env, algo, env_kwargs=env_kwargs, num_env_runners=num_env_runners, seed=seed,
        train_batch_size=train_batch_size,
    )  # fmt: skip
    algorithm = _build(config)
    ckpt = run / "rllib"
    resumed = _restore_if_present(algorithm, ckpt)

    def entry(result, i, steps, elapsed, total):
        agent_steps = _agent_steps(_lookup(result, "num_agent_steps_sampled_lifetime"))
        ret = _lookup(result, "episode_return_mean")
        module_ret = _lookup(result, "module_episode_returns_mean") or {}
        if progress:
            of = f"/{total}" if total is not None else ""
            ret_s = "n/a" if ret is None else f"{float(ret):.2f}"
            print(
                f"[rllib {env} {algo}] iteration {i}{of}  env steps {steps}"
                f"  agent steps {agent_steps}  episode return {ret_s}  {elapsed:.1f} s",
                file=sys.stderr,
                flush=True,
            )
        return {
            "iteration": i, "env_steps": steps, "agent_steps": agent_steps,
            "episode_return_mean": _float(ret),
            "shared_return_mean": _float(module_ret.get(SHARED_POLICY)),
            "episode_len_mean": _float(_lookup(result, "episode_len_mean")),
        }  # fmt: skip

    history, steps, wall = _train(algorithm, ckpt, iterations, timesteps, entry)
    agent_steps = history[-1]["agent_steps"]
    summary = {
        "run": str(run),
        "engine": "rllib",
        "algo": algo,
        "env_id": env,
        "env_kwargs": env_kwargs,
        "agents": agents,
        "policy": SHARED_POLICY,
        "resumed": resumed,
        "checkpoint": str(ckpt),
        "num_timesteps": steps,
        "num_agent_steps": agent_steps,
        "train_wall_s": round(wall, 1),
        "history": history,
    }
    (run / "rllib_summary.json").write_text(json.dumps(summary, indent=1, default=str))
    return summary


def load_rllib_fleet(checkpoint: str | Path, env: str = "construction_v0"):
    """The trained ``Algorithm`` from a :func:`train_rllib_fleet` checkpoint (``<run>/rllib``).

    ``Algorithm.from_checkpoint`` alone fails in a fresh process (the env's creator is not
    registered there); this registers it first. ``.get_module(SHARED_POLICY)`` is the policy.
    Starts Ray if needed; ``.stop()`` the result when done."""
    import ray
    from ray.rllib.algorithms.algorithm import Algorithm
    from ray.tune.registry import register_env

    _fleet_module(env)
    register_env(_fleet_env_name(env), _fleet_env_creator(env))
    if not ray.is_initialized():
        ray.init(include_dashboard=False, log_to_driver=False)
    return Algorithm.from_checkpoint(str(Path(checkpoint).resolve()))


def _float(value: Any) -> float | None:
    """A plain float (RLlib's metrics are numpy scalars), ``None`` when absent."""
    return None if value is None else float(value)


def _agent_steps(value: Any) -> int:
    """RLlib reports agent steps per agent id (a dict) or as a total."""
    if isinstance(value, dict):
        return int(sum(float(v) for v in value.values()))
    return int(value or 0)


def _build(config):
    """``config.build_algo()`` (``build()`` on older Ray)."""
    build = getattr(config, "build_algo", None) or config.build
    return build()


def _restore_if_present(algorithm, ckpt: Path) -> bool:
    """Restore ``algorithm`` from ``ckpt`` when a checkpoint is there (a resumed run)."""
    if (ckpt / "algorithm_state.pkl").exists() or (ckpt / "rllib_checkpoint.json").exists():
        algorithm.restore_from_path(str(ckpt.resolve()))
        return True
    return False


def _save_atomic(algorithm, ckpt: Path) -> None:
    """``save_to_path`` into a temporary directory beside ``ckpt``, then rename it into place."""
    atomic_write_dir(ckpt, lambda tmp: algorithm.save_to_path(str(tmp.resolve())))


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
