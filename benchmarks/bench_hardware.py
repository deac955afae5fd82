"""The hardware path's costs: wire protocol throughput, loop latency through the digital twin,
and the sender thread's jitter. Prints figures; asserts nothing.

    python benchmarks/bench_hardware.py [--seconds 3]

* protocol: frames/s of ``encode_frame`` and ``Decoder.feed`` for THRUST and TELEMETRY, next to
  references measured in the same run on the same payload (``struct.pack`` of the body alone,
  and ``json.dumps``/``json.loads`` of the message as a dict), so the figure can be read on any
  machine: what COBS + CRC cost over packing, and against the obvious text alternative.
* loop latency: a THRUST sent over the pty to the emulated board until its TELEMETRY
  acknowledgement (echoed sequence number) is decoded by the host; and through the digital
  twin, ``Supervisor.command()`` until the sender thread has decoded a telemetry showing those
  pulses applied (the whole host path); median and p99 [ms].
  The link at 115200 baud adds about 1.3 ms of line time for the two frames on a real Mega;
  the pty has none, so this is the host + emulator software path.
* sender jitter: the sender thread's period (50 Hz) measured from the emulator's receive times
  of consecutive THRUST frames; the deviation from 20 ms, median, p99 and max [ms].
* watchdog reaction in wall time: the emulated board's 250 ms link watchdog, from the last
  acknowledged THRUST until the board set neutral; and the host's own reaction through the
  twin, a policy that stops calling step() until the board is at neutral (the 0.3 s step
  timeout plus the sender's tick). The tests check these on a virtual clock; here is what a
  real, possibly loaded, machine adds.
* the sender after a link fault: ticks per second and log lines per second once a board's
  cable is pulled (50 and 0 when it keeps its period and owes nothing more).
"""

from __future__ import annotations

import argparse
import json
import struct
import time

import numpy as np

from transboat_gym.backends.hardware import protocol as p


def _rate(fn, seconds: float) -> float:
    n, t0 = 0, time.perf_counter()
    while True:
        for _ in range(200):
            fn()
        n += 200
        dt = time.perf_counter() - t0
        if dt >= seconds:
            return n / dt


def bench_protocol(seconds: float) -> None:
    thrust = p.Thrust((1500, 1623, 1377, 1500))
    tel = p.Telemetry(1234, p.Flags.ARMED, (1500, 1623, 1377, 1500), (9000,) * 4, 20, 16020, 0)
    print(f"protocol (frames/s, {seconds:.1f} s each; higher is better)")
    for name, msg in (("THRUST", thrust), ("TELEMETRY", tel)):
        frame = p.encode_frame(msg, 7)
        stream = frame * 100
        dec = p.Decoder()
        as_dict = {"type": name, "seq": 7, **msg.__dict__}
        as_dict = {k: (int(v) if isinstance(v, p.Flags) else v) for k, v in as_dict.items()}
        text = json.dumps(as_dict)
        body = p._body(msg)
        fmt = struct.Struct(f"<BH{len(body)}s")
        head = b"\x01\x07\x00" + body
        rows = [
            ("encode_frame", _rate(lambda m=msg: p.encode_frame(m, 7), seconds)),
            ("  ref struct.pack of the body", _rate(lambda m=msg: p._body(m), seconds)),
            ("  ref json.dumps", _rate(lambda d=as_dict: json.dumps(d), seconds)),
            (
                "Decoder.feed (100 frames a call)",
                100 * _rate(lambda d=dec, s=stream: d.feed(s), seconds),
            ),
            ("decode_frame", _rate(lambda f=frame[:-1]: p.decode_frame(f), seconds)),
            ("  ref struct.unpack of the frame", _rate(lambda u=fmt, h=head: u.unpack(h), seconds)),
            ("  ref json.loads", _rate(lambda s=text: json.loads(s), seconds)),
        ]
        print(f"  {name} ({len(frame)} bytes on the wire, {len(text)} as JSON)")
        for label, rate in rows:
            print(f"    {label:<36s} {rate:>12,.0f}")


def bench_latency(seconds: float) -> None:
    from transboat_gym.backends.hardware.emulator import BoardEmulator
    from transboat_gym.backends.hardware.link import BoardLink

    with BoardEmulator() as em:
        link = BoardLink(em.port, "board")
        try:
            lat = []
            link.send(p.Arm())
            time.sleep(0.05)
            link.receive()
            t_end = time.monotonic() + seconds
            k = 0
            while time.monotonic() < t_end:
                k += 1
                t0 = time.perf_counter()
                seq = link.send(p.Thrust((1500 + k % 200, 1500, 1500, 1500)))
                got = False
                deadline = time.monotonic() + 0.5
                while not got and time.monotonic() < deadline:
                    got = any(s == seq for s, _ in link.receive())
                if got:
                    lat.append(time.perf_counter() - t0)
                time.sleep(0.005)  # stay under the 250 ms watchdog, leave the CPU some air
            ms = 1e3 * np.array(lat)
            print(
                f"loop latency, THRUST -> TELEMETRY ack over the pty (n = {len(ms)}): "
                f"median {np.median(ms):.3f} ms, p99 {np.percentile(ms, 99):.3f} ms, "
                f"max {ms.max():.3f} ms"
            )
        finally:
            link.close()


def bench_twin_step(seconds: float) -> None:
    """Full env steps through the twin at time_scale 1: observe() returns on the 100 ms tick;
    the figure is how late the tick is (the Pacer's ``late``) and the step's own compute."""
    import gymnasium as gym  # noqa: F401

    import transboat_gym  # noqa: F401
    from transboat_gym.backends import make_hardware_env
    from transboat_gym.backends.hardware.twin import DigitalTwin

    with DigitalTwin(time_scale=1.0) as twin:
        env = make_hardware_env("TransBoat/Tracking-v0", twin.config(), reset_noise_m=0.0)
        try:
            env.reset(seed=0)
            backend = env.unwrapped.backend  # the HardwareBackend
            lates, push = [], np.array([0.0, 0.2, 0.0, 0.2], dtype=np.float32)
            wait = backend.pacer.wait

            def timed_wait() -> float:
                late = wait()
                lates.append(late)
                return late

            backend.pacer.wait = timed_wait
            t_end = time.monotonic() + seconds
            while time.monotonic() < t_end:
                env.step(push)
            sup = backend.supervisor
            ack = _twin_ack_latency(sup, seconds)
            print(
                f"loop latency through the twin, Supervisor.command() -> its pulses in the "
                f"acknowledged telemetry (n = {len(ack)}): median {np.median(ack):.3f} ms, "
                f"p99 {np.percentile(ack, 99):.3f} ms, max {ack.max():.3f} ms"
            )
            ms = 1e3 * np.array(lates)
            print(
                f"twin env step at 10 Hz (n = {len(ms)}): tick lateness median "
                f"{np.median(ms):.3f} ms, p99 {np.percentile(ms, 99):.3f} ms; sender ticks "
                f"{sup.cycles}"
            )
            # jitter of the sender thread, from the board's receive history
            jitter = _sender_jitter(twin, backend, seconds)
            print(
                f"sender thread at 50 Hz (n = {len(jitter)} periods): |period - 20 ms| median "
                f"{np.median(jitter):.3f} ms, p99 {np.percentile(jitter, 99):.3f} ms, max "
                f"{jitter.max():.3f} ms"
            )
        finally:
            env.close()


def _twin_ack_latency(sup, seconds: float) -> np.ndarray:
    """The whole host path of one command: the sender thread wakes, frames it, the pty carries
    it, the emulated board applies and acknowledges it, the sender decodes the ack."""
    lat, k = [], 0
    angles = sup.angle_cdeg
    t_end = time.monotonic() + seconds
    while time.monotonic() < t_end:
        k += 1
        pulses = (1500, 1520 + k % 100, 1500, 1520 + k % 100)
        t0 = time.perf_counter()
        sup.command(pulses, angles)
        deadline = time.monotonic() + 0.5
        while time.monotonic() < deadline:
            tel = sup.telemetry.get(sup.thrusters.name)
            if tel is not None and tel.pulse_us == pulses:
                lat.append(time.perf_counter() - t0)
                break
            time.sleep(0.0002)
        time.sleep(0.01)
    return 1e3 * np.array(lat)


def _sender_jitter(twin, backend, seconds: float) -> np.ndarray:
    """Hold the set-point constant so only the fixed-rate sends arrive; time them at the
    board (the emulator's decoder thread), which is what the watchdog sees."""
    board = twin.thruster_board
    times: list[float] = []
    orig = board._handle

    def handle(seq, msg, now):
        if isinstance(msg, p.Thrust):
            times.append(now)
        return orig(seq, msg, now)

    board._handle = handle
    sup = backend.supervisor
    sup.step_timeout_s = 10 * seconds  # nobody calls step() while measuring the thread alone
    t_end = time.monotonic() + seconds
    while time.monotonic() < t_end:
        time.sleep(0.05)
        sup.stepped()
    board._handle = orig
    periods = np.diff(times)
    return 1e3 * np.abs(periods - sup.period)


def bench_watchdog(trials: int) -> None:
    from transboat_gym.backends.hardware.emulator import BoardEmulator
    from transboat_gym.backends.hardware.link import BoardLink

    reactions = []
    with BoardEmulator() as em:
        link = BoardLink(em.port, "board")
        try:
            for k in range(trials):
                link.send(p.Arm())
                seq = link.send(p.Thrust((1600 + k % 50,) * 4))
                t_last, deadline = None, time.monotonic() + 1.0
                while t_last is None and time.monotonic() < deadline:
                    if any(s == seq for s, _ in link.receive()):
                        t_last = time.monotonic()
                deadline = time.monotonic() + 2.0
                while em.pulse_us != (1500,) * 4 and time.monotonic() < deadline:
                    time.sleep(0.0005)
                if t_last is not None and em.pulse_us == (1500,) * 4:
                    reactions.append(em.history[-1][0] - t_last)
        finally:
            link.close()
    ms = 1e3 * np.array(reactions)
    print(
        f"board link watchdog, wall time (n = {len(ms)}; limit 250 ms): median "
        f"{np.median(ms):.1f} ms, p99 {np.percentile(ms, 99):.1f} ms, max {ms.max():.1f} ms"
    )


def bench_step_timeout(trials: int) -> None:
    import transboat_gym  # noqa: F401
    from transboat_gym.backends import make_hardware_env
    from transboat_gym.backends.hardware import HardwareFault
    from transboat_gym.backends.hardware.twin import DigitalTwin

    reactions = []
    push = np.array([0.0, 0.3, 0.0, 0.3], dtype=np.float32)
    with DigitalTwin(time_scale=1.0) as twin:
        env = make_hardware_env("TransBoat/Tracking-v0", twin.config(), reset_noise_m=0.0)
        try:
            for _ in range(trials):
                env.reset()
                for _ in range(3):
                    env.step(push)
                t = time.monotonic()  # the policy stops here
                deadline = t + 2.0
                board = twin.thruster_board
                while board.pulse_us != (1500,) * 4 and time.monotonic() < deadline:
                    time.sleep(0.0005)
                dt = board.time_to_neutral(t)
                if dt is not None:
                    reactions.append(dt)
                try:
                    env.step(push)
                except HardwareFault:
                    pass
        finally:
            env.close()
    ms = 1e3 * np.array(reactions)
    print(
        f"step timeout through the twin, wall time (n = {len(ms)}; 300 ms after the last "
        f"command, sent one 100 ms step before the policy stopped, + a 20 ms tick): policy "
        f"stops -> neutral median {np.median(ms):.1f} ms, max {ms.max():.1f} ms"
    )


def bench_after_link_fault(seconds: float) -> None:
    from transboat_gym.backends.hardware.emulator import BoardEmulator
    from transboat_gym.backends.hardware.link import BoardLink
    from transboat_gym.backends.hardware.safety import Supervisor

    boards = [BoardEmulator(), BoardEmulator()]
    links = [BoardLink(b.port, n) for b, n in zip(boards, ("thrusters", "servos"), strict=True)]
    events: list[str] = []
    sup = Supervisor(*links, log=lambda kind, **f: events.append(kind))
    try:
        sup.arm()
        sup.command((1600,) * 4, (9000,) * 4)
        time.sleep(0.1)
        boards[0].pull_cable()
        time.sleep(0.2)
        c0, n0, t0 = sup.cycles, len(events), time.monotonic()
        time.sleep(seconds)
        dt = time.monotonic() - t0
        print(
            f"sender after a link fault ({sup.fault.fault.value if sup.fault else 'none'}): "
            f"{(sup.cycles - c0) / dt:.1f} ticks/s, {(len(events) - n0) / dt:.1f} log lines/s"
        )
    finally:
        sup.stop()
        for x in (*links, *boards):
            x.close()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seconds", type=float, default=2.0, help="per measurement [s]")
    args = ap.parse_args()
    bench_protocol(min(args.seconds, 1.0))
    try:
        import natnet  # noqa: F401
        import serial  # noqa: F401
    except ImportError:
        print("loop latency and sender jitter need the hw extra (pyserial, natnet): skipped")
        return
    bench_latency(args.seconds)
    bench_twin_step(args.seconds)
    bench_watchdog(max(3, int(args.seconds * 3)))
    bench_step_timeout(max(2, int(args.seconds * 2)))
    bench_after_link_fault(args.seconds)


if __name__ == "__main__":
    main()
