"""Training benchmark: the env's share of SB3's wall time, and trained agents against the NMPC.

1. **Env share** (``--share``): SB3 PPO and SAC train on the native vector env for a fixed number
   of steps while a wrapper times every ``reset``/``step_wait``; prints env-steps/s of training,
   the env's own steps/s, and its share of the wall time (target < 5 %).
2. **Agents vs NMPC** (``--compare``): the shipped tracking agents (or ``--agent PATH...``), the
   NMPC and the PID on the paper's square and hourglass, in calm water with the paper model and
   under the turbulent sea with the realistic plant, over ``--seeds`` seeds each (start-pose
   noise and sea draws differ per seed); MAE of the position error over t in [10, 100] s, as in
   ``benchmarks/bench_nmpc.py``. Target: within 1.5x of the NMPC in calm water, below it in the
   turbulent sea.
3. **Training curves** (``--curves``): each agent's evaluation history from its ``agent.json``
   (held-out seeds during training) with the time to reach the turbulent-sea target, as a PNG.

Run: ``python benchmarks/bench_training.py [--share] [--compare] [--curves] [--out DIR]``
(all three by default). Figures are measured, never stored.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

import transboat_gym  # noqa: F401 - registers the ids
from transboat_gym.files import atomic_write

ID = "TransBoat/Tracking-v0"
TRAJECTORIES = ("square", "hourglass")
SEAS = {
    "calm/paper": {"sea_state": "calm", "fidelity": "paper"},
    "turbulent/realistic": {"sea_state": "turbulent", "fidelity": "realistic"},
}


# ---------------------------------------------------------------------------------- env share
def env_share(algo: str, steps: int, n_envs: int, env_over: dict | None = None) -> dict[str, float]:
    import torch
    from stable_baselines3.common.vec_env import VecEnvWrapper, VecMonitor

    from agents.algos import algo_class
    from agents.config import load_config
    from transboat_gym.envs.sb3 import make_sb3_vec_env

    torch.set_num_threads(1)

    class Timed(VecEnvWrapper):
        def __init__(self, venv) -> None:
            super().__init__(venv)
            self.seconds = 0.0
            self.steps = 0

        def reset(self):
            t0 = time.perf_counter()
            out = self.venv.reset()
            self.seconds += time.perf_counter() - t0
            return out

        def step_async(self, actions) -> None:
            self._t0 = time.perf_counter()
            self.venv.step_async(actions)

        def step_wait(self):
            out = self.venv.step_wait()
            self.seconds += time.perf_counter() - self._t0
            self.steps += self.num_envs
            return out

    cls = algo_class(algo)
    cfg = load_config(ID, algo, cls)
    hyper = dict(cfg.hyperparams)
    if algo == "sac":
        hyper["learning_starts"] = min(hyper.get("learning_starts", 100), steps // 4)
    from agents.envs import TRAIN_INFO_KEYS

    env_kwargs = {**cfg.env_kwargs, **(env_over or {})}
    timed = Timed(make_sb3_vec_env(ID, num_envs=n_envs, info_keys=TRAIN_INFO_KEYS, **env_kwargs))
    venv = VecMonitor(timed)
    model = cls(cfg.policy, venv, seed=0, device="cpu", **hyper)
    t0 = time.perf_counter()
    model.learn(total_timesteps=steps)
    wall = time.perf_counter() - t0
    return {
        "algo": algo,
        "steps": timed.steps,
        "wall_s": wall,
        "train_steps_per_s": timed.steps / wall,
        "env_s": timed.seconds,
        "env_steps_per_s": timed.steps / max(timed.seconds, 1e-12),
        "env_share": timed.seconds / wall,
    }


# ---------------------------------------------------------------------------------- comparison
def closed_loop_mae(env, policy, seed: int, steps: int = 1000) -> dict[str, float]:
    """MAE of the position error over t in [10 s, end] and the effort, with the benchmark's own
    metric functions (as ``bench_nmpc``, ``transboat-bench``)."""
    from transboat_bench.metrics import control_effort, tracking_errors

    dt = env.get_wrapper_attr("boat_spec").dt
    obs, _ = env.reset(seed=seed)
    state, err, thrust = None, [], []
    episode_start = np.ones(1, dtype=bool)
    for _ in range(steps):
        action, state = policy.predict(obs, state, episode_start, deterministic=True)
        episode_start = np.zeros(1, dtype=bool)
        obs, _, term, trunc, info = env.step(action)
        err.append(info["position_error_m"])
        thrust.append(info["thrust_n"])
        if term or trunc:
            break
    mae, _ = tracking_errors(np.asarray(err), dt)
    return {"mae": mae, "effort": control_effort(np.asarray(thrust), dt), "wall_hit": bool(term)}


def controllers(agent_paths: list[str]) -> dict[str, tuple]:
    """name -> (factory(env) -> policy, the form it runs on or None for both)."""
    import agents
    from baselines import NMPC, PID

    out: dict[str, tuple] = {
        "NMPC": (lambda env: NMPC(env, on_failure="apply"), None),
        "PID": (lambda env: PID(env), None),
    }
    names = agent_paths or [n for n in agents.available() if "tracking" in n]
    for name in names:
        agent = agents.load(name)
        out[agent.name] = ((lambda env, a=agent: a), agent.env_kwargs.get("form", "contracted"))
    return out


def compare(agent_paths: list[str], seeds: int, steps: int) -> dict:
    ctrl = controllers(agent_paths)
    rows = {}
    forms = sorted({f for _, f in ctrl.values() if f is not None}) or ["contracted"]
    print(f"\n## Tracking MAE [mm] over {seeds} seeds (t >= 10 s), paper square and hourglass")
    head = " ".join(f"{n:>24}" for n in ctrl)
    print(f"{'sea/plant':<20} {'form':<11} {'trajectory':<10} {head}")
    for sea, sea_kw in SEAS.items():
        for form in forms:
            for traj in TRAJECTORIES:
                cells = []
                for name, (factory, only) in ctrl.items():
                    if only is not None and only != form:
                        cells.append(f"{'-':>24}")
                        continue
                    # the NMPC reads the controller observation (the others the task's)
                    mode = "controller" if name == "NMPC" else "task"
                    env = gym.make(ID, trajectory=traj, form=form, obs_mode=mode, **sea_kw)
                    policy = factory(env)
                    res = [closed_loop_mae(env, policy, 100 + s, steps) for s in range(seeds)]
                    maes = np.array([r["mae"] for r in res])
                    rows[sea, form, traj, name] = {
                        "mae_mm": 1e3 * maes,
                        "effort": np.array([r["effort"] for r in res]),
                        "wall_hits": sum(r["wall_hit"] for r in res),
                    }
                    cells.append(f"{1e3 * maes.mean():11.2f} +- {1e3 * maes.std():8.2f}")
                print(f"{sea:<20} {form:<11} {traj:<10} " + " ".join(cells))
    verdicts(rows, ctrl)
    return rows


def verdicts(rows: dict, ctrl: dict) -> None:
    print("\nTargets (agent MAE / NMPC MAE, mean over seeds):")
    for (sea, form, traj, name), r in sorted(rows.items()):
        if name in ("NMPC", "PID"):
            continue
        ref = rows.get((sea, form, traj, "NMPC"))
        if ref is None:
            continue
        ratio = r["mae_mm"].mean() / ref["mae_mm"].mean()
        goal = "<= 1.5" if sea.startswith("calm") else "< 1.0"
        ok = ratio <= 1.5 if sea.startswith("calm") else ratio < 1.0
        print(
            f"  {name:<28} {sea:<20} {form:<11} {traj:<10} ratio {ratio:8.2f} (target {goal}): "
            f"{'met' if ok else 'NOT met'}"
        )


# ---------------------------------------------------------------------------------- curves
def reference_eval_error(agent, factory) -> float:
    """Mean position error of a controller on exactly the agent's training-time evaluation:
    same env options, same held-out seeds, same episodes, every step (agents.callbacks.TaskEval)."""
    from agents.envs import EVAL_SEED_OFFSET

    cfg = agent.meta.get("config", {}).get(agent.env_id, {})
    kwargs = {**cfg.get("env_kwargs", {}), **cfg.get("eval_env_kwargs", {})}
    n = 5
    base = EVAL_SEED_OFFSET + 1000 * int(agent.meta.get("seed", 0))
    errs = []
    for i in range(n):
        env = gym.make(agent.env_id, obs_mode="controller", **kwargs)  # the NMPC's observation
        policy = factory(env)
        obs, _ = env.reset(seed=base + i)
        state = None
        while True:
            action, state = policy.predict(obs, state)
            obs, _, term, trunc, info = env.step(action)
            errs.append(info["position_error_m"])
            if term or trunc:
                break
    return float(np.mean(errs))


def curves(agent_paths: list[str], out: Path) -> None:
    import agents

    names = agent_paths or agents.available()
    if not names:
        print("no agents to plot")
        return
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax_err, ax_ok) = plt.subplots(1, 2, figsize=(12, 4))
    print("\n## Training curves (evaluation on held-out seeds during training)")
    for name in names:
        agent = agents.load(name)
        ev = agent.meta.get("evaluation", {})
        if not ev:
            continue
        t = np.asarray(ev["timesteps"])
        wall = float(agent.meta.get("train_wall_s", np.nan))
        label = f"{agent.name} ({wall / 60:.1f} min)"
        if "mean_position_error_m" in ev:
            ax, y = ax_err, np.asarray(ev["mean_position_error_m"])
        else:
            ax, y = ax_ok, np.asarray(ev.get("success_rate", ev["mean_reward"]))
        ax.plot(t, y, marker="o", ms=3, label=label)
        print(
            f"  {agent.name}: {len(t)} evaluations to {t[-1]} steps in {wall:.0f} s, "
            f"last {y[-1]:.4f}"
        )
        if "mean_position_error_m" in ev:
            from baselines import NMPC

            ref = reference_eval_error(agent, lambda env: NMPC(env, on_failure="apply"))
            walls = np.asarray(ev.get("train_wall_s", [np.nan] * len(t)))
            hit = np.flatnonzero(y < ref)
            when = (
                f"first below it at {t[hit[0]]} steps, {walls[hit[0]]:.0f} s of training"
                if hit.size
                else "never below it"
            )
            print(f"    NMPC on the same evaluation: {ref:.4f} m; agent {when}")
            ax.axhline(ref, ls="--", lw=0.8, color=ax.lines[-1].get_color())
    ax_err.set_yscale("log")
    ax_err.set_ylabel("mean position error [m]")
    ax_err.set_title("tracking (dashed: the NMPC on the same evaluation)", fontsize=9)
    ax_ok.set_ylabel("docking success rate")
    for ax in (ax_err, ax_ok):
        ax.set_xlabel("env steps")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    out.mkdir(parents=True, exist_ok=True)
    atomic_write(
        out / "training_curves.png",
        lambda tmp: fig.savefig(tmp, dpi=120, bbox_inches="tight", format="png"),
    )
    print(f"  wrote {out / 'training_curves.png'}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--share", action="store_true")
    ap.add_argument("--compare", action="store_true")
    ap.add_argument("--curves", action="store_true")
    ap.add_argument("--agent", nargs="*", default=[], help="agent dirs/names (default: shipped)")
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--steps", type=int, default=1000, help="steps per tracking run")
    ap.add_argument("--share-steps", type=int, default=20_000)
    ap.add_argument("--out", default="runs/bench_training")
    args = ap.parse_args()
    everything = not (args.share or args.compare or args.curves)
    if args.share or everything:
        print("## Env share of SB3 training wall time (native vector env, 1 torch thread)")
        for algo, n in (("ppo", 32), ("sac", 8)):
            for plant, over in SEAS.items():
                r = env_share(algo, args.share_steps, n, {"sea_state": "calm", **over})
                print(
                    f"  {algo.upper():<4} n_envs {n:>3} {plant:<20}: "
                    f"{r['train_steps_per_s']:8.0f} env-steps/s training, env alone "
                    f"{r['env_steps_per_s'] / 1e3:7.1f} k steps/s, env share "
                    f"{100 * r['env_share']:5.2f} % (target < 5 %)"
                )
    if args.compare or everything:
        compare(args.agent, args.seeds, args.steps)
    if args.curves or everything:
        curves(args.agent, Path(args.out))
    print(json.dumps({"done": True}))


if __name__ == "__main__":
    main()
