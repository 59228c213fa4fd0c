"""A motion ends where it says: at its goal within tolerance, or at a stall, a bumper or its time
limit; one runs at a time. Most tests drive the runtime's motions in-process, over the simulated
firmware on a fake clock (tests/lockstep.py); the CLI's own part (exit 8, the shell's warning
line) runs the real command."""

from __future__ import annotations

import ast
import json
import re
import subprocess
import threading

import pytest

import arosctl
from arosctl.runtime import motion
from arosctl.runtime.motion import Goal, _Watch, perform
from arosctl.sim.factory import load_world
from conftest import MAPS, ROOT, arosctl_exe
from lockstep import LockstepLink, api_robot, firmware, runtime_robot

WALL_MAP = """2D-Map
LineMinPos: 0 0
LineMaxPos: 10000 10000
NumLines: 4
LINES
0 10000 0 0
0 0 10000 0
10000 0 10000 10000
0 10000 10000 10000
DATA
"""
FACING_WALL = (500.0, 5000.0, 180.0)  # 500 mm from a wall, facing it (its front is 250 mm away)


def run(*args: str, stdin: str | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*arosctl_exe(), *args], input=stdin, capture_output=True, text=True, timeout=90)


@pytest.fixture
def wall_map(tmp_path):
    path = tmp_path / "box.map"
    path.write_text(WALL_MAP)
    return path


@pytest.fixture
def facing_wall(wall_map):
    """The in-memory simulator's robot (`model`) 500 mm from a wall, facing it."""

    def robot(model: str = "p3dx-sh"):
        return api_robot(firmware(model, load_world(str(wall_map)), FACING_WALL))

    return robot


def result(r: subprocess.CompletedProcess[str]) -> dict:
    (line,) = r.stdout.splitlines()
    return json.loads(line)


def commands(link: LockstepLink, name: str) -> list[bytes]:
    """Every packet of command `name` the firmware received."""
    number = arosctl.encode(name, 0)[3]
    return [w for w in link.received if w[3] == number]


def test_a_velocity_drive_into_a_wall_stops_at_the_stall(facing_wall):
    with facing_wall() as robot:
        robot.enable_motors()
        m = robot.drive(vel=300, duration=30, check=False)
    assert m.stopped_by == "stall" and m.stalled is True
    assert 150 < m.distance_mm < 300  # it reached the wall and went no further
    assert m.duration_s < 15  # stopped at the stall, not after the 30 s asked for
    assert "the wheels stalled" in m.why()


def test_a_distance_drive_blocked_by_a_wall_says_which_bumpers(facing_wall):
    with facing_wall("peoplebot-sh") as robot:
        robot.enable_motors()
        with pytest.raises(arosctl.MotionIncomplete) as caught:
            robot.drive(1500)
    m = caught.value.motion
    assert m.stopped_by == "stall" and m.stalled is True
    assert m.bumpers == ("front1", "front2", "front3", "front4", "front5")
    assert "bumpers: front1" in str(caught.value)


def test_a_goal_reached_is_done_with_no_stall(facing_wall):
    with facing_wall() as robot:
        robot.enable_motors()
        m = robot.drive(-300)
    assert m.stopped_by == "done" and m.stalled is False and m.bumpers == ()
    assert m.pose.x_mm == pytest.approx(-300, abs=5)


def test_a_position_drive_that_runs_out_of_time_exits_8():
    r = run("drive", "--port", "sim://", "--enable", "--distance", "20000", "--timeout", "1", "--json")
    assert r.returncode == 8, r.stderr
    assert result(r)["stopped_by"] == "timeout"
    assert "it timed out" in r.stderr


def test_backing_away_from_the_wall_after_a_stall_completes(facing_wall):
    # Each motion is judged on its own SIPs: the stall and the pressed front bumpers of the first
    # do not stop the second, which drives away from the wall.
    with facing_wall("peoplebot-sh") as robot:
        robot.enable_motors()
        first = robot.drive(vel=300, duration=30, check=False)
        second = robot.drive(vel=-200, duration=1)
    assert first.stopped_by == "stall" and first.bumpers
    assert second.stopped_by == "time" and second.stalled is False and second.bumpers == ()


def test_the_shell_prints_a_warning_line_for_a_blocked_drive(wall_map):
    port = f"sim://p3dx-sh?map={wall_map}&start=500,5000,180"
    r = run("shell", "--port", port, stdin="drive --enable --distance 1500\n")
    assert r.returncode == 8, r.stderr
    warnings = [line for line in r.stderr.splitlines() if line.startswith("arosctl: warning: <stdin>:1: the motion did not")]
    assert len(warnings) == 1 and "stalled after" in warnings[0]
    assert "(stopped by stall)" in r.stdout


def test_a_velocity_above_the_config_maximum_is_limited_and_said_so():
    link = LockstepLink(firmware())
    with api_robot(link) as robot:
        robot.enable_motors()
        with pytest.warns(RuntimeWarning, match=r"vel 3000 mm/s is above the robot's maximum \(CONFIG 2200 mm/s\): "
                                                r"limited to 2200 mm/s"):
            robot.drive(vel=3000, duration=0.5)
    assert arosctl.encode("VEL", 2200) in link.received and arosctl.encode("VEL", 3000) not in link.received


@pytest.mark.skipif(not (MAPS / "triangle.map").exists(), reason="../shared/maps/triangle.map is not here")
@pytest.mark.parametrize("goal", [{"vel": 300, "duration": 3}, {"distance": 1500}], ids=["vel", "distance"])
def test_the_reported_triangle_map_case_stalls(goal):
    with api_robot(firmware("p3dx", load_world(str(MAPS / "triangle.map")), FACING_WALL)) as robot:
        robot.enable_motors()
        m = robot.drive(**goal, check=False)
    assert m.stopped_by == "stall"


def test_exit_code_8_is_documented_everywhere():
    from arosctl.cli.boundary import exit_status_for
    from arosctl.errors import MotionIncomplete
    from conftest import ROOT

    assert exit_status_for(MotionIncomplete("blocked")) == 8
    assert "| 8 | the motion did not complete" in (ROOT / "README.md").read_text()
    assert "\\fB8\\fR\nthe motion did not complete" in (ROOT / "man" / "arosctl.1").read_text()
    assert "Exit 8 when the goal was not reached" in run("drive", "--help").stdout


def test_a_bumper_stops_a_motion_only_towards_it():
    with runtime_robot(firmware("peoplebot-sh")) as runtime:
        sip = runtime.wait_for_sip(timeout=5)
        front = sip._replace(front_bumper_bits=0b00100, rear_bumper_bits=0, left_stall=False, right_stall=False)
        rear = sip._replace(front_bumper_bits=0, rear_bumper_bits=0b00001, left_stall=False, right_stall=False)
        forward = _Watch(runtime, Goal.distance(500), None)
        backward = _Watch(runtime, Goal.velocity(-200, duration=1), None)
        turning = _Watch(runtime, Goal.turn(90), None)
    assert forward.blocked(front) == "bumper" and forward.bumpers == {"front3"}
    assert forward.blocked(rear) is None  # pushed from behind while driving away: go on
    assert backward.blocked(rear) == "bumper" and backward.blocked(front) is None
    assert turning.blocked(front) is None and turning.bumpers == {"front3"}  # reported, not a stop
    stalled = sip._replace(left_stall=True, front_bumper_bits=0, rear_bumper_bits=0)
    assert turning.blocked(stalled) == "stall" and turning.stalled


@pytest.mark.parametrize(("degrees", "heading"), [(270, -90.0), (360, 0.0), (-300, 60.0)])
def test_a_turn_of_more_than_half_a_turn_turns_by_that_much(degrees, heading):
    # DHEAD reaches its set-point the short way round: 270 alone would turn −90, and 360 not at all.
    with api_robot() as robot:
        robot.enable_motors()
        m = robot.turn(degrees)
    assert m.stopped_by == "done"
    assert abs(m.turned_deg - degrees) < 1.0, m
    assert abs((m.pose.th_deg - heading + 180) % 360 - 180) < 1.0, m


def test_a_turn_that_times_out_says_how_far_it_turned():
    with api_robot() as robot:
        robot.enable_motors()
        with pytest.raises(arosctl.MotionIncomplete) as caught:
            robot.turn(300, timeout=1)
    m = caught.value.motion
    assert m.stopped_by == "timeout" and 0 < m.turned_deg < 300, m
    # The limit, then what the stop took after it: "timed out after 2.0 s" read as a 2 s limit.
    said = re.search(r"it timed out at 1 s and stopped after (\d+)° and [\d.]+ s \(goal: turn 300°\)", str(caught.value))
    assert said and abs(int(said.group(1)) - m.turned_deg) <= 1, caught.value


# ---- one motion at a time -----------------------------------------------------------------------


def test_a_second_motion_while_one_runs_is_refused_before_anything_is_sent():
    link = LockstepLink(firmware())
    refusals: list[BaseException] = []
    with api_robot(link) as robot:
        robot.enable_motors()

        def second_motion(sip: arosctl.Sip) -> None:  # another thread, while the first drives
            if not refusals and sip.vel_mm_s:
                try:
                    robot.drive(-1000)
                except BaseException as exc:
                    refusals.append(exc)

        robot.on_sip(second_motion)
        m = robot.drive(1000)
    assert [type(e) for e in refusals] == [arosctl.UsageError] and str(refusals[0]) == "a motion is already running"
    assert commands(link, "MOVE") == [arosctl.encode("MOVE", 1000)]  # the refused one sent nothing
    assert m.stopped_by == "done" and m.pose.x_mm == pytest.approx(1000, abs=motion.tolerance_mm(1000))


def test_a_second_thread_is_refused_and_the_robot_can_still_be_stopped():
    with api_robot() as robot:
        robot.enable_motors()
        outcome: list[object] = []

        def from_another_thread(sip: arosctl.Sip) -> None:
            if outcome or not sip.vel_mm_s:
                return

            def ask() -> None:
                try:
                    robot.turn(90)
                except arosctl.UsageError as exc:
                    outcome.append(str(exc))
                robot.stop()  # not a motion: always allowed
                outcome.append("stopped")

            t = threading.Thread(target=ask, name="arosctl-test-second")
            t.start()
            t.join()

        robot.on_sip(from_another_thread)
        m = robot.drive(vel=200, duration=5, check=False)  # the test's thread drives; another one asks
    assert outcome == ["a motion is already running", "stopped"]
    assert m.stopped_by == "time"


# ---- done only at the goal ----------------------------------------------------------------------


def stop_when(robot: arosctl.Robot, reached) -> None:
    """Stop the robot (VEL 0, RVEL 0: no stall) once `reached(pose)`, as another program might."""
    stopped: list[bool] = []

    def check(_sip: arosctl.Sip) -> None:
        if not stopped and robot.pose is not None and reached(robot.pose):
            stopped.append(True)
            robot.stop()

    robot.on_sip(check)


def test_a_distance_at_rest_short_of_its_goal_is_not_done():
    with api_robot() as robot:
        robot.enable_motors()
        stop_when(robot, lambda pose: pose.x_mm > 300)
        with pytest.raises(arosctl.MotionIncomplete) as caught:
            robot.drive(1000)
    m = caught.value.motion
    assert m.stopped_by == "timeout" and not m.stalled and 300 < m.distance_mm < 700, m
    assert "it timed out" in str(caught.value)


def test_a_turn_at_rest_short_of_its_goal_is_not_done():
    with api_robot() as robot:
        robot.enable_motors()
        stop_when(robot, lambda pose: pose.turned_deg > 20)  # it decelerates on to about 60°
        m = robot.turn(90, check=False)
    assert m.stopped_by == "timeout" and 20 < m.turned_deg < 90 - motion.TURN_TOLERANCE_DEG, m


def test_the_tolerances_are_twenty_mm_or_two_percent_and_five_degrees():
    assert motion.tolerance_mm(300) == 20 and motion.tolerance_mm(5000) == 100 and motion.tolerance_mm(-5000) == 100
    assert motion.TURN_TOLERANCE_DEG == 5
    readme = (ROOT / "README.md").read_text()
    assert "max(20 mm, 2 %)" in readme and "5°" in readme and "a motion is already running" in readme
    doc = arosctl.Robot.drive.__doc__ or ""
    assert "max(20 mm, 2 %)" in doc and "already running" in doc


# ---- one clock ----------------------------------------------------------------------------------


def test_motions_read_no_clock_but_the_robots():
    tree = ast.parse((ROOT / "arosctl" / "runtime" / "motion.py").read_text())
    names = {a.name for node in ast.walk(tree) if isinstance(node, ast.Import | ast.ImportFrom) for a in node.names}
    reads = {n.value.id for n in ast.walk(tree) if isinstance(n, ast.Attribute) and isinstance(n.value, ast.Name)}
    assert "time" not in names and "monotonic" not in names and "time" not in reads


def test_a_motion_is_timed_by_the_robots_clock():
    # 30 s of simulated driving: on the fake clock it takes what computing it takes.
    with runtime_robot() as runtime:
        runtime.enable_motors()
        m = perform(runtime, Goal.velocity(100, duration=30))
        assert m.stopped_by == "time" and 30 <= m.duration_s < 31
        assert runtime.now() >= 30
