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
normalisation and evaluation history (rolled back to that checkpoint) intact; SB3's pickles are
resumed only from the user's own files (:mod:`agents.checkpoint`, trust boundary).

The pieces: :mod:`agents.envs` (the vector envs, normalisation, frame stack),
:mod:`agents.callbacks` (evaluation, checkpoints, interrupt), this module (:class:`TrainRun`,
:func:`train`, the CLI). From Python: ``train(TrainRun("TransBoat/Tracking-v0", "sac",
seed=1, timesteps=200_000))``.
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import shutil
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from transboat_gym.validation import read_text_file

from .algos import ALGOS, OFF_POLICY, algo_class
from .checkpoint import (
    NORMALIZATION,
    check_trusted,
    latest_checkpoint,
    remove_stale_temporaries,
    verify_checkpoint,
)
from .config import TrainConfig, load_config, parse_overrides

__all__ = ["TrainRun", "build_parser", "main", "train"]


@dataclass(frozen=True)
class TrainRun:
    """One SB3 training run, as the CLI's flags describe it (``python train.py --help``).

    Attributes:
        env_id, algo: the env id (``TransBoat/Tracking-v0``) and the algorithm (``agents.ALGOS``).
        config: hyperparameter YAML (RL Zoo format); ``None``: ``agents/configs``.
        seed: the run's seed (the training envs get ``seed, seed+1, ...``).
        timesteps: total env steps (overrides the config's ``n_timesteps``).
        out, name: the run directory is ``<out>/<name>`` (``name`` defaults to
            ``<env>_<algo>_s<seed>[_<env_kwargs>]``).
        resume: continue from the newest checkpoint of that directory.
        hyperparams, env_kwargs: overrides of the config's hyperparameters and env options.
        n_envs, vec_env: parallel envs and their kind (``native | subproc | dummy``), overriding
            the config's (ignored on a resume).
        eval_freq, eval_episodes: env steps between evaluations, episodes per evaluation.
        checkpoint_freq: env steps between checkpoints.
        threads: torch threads; progress, tensorboard: the progress bar, TensorBoard logs.
        device: torch device; command: the command line recorded in ``config.yml``.
    """

    env_id: str
    algo: str
    config: str | Path | None = None
    seed: int = 0
    timesteps: int | None = None
    out: str | Path = "runs"
    name: str | None = None
    resume: bool = False
    hyperparams: dict[str, Any] | None = None
    env_kwargs: dict[str, Any] | None = None
    n_envs: int | None = None
    vec_env: str | None = None
    eval_freq: int = 10_000
    eval_episodes: int = 5
    checkpoint_freq: int = 20_000
    threads: int = 1
    progress: bool = True
    tensorboard: bool = True
    device: str = "cpu"
    command: str | None = None


# ---------------------------------------------------------------------------------- the run
def _saved_config(path: Path) -> dict[str, Any]:
    """The recipe a run wrote (``config.yml``), or a ``ValueError`` naming the file: missing,
    not UTF-8, not YAML, or without the ``algo``/``env_id``/``seed`` that ``--resume`` checks."""
    import yaml

    text = read_text_file(path, "--resume: the run's recipe", "the config.yml train.py wrote")
    try:
        saved = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ValueError(f"--resume: {path} is not YAML ({exc})") from None
    keys = ("algo", "env_id", "seed")
    if not isinstance(saved, dict) or any(k not in saved for k in keys):
        raise ValueError(f"--resume: {path} is not a run recipe (it needs the keys {keys})")
    return saved


def _run_name(env_id: str, algo: str, seed: int, env_overrides: dict[str, Any]) -> str:
    slug = env_id.replace("TransBoat/", "").replace("/", "-").lower()
    extra = "".join(f"_{k}-{v}" for k, v in sorted(env_overrides.items()))
    return f"{slug}_{algo}_s{seed}{extra}"


def _write_text(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    tmp.write_text(text)
    os.replace(tmp, path)


def _discard_history(run_dir: Path) -> None:
    """A fresh run in the directory of a run that crashed before its first checkpoint (nothing
    to resume) starts clean: that run's evaluation history and best model are removed. A
    finished run's agent bundle is never removed: its directory refuses a fresh start."""
    if (run_dir / "agent").exists():
        raise ValueError(
            f"{run_dir} holds a finished run's agent ({run_dir / 'agent'}) and no checkpoint to "
            "resume: pass --name to start another run, or remove that directory"
        )
    stale = [run_dir / d for d in ("eval", "best") if (run_dir / d).exists()]
    if not stale:
        return
    print(
        f"{run_dir} holds an earlier run that left no checkpoint (nothing to resume): removing "
        f"its {', '.join(p.name + '/' for p in stale)} and starting clean",
        file=sys.stderr,
    )
    for p in stale:
        if p.is_dir() and not p.is_symlink():
            shutil.rmtree(p)
        else:
            p.unlink()


def train(run: TrainRun) -> dict[str, Any]:
    """Train (or resume) one agent as ``run`` describes; returns a summary (run dir, steps,
    evaluation, wall time).

    Raises ``KeyboardInterrupt`` after writing a checkpoint when interrupted.
    """
    import torch
    import yaml

    # SB3 only here: the module (its CLI, ``--engine rllib``) imports without it
    from .callbacks import has_progress_bar, has_tensorboard, make_callbacks, signals_as_interrupt
    from .envs import check_env_id, make_eval_env, make_training_env, normalized

    env_id, seed, resume = run.env_id, run.seed, run.resume
    check_env_id(env_id)
    cls = algo_class(run.algo)
    algo = run.algo.lower()
    torch.set_num_threads(max(int(run.threads), 1))
    env_over = dict(run.env_kwargs or {})
    run_dir = Path(run.out) / (run.name or _run_name(env_id, algo, seed, env_over))
    remove_stale_temporaries(run_dir, run_dir / "checkpoints", run_dir / "eval")
    ckpt = latest_checkpoint(run_dir / "checkpoints")

    if resume:
        if ckpt is None:
            raise ValueError(f"--resume: no checkpoint in {run_dir / 'checkpoints'} to resume from")
        saved = _saved_config(run_dir / "config.yml")
        if saved["algo"] != algo or saved["env_id"] != env_id or saved["seed"] != seed:
            raise ValueError(
                f"--resume: {run_dir} holds {saved['algo']} on {saved['env_id']} seed "
                f"{saved['seed']}, not {algo} on {env_id} seed {seed}"
            )
        cfg = load_config(env_id, algo, cls, run_dir / "config.yml", run.hyperparams, env_over)
        if run.timesteps is not None:
            cfg.n_timesteps = int(run.timesteps)
    else:
        if ckpt is not None:
            raise ValueError(
                f"{run_dir} already holds a run (checkpoint {ckpt.name}); pass --resume to "
                "continue it or --name to start another"
            )
        cfg = load_config(env_id, algo, cls, run.config, run.hyperparams, env_over)
        if run.timesteps is not None:
            cfg.n_timesteps = int(run.timesteps)
        if run.n_envs is not None:
            cfg.n_envs = int(run.n_envs)
        if run.vec_env is not None:
            cfg.vec_env = run.vec_env
        _discard_history(run_dir)
        run_dir.mkdir(parents=True, exist_ok=True)
        entry = cfg.as_zoo_entry()
        record = {
            **entry,
            "algo": algo,
            "env_id": env_id,
            "seed": seed,
            "command": run.command or "",
            "source": cfg.source,
        }
        _write_text(run_dir / "config.yml", yaml.safe_dump(_plain(record), sort_keys=False))

    venv = make_training_env(cfg, seed)
    eval_env = make_eval_env(cfg, seed, min(run.eval_episodes, 8))
    state: dict[str, Any] = {}
    tb = str(run_dir / "tb") if run.tensorboard and has_tensorboard() else None
    if resume:
        assert ckpt is not None
        state = verify_checkpoint(ckpt)
        norm_file = ckpt / NORMALIZATION
        venv = normalized(venv, cfg, True, norm_file if norm_file.is_file() else None)
        eval_env = normalized(eval_env, cfg, False, norm_file if norm_file.is_file() else None)
        buffer = ckpt / "replay_buffer.pkl"
        # SB3's files hold pickles: only the user's own (the trust boundary, agents.checkpoint)
        for f in (ckpt / "model.zip", buffer):
            if f.is_file():
                check_trusted(f)
        try:
            model = cls.load(ckpt / "model.zip", env=venv, device=run.device, tensorboard_log=tb)
            if algo in OFF_POLICY and buffer.is_file():
                model.load_replay_buffer(buffer)
        except Exception as exc:
            raise ValueError(f"cannot resume from {ckpt}: {type(exc).__name__}: {exc}") from exc
    else:
        venv = normalized(venv, cfg, True)
        eval_env = normalized(eval_env, cfg, False)
        hyper = dict(cfg.hyperparams)
        if cfg.noise_type is not None:
            hyper["action_noise"] = _action_noise(cfg, venv.action_space.shape[0])
        model = cls(
            cfg.policy, venv, seed=seed, device=run.device, tensorboard_log=tb, verbose=0, **hyper
        )

    cbs = make_callbacks(
        run_dir,
        cfg,
        eval_env,
        state,
        eval_freq=run.eval_freq,
        eval_episodes=run.eval_episodes,
        checkpoint_freq=run.checkpoint_freq,
        write_text=_write_text,
    )
    remaining = cfg.n_timesteps - int(model.num_timesteps)
    print(
        f"training {algo} on {env_id} {cfg.env_kwargs} seed {seed}: step {model.num_timesteps}"
        f" -> {cfg.n_timesteps}, {cfg.n_envs} envs, run {run_dir}",
        file=sys.stderr,
        flush=True,
    )
    start = time.perf_counter()
    try:
        with signals_as_interrupt():
            if remaining > 0:
                model.learn(
                    total_timesteps=remaining,
                    callback=cbs.callbacks,
                    reset_num_timesteps=not resume,
                    progress_bar=run.progress and has_progress_bar(),
                    tb_log_name="run",
                )
    except KeyboardInterrupt:
        path = cbs.save(model)
        print(
            f"\ninterrupted at step {model.num_timesteps}; checkpoint {path}; continue with "
            "--resume",
            file=sys.stderr,
        )
        venv.close()
        eval_env.close()
        raise
    wall = time.perf_counter() - start
    cbs.save(model)
    from .loading import export_agent

    meta = {
        "name": run_dir.name,
        "algo": algo,
        "env_id": env_id,
        "env_kwargs": _plain(cfg.env_kwargs),
        "seed": seed,
        "num_timesteps": int(model.num_timesteps),
        "train_wall_s": round(wall + float(state.get("train_wall_s", 0.0)), 1),
        "command": run.command or "",
        "config": _plain(cfg.as_zoo_entry()),
        "frame_stack": cfg.frame_stack,
        "action_scale": cfg.action_scale,
        "evaluation": cbs.evaluation.summary(),
    }
    export_agent(run_dir / "agent", model, model.get_vec_normalize_env(), meta)
    venv.close()
    eval_env.close()
    return {"run": str(run_dir), **meta}


def _action_noise(cfg: TrainConfig, n_actions: int):
    """The Zoo's ``noise_type`` / ``noise_std`` as an SB3 action noise (TD3, SAC)."""
    from stable_baselines3.common.noise import NormalActionNoise, OrnsteinUhlenbeckActionNoise

    mean, sigma = np.zeros(n_actions), cfg.noise_std * np.ones(n_actions)
    if cfg.noise_type == "normal":
        return NormalActionNoise(mean, sigma)
    return OrnsteinUhlenbeckActionNoise(mean, sigma)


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
                TrainRun(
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
