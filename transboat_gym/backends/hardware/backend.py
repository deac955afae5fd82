"""The real boat behind the backend interface: boards, Motive, magnet, safety and the run log.

One control step: :meth:`HardwareBackend.apply` turns the forces into pulse widths (the
propulsion map, then the boards' allowed range) and the expansion into servo angles and hands
them to the sender thread, which sends them at once and then at its fixed rate;
:meth:`~HardwareBackend.observe` waits for the next control tick (real-time pacing at ``dt``,
or ``dt / time_scale`` in the digital twin) and returns the filtered Motive pose and the outputs
the boards acknowledged. Any fault raises :class:`~.safety.HardwareFault` with the thrusters
already at neutral.
"""

from __future__ import annotations

import atexit
import signal
import threading
from dataclasses import replace
from datetime import datetime
from typing import Any

import numpy as np

from ...dynamics import propulsion
from ...validation import check_dt
from ..base import Command, Observation, Pacer
from .clock import REAL, Clock
from .config import HardwareConfig, check_magnet_budget, load_config
from .emulator import NEUTRAL_US, SERVO_RANGE_CDEG
from .link import BoardLink
from .log import RunLog
from .magnet import MagnetClient, MagnetError
from .mocap import MocapClient
from .safety import Fault, Geofence, HardwareFault, Supervisor

__all__ = ["HardwareBackend"]


class HardwareBackend:
    """The boat. ``config``: a ``boat.yaml`` path, a mapping or a :class:`HardwareConfig`.

    A context manager; ``close()`` is idempotent and also runs at interpreter exit. SIGINT
    (when constructed in the main thread) stops the boat at once (neutral, DISARM, through the
    sender thread) and then raises ``KeyboardInterrupt``.

    ``clock``: the time of every wait and timeout of the hardware path (default the real
    monotonic clock; the digital twin's ``VirtualClock`` in tests, ``docs/design/hardware.md``).
    """

    def __init__(self, config: Any, dt: float = 0.1, clock: Clock = REAL) -> None:
        self.clock = clock
        cfg = load_config(config)
        if cfg.mocap.time_scale != cfg.time_scale:
            cfg = cfg.replace(mocap=replace(cfg.mocap, time_scale=cfg.time_scale))
        self.config: HardwareConfig = cfg
        self.dt = check_dt(dt)
        self._angles = self._angles_for(0.0)  # a servo map the servos cannot follow: before any I/O
        self.time_scale = cfg.time_scale
        self._map = propulsion.PropulsionMap.default()
        self._closed = False
        self.log: RunLog | None = None
        if cfg.log:
            path = cfg.log.replace("{time}", datetime.now().strftime("%Y%m%d-%H%M%S"))
            self.log = RunLog(path, clock=clock, dt=self.dt, time_scale=self.time_scale)
        self._opened: list[Any] = []
        try:
            self.thrusters = self._open(BoardLink(
                cfg.thrusters.url, "thrusters", baudrate=cfg.thrusters.baudrate,
                reset_wait_s=cfg.thrusters.reset_wait_s, clock=clock,
            ))  # fmt: skip
            s = cfg.servos
            self.servos = (
                self.thrusters
                if s is None or s.url == cfg.thrusters.url
                else self._open(
                    BoardLink(
                        s.url,
                        "servos",
                        baudrate=s.baudrate,
                        reset_wait_s=s.reset_wait_s,
                        clock=clock,
                    )
                )
            )
            self.mocap = self._open(MocapClient(cfg.mocap, on_pose=self._on_pose, clock=clock))
            self.magnet = None
            if cfg.magnet is not None:
                m = cfg.magnet
                self.magnet = self._open(MagnetClient(
                    m.host, m.port, key=m.secret(), timeout_s=m.timeout_s, retries=m.retries,
                    clock=clock,
                ))  # fmt: skip
            sc = cfg.safety
            step_timeout = sc.step_timeout_s
            if step_timeout is None:
                step_timeout = max(3.0 * self.dt / self.time_scale, 0.1)
            if cfg.magnet is not None:
                check_magnet_budget(cfg.magnet, step_timeout)  # a dead magnet: magnet fault
            self.supervisor = Supervisor(
                self.thrusters, self.servos, rate_hz=sc.sender_rate_hz,
                step_timeout_s=step_timeout, link_timeout_s=sc.link_timeout_s,
                min_supply_v=sc.min_supply_v,
                geofence=Geofence(margin_m=sc.geofence_margin_m),
                pose_fault=self.mocap.fault, pose=self._xy, log=self._event, clock=clock,
            )  # fmt: skip
        except BaseException:
            self._close_opened()
            if self.log is not None:
                self.log.close()
            raise
        self.pacer = Pacer(self.dt, self.time_scale, clock)
        self._t_reset = clock.now()
        self._last_cmd: Command | None = None
        self._prev_sigint: Any = None
        if threading.current_thread() is threading.main_thread():
            self._prev_sigint = signal.signal(signal.SIGINT, self._sigint)
        atexit.register(self.close)

    def _open(self, obj: Any) -> Any:
        self._opened.append(obj)
        return obj

    def _close_opened(self) -> None:
        for obj in reversed(self._opened):
            try:
                obj.close()
            except Exception:
                pass

    # ------------------------------------------------------------------ helpers
    def _event(self, kind: str, **fields: Any) -> None:
        if self.log is not None:
            self.log.event(kind, **fields)

    def _on_pose(self, t: float, q: np.ndarray) -> None:
        self._event("pose", q=q)

    def _xy(self) -> tuple[float, float] | None:
        q = self.mocap.latest()
        return None if q is None else (float(q[0]), float(q[1]))

    def _angles_for(self, l: float) -> tuple[int, ...]:
        """The expansion ``l`` [m] as 4 servo angles [0.01 deg]; ValueError outside the servos'
        0-180 deg (a ``servo_deg`` map that leaves it)."""
        d0, d1 = self.config.servo_deg
        a = round(100.0 * (d0 + (d1 - d0) * l / 0.5))
        lo, hi = SERVO_RANGE_CDEG
        if not lo <= a <= hi:
            raise ValueError(
                f"servo_deg {tuple(self.config.servo_deg)!r} maps the expansion {l:.3f} m to "
                f"{a / 100:.2f} deg; the servos take {lo / 100:.0f}-{hi / 100:.0f} deg"
            )
        return (a,) * 4

    def _l_of(self, angle_cdeg: int) -> float:
        d0, d1 = self.config.servo_deg
        return float(np.clip((angle_cdeg / 100.0 - d0) / (d1 - d0) * 0.5, 0.0, 0.5))

    def pulses_for(self, thrust_n: np.ndarray) -> tuple[int, ...]:
        """Forces [N] -> integer pulse widths [us] (propulsion map, then the allowed range)."""
        cmd = self._map.force_to_command(thrust_n, clip=True)
        pulse = np.rint(propulsion.command_to_pulse_us(cmd))
        lo, hi = self.config.safety.thrust_range_us
        return tuple(int(p) for p in np.clip(pulse, lo, hi))

    def force_of(self, pulse_us: Any) -> np.ndarray:
        """Pulse widths [us] -> forces [N] (pulses outside the table give its plateaus)."""
        lo, hi = self._map.command_range
        cmd = np.clip(propulsion.pulse_us_to_command(np.clip(pulse_us, 1000, 2000)), lo, hi)
        return self._map.command_to_force(cmd)

    def _sigint(self, signum: int, frame: Any) -> None:
        """Ctrl-C: the sender thread stops the boat on its next tick (within one 20 ms sender
        period: neutral thrust, DISARM), then the previous handler runs (by default
        ``KeyboardInterrupt``), so ``with``/``close()``/``atexit`` release the rest.

        The handler only sets a flag: the main thread may have been interrupted holding any
        lock (an ``Event``'s, the log's, the pose's), and anything here that took one could
        deadlock. A second Ctrl-C goes straight to the previous handler.
        """
        prev = self._prev_sigint
        if prev is not None:
            signal.signal(signal.SIGINT, prev)
        self.supervisor.interrupted = True
        if callable(prev):
            prev(signum, frame)
        else:
            raise KeyboardInterrupt

    # ------------------------------------------------------------------ the protocol
    def reset(self, q0: Any = None, expansion_m: float = 0.0) -> Observation:
        """Check the pose and arm; the boat starts where it is (``q0`` is not reachable)."""
        self._check_open()
        clock = self.clock
        deadline = clock.now() + self.config.mocap.connect_timeout_s
        while self.mocap.fault() is not None and clock.now() < deadline:
            clock.sleep(0.01)
        pf = self.mocap.fault()
        if pf is not None:
            raise HardwareFault(Fault(pf[0]), pf[1], 0.0)
        xy = self._xy()
        assert xy is not None
        why = self.supervisor.geofence.check(*xy) if self.supervisor.geofence else None
        if why is not None:
            raise HardwareFault(Fault.GEOFENCE, why, 0.0)
        angles = self._angles_for(float(expansion_m))  # a bad servo map raises before arming
        self.supervisor.arm()
        self._angles = angles
        self.supervisor.command((NEUTRAL_US,) * 4, self._angles)
        self._event("reset", expansion_m=float(expansion_m))
        self._t_reset = clock.now()
        self.pacer.restart()
        self._last_cmd = None
        obs = self._observation()
        self._log_sample(obs, reset=True)  # where the episode starts (replay begins here)
        return obs

    def apply(self, command: Command) -> None:
        self._check_open()
        pulses = self.pulses_for(command.thrust_n)
        self._angles = self._angles_for(command.expansion_m)
        self.supervisor.command(pulses, self._angles)  # raises a latched fault
        self._last_cmd = command
        if self.magnet is not None and self.magnet.state is not bool(command.magnet):
            try:
                self.magnet.set(bool(command.magnet))
            except MagnetError as e:
                self.supervisor.trip(Fault.MAGNET, str(e))
                raise self.supervisor.fault from None

    def observe(self) -> Observation:
        self._check_open()
        self.pacer.wait()
        sup = self.supervisor
        if sup.fault is not None:
            self._log_sample(self._observation())
            raise sup.fault
        obs = self._observation()
        self._log_sample(obs)
        return obs

    def _observation(self) -> Observation:
        q = self.mocap.latest()
        q = np.zeros(6) if q is None else q
        tel = self.supervisor.telemetry.get(self.thrusters.name)
        pulses = (NEUTRAL_US,) * 4 if tel is None else tel.pulse_us
        stel = self.supervisor.telemetry.get(self.servos.name)
        l = self._l_of(stel.angle_cdeg[0]) if stel is not None else self._l_of(self._angles[0])
        faults = () if self.supervisor.fault is None else (self.supervisor.fault.fault.value,)
        t = (self.clock.now() - self._t_reset) * self.time_scale
        return Observation(q, l, self.force_of(pulses), t, faults)

    def _log_sample(self, obs: Observation, reset: bool = False) -> None:
        if self.log is None:
            return
        extra = {"reset": True} if reset else {}
        cmd = self._last_cmd
        tel = self.supervisor.telemetry.get(self.thrusters.name)
        self.log.sample(
            obs.q, obs.thrust_n, obs.expansion_m,
            cmd_f=None if cmd is None else cmd.thrust_n,
            pulse_us=None if tel is None else list(tel.pulse_us),
            angle_cdeg=list(self._angles), magnet=None if cmd is None else cmd.magnet,
            faults=list(obs.faults), t_run=obs.time_s, **extra,
        )  # fmt: skip

    def _check_open(self) -> None:
        if self._closed:
            raise RuntimeError("the hardware backend is closed")

    def close(self) -> None:
        """Neutral thrust and DISARM on every board, then release everything. Idempotent."""
        if self._closed:
            return
        self._closed = True
        try:
            self.supervisor.stop()
        finally:
            self._close_opened()
            if self.log is not None:
                self.log.close()
            if self._prev_sigint is not None and (
                threading.current_thread() is threading.main_thread()
            ):
                signal.signal(signal.SIGINT, self._prev_sigint)
            atexit.unregister(self.close)

    def __enter__(self) -> HardwareBackend:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
