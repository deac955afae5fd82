"""Train an SB3 agent on a TransBoat task: ``python train.py`` / ``transboat-train``.

::

    python train.py --env TransBoat/Tracking-v0 --algo sac --seed 1 --timesteps 200000 --out runs/
    python train.py --env TransBoat/Tracking-v0 --algo sac --seed 1 --out runs/ --resume

A run directory ``<out>/<name>/`` (``name`` defaults to ``<env>_<algo>_s<seed>[_<kwargs>]``)
collects: ``config.yml`` (the resolved Zoo entry, seed and command), ``checkpoints/`` (atomic,
verified, see :mod:`agents.checkpoint`), ``eval/evaluations.npz`` (the training curve on held-out
seeds), ``best/best_model.zip``, ``tb/`` (TensorBoard) and ``agent/`` (the final agent bundle
that :func:`agents.load` reads). Ctrl-C or SIGTERM writes a checkpoint before exiting;
``--resume`` continues from the newest one with the step count, replay buffer, observation
normalisation and evaluation history intact.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import shlex
import signal
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from .algos import ALGOS, OFF_POLICY, algo_class
from .checkpoint import latest_checkpoint, verify_checkpoint, write_checkpoint
from .config import TrainConfig, load_config, parse_overrides

__all__ = ["EVAL_SEED_OFFSET", "build_parser", "main", "make_training_env", "train"]

#: Evaluation episodes start from seeds far from any training seed (held out).
EVAL_SEED_OFFSET = 1_000_003
#: The env info entries training uses (the evaluation's task measures); fewer per-env dicts
#: keep SB3's adapter cheap.
TRAIN_INFO_KEYS = ("position_error_m", "docked", "is_success", "retries", "blocks_placed")


# ---------------------------------------------------------------------------------- env plumbing
def _check_env_id(env_id: str) -> None:
    import gymnasium as gym

    import transboat_gym  # noqa: F401  (registers the ids)

    if env_id not in gym.registry:
        ours = sorted(k for k in gym.registry if k.startswith("TransBoat/"))
        raise ValueError(f"unknown env id {env_id!r}; registered TransBoat ids: {ours}")


def make_base_env(env_id: str, n_envs: int, kwargs: dict[str, Any], vec_env: str = "native"):
    """An SB3 ``VecEnv`` of ``n_envs`` copies of ``env_id``: the native batched env (default) or
    ``SubprocVecEnv`` / ``DummyVecEnv`` over single envs."""
    import gymnasium as gym

    _check_env_id(env_id)
    if vec_env == "native":
        from transboat_gym.envs.sb3 import make_sb3_vec_env

        return make_sb3_vec_env(env_id, num_envs=n_envs, info_keys=TRAIN_INFO_KEYS, **kwargs)
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    def factory():
        return Monitor(gym.make(env_id, **kwargs))

    cls = SubprocVecEnv if vec_env == "subproc" else DummyVecEnv
    return cls([factory] * n_envs)


def _scaled(venv, scale: float):
    """Actions of the policy, in ``[-1, 1]``, times ``scale`` before they reach the env: the
    agent commands a fraction of the thrusters' range (``action_scale``, ours, default 1)."""
    if scale == 1.0:
        return venv
    from stable_baselines3.common.vec_env import VecEnvWrapper

    class ScaledActions(VecEnvWrapper):
        def step_async(self, actions) -> None:
            self.venv.step_async(np.asarray(actions) * scale)

        def reset(self):
            return self.venv.reset()

        def step_wait(self):
            return self.venv.step_wait()

    return ScaledActions(venv)


def make_eval_env(cfg: TrainConfig, seed: int, n_envs: int):
    """The evaluation env: the training env's options (plus ``eval_env_kwargs``), reseeded with
    the same held-out seeds before every evaluation so evaluations are comparable."""
    from stable_baselines3.common.vec_env import VecEnvWrapper, VecMonitor

    class ReseedVecEnv(VecEnvWrapper):
        def __init__(self, venv, base_seed: int) -> None:
            super().__init__(venv)
            self.base_seed = base_seed

        def reset(self):
            self.venv.seed(self.base_seed)
            return self.venv.reset()

        def step_wait(self):
            return self.venv.step_wait()

    kwargs = {**cfg.env_kwargs, **cfg.eval_env_kwargs}
    base = make_base_env(cfg.env_id, n_envs, kwargs, cfg.vec_env)
    return VecMonitor(_scaled(ReseedVecEnv(base, EVAL_SEED_OFFSET + 1000 * seed), cfg.action_scale))


def make_training_env(cfg: TrainConfig, seed: int):
    """``VecMonitor`` over the base env, seeded ``seed, seed+1, ...`` per sub-env."""
    from stable_baselines3.common.vec_env import VecMonitor

    base = make_base_env(cfg.env_id, cfg.n_envs, cfg.env_kwargs, cfg.vec_env)
    base.seed(seed)
    return VecMonitor(_scaled(base, cfg.action_scale))


def _normalized(venv, cfg: TrainConfig, training: bool, path: Path | None = None):
    """``VecFrameStack`` (if ``frame_stack > 1``) under ``VecNormalize`` (if configured).

    Stacking below the normalisation (unlike the Zoo, which stacks above it) is what SB3's
    off-policy algorithms need: they store ``VecNormalize``'s original observations in the
    replay buffer, which must have the policy's (stacked) shape.
    """
    from stable_baselines3.common.vec_env import VecFrameStack

    if cfg.frame_stack > 1:
        venv = VecFrameStack(venv, cfg.frame_stack)
    return _normalize_only(venv, cfg, training, path)


def _normalize_only(venv, cfg: TrainConfig, training: bool, path: Path | None):
    from stable_baselines3.common.vec_env import VecNormalize

    if cfg.normalize is None:
        return venv
    if path is not None:
        norm = VecNormalize.load(str(path), venv)
        norm.training = training
        if not training:
            norm.norm_reward = False
        return norm
    kwargs = dict(cfg.normalize)
    kwargs.setdefault("gamma", cfg.hyperparams.get("gamma", 0.99))
    if not training:
        kwargs["norm_reward"] = False
    norm = VecNormalize(venv, training=training, **kwargs)
    return norm


# ---------------------------------------------------------------------------------- callbacks
def _callbacks(run: Path, cfg: TrainConfig, eval_env, state: dict[str, Any], args: dict):
    """Evaluation on held-out seeds, periodic checkpoints, and ``save(model)`` for the rest."""
    from stable_baselines3.common.callbacks import BaseCallback, CallbackList, EvalCallback

    metrics_file = run / "eval" / "metrics.json"

    class TaskEval(EvalCallback):
        """EvalCallback that also records the task's own measure (the tracking error) and the
        training wall time of every evaluation, in ``eval/metrics.json``."""

        def __init__(self, *a: Any, **kw: Any) -> None:
            super().__init__(*a, **kw)
            self.task_history: list[dict[str, float]] = []
            self._errors: list[float] = []
            self._docked: list[bool] = []

        def _log_success_callback(self, locals_: dict[str, Any], globals_: dict[str, Any]):
            super()._log_success_callback(locals_, globals_)
            info = locals_["info"]
            err = info.get("position_error_m")
            if err is not None:
                self._errors.append(float(err))
            if locals_["done"] and "docked" in info:
                self._docked.append(bool(info["docked"]))

        def _on_step(self) -> bool:
            due = self.eval_freq > 0 and self.n_calls % self.eval_freq == 0
            self._errors, self._docked = [], []
            go_on = super()._on_step()
            if due:
                row = {
                    "timesteps": int(self.num_timesteps),
                    "train_wall_s": round(prior_wall + time.perf_counter() - t0, 2),
                    "mean_reward": float(self.last_mean_reward),
                }
                if self._errors:
                    row["mean_position_error_m"] = float(np.mean(self._errors))
                if self._docked:
                    row["success_rate"] = float(np.mean(self._docked))
                self.task_history.append(row)
                _write_text(metrics_file, json.dumps(self.task_history, indent=1))
            return go_on

    t0 = time.perf_counter()
    prior_wall = float(state.get("train_wall_s", 0.0))
    eval_cb = TaskEval(
        eval_env,
        n_eval_episodes=args["eval_episodes"],
        eval_freq=max(args["eval_freq"] // cfg.n_envs, 1),
        log_path=str(run / "eval"),
        best_model_save_path=str(run / "best"),
        deterministic=True,
        verbose=0,
    )
    if metrics_file.is_file():
        eval_cb.task_history = json.loads(metrics_file.read_text())
    history = run / "eval" / "evaluations.npz"
    if history.is_file():  # keep the curve of the steps before a resume
        with np.load(history) as h:
            eval_cb.evaluations_timesteps = list(h["timesteps"])
            eval_cb.evaluations_results = [list(r) for r in h["results"]]
            eval_cb.evaluations_length = [list(r) for r in h["ep_lengths"]]
    eval_cb.best_mean_reward = float(state.get("best_mean_reward", -np.inf))

    class Checkpoints(BaseCallback):
        def __init__(self) -> None:
            super().__init__()
            self.every = int(args["checkpoint_freq"])
            self.last = 0

        def _on_training_start(self) -> None:
            self.last = self.model.num_timesteps

        def _on_step(self) -> bool:
            if self.model.num_timesteps - self.last >= self.every:
                self.last = self.model.num_timesteps
                save(self.model)
            return True

    def save(model) -> Path:
        meta = {
            "best_mean_reward": float(eval_cb.best_mean_reward),
            "algo": cfg.algo,
            "train_wall_s": prior_wall + time.perf_counter() - t0,
        }
        return write_checkpoint(run / "checkpoints", model, model.get_vec_normalize_env(), meta)

    return CallbackList([eval_cb, Checkpoints()]), save, eval_cb


# ---------------------------------------------------------------------------------- the run
def _run_name(env_id: str, algo: str, seed: int, env_overrides: dict[str, Any]) -> str:
    slug = env_id.replace("TransBoat/", "").replace("/", "-").lower()
    extra = "".join(f"_{k}-{v}" for k, v in sorted(env_overrides.items()))
    return f"{slug}_{algo}_s{seed}{extra}"


def _write_text(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    tmp.write_text(text)
    os.replace(tmp, path)


@contextlib.contextmanager
def _signals_as_interrupt() -> Iterator[None]:
    """SIGINT and SIGTERM end training as Ctrl-C does (checkpoint, then exit), also where the
    parent started us with SIGINT ignored (a background job of a non-interactive shell), in
    which case Python would not raise ``KeyboardInterrupt`` on its own."""

    def handler(signum, frame):
        raise KeyboardInterrupt(f"signal {signum}")

    try:
        old = {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM)}
    except ValueError:  # not the main thread
        yield
        return
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h)


def train(
    env_id: str,
    algo: str,
    *,
    config: str | Path | None = None,
    seed: int = 0,
    timesteps: int | None = None,
    out: str | Path = "runs",
    name: str | None = None,
    resume: bool = False,
    hyperparams: dict[str, Any] | None = None,
    env_kwargs: dict[str, Any] | None = None,
    n_envs: int | None = None,
    vec_env: str | None = None,
    eval_freq: int = 10_000,
    eval_episodes: int = 5,
    checkpoint_freq: int = 20_000,
    threads: int = 1,
    progress: bool = True,
    tensorboard: bool = True,
    device: str = "cpu",
    command: str | None = None,
) -> dict[str, Any]:
    """Train (or resume) one agent; returns a summary (run dir, steps, evaluation, wall time).

    Raises ``KeyboardInterrupt`` after writing a checkpoint when interrupted.
    """
    import torch
    import yaml

    _check_env_id(env_id)
    cls = algo_class(algo)
    algo = algo.lower()
    torch.set_num_threads(max(int(threads), 1))
    env_over = dict(env_kwargs or {})
    run = Path(out) / (name or _run_name(env_id, algo, seed, env_over))
    ckpt = latest_checkpoint(run / "checkpoints")

    if resume:
        if ckpt is None:
            raise ValueError(f"--resume: no checkpoint in {run / 'checkpoints'} to resume from")
        saved = yaml.safe_load((run / "config.yml").read_text())
        if saved["algo"] != algo or saved["env_id"] != env_id or saved["seed"] != seed:
            raise ValueError(
                f"--resume: {run} holds {saved['algo']} on {saved['env_id']} seed {saved['seed']}, "
                f"not {algo} on {env_id} seed {seed}"
            )
        cfg = load_config(env_id, algo, cls, run / "config.yml", hyperparams, env_over)
        if timesteps is not None:
            cfg.n_timesteps = int(timesteps)
    else:
        if ckpt is not None:
            raise ValueError(
                f"{run} already holds a run (checkpoint {ckpt.name}); pass --resume to continue "
                "it or --name to start another"
            )
        cfg = load_config(env_id, algo, cls, config, hyperparams, env_over)
        if timesteps is not None:
            cfg.n_timesteps = int(timesteps)
        if n_envs is not None:
            cfg.n_envs = int(n_envs)
        if vec_env is not None:
            cfg.vec_env = vec_env
        run.mkdir(parents=True, exist_ok=True)
        entry = cfg.as_zoo_entry()
        record = {
            **entry,
            "algo": algo,
            "env_id": env_id,
            "seed": seed,
            "command": command or "",
            "source": cfg.source,
        }
        _write_text(run / "config.yml", yaml.safe_dump(_plain(record), sort_keys=False))

    args = {
        "eval_freq": eval_freq,
        "eval_episodes": eval_episodes,
        "checkpoint_freq": checkpoint_freq,
    }
    venv = make_training_env(cfg, seed)
    eval_env = make_eval_env(cfg, seed, min(eval_episodes, 8))
    state: dict[str, Any] = {}
    tb = str(run / "tb") if tensorboard and _has_tensorboard() else None
    if resume:
        assert ckpt is not None
        state = verify_checkpoint(ckpt)
        norm_file = ckpt / "vecnormalize.pkl"
        venv = _normalized(venv, cfg, True, norm_file if norm_file.is_file() else None)
        eval_env = _normalized(eval_env, cfg, False, norm_file if norm_file.is_file() else None)
        try:
            model = cls.load(ckpt / "model.zip", env=venv, device=device, tensorboard_log=tb)
            if algo in OFF_POLICY and (ckpt / "replay_buffer.pkl").is_file():
                model.load_replay_buffer(ckpt / "replay_buffer.pkl")
        except Exception as exc:
            raise ValueError(f"cannot resume from {ckpt}: {type(exc).__name__}: {exc}") from exc
    else:
        venv = _normalized(venv, cfg, True)
        eval_env = _normalized(eval_env, cfg, False)
        hyper = dict(cfg.hyperparams)
        if cfg.noise_type is not None:
            hyper["action_noise"] = _action_noise(cfg, venv.action_space.shape[0])
        model = cls(
            cfg.policy, venv, seed=seed, device=device, tensorboard_log=tb, verbose=0, **hyper
        )

    callbacks, save, eval_cb = _callbacks(run, cfg, eval_env, state, args)
    remaining = cfg.n_timesteps - int(model.num_timesteps)
    print(
        f"training {algo} on {env_id} {cfg.env_kwargs} seed {seed}: step {model.num_timesteps}"
        f" -> {cfg.n_timesteps}, {cfg.n_envs} envs, run {run}",
        file=sys.stderr,
        flush=True,
    )
    start = time.perf_counter()
    try:
        with _signals_as_interrupt():
            if remaining > 0:
                model.learn(
                    total_timesteps=remaining,
                    callback=callbacks,
                    reset_num_timesteps=not resume,
                    progress_bar=progress and _has_progress(),
                    tb_log_name="run",
                )
    except KeyboardInterrupt:
        path = save(model)
        print(
            f"\ninterrupted at step {model.num_timesteps}; checkpoint {path}; continue with "
            "--resume",
            file=sys.stderr,
        )
        venv.close()
        eval_env.close()
        raise
    wall = time.perf_counter() - start
    save(model)
    from .loading import export_agent

    evals = _eval_summary(eval_cb)
    meta = {
        "name": run.name,
        "algo": algo,
        "env_id": env_id,
        "env_kwargs": _plain(cfg.env_kwargs),
        "seed": seed,
        "num_timesteps": int(model.num_timesteps),
        "train_wall_s": round(wall + float(state.get("train_wall_s", 0.0)), 1),
        "command": command or "",
        "config": _plain(cfg.as_zoo_entry()),
        "frame_stack": cfg.frame_stack,
        "action_scale": cfg.action_scale,
        "evaluation": evals,
    }
    export_agent(run / "agent", model, model.get_vec_normalize_env(), meta)
    venv.close()
    eval_env.close()
    return {"run": str(run), **meta}


def _action_noise(cfg: TrainConfig, n_actions: int):
    """The Zoo's ``noise_type`` / ``noise_std`` as an SB3 action noise (TD3, SAC)."""
    from stable_baselines3.common.noise import NormalActionNoise, OrnsteinUhlenbeckActionNoise

    mean, sigma = np.zeros(n_actions), cfg.noise_std * np.ones(n_actions)
    if cfg.noise_type == "normal":
        return NormalActionNoise(mean, sigma)
    return OrnsteinUhlenbeckActionNoise(mean, sigma)


def _eval_summary(eval_cb) -> dict[str, Any]:
    rows = eval_cb.task_history
    if not rows:
        return {}
    out: dict[str, Any] = {
        "timesteps": [r["timesteps"] for r in rows],
        "train_wall_s": [r["train_wall_s"] for r in rows],
        "mean_reward": [round(r["mean_reward"], 3) for r in rows],
        "best_mean_reward": round(max(r["mean_reward"] for r in rows), 3),
    }
    for key in ("mean_position_error_m", "success_rate"):
        if all(key in r for r in rows):
            out[key] = [round(r[key], 5) for r in rows]
    return out


def _plain(obj: Any) -> Any:
    """YAML/JSON-safe copy (schedules and classes as their names)."""
    if isinstance(obj, dict):
        return {str(k): _plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_plain(v) for v in obj]
    if isinstance(obj, (str, int, float, bool)) or obj is None:
        return obj
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, type):
        return f"nn.{obj.__name__}"
    return repr(obj)


def _has_tensorboard() -> bool:
    try:
        import tensorboard  # noqa: F401
    except ImportError:
        return False
    return True


def _has_progress() -> bool:
    try:
        import rich  # noqa: F401
        import tqdm  # noqa: F401
    except ImportError:
        return False
    return True


# ---------------------------------------------------------------------------------- CLI
def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="transboat-train",
        description="Train an agent on a TransBoat task (SB3, or Ray RLlib with --engine rllib).",
    )
    p.add_argument(
        "--env",
        required=True,
        help="env id, e.g. TransBoat/Tracking-v0; construction_v0 (a fleet) with --engine rllib",
    )
    p.add_argument("--algo", required=True, help=f"one of {', '.join(ALGOS)}")
    p.add_argument("--config", help="hyperparameter YAML (RL Zoo format); default agents/configs")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--timesteps", type=int, help="total env steps (overrides n_timesteps)")
    p.add_argument("--out", default="runs", help="parent directory of the run directory")
    p.add_argument("--name", help="run directory name (default from env, algo, seed)")
    p.add_argument("--resume", action="store_true", help="continue from the newest checkpoint")
    p.add_argument("--hyperparams", nargs="*", metavar="KEY:VALUE", help="override hyperparams")
    p.add_argument("--env-kwargs", nargs="*", metavar="KEY:VALUE", help="env options")
    p.add_argument("--n-envs", type=int, help="parallel envs (overrides n_envs)")
    p.add_argument("--vec-env", choices=("native", "subproc", "dummy"), help="vector env kind")
    p.add_argument("--eval-freq", type=int, default=10_000, help="env steps between evaluations")
    p.add_argument("--eval-episodes", type=int, default=5)
    p.add_argument("--checkpoint-freq", type=int, default=20_000, help="env steps between saves")
    p.add_argument("--threads", type=int, default=1, help="torch threads (1 is fastest here)")
    p.add_argument("--no-progress", action="store_true")
    p.add_argument("--no-tensorboard", action="store_true")
    p.add_argument("--device", default="cpu")
    p.add_argument("--engine", choices=("sb3", "rllib"), default="sb3")
    p.add_argument("--num-env-runners", type=int, default=2, help="RLlib env runners")
    p.add_argument("--iterations", type=int, help="RLlib training iterations")
    return p


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    args = build_parser().parse_args(argv)
    command = "python train.py " + " ".join(shlex.quote(a) for a in argv)
    try:
        from .rllib import is_fleet_env

        fleet = is_fleet_env(args.env)
        if fleet and args.engine != "rllib":
            raise ValueError(
                f"{args.env} is a PettingZoo fleet env: train it with --engine rllib --algo ppo "
                "(one shared policy), or with SB3 through SuperSuit's vector env "
                "(docs/design/multiagent.md, Training)"
            )
        if args.engine == "rllib":
            from . import rllib

            trainer, extra = rllib.train_rllib, {}
            if fleet:
                trainer, extra = rllib.train_rllib_fleet, {"progress": not args.no_progress}
            result = trainer(
                args.env,
                args.algo,
                seed=args.seed,
                out=args.out,
                name=args.name,
                env_kwargs=parse_overrides(args.env_kwargs, "--env-kwargs"),
                num_env_runners=args.num_env_runners,
                iterations=args.iterations,
                timesteps=args.timesteps,
                **extra,
            )
        else:
            result = train(
                args.env,
                args.algo,
                config=args.config,
                seed=args.seed,
                timesteps=args.timesteps,
                out=args.out,
                name=args.name,
                resume=args.resume,
                hyperparams=parse_overrides(args.hyperparams, "--hyperparams"),
                env_kwargs=parse_overrides(args.env_kwargs, "--env-kwargs"),
                n_envs=args.n_envs,
                vec_env=args.vec_env,
                eval_freq=args.eval_freq,
                eval_episodes=args.eval_episodes,
                checkpoint_freq=args.checkpoint_freq,
                threads=args.threads,
                progress=not args.no_progress,
                tensorboard=not args.no_tensorboard,
                device=args.device,
                command=command,
            )
    except KeyboardInterrupt:
        print("transboat-train: interrupted", file=sys.stderr)
        return 130
    except (ValueError, FileNotFoundError, ImportError) as exc:
        print(f"transboat-train: error: {exc}", file=sys.stderr)
        return 2
    print(json.dumps({k: result[k] for k in ("run", "num_timesteps", "train_wall_s")}))
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
