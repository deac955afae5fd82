"""What an SB3 training run does besides learning: evaluation on held-out seeds with the task's
own measures (:class:`TaskEval`), periodic checkpoints (:class:`Checkpoints`, written by
:class:`SaveCheckpoint`), the progress bar's availability, and SIGINT / SIGTERM as Ctrl-C
(:func:`signals_as_interrupt`).

Imports SB3 at import time (its callbacks are subclassed here): :mod:`agents.train` imports this
module only when it trains with SB3.
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import sys
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback, CallbackList, EvalCallback

from transboat_gym.files import atomic_write

from .checkpoint import write_checkpoint
from .config import TrainConfig

__all__ = [
    "Checkpoints",
    "SaveCheckpoint",
    "TaskEval",
    "TrainingCallbacks",
    "WallClock",
    "has_progress_bar",
    "has_tensorboard",
    "make_callbacks",
    "signals_as_interrupt",
]


class WallClock:
    """Training wall time [s]: ``prior_s`` (the legs before a resume) plus the time since the
    clock was made."""

    def __init__(self, prior_s: float) -> None:
        self.prior_s = float(prior_s)
        self.t0 = time.perf_counter()

    def elapsed(self) -> float:
        return self.prior_s + time.perf_counter() - self.t0


class TaskEval(EvalCallback):
    """``EvalCallback`` that also records the task's own measure (the tracking error, the
    docking success) and the training wall time of every evaluation, in ``metrics_file``
    (``eval/metrics.json``; its rows are read back on a resume).

    ``write_text(path, text)`` writes the file (atomically); the other arguments are
    ``EvalCallback``'s."""

    def __init__(
        self,
        *args: Any,
        metrics_file: Path,
        clock: WallClock,
        write_text: Callable[[Path, str], None],
        **kwargs: Any,
    ) -> None:
        super().__init__(*args, **kwargs)
        # SB3 rewrites evaluations.npz in place, which a kill -9 can tear: it writes a scratch
        # file that replaces evaluations.npz after each evaluation
        self.history_file: Path | None = None
        if self.log_path is not None:
            self.history_file = Path(self.log_path).with_name("evaluations.npz")
            self.log_path = str(self.history_file.with_name(f".evaluations.tmp-{os.getpid()}.npz"))
        self.metrics_file = metrics_file
        self.clock = clock
        self.write_text = write_text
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
        if due and self.history_file is not None and self.log_path is not None:
            os.replace(self.log_path, self.history_file)
        if due:
            row = {
                "timesteps": int(self.num_timesteps),
                "train_wall_s": round(self.clock.elapsed(), 2),
                "mean_reward": float(self.last_mean_reward),
            }
            if self._errors:
                row["mean_position_error_m"] = float(np.mean(self._errors))
            if self._docked:
                row["success_rate"] = float(np.mean(self._docked))
            self.task_history.append(row)
            self.write_text(self.metrics_file, json.dumps(self.task_history, indent=1))
        return go_on

    def summary(self) -> dict[str, Any]:
        """The evaluations as lists (the agent bundle's ``evaluation``); ``{}`` if none ran."""
        rows = self.task_history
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


class SaveCheckpoint:
    """``save(model) -> Path``: a checkpoint in ``checkpoints_dir`` (:mod:`agents.checkpoint`)
    with the best mean reward so far, the algorithm and the training wall time."""

    def __init__(self, checkpoints_dir: Path, algo: str, evaluation: TaskEval, clock: WallClock):
        self.checkpoints_dir = checkpoints_dir
        self.algo = algo
        self.evaluation = evaluation
        self.clock = clock

    def __call__(self, model) -> Path:
        meta = {
            "best_mean_reward": float(self.evaluation.best_mean_reward),
            "algo": self.algo,
            "train_wall_s": self.clock.elapsed(),
        }
        return write_checkpoint(self.checkpoints_dir, model, model.get_vec_normalize_env(), meta)


class Checkpoints(BaseCallback):
    """Calls ``save(model)`` every ``every`` env steps (counted from the start of the leg)."""

    def __init__(self, every: int, save: Callable[[Any], Path]) -> None:
        super().__init__()
        self.every = int(every)
        self.save = save
        self.last = 0

    def _on_training_start(self) -> None:
        self.last = self.model.num_timesteps

    def _on_step(self) -> bool:
        if self.model.num_timesteps - self.last >= self.every:
            self.last = self.model.num_timesteps
            self.save(self.model)
        return True


@dataclass(frozen=True)
class TrainingCallbacks:
    """What :func:`make_callbacks` returns: the list ``learn`` takes, ``save(model)`` for the
    checkpoints outside it (an interrupt, the end), and the evaluation (its history)."""

    callbacks: CallbackList
    save: SaveCheckpoint
    evaluation: TaskEval


def make_callbacks(
    run: Path,
    cfg: TrainConfig,
    eval_env,
    state: dict[str, Any],
    *,
    eval_freq: int,
    eval_episodes: int,
    checkpoint_freq: int,
    write_text: Callable[[Path, str], None],
) -> TrainingCallbacks:
    """Evaluation on held-out seeds every ``eval_freq`` env steps, checkpoints every
    ``checkpoint_freq``, for the run directory ``run``; ``state`` is the resumed checkpoint's
    metadata (``{}`` on a fresh run), whose evaluation curve, best reward and wall time go on."""
    metrics_file = run / "eval" / "metrics.json"
    clock = WallClock(float(state.get("train_wall_s", 0.0)))
    eval_cb = TaskEval(
        eval_env,
        n_eval_episodes=eval_episodes,
        eval_freq=max(eval_freq // cfg.n_envs, 1),
        log_path=str(run / "eval"),
        best_model_save_path=str(run / "best"),
        deterministic=True,
        verbose=0,
        metrics_file=metrics_file,
        clock=clock,
        write_text=write_text,
    )
    if state:  # a resume: the history up to the checkpoint, not what came after it
        _restore_history(eval_cb, run / "eval", int(state["num_timesteps"]), write_text)
        # evaluate at the same steps as an uninterrupted run would
        eval_cb.n_calls = int(state["num_timesteps"]) // cfg.n_envs
    eval_cb.best_mean_reward = float(state.get("best_mean_reward", -np.inf))
    save = SaveCheckpoint(run / "checkpoints", cfg.algo, eval_cb, clock)
    return TrainingCallbacks(
        CallbackList([eval_cb, Checkpoints(checkpoint_freq, save)]), save, eval_cb
    )


def _restore_history(
    eval_cb: TaskEval, eval_dir: Path, steps: int, write_text: Callable[[Path, str], None]
) -> None:
    """Load the evaluation history of a run resumed at step ``steps``, rolled back to it: a run
    killed after its checkpoint (``kill -9``) evaluated on past it, and those rows are dropped,
    so timesteps and wall times only increase. Both files are rewritten at once."""
    eval_dir.mkdir(parents=True, exist_ok=True)
    metrics_file = eval_dir / "metrics.json"
    rows: list[dict[str, Any]] = []
    if metrics_file.is_file():
        try:
            rows = json.loads(metrics_file.read_text())
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            raise ValueError(f"--resume: {metrics_file} is not valid JSON ({exc})") from None
        if not isinstance(rows, list) or not all(
            isinstance(r, dict) and isinstance(r.get("timesteps"), int) for r in rows
        ):
            raise ValueError(f"--resume: {metrics_file} must be a list of rows with timesteps")
    eval_cb.task_history = [r for r in rows if r["timesteps"] <= steps]
    write_text(metrics_file, json.dumps(eval_cb.task_history, indent=1))
    history = eval_dir / "evaluations.npz"
    if not history.is_file():
        return
    try:
        with np.load(history, allow_pickle=False) as h:
            ts, res, lens = h["timesteps"], h["results"], h["ep_lengths"]
    except (KeyError, ValueError, OSError, EOFError) as exc:  # torn by a kill mid-write
        print(f"--resume: {history} unreadable ({exc}); its curve restarts", file=sys.stderr)
        history.unlink()
        return
    keep = np.asarray(ts) <= steps
    eval_cb.evaluations_timesteps = [int(t) for t in np.asarray(ts)[keep]]
    eval_cb.evaluations_results = [list(r) for r in np.asarray(res)[keep]]
    eval_cb.evaluations_length = [list(r) for r in np.asarray(lens)[keep]]
    atomic_write(
        history,
        lambda tmp: np.savez(
            tmp,
            timesteps=eval_cb.evaluations_timesteps,
            results=eval_cb.evaluations_results,
            ep_lengths=eval_cb.evaluations_length,
        ),
    )


@contextlib.contextmanager
def signals_as_interrupt() -> Iterator[None]:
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


def has_tensorboard() -> bool:
    """Whether TensorBoard is installed (the run then logs to ``<run>/tb``)."""
    try:
        import tensorboard  # noqa: F401
    except ImportError:
        return False
    return True


def has_progress_bar() -> bool:
    """Whether SB3's progress bar can be shown (it needs ``rich`` and ``tqdm``)."""
    try:
        import rich  # noqa: F401
        import tqdm  # noqa: F401
    except ImportError:
        return False
    return True
