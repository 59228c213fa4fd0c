"""Maps users make by mistake, or that come from very large buildings, fed to every command that
reads a map: `arosctl sim --map`, `sim://?map=`, `shell --map` and `plot --map`. Each either
serves (reads) the map, or refuses it with exit 7, one line naming the file and the line."""

from __future__ import annotations

import itertools
import subprocess
from pathlib import Path

import pytest

from conftest import arosctl_exe, data_dir

ROOM = "2D-Map\nLineMinPos: 0 0\nLineMaxPos: 10000 10000\nNumLines: 4\n" \
       "Cairn: RobotHome 5000 5000 0 \"\" ICON \"\"\nLINES\n" \
       "0 0 10000 0\n10000 0 10000 10000\n10000 10000 0 10000\n0 10000 0 0\n"
LONG_GARBAGE = "x" * 200_000

# (row, the file's text, the exit code, the line the message names, or None when it is served)
ROWS = [
    ("nan-and-inf", ROOM + "nan nan inf inf\n", 7, 11),
    ("inf-in-data", ROOM + "DATA\n100 inf\n", 7, 12),
    ("negative-resolution", ROOM.replace("NumLines: 4\n", "NumLines: 4\nResolution: -100\n"), 7, 5),
    ("entries-with-no-lines-header", "2D-Map\nNumLines: 2\n0 0 1000 0\n1000 0 1000 1000\n", 7, 3),
    ("ends-inside-its-header", "2D-Map\nMinPos: 0 0\nNumLines: 4\nMaxPos: 10000", 7, 4),
    ("robot-home-not-finite", ROOM.replace("RobotHome 5000 5000 0", "RobotHome nan 5000 0"), 7, 5),
    ("a-200-kB-line", ROOM + LONG_GARBAGE + "\n", 7, 11),
    ("a-typo-of-half-a-million-km", ROOM.replace("10000 0 10000 10000", "10000 0 522000000 10000"), 0, None),
    ("walls-of-4000-km", ROOM + "-2000000000 -2000000000 2000000000 2000000000\n"
     "2000000000 -2000000000 -2000000000 2000000000\n", 0, None),
    ("coordinates-of-1e20", ROOM + "1e20 1e20 -1e20 5\n" + "DATA\n1e20 -1e20\n", 0, None),
]
FRONT_ENDS = ["sim", "sim-url", "shell", "plot"]
CAPTURE = data_dir("captures") / "a_simpleConnect_p3dx.aroslog"


def run(front_end: str, map_file: Path, tmp_path: Path) -> tuple[int, str]:
    """The front end on the map: its exit code and stderr (a served `sim` is ended once it says where)."""
    exe = arosctl_exe()
    if front_end == "sim":
        proc = subprocess.Popen([*exe, "sim", "--listen", "127.0.0.1:0", "--map", str(map_file)],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        try:
            assert proc.stdout is not None and proc.stderr is not None
            address = proc.stdout.readline()  # the address once it serves; "" if it refused the map
            if address.startswith("tcp://"):
                proc.terminate()
            _out, err = proc.communicate(timeout=120)
            return proc.returncode, err
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
    if front_end == "sim-url":
        args = ["status", "--port", f"sim://p3dx-sh?map={map_file}"]
    elif front_end == "shell":
        args = ["shell", "--port", "sim://", "--map", str(map_file), "--cmd", "quit"]
    else:
        args = ["plot", str(CAPTURE), "-o", str(tmp_path / "out.svg"), "--map", str(map_file), "-q"]
    r = subprocess.run([*exe, *args], capture_output=True, text=True, timeout=120, stdin=subprocess.DEVNULL)
    return r.returncode, r.stderr


@pytest.mark.parametrize("front_end", FRONT_ENDS)
@pytest.mark.parametrize(("row", "text", "code", "line"), ROWS, ids=[r[0] for r in ROWS])
def test_a_hostile_map_is_served_or_refused_naming_its_line(tmp_path, front_end, row, text, code, line):
    if front_end == "plot":
        pytest.importorskip("matplotlib")
    map_file = tmp_path / f"{row}.map"
    map_file.write_text(text)
    got, err = run(front_end, map_file, tmp_path)
    if front_end == "sim" and code == 0:
        assert got in (0, -15), err  # served until told to stop
    else:
        assert got == code, err
    assert "Traceback" not in err and "internal error" not in err
    if line is not None:
        refusal = [ln for ln in err.splitlines() if "error:" in ln]
        assert len(refusal) == 1, err
        assert f"{map_file}: line {line}:" in refusal[0]
        assert len(refusal[0]) < 500  # a 200 kB line is quoted in part, not whole


def million_line_map(path: Path) -> None:
    """A million short walls (up to 30 cm) strewn over 200 m × 200 m, the robot's home clear."""
    import random

    rng = random.Random(26)
    rows = []
    for _ in range(1_000_000):
        x, y = rng.uniform(-100_000, 100_000), rng.uniform(-100_000, 100_000)
        if abs(x) < 2000 and abs(y) < 2000:
            x += 5000
        rows.append(f"{x:.0f} {y:.0f} {x + rng.uniform(-300, 300):.0f} {y + rng.uniform(-300, 300):.0f}\n")
    path.write_text("2D-Map\nNumLines: 1000000\nCairn: RobotHome 0 0 0 \"\" ICON \"Home\"\nLINES\n" + "".join(rows))


def test_a_million_line_map_serves_laser_scans_without_holding_up_the_sips(tmp_path):
    from arosctl import read_capture
    from arosctl.protocol.server_packets import SimLaserExtended
    from arosctl.protocol.sip import Sip

    map_file, capture = tmp_path / "million.map", tmp_path / "million.aroslog"
    million_line_map(map_file)
    r = subprocess.run([*arosctl_exe(), "status", "--port", f"sim://p3dx-sh?map={map_file}", "--laser", "--watch",
                        "--count", "30", "--capture", str(capture)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    items = [c for c in read_capture(capture) if c.direction == "rx"]
    scans = [c for c in items if isinstance(c.packet, SimLaserExtended)]
    sips = [c.t for c in items if isinstance(c.packet, Sip)]
    first_scan = scans[0].t
    after = [t for t in sips if t >= first_scan]
    assert len(after) >= 25 and len(scans) >= 25
    gaps = [b - a for a, b in itertools.pairwise(after)]
    assert max(gaps) <= 0.3, f"SIPs held up while scans were computed: gaps {sorted(gaps)[-3:]}"


@pytest.mark.parametrize("front_end", ["sim", "sim-url"])
@pytest.mark.parametrize(("row", "walls", "why"), [
    ("too-many-walls-of-a-km", [f"0 {k * 10} 1000000 {k * 10}" for k in range(300)], "longer than 100 m"),
    ("walls-that-overfill-the-index", [f"0 {k * 10} 99000 {k * 10}" for k in range(5000)], "cells"),
], ids=["too-many-walls-of-a-km", "walls-that-overfill-the-index"])
def test_the_simulator_refuses_walls_its_index_cannot_hold_naming_the_line(tmp_path, front_end, row, walls, why):
    """`plot` and the shell draw such a map; the simulator would need too much time or memory."""
    map_file = tmp_path / f"{row}.map"
    map_file.write_text("2D-Map\nLINES\n" + "\n".join(walls) + "\n")
    code, err = run(front_end, map_file, tmp_path)
    assert code == 7, err
    refusal = [ln for ln in err.splitlines() if "error:" in ln]
    assert len(refusal) == 1 and f"{map_file}: line " in refusal[0] and why in refusal[0], err
    line = int(refusal[0].split(f"{map_file}: line ")[1].split(":")[0])
    assert 3 <= line <= len(walls) + 2


@pytest.mark.parametrize("quiet", [False, True], ids=["said", "quiet"])
def test_status_on_a_sim_url_says_that_a_big_maps_index_is_being_built(tmp_path, capsys, monkeypatch, quiet):
    """The simulator writes nothing to stderr itself: its line reaches the CLI's progress lines
    through the runtime. (The second's threshold is made 0 here, so the test needs no big map.)"""
    from arosctl.cli.main import main
    from arosctl.sim import world

    monkeypatch.setattr(world, "PROGRESS_AFTER_S", 0.0)
    map_file = tmp_path / "room.map"
    map_file.write_text(ROOM)
    assert main(["status", "--port", f"sim://p3dx-sh?map={map_file}", "--json", *(["-q"] if quiet else [])]) == 0
    err = capsys.readouterr().err
    if quiet:
        assert "indexing" not in err
    else:
        assert f"sim: {map_file}: indexing 4 lines and 0 points for sonar and laser" in err
        assert f"sim: {map_file}: indexed in" in err


def test_a_wide_map_just_under_the_big_map_size_loads_in_bounded_memory(tmp_path):
    """200,000 short walls strewn over 200 m × 200 m: not over `BIG_MAP`, but so wide that the
    small cells of both grids took 341 MB. Its spread makes it a big map (one grid, cells sized to
    its density), as a million walls are: it loads in a fraction of the bound."""
    import random
    import sys

    from arosctl.sim.world import BIG_MAP

    lines = BIG_MAP
    rng = random.Random(26)
    path = tmp_path / "wide.map"
    with path.open("w") as f:
        f.write(f"2D-Map\nNumLines: {lines}\nCairn: RobotHome 0 0 0 \"\" ICON \"Home\"\nLINES\n")
        for _ in range(lines):
            x, y = rng.uniform(-100_000, 100_000) + 5000, rng.uniform(-100_000, 100_000)
            f.write(f"{x:.0f} {y:.0f} {x + rng.uniform(-300, 300):.0f} {y + rng.uniform(-300, 300):.0f}\n")
    code = ("import resource, sys\nfrom arosctl.sim.factory import load_world\n"
            "world = load_world(sys.argv[1])\n"
            "print(world.cell_mm, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)\n")
    out = subprocess.run([sys.executable, "-c", code, str(path)], capture_output=True, text=True, check=True, timeout=120)
    cell_mm, peak_mb = map(float, out.stdout.split())
    assert cell_mm > 400.0  # the density-sized grid
    assert peak_mb <= 300.0, peak_mb
