"""The scripts in examples/ run against the simulator and do what they say; mypy --strict accepts them."""

from __future__ import annotations

import csv
import io
import re
import subprocess
import sys

import pytest
from test_motion import WALL_MAP

from conftest import ROOT

EXAMPLES = ROOT / "examples"


def example(name: str, *args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, str(EXAMPLES / name), *args], capture_output=True, text=True, timeout=120)


def test_square_prints_the_pose_error():
    r = example("square.py", "sim://?speed=4", "500")
    assert r.returncode == 0, r.stderr
    m = re.fullmatch(r"pose error after a 500 mm square: (\S+) mm, (\S+)°\n", r.stdout)
    assert m, r.stdout
    assert float(m.group(1)) < 50 and abs(float(m.group(2))) < 5  # the simulator's odometry is exact


def test_the_wall_follower_keeps_its_distance(tmp_path):
    (tmp_path / "box.map").write_text(WALL_MAP)
    # 600 mm from the bottom wall, driving along it with the wall on the right
    r = example("wall_follower.py", f"sim://?map={tmp_path / 'box.map'}&start=2000,600,0&speed=2", "6")
    assert r.returncode == 0, r.stderr
    m = re.fullmatch(r"followed the wall for 6 s: (\d+) mm driven, wall (\d+)–(\d+) mm away on the right\n", r.stdout)
    assert m, r.stdout
    driven, nearest, farthest = map(int, m.groups())
    assert driven > 1000 and 300 < nearest <= farthest < 800


def test_sips_to_csv_writes_one_row_per_sip(tmp_path):
    out = tmp_path / "sips.csv"
    r = example("sips_to_csv.py", "sim://", "1.5", str(out))
    assert r.returncode == 0, r.stderr
    rows = list(csv.DictReader(io.StringIO(out.read_text())))
    assert len(rows) >= 10 and f"{len(rows)} SIPs logged" in r.stderr
    xs = [float(row["x_mm"]) for row in rows]
    assert xs[-1] > xs[0] and all(row["stalled"] == "0" for row in rows)


def test_mypy_strict_accepts_the_examples():
    r = subprocess.run([sys.executable, "-m", "mypy", "--strict", "--no-incremental", str(EXAMPLES)],
                       capture_output=True, text=True, timeout=300, cwd=ROOT.parent)
    assert r.returncode == 0, r.stdout + r.stderr


def test_true_pose_shows_the_odometry_drift_only_with_an_error():
    r = example("true_pose.py", "sim://?speed=2&odometry_error=0.04,0.01,0.05")
    assert r.returncode == 0, r.stderr
    m = re.fullmatch(r"odometry is (\d+) mm from the true pose; the robot is truly (\d+) mm from its start\n", r.stdout)
    assert m, r.stdout
    assert int(m.group(1)) > 50 and int(m.group(1)) == pytest.approx(int(m.group(2)), abs=60)
    exact = example("true_pose.py", "sim://?speed=2")
    m = re.fullmatch(r"odometry is (\d+) mm from the true pose; the robot is truly (\d+) mm from its start\n",
                     exact.stdout)
    assert m and int(m.group(1)) < 20 and int(m.group(2)) < 60, exact.stdout + exact.stderr
