"""The simulator never falls so far behind its clock that it stops answering: when the host
computes the world more slowly than the clock runs, simulated time slips instead."""

from __future__ import annotations

import subprocess
import threading
import time

import pytest

from arosctl.sim.clock import BUDGET_S, SimClock
from arosctl.sim.firmware import SimFirmware
from conftest import arosctl_exe

SYNC0 = bytes.fromhex("FAFB03000000")


def _robot():
    from arosctl.sim.factory import SimSpec, make_robot

    return make_robot(SimSpec("p3dx-sh", seed=1), now=0.0)


def test_a_world_that_was_waited_for_catches_up_without_slipping():
    """A server's select waits up to half a second: the world then computes that half second at
    once (it had slipped behind, running at half speed, when a catch-up was capped in simulated time)."""
    clock, robot = SimClock(1.0), _robot()
    robot.advance(clock.now())
    time.sleep(0.6)  # the wait itself is what is tested: a simulated 0.6 s must pass with it
    reached = clock.advance([robot])
    assert clock.slipped_s == 0.0
    assert reached == pytest.approx(clock.now(), abs=0.05) and robot.time >= 0.55


def test_a_world_too_slow_for_the_clock_makes_it_slip(slow_world):
    slow_world(0.001)  # 10 ms of the world costs 1 ms: at speed 1000, a hundred times too slow
    clock, robot = SimClock(1000.0), _robot()
    time.sleep(0.05)  # 50 simulated seconds to catch up: 5 s of computing
    started = time.monotonic()
    clock.advance([robot])
    returned = time.monotonic()
    assert returned - started < BUDGET_S + 0.5  # a bounded catch-up
    assert clock.slipped_s > 10.0
    # From then on the clock says where the world is: ahead of it only by the time since.
    assert clock.now() - robot.time <= (time.monotonic() - returned) * 1000.0 + 1.0


@pytest.fixture
def slow_world(monkeypatch):
    """Make each 10 ms step of the world cost the host `seconds`: at speed 100 and 1 ms, the host
    computes the world ten times more slowly than the clock runs (as a big map's sonar may on a
    slow machine)."""

    def slow(seconds: float) -> None:
        step = SimFirmware._step

        def slow_step(self, dt):
            end = time.perf_counter() + seconds
            while time.perf_counter() < end:
                pass
            step(self, dt)

        monkeypatch.setattr(SimFirmware, "_step", slow_step)

    return slow


def _done_within(fn, seconds: float) -> bool:
    thread = threading.Thread(target=fn, daemon=True, name="arosctl-test-sim-call")
    thread.start()
    thread.join(seconds)
    return not thread.is_alive()


def test_a_sim_url_too_fast_for_the_host_still_answers_its_writer(slow_world):
    """The reader's catch-up held the port's lock for ever; the writer (a command's stop, its
    CLOSE) waited behind it with the signals blocked, and only kill -9 ended the command."""
    import arosctl

    slow_world(0.001)
    opened: list = []
    assert _done_within(lambda: opened.append(arosctl.connect("sim://?speed=100", timeout=20.0)), 30.0)
    robot = opened[0]
    try:
        for _ in range(5):
            assert _done_within(lambda: robot.send("VEL", 0), 10.0)
    finally:
        assert _done_within(robot.close, 20.0)


def test_a_sim_server_too_fast_for_the_host_still_serves_its_client(slow_world):
    from arosctl.links.resolve import open_link, parse_port
    from arosctl.protocol.session import SessionOptions
    from arosctl.runtime.robot import LiveRobot
    from arosctl.sim.factory import SimSpec, make_robot
    from arosctl.sim.server import SimServer

    slow_world(0.005)
    server = SimServer(SimClock(100.0))
    ep = server.add_tcp(make_robot(SimSpec("p3dx-sh", seed=1), now=0.0), "127.0.0.1", 0)
    with server:
        robot = LiveRobot(open_link(parse_port(f"tcp://{ep.label}")), SessionOptions())
        try:
            assert _done_within(lambda: robot.connect(timeout=20.0), 30.0)
            assert robot.identity is not None
        finally:
            assert _done_within(robot.close, 20.0)


SPEED_MISTAKES = ["nan", "inf", "0", "1000", "-1"]


def test_one_speed_range_for_arosctl_sim_and_sim_urls():
    for speed in SPEED_MISTAKES:
        sim = subprocess.run([*arosctl_exe(), "sim", "--speed", speed], capture_output=True, text=True, timeout=30)
        url = subprocess.run([*arosctl_exe(), "status", "--port", f"sim://?speed={speed}"], capture_output=True,
                             text=True, timeout=30)
        assert sim.returncode == url.returncode == 2, (speed, sim.stderr, url.stderr)
        assert sim.stderr.splitlines()[0].endswith(f"must be a number from 0.01 to 100, not {float(speed):g}")
        assert url.stderr.splitlines()[0] == f"arosctl: error: sim:// speed must be a number from 0.01 to 100, " \
                                             f"not {float(speed):g}", url.stderr
        assert url.stdout == ""


def test_a_fast_simulator_warns_that_its_watchdog_outruns_the_keepalive():
    proc = subprocess.Popen([*arosctl_exe(), "sim", "--listen", "127.0.0.1:0", "--speed", "20"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().startswith("tcp://")
    finally:
        proc.terminate()
        err = proc.communicate(timeout=10)[1]
    assert "sim: warning: at --speed 20 the robot's watchdog" in err, err
