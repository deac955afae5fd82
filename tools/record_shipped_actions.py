"""Record a shipped agent's reference actions from the SB3 model its bundle was made from.

    python tools/record_shipped_actions.py NAME CHECKPOINT_DIR

``tests/agents/data/shipped_actions.npz`` holds, per shipped agent, observations and the actions
SB3 itself gave on them (``tests/agents/test_shipped.py`` checks that the bundle's loader gives
the same, bit for bit). When an agent is retrained, its entry is re-recorded here from the run's
final checkpoint (``CHECKPOINT_DIR`` holds ``model.zip`` and ``vecnormalize.npz``; it must be a
run of your own: SB3's ``model.zip`` is a pickle), on the same recorded observations:
VecNormalize's arithmetic (``clip((obs - mean) / sqrt(var + epsilon), -clip, clip)``), then
``model.predict(..., deterministic=True)``.
"""

from __future__ import annotations

import argparse
import io
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = ROOT / "tests" / "agents" / "data" / "shipped_actions.npz"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=(__doc__ or "").split("\n\n")[0])
    ap.add_argument("name")
    ap.add_argument("checkpoint", type=Path)
    args = ap.parse_args(argv)
    from stable_baselines3 import PPO

    from transboat_gym.files import atomic_write

    with np.load(REFERENCE) as ref:
        data = {k: ref[k] for k in ref.files}
    key = f"{args.name}/obs"
    if key not in data:
        print(f"{REFERENCE} has no observations for {args.name!r}", file=sys.stderr)
        return 2
    norm = np.load(args.checkpoint / "vecnormalize.npz")
    model = PPO.load(args.checkpoint / "model.zip", device="cpu")

    def normalize(obs: np.ndarray) -> np.ndarray:
        z = (obs - norm["obs_mean"]) / np.sqrt(norm["obs_var"] + float(norm["epsilon"]))
        clip = float(norm["clip_obs"])
        return np.clip(z, -clip, clip).astype(np.float32)

    obs = data[key]
    data[f"{args.name}/actions"] = np.stack(
        [model.predict(normalize(o.astype(np.float32)), deterministic=True)[0] for o in obs]
    )
    data[f"{args.name}/batch_actions"] = model.predict(
        normalize(obs.astype(np.float32)), deterministic=True
    )[0]

    def write(tmp: Path) -> None:
        buf = io.BytesIO()
        np.savez_compressed(buf, **data)
        tmp.write_bytes(buf.getvalue())

    atomic_write(REFERENCE, write)
    print(f"recorded {len(obs)} actions of {args.name} in {REFERENCE}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
