"""Ctrl-C: a process driving the twin through the env gets SIGINT; neutral and DISARM reach the
boards, the process exits cleanly and the log stays readable.

The child runs on a virtual clock: however slowly a loaded machine runs it, no safety timeout
trips before the signal (it once tripped one, and the child died of a HardwareFault instead of
the interrupt). What it checks is the order of events in the log."""

from __future__ import annotations

import os
import select
import signal
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from transboat_gym.backends.hardware.log import read_events
from transboat_gym.sysid.logs import read_log

from .conftest import need_hw_extra

need_hw_extra()
pytestmark = pytest.mark.timeout(30)

CHILD = textwrap.dedent(
    """
    import sys
    import numpy as np
    import transboat_gym
    from transboat_gym.backends import make_hardware_env
    from transboat_gym.backends.hardware.clock import VirtualClock
    from transboat_gym.backends.hardware.twin import DigitalTwin

    clock = VirtualClock().__enter__()  # this thread takes part in its time
    twin = DigitalTwin(time_scale=1.0, clock=clock)
    env = make_hardware_env("TransBoat/Tracking-v0", twin.config(log=sys.argv[1]),
                            reset_noise_m=0.0, clock=clock)
    push = np.array([0.0, 0.3, 0.0, 0.3], dtype=np.float32)
    env.reset(seed=0)
    k = 0
    try:
        while True:
            env.step(push)
            k += 1
            if k == 12:
                print("RUNNING", flush=True)
    except KeyboardInterrupt:
        board = twin.thruster_board
        deadline = clock.now() + 1.0
        while clock.now() < deadline and (board.armed or board.pulse_us != (1500,) * 4):
            clock.sleep(0.005)
        print("INTERRUPTED", board.pulse_us, board.armed, twin.servo_board.armed, flush=True)
    finally:
        env.close()
        twin.close()
    print("CLEAN", flush=True)
    """
)


def test_sigint_sends_neutral_disarms_and_exits_cleanly(tmp_path):
    log = tmp_path / "run.jsonl"
    proc = subprocess.Popen(
        [sys.executable, "-c", CHILD, str(log)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        ready, _, _ = select.select([proc.stdout], [], [], 20)
        assert ready, "the child never started stepping"
        assert proc.stdout.readline().strip() == "RUNNING"
        os.kill(proc.pid, signal.SIGINT)
        out, err = proc.communicate(timeout=20)  # a bound against hanging, not a measurement
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=5)
    assert proc.returncode == 0, err
    assert "INTERRUPTED (1500, 1500, 1500, 1500) False False" in out, out + err
    assert out.strip().endswith("CLEAN")
    cols = read_log(log)  # the samples are readable, none torn
    assert len(cols["t"]) >= 12 and np.isfinite(cols["x"]).all()
    ev = read_events(log)
    i = next(i for i, e in enumerate(ev) if e["kind"] == "sigint")
    after = ev[i:]
    assert any(e["kind"] == "fault" and e["fault"] == "stopped" for e in after)
    tx = [e for e in after if e["kind"] == "tx"]
    assert any(e["msg"] == "Thrust" and e["pulse_us"] == [1500] * 4 for e in tx)
    assert {e["board"] for e in tx if e["msg"] == "Disarm"} == {"thrusters", "servos"}
    assert not any(e["msg"] == "Thrust" and e["pulse_us"] != [1500] * 4 for e in tx)
    # the boards acknowledged: a disarmed, neutral telemetry from each
    rx = [e for e in after if e["kind"] == "rx" and not e["flags"] & 1]
    assert {e["board"] for e in rx} == {"thrusters", "servos"}
    assert all(e["pulse_us"] == [1500] * 4 for e in rx if e["board"] == "thrusters")
