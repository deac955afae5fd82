"""The digital twin: the whole hardware code path with no boat.

Two :class:`~.emulator.BoardEmulator` boards on ptys (or the firmware under simavr, through
the same pty interface), a physics thread that reads the thruster board's pulse widths and the
servo board's angles and advances the boat through the propulsion map
(:meth:`~transboat_gym.backends.sim.SimBackend.apply_pulses`: the envs' own one-boat
``BoatBatch``, its servo model and, by default, the realistic plant's identified boat in calm
water; ``fidelity="paper"`` for the paper model), a :class:`~.mocap.FakeMotive`
streaming the simulated pose as NatNet frames on 127.0.0.1, and optionally the magnet's UDP
emulator. :meth:`DigitalTwin.config` is the ``boat.yaml`` mapping that points the hardware
backend at them.

Time scale: the physics, the Motive stream and the backend's control pacing all run
``time_scale`` times faster than real time (``dt / time_scale`` of wall time per control
step), so a 80 s tracking lap takes 10 s at ``time_scale = 8``. The safety timeouts that are
properties of the boards (the 250 ms link watchdog) stay in wall time.

``clock``: every part's time (default the real monotonic clock). With a
:class:`~.clock.VirtualClock` (tests) the whole twin, the backend given the same clock
(``make_hardware_env(..., clock=clock)``) and the test's thread share one simulated time that
moves only while all of them wait: a loaded machine slows the run down but changes no event's
time, and ``time_scale`` is best left at 1.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ..sim import SimBackend
from .clock import REAL, Clock
from .emulator import NEUTRAL_US, BoardEmulator
from .magnet import MagnetEmulator
from .mocap import FakeMotive

__all__ = ["DigitalTwin"]


class DigitalTwin:
    """Args: ``q0 (6,)`` start state, ``l0`` [m], ``time_scale``, ``physics_dt`` [s] of
    simulated time per physics step, ``mocap_rate_hz`` (simulated time), ``magnet``,
    ``servo_deg`` (the config's map of the expansion to servo angles), ``clock``,
    ``fidelity`` (``"realistic"``: the boat identified on the lab's takes; ``"paper"``)."""

    def __init__(
        self,
        q0: Any = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
        l0: float = 0.0,
        *,
        time_scale: float = 1.0,
        physics_dt: float = 0.02,
        mocap_rate_hz: float = 100.0,
        magnet: bool = False,
        servo_deg: tuple[float, float] = (0.0, 180.0),
        clock: Clock = REAL,
        fidelity: str = "realistic",
    ) -> None:
        import threading

        self.clock = clock
        self.time_scale = float(time_scale)
        self.servo_deg = servo_deg
        self.plant = SimBackend(dt=physics_dt, fidelity=fidelity)
        self.plant.reset(np.asarray(q0, dtype=np.float64), l0)
        # The first step of a plant loads its compiled kernels (~0.1 s holding the GIL): do it
        # on a throwaway plant before any thread runs, so it never stalls the Motive stream
        # (on the real clock a 0.1 s gap after reset() is a pose_stale fault).
        warm = SimBackend(dt=physics_dt, fidelity=fidelity)
        warm.reset(np.asarray(q0, dtype=np.float64), l0)
        warm.apply_pulses((NEUTRAL_US,) * 4, l0)
        self._lock = threading.Lock()
        self.physics_steps = 0
        boot = round(100 * servo_deg[0] + 100 * (servo_deg[1] - servo_deg[0]) * l0 / 0.5)
        self.thruster_board = BoardEmulator(clock=clock)
        self.servo_board = BoardEmulator(boot_angle_cdeg=boot, clock=clock)
        self.motive = FakeMotive(self.pose, rate_hz=mocap_rate_hz * self.time_scale, clock=clock)
        self.magnet = MagnetEmulator(clock=clock) if magnet else None
        self._stop = clock.event()
        self._thread = clock.thread(self._run, "twin-physics")
        self._thread.start()

    def pose(self) -> tuple[float, float, float]:
        with self._lock:
            x, y, psi = self.plant.q[:3]
        return float(x), float(y), float(psi)

    def expansion_of(self, angle_cdeg: int) -> float:
        d0, d1 = self.servo_deg
        return float(np.clip((angle_cdeg / 100.0 - d0) / (d1 - d0) * 0.5, 0.0, 0.5))

    def _run(self) -> None:
        clock, period = self.clock, self.plant.dt / self.time_scale
        next_t = clock.now() + period
        while not clock.wait(self._stop, next_t - clock.now()):
            # a tick missed entirely is skipped, not caught up (as the backend's Pacer)
            next_t = max(next_t + period, clock.now())
            self.physics_steps += 1
            pulses = self.thruster_board.pulse_us
            l_cmd = self.expansion_of(self.servo_board.angle_cdeg[0])
            magnet = self.magnet is not None and self.magnet.on
            with self._lock:
                self.plant.apply_pulses(pulses, l_cmd, magnet)

    def config(self, log: str | Path | None = None, **overrides: Any) -> dict[str, Any]:
        """The ``boat.yaml`` mapping for this twin (``overrides`` replace top-level keys)."""
        cfg: dict[str, Any] = {
            "thrusters": {"url": self.thruster_board.port},
            "servos": {"url": self.servo_board.port},
            "mocap": {**self.motive.config().__dict__, "stale_s": 0.1},
            "magnet": None if self.magnet is None else {
                "host": "127.0.0.1", "port": self.magnet.port, "key": self.magnet.key,
                "timeout_s": 0.03, "retries": 1,  # 60 ms: inside 2/3 of the shortest step timeout
            },
            "servo_deg": self.servo_deg,
            "log": None if log is None else str(log),
            "time_scale": self.time_scale,
        }  # fmt: skip
        cfg.update(overrides)
        return cfg

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)
        for part in (self.motive, self.thruster_board, self.servo_board, self.magnet):
            if part is not None:
                part.close()

    def __enter__(self) -> DigitalTwin:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
