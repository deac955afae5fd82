"""The thrust lag's effect on the tracking result: an ablation on the realistic plant.

    python benchmarks/bench_thrust_lag.py [--seeds 1] [--taus 0,0.05,0.15,identified,0.5]

The lab's takes pin the lag only weakly (``docs/design/sysid.md``: identified 0.27 s under the
hypothesis that the thrusters start with each take, invisible otherwise), so this bounds what
it decides: the NMPC (``on_failure="apply"``, as the benchmark runs it) and the PID track the
square on ``fidelity="realistic"`` with the identified boat, the lag replaced by each value,
calm and turbulent water, contracted; MAE [mm] and control effort per row. Prints a markdown
table (and the wall time).
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from typing import Any

import numpy as np

from transboat_bench import metrics
from transboat_gym.dynamics import identified as identified_mod
from transboat_gym.dynamics import plant as plant_mod


def episode(controller: str, sea: str, seed: int) -> tuple[float, float]:
    """``(MAE [m], effort)`` of one square lap."""
    import gymnasium as gym

    import baselines
    import transboat_gym  # noqa: F401

    env = gym.make("TransBoat/Tracking-v0", trajectory="square", fidelity="realistic",
                   sea_state=sea, obs_mode="controller")  # fmt: skip
    policy = baselines.NMPC(env, on_failure="apply") if controller == "nmpc" else baselines.PID(env)
    obs, info = env.reset(seed=seed)
    dt = float(env.get_wrapper_attr("boat_spec").dt)
    err, thrust, done, state = [], [], False, None
    while not done:
        action, state = policy.predict(obs, state, deterministic=True)
        obs, _, term, trunc, info = env.step(action)
        err.append(info["position_error_m"])
        thrust.append(info["thrust_n"])
        done = term or trunc
    env.close()
    mae, _ = metrics.tracking_errors(np.asarray(err), dt)
    return float(mae), float(metrics.control_effort(np.asarray(thrust), dt))


def with_lag(tau: float | None) -> Any:
    """The identified plant with its lag replaced (``None``: as identified)."""
    boat = identified_mod.load_identified_plant()
    return boat if tau is None else dataclasses.replace(boat, thrust_time_constant_s=tau)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, default=1)
    ap.add_argument("--taus", default="0,0.05,0.15,identified,0.5")
    args = ap.parse_args(argv)
    taus = [None if t == "identified" else float(t) for t in args.taus.split(",")]
    t0 = time.perf_counter()
    rows = []
    original = plant_mod.load_identified_plant
    try:
        for tau in taus:
            boat = with_lag(tau)
            plant_mod.load_identified_plant = lambda boat=boat: boat
            for sea in ("calm", "turbulent"):
                cells = []
                for controller in ("nmpc", "pid"):
                    runs = [episode(controller, sea, s) for s in range(args.seeds)]
                    mae = 1e3 * float(np.mean([r[0] for r in runs]))
                    effort = float(np.mean([r[1] for r in runs]))
                    cells += [f"{mae:.1f}", f"{effort:.0f}"]
                label = f"{boat.thrust_time_constant_s:.3g}" + (
                    " (identified)" if tau is None else ""
                )
                rows.append([label, sea, *cells])
                print(f"tau {label} {sea}: " + " ".join(cells), flush=True)
    finally:
        plant_mod.load_identified_plant = original
    print()
    print("| tau [s] | sea | NMPC MAE [mm] | NMPC effort | PID MAE [mm] | PID effort |")
    print("|---|---|---|---|---|---|")
    for row in rows:
        print("| " + " | ".join(row) + " |")
    print(f"\n{args.seeds} seed(s) per row; {time.perf_counter() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
