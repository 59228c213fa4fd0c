"""Draw a `Track` (and a map under it) as an SVG or PNG figure with matplotlib.

matplotlib is an optional extra (`pip install 'arosctl[plot]'`) and is imported only here, only
when a plot is drawn. The figure is meant for a lab report as it is: axes in metres, equal aspect,
a grid, a legend outside the plot area, start and end marked, a heading tick about every metre.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from arosctl.errors import UsageError
from arosctl.maps import MapFile
from arosctl.trajectory import Track

FORMATS = {".svg": "svg", ".png": "png", ".pdf": "pdf"}
INSTALL = "pip install 'arosctl[plot]'"
PATH_COLOUR = "#1f4fa0"
TRUE_COLOUR = "#c0392b"  # a simulator's true path, when it is not the odometry's
TICK_EVERY_MM = 1000.0
MARGIN_M = 0.5


class MissingExtra(UsageError):
    """The plotting library is not installed."""


def image_format(path: str) -> str:
    fmt = FORMATS.get(Path(path).suffix.lower())
    if fmt is None:
        raise UsageError(f"cannot tell the image format of {path!r}", "name it .svg, .png or .pdf")
    return fmt


def require_matplotlib() -> None:
    import importlib.util

    try:
        found = importlib.util.find_spec("matplotlib") is not None
    except (ImportError, ValueError):
        found = False
    if not found:
        raise MissingExtra(f"plot needs matplotlib, which is not installed: {INSTALL}")


def heading_ticks(track: Track, every_mm: float = TICK_EVERY_MM) -> list[int]:
    """Indices of the poses about every `every_mm` of path, from half that way along."""
    out: list[int] = []
    gone = every_mm / 2  # the first half a metre out: not on the start marker, and mid-edge on a square
    for i in range(len(track.x)):
        if i:
            gone += math.hypot(track.x[i] - track.x[i - 1], track.y[i] - track.y[i - 1])
        if gone >= every_mm:
            out.append(i)
            gone = 0.0
    return out


def draw(track: Track, out: str, *, walls: MapFile | None = None, title: str | None = None,
         sonar: bool = True, dpi: int = 110) -> None:
    fmt = image_format(out)
    require_matplotlib()
    try:
        import matplotlib
    except ImportError:
        raise MissingExtra(f"plot needs matplotlib, which could not be imported: {INSTALL}") from None
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.collections import LineCollection
    from matplotlib.figure import Figure

    with matplotlib.rc_context({"svg.fonttype": "none", "svg.hashsalt": "arosctl", "font.size": 9}):
        fig = Figure(figsize=(7.5, 5.5), layout="constrained")
        FigureCanvasAgg(fig)
        ax: Any = fig.add_subplot()
        ax.patch.set_gid("plot-area")
        xs = [v / 1000 for v in track.x]
        ys = [v / 1000 for v in track.y]
        if walls is not None:
            segs = [[(x1 / 1000, y1 / 1000), (x2 / 1000, y2 / 1000)] for x1, y1, x2, y2 in walls.lines]
            if segs:
                ax.add_collection(LineCollection(segs, colors="0.45", linewidths=1.2, label="map walls", zorder=1))
            if walls.points:
                ax.scatter([p[0] / 1000 for p in walls.points], [p[1] / 1000 for p in walls.points], s=0.5,
                           c="0.55", marker=".", linewidths=0, label="map points", zorder=1)
        if sonar and track.sonar:
            ax.scatter([p[1] / 1000 for p in track.sonar], [p[2] / 1000 for p in track.sonar], s=5, c="#e08a00",
                       alpha=0.8, marker=".", linewidths=0, label="sonar returns", zorder=2, gid="sonar")
        both = track.paths_differ
        ax.plot(xs, ys, color=PATH_COLOUR, linewidth=1.6, label="odometry" if both else "path (odometry)", zorder=3,
                gid="trajectory")
        true = track.true if both else None
        if true is not None:
            ax.plot([v / 1000 for v in true.x], [v / 1000 for v in true.y], color=TRUE_COLOUR,
                    linewidth=1.6, linestyle="--", label="true", zorder=3, gid="true-path")
        ticks = heading_ticks(track)
        if ticks:
            length = 0.25
            ax.quiver([xs[i] for i in ticks], [ys[i] for i in ticks],
                      [math.cos(track.th[i]) * length for i in ticks], [math.sin(track.th[i]) * length for i in ticks],
                      angles="xy", scale_units="xy", scale=1, width=0.004, color="#6b2fa0", zorder=4,
                      label="heading (every metre)", gid="heading")
        ax.plot(xs[:1], ys[:1], marker="o", markersize=11, markerfacecolor="none", markeredgewidth=2,
                color="#1a9a3a", linestyle="none", label="start", zorder=5, gid="start")
        ax.plot(xs[-1:], ys[-1:], marker="s", markersize=7, color="#c81e1e", linestyle="none", label="end", zorder=5,
                gid="end")
        if true is not None:
            _limits(ax, xs + [v / 1000 for v in true.x], ys + [v / 1000 for v in true.y], track if sonar else None)
        else:
            _limits(ax, xs, ys, track if sonar else None)
        ax.set_aspect("equal", adjustable="box")
        ax.grid(True, color="0.85", linewidth=0.6)
        ax.set_axisbelow(True)
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_title(title if title is not None else _default_title(track))
        legend = ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0, frameon=False)
        for handle in getattr(legend, "legend_handles", []):
            if hasattr(handle, "set_sizes"):  # the scatters' dots, big enough to see their colour
                handle.set_sizes([25])
        metadata = {"Date": None} if fmt == "svg" else None
        try:
            fig.savefig(out, format=fmt, dpi=dpi, metadata=metadata)
        except OSError as exc:
            from arosctl.errors import BadFile

            raise BadFile(f"cannot write {out}: {exc.strerror or exc}") from None


def _limits(ax: Any, xs: list[float], ys: list[float], track: Track | None) -> None:
    """The path and its sonar returns with a margin; a map larger than that is cut, not shrunk."""
    allx, ally = list(xs), list(ys)
    if track is not None:
        allx += [p[1] / 1000 for p in track.sonar]
        ally += [p[2] / 1000 for p in track.sonar]
    ax.set_xlim(min(allx) - MARGIN_M, max(allx) + MARGIN_M)
    ax.set_ylim(min(ally) - MARGIN_M, max(ally) + MARGIN_M)


def _default_title(track: Track) -> str:
    span = track.t[-1] - track.t[0] if track.t else 0.0
    name = track.model.subclass if track.model else "robot"
    return f"{name}: {track.length_mm / 1000:.2f} m in {span:.1f} s ({track.sips} SIPs)"
