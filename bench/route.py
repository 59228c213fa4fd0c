"""`drive --to`'s route planner: milliseconds to plan on the shared maps (a goal across AMROffice.map
from its Dock, and round the triangle of triangle.map), the rasterising of the map included."""

from __future__ import annotations

import time
from pathlib import Path

from arosctl.maps import load_map
from arosctl.route import plan_route
from bench.common import Row, median

MAPS = Path(__file__).resolve().parent.parent.parent / "shared" / "maps"
CLEARANCE_MM = 356.0  # a p3dx's radius and the 100 mm margin
CASES = (("AMROffice.map", (-2822.0, -2937.0), (0.0, 0.0)), ("triangle.map", (5000.0, 4500.0), (5000.0, 7000.0)))


def run(quick: bool = False) -> list[Row]:
    rows = []
    for name, start, goal in CASES:
        path = MAPS / name
        if not path.exists():
            rows.append(Row(f"route planned on {name}", 0.0, "ms", baseline="skipped: ../shared/maps is not here"))
            continue
        walls = load_map(path)
        times = []
        for _ in range(3 if quick else 7):
            t0 = time.perf_counter()
            route = plan_route(walls, start, goal, CLEARANCE_MM)
            times.append((time.perf_counter() - t0) * 1000)
        rows.append(Row(f"route planned on {name} ({len(walls.points):,} points, {len(walls.lines)} lines)",
                        median(times), "ms", "< 1000 ms (drive --to plans before moving)",
                        f"{len(route.waypoints)} waypoints, {route.length_mm / 1000:.2f} m", median(times) < 1000))
    return rows
