"""`arosctl plot`: a picture of where a recorded robot went (needs the `plot` extra, matplotlib)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Annotated

import typer

from arosctl.cli.main import app
from arosctl.cli.output import info

if TYPE_CHECKING:
    from arosctl.maps import MapFile


@app.command(epilog="Examples: arosctl plot session.aroslog -o path.svg   |   arosctl plot session.aroslog -o path.png "
             "--map office.map --start 1000,1498,0 --title 'Lab 3, run 2'   |   arosctl plot run.aroslog -o part.png "
             "--from 10 --to 40 --no-sonar")
def plot(
    capture: Annotated[str, typer.Argument(metavar="CAPTURE", help="A .aroslog(.gz), a spy:// hexdump log, or raw "
                                           "bytes the robot sent (- = stdin).")],
    output: Annotated[str, typer.Option("--output", "-o", help="The image to write; the format from its suffix: "
                                        ".svg, .png or .pdf.")],
    map_file: Annotated[str | None, typer.Option("--map", help="A .map file to draw underneath (default: the "
                                                 "simulator's map the capture names, when it is readable here).")]
    = None,
    start: Annotated[str | None, typer.Option("--start", help="The pose of the odometry origin on the map, X,Y,TH "
                                              "(mm, mm, degrees; default: the capture's true pose when it has "
                                              "SIMSTATs, else the map's RobotHome, else its Dock).")] = None,
    title: Annotated[str | None, typer.Option("--title", help="The figure's title (default: model, distance, "
                                              "time).")] = None,
    t_from: Annotated[float | None, typer.Option("--from", min=0.0, help="Start at this many seconds into the "
                                                 "capture.")] = None,
    t_to: Annotated[float | None, typer.Option("--to", min=0.0, help="End at this many seconds into the "
                                               "capture.")] = None,
    sonar: Annotated[bool, typer.Option("--sonar/--no-sonar", help="Draw the sonar returns.")] = True,
    fmt: Annotated[str | None, typer.Option("--format", help="Input format: aroslog, spy or raw (default: guess).")]
    = None,
    model: Annotated[str | None, typer.Option("--model", "-m", help="Robot model for the SIPs (default: from the "
                                              "capture's SYNC2 reply).")] = None,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="No summary line on stderr.")] = False,
) -> None:
    """Plot a capture's trajectory (SIP odometry), heading and sonar returns, over an optional map.

    A simulator's capture with SIMSTATs (its true pose) is placed on the map by them, and its true
    path is drawn beside the odometry path when the two differ. Otherwise --start is where the
    odometry origin (0, 0, 0) lies on the map, so a capture that begins mid-session is drawn where
    the robot had got to.
    """

    from arosctl.cli.options import check_finite
    from arosctl.cli.session import stop_if_checking
    from arosctl.cli.session_handle import current_handle
    from arosctl.errors import BadArgument, BadFile
    from arosctl.io.reader import open_records
    from arosctl.io.records import capture_events
    from arosctl.maps import load_map, parse_pose
    from arosctl.plotting import draw, image_format, require_matplotlib
    from arosctl.trajectory import read_track

    check_finite({"t_from": t_from, "t_to": t_to}, {"t_from": "--from", "t_to": "--to"})
    image_format(output)
    require_matplotlib()  # before reading a long capture
    if t_from is not None and t_to is not None and t_to <= t_from:
        raise BadArgument(f"--to {t_to:g} is not after --from {t_from:g}")
    pose = parse_pose(start)
    stop_if_checking(current_handle())  # `run` checks its lines up to here: nothing read yet
    walls = load_map(map_file) if map_file else None
    fallback = (walls.start or (0.0, 0.0, 0.0)) if walls is not None else None

    def problem(p: object) -> None:
        info(f"arosctl: {capture}: {p} (skipped)")

    records = open_records(capture, fmt, direction="rx", on_problem=problem)  # raw bytes in a plot are the robot's
    track = read_track(capture_events(records), model=model, start=pose, fallback_start=fallback, t_from=t_from,
                       t_to=t_to)
    if not track.sips:
        where = "" if t_from is None and t_to is None else " in that time window"
        raise BadFile(f"{capture}: no SIPs{where}, so no trajectory to plot")
    if walls is None and track.map_file:
        walls = _simulators_map(track.map_file, quiet)
    draw(track, output, walls=walls, title=title, sonar=sonar)
    if not quiet:
        x0, y0, x1, y1 = track.extent()
        info(f"arosctl: plot: wrote {output}: {track.sips} SIPs, {track.length_mm / 1000:.2f} m of path, "
              f"x {x0 / 1000:.2f}…{x1 / 1000:.2f} m, y {y0 / 1000:.2f}…{y1 / 1000:.2f} m, "
              f"{track.echoes} sonar returns")


def _simulators_map(path: str, quiet: bool) -> MapFile | None:
    """The map a simulator named in the capture, when it can be read here (else none, said)."""
    from arosctl.errors import BadFile
    from arosctl.maps import load_map

    try:
        walls = load_map(path)
    except BadFile as exc:
        if not quiet:
            info(f"arosctl: plot: the capture's map is not readable here ({exc}); give --map")
        return None
    if not quiet:
        info(f"arosctl: plot: the simulator's map {path}")
    return walls
