"""A callback can never leave a session alive but deaf: listeners run on the I/O thread only, an
`Exception` in one is a warning (as a value) and the reader goes on, `sys.exit()` or a
KeyboardInterrupt in one ends the script through its `with` block (the panic stop), and an I/O
thread that dies for any other reason is a lost session."""

from __future__ import annotations

import subprocess
import sys
import threading
import warnings

import pytest

import arosctl
from arosctl.protocol import session as s
from arosctl.protocol.commands import encode
from arosctl.runtime.robot import CallbackFailed, RobotEvent
from arosctl.sim.world import World
from peers import ScriptedRobot

CLOSE_TAIL = [encode("VEL", 0), encode("RVEL", 0), encode("ENABLE", 0), encode("CLOSE", 1)]
STOPS = {encode("ESTOP"), encode("VEL", 0), encode("RVEL", 0)}

SCRIPT = """
import sys, time
import arosctl

with arosctl.connect(sys.argv[1]) as robot:
    robot.enable_motors()
    def end(sip):
        if sip.vel_mm_s > 50:
            {action}
    robot.on_sip(end)
    {main}
print("not reached")
"""
IN_DRIVE = "robot.drive(vel=100, duration=60)"
ASLEEP = "robot.send('VEL', 100); time.sleep(60)"  # the main thread in a long sleep, not in the library


@pytest.mark.parametrize("main", [IN_DRIVE, ASLEEP], ids=["in drive", "asleep"])
@pytest.mark.parametrize("action, code", [("sys.exit(0)", 0), ("raise KeyboardInterrupt", 1)],
                         ids=["sys.exit", "KeyboardInterrupt"])
def test_a_callback_that_ends_the_script_unwinds_its_with_block_with_the_panic_stop(action, code, main, tmp_path):
    script = tmp_path / "script.py"
    script.write_text(SCRIPT.replace("{action}", action).replace("{main}", main))
    with ScriptedRobot(world=World(name="open floor")) as peer:
        r = subprocess.run([sys.executable, str(script), peer.port], capture_output=True, text=True, timeout=45)
        assert peer.wait_until(lambda p: p.received and p.received[-1].wire == CLOSE_TAIL[-1], timeout=10), r.stderr
        wires = [x.wire for x in peer.received if x.wire != encode("PULSE")]
        tail = wires[max(i for i, w in enumerate(wires) if w == encode("VEL", 100)) + 1:]
        assert tail[-4:] == CLOSE_TAIL and set(tail[:-4]) <= STOPS, tail
        assert encode("ESTOP") in tail, tail  # the user's wish to end: the panic stop
    assert "not reached" not in r.stdout
    assert r.returncode in ((code,) if code == 0 else (1, -2)), r.stderr  # (a KeyboardInterrupt: Python's own exit)


def test_a_callback_that_raises_is_a_warning_and_the_drive_goes_on_to_its_end():
    def bad(_sip: arosctl.Sip) -> None:
        raise ValueError("bug in the callback")

    with arosctl.connect("sim://") as robot, warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        robot.enable_motors()
        robot.on_sip(bad)
        motion = robot.drive(vel=200, duration=0.5)
        assert motion.stopped_by == "time" and robot.link_lost is None
    errors = [w.message.error for w in caught if isinstance(w.message, CallbackFailed)]
    assert errors and all(isinstance(e, ValueError) for e in errors)


def test_listeners_are_called_from_the_io_thread_only():
    with arosctl.connect("sim://") as robot:
        rt = robot._rt  # the runtime's own listeners (the CLI's printers, the capture) take this rule too
        threads: list[str] = []
        done = threading.Event()

        def listener(ev: RobotEvent) -> None:
            if isinstance(ev.event, s.CommandSent) and not ev.event.keepalive:
                threads.append(threading.current_thread().name)
                if len(threads) == 20:
                    done.set()

        rt.add_listener(listener)
        for _ in range(20):
            robot.send("VEL", 0)
        assert done.wait(10)
    assert set(threads) == {"arosctl-io"}, threads


def test_an_io_thread_that_dies_is_a_lost_session_not_a_deaf_one():
    with arosctl.connect("sim://") as robot:
        rt = robot._rt

        def broken(data: bytes, now: float) -> list[s.SessionEvent]:
            raise RuntimeError("a bug under the reader")

        rt.session.receive_data = broken  # type: ignore[method-assign]  # a bug of ours, injected
        with pytest.raises(arosctl.LinkLost):
            for _ in robot.sips(timeout=10):
                pass
        assert robot.link_lost is not None and "I/O thread failed" in robot.link_lost
        with pytest.raises(arosctl.LinkLost):
            robot.send("VEL", 100)
