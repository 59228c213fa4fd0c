"""`arosctl plot`: a driven square, plotted to SVG and PNG, read back and measured against the
odometry; the missing extra; and that no other command imports matplotlib."""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys
import xml.etree.ElementTree as ET

import pytest

from conftest import arosctl_exe

SIDE_MM = 1000
SQUARE = "".join(f"drive --enable --distance {SIDE_MM} --json\ndrive --turn 90 --json\n" for _ in range(4))
SVG_NS = {"svg": "http://www.w3.org/2000/svg", "xlink": "http://www.w3.org/1999/xlink"}
NUMBER = re.compile(r"-?\d+(?:\.\d+)?(?:e-?\d+)?")


def arosctl(*args: str, stdin: str | None = None, env: dict | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([*arosctl_exe(), *args], input=stdin, capture_output=True, text=True, timeout=120,
                          env=env)


@pytest.fixture(scope="module")
def square(tmp_path_factory):
    """A capture of the simulated robot driving a 1 m square, and the poses `drive` reported."""
    d = tmp_path_factory.mktemp("square")
    cap = d / "square.aroslog"
    r = arosctl("run", "--port", "sim://?speed=4", "--capture", str(cap), "-", stdin=SQUARE)
    assert r.returncode == 0, r.stderr
    poses = [json.loads(line) for line in r.stdout.splitlines() if line.startswith("{")]
    assert len(poses) == 8
    return cap, poses


def corners(poses) -> tuple[float, float, float, float]:
    xs = [0.0] + [p["x_mm"] / 1000 for p in poses]
    ys = [0.0] + [p["y_mm"] / 1000 for p in poses]
    return min(xs), min(ys), max(xs), max(ys)


def svg_axis_map(root, axis: str):
    """Pixel → metres along one axis, from the tick marks and their labels."""
    pairs = []
    for tick in root.iter("{http://www.w3.org/2000/svg}g"):
        if not re.fullmatch(f"{axis}tick_\\d+", tick.get("id", "")):
            continue
        use = tick.find(".//svg:use", SVG_NS)
        text = "".join(tick.find(".//svg:text", SVG_NS).itertext()).replace("\u2212", "-")
        pairs.append((float(use.get(axis)), float(text)))
    assert len(pairs) >= 3, f"not enough {axis} ticks"
    (p0, v0), (p1, v1) = pairs[0], pairs[-1]
    return lambda p: v0 + (p - p0) * (v1 - v0) / (p1 - p0)


def svg_points(root, gid: str) -> list[tuple[float, float]]:
    group = next(g for g in root.iter("{http://www.w3.org/2000/svg}g") if g.get("id") == gid)
    d = group.find(".//svg:path", SVG_NS).get("d")
    values = [float(v) for v in NUMBER.findall(d)]
    return list(zip(values[::2], values[1::2], strict=True))


def svg_marker(root, gid: str) -> tuple[float, float]:
    group = next(g for g in root.iter("{http://www.w3.org/2000/svg}g") if g.get("id") == gid)
    use = group.find(".//svg:use", SVG_NS)
    return float(use.get("x")), float(use.get("y"))


def test_a_square_plots_to_svg_with_the_path_where_the_odometry_says(square, tmp_path):
    cap, poses = square
    out = tmp_path / "square.svg"
    r = arosctl("plot", str(cap), "-o", str(out), "--title", "A square, 1 m")
    assert r.returncode == 0, r.stderr
    assert r.stdout == "" and "wrote" in r.stderr
    root = ET.parse(out).getroot()
    to_x, to_y = svg_axis_map(root, "x"), svg_axis_map(root, "y")
    pts = [(to_x(px), to_y(py)) for px, py in svg_points(root, "trajectory")]
    assert len(pts) >= 5  # matplotlib drops collinear vertices
    x0, y0, x1, y1 = corners(poses)
    assert min(p[0] for p in pts) == pytest.approx(x0, abs=0.03)
    assert max(p[0] for p in pts) == pytest.approx(x1, abs=0.03)
    assert min(p[1] for p in pts) == pytest.approx(y0, abs=0.03)
    assert max(p[1] for p in pts) == pytest.approx(y1, abs=0.03)
    assert x1 - x0 == pytest.approx(1.0, abs=0.05) and y1 - y0 == pytest.approx(1.0, abs=0.05)
    text = out.read_text()
    for label in ("A square, 1 m", "x (m)", "y (m)", "path (odometry)", "start", "end", "sonar returns",
                  "heading (every metre)"):
        assert f">{label}<" in text, label
    end = svg_marker(root, "end")
    assert (to_x(end[0]), to_y(end[1])) == (pytest.approx(poses[-1]["x_mm"] / 1000, abs=0.03),
                                            pytest.approx(poses[-1]["y_mm"] / 1000, abs=0.03))
    heading = next(g for g in root.iter("{http://www.w3.org/2000/svg}g") if g.get("id") == "heading")
    assert 3 <= len(list(heading.iter("{http://www.w3.org/2000/svg}path"))) <= 6  # 4 m of path, a tick a metre


def test_equal_aspect_a_metre_is_a_metre_both_ways(square, tmp_path):
    cap, _ = square
    out = tmp_path / "square.svg"
    assert arosctl("plot", str(cap), "-o", str(out), "-q").returncode == 0
    root = ET.parse(out).getroot()
    x_scale = svg_axis_map(root, "x")
    y_scale = svg_axis_map(root, "y")
    assert abs(x_scale(100) - x_scale(0)) == pytest.approx(abs(y_scale(100) - y_scale(0)), rel=0.01)


def test_the_png_decodes_and_the_path_covers_the_same_pixels(square, tmp_path):
    import matplotlib.image

    cap, _ = square
    svg, png = tmp_path / "s.svg", tmp_path / "s.png"
    assert arosctl("plot", str(cap), "-o", str(svg), "-q").returncode == 0
    assert arosctl("plot", str(cap), "-o", str(png), "-q").returncode == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    img = matplotlib.image.imread(str(png))
    width = img.shape[1]
    root = ET.parse(svg).getroot()
    svg_w = float(root.get("width").rstrip("pt"))
    scale = width / svg_w  # SVG is in points; the PNG has the same figure at its dpi
    from arosctl.plotting import PATH_COLOUR

    want = [int(PATH_COLOUR[i:i + 2], 16) / 255 for i in (1, 3, 5)]
    area = svg_points(root, "plot-area")  # the axes' rectangle, so the legend's sample line is left out
    ax0, ax1 = min(p[0] for p in area) * scale, max(p[0] for p in area) * scale
    ay0, ay1 = min(p[1] for p in area) * scale, max(p[1] for p in area) * scale
    hits = [(x, y) for y in range(int(ay0), int(ay1)) for x in range(int(ax0), int(ax1))
            if all(abs(float(img[y, x, k]) - want[k]) < 0.02 for k in range(3))]
    assert len(hits) > 200
    path = [(px * scale, py * scale) for px, py in svg_points(root, "trajectory")]
    for got, expected in ((min(h[0] for h in hits), min(p[0] for p in path)),
                          (max(h[0] for h in hits), max(p[0] for p in path)),
                          (min(h[1] for h in hits), min(p[1] for p in path)),
                          (max(h[1] for h in hits), max(p[1] for p in path))):
        assert got == pytest.approx(expected, abs=4), (got, expected)


def test_a_time_window_a_map_and_no_sonar(square, tmp_path):
    cap, _ = square
    room = tmp_path / "room.map"
    room.write_text("2D-Map\nCairn: RobotHome 2000 3000 90 \"\" ICON \"Home\"\nLINES\n0 0 5000 0\n5000 0 5000 5000\n")
    out = tmp_path / "part.svg"
    stamps = [float(line[1:line.index(")")]) for line in cap.read_text().splitlines() if line.startswith("(")]
    half = (stamps[-1] - stamps[0]) / 2
    # The capture's SIMSTATs would place it where the simulator had it (its own room's 0, 0): --start,
    # the odometry origin's pose on this map, is what is asked for here.
    r = arosctl("plot", str(cap), "-o", str(out), "--from", "0", "--to", f"{half:.3f}", "--no-sonar", "--map", str(room),
                "--start", "2000,3000,90")
    assert r.returncode == 0, r.stderr
    whole = arosctl("plot", str(cap), "-o", str(tmp_path / "all.svg"))
    length = lambda text: float(re.search(r"([0-9.]+) m of path", text)[1])  # noqa: E731
    assert 0 < length(r.stderr) < length(whole.stderr)
    text = out.read_text()
    assert ">sonar returns<" not in text and ">map walls<" in text
    root = ET.parse(out).getroot()
    to_x, to_y = svg_axis_map(root, "x"), svg_axis_map(root, "y")
    x, y = to_x(svg_marker(root, "start")[0]), to_y(svg_marker(root, "start")[1])
    # The odometry origin at 2 m, 3 m, facing +y is where the capture starts; forward is now +y.
    assert (x, y) == (pytest.approx(2.0, abs=0.05), pytest.approx(3.0, abs=0.05))
    pts = [(to_x(px), to_y(py)) for px, py in svg_points(root, "trajectory")]
    away = next(p for p in pts if math.hypot(p[0] - 2.0, p[1] - 3.0) > 0.5)
    assert away[0] == pytest.approx(2.0, abs=0.05) and away[1] > 3.5  # the first metre goes +y


def test_bad_requests_exit_2_or_7(square, tmp_path):
    cap, _ = square
    r = arosctl("plot", str(cap), "-o", str(tmp_path / "x.jpeg"))
    assert r.returncode == 2 and ".svg, .png" in r.stderr
    r = arosctl("plot", str(cap), "-o", str(tmp_path / "x.svg"), "--from", "5", "--to", "2")
    assert r.returncode == 2
    r = arosctl("plot", str(tmp_path / "missing.aroslog"), "-o", str(tmp_path / "x.svg"))
    assert r.returncode == 7 and "Traceback" not in r.stderr
    empty = tmp_path / "empty.aroslog"
    empty.write_text("# nothing\n")
    r = arosctl("plot", str(empty), "-o", str(tmp_path / "x.svg"))
    assert r.returncode == 7 and "no SIPs" in r.stderr


def test_without_matplotlib_plot_says_how_to_install_and_exits_2(square, tmp_path):
    cap, _ = square
    out = tmp_path / "x.png"
    code = "import sys\nsys.modules['matplotlib'] = None  # as if not installed\nfrom arosctl.cli.entry import run\nrun()"
    r = subprocess.run([sys.executable, "-c", code, "plot", str(cap), "-o", str(out)], capture_output=True, text=True,
                       timeout=60)
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "pip install 'arosctl[plot]'" in lines[0], r.stderr
    assert not out.exists()


def test_no_other_command_imports_matplotlib():
    code = ("import sys\nfrom arosctl.cli.main import main\n"
            "for args in (['--help'], ['status', '--help'], ['plot', '--help'], ['decode', 'FA FB 03 00 00 00'],"
            " ['send', '--dry-run', 'VEL', '100']):\n"
            "    main(args)\n"
            "print('matplotlib' in sys.modules, 'numpy' in sys.modules)\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip().splitlines()[-1] == "False False"


def square_laps(laps: int, side_mm: int = 2000, step_mm: int = 10):
    """Capture events of a robot driving a square `laps` times, one SIP per `step_mm`, one sonar
    return a SIP; the corners, where each turn is made, are (0, 0), (side, 0), (side, side), (0, side)."""
    from arosctl.io.records import CaptureEvent
    from arosctl.protocol.packet import Packet
    from arosctl.protocol.sip import SipRaw, encode_sip

    t = 0.0
    edges = [((0, 0), (1, 0), 0), ((side_mm, 0), (0, 1), 1024), ((side_mm, side_mm), (-1, 0), 2048),
             ((0, side_mm), (0, -1), -1024)]  # heading in the p3dx's units, 4096 a turn
    for _ in range(laps):
        for (x0, y0), (ux, uy), th in edges:
            for k in range(side_mm // step_mm):
                raw = SipRaw(0x33, x0 + ux * k * step_mm, y0 + uy * k * step_mm, th, 100, 100, 130, 0, 0, 0, 0, 1,
                             ((0, 400),))
                t += 0.1
                yield CaptureEvent(t, "rx", Packet(encode_sip(raw)))
    yield CaptureEvent(t + 0.1, "rx", Packet(encode_sip(SipRaw(0x32, 0, 0, 0, 0, 0, 130, 0, 0, 0, 0, 0, ()))))


def test_a_long_capture_is_thinned_to_its_turns_while_it_is_read():
    import tracemalloc

    from arosctl.trajectory import read_track

    laps = 50  # 40,000 SIPs
    tracemalloc.start()
    track = read_track(square_laps(laps), model="p3dx-sh")
    _size, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert track.sips == laps * 800 + 1 and track.echoes == laps * 800
    # Start, end, and each corner of every lap, both sides of its turn: a straight side is its two ends.
    assert len(track.x) <= 8 * laps + 2
    corners = {(0, 0), (2000, 0), (2000, 2000), (0, 2000)}
    kept = {(round(x), round(y)) for x, y in zip(track.x, track.y, strict=True)}
    assert kept <= corners | {(1990, 0), (2000, 1990), (10, 2000), (0, 10)} and corners <= kept
    assert (track.x[0], track.y[0]) == (0, 0) and (track.x[-1], track.y[-1]) == (0, 0)
    assert track.length_mm == pytest.approx(laps * 8000, rel=0.01)
    assert len(track.sonar) < 2000  # the same wall seen lap after lap: one return per 2 cm square
    assert peak < 3_000_000  # what is kept, not the capture: 40,000 SIPs and their returns held take 9 MB
