"""Where a simulated robot starts: the map's RobotHome, else its Dock, else the origin; outside;
random (seeded); and the names robots of one simulator report."""

from __future__ import annotations

import signal
import subprocess

import pytest

from arosctl.errors import BadArgument
from arosctl.sim.factory import SimSpec, make_robot, parse_start
from arosctl.sim.world import parse_map
from conftest import MAPS, arosctl_exe

WALLS = """LINES
-4000 -3000 6000 -3000
6000 -3000 6000 5000
6000 5000 -4000 5000
-4000 5000 -4000 -3000
0 1000 2000 1000
DATA
3000 3000
"""
HOME_AND_DOCK = """2D-Map
Cairn: Goal 100 100 0 "" ICON "elsewhere"
Cairn: Dock -2822 -2937 -91.9 "" ICON "Dock"
Cairn: RobotHome 1500 -500 45 "" ICON "Home"
Cairn: RobotHome 9 9 9 "" ICON "second home"
""" + WALLS
DOCK_ONLY = """2D-Map
Cairn: Dock -2822 -2937 -91.9 "" ICON "Dock"
Cairn: Dock 1 1 1 "" ICON "second dock"
""" + WALLS
NEITHER = "2D-Map\nCairn: Goal 100 100 0 \"\" ICON \"g\"\n" + WALLS


def robot_on(text: str, start: str | None = None, seed: int | None = None, index: int = 0, world=None):
    world = world or parse_map(text.splitlines(), "test.map")
    spec = SimSpec(start=parse_start(start), seed=seed, robots=index + 1)
    return make_robot(spec, now=0.0, world=world, index=index), world


def test_a_robothome_comes_first():
    fw, _ = robot_on(HOME_AND_DOCK)
    assert fw.pose == pytest.approx((1500, -500, 45))


def test_without_robothome_the_first_dock_heading_in_degrees():
    fw, _ = robot_on(DOCK_ONLY)
    assert fw.pose == pytest.approx((-2822, -2937, -91.9))  # degrees as written, not read as radians


def test_with_neither_the_origin():
    fw, _ = robot_on(NEITHER)
    assert fw.pose == pytest.approx((0, 0, 0))


def test_an_explicit_pose_wins_over_the_map():
    fw, _ = robot_on(HOME_AND_DOCK, "10,20,30")
    assert fw.pose == pytest.approx((10, 20, 30))


def test_outside_is_two_metres_beyond_the_left_edge_at_the_top():
    fw, world = robot_on(HOME_AND_DOCK, "outside")
    x0, _y0, _x1, y1 = world.bounds
    assert (x0, y1) == (-4000, 5000)
    assert fw.pose == pytest.approx((-6000, 5000, 0))
    assert not world.collides(fw.pose[0], fw.pose[1], fw.radius)


def test_random_is_free_inside_the_map_and_follows_the_seed():
    poses = []
    for seed in (1, 1, 2):
        fw, world = robot_on(NEITHER, "random", seed=seed)
        x, y, _th = fw.pose
        x0, y0, x1, y1 = world.bounds
        assert x0 < x < x1 and y0 < y < y1 and not world.collides(x, y, fw.radius)
        poses.append(fw.pose)
    assert poses[0] == poses[1] != poses[2]


def test_random_robots_of_one_simulator_do_not_overlap():
    world = parse_map(NEITHER.splitlines(), "test.map")
    robots = [robot_on(NEITHER, "random", seed=5, index=k, world=world)[0] for k in range(6)]
    for i, a in enumerate(robots):
        for b in robots[i + 1:]:
            assert ((a.pose[0] - b.pose[0]) ** 2 + (a.pose[1] - b.pose[1]) ** 2) ** 0.5 >= a.radius + b.radius


@pytest.mark.parametrize("text", ["1,2", "1,2,3,4", "north", "1,x,3", "nan,0,0"])
def test_anything_else_is_refused(text):
    with pytest.raises(BadArgument) as err:
        parse_start(text)
    assert "X,Y,TH" in (err.value.hint or "") and "outside" in (err.value.hint or "")


def test_sim_start_with_two_numbers_is_a_usage_error():
    r = subprocess.run([*arosctl_exe(), "sim", "--start", "1,2", "--listen", "127.0.0.1:0"], capture_output=True,
                       text=True, timeout=30)
    assert r.returncode == 2 and "bad start pose '1,2'" in r.stderr and "Traceback" not in r.stderr


def test_sim_url_takes_the_start_modes():
    from arosctl.sim.protocol_sim import _build

    fw, _speed = _build("sim://?start=outside")
    assert fw.pose == pytest.approx((-7000, 5000, 0))  # the built-in room spans ±5 m
    fw, _speed = _build("sim://p3at-sh?start=random&seed=4")
    again, _speed = _build("sim://p3at-sh?start=random&seed=4")
    assert fw.pose == again.pose and fw.pose != (0.0, 0.0, 0.0)


def test_robots_of_one_simulator_have_distinct_names():
    world = parse_map(NEITHER.splitlines(), "test.map")
    names = [make_robot(SimSpec(robots=3), 0.0, world, k).options.name for k in range(3)]
    assert names == ["arosctl-sim-1", "arosctl-sim-2", "arosctl-sim-3"]
    named = [make_robot(SimSpec(robots=2, name="bot{n}x"), 0.0, world, k).options.name for k in range(2)]
    assert named == ["bot1x", "bot2x"]
    assert make_robot(SimSpec(), 0.0, world).options.name == "arosctl-sim"


@pytest.mark.skipif(not MAPS.is_dir(), reason="../shared/maps is not beside this checkout (third-party maps "
                    "are not committed)")
def test_amroffice_starts_at_its_dock():
    from arosctl.sim.world import load_map

    world = load_map(MAPS / "AMROffice.map")
    fw = make_robot(SimSpec(), 0.0, world)
    assert fw.pose == pytest.approx((-2822, -2937, -91.9))


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM, signal.SIGHUP], ids=lambda s: s.name)
def test_a_signal_is_the_simulators_normal_end_exit_0_as_its_help_says(sig):
    proc = subprocess.Popen([*arosctl_exe(), "sim", "--listen", "127.0.0.1:0"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().startswith("tcp://127.0.0.1:")  # serving
        proc.send_signal(sig)
        _out, err = proc.communicate(timeout=15)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err
    assert "Traceback" not in err
    help_text = subprocess.run([*arosctl_exe(), "sim", "--help"], capture_output=True, text=True, timeout=30).stdout
    assert "normal end: it exits 0" in " ".join(help_text.split())


# ---- the start, said: where and why, and a start in an obstacle warned about -----------------------


@pytest.mark.parametrize("text,start,why", [
    (HOME_AND_DOCK, None, "starts at 1500,-500,45 (the map's RobotHome)"),
    (DOCK_ONLY, None, "starts at -2822,-2937,-91.9 (the map's Dock)"),
    (NEITHER, None, "starts at 0,0,0 (the origin: the map has no RobotHome or Dock)"),
    (HOME_AND_DOCK, "10,20,30", "starts at 10,20,30 (--start)"),
    (HOME_AND_DOCK, "outside", "(--start outside: 2 m beyond the map's left edge, level with its top)"),
    (HOME_AND_DOCK, "random", "(--start random: a free place drawn at random, from --seed 4)"),
], ids=["robothome", "dock", "origin", "given", "outside", "random"])
def test_the_simulator_says_where_each_robot_starts_and_why(text, start, why):
    from arosctl.sim.factory import start_lines

    fw, _ = robot_on(text, start, seed=4)
    lines = start_lines(fw, "robot 1", fw.start_reason)
    assert lines[0].startswith("sim: robot 1 starts at ") and why in lines[0], lines


def test_sim_logs_each_robots_start_and_warns_of_one_in_an_obstacle(tmp_path):
    walls = tmp_path / "w.map"
    walls.write_text(HOME_AND_DOCK)
    proc = subprocess.Popen([*arosctl_exe(), "sim", "--map", str(walls), "--listen", "127.0.0.1:0", "--start",
                             "1000,1100,0", "--robots", "2"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        said = []
        while not any("robot 2 (arosctl-sim-2) starts at" in line for line in said) and len(said) < 20:
            said.append(proc.stderr.readline())  # until the second robot's start is said
        proc.send_signal(signal.SIGTERM)
        _out, rest = proc.communicate(timeout=15)
    finally:
        if proc.poll() is None:
            proc.kill()
    err = "".join(said) + rest
    assert "sim: robot 1 (arosctl-sim-1) starts at 1000,1100,0 (--start)" in err
    # The wall 0,1000 → 2000,1000 is 100 mm away: nearer than a p3dx-sh's radius.
    assert "sim: warning: robot 1 (arosctl-sim-1) starts inside an obstacle, or nearer one than its radius" in err
    assert "sim: robot 2 (arosctl-sim-2) starts at 1000,2100,0 (--start, 1 m to the left of the first robot)" in err
    assert "robot 2 (arosctl-sim-2) starts inside" not in err


def test_sim_url_says_the_start_under_v_and_always_warns_of_an_obstacle(tmp_path):
    walls = tmp_path / "w.map"
    walls.write_text(HOME_AND_DOCK)
    free = subprocess.run([*arosctl_exe(), "status", "--port", f"sim://?map={walls}"], capture_output=True, text=True,
                          timeout=60)
    assert free.returncode == 0 and "starts at" not in free.stderr  # said only under -v
    said = subprocess.run([*arosctl_exe(), "status", "-v", "--port", f"sim://?map={walls}"], capture_output=True,
                          text=True, timeout=60)
    assert "arosctl: sim: the robot starts at 1500,-500,45 (the map's RobotHome)" in said.stderr
    stuck = subprocess.run([*arosctl_exe(), "status", "--port", f"sim://?map={walls}&start=1000,950,0"],
                           capture_output=True, text=True, timeout=60)
    assert stuck.returncode == 0
    assert "arosctl: sim: warning: the robot starts inside an obstacle, or nearer one than its radius" in stuck.stderr


def test_the_start_line_names_an_obstacle_straight_ahead():
    from arosctl.sim.factory import start_lines

    fw, _ = robot_on(HOME_AND_DOCK, "1000,0,90")  # the wall 0,1000 → 2000,1000 is 1 m ahead
    (line,) = start_lines(fw, "robot 1", fw.start_reason)
    assert line.endswith("(--start), facing an obstacle 1.0 m ahead")
    fw, _ = robot_on(HOME_AND_DOCK, "1000,0,-90")  # the wall at y = -3000 is 3 m behind that: not said
    assert start_lines(fw, "robot 1", fw.start_reason)[0].endswith("(--start)")


def test_the_shell_says_a_sim_urls_start_under_v():
    r = subprocess.run([*arosctl_exe(), "shell", "-v", "--port", "sim://p3dx?start=100,200,0"], input="status\n",
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    assert "arosctl: sim: the robot starts at 100,200,0 (--start)" in r.stderr
