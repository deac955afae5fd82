"""Identify the realistic plant's boat from the lab's OptiTrack takes.

    python tools/identify_plant.py            # prints the figures, writes the shipped JSON
    python tools/identify_plant.py --check    # prints, and fails unless the JSON regenerates
                                              # byte for byte

The whole model (:mod:`transboat_gym.sysid.whole`: masses, linear and quadratic damping per
expansion, one in-water thrust calibration and the thrust lag) fitted jointly on the training
takes of :func:`transboat_gym.sysid.labrun.split_takes`, regressed over ``l`` (Eq. 18), scored
on the held-out takes, and refitted on resampled takes for the bootstrap that
``randomize="identified"`` draws from. Writes ``transboat_gym/dynamics/data/realistic_plant.json``
(six significant digits: a rerun writes the same bytes).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from typing import Any

from transboat_gym import labdata
from transboat_gym.dynamics.identified import identified_plant_path
from transboat_gym.files import atomic_write_text
from transboat_gym.sysid import labrun
from transboat_gym.sysid.whole import validate_whole


def identify(log: Any = print) -> dict[str, Any]:
    """The JSON document of the identified plant."""
    t0 = time.perf_counter()
    root = labdata.extract_lab_archive()
    takes = labrun.lab_takes(root)
    train, held = labrun.split_takes(takes)
    cache: dict[str, Any] = {}
    train_logs = labrun.by_expansion(train, cache=cache)
    held_logs = labrun.by_expansion(held, cache=cache)
    log(f"read {len(takes)} takes ({len(train)} train, {len(held)} held out)")
    fit = labrun.identify_plant(train_logs)
    log(f"fitted in {time.perf_counter() - t0:.0f} s: tau {fit.thrust_time_constant_s:.3f} s")
    boots = labrun.bootstrap_plant(train_logs, fit, progress=log)
    scores = validate_whole(held_logs, fit.params, fit.drag, fit.calibration,
                            fit.thrust_time_constant_s, switched_on=True)  # fmt: skip
    log(
        f"held-out ({len(scores['runs'])} takes): rms speed {scores['rms_speed']:.4f} m/s, "
        f"rms r {scores['rms_r']:.4f} rad/s; {time.perf_counter() - t0:.0f} s in all"
    )
    return labrun.plant_document(fit, boots, train, scores)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=(__doc__ or "").split("\n\n")[0])
    ap.add_argument("--check", action="store_true", help="fail unless the file regenerates")
    args = ap.parse_args(argv)
    if labdata.find_lab_data() is None:
        print("the lab data are not on this machine (see transboat_gym.labdata)", file=sys.stderr)
        return 2
    text = json.dumps(identify(), indent=2) + "\n"
    path = identified_plant_path()
    if args.check:
        same = path.exists() and path.read_text(encoding="utf-8") == text
        print(f"{path}: {'identical' if same else 'DIFFERS'}")
        return 0 if same else 1
    atomic_write_text(path, text)
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
