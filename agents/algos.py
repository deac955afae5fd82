"""The algorithms ``train.py`` offers, imported only when asked for."""

from __future__ import annotations

import importlib

__all__ = ["ALGOS", "OFF_POLICY", "algo_class"]

#: name -> (module, class); TQC needs sb3-contrib.
ALGOS: dict[str, tuple[str, str]] = {
    "ppo": ("stable_baselines3", "PPO"),
    "sac": ("stable_baselines3", "SAC"),
    "td3": ("stable_baselines3", "TD3"),
    "tqc": ("sb3_contrib", "TQC"),
}
#: Algorithms with a replay buffer (saved in checkpoints, restored on resume).
OFF_POLICY = frozenset({"sac", "td3", "tqc"})


def algo_class(name: str) -> type:
    """The class of algorithm ``name`` (``ppo | sac | td3 | tqc``)."""
    key = name.lower()
    if key not in ALGOS:
        raise ValueError(f"unknown algorithm {name!r}; choose one of {', '.join(ALGOS)}")
    module, cls = ALGOS[key]
    try:
        mod = importlib.import_module(module)
    except ImportError as exc:
        extra = "pip install sb3-contrib" if module == "sb3_contrib" else (
            'pip install "transboat-gym[rl]"'
        )  # fmt: skip
        raise ImportError(f"algorithm {name!r} needs {module}: {extra}") from exc
    return getattr(mod, cls)
