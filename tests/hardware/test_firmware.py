"""The real firmware under simavr (firmware-in-the-loop): built with avr-gcc, run by the
harness in ``firmware/harness/fil.c``, spoken to over its pty with the host's own protocol
code, its pulses measured on the simulated pins (cycle timestamps)."""

from __future__ import annotations

import os
import select
import shutil
import subprocess
import threading
import time
from pathlib import Path

import pytest

from transboat_gym.backends.hardware import protocol as p

pytest.importorskip("serial", reason="needs the hw extra: pip install -e '.[hw]' (pyserial)")
from transboat_gym.backends.hardware.link import BoardLink

FIRMWARE = Path(__file__).resolve().parents[2] / "firmware"
pytestmark = pytest.mark.timeout(30)


def _tools_missing() -> str | None:
    for tool in ("avr-gcc", "avr-objcopy", "gcc", "make"):
        if shutil.which(tool) is None:
            return tool
    if not Path("/usr/include/simavr/sim_avr.h").exists():
        return "libsimavr-dev (/usr/include/simavr/sim_avr.h)"
    return None


@pytest.fixture(scope="module")
def build(tmp_path_factory):
    missing = _tools_missing()
    if missing:
        pytest.skip(
            f"firmware-in-the-loop needs {missing}: apt-get install -y gcc-avr avr-libc "
            "simavr libsimavr-dev"
        )
    out = tmp_path_factory.mktemp("fw")
    r = subprocess.run(
        ["make", "-C", str(FIRMWARE), f"BUILD={out}", "all", "harness"],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert r.returncode == 0, r.stdout + r.stderr
    return out


class Sim:
    """The harness process: its pty, and the pulses it measured."""

    def __init__(self, build: Path) -> None:
        self.proc = subprocess.Popen(
            [str(build / "fil"), str(build / "transboat.elf")],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
        )  # fmt: skip
        self.pulses: list[tuple[int, int, float]] = []  # (ch, t_us, width_us)
        self.rx: list[int] = []
        self.lock = threading.Lock()
        ready, _, _ = select.select([self.proc.stdout], [], [], 10)
        assert ready, "harness printed no pty within 10 s"
        line = self.proc.stdout.readline().decode()
        while not line.startswith("PTY"):
            line = self.proc.stdout.readline().decode()
        self.pty = line.split()[1]
        threading.Thread(target=self._read, daemon=True).start()
        self.link = BoardLink(self.pty, "sim")

    def _read(self) -> None:
        for raw in self.proc.stdout:
            parts = raw.split()
            if len(parts) < 2 or not parts[1].isdigit():
                continue  # simavr's own messages
            with self.lock:
                if parts[0] == b"P":
                    self.pulses.append((int(parts[1]), int(parts[2]), int(parts[3]) / 1000.0))
                elif parts[0] == b"RX":
                    self.rx.append(int(parts[1]))

    def ask(self, msg, timeout_s: float = 5.0) -> p.Telemetry:
        seq = self.link.send(msg)
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            for _, m in self.link.receive():
                if isinstance(m, p.Telemetry) and m.ack_seq == seq:
                    return m
        raise AssertionError(f"firmware did not acknowledge {msg} within {timeout_s} s")

    def widths_after(self, t_us: int, n_frames: int = 3, timeout_s: float = 5.0) -> dict:
        """ch -> widths of the pulses rising after sim time ``t_us`` (waits for n frames)."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            with self.lock:
                got = [x for x in self.pulses if x[1] > t_us]
            if sum(1 for x in got if x[0] == 0) >= n_frames:
                out: dict[int, list[float]] = {}
                for ch, _, w in got:
                    out.setdefault(ch, []).append(w)
                return out
            time.sleep(0.01)
        raise AssertionError("no pulses measured")

    def now_us(self) -> int:
        """Sim time of the last byte delivered to the UART (the last command's end)."""
        time.sleep(0.05)  # the reader thread catches up with the harness's output
        with self.lock:
            return max([*self.rx[-1:], 0])

    def close(self) -> None:
        self.link.close()
        self.proc.terminate()
        try:
            self.proc.wait(timeout=5)
        except subprocess.TimeoutExpired:
            self.proc.kill()


@pytest.fixture
def sim(build):
    s = Sim(build)
    yield s
    s.close()


def test_boots_disarmed_at_neutral(sim):
    w = sim.widths_after(25_000)  # after the first frame (outputs set up by then)
    for ch in range(4):
        assert all(abs(x - 1500) < 2 for x in w[ch]), (ch, w[ch])
    for ch in range(4, 8):
        assert all(abs(x - 1000) < 2 for x in w[ch]), (ch, w[ch])  # servos at 0 deg
    t = sim.ask(p.Heartbeat())
    assert not t.armed and t.pulse_us == (1500,) * 4
    assert abs(t.supply_mv - 16000) < 100  # ADC0 = 2.807 V behind the 5.7x divider
    t = sim.ask(p.Thrust((1700,) * 4))
    assert t.flags & p.Flags.REJECTED
    w = sim.widths_after(sim.now_us())
    assert all(abs(x - 1500) < 2 for x in w[0])


def test_pulse_widths_clamping_and_watchdog(sim):
    assert sim.ask(p.Arm()).armed
    cmd = (1200, 1350, 1650, 1800)
    t = sim.ask(p.Thrust(cmd))
    assert t.pulse_us == cmd
    sim.ask(p.Servo((0, 4500, 9000, 18000)))
    w = sim.widths_after(sim.now_us() + 20_000)
    for ch, want in enumerate((*cmd, 1000, 1250, 1500, 2000)):
        assert all(abs(x - want) <= 2 for x in w[ch]), (
            ch,
            want,
            [x for x in w[ch] if abs(x - want) > 2],
        )
    t = sim.ask(p.Thrust((900, 2100, 1000, 2000)))
    assert t.pulse_us == (1100, 1900, 1100, 1900) and t.flags & p.Flags.CLAMPED
    w = sim.widths_after(sim.now_us() + 20_000)
    for ch, want in enumerate((1100, 1900, 1100, 1900)):
        assert all(abs(x - want) <= 2 for x in w[ch]), (
            ch,
            want,
            [x for x in w[ch] if abs(x - want) > 2],
        )
    # silence: the 250 ms link watchdog sets neutral (within one 20 ms PWM frame after it)
    with sim.lock:
        t_last = sim.rx[-1]
    deadline = time.monotonic() + 10
    t_neutral = None
    while time.monotonic() < deadline and t_neutral is None:
        time.sleep(0.05)
        with sim.lock:
            late = [x for x in sim.pulses if x[0] == 0 and x[1] > t_last]
        for _, t_rise, width in late:
            if abs(width - 1500) < 2:
                t_neutral = t_rise
                break
    assert t_neutral is not None, "thrusters never returned to neutral"
    delay_ms = (t_neutral - t_last) / 1000
    assert 250 - 20 <= delay_ms <= 250 + 20 + 5, delay_ms
    t = sim.ask(p.Heartbeat())
    assert t.failsafe and not t.armed and t.angle_cdeg == (0, 4500, 9000, 18000)  # servos hold


def test_garbage_and_bad_crc_are_dropped(sim):
    sim.link.write_raw(os.urandom(200).replace(b"\x00", b"\x01") + b"\x00")
    bad = bytearray(p.encode_frame(p.Arm(), 5))
    bad[3] ^= 0x20
    sim.link.write_raw(bytes(bad))
    t = sim.ask(p.Heartbeat())
    assert t.rx_errors >= 2 and not t.armed
