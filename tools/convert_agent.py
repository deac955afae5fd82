"""Convert an agent bundle of format 1 (SB3's ``model.zip`` + ``agent.json``) to format 2
(``manifest.json``, ``agent.json`` with the policy's recipe, ``weights.pt``: no pickle).

Usage: ``python tools/convert_agent.py DIR [--out OUT]`` (``OUT`` defaults to ``DIR``, whose
``model.zip`` is then removed). **Only for a file you trust**: reading ``model.zip`` unpickles
its ``data`` entry with SB3's loader, which runs any code a crafted file holds. The converted
bundle loads with :func:`agents.load` without unpickling anything, and acts exactly as before
(the same weights in the same network).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from agents.algos import algo_class  # noqa: E402
from agents.loading import export_agent  # noqa: E402


def convert(src: Path, out: Path) -> Path:
    """Write the format-2 bundle of the format-1 bundle ``src`` into ``out``."""
    meta = json.loads((src / "agent.json").read_text())
    model = algo_class(meta["algo"]).load(src / "model.zip", device="cpu")
    norm = meta.pop("obs_normalization", None)
    meta.pop("policy", None)
    export_agent(out, model, None, meta)
    full = json.loads((out / "agent.json").read_text())
    full["obs_normalization"] = norm  # the numbers as they were, not recomputed
    from agents.bundle import manifest_for
    from transboat_gym.files import atomic_write_text

    atomic_write_text(out / "agent.json", json.dumps(full, indent=1) + "\n")
    atomic_write_text(out / "manifest.json", json.dumps(manifest_for(out), indent=1) + "\n")
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dir", type=Path)
    ap.add_argument("--out", type=Path)
    args = ap.parse_args()
    out = args.out or args.dir
    convert(args.dir, out)
    if out == args.dir:
        (args.dir / "model.zip").unlink()
    print(f"converted {args.dir} -> {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
