"""A user controller for the registry's ``module:Class`` tests (built as ``Class(env)``)."""

from __future__ import annotations

import os
import sys
import time

import numpy as np


class HalfAhead:
    """Every thruster at half forward thrust (magnet off): a policy a user might bring."""

    def __init__(self, env) -> None:
        self.shape = env.action_space.shape

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        return np.full(self.shape, 0.5, dtype=np.float32), state


class NoPredict:
    def __init__(self, env) -> None:
        pass


class Crash:
    """A controller with a bug: it raises on its third step."""

    def __init__(self, env) -> None:
        self.shape = env.action_space.shape
        self.calls = 0

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        self.calls += 1
        if self.calls == 3:
            raise ZeroDivisionError("oops")
        return np.zeros(self.shape, dtype=np.float32), state


class Slow:
    """No thrust, 50 ms of wall time per step: an episode long enough to be caught running."""

    def __init__(self, env) -> None:
        self.shape = env.action_space.shape

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        time.sleep(0.05)
        return np.zeros(self.shape, dtype=np.float32), state


class Hang:
    """A controller that never returns from its first step."""

    def __init__(self, env) -> None:
        pass

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        while True:
            time.sleep(0.1)


class Exit:
    """A controller that calls ``sys.exit(3)`` on its first step."""

    def __init__(self, env) -> None:
        pass

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        sys.exit(3)


class HardExit:
    """A controller that ends its process with ``os._exit(7)`` on its first step."""

    def __init__(self, env) -> None:
        pass

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        os._exit(7)
