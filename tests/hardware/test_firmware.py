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

    def __init__(self, build: Path, reset_wait_s: float | None = None) -> None:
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
        # talk only once the firmware runs (its first pulse is measured): a byte delivered
        # before main() has enabled the UART is lost, as on the real chip
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline:
            with self.lock:
                if self.pulses:
                    break
            time.sleep(0.005)
        self.link = BoardLink(self.pty, "sim", reset_wait_s=reset_wait_s)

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


def test_a_telemetry_sent_to_the_board_is_dropped(sim):
    bad = sim.link.send(p.Telemetry(1, p.Flags(0), (1500,) * 4, (0,) * 4, 0, 0, 0))
    t = sim.ask(p.Heartbeat())
    assert t.rx_errors == 1 and t.ack_seq != bad


def test_boot_announcement_is_read_after_opening(build):
    """What the host waits for after the DTR reset: the firmware's first telemetry."""
    s = Sim(build)
    try:
        assert s.ask(p.Arm()).armed
        s.link.close()
        opened: list = []

        def open_link() -> None:
            link = BoardLink(s.pty, reset_wait_s=5.0)
            opened.append((link, time.monotonic()))

        th = threading.Thread(target=open_link)
        th.start()
        # the port is open (the link's descriptor exists, however slowly the thread ran):
        # now the DTR pulse resets the board
        deadline = time.monotonic() + 10
        while not _open_here(s.pty) and time.monotonic() < deadline:
            time.sleep(0.005)
        assert _open_here(s.pty), "the link did not open the pty within 10 s"
        t_reset = time.monotonic()
        s.proc.stdin.write(b"R")
        s.proc.stdin.flush()
        th.join(timeout=10)
        assert opened, "the link did not open"
        s.link, t_opened = opened[0]
        tel = s.link.boot_telemetry
        assert tel is not None and tel.ack_seq == 0 and not tel.armed, tel
        assert tel.pulse_us == (1500,) * 4 and tel.since_valid_ms == 0
        # the announcement (ack_seq 0, above) ended the wait, not the 5 s timeout, whose probe
        # would be acknowledged with its own seq; and the wait ended after the reset (an order
        # of events: simavr's speed is the host's)
        assert t_opened > t_reset
        assert not s.ask(p.Heartbeat()).armed  # it really rebooted: disarmed
    finally:
        s.close()


def _open_here(path: str) -> bool:
    """Whether this process holds a descriptor open on ``path`` (Linux ``/proc``)."""
    for fd in os.listdir("/proc/self/fd"):
        try:
            if os.readlink(f"/proc/self/fd/{fd}") == path:
                return True
        except OSError:
            continue
    return False


def test_fuzz_garbage_keeps_the_firmware_running_and_its_state(sim):
    """Random bytes over the pty (a seeded 4 kB, zero-delimited at random): the board keeps
    running (no watchdog reset), keeps its armed state and outputs, and acknowledges the valid
    frames interleaved with the garbage and after it."""
    import numpy as np

    rng = np.random.default_rng(8)

    def garbage(n: int) -> bytes:
        g = rng.integers(0, 256, n, dtype=np.uint8)
        g[rng.random(n) < 0.03] = 0
        return g.tobytes()

    # disarmed: garbage changes nothing
    sim.link.write_raw(garbage(800) + b"\x00")
    t = sim.ask(p.Heartbeat())
    assert not t.armed and t.pulse_us == (1500,) * 4 and t.rx_errors > 0
    # armed, thrusting: garbage with a heartbeat every 300 bytes (30 ms of line time) so the
    # 250 ms link watchdog is fed only by the valid frames inside the noise
    assert sim.ask(p.Arm()).armed
    cmd = (1600, 1400, 1550, 1450)
    assert sim.ask(p.Thrust(cmd)).pulse_us == cmd
    errors0 = sim.ask(p.Heartbeat()).rx_errors
    seqs = []
    for _ in range(10):
        sim.link.write_raw(garbage(300) + b"\x00")
        seqs.append(sim.link.send(p.Heartbeat()))
    acked = set()
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline and not set(seqs) <= acked:
        for _, m in sim.link.receive():
            if isinstance(m, p.Telemetry):
                acked.add(m.ack_seq)
                assert m.armed and not m.failsafe and m.pulse_us == cmd, m
                assert not m.flags & p.Flags.WDT_RESET
    assert len(set(seqs) & acked) >= 8, (seqs, acked)  # a few may share a frame with noise
    t = sim.ask(p.Thrust(cmd))
    assert t.armed and t.pulse_us == cmd and t.rx_errors > errors0
    w = sim.widths_after(sim.now_us())
    for ch, want in enumerate(cmd):
        assert all(abs(x - want) <= 2 for x in w[ch]), (ch, want, w[ch])
