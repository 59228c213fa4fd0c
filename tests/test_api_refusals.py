"""The Python API refuses what it cannot do before anything is sent: bad values, wrong types, a
closed session, a session never opened, a controller reset not asked for outright. Driven over
the simulated firmware in memory (tests/lockstep.py), which records what reached it."""

from __future__ import annotations

import math

import pytest

import arosctl
from lockstep import LockstepLink, api_robot, firmware

BAD_SECONDS = [-1, math.nan, math.inf, -math.inf, "1", True]


def moves(link: LockstepLink) -> list[bytes]:
    """What reached the firmware that could move the robot (any motion command but a stop)."""
    names = ("VEL", "RVEL", "MOVE", "HEAD", "DHEAD", "ENABLE")
    numbers = {arosctl.encode(n, 1)[3] for n in names}
    stops = {arosctl.encode("VEL", 0), arosctl.encode("RVEL", 0)}
    return [w for w in link.received if w[3] in numbers and w not in stops]


@pytest.mark.parametrize("bad", BAD_SECONDS, ids=repr)
def test_a_bad_timeout_or_duration_is_a_usage_error_and_nothing_is_sent(bad):
    link = LockstepLink(firmware())
    with api_robot(link) as robot:
        robot.enable_motors()
        before = list(link.received)
        calls = [lambda: robot.drive(100, timeout=bad), lambda: robot.turn(90, timeout=bad),
                 lambda: robot.heading(45, timeout=bad), lambda: robot.drive(vel=100, duration=bad),
                 lambda: robot.enable_motors(timeout=bad), lambda: robot.sips(timeout=bad),
                 lambda: robot.sonar(timeout=bad)]
        for call in calls:
            with pytest.raises(arosctl.UsageError, match=r"finite number of seconds|duration"):
                call()
        assert link.received == before


def test_zero_is_a_timeout_and_none_is_no_limit():
    with api_robot() as robot:
        assert list(robot.sips(timeout=0)) == []
        assert len(list(robot.sips(count=2, timeout=None))) == 2


@pytest.mark.parametrize("call", [
    lambda: arosctl.decode(5),
    lambda: arosctl.decode(None),
    lambda: arosctl.connect(123),
    lambda: arosctl.connect("sim://", timeout=math.nan),
    lambda: arosctl.encode(None),
    lambda: arosctl.encode(3.5),
], ids=["decode(5)", "decode(None)", "connect(123)", "connect(timeout=nan)", "encode(None)", "encode(3.5)"])
def test_a_wrong_type_offline_is_a_usage_error(call):
    with pytest.raises(arosctl.UsageError):
        call()


def test_a_wrong_type_on_a_live_robot_is_a_usage_error_and_nothing_is_sent():
    link = LockstepLink(firmware())
    with api_robot(link) as robot:
        before = list(link.received)
        for call in (lambda: robot.send(None), lambda: robot.send(["VEL"]), lambda: robot.send("VEL", "fast"),
                     lambda: robot.on_sip(5), lambda: robot.drive("far"), lambda: robot.turn(None),
                     lambda: robot.sips(count=-1), lambda: robot.sips(count=1.5), lambda: robot.say(5)):
            with pytest.raises(arosctl.UsageError):
                call()
        assert link.received == before


def test_every_method_of_a_closed_robot_says_the_session_is_closed():
    link = LockstepLink(firmware())
    with api_robot(link) as robot:
        robot.enable_motors()
    sent = len(link.received)
    calls = {"drive": lambda: robot.drive(100), "drive(vel)": lambda: robot.drive(vel=100, duration=1),
             "turn": lambda: robot.turn(90), "heading": lambda: robot.heading(0), "send": lambda: robot.send("PULSE"),
             "stop": robot.stop, "enable_motors": robot.enable_motors, "on_sip": lambda: robot.on_sip(print),
             "sips": lambda: robot.sips(count=1), "sonar": robot.sonar, "say": lambda: robot.say("C5:100")}
    for name, call in calls.items():
        with pytest.raises(arosctl.LinkLost) as caught:
            call()
        assert str(caught.value) == "the session is closed", name
    assert len(link.received) == sent
    robot.close()  # still idempotent


def test_a_session_not_opened_cannot_move_and_says_so():
    link = LockstepLink(firmware())
    with api_robot(link, open_session=False) as robot:
        assert robot.identity.subclass == "p3dx-sh"
        for call in (lambda: robot.drive(100), lambda: robot.turn(90), lambda: robot.drive(vel=100, duration=1)):
            with pytest.raises(arosctl.UsageError, match="the session was not opened"):
                call()
        with pytest.raises(arosctl.ArosError, match="the session was not opened"):
            robot.send("VEL", 100)
        with pytest.raises(arosctl.ArosError, match="the session was not opened"):
            robot.enable_motors()
    assert not [w for w in link.received if w[3] not in (0, 1, 2)]  # the handshake, nothing after it


def test_ctrl_c_in_a_session_not_opened_is_the_interrupt_not_an_error_of_the_exit():
    with pytest.raises(KeyboardInterrupt), api_robot(open_session=False):
        raise KeyboardInterrupt


@pytest.mark.parametrize("command", ["RESET", "reset", "MAINTENANCE", 253, 255, "POWERONLIKE_RESET"])
def test_a_controller_reset_needs_force(command):
    link = LockstepLink(firmware())
    with api_robot(link) as robot:
        before = list(link.received)
        with pytest.raises(arosctl.UsageError, match="resets the robot's controller") as caught:
            robot.send(command)
        assert "force=True" in (caught.value.hint or "")
        assert link.received == before
        wire = robot.send("MAINTENANCE" if command in ("MAINTENANCE", 255) else "RESET", force=True)
        assert link.received[len(before)] == wire


def test_a_pressed_e_stop_refuses_motions_and_enabling_before_anything_is_sent():
    link = LockstepLink(firmware())
    with api_robot(link) as robot:
        robot.enable_motors()
        link.firmware.estop_button = True
        next(robot.sips(count=1, timeout=5))  # a SIP that shows it
        next(robot.sips(count=1, timeout=5))
        before = list(link.received)
        for call in (lambda: robot.drive(100), lambda: robot.turn(90), lambda: robot.drive(vel=100, duration=1)):
            with pytest.raises(arosctl.RobotRefused, match="the robot's e-stop is pressed"):
                call()
        with pytest.raises(arosctl.RobotRefused, match="cannot enable the motors: the robot's e-stop is pressed"):
            robot.enable_motors()
        assert [w for w in link.received[len(before):] if w != arosctl.encode("PULSE")] == []


def test_the_e_stop_is_checked_in_one_place():
    # Where a refusal is decided (the runtime, the API, the CLI), only readiness.py branches on the
    # e-stop; the screens (ui/, render.py) only show it, and the simulator has its own button.
    import ast

    from conftest import ROOT

    pkg = ROOT / "arosctl"
    deciding = [*(pkg / "runtime").glob("*.py"), pkg / "api.py", *(pkg / "cli").glob("*.py")]

    def branches_on_estop(path) -> bool:
        tests = [n.test for n in ast.walk(ast.parse(path.read_text())) if isinstance(n, ast.If | ast.IfExp)]
        return any(isinstance(a, ast.Attribute) and a.attr == "estop" for t in tests for a in ast.walk(t))

    assert [p.name for p in deciding if branches_on_estop(p)] == ["readiness.py"]
