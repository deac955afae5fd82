"""NMPC solve times and the paper's tracking experiment (Section IV-B) with the two baselines.

1. Solve time of the NMPC per control step (median, p99, max) at N = 10, 20, 40 on the closed-loop
   square, both forms, for each solver setup, with how often the fallback ran and the MAE.
2. The whole tracking experiment: circle, square and hourglass x contracted and expanded x NMPC
   and PID, 100 s each (the env's default episode) from the env's seeded start (0.25 m off).
   For each: the MAE of the env's position error over t in [10, 100] s (after the initial
   transient) and over the whole run, the largest error after the transient, and the control
   effort ``int f^T f dt`` [N^2 s] of the applied thruster forces, with the wall time of the run.
   Printed beside the paper's qualitative findings; nothing is tuned to match them.
   The MAE, max error and effort are ``transboat_bench.metrics``' definitions, the
   ones ``transboat-bench`` reports.
3. Diagnostics (``--variants``): the same runs with two settings that are not the paper's, to
   explain the numbers: the PID with Table III read literally (``table_reading="parallel"``) and
   the NMPC with a small input weight ``R`` (the paper's cost leaves the thrust along the null
   space of ``E(L)`` free).

Run: ``python benchmarks/bench_nmpc.py [--quick] [--variants] [--fidelity realistic]
[--sea-state turbulent]`` (the last two change the plant of parts 2 and 3; the NMPC keeps
predicting with the paper model). Needs the ``nmpc`` extra.
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np

import transboat_gym  # noqa: F401 - registers the ids
from baselines import NMPC, PID
from baselines.nmpc import Weights
from transboat_bench.metrics import control_effort, tracking_errors

ID = "TransBoat/Tracking-v0"
TRAJECTORIES = ("circle", "square", "hourglass")
FORMS = ("contracted", "expanded")
SOLVERS = ("sqp-qrqp", "sqp-osqp", "ipopt")
PAPER_FINDINGS = """\
Paper (Fig. 'tracking', Section IV-B), qualitatively:
  * NMPC is notably more accurate than PID on the square and the hourglass, less on the circle;
  * NMPC uses less control effort int u^T u dt than PID over all trials;
  * the expanded form tracks much more accurately than the contracted one, with more effort."""


def closed_loop(env, policy, steps: int, seed: int = 0) -> dict[str, float | np.ndarray]:
    """Run ``policy`` on ``env`` for ``steps`` steps; errors, effort, solve times."""
    dt = env.get_wrapper_attr("boat_spec").dt
    obs, _ = env.reset(seed=seed)
    state = None
    err, times, fallbacks, thrust = [], [], 0, []
    t0 = time.perf_counter()
    for _ in range(steps):
        action, state = policy.predict(obs, state)
        for sol in getattr(policy, "last_solutions", ()):
            if sol is not None:
                times.append(sol.time_s)
                fallbacks += sol.solver.value != policy.solver.kind.value
        obs, _, term, trunc, info = env.step(action)
        err.append(info["position_error_m"])
        thrust.append(info["thrust_n"])
        if term or trunc:
            break
    wall = time.perf_counter() - t0
    err = np.array(err)
    # the benchmark's definitions (transboat-bench reports the same numbers)
    mae, max_after = tracking_errors(err, dt)
    return {
        "mae": mae,
        "mae_all": float(err.mean()),
        "max_after": max_after,
        "effort": control_effort(np.array(thrust), dt),
        "wall_s": wall,
        "steps": len(err),
        "terminated": bool(term),
        "times_ms": 1e3 * np.array(times),
        "fallbacks": fallbacks,
    }


def solve_times(steps: int) -> None:
    print(f"\n## NMPC solve time per step, closed-loop square, {steps} steps ({steps / 10:.0f} s)")
    print(
        f"{'N':>3} {'form':<11} {'solver':<9} {'median ms':>9} {'p99 ms':>8} {'max ms':>8} "
        f"{'fallbacks':>9} {'MAE mm':>7}"
    )
    for horizon in (10, 20, 40):
        for form in FORMS:
            for solver in SOLVERS:
                env = gym.make(ID, trajectory="square", form=form, max_episode_steps=steps,
                               obs_mode="controller", reference_steps=horizon)  # fmt: skip
                pol = NMPC(env, horizon=horizon, solver=solver)
                r = closed_loop(env, pol, steps)
                t = r["times_ms"]
                print(
                    f"{horizon:>3} {form:<11} {solver:<9} {np.median(t):9.2f} "
                    f"{np.percentile(t, 99):8.2f} {t.max():8.2f} {r['fallbacks']:>9d} "
                    f"{1e3 * r['mae']:7.3f}"
                )


def experiment(steps: int, controllers: dict[str, object], title: str, **env_kw) -> dict:
    where = ", ".join(f"{k}={v}" for k, v in env_kw.items()) or "paper model, calm water"
    print(f"\n## {title} ({where}): {steps} steps ({steps / 10:.0f} s) per run, seed 0")
    print(
        f"{'trajectory':<10} {'form':<11} {'controller':<14} {'MAE mm':>7} {'MAE all':>8} "
        f"{'max mm':>7} {'effort N2s':>10} {'wall s':>7}"
    )
    results = {}
    t_all = time.perf_counter()
    for traj in TRAJECTORIES:
        for form in FORMS:
            for name, make in controllers.items():
                # the controller observation: the NMPC reads it, the PID its task entry
                env = gym.make(ID, trajectory=traj, form=form, max_episode_steps=steps,
                               obs_mode="controller", **env_kw)  # fmt: skip
                r = closed_loop(env, make(env), steps)
                results[traj, form, name] = r
                flag = "  (hit the wall)" if r["terminated"] else ""
                print(
                    f"{traj:<10} {form:<11} {name:<14} {1e3 * r['mae']:7.3f} "
                    f"{1e3 * r['mae_all']:8.3f} {1e3 * r['max_after']:7.2f} "
                    f"{r['effort']:10.0f} {r['wall_s']:7.2f}{flag}"
                )
    print(f"total wall time {time.perf_counter() - t_all:.1f} s")
    return results


def verdicts(res: dict, nmpc: str, pid: str) -> None:
    print("\nWhat the simulator gives, against the paper's findings:")
    for traj in TRAJECTORIES:
        better = [
            f"{form}: NMPC {1e3 * res[traj, form, nmpc]['mae']:.3f} vs PID "
            f"{1e3 * res[traj, form, pid]['mae']:.3f} mm"
            for form in FORMS
        ]
        print(f"  {traj:<10} MAE " + "; ".join(better))
    for name in (nmpc, pid):
        e = {f: sum(res[t, f, name]["effort"] for t in TRAJECTORIES) for f in FORMS}
        m = {f: np.mean([res[t, f, name]["mae"] for t in TRAJECTORIES]) for f in FORMS}
        print(
            f"  {name:<10} effort contracted {e['contracted']:.0f}, expanded {e['expanded']:.0f} "
            f"N^2 s; mean MAE contracted {1e3 * m['contracted']:.3f}, expanded "
            f"{1e3 * m['expanded']:.3f} mm"
        )
    tot = {n: sum(r["effort"] for k, r in res.items() if k[2] == n) for n in (nmpc, pid)}
    print(f"  total effort: NMPC {tot[nmpc]:.0f}, PID {tot[pid]:.0f} N^2 s")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="short runs (a smoke test)")
    ap.add_argument("--variants", action="store_true", help="also the diagnostic variants")
    ap.add_argument("--fidelity", default="paper", help="plant of the experiment (paper)")
    ap.add_argument("--sea-state", default="calm", help="sea state of the experiment (calm)")
    args = ap.parse_args()
    env_kw = {}
    if args.fidelity != "paper":
        env_kw["fidelity"] = args.fidelity
    if args.sea_state != "calm":
        env_kw["sea_state"] = args.sea_state
    steps_timing = 200 if args.quick else 800
    steps_exp = 200 if args.quick else 1000

    solve_times(steps_timing)
    res = experiment(
        steps_exp,
        {"NMPC": lambda env: NMPC(env, on_failure="apply"), "PID": lambda env: PID(env)},
        "Paper tracking experiment",
        **env_kw,
    )
    print()
    print(PAPER_FINDINGS)
    verdicts(res, "NMPC", "PID")
    if args.variants:
        experiment(
            steps_exp,
            {
                "NMPC R=1e-3": lambda env: NMPC(
                    env, weights=Weights(R=(1e-3,) * 4), on_failure="apply"
                ),
                "PID parallel": lambda env: PID(env, table_reading="parallel"),
            },
            "Diagnostics, not the paper's setup",
            **env_kw,
        )


if __name__ == "__main__":
    main()
