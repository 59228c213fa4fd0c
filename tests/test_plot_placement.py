"""`plot` places a capture on its map right: by the true pose when the capture has SIMSTATs, else
with --start as the pose of the odometry origin, so a capture that begins mid-session lands where
the robot had driven to; both paths drawn when they differ; the simulator's map taken from it."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import pytest
from test_plot import arosctl, svg_axis_map, svg_marker, svg_points

pytest.importorskip("matplotlib")

ROOM = "2D-Map\nCairn: RobotHome 4000 4000 0 \"\" ICON \"Home\"\nLINES\n-5000 -5000 9000 -5000\n9000 -5000 9000 9000\n"
# Drive 1 m, turn left, then 0.5 m: the capture is cut after the first metre (mid-session).
SCRIPT = "drive --enable --distance 1000\ndrive --turn 90\ndrive --distance 500\n"
DHEAD = 13


def _type_of(line: str) -> int | None:
    """The packet type (rx) or command (tx) byte of a capture line holding one packet."""
    hexes = line.split()[-1]
    return int(hexes[6:8], 16) if len(hexes) >= 8 else None


@pytest.fixture(scope="module")
def drive(tmp_path_factory):
    """A capture of a sim:// robot started at (1000, -2000) facing 0°, cut where the turn begins."""
    d = tmp_path_factory.mktemp("mid")
    whole = d / "whole.aroslog"
    r = arosctl("run", "--port", "sim://?speed=4&start=1000,-2000,0", "--capture", str(whole), "-", stdin=SCRIPT)
    assert r.returncode == 0, r.stderr
    lines = whole.read_text().splitlines()
    cut = next(i for i, ln in enumerate(lines) if " tx " in ln and _type_of(ln) == DHEAD)
    mid = d / "mid.aroslog"
    mid.write_text("\n".join([ln for ln in lines if ln.startswith("#")] + lines[cut:]) + "\n")
    bare = d / "bare.aroslog"  # the same without SIMSTATs, as from a real robot
    bare.write_text("\n".join(ln for ln in mid.read_text().splitlines()
                              if not (" rx " in ln and _type_of(ln) == 0x62)) + "\n")
    room = d / "room.map"
    room.write_text(ROOM)
    return mid, bare, room


def _start_and_end(svg) -> tuple[tuple[float, float], tuple[float, float]]:
    root = ET.parse(svg).getroot()
    to_x, to_y = svg_axis_map(root, "x"), svg_axis_map(root, "y")
    sx, sy = svg_marker(root, "start")
    ex, ey = svg_marker(root, "end")
    return (to_x(sx), to_y(sy)), (to_x(ex), to_y(ey))


def test_without_simstats_start_is_the_odometry_origin_so_a_mid_session_capture_lands_where_driven(drive, tmp_path):
    _mid, bare, room = drive
    out = tmp_path / "bare.svg"
    r = arosctl("plot", str(bare), "-o", str(out), "--map", str(room), "--start", "2000,3000,90", "--no-sonar")
    assert r.returncode == 0, r.stderr
    (sx, sy), (ex, ey) = _start_and_end(out)
    # Odometry (1000, 0) at the cut, from an origin at (2000, 3000) facing +y: the map's (2000, 4000).
    assert (sx, sy) == (pytest.approx(2.0, abs=0.05), pytest.approx(4.0, abs=0.05))
    # Then a left turn and 0.5 m: odometry (1000, 500), the map's (1500, 4000).
    assert (ex, ey) == (pytest.approx(1.5, abs=0.05), pytest.approx(4.0, abs=0.05))
    assert ">true<" not in out.read_text()


def test_with_simstats_the_true_pose_places_it_and_no_start_is_needed(drive, tmp_path):
    mid, _bare, room = drive
    out = tmp_path / "mid.svg"
    r = arosctl("plot", str(mid), "-o", str(out), "--map", str(room), "--no-sonar")  # RobotHome 4000,4000: not used
    assert r.returncode == 0, r.stderr
    (sx, sy), (ex, ey) = _start_and_end(out)
    assert (sx, sy) == (pytest.approx(2.0, abs=0.05), pytest.approx(-2.0, abs=0.05))  # true: 1 m from (1000, -2000)
    assert (ex, ey) == (pytest.approx(2.0, abs=0.05), pytest.approx(-1.5, abs=0.05))
    assert ">path (odometry)<" in out.read_text()  # one path: the true one is the same


def test_with_odometry_error_both_paths_are_drawn_with_a_legend(tmp_path):
    cap = tmp_path / "drift.aroslog"
    r = arosctl("run", "--port", "sim://?speed=4&odometry_error=0.015,0.05,0.04", "--capture", str(cap), "-",
                stdin="drive --enable --distance 1500\ndrive --turn 90\ndrive --distance 1500\n")
    assert r.returncode == 0, r.stderr
    out = tmp_path / "drift.svg"
    assert arosctl("plot", str(cap), "-o", str(out), "-q").returncode == 0
    text = out.read_text()
    assert ">odometry<" in text and ">true<" in text
    root = ET.parse(out).getroot()
    to_x, to_y = svg_axis_map(root, "x"), svg_axis_map(root, "y")
    odometry, true = ([(to_x(px), to_y(py)) for px, py in svg_points(root, gid)] for gid in ("trajectory", "true-path"))
    assert odometry[0] == pytest.approx(true[0], abs=0.01)  # both from the same start (m)
    assert math.dist(odometry[-1], true[-1]) > 0.05  # and apart at the end


def test_the_simulators_map_comes_from_the_capture(drive, tmp_path):
    _mid, _bare, room = drive
    cap = tmp_path / "onmap.aroslog"
    r = arosctl("run", "--port", f"sim://?speed=4&map={room}", "--capture", str(cap), "-",
                stdin="drive --enable --distance 300\n")
    assert r.returncode == 0, r.stderr
    out = tmp_path / "onmap.svg"
    r = arosctl("plot", str(cap), "-o", str(out))
    assert r.returncode == 0, r.stderr
    assert f"the simulator's map {room}" in r.stderr
    assert ">map walls<" in out.read_text()
    (sx, sy), _end = _start_and_end(out)
    assert (sx, sy) == (pytest.approx(4.0, abs=0.05), pytest.approx(4.0, abs=0.05))  # its RobotHome, truly
