"""A motion that does not reach its goal says so: exit 8, why in the JSON, a warning line in the shell."""

from __future__ import annotations

import json
import re
import subprocess

import pytest

from conftest import MAPS, arosctl_exe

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


def run(*args: str, stdin: str | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*arosctl_exe(), *args], input=stdin, capture_output=True, text=True, timeout=90)


@pytest.fixture
def facing_wall(tmp_path):
    """A sim:// port whose robot starts 500 mm from a wall, facing it (its front is 250 mm away)."""
    path = tmp_path / "box.map"
    path.write_text(WALL_MAP)

    def port(model: str = "p3dx-sh") -> str:
        return f"sim://{model}?map={path}&start=500,5000,180"

    return port


def result(r: subprocess.CompletedProcess[str]) -> dict:
    (line,) = r.stdout.splitlines()
    return json.loads(line)


def test_a_velocity_drive_into_a_wall_stops_at_the_stall_and_exits_8(facing_wall):
    r = run("drive", "--port", facing_wall(), "--enable", "--vel", "300", "--for", "30", "--json")
    assert r.returncode == 8, r.stderr
    obj = result(r)
    assert obj["stopped_by"] == "stall" and obj["stalled"] is True
    assert 150 < obj["distance_mm"] < 300  # it reached the wall and went no further
    assert obj["duration_s"] < 15  # stopped at the stall, not after the 30 s asked for
    assert "warning: the motion did not complete: the wheels stalled" in r.stderr
    assert "Traceback" not in r.stderr


def test_a_distance_drive_blocked_by_a_wall_exits_8_and_says_which_bumpers(facing_wall):
    r = run("drive", "--port", facing_wall("peoplebot-sh"), "--enable", "--distance", "1500", "--json")
    assert r.returncode == 8, r.stderr
    obj = result(r)
    assert obj["stopped_by"] == "stall" and obj["stalled"] is True
    assert obj["bumpers"] == ["front1", "front2", "front3", "front4", "front5"]
    assert "bumpers: front1" in r.stderr


def test_a_goal_reached_exits_0_with_no_stall(facing_wall):
    r = run("drive", "--port", facing_wall(), "--enable", "--distance", "-300", "--json")
    assert r.returncode == 0, r.stderr
    obj = result(r)
    assert obj["stopped_by"] == "done" and obj["stalled"] is False and obj["bumpers"] == []
    assert obj["x_mm"] == pytest.approx(-300, abs=5)


def test_a_position_drive_that_runs_out_of_time_exits_8():
    r = run("drive", "--port", "sim://", "--enable", "--distance", "20000", "--timeout", "1", "--json")
    assert r.returncode == 8, r.stderr
    assert result(r)["stopped_by"] == "timeout"
    assert "it timed out" in r.stderr


def test_backing_away_from_the_wall_after_a_stall_completes(facing_wall):
    # Each motion is judged on its own SIPs: the stall and the pressed front bumpers of the first
    # do not stop the second, which drives away from the wall.
    script = "drive --enable --vel 300 --for 30 --json\ndrive --vel -200 --for 1 --json\n"
    r = run("run", "--port", facing_wall("peoplebot-sh"), "--keep-going", "-", stdin=script)
    first, second = (json.loads(line) for line in r.stdout.splitlines())
    assert first["stopped_by"] == "stall" and first["bumpers"]
    assert second["stopped_by"] == "time" and second["stalled"] is False and second["bumpers"] == [], r.stderr
    assert r.returncode == 8  # the batch reports its first failure


def test_the_shell_prints_a_warning_line_for_a_blocked_drive(facing_wall):
    r = run("shell", "--port", facing_wall(), stdin="drive --enable --distance 1500\n")
    assert r.returncode == 8, r.stderr
    warnings = [line for line in r.stderr.splitlines() if line.startswith("arosctl: warning: <stdin>:1: the motion did not")]
    assert len(warnings) == 1 and "stalled after" in warnings[0]
    assert "(stopped by stall)" in r.stdout


def test_a_velocity_above_the_config_maximum_is_limited_and_said_so():
    r = run("drive", "--port", "sim://", "--enable", "--vel", "3000", "--for", "0.5", "--json")
    assert r.returncode == 0, r.stderr
    assert "warning: vel 3000 mm/s is above the robot's maximum (CONFIG 2200 mm/s): limited to 2200 mm/s" in r.stderr


@pytest.mark.skipif(not (MAPS / "triangle.map").exists(), reason="../shared/maps/triangle.map is not here")
@pytest.mark.parametrize("motion", [["--vel", "300", "--for", "3"], ["--distance", "1500"]], ids=["vel", "distance"])
def test_the_reported_triangle_map_case_exits_8(motion):
    port = f"sim://p3dx?map={MAPS / 'triangle.map'}&start=500,5000,180"
    r = run("drive", "--port", port, "--enable", *motion, "--json")
    assert r.returncode == 8, r.stderr
    assert result(r)["stopped_by"] == "stall"


def test_exit_code_8_is_documented_everywhere():
    from arosctl.cli.boundary import exit_status_for
    from arosctl.errors import MotionIncomplete
    from conftest import ROOT

    assert exit_status_for(MotionIncomplete("blocked")) == 8
    assert "| 8 | the motion did not complete" in (ROOT / "README.md").read_text()
    assert "\\fB8\\fR\nthe motion did not complete" in (ROOT / "man" / "arosctl.1").read_text()
    assert "Exit 8 when the goal was not reached" in run("drive", "--help").stdout


def test_a_bumper_stops_a_motion_only_towards_it():
    import arosctl
    from arosctl.runtime.motion import Goal, _Watch

    with arosctl.connect("sim://peoplebot-sh") as robot:
        sip = next(robot.sips(count=1, timeout=5))
    front = sip._replace(front_bumper_bits=0b00100, rear_bumper_bits=0, left_stall=False, right_stall=False)
    rear = sip._replace(front_bumper_bits=0, rear_bumper_bits=0b00001, left_stall=False, right_stall=False)
    runtime = robot._rt
    forward, backward = _Watch(runtime, Goal.distance(500), None), _Watch(runtime, Goal.velocity(-200, duration=1), None)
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
    r = run("drive", "--port", "sim://", "--enable", "--turn", str(degrees), "--json", "-q")
    assert r.returncode == 0, r.stderr
    obj = result(r)
    assert obj["stopped_by"] == "done"
    assert abs(obj["turned_deg"] - degrees) < 1.0, obj
    assert abs((obj["th_deg"] - heading + 180) % 360 - 180) < 1.0, obj


def test_a_turn_that_times_out_says_how_far_it_turned():
    r = run("drive", "--port", "sim://", "--enable", "--turn", "300", "--timeout", "1", "--json", "-q")
    assert r.returncode == 8, r.stderr
    obj = result(r)
    assert obj["stopped_by"] == "timeout" and 0 < obj["turned_deg"] < 300, obj
    # The limit, then what the stop took after it: "timed out after 2.0 s" read as a 2 s limit.
    said = re.search(r"it timed out at 1 s and stopped after (\d+)° and [\d.]+ s \(goal: turn 300°\)", r.stderr)
    assert said and abs(int(said.group(1)) - obj["turned_deg"]) <= 1, r.stderr
