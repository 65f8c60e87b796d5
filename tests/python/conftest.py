"""Fixtures for the real-client tests: a tiltsim SITL process on free loopback ports.

The binary is $TILTSIM_BIN, else release/tiltsim in $CARGO_TARGET_DIR or target/
(tools/test-all.sh sets TILTSIM_BIN to the binary its `cargo test --release` built). Each test gets its own
SITL with its own ports, so tests never collide with each other or with a running `tiltsim run`.
"""
import os
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
BINARY = Path(
    os.environ.get("TILTSIM_BIN")
    or Path(os.environ.get("CARGO_TARGET_DIR") or ROOT / "target").resolve() / "release" / "tiltsim"
)
HOME_LAT, HOME_LON, HOME_ALT = 47.397742, 8.545594, 488.0
M_PER_DEG = 6_371_000.0 * 3.141592653589793 / 180.0


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def free_consecutive_ports(n: int) -> int:
    """The first of `n` consecutive free UDP ports (a swarm's API links send to base + i)."""
    import random
    for _ in range(100):
        base = random.randrange(20000, 60000 - n)
        socks = []
        try:
            for i in range(n):
                s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
                socks.append(s)
                s.bind(("127.0.0.1", base + i))
            return base
        except OSError:
            continue
        finally:
            for s in socks:
                s.close()
    raise RuntimeError("no %d consecutive free UDP ports" % n)


def north_east(lat_deg, lon_deg):
    import math
    return ((lat_deg - HOME_LAT) * M_PER_DEG, (lon_deg - HOME_LON) * M_PER_DEG * math.cos(math.radians(HOME_LAT)))


def lat_lon(north_m, east_m):
    import math
    return HOME_LAT + north_m / M_PER_DEG, HOME_LON + east_m / (M_PER_DEG * math.cos(math.radians(HOME_LAT)))


class Sitl:
    """A running `tiltsim run` whose GCS link sends to `gcs_port` and API link to `api_port`;
    with `count` > 1 a `tiltsim swarm`, whose vehicle i sends API traffic to `api_port` + i."""

    def __init__(self, tmp: Path, speed: float, mission=None, extra_args=(), count=1):
        self.gcs_port = free_port()
        self.api_port = free_port() if count == 1 else free_consecutive_ports(count)
        cfg = tmp / "ports.toml"
        cfg.write_text(
            "[link.gcs]\nlocal_port = 0\nremote = \"127.0.0.1:%d\"\n"
            "[link.api]\nlocal_port = 0\nremote = \"127.0.0.1:%d\"\n" % (self.gcs_port, self.api_port)
        )
        self.out = tmp / "run"
        command = ["run"] if count == 1 else ["swarm", "--count", str(count)]
        args = [str(BINARY), "--config", str(cfg), *command, "--speed", str(speed), "--out", str(self.out)]
        if mission:
            args += ["--mission", str(mission)]
        args += list(extra_args)
        self.log = open(tmp / "sitl.log", "w")
        self.proc = subprocess.Popen(args, stdout=self.log, stderr=subprocess.STDOUT, cwd=ROOT)
        self.speed = speed

    def stop(self):
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
        self.log.close()


@pytest.fixture
def sitl_factory(tmp_path):
    started = []

    def start(speed=5.0, mission=None, extra_args=(), count=1):
        s = Sitl(tmp_path, speed, mission, extra_args, count)
        started.append(s)
        return s

    yield start
    for s in started:
        s.stop()
        assert s.proc.returncode in (0, -15), "the SITL exited with %s; log: %s" % (
            s.proc.returncode, (tmp_path / "sitl.log").read_text()[-2000:])


class Listener(threading.Thread):
    """pymavlink on a link, in the background: keeps the latest of each message type and the
    energy_j values, so a test driven by another client can check outcomes."""

    def __init__(self, port):
        super().__init__(daemon=True)
        self.conn = mavutil.mavlink_connection("udpin:127.0.0.1:%d" % port)
        self.latest = {}
        self.energy = []
        self.texts = []
        self.positions = []
        self.running = True
        self.start()

    def run(self):
        while self.running:
            m = self.conn.recv_match(blocking=True, timeout=0.2)
            if m is None:
                continue
            t = m.get_type()
            self.latest[t] = m
            if t == "NAMED_VALUE_FLOAT" and m.name == "energy_j":
                self.energy.append(m.value)
            elif t == "STATUSTEXT":
                self.texts.append(m.text)
            elif t == "GLOBAL_POSITION_INT":
                self.positions.append((m.lat * 1e-7, m.lon * 1e-7, m.relative_alt / 1000.0))

    def close(self):
        self.running = False
        self.join(timeout=2)
        self.conn.close()


@pytest.fixture
def listener_factory():
    made = []

    def make(port):
        l = Listener(port)
        made.append(l)
        return l

    yield make
    for l in made:
        l.close()


class MavProxy:
    """MAVProxy 1.8.x headless on a link, driven through stdin (it reads stdin only without
    --non-interactive); its output lines are collected for `said`."""

    def __init__(self, tmp: Path, master_port: int, modules: str, extra_args=()):
        mavproxy = Path(sys.executable).parent / "mavproxy.py"
        self.proc = subprocess.Popen(
            [sys.executable, str(mavproxy), "--master=udpin:127.0.0.1:%d" % master_port,
             "--no-state", "--default-modules=" + modules, "--state-basedir=%s" % tmp, *extra_args],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, cwd=tmp)
        self.lines = []
        threading.Thread(target=lambda: [self.lines.append(l) for l in self.proc.stdout], daemon=True).start()

    def said(self, text):
        return any(text in l for l in self.lines)

    def cmd(self, c):
        self.proc.stdin.write(c + "\n")
        self.proc.stdin.flush()

    def stop(self):
        self.proc.terminate()
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()


@pytest.fixture
def mavproxy_factory(tmp_path):
    started = []

    def start(master_port, modules, extra_args=()):
        m = MavProxy(tmp_path, master_port, modules, extra_args)
        started.append(m)
        return m

    yield start
    for m in started:
        m.stop()


def wait_until(pred, timeout_s, what):
    end = time.time() + timeout_s
    while time.time() < end:
        if pred():
            return
        time.sleep(0.05)
    raise AssertionError("timed out waiting for " + what)
