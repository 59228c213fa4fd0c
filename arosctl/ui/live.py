"""Live redraw on a terminal with rich (only ever used when stdout is a terminal)."""

from __future__ import annotations

from typing import Any

from arosctl.ui.dashboard import Dashboard


def watch_live(robot: Any, count: int | None = None, view: str = "all") -> None:
    """Redraw the dashboard at up to 10 Hz until `count` SIPs have arrived (or Ctrl-C)."""
    from rich.console import Console
    from rich.live import Live

    console = Console()
    board = Dashboard(robot)
    board.view = view
    seen = robot.sip_count
    start = seen
    try:
        with Live(board.render(console.width), console=console, refresh_per_second=10, transient=False) as live:
            while count is None or robot.sip_count - start < count:
                try:
                    robot.wait_for_sip(timeout=0.1, newer_than=seen)
                    seen = robot.sip_count
                except TimeoutError:
                    pass
                live.update(board.render(console.width))
    finally:
        board.close()
